//! The world's settings: its side, its grids' cells and its random maps
//! (the paper's boxes, starts and targets).

use serde::{Deserialize, Serialize};

use super::pocket::PocketConfig;
use super::{check, Invalid, MAX_GRID_SIDE};

/// The world and its random maps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    /// Side of the square world centred on the origin, m.
    pub size_m: f64,
    /// Thickness of the four boundary walls, which lie inside the world, m.
    pub wall_thickness_m: f64,
    /// Cell side of the obstacle grid and its distance field, m.
    pub grid_cell_m: f64,
    /// Cell side of the belief (target) map, m.
    pub belief_cell_m: f64,
    /// A belief cell is free when the distance field at its centre is at
    /// least this (read at the grid cell right of and below the centre, as
    /// the original indexes it) and the centre lies outside every obstacle, m.
    pub free_cell_min_edf_m: f64,
    /// Smallest and largest obstacle width (integer metres, uniform), m.
    pub obstacle_width_min_m: u32,
    pub obstacle_width_max_m: u32,
    /// Smallest and largest obstacle height (integer metres, uniform), m.
    pub obstacle_height_min_m: u32,
    pub obstacle_height_max_m: u32,
    /// Start and targets are drawn uniformly in [-h, h]², m.
    pub spawn_half_extent_m: f64,
    /// Start and targets are redrawn while inside an obstacle's bounding box
    /// grown by the robot radius plus this margin, m.
    pub spawn_margin_m: f64,
    /// Number of targets per map.
    pub targets: usize,
    /// Radius of a target, m.
    pub target_radius_m: f64,
    /// Maps are redrawn until every free belief cell is observable from a
    /// reachable pose (our decision, docs/experiment.md); at most this many draws per map.
    pub max_map_draws: usize,
    /// Random maps that start the robot in a walled pocket with one exit
    /// (`src/generator/pocket.rs`); `None` for the paper's maps.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pocket: Option<PocketConfig>,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            size_m: 20.0,
            wall_thickness_m: 0.2,
            grid_cell_m: 0.1,
            belief_cell_m: 1.0,
            free_cell_min_edf_m: 0.001,
            obstacle_width_min_m: 3,
            obstacle_width_max_m: 14,
            obstacle_height_min_m: 1,
            obstacle_height_max_m: 4,
            spawn_half_extent_m: 8.2,
            spawn_margin_m: 0.2,
            targets: 3,
            target_radius_m: 0.2,
            max_map_draws: 10_000,
            pocket: None,
        }
    }
}

impl WorldConfig {
    pub fn validate(&self) -> Result<(), Invalid> {
        check::positive_within("world.size_m", self.size_m, 10_000.0, "ten kilometres")?;
        let side = self.size_m;
        check::positive_within(
            "world.wall_thickness_m",
            self.wall_thickness_m,
            side / 2.0,
            "half the world's side",
        )?;
        check::positive_within(
            "world.belief_cell_m",
            self.belief_cell_m,
            side / 2.0,
            "half the world's side",
        )?;
        // The grid's cells refine the belief's.
        check::positive_within(
            "world.grid_cell_m",
            self.grid_cell_m,
            self.belief_cell_m,
            "world.belief_cell_m",
        )?;
        check::non_negative("world.free_cell_min_edf_m", self.free_cell_min_edf_m)?;
        check::positive("world.spawn_half_extent_m", self.spawn_half_extent_m)?;
        check::non_negative("world.spawn_margin_m", self.spawn_margin_m)?;
        if self.spawn_margin_m > side / 2.0 {
            return Err(Invalid::new(
                "world.spawn_margin_m",
                format!(
                    "must be at most half the world's side ({} m), got {}",
                    side / 2.0,
                    self.spawn_margin_m
                ),
            ));
        }
        check::positive_within(
            "world.target_radius_m",
            self.target_radius_m,
            side / 2.0,
            "half the world's side",
        )?;
        check::count("world.targets", self.targets, 0, 10_000)?;
        check::count("world.max_map_draws", self.max_map_draws, 1, 1_000_000)?;
        for (key, v) in [
            ("world.obstacle_width_min_m", self.obstacle_width_min_m),
            ("world.obstacle_height_min_m", self.obstacle_height_min_m),
        ] {
            if v == 0 {
                return Err(Invalid::new(key, "obstacle sizes must be at least 1 m"));
            }
        }
        check::ordered(
            "world.obstacle_width_max_m",
            self.obstacle_width_min_m as f64,
            self.obstacle_width_max_m as f64,
        )?;
        check::ordered(
            "world.obstacle_height_max_m",
            self.obstacle_height_min_m as f64,
            self.obstacle_height_max_m as f64,
        )?;
        let inner = self.size_m / 2.0 - self.wall_thickness_m;
        if self.spawn_half_extent_m >= inner {
            return Err(Invalid::new(
                "world.spawn_half_extent_m",
                format!("must be smaller than the free half-width inside the walls ({inner} m)"),
            ));
        }
        if self.obstacle_width_max_m as f64 >= self.size_m {
            return Err(Invalid::new(
                "world.obstacle_width_max_m",
                "obstacles must fit in the world",
            ));
        }
        // In f64: a huge world saturates a usize, whose square overflows
        // (a 2.7e23 m world in a sweep.json: the manifest fuzz target).
        let belief_cells = self.size_m / self.belief_cell_m;
        if belief_cells > MAX_GRID_SIDE as f64 {
            return Err(Invalid::new(
                "world.belief_cell_m",
                format!(
                    "gives {belief_cells:.0} belief cells a side; at most {MAX_GRID_SIDE} are supported"
                ),
            ));
        }
        let grid_cells = self.size_m / self.grid_cell_m;
        if grid_cells > MAX_GRID_SIDE as f64 {
            return Err(Invalid::new(
                "world.grid_cell_m",
                format!(
                    "gives {grid_cells:.0} grid cells a side; at most {MAX_GRID_SIDE} are supported"
                ),
            ));
        }
        for (key, n) in [
            ("world.belief_cell_m", belief_cells),
            ("world.grid_cell_m", grid_cells),
        ] {
            if (n - n.round()).abs() > 1e-9 {
                return Err(Invalid::new(key, "must divide world.size_m evenly"));
            }
        }
        Ok(())
    }

    /// Half-width of the free square inside the boundary walls, m.
    pub fn inner_half_m(&self) -> f64 {
        self.size_m / 2.0 - self.wall_thickness_m
    }

    /// Cells per side of the belief map.
    pub fn belief_side(&self) -> usize {
        (self.size_m / self.belief_cell_m).round() as usize
    }

    /// Cells per side of the obstacle grid.
    pub fn grid_side(&self) -> usize {
        (self.size_m / self.grid_cell_m).round() as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Found by the manifest fuzz target: the belief-cell count of a
    /// 2.7e23 m world overflowed a usize square (a panic with overflow
    /// checks, a wrapped and passed check without).
    #[test]
    fn a_huge_world_is_refused_by_its_size_or_its_belief_cell_count() {
        // A 2.7e23 m world in a sweep.json: the manifest fuzz target.
        let world = WorldConfig {
            size_m: 2.666_666_666_666_666_7e23,
            ..WorldConfig::default()
        };
        assert_eq!(world.validate().unwrap_err().key, "world.size_m");
        let world = WorldConfig {
            size_m: 9_000.0,
            ..WorldConfig::default()
        };
        let e = world.validate().unwrap_err();
        assert_eq!(e.key, "world.belief_cell_m", "{}", e.reason);
    }
}
