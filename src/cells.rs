//! The belief-map lattice (1 m cells) and sets of its cells as bitsets.
//!
//! Cell `(i, j)` has column `i` along x and row `j` along y, both counted
//! from the world's lower-left corner; its index is `j · side + i`.

use crate::geometry::{Aabb, Vec2};

/// Words in a [`CellSet`]; the belief map may have up to 64 × this cells.
pub const CELL_SET_WORDS: usize = 8;
/// Most belief cells a map may have.
pub const MAX_CELLS: usize = 64 * CELL_SET_WORDS;

/// A set of belief cells. Union and counting cost a few word operations,
/// which is what makes tree search over visible sets cheap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct CellSet {
    words: [u64; CELL_SET_WORDS],
}

impl CellSet {
    pub const EMPTY: CellSet = CellSet {
        words: [0; CELL_SET_WORDS],
    };

    pub fn insert(&mut self, cell: usize) {
        self.words[cell / 64] |= 1 << (cell % 64);
    }

    pub fn contains(&self, cell: usize) -> bool {
        self.words[cell / 64] & (1 << (cell % 64)) != 0
    }

    pub fn union_with(&mut self, other: &CellSet) {
        for (a, b) in self.words.iter_mut().zip(&other.words) {
            *a |= b;
        }
    }

    pub fn union(mut self, other: &CellSet) -> CellSet {
        self.union_with(other);
        self
    }

    /// The cells of `self` that are not in `other`.
    pub fn difference(mut self, other: &CellSet) -> CellSet {
        for (a, b) in self.words.iter_mut().zip(&other.words) {
            *a &= !b;
        }
        self
    }

    pub fn len(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// How many cells `self` and `other` share.
    pub fn intersection_len(&self, other: &CellSet) -> usize {
        self.words
            .iter()
            .zip(&other.words)
            .map(|(a, b)| (a & b).count_ones() as usize)
            .sum()
    }

    pub fn is_empty(&self) -> bool {
        self.words.iter().all(|&w| w == 0)
    }

    /// The cells in increasing index order.
    pub fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        self.words.iter().enumerate().flat_map(|(k, &w)| {
            let mut bits = w;
            std::iter::from_fn(move || {
                if bits == 0 {
                    return None;
                }
                let b = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                Some(k * 64 + b)
            })
        })
    }

    /// Sum of `values[c]` over the cells `c` of the set, in increasing
    /// order of `c` (as `iter().map(…).sum()`, which starts from −0, but
    /// without the iterator adapters: this is MCTS's inner loop).
    pub fn sum_over(&self, values: &[f64]) -> f64 {
        let mut sum = -0.0;
        for (k, &word) in self.words.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                sum += values[k * 64 + bits.trailing_zeros() as usize];
                bits &= bits - 1;
            }
        }
        sum
    }
}

/// A square lattice of square cells: the belief map's (1 m) or the
/// obstacle grid's (0.1 m). Cell `(i, j)` has index `j · side + i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lattice {
    /// Cells per side.
    pub side: usize,
    /// Cell side, m.
    pub cell_m: f64,
    /// World coordinate of the lattice's lower-left corner, m.
    pub origin: Vec2,
}

impl Lattice {
    pub fn cells(&self) -> usize {
        self.side * self.side
    }

    pub fn center(&self, cell: usize) -> Vec2 {
        let (i, j) = (cell % self.side, cell / self.side);
        self.origin
            + Vec2::new(
                (i as f64 + 0.5) * self.cell_m,
                (j as f64 + 0.5) * self.cell_m,
            )
    }

    /// The square of `cell`.
    pub fn cell_box(&self, cell: usize) -> Aabb {
        let (i, j) = (cell % self.side, cell / self.side);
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
        (i < self.side && j < self.side).then_some(j * self.side + i)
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
        let extent = self.side as f64 * self.cell_m;
        let index = |v: f64, origin: f64| {
            let q = ((v - origin).clamp(0.0, extent) / self.cell_m).floor() as usize;
            q.min(self.side)
        };
        let range = |v: f64, origin: f64| index(v - radius, origin)..index(v + radius, origin);
        (range(p.x, self.origin.x), range(p.y, self.origin.y))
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
        let range = |lo: f64, hi: f64| {
            let a = to_index(lo).ceil() as usize;
            let b = ((to_index(hi).floor() as usize) + 1).min(self.side);
            a.min(b)..b
        };
        (range(lo.x, hi.x), range(lo.y, hi.y))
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

    #[test]
    fn lattice_round_trip_and_window() {
        let l = Lattice {
            side: 20,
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
