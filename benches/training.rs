//! Training throughput on the shipped PPO recipe
//! (`planners/learned/grid_ppo.toml`): one lockstep step of its
//! environments (observations, one batched forward pass, sampling, each
//! environment's MPC and sensing) and one PPO minibatch update (actor,
//! critic and decoders, back-propagated through whole sequences).

use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;

fn training(c: &mut Criterion) {
    let recipe = Path::new(env!("CARGO_MANIFEST_DIR")).join("planners/learned/grid_ppo.toml");
    wtln::learned::train::with_ppo_bench(&recipe, |bench| {
        eprintln!(
            "an iteration: {} policy steps, {} minibatch updates of {} steps",
            bench.steps_per_iteration(),
            bench.minibatches_per_iteration(),
            bench.minibatch_steps()
        );
        let mut group = c.benchmark_group("ppo");
        group.sample_size(20);
        group.bench_function(format!("lockstep_step/{}_envs", bench.envs()), |b| {
            b.iter(|| bench.lockstep_step().unwrap())
        });
        group.bench_function(
            format!("minibatch_update/{}_steps", bench.minibatch_steps()),
            |b| b.iter(|| bench.minibatch_update().unwrap()),
        );
        group.finish();
    })
    .unwrap();
}

criterion_group!(benches, training);
criterion_main!(benches);
