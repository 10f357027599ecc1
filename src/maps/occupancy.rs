//! Occupancy grids in the world frame: what every map source that is not
//! made of exact shapes (a ROS `map_server` file, a generated floor plan)
//! hands to the world.
//!
//! Cell `(i, j)` is column `i` along +x and row `j` along +y, both counted
//! from the grid's lower-left corner `origin`. Image formats whose row 0 is
//! the top of the map (ROS's PGM and PNG) are flipped by their reader, so
//! that this is the only convention past the readers.

use crate::geometry::{Aabb, Vec2};

/// How far, in cells of the finer of the two grids, an edge of
/// [`OccupancyGrid::resample_conservative`] may stray and still count as
/// meeting another: floating point puts the edges of exactly aligned grids
/// a rounding error apart (3 × 0.1 m is not 0.3 m), and such a sliver must
/// not make a neighbour overlap. A millionth of a cell is far above the
/// rounding (about 1e-16 of the coordinate, in cells) and far below any
/// real overlap of unaligned grids.
const EDGE_TOLERANCE_CELLS: f64 = 1e-6;

/// What is known of one cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Occupancy {
    Free,
    Occupied,
    /// Neither free nor occupied (never observed by the map's maker); the
    /// world treats it as an obstacle.
    Unknown,
}

/// A rectangular grid of square cells anchored at its lower-left corner.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    /// World coordinate of the lower-left corner of cell (0, 0), m.
    pub origin: Vec2,
    /// Cell side, m.
    pub resolution_m: f64,
    /// Columns (along x).
    pub width: usize,
    /// Rows (along y).
    pub height: usize,
    /// Row-major from the bottom row: index `j · width + i`.
    cells: Vec<Occupancy>,
}

impl OccupancyGrid {
    /// A grid with every cell set to `fill`.
    pub fn filled(
        origin: Vec2,
        resolution_m: f64,
        width: usize,
        height: usize,
        fill: Occupancy,
    ) -> Self {
        Self {
            origin,
            resolution_m,
            width,
            height,
            cells: vec![fill; width * height],
        }
    }

    /// The cell at column `i`, row `j` (from the bottom).
    pub fn get(&self, i: usize, j: usize) -> Occupancy {
        self.cells[j * self.width + i]
    }

    pub fn set(&mut self, i: usize, j: usize, value: Occupancy) {
        self.cells[j * self.width + i] = value;
    }

    /// Every cell, row-major from the bottom row.
    pub fn cells(&self) -> &[Occupancy] {
        &self.cells
    }

    /// The rectangle the grid covers, m.
    pub fn extent(&self) -> Aabb {
        Aabb {
            min: self.origin,
            max: self.origin
                + Vec2::new(
                    self.width as f64 * self.resolution_m,
                    self.height as f64 * self.resolution_m,
                ),
        }
    }

    /// The square of cell `(i, j)`, m.
    pub fn cell_box(&self, i: usize, j: usize) -> Aabb {
        let min =
            self.origin + Vec2::new(i as f64 * self.resolution_m, j as f64 * self.resolution_m);
        Aabb {
            min,
            max: min + Vec2::new(self.resolution_m, self.resolution_m),
        }
    }

