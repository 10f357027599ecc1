//! The floor-plan generator's settings (`[floorplan]` of a scenario
//! family) and their checks.

use serde::{Deserialize, Serialize};

use super::{check, Invalid, MAX_GRID_SIDE};

/// Largest building side accepted, m: a 200 m building is already a large
/// office block; past it a mistyped size would only cost memory and time.
pub const MAX_BUILDING_SIDE_M: f64 = 200.0;

/// Most furniture pieces one room may ask for: each piece is a bounded
/// number of placement tries, so a huge count would stall generation.
pub const MAX_FURNITURE_PER_ROOM: usize = 16;

/// Finest grid accepted, m: finer than a centimetre is no use for a robot's
/// map, and the bound keeps every length below 20 000 cells.
pub const MIN_GRID_CELL_M: f64 = 0.01;

/// Slack of the metre-to-cell conversions, cells: 3.0 m / 0.1 m is
/// 29.999999999999996 in floating point and must count as 30 cells.
const CELL_ROUNDING: f64 = 1e-6;

/// How buildings are drawn. Lengths are in metres; every length is turned
/// into whole grid cells of `grid_cell_m` (minima rounded up, maxima down),
/// and the drawn plan keeps to the cell values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FloorPlanConfig {
    /// Cell side of the occupancy grid the plan is drawn on, m.
    pub grid_cell_m: f64,
    /// Range of the building's width (along x), drawn uniformly, m.
    pub building_width_min_m: f64,
    pub building_width_max_m: f64,
    /// Range of the building's height (along y), drawn uniformly, m.
    pub building_height_min_m: f64,
    pub building_height_max_m: f64,
    /// Thickness of the outer wall, which lies inside the building's
    /// rectangle, m.
    pub outer_wall_thickness_m: f64,
    /// Thickness of the walls between rooms and corridors, m.
    pub inner_wall_thickness_m: f64,
    /// Range of a room's clear side (wall face to wall face), m.
    pub room_side_min_m: f64,
    pub room_side_max_m: f64,
    /// A block of rooms longer than this is split across by a corridor, m:
    /// the spacing of the cross corridors.
    pub block_length_max_m: f64,
    /// A block of rooms whose shorter side is longer than this is split
    /// along its length by a corridor, m: rooms lie at most about two deep
    /// between corridors.
    pub block_depth_max_m: f64,
    /// Range of a corridor's clear width, m.
    pub corridor_width_min_m: f64,
    pub corridor_width_max_m: f64,
    /// Range of a door's clear width, m.
    pub door_width_min_m: f64,
    pub door_width_max_m: f64,
    /// Probability that two neighbouring spaces not joined by the spanning
    /// tree of doors get a door anyway (loops in the plan).
    pub loop_door_probability: f64,
    /// Probability that each corner room of the building is left out,
    /// making an L-, T- or U-shaped footprint (the corners become outside).
    pub corner_cut_probability: f64,
    /// Range of the number of furniture pieces asked for per room (pieces
    /// that do not fit are skipped).
    pub furniture_per_room_min: usize,
    pub furniture_per_room_max: usize,
    /// Range of a furniture piece's side, m (rectangles, axis-aligned).
    pub furniture_side_min_m: f64,
    pub furniture_side_max_m: f64,
    /// Furniture keeps out of a box this deep in front of each door (and
    /// as wide as the door plus the robot radius each side), m.
    pub door_clearance_m: f64,
    /// Radius of the robot disc that every free cell must be reachable by, m.
    pub robot_radius_m: f64,
}

impl Default for FloorPlanConfig {
    fn default() -> Self {
        Self {
            grid_cell_m: 0.1,
            building_width_min_m: 20.0,
            building_width_max_m: 60.0,
            building_height_min_m: 20.0,
            building_height_max_m: 60.0,
            outer_wall_thickness_m: 0.2,
            inner_wall_thickness_m: 0.2,
            room_side_min_m: 3.0,
            room_side_max_m: 8.0,
            block_length_max_m: 48.0,
            block_depth_max_m: 16.0,
            corridor_width_min_m: 1.5,
            corridor_width_max_m: 2.5,
            door_width_min_m: 0.9,
            door_width_max_m: 1.5,
            loop_door_probability: 0.15,
            corner_cut_probability: 0.25,
            furniture_per_room_min: 0,
            furniture_per_room_max: 3,
            furniture_side_min_m: 0.5,
            furniture_side_max_m: 2.0,
            door_clearance_m: 1.0,
            robot_radius_m: 0.2,
        }
    }
}

