//! The episode loop: termination kinds, entropy, identical maps.

use wtln::belief::{self, BeliefMap};
use wtln::config::PursuitConfig;
use wtln::config::{ExperimentConfig, SensorWindow};
use wtln::control::{ControlStats, Controller, MpcController, PursuitController, Teammate};
use wtln::episode::{run_episode, Episode, Outcome, Status};
use wtln::generator;
use wtln::geometry::{ConvexPolygon, Vec2};
use wtln::recommender::{GreedyConfig, GreedyRecommender, RandomRecommender, ViewpointRecommender};
use wtln::robot::{Input, RobotState};
use wtln::world::{Scene, World};
use wtln::{mapfile, sensing};

fn scene(
    cfg: &ExperimentConfig,
    obstacles: Vec<ConvexPolygon>,
    start: RobotState,
    targets: Vec<Vec2>,
) -> Scene {
    Scene {
        world: World::new(&cfg.world, obstacles),
        starts: vec![start],
        targets,
        obstacle_count: 1,
        map_index: 0,
        label: "test".into(),
    }
}

fn pursuit(cfg: &ExperimentConfig) -> PursuitController {
    PursuitController::new(PursuitConfig::default(), cfg.robot.clone())
}

#[test]
fn driving_into_an_obstacle_is_a_collision() {
    let cfg = ExperimentConfig::default();
    let s = scene(
        &cfg,
        vec![ConvexPolygon::rectangle(Vec2::new(3.0, 0.0), 1.0, 4.0, 0.0)],
        RobotState::at_rest(Vec2::zeros(), 0.0),
        vec![Vec2::new(-5.0, 5.0)],
    );
    let mut c = pursuit(&cfg);
    let mut e = Episode::new(&s, &cfg, false);
    let mut last = None;
    for _ in 0..20 {
        let o = e.advance(Vec2::new(4.0, 0.0), &mut c);
        last = Some(o);
        if o.status != Status::Running {
            break;
        }
    }
    let o = last.unwrap();
    assert_eq!(o.status, Status::Ended(Outcome::Collided));
    let r = e.record("pursuit-test", &[], c.stats());
    assert_eq!(r.outcome, Outcome::Collided);
    assert!(r.outcome.completion_time_s().is_none() && r.min_clearance_m < 0.0);
    // The collision step carries the extra penalty.
    let expected = cfg.reward.step_reward(o.information_nats, true);
    assert!(
        (o.reward - expected).abs() < 1e-12
            && o.reward < cfg.reward.step_reward(o.information_nats, false)
    );
}

#[test]
fn timeout_and_success() {
    let mut cfg = ExperimentConfig::default();
    cfg.episode.t_max_s = 2.0;
    let generated = generator::generate(&cfg, 2022, 1, 0).unwrap();
    let (r, _) = run_episode(
        &generated,
        &cfg,
        &mut RandomRecommender::default(),
        &mut pursuit(&cfg),
        false,
    )
    .unwrap();
    assert_eq!(
        (r.outcome, r.sim_time_s, r.policy_steps),
        (Outcome::TimedOut, 2.0, 4)
    );

    let mut cfg = ExperimentConfig::default();
    cfg.episode.coverage_beta = 0.0; // any information reaches the goal
    let mut mpc = MpcController::for_experiment(&cfg).unwrap();
    let (r, _) = run_episode(
        &generated,
        &cfg,
        &mut GreedyRecommender::new(GreedyConfig::default()),
        &mut mpc,
        false,
    )
    .unwrap();
    assert_eq!(
        (r.outcome, r.policy_steps),
        (
            Outcome::Succeeded {
                completion_time_s: 0.5
            },
            1
        )
    );
    assert!(r.entropy_ratio < 1.0);
}

#[test]
fn entropy_never_rises_without_evidence() {
    let cfg = ExperimentConfig::default();
    let g = generator::generate(&cfg, 2022, 2, 3).unwrap();
    // No targets: every measurement is negative evidence.
    let s = Scene {
        targets: vec![],
        ..g
    };
    let mut mpc = MpcController::for_experiment(&cfg).unwrap();
    mpc.reset(&s.world, s.start());
    let mut rec = RandomRecommender::default();
    rec.reset(&s.world, 3).unwrap();
    let mut e = Episode::new(&s, &cfg, false);
    let mut before = e.entropy_ratio();
    for _ in 0..40 {
        let reference = rec.recommend(&e.context()).unwrap();
        let o = e.advance(reference, &mut mpc);
        let now = e.entropy_ratio();
        assert!(now <= before + 1e-12, "entropy rose from {before} to {now}");
        assert!(
            o.information_nats > 0.0 && now < before,
            "a measurement of free cells always informs"
        );
        before = now;
        if o.status != Status::Running {
            break;
        }
    }
}