    /// This grid on cells of side `cell_m` (m) with the same origin,
    /// covering its whole extent (a partial last column or row is kept),
    /// such that nothing the source does not know to be free becomes free:
    /// a target cell is Occupied when any source cell it overlaps with
    /// positive area is Occupied, else Unknown when any such cell is
    /// Unknown or part of the target cell lies outside the source, else
    /// Free. Any two resolutions work, finer or coarser, aligned or not.
    ///
    /// Panics unless `cell_m` is positive and finite (a caller's bug: the
    /// cell size comes from a validated configuration).
    pub fn resample_conservative(&self, cell_m: f64) -> OccupancyGrid {
        assert!(
            cell_m.is_finite() && cell_m > 0.0,
            "resample_conservative: the cell side must be positive and finite, got {cell_m}"
        );
        // Target cells in source cells along either axis.
        let ratio = cell_m / self.resolution_m;
        let tolerance = EDGE_TOLERANCE_CELLS * ratio.min(1.0);
        let columns = covering_cells(self.width, ratio, tolerance);
        let rows = covering_cells(self.height, ratio, tolerance);
        let column_spans: Vec<Span> = (0..columns)
            .map(|c| Span::of(c, ratio, tolerance, self.width))
            .collect();
        let row_spans: Vec<Span> = (0..rows)
            .map(|r| Span::of(r, ratio, tolerance, self.height))
            .collect();
        let mut out = OccupancyGrid::filled(self.origin, cell_m, columns, rows, Occupancy::Free);
        for (j, rows_in) in row_spans.iter().enumerate() {
            for (i, columns_in) in column_spans.iter().enumerate() {
                let mut value = if rows_in.past_the_end || columns_in.past_the_end {
                    Occupancy::Unknown
                } else {
                    Occupancy::Free
                };
                'cells: for sj in rows_in.first..rows_in.end {
                    for si in columns_in.first..columns_in.end {
                        match self.get(si, sj) {
                            Occupancy::Occupied => {
                                value = Occupancy::Occupied;
                                break 'cells;
                            }
                            Occupancy::Unknown => value = Occupancy::Unknown,
                            Occupancy::Free => {}
                        }
                    }
                }
                out.set(i, j, value);
            }
        }
        out
    }
}

/// How many target cells, each `ratio` source cells long, cover `cells`
/// source cells: the ceiling, less a sliver within `tolerance` (in source
/// cells) of a whole number.
fn covering_cells(cells: usize, ratio: f64, tolerance: f64) -> usize {
    (cells as f64 / ratio - tolerance / ratio).ceil().max(0.0) as usize
}

/// The source cells (along one axis) that one target cell overlaps with
/// positive length.
struct Span {
    first: usize,
    /// One past the last.
    end: usize,
    /// The target cell reaches past the source's last cell.
    past_the_end: bool,
}

