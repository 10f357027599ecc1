//! The two halves of a PPO iteration one piece at a time, for the
//! training-throughput benches (`benches/training.rs`): a lockstep step of
//! the environments (MPC in the loop) and a minibatch update.

use std::path::{Path, PathBuf};
use std::time::Instant;

use tch::{Device, Kind, Tensor};

use super::adam::Adam;
use super::checkpoint::Checkpoint;
use super::ppo::Rollout;
use super::{
    load_initial_weights, map_pools, network, EvalSummary, Phase, TrainConfig, TrainState, Trainer,
};
use crate::config::Scenario;
use crate::learned::env::TrainEnv;
use crate::learned::network::LstmState;
use crate::planners::PlannerFiles;
use crate::util::Progress;

/// PPO set up as a recipe starts it, with one collected rollout to update on.
pub struct PpoBench<'t> {
    trainer: Trainer<'t>,
    envs: Vec<TrainEnv>,
    lstm: LstmState,
    keep: Vec<f32>,
    allowed: Vec<usize>,
    optimizer: Adam,
    rollout: Rollout,
}

impl PpoBench<'_> {
    /// Environments stepped together.
    pub fn envs(&self) -> usize {
        self.envs.len()
    }

    /// Policy steps in one minibatch update.
    pub fn minibatch_steps(&self) -> usize {
        let p = &self.trainer.recipe.ppo;
        p.horizon_steps * p.envs / p.minibatches
    }

    /// Minibatch updates in one PPO iteration.
    pub fn minibatches_per_iteration(&self) -> usize {
        let p = &self.trainer.recipe.ppo;
        p.epochs * p.minibatches
    }

    /// Policy steps collected in one PPO iteration.
    pub fn steps_per_iteration(&self) -> usize {
        let p = &self.trainer.recipe.ppo;
        p.horizon_steps * p.envs
    }

    /// Every environment one policy step on: observations, one batched
    /// forward pass, sampling, and each environment's MPC and sensing.
    pub fn lockstep_step(&mut self) -> anyhow::Result<()> {
        self.trainer
            .lockstep_step(
                &mut self.envs,
                &mut self.lstm,
                &mut self.keep,
                &self.allowed,
            )
            .map(|_| ())
    }

    /// The batched forward pass of a lockstep step alone: every
    /// environment's observation and one forward pass without gradients
    /// (the environments stay where they are).
    pub fn policy_forward(&mut self) -> anyhow::Result<()> {
        self.trainer
            .act(&mut self.envs, &self.lstm, &self.keep)
            .map(|_| ())
    }

    /// One clipped-surrogate update (actor, critic and decoders) on the
    /// first minibatch of the collected rollout.
    pub fn minibatch_update(&mut self) -> anyhow::Result<()> {
        let per = (self.envs.len() / self.trainer.recipe.ppo.minibatches) as i64;
        let idx = Tensor::arange(per, (Kind::Int64, Device::Cpu));
        self.trainer
            .minibatch_update(&mut self.optimizer, &self.rollout, &idx, true)
            .map(|_| ())
    }
}

/// Sets up PPO as the recipe at `recipe` would start it (its training maps,
/// network, initial weights, threads and seed; nothing evaluated or
/// written), collects one rollout of `horizon_steps` and hands the bench to
/// `f`. Prints the rollout's policy steps per second.
pub fn with_ppo_bench(recipe: &Path, f: impl FnOnce(&mut PpoBench<'_>)) -> anyhow::Result<()> {
    let cfg = TrainConfig::load(recipe)?;
    let scenario = Scenario::load(&cfg.scenario)?;
    let config = &scenario.experiment;
    // The environments step on rayon's global pool, sized as the recipe
    // says unless something started it before.
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.threads)
        .build_global();
    tch::set_num_threads(cfg.threads as i32);
    tch::manual_seed(cfg.seed as i64);
    let (train_pool, eval_pool) = map_pools(&cfg, config)?;
    let (shape, vs, net) = network(&cfg, config);
    load_initial_weights(&cfg, &vs)?;
    let unevaluated = EvalSummary {
        reward_mean: 0.0,
        failure_pct: 0.0,
        per_count: Vec::new(),
        per_family: Vec::new(),
    };
    let mut state = TrainState::fresh(&cfg, unevaluated);
    state.phase = Phase::Ppo;
    let trainer = Trainer {
        recipe: &cfg,
        files: PlannerFiles::default(),
        shape,
        vs,
        net,
        train_pool: &train_pool,
        eval_pool: &eval_pool,
        checkpoint: Checkpoint {
            dir: PathBuf::new(),
        },
        state,
        started: Instant::now(),
        wall_before_s: 0.0,
        progress: Progress::hidden(),
        sitting_s: None,
        paused: false,
    };
    let p = &cfg.ppo;
    let (mut envs, mut lstm, mut keep) = trainer.fresh_episodes(0)?;
    let allowed = cfg.curriculum_at(0).to_vec();
    let started = Instant::now();
    let rollout = trainer.rollout(&mut envs, &mut lstm, &mut keep, &allowed)?;
    eprintln!(
        "one rollout of {} envs × {} steps: {:.0} policy steps/s",
        p.envs,
        p.horizon_steps,
        (p.envs * p.horizon_steps) as f64 / started.elapsed().as_secs_f64()
    );
    let optimizer = Adam::new(&trainer.vs, p.learning_rate);
    let mut bench = PpoBench {
        trainer,
        envs,
        lstm,
        keep,
        allowed,
        optimizer,
        rollout,
    };
    f(&mut bench);
    Ok(())
}
