//! The belief-map lattice (1 m cells) and sets of its cells as bitsets.
//!
//! Cell `(i, j)` has column `i` along x and row `j` along y, both counted
//! from the lattice's lower-left corner; its index is `j · width + i`.

use smallvec::SmallVec;

use crate::geometry::{Aabb, Vec2};

/// Words a [`CellSet`] holds without a heap allocation: the whole of the
/// paper's 20 × 20 m belief map (400 cells).
const INLINE_WORDS: usize = 8;

/// A set of belief cells: a window of 64-bit words over the cell indices,
/// from the word of the lowest cell held to that of the highest. Union and
/// counting cost a word operation per 64 cells of the window, which is what
/// makes tree search over visible sets cheap; a visible set (a sensor's
/// disc) spans a few rows of the lattice, whatever the world's size, so it
/// stays small in a 130 m building too.
#[derive(Debug, Clone, Default)]
pub struct CellSet {
    /// Index of the first word of the window.
    first: usize,
    words: SmallVec<[u64; INLINE_WORDS]>,
}

impl CellSet {
    pub const EMPTY: CellSet = CellSet {
        first: 0,
        words: SmallVec::new_const(),
    };

    fn end(&self) -> usize {
        self.first + self.words.len()
    }

    /// Widens the window to cover words `lo..hi` (`lo < hi`).
    fn cover(&mut self, lo: usize, hi: usize) {
        if self.words.is_empty() {
            self.first = lo;
            self.words.resize(hi - lo, 0);
            return;
        }
        if lo < self.first {
            self.words
                .insert_many(0, std::iter::repeat_n(0, self.first - lo));
            self.first = lo;
        }
        if hi > self.end() {
            self.words.resize(hi - self.first, 0);
        }
    }

    /// The words of `self` and `other` where both windows overlap.
    fn overlap<'a>(&'a self, other: &'a CellSet) -> impl Iterator<Item = (u64, u64)> + 'a {
        let lo = self.first.max(other.first);
        let hi = self.end().min(other.end());
        let (a, b) = if lo < hi {
            (
                &self.words[lo - self.first..hi - self.first],
                &other.words[lo - other.first..hi - other.first],
            )
        } else {
            (&[][..], &[][..])
        };
        a.iter().copied().zip(b.iter().copied())
    }

    pub fn insert(&mut self, cell: usize) {
        let w = cell / 64;
        self.cover(w, w + 1);
        self.words[w - self.first] |= 1 << (cell % 64);
    }

    pub fn contains(&self, cell: usize) -> bool {
        let w = cell / 64;
        (self.first..self.end()).contains(&w)
            && self.words[w - self.first] & (1 << (cell % 64)) != 0
    }

    pub fn union_with(&mut self, other: &CellSet) {
        if other.words.is_empty() {
            return;
        }
        self.cover(other.first, other.end());
        let offset = other.first - self.first;
        for (a, b) in self.words[offset..].iter_mut().zip(&other.words) {
            *a |= b;
        }
    }

    pub fn union(mut self, other: &CellSet) -> CellSet {
        self.union_with(other);
        self
    }

    /// The cells of `self` that are not in `other`.
    pub fn difference(mut self, other: &CellSet) -> CellSet {
        let lo = self.first.max(other.first);
        let hi = self.end().min(other.end());
        for w in lo..hi {
            self.words[w - self.first] &= !other.words[w - other.first];
        }
        self
    }

    pub fn len(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// How many cells `self` and `other` share.
    pub fn intersection_len(&self, other: &CellSet) -> usize {
        self.overlap(other)
            .map(|(a, b)| (a & b).count_ones() as usize)
            .sum()
    }

    pub fn is_empty(&self) -> bool {
        self.words.iter().all(|&w| w == 0)
    }

    /// The cells in increasing index order.
    pub fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        self.words.iter().enumerate().flat_map(|(k, &w)| {
            let base = (self.first + k) * 64;
            let mut bits = w;
            std::iter::from_fn(move || {
                if bits == 0 {
                    return None;
                }
                let b = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                Some(base + b)
            })
        })
    }

    /// Sum of `values[c]` over the cells `c` of the set, in increasing
    /// order of `c` (as `iter().map(…).sum()`, which starts from −0, but
    /// without the iterator adapters: this is MCTS's inner loop).
    pub fn sum_over(&self, values: &[f64]) -> f64 {
        let mut sum = -0.0;
        for (k, &word) in self.words.iter().enumerate() {
            let base = (self.first + k) * 64;
            let mut bits = word;
            while bits != 0 {
                sum += values[base + bits.trailing_zeros() as usize];
                bits &= bits - 1;
            }
        }
        sum
    }
}

