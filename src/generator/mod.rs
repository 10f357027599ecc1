//! Random maps by the paper's rules (docs/experiment.md), or with the
//! robot in a walled pocket ([`pocket`], `[world.pocket]`). Map `i` of
//! obstacle count `n` is a pure function of (scenario seed, n, i): the
//! same map for every planner, run, thread count and machine.

pub mod pocket;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::{ExperimentConfig, StartRule};
use crate::geometry::{ConvexPolygon, Vec2};
use crate::robot::RobotState;
use crate::util::mix_seed;
use crate::world::{Scene, World};

/// The generator gave up: no observable map in the allowed number of draws.
#[derive(Debug, thiserror::Error)]
#[error("no observable map with {obstacles} obstacles after {draws} draws (map {index}); relax world.max_map_draws or the obstacle sizes")]
pub struct GenerationError {
    pub obstacles: usize,
    pub index: usize,
    pub draws: usize,
}

/// Seed of map `index` with `obstacles` obstacles in a scenario.
pub fn map_seed(scenario_seed: u64, obstacles: usize, index: usize) -> u64 {
    mix_seed(&[scenario_seed, obstacles as u64, index as u64])
}

/// Draws map `index` with `obstacles` obstacles.
pub fn generate(
    config: &ExperimentConfig,
    scenario_seed: u64,
    obstacles: usize,
    index: usize,
) -> Result<Scene, GenerationError> {
    if let Some(pocket) = &config.world.pocket {
        return pocket::generate(config, pocket, scenario_seed, obstacles, index);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(map_seed(scenario_seed, obstacles, index));
    let w = &config.world;
    for _ in 0..w.max_map_draws {
        let shapes: Vec<ConvexPolygon> = (0..obstacles)
            .map(|_| draw_obstacle(config, &mut rng))
            .collect();
        let world = World::new(w, shapes);
        let Some(start) = draw_spawn(config, &world, &mut rng) else {
            continue;
        };
        let label = || format!("random map {index} with {obstacles} obstacles");
        if let Some(scene) = complete(config, world, start, &mut rng, (obstacles, index), label) {
            return Ok(scene);
        }
    }
    Err(GenerationError {
        obstacles,
        index,
        draws: w.max_map_draws,
    })
}

/// The rest of a draw once its world and start are drawn: a heading, the
/// targets, and the check that every free cell is observable from where
/// the robot can go. `None` when the map is to be drawn again. `map` is
/// (obstacle count, index).
fn complete(
    config: &ExperimentConfig,
    world: World,
    start: Vec2,
    rng: &mut ChaCha8Rng,
    map: (usize, usize),
    label: impl FnOnce() -> String,
) -> Option<Scene> {
    let heading = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    let targets: Option<Vec<Vec2>> = (0..config.world.targets)
        .map(|_| draw_spawn(config, &world, rng))
        .collect();
    let targets = targets?;
    if world
        .first_unobservable_cell(start, &config.robot, &config.sensor)
        .is_some()
    {
        return None;
    }
    Some(Scene {
        world,
        starts: vec![RobotState::at_rest(start, heading)],
        targets,
        obstacle_count: map.0,
        map_index: map.1,
        label: label(),
    })
}

/// A team's starts could not be placed on a map.
#[derive(Debug, thiserror::Error)]
#[error("{label}: cannot place robot {robot} of {robots} at least {separation_m} m from the others in {draws} draws; lower team.start_separation_m or the team size")]
pub struct PlacementError {
    pub label: String,
    pub robot: usize,
    pub robots: usize,
    pub separation_m: f64,
    pub draws: usize,
}

/// The scene with a team of `robots`: robot 0 keeps the scene's start, and
/// each teammate is drawn as a start is (in the spawn square, clear of the
/// obstacles, every cell observable from it, a random heading) at least
/// `team.start_separation_m` from the robots placed before it; under the
/// `depot` start rule, also within `team.depot_radius_m` of robot 0. The draws
/// are seeded by the single-robot scene's content, so robot k starts in the
/// same place in every team larger than k, on random maps and map files
/// alike.
pub fn place_team(
    config: &ExperimentConfig,
    mut scene: Scene,
    robots: usize,
) -> Result<Scene, PlacementError> {
    scene.starts.truncate(1);
    let single = u64::from_str_radix(&scene.content_hash(), 16).expect("hash is hex");
    let mut rng = ChaCha8Rng::seed_from_u64(mix_seed(&[single, TEAM_STREAM]));
    let team = &config.team;
    for robot in 1..robots {
        let depot = scene.starts[0].position;
        let placed = (0..team.max_start_draws).find_map(|_| {
            let p = match team.start_rule {
                StartRule::Scattered => draw_spawn(config, &scene.world, &mut rng)?,
                StartRule::Depot => draw_near(config, &scene.world, depot, &mut rng)?,
            };
            let heading = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let apart = scene
                .starts
                .iter()
                .all(|s| (s.position - p).norm() >= team.start_separation_m);
            let observable = || {
                scene
                    .world
                    .first_unobservable_cell(p, &config.robot, &config.sensor)
                    .is_none()
            };
            (apart && observable()).then(|| RobotState::at_rest(p, heading))
        });
        let Some(start) = placed else {
            return Err(PlacementError {
                label: scene.label.clone(),
                robot,
                robots,
                separation_m: team.start_separation_m,
                draws: team.max_start_draws,
            });
        };
        scene.starts.push(start);
    }
    Ok(scene)
}

/// Mixed into the team's seed so that its draws are not the map's.
const TEAM_STREAM: u64 = 0x7465_616d; // "team"

/// A rectangle of integer width and height, turned by 0° or 90°, centred
/// uniformly so that it lies inside the world.
fn draw_obstacle(config: &ExperimentConfig, rng: &mut ChaCha8Rng) -> ConvexPolygon {
    let w = &config.world;
    let width = rng.random_range(w.obstacle_width_min_m..=w.obstacle_width_max_m) as f64;
    let height = rng.random_range(w.obstacle_height_min_m..=w.obstacle_height_max_m) as f64;
    let turned = rng.random_bool(0.5);
    let (ex, ey) = if turned {
        (height, width)
    } else {
        (width, height)
    };
    let h = w.size_m / 2.0;
    let cx = rng.random_range(-h + ex / 2.0..=h - ex / 2.0);
    let cy = rng.random_range(-h + ey / 2.0..=h - ey / 2.0);
    // A 90° turn is built axis-aligned with swapped sides, exactly.
    ConvexPolygon::rectangle(Vec2::new(cx, cy), ex, ey, 0.0)
}

/// A depot start: uniform in the disc of `team.depot_radius_m` around
/// `depot` and inside the spawn square, with the clearance of
/// [`draw_spawn`]; `None` when this draw misses.
fn draw_near(
    config: &ExperimentConfig,
    world: &World,
    depot: Vec2,
    rng: &mut ChaCha8Rng,
) -> Option<Vec2> {
    let r = config.team.depot_radius_m * rng.random::<f64>().sqrt();
    let a = rng.random_range(0.0..std::f64::consts::TAU);
    let p = depot + r * Vec2::new(a.cos(), a.sin());
    let e = config.world.spawn_half_extent_m;
    let grow = config.robot.radius_m + config.world.spawn_margin_m;
    let blocked = world
        .obstacles()
        .iter()
        .any(|o| o.aabb().grown(grow).contains(p));
    (p.x.abs() <= e && p.y.abs() <= e && !blocked).then_some(p)
}

/// A start or target position: uniform in the spawn square, redrawn while
/// inside an obstacle's bounding box grown by the robot radius plus margin.
/// `None` when no position is found (the map is then redrawn).
fn draw_spawn(config: &ExperimentConfig, world: &World, rng: &mut ChaCha8Rng) -> Option<Vec2> {
    const TRIES: usize = 1000;
    let e = config.world.spawn_half_extent_m;
    let grow = config.robot.radius_m + config.world.spawn_margin_m;
    (0..TRIES).find_map(|_| {
        let p = Vec2::new(rng.random_range(-e..=e), rng.random_range(-e..=e));
        let blocked = world
            .obstacles()
            .iter()
            .any(|o| o.aabb().grown(grow).contains(p));
        (!blocked).then_some(p)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depot_teams_start_around_robot_0_and_scattered_ones_do_not_move() {
        let scattered = ExperimentConfig::default();
        let mut depot = scattered.clone();
        depot.team.start_rule = StartRule::Depot;
        let mut spread = Vec::new();
        for i in 0..10 {
            let single = generate(&scattered, 2022, 2, i).unwrap();
            let a = place_team(&depot, single.clone(), 5).unwrap();
            let b = place_team(&scattered, single.clone(), 3).unwrap();
            assert_eq!(a.starts[0], single.starts[0]);
            for s in &a.starts {
                let d = (s.position - a.starts[0].position).norm();
                assert!(d <= depot.team.depot_radius_m + 1e-12, "map {i}: {d} m");
            }
            for (k, s) in a.starts.iter().enumerate() {
                for t in &a.starts[k + 1..] {
                    assert!((s.position - t.position).norm() >= depot.team.start_separation_m);
                }
            }
            spread.push(
                b.starts[1..]
                    .iter()
                    .map(|s| (s.position - b.starts[0].position).norm())
                    .fold(0.0, f64::max),
            );
        }
        // Scattered teammates are where they were before start rules existed: far apart.
        assert!(spread.iter().any(|&d| d > 2.0 * depot.team.depot_radius_m));
    }

    #[test]
    fn teams_keep_the_single_start_and_grow_by_one_robot_at_a_time() {
        let cfg = ExperimentConfig::default();
        let single = generate(&cfg, 2022, 2, 3).unwrap();
        let one = place_team(&cfg, single.clone(), 1).unwrap();
        assert_eq!(one.content_hash(), single.content_hash());
        let two = place_team(&cfg, single.clone(), 2).unwrap();
        let three = place_team(&cfg, single.clone(), 3).unwrap();
        assert_eq!(three.starts[..2], two.starts[..]);
        assert_eq!(three.start(), single.start());
        assert_ne!(two.content_hash(), single.content_hash());
        for (i, a) in three.starts.iter().enumerate() {
            for b in &three.starts[i + 1..] {
                assert!((a.position - b.position).norm() >= cfg.team.start_separation_m);
            }
        }
    }

    #[test]
    fn a_team_that_does_not_fit_is_refused_with_the_key_to_change() {
        let mut cfg = ExperimentConfig::default();
        cfg.team.start_separation_m = 30.0;
        let single = generate(&cfg, 2022, 1, 0).unwrap();
        let e = place_team(&cfg, single, 2).unwrap_err().to_string();
        assert!(
            e.contains("robot 1 of 2") && e.contains("team.start_separation_m"),
            "{e}"
        );
    }

    #[test]
    fn maps_are_pure_functions_of_their_seed() {
        let cfg = ExperimentConfig::default();
        let a = generate(&cfg, 2022, 2, 5).unwrap();
        let b = generate(&cfg, 2022, 2, 5).unwrap();
        let c = generate(&cfg, 2022, 2, 6).unwrap();
        assert_eq!(a.content_hash(), b.content_hash());
        assert_ne!(a.content_hash(), c.content_hash());
    }

    #[test]
    fn maps_obey_the_rules() {
        let cfg = ExperimentConfig::default();
        for n in 1..=3 {
            for i in 0..15 {
                let s = generate(&cfg, 7, n, i).unwrap();
                assert_eq!(s.world.obstacles().len(), n);
                for o in s.world.obstacles() {
                    let b = o.aabb();
                    let (sx, sy) = (b.max.x - b.min.x, b.max.y - b.min.y);
                    let (w, h) = if sx >= sy { (sx, sy) } else { (sy, sx) };
                    assert!(b.min.x >= -10.0 - 1e-9 && b.max.x <= 10.0 + 1e-9);
                    assert!(b.min.y >= -10.0 - 1e-9 && b.max.y <= 10.0 + 1e-9);
                    // width ∈ {3..14}, height ∈ {1..4}, sides integer
                    assert!((w - w.round()).abs() < 1e-9 && (h - h.round()).abs() < 1e-9);
                    assert!(
                        (3.0..=14.0).contains(&w) && (1.0..=4.0).contains(&h),
                        "{w} x {h}"
                    );
                }
                let grow = 0.5 + 0.2;
                for p in std::iter::once(&s.start().position).chain(&s.targets) {
                    assert!(p.x.abs() <= 8.2 && p.y.abs() <= 8.2);
                    assert!(s
                        .world
                        .obstacles()
                        .iter()
                        .all(|o| !o.aabb().grown(grow).contains(*p)));
                }
                assert_eq!(s.targets.len(), 3);
                assert!(
                    s.start().heading >= -std::f64::consts::PI
                        && s.start().heading < std::f64::consts::PI
                );
                assert_eq!(
                    s.world
                        .first_unobservable_cell(s.start().position, &cfg.robot, &cfg.sensor),
                    None
                );
            }
        }
    }
}