/// A `[min, max]` range in whole cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CellRange {
    pub min: usize,
    pub max: usize,
}

/// The settings as the generator uses them, lengths in whole grid cells;
/// only made by [`FloorPlanConfig::cells`], so every value has passed
/// validation.
#[derive(Debug, Clone)]
pub struct Cells {
    pub cell_m: f64,
    pub width: CellRange,
    pub height: CellRange,
    pub outer_wall: usize,
    pub inner_wall: usize,
    pub room: CellRange,
    pub block_length_max: usize,
    pub block_depth_max: usize,
    pub corridor: CellRange,
    pub door: CellRange,
    pub furniture_side: CellRange,
    pub door_clearance: usize,
    /// Narrowest gap the robot passes on the grid: its diameter plus one
    /// cell each side (see [`FloorPlanConfig::validate`]).
    pub passage: usize,
    /// The robot radius in cells (not rounded).
    pub robot_radius: f64,
    pub furniture_per_room: std::ops::RangeInclusive<usize>,
    pub loop_door_probability: f64,
    pub corner_cut_probability: f64,
}

impl FloorPlanConfig {
    /// Refuses, by key, every value the generator cannot honour or that
    /// would keep it from finishing.
    pub fn validate(&self) -> Result<(), Invalid> {
        self.cells().map(|_| ())
    }

