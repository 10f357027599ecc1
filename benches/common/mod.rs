//! What the benches share: typical planning states.

use wtln::config::ExperimentConfig;
use wtln::control::{Controller, MpcController};
use wtln::episode::{planner_seed, Episode, Status};
use wtln::recommender::{GreedyConfig, GreedyRecommender, ViewpointRecommender};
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
