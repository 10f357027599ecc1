//! One recommender call at paper settings (frontier exploration at its
//! shipped defaults), and one MPC step, on typical states: the robot
//! part-way through a greedy episode on the scenario's maps.

mod common;

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use std::time::Instant;
use wtln::config::{ExperimentConfig, MpcConfig};
use wtln::control::{Controller, MpcController, Teammate};
use wtln::episode::Episode;
use wtln::generator;
use wtln::geometry::Vec2;
use wtln::recommender::{GreedyConfig, GreedyRecommender, ViewpointRecommender};
use wtln::robot::RobotState;
use wtln::world::Scene;

fn recommenders(c: &mut Criterion) {
    let cfg = ExperimentConfig::default();
    let mut mpc = MpcController::for_experiment(&cfg).unwrap();
    for n in 1..=3 {
        let scenes: Vec<Scene> = (0..4)
            .map(|i| generator::generate(&cfg, 2022, n, i).unwrap())
            .collect();
        let episodes: Vec<Episode> = scenes
            .iter()
            .map(|s| common::part_way(s, &cfg, 20, &mut mpc))
            .collect();
        c.bench_function(&format!("greedy/{n}_obstacles"), |b| {
            let mut g = GreedyRecommender::new(GreedyConfig::default());
            g.reset(&scenes[0].world, 1).unwrap();
            let mut k = 0;
            b.iter(|| {
                k += 1;
                black_box(
                    g.recommend(&episodes[k % episodes.len()].context())
                        .unwrap(),
                )
            })
        });
        let mut trees = common::trees(&scenes);
        c.bench_function(&format!("mcts/{n}_obstacles"), |b| {
            let mut k = 0;
            b.iter(|| {
                k += 1;
                let i = k % episodes.len();
                black_box(trees[i].recommend(&episodes[i].context()).unwrap())
            })
        });
        let mut explorers = common::explorers(&scenes, &episodes);
        c.bench_function(&format!("frontier/{n}_obstacles"), |b| {
            let mut k = 0;
            b.iter(|| {
                k += 1;
                let i = k % episodes.len();
                black_box(explorers[i].recommend(&episodes[i].context()).unwrap())
            })
        });
    }
}

/// What a controller was asked at one step: state, reference, and each
/// teammate's position and plan.
type Asked = (RobotState, Vec2, Vec<(Vec2, Vec<Vec2>)>);

/// A controller that logs what it was asked before the MPC answers.
struct Recorder {
    mpc: MpcController,
    log: Vec<Asked>,
}