impl Span {
    /// Target cell `index`, `ratio` source cells long, over `cells` source
    /// cells; edges within `tolerance` (source cells) of a source edge
    /// count as on it.
    fn of(index: usize, ratio: f64, tolerance: f64, cells: usize) -> Span {
        let start = index as f64 * ratio;
        let stop = (index + 1) as f64 * ratio;
        let first = ((start + tolerance).floor().max(0.0) as usize).min(cells);
        let end = ((stop - tolerance).ceil().max(0.0) as usize).min(cells);
        Span {
            first,
            end: end.max(first),
            past_the_end: stop - tolerance > cells as f64,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const STATES: [Occupancy; 3] = [Occupancy::Free, Occupancy::Occupied, Occupancy::Unknown];

    /// The resampling by its definition, in world coordinates: every
    /// source cell against every target cell.
    fn brute_force(
        source: &OccupancyGrid,
        cell_m: f64,
        columns: usize,
        rows: usize,
    ) -> OccupancyGrid {
        let tolerance_m = EDGE_TOLERANCE_CELLS * cell_m.min(source.resolution_m);
        let extent = source.extent();
        let mut out = OccupancyGrid::filled(source.origin, cell_m, columns, rows, Occupancy::Free);
        for j in 0..rows {
            for i in 0..columns {
                let target = out.cell_box(i, j);
                let outside = target.max.x > extent.max.x + tolerance_m
                    || target.max.y > extent.max.y + tolerance_m;
                let mut seen = Vec::new();
                for sj in 0..source.height {
                    for si in 0..source.width {
                        let cell = source.cell_box(si, sj);
                        let dx = target.max.x.min(cell.max.x) - target.min.x.max(cell.min.x);
                        let dy = target.max.y.min(cell.max.y) - target.min.y.max(cell.min.y);
                        if dx > tolerance_m && dy > tolerance_m {
                            seen.push(source.get(si, sj));
                        }
                    }
                }
                let value = if seen.contains(&Occupancy::Occupied) {
                    Occupancy::Occupied
                } else if outside || seen.contains(&Occupancy::Unknown) {
                    Occupancy::Unknown
                } else {
                    Occupancy::Free
                };
                out.set(i, j, value);
            }
        }
        out
    }

    #[test]
    fn resampling_matches_the_brute_force_definition_on_random_grids() {
        const RESOLUTIONS_M: [f64; 8] = [0.02, 0.03, 0.05, 0.07, 0.1, 0.15, 0.2, 0.25];
        const GRIDS: usize = 400;
        const MAX_SIDE: usize = 24;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..GRIDS {
            let source_m = RESOLUTIONS_M[rng.random_range(0..RESOLUTIONS_M.len())];
            let cell_m = RESOLUTIONS_M[rng.random_range(0..RESOLUTIONS_M.len())];
            let origin = Vec2::new(rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0));
            let (width, height) = (
                rng.random_range(1..=MAX_SIDE),
                rng.random_range(1..=MAX_SIDE),
            );
            let mut source =
                OccupancyGrid::filled(origin, source_m, width, height, Occupancy::Free);
            // Mostly free, so that a cell's value depends on a few sources.
            for j in 0..height {
                for i in 0..width {
                    if rng.random_bool(0.15) {
                        source.set(i, j, STATES[rng.random_range(1..STATES.len())]);
                    }
                }
            }
            let fast = source.resample_conservative(cell_m);
            let expected = brute_force(&source, cell_m, fast.width, fast.height);
            assert_eq!(
                fast, expected,
                "{width}×{height} cells of {source_m} m onto {cell_m} m"
            );
            // The target covers the source, by less than a target cell more.
            let (have, want) = (fast.extent(), source.extent());
            for (got, need) in [(have.max.x, want.max.x), (have.max.y, want.max.y)] {
                assert!(got >= need - 1e-9 && got < need + cell_m - 1e-9);
            }
        }
    }

    #[test]
    fn aligned_pixels_do_not_spill_into_a_neighbouring_cell() {
        // 0.05 m pixels onto 0.1 m cells: each cell is exactly 2×2 pixels,
        // and an occupied pixel marks one cell only, wherever it lies.
        let (width, height) = (40, 30);
        for (pi, pj) in [(0, 0), (5, 7), (6, 6), (39, 29), (13, 28)] {
            let mut source =
                OccupancyGrid::filled(Vec2::new(-1.3, 2.7), 0.05, width, height, Occupancy::Free);
            source.set(pi, pj, Occupancy::Occupied);
            let coarse = source.resample_conservative(0.1);
            assert_eq!((coarse.width, coarse.height), (width / 2, height / 2));
            for j in 0..coarse.height {
                for i in 0..coarse.width {
                    let expected = if (i, j) == (pi / 2, pj / 2) {
                        Occupancy::Occupied
                    } else {
                        Occupancy::Free
                    };
                    assert_eq!(
                        coarse.get(i, j),
                        expected,
                        "pixel ({pi}, {pj}), cell ({i}, {j})"
                    );
                }
            }
        }
    }

    #[test]
    fn a_partial_last_cell_is_unknown_and_the_same_resolution_is_the_identity() {
        // 5 × 3 pixels of 0.05 m onto 0.1 m: 3 × 2 cells, whose last column
        // and row reach past the map.
        let source = OccupancyGrid::filled(Vec2::zeros(), 0.05, 5, 3, Occupancy::Free);
        let coarse = source.resample_conservative(0.1);
        assert_eq!((coarse.width, coarse.height), (3, 2));
        assert_eq!(coarse.get(0, 0), Occupancy::Free);
        assert_eq!(coarse.get(1, 0), Occupancy::Free);
        assert_eq!(coarse.get(2, 0), Occupancy::Unknown);
        assert_eq!(coarse.get(0, 1), Occupancy::Unknown);
        let mut mixed = source.clone();
        mixed.set(1, 2, Occupancy::Occupied);
        mixed.set(4, 0, Occupancy::Unknown);
        assert_eq!(mixed.resample_conservative(0.05), mixed);
    }
}