impl CellSet {
    /// [`sum_over`](Self::sum_over) of the cells of `self` that are not in
    /// `other`, without building that set (Dec-MCTS's local utility).
    pub fn sum_over_difference(&self, other: &CellSet, values: &[f64]) -> f64 {
        let mut sum = -0.0;
        for (k, &word) in self.words.iter().enumerate() {
            let w = self.first + k;
            let mask = if (other.first..other.end()).contains(&w) {
                !other.words[w - other.first]
            } else {
                !0
            };
            let mut bits = word & mask;
            while bits != 0 {
                sum += values[w * 64 + bits.trailing_zeros() as usize];
                bits &= bits - 1;
            }
        }
        sum
    }
}

/// Sets are equal when they hold the same cells, whatever their windows.
impl PartialEq for CellSet {
    fn eq(&self, other: &Self) -> bool {
        let outside = |s: &CellSet, o: &CellSet| {
            s.words
                .iter()
                .enumerate()
                .filter(|&(k, _)| !(o.first..o.end()).contains(&(s.first + k)))
                .all(|(_, &w)| w == 0)
        };
        self.overlap(other).all(|(a, b)| a == b) && outside(self, other) && outside(other, self)
    }
}

impl Eq for CellSet {}

/// A rectangular lattice of square cells: the belief map's (1 m) or the
/// obstacle grid's (0.1 m). Cell `(i, j)` has index `j · width + i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lattice {
    /// Columns (cells along x).
    pub width: usize,
    /// Rows (cells along y).
    pub height: usize,
    /// Cell side, m.
    pub cell_m: f64,
    /// World coordinate of the lattice's lower-left corner, m.
    pub origin: Vec2,
}

impl Lattice {
    pub fn cells(&self) -> usize {
        self.width * self.height
    }

    /// Column and row of `cell`.
    pub fn coords(&self, cell: usize) -> (usize, usize) {
        (cell % self.width, cell / self.width)
    }

    /// The 4-connected neighbours of `cell` inside the lattice: left,
    /// right, below, above.
    pub fn neighbours4(&self, cell: usize) -> [Option<usize>; 4] {
        let (i, j) = self.coords(cell);
        [
            (i > 0).then(|| cell - 1),
            (i + 1 < self.width).then(|| cell + 1),
            (j > 0).then(|| cell - self.width),
            (j + 1 < self.height).then(|| cell + self.width),
        ]
    }

    /// The rectangle the lattice covers, m.
    pub fn extent(&self) -> Aabb {
        Aabb {
            min: self.origin,
            max: self.origin
                + Vec2::new(
                    self.width as f64 * self.cell_m,
                    self.height as f64 * self.cell_m,
                ),
        }
    }

    pub fn center(&self, cell: usize) -> Vec2 {
        let (i, j) = self.coords(cell);
        self.origin
            + Vec2::new(
                (i as f64 + 0.5) * self.cell_m,
                (j as f64 + 0.5) * self.cell_m,
            )
    }

    /// The square of `cell`.
    pub fn cell_box(&self, cell: usize) -> Aabb {
        let (i, j) = self.coords(cell);
        let min = self.origin + Vec2::new(i as f64 * self.cell_m, j as f64 * self.cell_m);
        Aabb {
            min,
            max: min + Vec2::new(self.cell_m, self.cell_m),
        }
    }

    /// The cell containing `p`, or `None` outside the lattice.
    pub fn cell_of(&self, p: Vec2) -> Option<usize> {
        let q = (p - self.origin) / self.cell_m;
        if q.x < 0.0 || q.y < 0.0 {
            return None;
        }
        let (i, j) = (q.x as usize, q.y as usize);
        (i < self.width && j < self.height).then_some(j * self.width + i)
    }

