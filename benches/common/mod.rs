//! What the benches share: typical planning states.

// Each bench uses some of these helpers, and would warn of the rest.
#![allow(dead_code)]

use criterion::{black_box, Criterion};
use wtln::config::{ExperimentConfig, Scenario};
use wtln::control::{Controller, MpcController};
use wtln::episode::{planner_seed, Episode, Status};
use wtln::recommender::{
    FrontierConfig, FrontierRecommender, GreedyConfig, GreedyRecommender, MctsConfig,
    MctsRecommender, ViewpointRecommender,
};
use wtln::world::Scene;

/// An episode on `scene` advanced by `steps` greedy policy steps with the MPC.
pub fn part_way<'s>(
    scene: &'s Scene,
    cfg: &'s ExperimentConfig,
    steps: usize,
    mpc: &mut MpcController,
) -> Episode<'s> {
    let mut g = GreedyRecommender::new(GreedyConfig::default());
    g.reset(&scene.world, planner_seed(scene, "greedy"))
        .unwrap();
    mpc.reset(&scene.world, scene.start());
    let mut e = Episode::new(scene, cfg, false);
    for _ in 0..steps {
        let r = g.recommend(&e.context()).unwrap();
        if e.advance(r, mpc).status != Status::Running {
            break;
        }
    }
    e
}

/// One MCTS planner per map, as in an episode: its visibility cache
/// belongs to that map.
pub fn trees(scenes: &[Scene]) -> Vec<MctsRecommender> {
    scenes
        .iter()
        .map(|s| {
            let mut m = MctsRecommender::new(MctsConfig::default());
            m.reset(&s.world, 1).unwrap();
            m
        })
        .collect()
}

/// One frontier planner per map too: its grid, sight lines and goal cells
/// belong to that map (built at its first call, here, before timing).
pub fn explorers(scenes: &[Scene], episodes: &[Episode<'_>]) -> Vec<FrontierRecommender> {
    scenes
        .iter()
        .zip(episodes)
        .map(|(s, e)| {
            let mut f = FrontierRecommender::new(FrontierConfig::default());
            f.reset(&s.world, 1).unwrap();
            f.recommend(&e.context()).unwrap();
            f
        })
        .collect()
}

/// Building sizes of the scale benches, m (width, height).
pub const BUILDING_SIZES_M: [(f64, f64); 4] =
    [(20.0, 20.0), (40.0, 40.0), (80.0, 80.0), (130.0, 100.0)];

/// `scenarios/floorplans.toml` with every building `width_m` × `height_m`.
pub fn floorplans_of_size(width_m: f64, height_m: f64) -> Scenario {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/floorplans.toml");
    let mut scenario = Scenario::load(&path).unwrap();
    let plan = scenario.floorplan.as_mut().unwrap();
    (plan.building_width_min_m, plan.building_width_max_m) = (width_m, width_m);
    (plan.building_height_min_m, plan.building_height_max_m) = (height_m, height_m);
    scenario
}

/// Benches `name`: one call of `planners[i]` on `episodes[i]`, cycling
/// through the episodes.
pub fn bench_calls<R: ViewpointRecommender>(
    c: &mut Criterion,
    name: &str,
    planners: &mut [R],
    episodes: &[Episode<'_>],
) {
    c.bench_function(name, |b| {
        let mut k = 0;
        b.iter(|| {
            let i = k % episodes.len();
            k += 1;
            black_box(planners[i].recommend(&episodes[i].context()).unwrap())
        })
    });
}
