//! Map sources that are not random boxes: occupancy grids and what reads
//! or makes them.
//!
//! - [`occupancy`]: the world-frame grid every source hands over, and its
//!   conservative resampling onto another cell size.
//! - [`ros`]: ROS `map_server` maps (a YAML file and a PGM or PNG image),
//!   read as nav2 reads them, and written.

pub mod occupancy;
pub mod ros;

pub use occupancy::{Occupancy, OccupancyGrid};