    /// The validated settings in cells.
    pub fn cells(&self) -> Result<Cells, Invalid> {
        for (key, len) in self.lengths() {
            check::positive(key, len)?;
        }
        check::non_negative("floorplan.door_clearance_m", self.door_clearance_m)?;
        if self.grid_cell_m < MIN_GRID_CELL_M {
            return Err(Invalid::new(
                "floorplan.grid_cell_m",
                format!(
                    "must be at least {MIN_GRID_CELL_M} m, got {}",
                    self.grid_cell_m
                ),
            ));
        }
        let clearance = ("floorplan.door_clearance_m", self.door_clearance_m);
        for (key, len) in self.lengths().into_iter().chain([clearance]) {
            if len > MAX_BUILDING_SIDE_M {
                return Err(Invalid::new(
                    key,
                    format!("at most {MAX_BUILDING_SIDE_M} m (the largest building side) is supported, got {len}"),
                ));
            }
        }
        unit_interval(
            "floorplan.loop_door_probability",
            self.loop_door_probability,
        )?;
        unit_interval(
            "floorplan.corner_cut_probability",
            self.corner_cut_probability,
        )?;
        for (key, lo, hi) in [
            (
                "floorplan.building_width_max_m",
                self.building_width_min_m,
                self.building_width_max_m,
            ),
            (
                "floorplan.building_height_max_m",
                self.building_height_min_m,
                self.building_height_max_m,
            ),
            (
                "floorplan.room_side_max_m",
                self.room_side_min_m,
                self.room_side_max_m,
            ),
            (
                "floorplan.corridor_width_max_m",
                self.corridor_width_min_m,
                self.corridor_width_max_m,
            ),
            (
                "floorplan.door_width_max_m",
                self.door_width_min_m,
                self.door_width_max_m,
            ),
            (
                "floorplan.furniture_side_max_m",
                self.furniture_side_min_m,
                self.furniture_side_max_m,
            ),
            (
                "floorplan.furniture_per_room_max",
                self.furniture_per_room_min as f64,
                self.furniture_per_room_max as f64,
            ),
        ] {
            check::ordered(key, lo, hi)?;
        }
        let longest = self.building_width_max_m.max(self.building_height_max_m);
        let side_cells = cells_at_most(longest, self.grid_cell_m);
        if side_cells > MAX_GRID_SIDE {
            return Err(Invalid::new(
                "floorplan.grid_cell_m",
                format!(
                    "gives {side_cells} cells along the longest side; at most {MAX_GRID_SIDE} are supported"
                ),
            ));
        }
        if self.furniture_per_room_max > MAX_FURNITURE_PER_ROOM {
            return Err(Invalid::new(
                "floorplan.furniture_per_room_max",
                format!("at most {MAX_FURNITURE_PER_ROOM} pieces a room are supported"),
            ));
        }
        let cell = self.grid_cell_m;
        let range = |key_max: &str, lo: f64, hi: f64| -> Result<CellRange, Invalid> {
            let r = CellRange {
                min: cells_at_least(lo, cell),
                max: cells_at_most(hi, cell),
            };
            if r.min > r.max {
                return Err(Invalid::new(
                    key_max,
                    format!("the range holds no whole number of {cell} m grid cells"),
                ));
            }
            Ok(r)
        };
        let wall = |key: &str, t: f64| -> Result<usize, Invalid> {
            let n = (t / cell).round() as usize;
            if n == 0 {
                return Err(Invalid::new(
                    key,
                    format!("must be at least half a grid cell ({cell} m) to be drawn"),
                ));
            }
            Ok(n)
        };
        let c = Cells {
            cell_m: cell,
            width: range(
                "floorplan.building_width_max_m",
                self.building_width_min_m,
                self.building_width_max_m,
            )?,
            height: range(
                "floorplan.building_height_max_m",
                self.building_height_min_m,
                self.building_height_max_m,
            )?,
            outer_wall: wall(
                "floorplan.outer_wall_thickness_m",
                self.outer_wall_thickness_m,
            )?,
            inner_wall: wall(
                "floorplan.inner_wall_thickness_m",
                self.inner_wall_thickness_m,
            )?,
            room: range(
                "floorplan.room_side_max_m",
                self.room_side_min_m,
                self.room_side_max_m,
            )?,
            block_length_max: cells_at_most(self.block_length_max_m, cell),
            block_depth_max: cells_at_most(self.block_depth_max_m, cell),
            corridor: range(
                "floorplan.corridor_width_max_m",
                self.corridor_width_min_m,
                self.corridor_width_max_m,
            )?,
            door: range(
                "floorplan.door_width_max_m",
                self.door_width_min_m,
                self.door_width_max_m,
            )?,
            furniture_side: range(
                "floorplan.furniture_side_max_m",
                self.furniture_side_min_m,
                self.furniture_side_max_m,
            )?,
            door_clearance: cells_at_least(self.door_clearance_m, cell),
            passage: cells_at_least(2.0 * self.robot_radius_m, cell) + 2,
            robot_radius: self.robot_radius_m / cell,
            furniture_per_room: self.furniture_per_room_min..=self.furniture_per_room_max,
            loop_door_probability: self.loop_door_probability,
            corner_cut_probability: self.corner_cut_probability,
        };
        self.check_geometry(&c)?;
        Ok(c)
    }

