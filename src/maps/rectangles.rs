//! An occupancy grid as the world's shapes: its blocked cells merged into
//! axis-aligned rectangles.
//!
//! The world keeps exact shapes (the paper's boxes are polygons), so a map
//! enters it as rectangles whose union is exactly its blocked cells. Rows
//! are cut into runs of blocked cells and a run extends the rectangle of
//! the run just below it when both span the same columns: a building's
//! walls, shelves and furniture become a few rectangles each, and
//! [`crate::world::ShapeIndex`] finds the few near any point.

use super::{Occupancy, OccupancyGrid};
use crate::geometry::Aabb;

/// Whether the world treats a cell as an obstacle: occupied or unknown.
pub fn blocked(o: Occupancy) -> bool {
    o != Occupancy::Free
}

/// Rectangles whose union is exactly the blocked cells of `grid`, in the
/// world frame, m; none overlap.
pub fn merge(grid: &OccupancyGrid) -> Vec<Aabb> {
    // Open rectangles by their column span: (first column, end column,
    // first row), ascending by column.
    let mut open: Vec<(usize, usize, usize)> = Vec::new();
    let mut done = Vec::new();
    let close = |(i0, i1, j0): (usize, usize, usize), j1: usize, done: &mut Vec<Aabb>| {
        let lo = grid.cell_box(i0, j0);
        let hi = grid.cell_box(i1 - 1, j1 - 1);
        done.push(Aabb {
            min: lo.min,
            max: hi.max,
        });
    };
    for j in 0..=grid.height {
        let runs = if j < grid.height {
            runs_of(grid, j)
        } else {
            Vec::new()
        };
        let mut next = Vec::with_capacity(runs.len());
        let mut k = 0;
        for &(i0, i1) in &runs {
            // Close the open rectangles that end before this run or span
            // other columns than it.
            while k < open.len() && open[k].0 < i0 {
                close(open[k], j, &mut done);
                k += 1;
            }
            if k < open.len() && open[k].0 == i0 && open[k].1 == i1 {
                next.push(open[k]);
                k += 1;
            } else {
                next.push((i0, i1, j));
            }
        }
        for &rect in &open[k..] {
            close(rect, j, &mut done);
        }
        open = next;
    }
    done
}

/// The maximal runs of blocked cells of row `j` as column ranges.
fn runs_of(grid: &OccupancyGrid, j: usize) -> Vec<(usize, usize)> {
    let mut runs = Vec::new();
    let mut start = None;
    for i in 0..=grid.width {
        let b = i < grid.width && blocked(grid.get(i, j));
        match (b, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                runs.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Vec2;
    use rand::{Rng, SeedableRng};

    #[test]
    fn rectangles_cover_exactly_the_blocked_cells() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        for _ in 0..20 {
            let (w, h) = (rng.random_range(1..40), rng.random_range(1..40));
            let mut grid = OccupancyGrid::filled(Vec2::new(-3.2, 7.1), 0.1, w, h, Occupancy::Free);
            // Blocks of cells, so that merging has something to merge.
            for _ in 0..rng.random_range(0..12) {
                let (i0, j0) = (rng.random_range(0..w), rng.random_range(0..h));
                let (i1, j1) = (
                    (i0 + rng.random_range(1..10)).min(w),
                    (j0 + rng.random_range(1..10)).min(h),
                );
                let value = if rng.random_bool(0.5) {
                    Occupancy::Occupied
                } else {
                    Occupancy::Unknown
                };
                for j in j0..j1 {
                    for i in i0..i1 {
                        grid.set(i, j, value);
                    }
                }
            }
            let rects = merge(&grid);
            let mut covered = vec![0; w * h];
            for r in &rects {
                for j in 0..h {
                    for i in 0..w {
                        let c = grid.cell_box(i, j);
                        let centre = (c.min + c.max) / 2.0;
                        if r.contains(centre) {
                            covered[j * w + i] += 1;
                        }
                    }
                }
            }
            for j in 0..h {
                for i in 0..w {
                    let want = usize::from(blocked(grid.get(i, j)));
                    assert_eq!(covered[j * w + i], want, "cell ({i}, {j})");
                }
            }
        }
    }
}
