//! The same work on buildings of 20, 40, 80 and 130 × 100 m: one
//! measurement (visible cells and the belief update), one MPC step, and one
//! call of greedy, MCTS and frontier exploration, each on the states of a
//! team's robot part-way through a greedy episode on generated floor plans
//! (scenarios/floorplans.toml's rules and experiment settings, the size
//! fixed). What stays local (sensing, the MPC, greedy, MCTS) should cost
//! about the same in any building; frontier's search is global.

mod common;

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use wtln::belief::BeliefMap;
use wtln::control::{Controller, MpcController};
use wtln::geometry::Vec2;
use wtln::recommender::{GreedyConfig, GreedyRecommender, ViewpointRecommender};
use wtln::robot::RobotState;
use wtln::world::Scene;

/// Floor plans per size.
const PLANS: usize = 3;
/// Greedy policy steps before the states are taken.
const WARM_UP_STEPS: usize = 20;

fn scale(c: &mut Criterion) {
    for (width_m, height_m) in common::BUILDING_SIZES_M {
        let scenario = common::floorplans_of_size(width_m, height_m);
        let cfg = &scenario.experiment;
        let name = format!("{width_m}x{height_m}m");
        let scenes: Vec<Scene> = (0..PLANS)
            .map(|i| wtln::maps::floorplan_scene(&scenario, i, 1, 0).unwrap())
            .collect();
        let mut mpc = MpcController::for_experiment(cfg).unwrap();
        let episodes: Vec<_> = scenes
            .iter()
            .map(|s| common::part_way(s, cfg, WARM_UP_STEPS, &mut mpc))
            .collect();
        let poses: Vec<Vec2> = episodes.iter().map(|e| e.state().position).collect();

        c.bench_function(&format!("scale/measurement/{name}"), |b| {
            let mut beliefs: Vec<BeliefMap> = scenes
                .iter()
                .map(|s| BeliefMap::prior(s.world.lattice().cells()))
                .collect();
            let mut k = 0;
            b.iter(|| {
                let i = k % scenes.len();
                k += 1;
                let world = &scenes[i].world;
                let visible = wtln::sensing::visible_cells(world, &cfg.sensor, poses[i]);
                let detected =
                    wtln::sensing::detected_targets(&cfg.sensor, poses[i], &scenes[i].targets);
                beliefs[i].update(world, &cfg.sensor, &visible, &detected);
                black_box(visible.len())
            })
        });

        // The states and references of the episodes' next policy steps.
        let mut greedy = GreedyRecommender::new(GreedyConfig::default());
        let steps: Vec<(usize, RobotState, Vec2)> = episodes
            .iter()
            .enumerate()
            .map(|(i, e)| {
                greedy.reset(&scenes[i].world, 1).unwrap();
                (i, *e.state(), greedy.recommend(&e.context()).unwrap())
            })
            .collect();
        c.bench_function(&format!("scale/mpc_step/{name}"), |b| {
            let mut k = 0;
            b.iter(|| {
                let (i, s, r) = &steps[k % steps.len()];
                k += 1;
                mpc.reset(&scenes[*i].world, s);
                black_box(mpc.control(&scenes[*i].world, s, *r, &[]))
            })
        });

        c.bench_function(&format!("scale/greedy/{name}"), |b| {
            let mut k = 0;
            b.iter(|| {
                let i = k % episodes.len();
                k += 1;
                black_box(greedy.recommend(&episodes[i].context()).unwrap())
            })
        });

        let mut trees = common::trees(&scenes);
        common::bench_calls(c, &format!("scale/mcts/{name}"), &mut trees, &episodes);
        let mut explorers = common::explorers(&scenes, &episodes);
        common::bench_calls(
            c,
            &format!("scale/frontier/{name}"),
            &mut explorers,
            &episodes,
        );
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = scale
}
criterion_main!(benches);
