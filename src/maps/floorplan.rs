//! Seeded floor plans of buildings, standing in for the HouseExpo dataset
//! (Li et al., IROS 2020; docs/floorplans.md): rooms and corridors from a
//! recursive partition of the building, joined by doors on a spanning
//! tree plus a few loops, furnished, on an occupancy grid.
//!
//! Plan `index` of a family is a pure function of (family seed, index), so
//! it does not depend on how many plans are drawn. Every plan is checked
//! before it is returned: the cells where the robot disc's centre fits form
//! one 4-connected region that reaches every free cell (the thresholds:
//! docs/floorplans.md, "What is guaranteed").
//!
//! Frame: the building's lower-left corner is the origin, x right, y up,
//! metres; the grid covers the building's rectangle exactly.

mod clearance;
mod furnish;
mod layout;
#[cfg(test)]
mod tests;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub use crate::config::floorplan::{
    FloorPlanConfig, MAX_BUILDING_SIDE_M, MAX_FURNITURE_PER_ROOM, MIN_GRID_CELL_M,
};

use crate::config::Invalid;
use crate::geometry::{Aabb, Vec2};
use crate::maps::{Occupancy, OccupancyGrid};
use crate::util::mix_seed;
use clearance::{Defect, Reach, Window};
use layout::{Kind, Layout, Rect};

/// A door of the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Door {
    /// The cells of the wall it opens, in the building's frame, m. The
    /// entrance door stays shut (the grid ends at the outer wall, so
    /// nothing lies beyond it): its box marks the outer wall cells it
    /// stands in, which stay occupied.
    pub opening: Aabb,
    /// Clear width, jamb to jamb, m.
    pub width_m: f64,
    pub entrance: bool,
}

/// A generated building.
#[derive(Debug, Clone)]
pub struct FloorPlan {
    /// At `grid_cell_m`, origin (0, 0) at the building's lower-left corner:
    /// walls and furniture occupied, rooms and corridors free, and the
    /// outside (the outer wall's far side and any cut-away corner)
    /// occupied. No cell is `Unknown`.
    pub grid: OccupancyGrid,
    /// A free point just inside the entrance door where the robot's disc
    /// clears every wall and piece of furniture (the team's depot), m.
    pub entrance: Vec2,
    /// Each room's clear interior, wall face to wall face, m.
    pub rooms: Vec<Aabb>,
    /// Each corridor's clear interior, m.
    pub corridors: Vec<Aabb>,
    /// The doors between spaces, then the entrance door.
    pub doors: Vec<Door>,
    /// The furniture kept, m.
    pub furniture: Vec<Aabb>,
}

/// A floor plan could not be made.
#[derive(Debug, thiserror::Error)]
pub enum FloorPlanError {
    #[error(transparent)]
    Invalid(#[from] Invalid),
    /// The final check failed: a bug of the generator, never a bad setting.
    #[error(
        "floor plan {index} of seed {seed}: {defect} near ({x_m:.2}, {y_m:.2}) m (a generator bug)"
    )]
    Unreachable {
        seed: u64,
        index: usize,
        defect: &'static str,
        x_m: f64,
        y_m: f64,
    },
}

/// Mixed into every plan's seed so that a family's plans do not share the
/// draws of the random maps of the same scenario seed.
const FLOORPLAN_STREAM: u64 = 0x0066_6c6f_6f72; // "floor"

/// Seed of plan `index` of a family.
pub fn plan_seed(seed: u64, index: usize) -> u64 {
    mix_seed(&[seed, FLOORPLAN_STREAM, index as u64])
}

/// Draws plan `index` of the family of `seed`.
pub fn generate(
    cfg: &FloorPlanConfig,
    seed: u64,
    index: usize,
) -> Result<FloorPlan, FloorPlanError> {
    let c = cfg.cells()?;
    let mut rng = ChaCha8Rng::seed_from_u64(plan_seed(seed, index));
    let layout = layout::draw(&c, &mut rng);
    let mut grid = raster(&layout, c.cell_m);
    let reach = Reach::new(c.robot_radius);
    let furniture = furnish::furnish(&mut grid, &layout, &c, reach, &mut rng);
    check_whole(&grid, &layout, reach).map_err(|(defect, i, j)| FloorPlanError::Unreachable {
        seed,
        index,
        defect,
        x_m: (i as f64 + 0.5) * c.cell_m,
        y_m: (j as f64 + 0.5) * c.cell_m,
    })?;
    let cell = c.cell_m;
    let spaces = |kind: Kind| -> Vec<Aabb> {
        layout
            .spaces
            .iter()
            .filter(|s| s.kind == kind)
            .map(|s| s.rect.aabb(cell))
            .collect()
    };
    let door = |o: &layout::Opening, entrance: bool| Door {
        opening: o.rect.aabb(cell),
        width_m: o.width() as f64 * cell,
        entrance,
    };
    let (ei, ej) = layout.entrance_cell;
    Ok(FloorPlan {
        entrance: Vec2::new((ei as f64 + 0.5) * cell, (ej as f64 + 0.5) * cell),
        rooms: spaces(Kind::Room),
        corridors: spaces(Kind::Corridor),
        doors: layout
            .doors
            .iter()
            .map(|d| door(d, false))
            .chain([door(&layout.entrance, true)])
            .collect(),
        furniture: furniture.iter().map(|r| r.aabb(cell)).collect(),
        grid,
    })
}

/// The layout drawn on a grid: everything occupied but the spaces and the
/// inner openings.
fn raster(layout: &Layout, cell_m: f64) -> OccupancyGrid {
    let mut grid = OccupancyGrid::filled(
        Vec2::zeros(),
        cell_m,
        layout.width,
        layout.height,
        Occupancy::Occupied,
    );
    let open = layout.spaces.iter().map(|s| &s.rect).chain(
        layout
            .doors
            .iter()
            .chain(&layout.junctions)
            .map(|o| &o.rect),
    );
    for r in open {
        furnish::paint(&mut grid, r, Occupancy::Free);
    }
    grid
}

/// The whole plan's check: one region of allowed centres holding the
/// entrance and every door's middle, reaching every free cell.
fn check_whole(
    grid: &OccupancyGrid,
    layout: &Layout,
    reach: Reach,
) -> Result<(), (&'static str, usize, usize)> {
    let all = Rect {
        x0: 0,
        y0: 0,
        x1: grid.width,
        y1: grid.height,
    };
    let window = Window::of_grid(grid, all, None);
    let anchors: Vec<usize> = std::iter::once(layout.entrance_cell)
        .chain(
            layout
                .doors
                .iter()
                .chain(&layout.junctions)
                .map(|d| d.middle()),
        )
        .map(|(i, j)| j * grid.width + i)
        .collect();
    window.check(&anchors, reach).map_err(|d| match d {
        Defect::Blocked(i, j) => (
            "the robot does not fit through a door or at the entrance",
            i,
            j,
        ),
        Defect::Split(i, j) => ("free space the robot reaches is split", i, j),
        Defect::Unreached(i, j) => ("a free cell lies out of the robot's reach", i, j),
    })
}