    /// The 2021 original sensor's window around `p`: per axis, the indices
    /// from the cell of p − radius to the cell of p + radius (both corners
    /// clamped into the lattice), the end excluded. It misses the last
    /// column and row of the full window unless the clamp moved them.
    pub fn original_window(
        &self,
        p: Vec2,
        radius: f64,
    ) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
        let range = |v: f64, origin: f64, cells: usize| {
            let extent = cells as f64 * self.cell_m;
            let index = |v: f64| {
                let q = ((v - origin).clamp(0.0, extent) / self.cell_m).floor() as usize;
                q.min(cells)
            };
            index(v - radius)..index(v + radius)
        };
        (
            range(p.x, self.origin.x, self.width),
            range(p.y, self.origin.y, self.height),
        )
    }

    /// Column and row ranges of the cells whose centres may lie within
    /// `radius` of `p` (clamped to the lattice).
    pub fn index_window(
        &self,
        p: Vec2,
        radius: f64,
    ) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
        let to_index = |v: f64| ((v / self.cell_m) - 0.5).max(0.0);
        let lo = p - self.origin - Vec2::new(radius, radius);
        let hi = p - self.origin + Vec2::new(radius, radius);
        let range = |lo: f64, hi: f64, cells: usize| {
            let a = to_index(lo).ceil() as usize;
            let b = ((to_index(hi).floor() as usize) + 1).min(cells);
            a.min(b)..b
        };
        (
            range(lo.x, hi.x, self.width),
            range(lo.y, hi.y, self.height),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_operations() {
        let mut a = CellSet::EMPTY;
        a.insert(3);
        a.insert(399);
        let mut b = CellSet::EMPTY;
        b.insert(3);
        b.insert(64);
        let u = a.union(&b);
        assert_eq!(u.len(), 3);
        assert_eq!(u.iter().collect::<Vec<_>>(), vec![3, 64, 399]);
        assert!(u.contains(64) && !u.contains(65));
        let values: Vec<f64> = (0..400).map(|c| c as f64).collect();
        assert_eq!(u.sum_over(&values), 466.0);
    }

    /// Every operation against a sorted-vector reference, on sets spread
    /// over a 13,000-cell lattice (a 130 m × 100 m building), so that
    /// windows start, end and overlap anywhere.
    #[test]
    fn windowed_sets_agree_with_a_reference() {
        use rand::{Rng, SeedableRng};
        use std::collections::BTreeSet;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let draw = |rng: &mut rand_chacha::ChaCha8Rng| {
            let centre = rng.random_range(0..13_000usize);
            let spread = rng.random_range(1..3000usize);
            let n = rng.random_range(0..40);
            let cells: BTreeSet<usize> = (0..n)
                .map(|_| (centre + rng.random_range(0..spread)).min(12_999))
                .collect();
            let mut set = CellSet::EMPTY;
            for &c in &cells {
                set.insert(c);
            }
            (set, cells)
        };
        let values: Vec<f64> = (0..13_000).map(|c| (c as f64).sqrt()).collect();
        for _ in 0..500 {
            let (a, ra) = draw(&mut rng);
            let (b, rb) = draw(&mut rng);
            assert_eq!(
                a.iter().collect::<Vec<_>>(),
                ra.iter().copied().collect::<Vec<_>>()
            );
            assert_eq!(a.len(), ra.len());
            assert_eq!(a.is_empty(), ra.is_empty());
            let union: BTreeSet<usize> = ra.union(&rb).copied().collect();
            let u = a.clone().union(&b);
            assert_eq!(u.iter().collect::<BTreeSet<_>>(), union);
            let diff: BTreeSet<usize> = ra.difference(&rb).copied().collect();
            let d = a.clone().difference(&b);
            assert_eq!(d.iter().collect::<BTreeSet<_>>(), diff);
            assert_eq!(a.intersection_len(&b), ra.intersection(&rb).count());
            let reference: f64 = diff.iter().map(|&c| values[c]).sum();
            assert_eq!(a.sum_over_difference(&b, &values), d.sum_over(&values));
            assert!((d.sum_over(&values) - reference).abs() < 1e-9);
            for c in [0, 64, 6_400, 12_999] {
                assert_eq!(u.contains(c), union.contains(&c));
            }
            // Equal contents are equal sets, whatever their windows.
            assert_eq!(u.clone().difference(&b), d.clone().difference(&b));
            assert_eq!(d == a, diff == ra);
        }
    }

    #[test]
    fn lattice_round_trip_and_window() {
        let l = Lattice {
            width: 20,
            height: 20,
            cell_m: 1.0,
            origin: Vec2::new(-10.0, -10.0),
        };
        for c in 0..400 {
            assert_eq!(l.cell_of(l.center(c)), Some(c));
        }
        let p = Vec2::new(0.3, -9.7);
        let (xs, ys) = l.index_window(p, 3.5);
        for c in 0..400 {
            let (i, j) = (c % 20, c / 20);
            if (l.center(c) - p).norm() < 3.5 {
                assert!(
                    xs.contains(&i) && ys.contains(&j),
                    "cell {c} outside window"
                );
            }
        }
    }
}
