//! Map sources that are not random boxes: occupancy grids and what reads
//! or makes them.

pub mod floorplan;
pub mod occupancy;

pub use occupancy::{Occupancy, OccupancyGrid};
