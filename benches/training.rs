//! Training throughput on the shipped PPO recipe
//! (`planners/learned/grid_ppo.toml`, or the recipe named by
//! `WTLN_BENCH_RECIPE`): one lockstep step of its environments
//! (observations, one batched forward pass, sampling, each environment's
//! MPC and sensing), that step's forward pass alone, and one PPO minibatch
//! update (actor, critic and decoders, back-propagated through whole
//! sequences). `wtln train` runs libtorch's OpenMP workers passively and a
//! bench cannot restart itself to do so: run it with
//! `OMP_WAIT_POLICY=PASSIVE` to time what training does.

use criterion::{criterion_group, criterion_main, Criterion};
use std::path::{Path, PathBuf};

fn training(c: &mut Criterion) {
    let recipe = std::env::var_os("WTLN_BENCH_RECIPE").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("planners/learned/grid_ppo.toml"),
        PathBuf::from,
    );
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
        group.bench_function(format!("policy_forward/{}_envs", bench.envs()), |b| {
            b.iter(|| bench.policy_forward().unwrap())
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
