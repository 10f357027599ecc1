//! Frontier exploration: the frontier of hand-made beliefs, paths that stay
//! in the inflated free space and are shortest, determinism, its settings,
//! and the pocket map that only a planner with paths leaves.

use std::collections::BinaryHeap;
use std::path::Path;

use wtln::belief::BeliefMap;
use wtln::cells::CellSet;
use wtln::config::ExperimentConfig;
use wtln::control::MpcController;
use wtln::episode::{Episode, Status};
use wtln::geometry::{ConvexPolygon, Vec2};
use wtln::observation::{ActionGrid, MapExtras, PolicyObservation, Window};
use wtln::recommender::frontier::map::FrontierMap;
use wtln::recommender::frontier::GoalRule;
use wtln::recommender::{
    FrontierConfig, FrontierRecommender, PolicyObserver, ViewpointRecommender,
};
use wtln::world::{Scene, World};
use wtln::{generator, mapfile};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn pocket(cfg: &ExperimentConfig) -> Scene {
    mapfile::load(&root().join("scenarios/maps/pocket.toml"), cfg).unwrap()
}

fn clearance(cfg: &ExperimentConfig) -> f64 {
    cfg.robot.radius_m + cfg.mpc.safety_margin_m
}

/// Cell index of column `i`, row `j` of the 20 × 20 belief lattice.
fn cell(i: usize, j: usize) -> usize {
    j * 20 + i
}

/// `cells` measured empty `looks` times.
fn explore(
    world: &World,
    cfg: &ExperimentConfig,
    belief: &mut BeliefMap,
    cells: &CellSet,
    looks: usize,
) {
    for _ in 0..looks {
        belief.update(world, &cfg.sensor, cells, &[]);
    }
}

#[test]
fn the_frontier_of_a_hand_made_belief() {
    let cfg = ExperimentConfig::default();
    // A thin wall at x ∈ [−5.1, −4.9] from the bottom wall up to y = −0.3.
    let wall = ConvexPolygon::new(vec![
        Vec2::new(-5.1, -9.8),
        Vec2::new(-4.9, -9.8),
        Vec2::new(-4.9, -0.3),
        Vec2::new(-5.1, -0.3),
    ])
    .unwrap();
    let world = World::new(&cfg.world, vec![wall]);
    // Explored: the five left columns (x < −5) and the single cell (15, 15).
    let mut explored = CellSet::EMPTY;
    for j in 0..20 {
        for i in 0..5 {
            explored.insert(cell(i, j));
        }
    }
    explored.insert(cell(15, 15));
    assert!(explored.iter().all(|c| world.free_cells().contains(c)));
    let mut belief = BeliefMap::prior(400);
    // Four looks leave 0.092 bits: explored at 0.1 bits, not after three (0.22).
    explore(&world, &cfg, &mut belief, &explored, 3);
    let map = FrontierMap::new(&world, clearance(&cfg), &[0.1]);
    assert!(map.frontier(&belief).explored.is_empty());
    explore(&world, &cfg, &mut belief, &explored, 1);
    let set = map.frontier(&belief);
    assert_eq!(set.explored, explored);
    assert_eq!(
        set.unexplored.len(),
        world.free_cells().len() - explored.len()
    );
    // Column 5 borders the explored columns, but below the wall's top the
    // wall hides each neighbour; cell (5, 9) sees (4, 10) diagonally past
    // the wall's end. The single cell's eight neighbours form a ring.
    let strip: Vec<usize> = (9..20).map(|j| cell(5, j)).collect();
    let ring: Vec<usize> = [
        (14, 14),
        (15, 14),
        (16, 14),
        (14, 15),
        (16, 15),
        (14, 16),
        (15, 16),
        (16, 16),
    ]
    .iter()
    .map(|&(i, j)| cell(i, j))
    .collect();
    assert_eq!(set.clusters, vec![strip.clone(), ring.clone()]);
    let mut frontier = CellSet::EMPTY;
    for &c in strip.iter().chain(&ring) {
        frontier.insert(c);
    }
    assert_eq!(set.frontier, frontier);
    assert_eq!(set.pass, 0);
}

