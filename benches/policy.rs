//! One call of each learned recommender (`learned`: the grid head,
//! `learned_paper`: the paper's Gaussian head; observation, both encoders,
//! the LSTM step and the actor), on CPU with the shipped weights and
//! settings, on states part-way through greedy episodes of the table's
//! maps; and its two halves: building the observation
//! (`policy_observation`) and the network on a built one
//! (`policy_network`).

mod common;

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use wtln::config::ExperimentConfig;
use wtln::control::MpcController;
use wtln::episode::Episode;
use wtln::generator;
use wtln::learned::{LearnedConfig, LearnedRecommender};
use wtln::planners::PlannerFiles;
use wtln::recommender::ViewpointRecommender;
use wtln::world::Scene;

fn policy_step(c: &mut Criterion) {
    let cfg = ExperimentConfig::default();
    let mut mpc = MpcController::for_experiment(&cfg).unwrap();
    let scenes: Vec<Scene> = (1..=3)
        .map(|n| generator::generate(&cfg, 2022, n, 0).unwrap())
        .collect();
    let episodes: Vec<Episode> = scenes
        .iter()
        .map(|s| common::part_way(s, &cfg, 20, &mut mpc))
        .collect();
    let mut k = 0;
    for planner in ["learned", "learned_paper"] {
        let config_file = PlannerFiles::default().path(&format!("{planner}.toml"));
        let mut policy = LearnedRecommender::from_config(&config_file, &cfg).unwrap_or_else(|e| {
            panic!(
                "the shipped policy loads ({}): {e:#}",
                config_file.display()
            )
        });
        let grid = LearnedConfig::load(&config_file)
            .unwrap()
            .network
            .action_grid();
        policy.reset(&scenes[0].world, 0).unwrap();
        c.bench_function(&format!("policy_step/{planner}"), |b| {
            b.iter(|| {
                k += 1;
                black_box(
                    policy
                        .recommend(&episodes[k % episodes.len()].context())
                        .unwrap(),
                )
            })
        });
        c.bench_function(&format!("policy_observation/{planner}"), |b| {
            b.iter(|| {
                k += 1;
                black_box(
                    episodes[k % episodes.len()]
                        .context()
                        .policy_observation(grid.as_ref()),
                )
            })
        });
        let observations: Vec<_> = episodes
            .iter()
            .map(|e| e.context().policy_observation(grid.as_ref()))
            .collect();
        c.bench_function(&format!("policy_network/{planner}"), |b| {
            b.iter(|| {
                k += 1;
                black_box(
                    policy
                        .action(&observations[k % observations.len()])
                        .unwrap(),
                )
            })
        });
    }
}

criterion_group!(benches, policy_step);
criterion_main!(benches);