#[test]
fn every_planner_gets_the_same_map() {
    let cfg = ExperimentConfig::default();
    let a = generator::generate(&cfg, 2022, 3, 7).unwrap();
    let b = generator::generate(&cfg, 2022, 3, 7).unwrap();
    let mut mpc = MpcController::for_experiment(&cfg).unwrap();
    let (ra, _) =
        run_episode(&a, &cfg, &mut RandomRecommender::default(), &mut mpc, false).unwrap();
    let (rb, _) = run_episode(
        &b,
        &cfg,
        &mut GreedyRecommender::new(GreedyConfig::default()),
        &mut mpc,
        false,
    )
    .unwrap();
    assert_eq!(ra.map_hash, rb.map_hash);
    assert_eq!(ra.map_hash, a.content_hash());
    assert!(ra.min_clearance_m >= 0.0 && rb.min_clearance_m >= 0.0);
}

/// Holds the robot where it is (at rest it stays put).
struct Hold;

impl Controller for Hold {
    fn reset(&mut self, _world: &World, _state: &RobotState) {}
    fn control(
        &mut self,
        _world: &World,
        _state: &RobotState,
        _reference: Vec2,
        _teammates: &[Teammate<'_>],
    ) -> Input {
        Input::default()
    }
    fn plan(&self) -> &[Vec2] {
        &[]
    }
    fn stats(&self) -> ControlStats {
        ControlStats::default()
    }
}

#[test]
fn the_start_view_is_measured_once_and_not_paid() {
    let cfg = ExperimentConfig::default();
    let start = Vec2::new(-2.0, 1.0);
    // One target in range of the start, so the start measurement is mixed evidence.
    let s = scene(
        &cfg,
        vec![ConvexPolygon::rectangle(Vec2::new(3.0, 0.0), 1.0, 4.0, 0.0)],
        RobotState::at_rest(start, 0.0),
        vec![Vec2::new(-1.0, 2.0), Vec2::new(6.0, -7.0)],
    );
    let visible = sensing::visible_cells(&s.world, &cfg.sensor, start);
    let detected = sensing::detected_targets(&cfg.sensor, start, &s.targets);
    assert_eq!(detected.len(), 1);
    let mut once = BeliefMap::prior(s.world.lattice().cells());
    once.update(&s.world, &cfg.sensor, &visible, &detected);

    let mut e = Episode::new(&s, &cfg, false);
    // Exactly one measurement at the start: a second would move the log-odds further.
    assert_eq!(e.belief(), &once);
    assert!(e.entropy_ratio() < 1.0);
    // Recommenders see the measured belief and its information map.
    let ctx = e.context();
    assert_eq!(ctx.belief, &once);
    assert_eq!(ctx.information, &once.information_map(&cfg.sensor)[..]);
    assert_eq!(ctx.policy_step, 0);

    // Standing still, step 1 pays only what a second look at the same cells
    // is worth, not the start view.
    let prior_view = visible.len() as f64 * belief::mutual_information(0.0, &cfg.sensor);
    let second_look = visible.sum_over(&once.information_map(&cfg.sensor));
    let o = e.advance(start, &mut Hold);
    assert_eq!(e.state().position, start);
    assert!((o.information_nats - second_look).abs() < 1e-12);
    assert!(
        o.information_nats < prior_view - 1.0,
        "{o:?} vs {prior_view}"
    );
    let r = e.record("hold-test", &[], ControlStats::default());
    assert!((r.reward - cfg.reward.step_reward(second_look, false)).abs() < 1e-12);
}

/// Writes a map file and loads it as a user's `--map-file` would.
fn load_map(text: &str, cfg: &ExperimentConfig) -> Scene {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("map.toml");
    std::fs::write(&path, text).unwrap();
    mapfile::load(&path, cfg).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn maps_with_edges_on_half_metre_lines_load_and_are_completed() {
    let cfg = ExperimentConfig::default();
    let pillars = r#"
        name = "pillars on integer centres"
        targets = [[4.0, 4.5], [-6.5, -3.0], [7.2, -6.1]]
        [start]
        position = [-7.0, 7.0]
        [[obstacles]]
        center = [-3.0, 2.0]
        size = [1.0, 1.0]
        [[obstacles]]
        center = [2.0, 3.0]
        size = [1.0, 1.0]
        [[obstacles]]
        center = [0.0, -4.0]
        size = [1.0, 1.0]
        [[obstacles]]
        center = [5.0, -1.0]
        size = [1.0, 1.0]
    "#;
    // Walls 0.5 m thick: one with an edge on a cell-centre line (y = 3.5), one
    // with an edge 0.05 m off it (y = 3.55), one on x = −2.5.
    let walls = r#"
        name = "walls on and near half-metre lines"
        targets = [[4.0, 6.0], [-6.0, -6.0], [6.0, -2.0]]
        [start]
        position = [-7.0, 0.0]
        [[obstacles]]
        center = [5.0, 3.75]
        size = [6.0, 0.5]
        [[obstacles]]
        center = [-5.0, 3.8]
        size = [4.0, 0.5]
        [[obstacles]]
        center = [-2.25, -4.0]
        size = [0.5, 6.0]
    "#;
    for text in [pillars, walls] {
        let s = load_map(text, &cfg);
        let w = &s.world;
        // No free cell has its centre on or inside an obstacle edge.
        for c in w.free_cells().iter() {
            assert!(w.distance_to_obstacles(w.lattice().center(c)) > 0.0);
        }
        let mut mpc = MpcController::for_experiment(&cfg).unwrap();
        let mut greedy = GreedyRecommender::new(GreedyConfig::default());
        let (r, _) = run_episode(&s, &cfg, &mut greedy, &mut mpc, false).unwrap();
        assert!(r.outcome.succeeded(), "{}: {r:?}", s.label);
        assert!(r.min_clearance_m >= 0.0);
    }
    // The pillars' corners lie on cell centres: those cells are not free.
    let s = load_map(pillars, &cfg);
    let corner = s.world.lattice().cell_of(Vec2::new(2.5, 3.5)).unwrap();
    assert!(!s.world.free_cells().contains(corner));
}

#[test]
fn the_shipped_scenarios_and_maps_load() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let paper = wtln::config::Scenario::load(&root.join("paper.toml")).unwrap();
    let window = wtln::config::Scenario::load(&root.join("paper_2021_window.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(paper.experiment.sensor.window, SensorWindow::Disc);
    assert_eq!(window.experiment.sensor.window, SensorWindow::Original2021);
    // Same maps: only the sensor window differs.
    assert_eq!(
        (paper.seed, paper.maps_per_count),
        (window.seed, window.maps_per_count)
    );
    let cfg = ExperimentConfig::default();
    for path in shape_maps(&root.join("maps")) {
        mapfile::load(&path, &cfg).unwrap_or_else(|e| panic!("{e}"));
    }
}

/// The hand-made TOML maps of a folder (its `ros/` folder holds occupancy maps).
fn shape_maps(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut maps: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    maps.sort();
    assert!(!maps.is_empty(), "no maps in {}", dir.display());
    maps
}

/// The structured maps are solvable: MCTS, greedy, the shipped learned
/// policy and frontier exploration reach the coverage goal on each, with
/// the MPC, without touching anything (none of them is a training map).
/// One exception, on purpose: `pocket.toml` is made to defeat the paper's
/// planners (they time out in it), so there only frontier exploration is
/// checked here; `frontier::only_frontier_exploration_leaves_the_pocket`
/// checks both sides.
#[test]
fn every_planner_covers_every_shipped_map() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/maps");
    let cfg = ExperimentConfig::default();
    let files = wtln::planners::PlannerFiles::default();
    let planners: &[&str] = if cfg!(feature = "learned") {
        &["mcts", "greedy", "learned", "frontier"]
    } else {
        &["mcts", "greedy", "frontier"]
    };
    const BEYOND_THE_PAPERS_PLANNERS: &str = "pocket.toml";
    for path in shape_maps(&root) {
        let scene = mapfile::load(&path, &cfg).unwrap();
        let only_frontier = path
            .file_name()
            .is_some_and(|f| f == BEYOND_THE_PAPERS_PLANNERS);
        for &planner in planners {
            if only_frontier && planner != "frontier" {
                continue;
            }
            let (r, _) =
                wtln::planners::run_episode(planner, "mpc", &files, &scene, &cfg, false).unwrap();
            assert!(
                r.outcome.succeeded() && r.min_clearance_m > 0.0,
                "{planner} on {}: {}",
                scene.label,
                r.outcome_in_words()
            );
        }
    }
}