#[test]
fn passes_move_on_when_every_cell_is_explored() {
    let cfg = ExperimentConfig::default();
    let world = World::new(&cfg.world, vec![]);
    let map = FrontierMap::new(&world, clearance(&cfg), &[0.9, 0.1]);
    let mut belief = BeliefMap::prior(400);
    let left: CellSet = {
        let mut s = CellSet::EMPTY;
        (0..200).for_each(|c| s.insert(c));
        s
    };
    // One look at the lower half: explored in the first pass (0.81 ≤ 0.9 bits).
    explore(&world, &cfg, &mut belief, &left, 1);
    let first = map.frontier(&belief);
    assert_eq!((first.pass, first.explored.len()), (0, 200));
    assert_eq!(first.frontier.len(), 20, "the row above the half");
    // One look everywhere: the second pass, in which nothing is explored
    // yet, so there is no frontier.
    explore(&world, &cfg, &mut belief, world.free_cells(), 1);
    let second = map.frontier(&belief);
    assert_eq!(second.pass, 1);
    assert!(second.explored.is_empty() && second.frontier.is_empty() && second.clusters.is_empty());
    assert_eq!(second.unexplored, *world.free_cells());
}

/// Shortest path lengths from `start` over the passable grid cells with
/// the planner's step costs (1 and 1.4 cells) and no corner cutting, by an
/// independent Dijkstra; `None` where unreachable.
fn distances(world: &World, clearance_m: f64, start: usize) -> Vec<Option<f64>> {
    let g = world.grid();
    let (side, rows) = (g.lattice.width as isize, g.lattice.height as isize);
    let passable = |i: isize, j: isize| {
        i >= 0
            && j >= 0
            && i < side
            && j < rows
            && g.edf_values()[(j * side + i) as usize] as f64 >= clearance_m
    };
    let mut dist = vec![None; g.lattice.cells()];
    let mut heap = BinaryHeap::new();
    heap.push(std::cmp::Reverse((0u64, start)));
    while let Some(std::cmp::Reverse((d, u))) = heap.pop() {
        if dist[u].is_some() {
            continue;
        }
        dist[u] = Some(d as f64 * g.lattice.cell_m / 5.0);
        let (i, j) = ((u as isize) % side, (u as isize) / side);
        for di in -1..=1 {
            for dj in -1..=1 {
                let (a, b) = (i + di, j + dj);
                if (di, dj) == (0, 0) || !passable(a, b) || !passable(a, j) || !passable(i, b) {
                    continue;
                }
                let step = if di != 0 && dj != 0 { 7 } else { 5 };
                heap.push(std::cmp::Reverse((d + step, (b * side + a) as usize)));
            }
        }
    }
    dist
}

