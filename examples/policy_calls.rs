//! N calls of a learned recommender on one observation, for instruction
//! counts that do not drift with the host:
//!
//! ```sh
//! cargo build --release --example policy_calls
//! valgrind --tool=callgrind target/release/examples/policy_calls learned.toml 100
//! valgrind --tool=callgrind target/release/examples/policy_calls learned.toml 0
//! ```
//!
//! The difference of the two totals over 100 is one call's instructions
//! (docs/performance.md, "Policy call").

#[path = "../benches/common/mod.rs"]
mod common;

use anyhow::Context;
use wtln::config::ExperimentConfig;
use wtln::control::MpcController;
use wtln::generator;
use wtln::learned::{LearnedConfig, LearnedRecommender};
use wtln::planners::PlannerFiles;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let (Some(file), Some(calls)) = (args.next(), args.next()) else {
        anyhow::bail!("usage: policy_calls PLANNER_FILE CALLS (e.g. learned.toml 100)");
    };
    let calls: usize = calls.parse().context("CALLS must be a count")?;
    let cfg = ExperimentConfig::default();
    let mut mpc = MpcController::for_experiment(&cfg)?;
    let scene = generator::generate(&cfg, 2022, 2, 0)?;
    let episode = common::part_way(&scene, &cfg, 3, &mut mpc);
    let path = PlannerFiles::default().path(&file);
    let mut policy = LearnedRecommender::from_config(&path, &cfg)?;
    let grid = LearnedConfig::load(&path)?.network.action_grid();
    let observation = episode.context().policy_observation(grid.as_ref());
    let mut sum = 0.0;
    for _ in 0..calls {
        sum += policy.action(&observation)?.x;
    }
    println!("{calls} calls, Σ δx = {sum} m");
    Ok(())
}
