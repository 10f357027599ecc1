//! Occupancy grids in the world frame: what every map source that is not
//! made of exact shapes (a ROS `map_server` file, a generated floor plan)
//! hands to the world.
//!
//! Cell `(i, j)` is column `i` along +x and row `j` along +y, both counted
//! from the grid's lower-left corner `origin`. Image formats whose row 0 is
//! the top of the map (ROS's PGM and PNG) are flipped by their reader, so
//! that this is the only convention past the readers.

use crate::geometry::{Aabb, Vec2};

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
}