/// Runs frontier episodes and checks every `every`-th plan: the path is
/// 8-connected, stays in the inflated free space without cutting corners,
/// is a shortest path to a cell the goal cluster is looked at from, no
/// cluster is looked at from a nearer cell, and the reference lies on the
/// path within the lookahead with a clear straight line to it.
#[test]
fn paths_are_shortest_and_stay_in_the_inflated_free_space() {
    let cfg = ExperimentConfig::default();
    let fcfg = FrontierConfig::default();
    assert_eq!(fcfg.goal, GoalRule::Nearest);
    let c = clearance(&cfg);
    let view_m = fcfg.view_distance_m.min(cfg.sensor.range_m);
    let mut scenes = vec![pocket(&cfg)];
    scenes.extend((0..2).map(|m| generator::generate(&cfg, 2022, 3, m).unwrap()));
    let mut checked = 0;
    let mut turns = 0;
    for scene in &scenes {
        let world = &scene.world;
        let grid = world.grid();
        let side = grid.lattice.width;
        let mut goals = FrontierMap::new(world, c, &fcfg.explored_entropy_bits);
        let mut f = FrontierRecommender::new(fcfg.clone());
        f.reset(world, 0).unwrap();
        let mut mpc = MpcController::for_experiment(&cfg).unwrap();
        wtln::control::Controller::reset(&mut mpc, world, scene.start());
        let mut e = Episode::new(scene, &cfg, false);
        let mut step = 0;
        while e.status() == Status::Running && step < 120 {
            let reference = f.recommend(&e.context()).unwrap();
            let plan = f.last_plan().unwrap().clone();
            let position = e.state().position;
            if step % 6 == 0 {
                let label = format!("{} step {step}", scene.label);
                let k = plan.goal.unwrap_or_else(|| panic!("{label}: no goal"));
                let path = &plan.path;
                assert_eq!(
                    Some(path[0]),
                    grid.cell_of(position),
                    "{label}: starts at the robot"
                );
                let edf = |g: usize| grid.edf_values()[g] as f64;
                let start_passable = edf(path[0]) >= c;
                for w in path.windows(2) {
                    let (a, b) = (w[0], w[1]);
                    let (ai, aj, bi, bj) = (a % side, a / side, b % side, b / side);
                    assert!(
                        ai.abs_diff(bi) <= 1 && aj.abs_diff(bj) <= 1 && a != b,
                        "{label}: a step of one cell"
                    );
                    if edf(a) >= c {
                        assert!(
                            edf(b) >= c,
                            "{label}: leaves the inflated free space at {b}"
                        );
                        assert!(
                            edf(aj * side + bi) >= c && edf(bj * side + ai) >= c,
                            "{label}: cuts a corner at {a}"
                        );
                    } else {
                        assert!(edf(b) > edf(a), "{label}: climbs out of the clearance");
                    }
                }
                if start_passable {
                    assert!(path.iter().all(|&g| edf(g) >= c), "{label}");
                }
                let goal = *path.last().unwrap();
                let cluster = &plan.clusters[k];
                assert!(
                    cluster
                        .iter()
                        .any(|&b| goals.goal_cells(world, view_m, b).contains(&(goal as u32))),
                    "{label}: the path ends where the goal cluster is looked at from"
                );
                if start_passable {
                    let dist = distances(world, c, path[0]);
                    let d_goal = dist[goal].expect("reachable");
                    assert!(
                        (plan.path_length_m - d_goal).abs() < 1e-9,
                        "{label}: {} vs {d_goal}",
                        plan.path_length_m
                    );
                    let nearest = plan
                        .clusters
                        .iter()
                        .flatten()
                        .flat_map(|&b| goals.goal_cells(world, view_m, b).to_vec())
                        .filter_map(|g| dist[g as usize])
                        .fold(f64::INFINITY, f64::min);
                    assert!(
                        (nearest - d_goal).abs() < 1e-9,
                        "{label}: a nearer goal at {nearest} m"
                    );
                }
                // The reference: a path cell, or turned to at most
                // max_bearing_deg off the heading; within the lookahead,
                // in a clear straight line.
                assert_eq!(reference, plan.reference);
                let on_path = path.iter().any(|&g| grid.lattice.center(g) == reference);
                let off_heading = e.state().bearing_to(reference);
                let turned = off_heading.abs() <= fcfg.max_bearing_deg.to_radians() + 1e-9;
                assert!(
                    on_path || turned,
                    "{label}: the reference is neither a path cell nor turned"
                );
                turns += usize::from(!on_path);
                assert!((reference - position).norm() <= fcfg.lookahead_m + 1e-9);
                let floor = c.min(world.edf(position));
                let n = ((reference - position).norm() / 0.05).ceil() as usize;
                for s in 1..=n {
                    let p = position + (reference - position) * (s as f64 / n as f64);
                    assert!(
                        world.edf(p) >= floor,
                        "{label}: the line to the reference nears an obstacle at {p:?}"
                    );
                }
                checked += 1;
            }
            e.advance(reference, &mut mpc);
            step += 1;
        }
    }
    assert!(checked >= 40, "checked {checked} plans");
    assert!(
        turns < checked / 4,
        "{turns} of {checked} references turned"
    );
}

#[test]
fn the_recommender_is_deterministic_for_a_seed() {
    let cfg = ExperimentConfig::default();
    let scene = generator::generate(&cfg, 2022, 2, 5).unwrap();
    let references = |rule: GoalRule, seed: u64| {
        let mut f = FrontierRecommender::new(FrontierConfig {
            goal: rule,
            ..FrontierConfig::default()
        });
        f.reset(&scene.world, seed).unwrap();
        let mut mpc = MpcController::for_experiment(&cfg).unwrap();
        wtln::control::Controller::reset(&mut mpc, &scene.world, scene.start());
        let mut e = Episode::new(&scene, &cfg, false);
        let mut out = Vec::new();
        while e.status() == Status::Running && out.len() < 60 {
            let r = f.recommend(&e.context()).unwrap();
            out.push(r);
            e.advance(r, &mut mpc);
        }
        out
    };
    for rule in [GoalRule::Nearest, GoalRule::InformationPerMetre] {
        let a = references(rule, 11);
        assert_eq!(a, references(rule, 11), "{rule:?}: the same seed");
        // It draws nothing: another seed gives the same answers.
        assert_eq!(a, references(rule, 12), "{rule:?}: another seed");
        assert!(
            a.windows(2).any(|w| w[0] != w[1]),
            "{rule:?}: the robot is sent somewhere"
        );
    }
}

