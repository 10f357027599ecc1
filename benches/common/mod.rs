//! What the benches share: typical planning states.

// Each bench uses some of these helpers, and would warn of the rest.
#![allow(dead_code)]

use wtln::config::ExperimentConfig;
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
