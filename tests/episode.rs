//! The episode loop: termination kinds, entropy, identical maps.

use wtln::config::ExperimentConfig;
use wtln::control::{Controller, MpcController, PursuitConfig, PursuitController};
use wtln::episode::{run_episode, Episode, Failure, Status};
use wtln::generator;
use wtln::geometry::{ConvexPolygon, Vec2};
use wtln::recommender::{GreedyConfig, GreedyRecommender, RandomRecommender, ViewpointRecommender};
use wtln::robot::RobotState;
use wtln::world::{Scene, World};

fn scene(
    cfg: &ExperimentConfig,
    obstacles: Vec<ConvexPolygon>,
    start: RobotState,
    targets: Vec<Vec2>,
) -> Scene {
    Scene {
        world: World::new(&cfg.world, obstacles),
        start,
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
    assert_eq!(o.status, Status::Failed(Failure::Collision));
    let r = e.record("pursuit-test", &[], c.stats());
    assert_eq!(r.failure, Failure::Collision);
    assert!(!r.success && r.completion_time_s.is_none() && r.min_clearance_m < 0.0);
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
        (r.failure, r.sim_time_s, r.policy_steps),
        (Failure::Timeout, 2.0, 4)
    );

    let mut cfg = ExperimentConfig::default();
    cfg.episode.coverage_beta = 0.0; // any information reaches the goal
    let mut mpc = MpcController::new(cfg.mpc.clone(), cfg.robot.clone()).unwrap();
    let (r, _) = run_episode(
        &generated,
        &cfg,
        &mut GreedyRecommender::new(GreedyConfig::default()),
        &mut mpc,
        false,
    )
    .unwrap();
    assert!(r.success && r.failure == Failure::None);
    assert_eq!((r.completion_time_s, r.policy_steps), (Some(0.5), 1));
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
    let mut mpc = MpcController::new(cfg.mpc.clone(), cfg.robot.clone()).unwrap();
    mpc.reset(&s.world, &s.start);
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
    let mut mpc = MpcController::new(cfg.mpc.clone(), cfg.robot.clone()).unwrap();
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
