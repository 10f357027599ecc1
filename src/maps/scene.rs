//! Occupancy maps as scenes: the one door from a grid (a ROS map, a
//! generated floor plan) to a [`World`], and where robots and targets go
//! on it.
//!
//! What the robots must cover is the free space they can reach: an
//! occupancy map's free pixels include closed rooms and laser leaks
//! outside the walls, which no robot could ever see. Robot 0 starts where
//! the map says, or at a seeded draw in the largest region the robot disc
//! can move in; teammates follow the team's start rule; the cells to cover
//! are then those some reachable pose sees ([`World::restrict_to_seen_from`]),
//! and the targets lie in the reachable space.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::rectangles;
use super::{Occupancy, OccupancyGrid};
use crate::config::{ExperimentConfig, Invalid, StartRule, MAX_GRID_SIDE};
use crate::geometry::{ConvexPolygon, Vec2};
use crate::robot::RobotState;
use crate::util::mix_seed;
use crate::world::{Scene, World};

/// Mixed into a map's seed for its starts and targets.
const PLACEMENT_STREAM: u64 = 0x706c_6163; // "plac"

/// The world of an occupancy grid: resampled conservatively onto the
/// obstacle grid's cells, padded with unknown cells to whole belief cells
/// on the right and top (the world's frame is the map's), its blocked
/// cells merged into rectangles. `key` names the map in errors.
pub fn world_of(
    config: &ExperimentConfig,
    grid: &OccupancyGrid,
    key: &str,
) -> Result<World, Invalid> {
    let w = &config.world;
    let cell = w.grid_cell_m;
    let fine = if (grid.resolution_m - cell).abs() <= cell * 1e-9 {
        grid.clone()
    } else {
        grid.resample_conservative(cell)
    };
    let per_belief = (w.belief_cell_m / cell).round() as usize;
    let whole = |n: usize| n.div_ceil(per_belief) * per_belief;
    let (width, height) = (whole(fine.width), whole(fine.height));
    if width.max(height) > MAX_GRID_SIDE {
        return Err(Invalid::new(
            key,
            format!(
                "the map is {:.1} m × {:.1} m; at most {:.0} m a side is supported with world.grid_cell_m = {cell} m",
                fine.width as f64 * cell,
                fine.height as f64 * cell,
                MAX_GRID_SIDE as f64 * cell
            ),
        ));
    }
    let mut padded = OccupancyGrid::filled(fine.origin, cell, width, height, Occupancy::Unknown);
    for j in 0..fine.height {
        for i in 0..fine.width {
            padded.set(i, j, fine.get(i, j));
        }
    }
    let obstacles = rectangles::merge(&padded)
        .into_iter()
        .map(ConvexPolygon::from_aabb)
        .collect();
    Ok(World::build(w, padded.extent(), obstacles))
}