impl Controller for Recorder {
    fn reset(&mut self, world: &wtln::world::World, state: &RobotState) {
        self.mpc.reset(world, state)
    }
    fn control(
        &mut self,
        world: &wtln::world::World,
        state: &RobotState,
        reference: Vec2,
        teammates: &[Teammate<'_>],
    ) -> wtln::robot::Input {
        let seen = teammates
            .iter()
            .map(|t| (t.position, t.plan.to_vec()))
            .collect();
        self.log.push((*state, reference, seen));
        self.mpc.control(world, state, reference, teammates)
    }
    fn plan(&self) -> &[Vec2] {
        self.mpc.plan()
    }
    fn stats(&self) -> wtln::control::ControlStats {
        self.mpc.stats()
    }
}

/// States and references along greedy episodes on `scenes`, every 0.1 s.
fn mpc_trajectory(cfg: &ExperimentConfig, scenes: &[Scene]) -> Vec<(usize, RobotState, Vec2)> {
    let mut out = Vec::new();
    for (i, scene) in scenes.iter().enumerate() {
        let mut rec = Recorder {
            mpc: MpcController::for_experiment(cfg).unwrap(),
            log: Vec::new(),
        };
        let mut g = GreedyRecommender::new(GreedyConfig::default());
        wtln::episode::run_episode(scene, cfg, &mut g, &mut rec, false).unwrap();
        out.extend(rec.log.into_iter().map(|(s, r, _)| (i, s, r)));
    }
    out
}

/// What robot 0's controller was asked along sequential-greedy episodes
/// of teams of three on `scenes`, every 0.1 s.
fn team_mpc_trajectory(cfg: &ExperimentConfig, scenes: &[Scene]) -> Vec<(usize, Asked)> {
    let mut out = Vec::new();
    for (i, scene) in scenes.iter().enumerate() {
        let scene = generator::place_team(cfg, scene.clone(), 3).unwrap();
        let mut rec = Recorder {
            mpc: MpcController::for_experiment(cfg).unwrap(),
            log: Vec::new(),
        };
        let mut others: Vec<MpcController> = (0..2)
            .map(|_| MpcController::for_experiment(cfg).unwrap())
            .collect();
        let mut greedy: Vec<GreedyRecommender> = (0..3)
            .map(|_| GreedyRecommender::new(GreedyConfig::default()))
            .collect();
        let mut recommenders: Vec<&mut dyn ViewpointRecommender> = greedy
            .iter_mut()
            .map(|g| g as &mut dyn ViewpointRecommender)
            .collect();
        let (o1, o2) = others.split_at_mut(1);
        let mut controllers: Vec<&mut dyn Controller> = vec![&mut rec, &mut o1[0], &mut o2[0]];
        wtln::episode::run_team_episode(&scene, cfg, &mut recommenders, &mut controllers, false)
            .unwrap();
        out.extend(rec.log.into_iter().map(|a| (i, a)));
    }
    out
}

/// The MPC formulations compared: the paper's one stage per step, the
/// default with the cost unscaled (as before `mpc.objective_scale`), and
/// the shipped default.
fn mpc_variants(cfg: &ExperimentConfig) -> Vec<(&'static str, MpcConfig)> {
    let paper = MpcConfig {
        stage_steps: vec![1; cfg.mpc.horizon_steps],
        ..cfg.mpc.clone()
    };
    let unscaled = MpcConfig {
        objective_scale: 1.0,
        ..cfg.mpc.clone()
    };
    vec![
        ("one_stage_per_step", paper),
        ("unscaled_cost", unscaled),
        ("default", cfg.mpc.clone()),
    ]
}

/// Replays the same recorded states in order (warm plans) through each MPC
/// variant: prints step-time percentiles and solver counters, then benches.
fn bench_mpc_states(c: &mut Criterion, name: &str, cfg: &ExperimentConfig, scenes: &[Scene]) {
    let samples = mpc_trajectory(cfg, scenes);
    for (variant, mpc_cfg) in mpc_variants(cfg) {
        let mut mpc = MpcController::new(mpc_cfg, cfg.robot.clone()).unwrap();
        let mut times: Vec<f64> = samples
            .iter()
            .map(|(i, s, r)| {
                let t = Instant::now();
                black_box(mpc.control(&scenes[*i].world, s, *r, &[]));
                t.elapsed().as_secs_f64()
            })
            .collect();
        times.sort_by(f64::total_cmp);
        let pct = |q: f64| times[((times.len() - 1) as f64 * q) as usize] * 1e3;
        let stats = mpc.stats();
        eprintln!(
            "mpc_step/{name}/{variant} over {} states: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms; \
             {:.2} QPs per step, {:.1} interior-point iterations per QP, {} fallbacks",
            times.len(),
            pct(0.5),
            pct(0.99),
            pct(1.0),
            stats.qp_solves as f64 / stats.solves as f64,
            stats.mean_solver_iterations(),
            stats.fallbacks
        );
        c.bench_function(&format!("mpc_step/{name}/{variant}"), |b| {
            let mut k = 0;
            b.iter(|| {
                let (i, s, r) = &samples[k % samples.len()];
                k += 1;
                black_box(mpc.control(&scenes[*i].world, s, *r, &[]))
            })
        });
    }
}

/// The default MPC on the states robot 0 of a team of three went
/// through, replayed in order, keeping clear of none, one and both of its
/// teammates as they were then: what a teammate costs a step.
fn mpc_team_step(c: &mut Criterion) {
    let cfg = ExperimentConfig::default();
    let scenes: Vec<Scene> = (1..=3)
        .flat_map(|n| (0..2).map(move |i| (n, i)))
        .map(|(n, i)| generator::generate(&cfg, 2022, n, i).unwrap())
        .collect();
    let samples = team_mpc_trajectory(&cfg, &scenes);
    let radius_m = cfg.robot.radius_m;
    for teammates in 0..=2 {
        let mut mpc = MpcController::for_experiment(&cfg).unwrap();
        let mut k = 0;
        c.bench_function(&format!("mpc_team_step/{teammates}_teammates"), |b| {
            b.iter(|| {
                let (i, (s, r, seen)) = &samples[k % samples.len()];
                k += 1;
                let others: Vec<Teammate<'_>> = seen[..teammates]
                    .iter()
                    .map(|(position, plan)| Teammate {
                        position: *position,
                        plan,
                        radius_m,
                        braking_mps2: 0.0,
                    })
                    .collect();
                black_box(mpc.control(&scenes[*i].world, s, *r, &others))
            })
        });
    }
}

/// MPC steps along greedy episodes (driven by the default MPC): 4 random
/// maps per obstacle count, and the hand-made narrow passage (a 1.6 m gap),
/// where constraints bind most.
fn mpc_step(c: &mut Criterion) {
    let cfg = ExperimentConfig::default();
    for n in 1..=3 {
        let scenes: Vec<Scene> = (0..4)
            .map(|i| generator::generate(&cfg, 2022, n, i).unwrap())
            .collect();
        bench_mpc_states(c, &format!("{n}_obstacles"), &cfg, &scenes);
    }
    let passage =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/maps/narrow_passage.toml");
    let scene = wtln::mapfile::load(&passage, &cfg).unwrap();
    bench_mpc_states(c, "narrow_passage", &cfg, &[scene]);
}

/// A whole sequential-greedy episode with the MPC, for a single robot and
/// for teams of two and three on the same map (1 obstacle, map 0).
fn team_episode(c: &mut Criterion) {
    let cfg = ExperimentConfig::default();
    let single = generator::generate(&cfg, 2022, 1, 0).unwrap();
    let files = wtln::planners::PlannerFiles::built_in().unwrap();
    let mut group = c.benchmark_group("team_episode");
    group.sample_size(10);
    for robots in 1..=3 {
        let scene = generator::place_team(&cfg, single.clone(), robots).unwrap();
        group.bench_function(format!("greedy_{robots}_robots"), |b| {
            b.iter(|| {
                black_box(
                    wtln::planners::run_episode("greedy", "mpc", &files, &scene, &cfg, false)
                        .unwrap(),
                )
            })
        });
    }
    group.finish();
}

/// One policy step's decisions of a team of three at the start of map 1 of
/// 2 obstacles: every robot's call, Dec-MCTS's exchange rounds included
/// (the messages of the step before in place), beside independent MCTS.
/// A robot's call is a third of it.
fn team_decide(c: &mut Criterion) {
    let cfg = ExperimentConfig::default();
    let single = generator::generate(&cfg, 2022, 2, 1).unwrap();
    let scene = generator::place_team(&cfg, single, 3).unwrap();
    let files = wtln::planners::PlannerFiles::built_in().unwrap();
    let mut episode = Episode::new(&scene, &cfg, false);
    for planner in ["mcts", "dec_mcts"] {
        let mut team: Vec<Box<dyn ViewpointRecommender>> = (0..3)
            .map(|_| wtln::planners::recommender(planner, &files, &cfg).unwrap())
            .collect();
        for (r, p) in team.iter_mut().enumerate() {
            p.reset(&scene.world, r as u64).unwrap();
        }
        let mut talk = wtln::episode::TeamTalk::default();
        c.bench_function(&format!("team_decide/{planner}_3_robots"), |b| {
            b.iter(|| {
                let mut robots: Vec<&mut dyn ViewpointRecommender> = team
                    .iter_mut()
                    .map(|p| p.as_mut() as &mut dyn ViewpointRecommender)
                    .collect();
                black_box(wtln::episode::decide(&mut episode, &mut robots, &mut talk).unwrap())
            })
        });
    }
}

criterion_group!(
    benches,
    recommenders,
    mpc_step,
    mpc_team_step,
    team_episode,
    team_decide
);
criterion_main!(benches);