    /// Every length that must be positive, by key, m.
    fn lengths(&self) -> [(&'static str, f64); 18] {
        [
            ("floorplan.grid_cell_m", self.grid_cell_m),
            ("floorplan.building_width_min_m", self.building_width_min_m),
            ("floorplan.building_width_max_m", self.building_width_max_m),
            (
                "floorplan.building_height_min_m",
                self.building_height_min_m,
            ),
            (
                "floorplan.building_height_max_m",
                self.building_height_max_m,
            ),
            (
                "floorplan.outer_wall_thickness_m",
                self.outer_wall_thickness_m,
            ),
            (
                "floorplan.inner_wall_thickness_m",
                self.inner_wall_thickness_m,
            ),
            ("floorplan.room_side_min_m", self.room_side_min_m),
            ("floorplan.room_side_max_m", self.room_side_max_m),
            ("floorplan.block_length_max_m", self.block_length_max_m),
            ("floorplan.block_depth_max_m", self.block_depth_max_m),
            ("floorplan.corridor_width_min_m", self.corridor_width_min_m),
            ("floorplan.corridor_width_max_m", self.corridor_width_max_m),
            ("floorplan.door_width_min_m", self.door_width_min_m),
            ("floorplan.door_width_max_m", self.door_width_max_m),
            ("floorplan.furniture_side_min_m", self.furniture_side_min_m),
            ("floorplan.furniture_side_max_m", self.furniture_side_max_m),
            ("floorplan.robot_radius_m", self.robot_radius_m),
        ]
    }

    /// The rules that keep the partition finite and every room reachable,
    /// checked in cells so that rounding cannot break them.
    fn check_geometry(&self, c: &Cells) -> Result<(), Invalid> {
        let t = c.inner_wall;
        let m = |n: usize| n as f64 * c.cell_m;
        // A door's centre cell clears its jambs by ⌊(d − 1)/2⌋ + ½ cells;
        // d ≥ 2r + 2 cells makes that at least r whatever r's fraction.
        for (key, narrowest) in [
            ("floorplan.door_width_min_m", c.door.min),
            ("floorplan.corridor_width_min_m", c.corridor.min),
        ] {
            if narrowest < c.passage {
                return Err(Invalid::new(
                    key,
                    format!(
                        "must be at least the robot's diameter plus two grid cells ({} m) for the robot to pass",
                        m(c.passage)
                    ),
                ));
            }
        }
        // Across every wall of the partition some pair of rooms shares at
        // least (room_min − wall)/2: a door and a wall-thick jamb each
        // side must fit there, or a room could be left without a door.
        if (c.room.min.saturating_sub(t)) / 2 < c.door.min + 2 * t {
            return Err(Invalid::new(
                "floorplan.room_side_min_m",
                format!(
                    "must be at least 2 × (door_width_min_m + 2 × inner_wall_thickness_m) + inner_wall_thickness_m ({} m), so that every room has room for a door",
                    m(2 * (c.door.min + 2 * t) + t)
                ),
            ));
        }
        // A room longer than the maximum is split in two rooms of at least
        // the minimum; otherwise the partition could not end.
        if c.room.max < 2 * c.room.min + t {
            return Err(Invalid::new(
                "floorplan.room_side_max_m",
                format!(
                    "must be at least 2 × room_side_min_m + inner_wall_thickness_m ({} m), so that a room too long can be split",
                    m(2 * c.room.min + t)
                ),
            ));
        }
        let corridor_block = 2 * c.room.min + 2 * t + c.corridor.max;
        if c.block_depth_max < corridor_block {
            return Err(Invalid::new(
                "floorplan.block_depth_max_m",
                format!(
                    "must be at least 2 × room_side_min_m + 2 × inner_wall_thickness_m + corridor_width_max_m ({} m), so that a corridor has rooms on both sides",
                    m(corridor_block)
                ),
            ));
        }
        if c.block_length_max < c.block_depth_max {
            return Err(Invalid::new(
                "floorplan.block_length_max_m",
                format!(
                    "must be at least block_depth_max_m ({} m)",
                    m(c.block_depth_max)
                ),
            ));
        }
        for (key, side) in [
            ("floorplan.building_width_min_m", c.width.min),
            ("floorplan.building_height_min_m", c.height.min),
        ] {
            if side < c.room.min + 2 * c.outer_wall {
                return Err(Invalid::new(
                    key,
                    format!(
                        "must hold one room inside the outer walls ({} m)",
                        m(c.room.min + 2 * c.outer_wall)
                    ),
                ));
            }
        }
        if c.furniture_side.max + c.passage > c.room.min {
            return Err(Invalid::new(
                "floorplan.furniture_side_max_m",
                format!(
                    "must leave the robot a passage beside it in the smallest room (at most {} m)",
                    m(c.room.min - c.passage)
                ),
            ));
        }
        if c.door_clearance + c.passage > c.room.min {
            return Err(Invalid::new(
                "floorplan.door_clearance_m",
                format!(
                    "must be at most room_side_min_m less the robot's passage ({} m)",
                    m(c.room.min - c.passage)
                ),
            ));
        }
        Ok(())
    }
}

/// In [0, 1].
fn unit_interval(key: &str, v: f64) -> Result<(), Invalid> {
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(Invalid::new(key, format!("must be in [0, 1], got {v}")))
    }
}

/// Fewest whole cells that cover `len_m`.
fn cells_at_least(len_m: f64, cell_m: f64) -> usize {
    (len_m / cell_m - CELL_ROUNDING).ceil().max(0.0) as usize
}

/// Most whole cells that fit in `len_m`.
fn cells_at_most(len_m: f64, cell_m: f64) -> usize {
    (len_m / cell_m + CELL_ROUNDING).floor().max(0.0) as usize
}