/// Places a team of `robots` and the targets on an occupancy world.
/// `start` is the map's own start for robot 0, if it lists one; `seed`
/// and `index` make the draws (the same for every planner).
pub fn place(
    config: &ExperimentConfig,
    mut world: World,
    start: Option<Vec2>,
    robots: usize,
    (seed, index): (u64, usize),
    label: String,
) -> Result<Scene, Invalid> {
    let radius = config.robot.radius_m;
    let clearance = radius + config.world.spawn_margin_m;
    let g = world.grid().lattice;
    let mut rng = ChaCha8Rng::seed_from_u64(mix_seed(&[seed, index as u64, PLACEMENT_STREAM]));
    let heading =
        |rng: &mut ChaCha8Rng| rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    let first = match start {
        Some(p) => {
            if !world.contains(p) || world.distance_to_obstacles(p) <= radius {
                return Err(Invalid::new(
                    "start",
                    format!("the robot disc (radius {radius} m) at ({:.2}, {:.2}) touches an obstacle or lies outside the map", p.x, p.y),
                ));
            }
            p
        }
        None => {
            let region = largest_region(&world, radius);
            let spawnable: Vec<usize> = region
                .into_iter()
                .filter(|&k| world.grid().edf_values()[k] as f64 > clearance)
                .collect();
            if spawnable.is_empty() {
                return Err(Invalid::new(
                    "map",
                    format!("no free space where the robot disc (radius {radius} m) fits: nothing is reachable"),
                ));
            }
            g.center(spawnable[rng.random_range(0..spawnable.len())])
        }
    };
    let reached = world.reachable_cells(first, radius);
    let spawnable: Vec<usize> = (0..g.cells())
        .filter(|&k| reached[k] && world.grid().edf_values()[k] as f64 > clearance)
        .collect();
    let mut starts = vec![RobotState::at_rest(first, heading(&mut rng))];
    let team = &config.team;
    for robot in 1..robots {
        let placed = (0..team.max_start_draws).find_map(|_| {
            let p = match team.start_rule {
                StartRule::Scattered => g.center(spawnable[rng.random_range(0..spawnable.len())]),
                StartRule::Depot => {
                    let r = team.depot_radius_m * rng.random::<f64>().sqrt();
                    let a = rng.random_range(0.0..std::f64::consts::TAU);
                    first + r * Vec2::new(a.cos(), a.sin())
                }
            };
            let h = heading(&mut rng);
            let inside = world.grid().cell_of(p).is_some_and(|k| reached[k]);
            let apart = starts
                .iter()
                .all(|s| (s.position - p).norm() >= team.start_separation_m);
            (inside && apart && world.distance_to_obstacles(p) > clearance)
                .then(|| RobotState::at_rest(p, h))
        });
        let Some(state) = placed else {
            return Err(Invalid::new(
                "team.start_separation_m",
                format!(
                    "cannot place robot {robot} of {robots} at least {} m from the others ({} start rule) in {} draws; lower it, raise team.depot_radius_m (depot), or place fewer robots",
                    team.start_separation_m,
                    team.start_rule.name(),
                    team.max_start_draws
                ),
            ));
        };
        starts.push(state);
    }
    // Every start lies in robot 0's region (checked as placed).
    world.restrict_to_seen_from(&reached, &config.sensor);
    if world.free_cells().is_empty() {
        return Err(Invalid::new(
            "map",
            "no belief cell is visible from where the robots can go",
        ));
    }
    let targets = (0..config.world.targets)
        .map(|_| g.center(spawnable[rng.random_range(0..spawnable.len())]))
        .collect();
    Ok(Scene {
        world,
        starts,
        targets,
        obstacle_count: 0,
        map_index: index,
        label,
    })
}

