//! The shared MPC: reaching references, never colliding, staying safe
//! with impossible references.

use wtln::config::ExperimentConfig;
use wtln::control::{Controller, MpcController};
use wtln::episode::{Episode, Status};
use wtln::generator;
use wtln::geometry::{ConvexPolygon, Vec2};
use wtln::robot::{self, RobotState};
use wtln::world::World;

use rand::{Rng, SeedableRng};

fn mpc(cfg: &ExperimentConfig) -> MpcController {
    MpcController::for_experiment(cfg).unwrap()
}

/// Drives with the MPC towards `reference` for `seconds`; returns the states.
fn drive(
    world: &World,
    cfg: &ExperimentConfig,
    start: RobotState,
    reference: Vec2,
    seconds: f64,
) -> (Vec<RobotState>, usize) {
    let mut c = mpc(cfg);
    c.reset(world, &start);
    let mut s = start;
    let mut states = vec![s];
    for _ in 0..(seconds / cfg.robot.dt_s) as usize {
        let u = c.control(world, &s, reference, &[]);
        s = robot::step(&cfg.robot, &s, u);
        states.push(s);
    }
    (states, c.stats().fallbacks)
}

#[test]
fn reaches_a_free_space_reference_quickly() {
    let cfg = ExperimentConfig::default();
    let world = World::new(&cfg.world, vec![]);
    for (reference, heading) in [
        (Vec2::new(3.0, 2.0), 0.0),
        (Vec2::new(-3.0, 0.5), 0.0),
        (Vec2::new(0.0, 4.0), 1.0),
    ] {
        let (states, fallbacks) = drive(
            &world,
            &cfg,
            RobotState::at_rest(Vec2::zeros(), heading),
            reference,
            8.0,
        );
        let arrival = states
            .iter()
            .position(|s| (s.position - reference).norm() < 0.3);
        let t = arrival.expect("reference reached") as f64 * cfg.robot.dt_s;
        // Straight-line bound: accelerate at 2 m/s² to 2 m/s, then cruise.
        let d = reference.norm();
        let bound = if d <= 1.0 {
            (d).sqrt()
        } else {
            1.0 + (d - 1.0) / 2.0
        };
        assert!(
            t <= bound + 2.5,
            "{reference:?}: {t:.1} s, straight-line bound {bound:.1} s"
        );
        assert_eq!(fallbacks, 0);
        let last = states.last().unwrap();
        assert!(
            (last.position - reference).norm() < 0.3,
            "settles near the reference"
        );
    }
}

#[test]
fn never_collides_on_random_maps_with_random_references() {
    let cfg = ExperimentConfig::default();
    let mut controller = mpc(&cfg);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    let mut worst = f64::INFINITY;
    for i in 0..200 {
        let scene = generator::generate(&cfg, 99, 1 + i % 3, i).unwrap();
        controller.reset(&scene.world, scene.start());
        let mut episode = Episode::new(&scene, &cfg, false);
        for _ in 0..16 {
            let p = episode.state().position;
            let reference = p + Vec2::new(rng.random_range(-4.0..4.0), rng.random_range(-4.0..4.0));
            if episode.advance(reference, &mut controller).status != Status::Running {
                break;
            }
        }
        let record = episode.record("random", &[], controller.stats());
        worst = worst.min(record.min_clearance_m);
        assert!(
            record.min_clearance_m >= 0.0,
            "map {i}: clearance {}",
            record.min_clearance_m
        );
    }
    assert!(
        worst < 0.5,
        "references should bring the robot near obstacles sometimes (closest {worst})"
    );
}

#[test]
fn impossible_references_leave_the_robot_safe_and_stopped() {
    let cfg = ExperimentConfig::default();
    let wall = ConvexPolygon::rectangle(Vec2::new(3.0, 0.0), 1.0, 6.0, 0.0);
    let world = World::new(&cfg.world, vec![wall]);
    for reference in [
        Vec2::new(3.0, 0.0),
        Vec2::new(-12.0, 0.5),
        Vec2::new(0.0, -11.0),
    ] {
        let start = RobotState::at_rest(Vec2::new(0.0, 0.0), 0.0);
        let (states, fallbacks) = drive(&world, &cfg, start, reference, 20.0);
        let min_clearance = states
            .iter()
            .map(|s| world.distance_to_obstacles(s.position) - cfg.robot.radius_m)
            .fold(f64::INFINITY, f64::min);
        assert!(
            min_clearance >= 0.0,
            "{reference:?}: clearance {min_clearance}"
        );
        let last = states.last().unwrap();
        assert!(
            last.speed < 0.2,
            "{reference:?}: still moving at {} m/s",
            last.speed
        );
        assert!(fallbacks <= 5, "{reference:?}: {fallbacks} fallbacks");
        let gap = world.distance_to_obstacles(last.position) - cfg.robot.radius_m;
        assert!(
            gap < 0.5,
            "{reference:?}: stopped {gap:.2} m from the obstacle, not near the reference"
        );
    }
}

/// Episodes of the table whose robot ended up to 0.8 mm inside the safety
/// margin before the first step was re-linearised around the plan (with
/// the unscaled cost, and with the default one): now the margin holds up
/// to the solver's tolerance.
#[test]
fn the_first_step_keeps_the_safety_margin() {
    let cfg = ExperimentConfig::default();
    let files = wtln::planners::PlannerFiles::default();
    let margin = cfg.mpc.safety_margin_m;
    let clearance = |cfg: &ExperimentConfig, obstacles: usize, map: usize| {
        let scene = generator::generate(cfg, 2022, obstacles, map).unwrap();
        let (record, _) =
            wtln::planners::run_episode("greedy", "mpc", &files, &scene, cfg, false).unwrap();
        record.min_clearance_m
    };
    for (obstacles, map) in [(2, 42), (2, 18), (1, 59), (3, 94)] {
        let c = clearance(&cfg, obstacles, map);
        assert!(
            c >= margin - 1e-5,
            "{obstacles} obstacles, map {map}: clearance {c} m under the {margin} m margin"
        );
    }
    // Without the refinement one of them breaks the margin by a third of a
    // millimetre, far beyond the solver's tolerance (the robot's references
    // reach the MPC as displacements since the environment core, which
    // moved the closest approach from map 59 of one obstacle to this one).
    let mut unrefined = cfg.clone();
    unrefined.mpc.margin_refinements = 0;
    let c = clearance(&unrefined, 3, 94);
    assert!(c < margin - 3e-4, "{c}");
}