#[test]
fn the_shipped_settings_are_the_defaults_and_bad_ones_are_refused() {
    let shipped = FrontierConfig::load(&root().join("planners/frontier.toml")).unwrap();
    assert_eq!(shipped, FrontierConfig::default());
    let dir = std::env::temp_dir().join(format!("wtln-frontier-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (text, key) in [
        (
            "explored_entropy_bits = [0.9, 1.5]",
            "explored_entropy_bits[1]",
        ),
        ("explored_entropy_bits = []", "explored_entropy_bits"),
        ("lookahead_m = 0.0", "lookahead_m"),
        ("goal = \"farthest\"", "goal"),
    ] {
        let path = dir.join("frontier.toml");
        std::fs::write(&path, text).unwrap();
        let err = FrontierConfig::load(&path).unwrap_err().to_string();
        assert!(
            err.contains("frontier.toml") && err.contains(key),
            "{text}: {err}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The pocket map's only passable exit is too narrow for the paper's
/// planners' viewpoints to lead through: frontier exploration, which plans
/// a path, covers it; MCTS, greedy and the shipped learned policy time out.
#[test]
fn only_frontier_exploration_leaves_the_pocket() {
    let cfg = ExperimentConfig::default();
    let scene = pocket(&cfg);
    let files = wtln::planners::PlannerFiles::default();
    let run = |planner: &str| {
        wtln::planners::run_episode(planner, "mpc", &files, &scene, &cfg, false)
            .unwrap()
            .0
    };
    let frontier = run("frontier");
    assert!(
        frontier.outcome.succeeded() && frontier.min_clearance_m > 0.0,
        "frontier: {}",
        frontier.outcome_in_words()
    );
    let paper: &[&str] = if cfg!(feature = "learned") {
        &["mcts", "greedy", "learned"]
    } else {
        &["mcts", "greedy"]
    };
    for &planner in paper {
        let r = run(planner);
        assert!(
            r.outcome == wtln::episode::Outcome::TimedOut && r.entropy_ratio > 0.5,
            "{planner} was meant to stay in the pocket: {}, {:.0} % of the entropy left",
            r.outcome_in_words(),
            100.0 * r.entropy_ratio
        );
    }
}

/// The seeded pocket maps (`scenarios/pockets.toml`) hold the paper's
/// greedy planner as the hand-made pocket does, and frontier leaves them:
/// of the first eight maps without boxes, frontier covers every one and
/// greedy times out in at least three.
#[test]
fn frontier_leaves_the_seeded_pockets_that_hold_greedy() {
    let scenario = wtln::config::Scenario::load(&root().join("scenarios/pockets.toml")).unwrap();
    let cfg = &scenario.experiment;
    let files = wtln::planners::PlannerFiles::default();
    let mut held = 0;
    for map in 0..8 {
        let scene = generator::generate(cfg, scenario.seed, 0, map).unwrap();
        let run = |planner: &str| {
            wtln::planners::run_episode(planner, "mpc", &files, &scene, cfg, false)
                .unwrap()
                .0
        };
        let frontier = run("frontier");
        assert!(
            frontier.outcome.succeeded() && frontier.min_clearance_m > 0.0,
            "pocket map {map}: frontier {}",
            frontier.outcome_in_words()
        );
        if run("greedy").outcome == wtln::episode::Outcome::TimedOut {
            held += 1;
        }
    }
    assert!(held >= 3, "greedy held in {held} of 8 pockets");
}

/// Where the path leads back behind a robot at rest beside a wall, the
/// reference is turned to at most `max_bearing_deg` off its heading: with
/// the path's own reference the MPC's horizon is too short to turn the
/// robot, and it stayed there until the timeout (maps of seeds 9413 and
/// 2022, 1 and 3 obstacles). Without the turn, both time out.
#[test]
fn a_robot_at_a_wall_with_the_path_behind_it_turns_and_goes_on() {
    let cfg = ExperimentConfig::default();
    for (seed, obstacles, map) in [(9413, 1, 3), (2022, 3, 4)] {
        let scene = generator::generate(&cfg, seed, obstacles, map).unwrap();
        let run = |max_bearing_deg: f64| {
            let mut f = FrontierRecommender::new(FrontierConfig {
                max_bearing_deg,
                ..FrontierConfig::default()
            });
            f.reset(&scene.world, 1).unwrap();
            let mut mpc = MpcController::for_experiment(&cfg).unwrap();
            wtln::control::Controller::reset(&mut mpc, &scene.world, scene.start());
            let mut e = Episode::new(&scene, &cfg, false);
            while e.status() == Status::Running {
                let r = f.recommend(&e.context()).unwrap();
                e.advance(r, &mut mpc);
            }
            e.status()
        };
        let map = format!("seed {seed}, {obstacles} obstacles, map {map}");
        assert!(run(90.0).succeeded(), "{map}");
        assert_eq!(
            run(180.0),
            Status::Ended(wtln::episode::Outcome::TimedOut),
            "{map}: no turn"
        );
    }
}

/// Without extras the observer gives the paper's observation; with
/// them, its paper channels are the same and the path channels mark
/// exactly the cells of frontier's path, at both scales.
#[test]
fn the_path_channels_mark_frontiers_path_and_the_paper_channels_stay() {
    let cfg = ExperimentConfig::default();
    let side = cfg.world.belief_side();
    let extent = wtln::geometry::Aabb {
        min: Vec2::new(0.0, 0.0),
        max: Vec2::new(60.0, 20.0),
    };
    // A wall across the building with a door at its north end.
    let wall = ConvexPolygon::rectangle(Vec2::new(8.0, 8.0), 0.4, 16.0, 0.0);
    let scene = Scene {
        world: World::build(&cfg.world, extent, vec![wall]),
        starts: vec![wtln::robot::RobotState::at_rest(Vec2::new(4.0, 4.0), 0.0)],
        targets: vec![Vec2::new(1.0, 1.0)],
        obstacle_count: 0,
        map_index: 0,
        label: "test".into(),
    };
    let episode = Episode::new(&scene, &cfg, false);
    let ctx = episode.context();
    let grid = ActionGrid {
        points_per_side: 17,
    };
    let mut plain = PolicyObserver::new(MapExtras::default(), Some(grid));
    plain.reset(&scene.world).unwrap();
    let paper = plain.observe(&ctx).unwrap();
    assert_eq!(paper, ctx.policy_observation(Some(&grid)));

    let extras = MapExtras {
        context_factor: Some(4),
        frontier_path: true,
    };
    let mut observer = PolicyObserver::new(extras, Some(grid));
    observer.reset(&scene.world).unwrap();
    let obs = observer.observe(&ctx).unwrap();
    assert_eq!(obs.extra_maps.len(), 4 * side * side);
    assert_eq!(
        PolicyObservation {
            extra_maps: Vec::new(),
            ..obs.clone()
        },
        paper
    );
    // Frontier's own plan in the same situation.
    let mut frontier = FrontierRecommender::new(FrontierConfig::default());
    frontier.reset(&scene.world, 0).unwrap();
    frontier.recommend(&ctx).unwrap();
    let plan = frontier.last_plan().unwrap();
    assert!(plan.path.len() > 1, "frontier has somewhere to go");
    let window = Window::around(&scene.world, ctx.state.position, side);
    let grid_map = frontier.map().unwrap().grid();
    let mut fine = vec![0.0f32; side * side];
    for &g in &plan.path {
        let (r, c) = window.cell_of(&scene.world, grid_map.center(g));
        fine[r as usize * side + c as usize] = 1.0;
    }
    let path_fine = &obs.extra_maps[2 * side * side..3 * side * side];
    assert_eq!(path_fine, &fine[..]);
    let (r, c) = window.cell_of(&scene.world, ctx.state.position);
    assert_eq!(
        path_fine[r as usize * side + c as usize],
        1.0,
        "from the robot"
    );
    // The robot's coarse cell, and no more cells than the fine ones.
    let path_coarse = &obs.extra_maps[3 * side * side..];
    let offset = wtln::observation::context::coarse_offset(side, 4);
    let (cr, cc) = ((r - offset) / 4, (c - offset) / 4);
    assert_eq!(path_coarse[cr as usize * side + cc as usize], 1.0);
    let marked = |m: &[f32]| m.iter().filter(|&&v| v == 1.0).count();
    assert!(marked(path_coarse) >= 1 && marked(path_coarse) <= marked(path_fine));
}
