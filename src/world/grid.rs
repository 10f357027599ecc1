//! The 0.1 m obstacle grid: which cells an obstacle or wall covers, and
//! the Euclidean distance field over them.

use super::TOUCH_TOLERANCE_M;
use crate::cells::Lattice;
use crate::geometry::{ConvexPolygon, Vec2};

/// The 0.1 m occupancy grid and its Euclidean distance field.
#[derive(Debug, Clone)]
pub struct ObstacleGrid {
    /// Where the cells are; row-major, y rows and x columns.
    pub lattice: Lattice,
    /// Some part of the cell lies in an obstacle or wall.
    pub(super) occupied: Vec<bool>,
    /// Distance from the cell centre to the nearest occupied cell centre, m.
    pub(super) edf: Vec<f32>,
}

impl ObstacleGrid {
    /// Rasterises conservatively, as the original environment does: a cell
    /// is occupied when a shape covers any part of it, not only its centre.
    /// A shape that merely touches a cell along an edge leaves it free, so
    /// walls and obstacles whose edges lie on grid lines do not grow.
    pub(super) fn build(lattice: Lattice, shapes: &[ConvexPolygon]) -> Self {
        let (width, height) = (lattice.width, lattice.height);
        let mut occupied = vec![false; lattice.cells()];
        let index = |v: f64, origin: f64, cells: usize| {
            (((v - origin) / lattice.cell_m).floor().max(0.0) as usize).min(cells)
        };
        for shape in shapes {
            let bb = shape.aabb();
            let (ox, oy) = (lattice.origin.x, lattice.origin.y);
            let cols = index(bb.min.x, ox, width)..index(bb.max.x, ox, width) + 1;
            let rows = index(bb.min.y, oy, height)..index(bb.max.y, oy, height) + 1;
            for j in rows.start..rows.end.min(height) {
                for i in cols.start..cols.end.min(width) {
                    let k = j * width + i;
                    if !occupied[k] && shape.overlaps_aabb(&lattice.cell_box(k), TOUCH_TOLERANCE_M)
                    {
                        occupied[k] = true;
                    }
                }
            }
        }
        let edf = distance_transform(&occupied, width, height)
            .into_iter()
            .map(|d2| (d2.sqrt() * lattice.cell_m) as f32)
            .collect();
        Self {
            lattice,
            occupied,
            edf,
        }
    }

    /// The cell the original's image indexing picks for a point on grid
    /// lines, such as a belief cell centre: x rounded down and y rounded up
    /// (its image rows run from the top), i.e. the cell to the right of and
    /// below `p`.
    pub(super) fn cell_below_right_of(&self, p: Vec2) -> Option<usize> {
        let half = self.lattice.cell_m / 2.0;
        self.cell_of(p + Vec2::new(half, -half))
    }

    /// Index of the cell containing `p`, `None` outside the grid.
    pub fn cell_of(&self, p: Vec2) -> Option<usize> {
        self.lattice.cell_of(p)
    }

    /// Occupancy at `p`; outside the grid counts as occupied.
    pub fn is_occupied(&self, p: Vec2) -> bool {
        self.cell_of(p).is_none_or(|k| self.occupied[k])
    }

    /// The distance field at `p` (nearest cell), 0 outside the grid, m.
    pub fn edf(&self, p: Vec2) -> f64 {
        self.cell_of(p).map_or(0.0, |k| self.edf[k] as f64)
    }

    pub fn edf_values(&self) -> &[f32] {
        &self.edf
    }

    pub fn occupancy(&self) -> &[bool] {
        &self.occupied
    }
}

/// Exact squared Euclidean distance transform in cell units (Felzenszwalb
/// and Huttenlocher's separable lower-envelope algorithm): for every cell
/// of a `width` × `height` row-major grid, the squared distance to the
/// nearest `true` cell.
pub fn distance_transform(seeds: &[bool], width: usize, height: usize) -> Vec<f64> {
    const FAR: f64 = 1e20;
    let mut d: Vec<f64> = seeds.iter().map(|&s| if s { 0.0 } else { FAR }).collect();
    let longest = width.max(height);
    let mut line = vec![0.0; longest];
    let mut out = vec![0.0; longest];
    let mut v = vec![0usize; longest];
    let mut z = vec![0.0; longest + 1];
    // Along each of `lines` lines of `len` cells.
    let mut pass =
        |d: &mut Vec<f64>, lines: usize, len: usize, index: &dyn Fn(usize, usize) -> usize| {
            for a in 0..lines {
                for b in 0..len {
                    line[b] = d[index(a, b)];
                }
                lower_envelope(&line[..len], &mut out[..len], &mut v, &mut z);
                for b in 0..len {
                    d[index(a, b)] = out[b];
                }
            }
        };
    pass(&mut d, height, width, &|row, col| row * width + col);
    pass(&mut d, width, height, &|col, row| row * width + col);
    d
}

fn lower_envelope(f: &[f64], out: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let mut k = 0;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    let sq = |q: usize| (q * q) as f64;
    for q in 1..n {
        loop {
            let p = v[k];
            let s = ((f[q] + sq(q)) - (f[p] + sq(p))) / (2.0 * (q as f64 - p as f64));
            if s <= z[k] && k > 0 {
                k -= 1;
            } else {
                k += 1;
                v[k] = q;
                z[k] = s;
                z[k + 1] = f64::INFINITY;
                break;
            }
        }
    }
    k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let dq = q as f64 - p as f64;
        *o = dq * dq + f[p];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn distance_transform_matches_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for (width, height) in [(1usize, 1usize), (7, 7), (40, 40), (13, 5), (3, 29)] {
            let cells = width * height;
            let seeds: Vec<bool> = (0..cells).map(|_| rng.random_bool(0.03)).collect();
            let d = distance_transform(&seeds, width, height);
            for (k, &dk) in d.iter().enumerate() {
                let (x, y) = ((k % width) as f64, (k / width) as f64);
                let brute = (0..cells)
                    .filter(|&s| seeds[s])
                    .map(|s| {
                        let (sx, sy) = ((s % width) as f64, (s / width) as f64);
                        (sx - x).powi(2) + (sy - y).powi(2)
                    })
                    .fold(f64::INFINITY, f64::min);
                if brute.is_finite() {
                    assert!(
                        (dk - brute).abs() < 1e-9,
                        "{width}×{height} cell {k}: {dk} vs {brute}"
                    );
                } else {
                    assert!(dk >= 1e19);
                }
            }
        }
    }
}