/// The grid cells of the largest region that the robot disc of `radius_m`
/// can move in (4-connected cells with the distance field above the
/// radius, as [`World::reachable_cells`]).
fn largest_region(world: &World, radius_m: f64) -> Vec<usize> {
    let g = world.grid();
    let cells = g.lattice.cells();
    let passable = |k: usize| g.edf_values()[k] as f64 > radius_m;
    let mut labelled = vec![false; cells];
    let mut best: Vec<usize> = Vec::new();
    let mut stack = Vec::new();
    for seed in 0..cells {
        if labelled[seed] || !passable(seed) {
            continue;
        }
        let mut region = vec![seed];
        labelled[seed] = true;
        stack.push(seed);
        while let Some(k) = stack.pop() {
            for n in g.lattice.neighbours4(k).into_iter().flatten() {
                if !labelled[n] && passable(n) {
                    labelled[n] = true;
                    region.push(n);
                    stack.push(n);
                }
            }
        }
        if region.len() > best.len() {
            best = region;
        }
    }
    best.sort_unstable();
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 30 m × 14 m building at 0.1 m: two rooms joined by a 1.2 m door,
    /// a closed room, and free pixels outside the outer wall (a laser
    /// leak), beside unknown space.
    fn building() -> OccupancyGrid {
        let mut g = OccupancyGrid::filled(Vec2::new(-5.0, 2.0), 0.1, 300, 140, Occupancy::Unknown);
        let mut fill = |i0: usize, i1: usize, j0: usize, j1: usize, o: Occupancy| {
            for j in j0..j1 {
                for i in i0..i1 {
                    g.set(i, j, o);
                }
            }
        };
        // Grid columns and rows (0.1 m from the origin): an outer wall
        // 0.2 m thick around columns 0–250, rows 0–120.
        fill(0, 250, 0, 120, Occupancy::Occupied);
        fill(2, 248, 2, 118, Occupancy::Free);
        // A wall at x = 5 m with a door from y = 7 m to 8.2 m.
        fill(100, 102, 2, 50, Occupancy::Occupied);
        fill(100, 102, 62, 118, Occupancy::Occupied);
        // A closed room, x ∈ [15, 19.8] m, y ∈ [2.2, 7] m.
        fill(200, 202, 2, 50, Occupancy::Occupied);
        fill(200, 248, 50, 52, Occupancy::Occupied);
        // The leak: free pixels beyond the right wall.
        fill(252, 290, 10, 60, Occupancy::Free);
        g
    }

    #[test]
    fn a_map_world_covers_what_its_robots_can_see_and_no_more() {
        let mut config = ExperimentConfig::default();
        config.team.start_rule = StartRule::Depot;
        let world = world_of(&config, &building(), "image").unwrap();
        // Padded to whole belief cells: 30 m × 14 m from the map's origin.
        assert_eq!(world.extent().min, Vec2::new(-5.0, 2.0));
        assert!((world.extent().max - Vec2::new(25.0, 16.0)).norm() < 1e-9);
        let free_before = world.free_cells().len();
        let scene = place(&config, world, None, 3, (7, 0), "building".into()).unwrap();
        let w = &scene.world;
        assert!(w.excluded_cells() > 0 && w.excluded_cells() < free_before);
        // Every start is in the two joined rooms, within the depot radius of robot 0.
        for s in &scene.starts {
            let p = s.position;
            assert!(p.x > -4.8 && p.x < 19.8 && p.y > 2.2 && p.y < 13.8, "{p:?}");
            assert!(!(p.x > 15.0 && p.y < 7.2), "in the closed room: {p:?}");
            assert!((p - scene.starts[0].position).norm() <= config.team.depot_radius_m + 1e-9);
        }
        let l = w.lattice();
        let covers = |x: f64, y: f64| w.free_cells().contains(l.cell_of(Vec2::new(x, y)).unwrap());
        assert!(covers(0.5, 4.5) && covers(9.5, 8.5), "both joined rooms");
        assert!(!covers(17.5, 4.5), "the closed room");
        assert!(!covers(22.5, 5.5), "the leak outside the wall");
        // Same seed, same scene; another draw, other starts.
        let again = place(
            &config,
            world_of(&config, &building(), "image").unwrap(),
            None,
            3,
            (7, 0),
            "b".into(),
        )
        .unwrap();
        assert_eq!(again.starts, scene.starts);
        let other = place(
            &config,
            world_of(&config, &building(), "image").unwrap(),
            None,
            3,
            (7, 1),
            "b".into(),
        )
        .unwrap();
        assert_ne!(other.starts[0], scene.starts[0]);
    }

    #[test]
    fn a_start_in_a_wall_or_a_map_without_room_is_refused() {
        let config = ExperimentConfig::default();
        let world = world_of(&config, &building(), "image").unwrap();
        let e = place(
            &config,
            world,
            Some(Vec2::new(5.05, 3.0)),
            1,
            (7, 0),
            "b".into(),
        )
        .unwrap_err();
        assert_eq!(e.key, "start");
        let solid = OccupancyGrid::filled(Vec2::zeros(), 0.1, 50, 50, Occupancy::Occupied);
        let world = world_of(&config, &solid, "image").unwrap();
        let e = place(&config, world, None, 1, (7, 0), "b".into()).unwrap_err();
        assert_eq!(e.key, "map");
        assert!(e.reason.contains("nothing is reachable"), "{}", e.reason);
    }
}
