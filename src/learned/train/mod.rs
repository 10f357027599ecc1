//! Training in Rust: behaviour cloning from an expert driving the MPC, then
//! recurrent PPO with the MPC in the loop, evaluated on held-out maps.
//!
//! * **Cloning.** The expert (greedy NBV by default, MCTS possible) runs
//!   whole episodes on the training maps. Each policy step is labelled with
//!   the last position of the MPC plan made for the expert's reference,
//!   minus the robot position (the paper), or with the expert's reference
//!   itself (`label = "reference"`). The network is fitted on whole
//!   episodes (LSTM from a zero state at the episode start,
//!   back-propagation through the whole episode), each batch turned by one
//!   of the eight symmetries of the square world: the action loss
//!   ([`ActionLoss`]), a Huber loss of the critic against the discounted
//!   returns (so PPO starts with a critic that knows the task) and the
//!   decoders' reconstruction loss.
//! * **Aggregation (DAgger).** For `dagger_rounds` rounds the cloned policy
//!   drives (mean action) on fresh training maps while the expert labels
//!   every state it reaches (a shadow MPC gives the plan-end label); the
//!   network is fitted again on all data. This teaches the policy what to
//!   do in the states its own mistakes lead to, which the expert never visits.
//! * **Takeover (HG-DAgger).** With `[cloning.takeover]` the rounds run
//!   differently, for fine-tuning a policy that is already good: it drives
//!   until the robot stalls (it moved less than `stall_distance_m` over
//!   `stall_window_steps` policy steps); then the expert drives for
//!   `expert_steps`. The takeover steps and the steps that led into the
//!   stall get the expert's label (weighted `expert_weight`); every other
//!   step gets the policy's own mean action, fitted by squared error, so
//!   the policy keeps what it does well and learns the way out of its own
//!   traps. `[cloning.takeover.revisit]` adds a second trigger for orbits:
//!   the robot came back near a position it had a while before.
//! * **PPO.** `envs` environments, each with its own MPC and episode, are
//!   stepped in parallel (rayon) for `horizon_steps` policy steps; the LSTM
//!   state is carried across steps and iterations and zeroed where an
//!   episode starts. GAE(λ) on the paper's reward, clipped surrogate, several
//!   epochs over minibatches of whole environment sequences replayed from
//!   the stored LSTM state with the same reset masks. The obstacle counts
//!   follow the curriculum. The first `critic_warmup_iterations` fit only
//!   the critic (and the decoders), so the cloned actor is not pushed around
//!   by a critic that has not seen its returns yet.
//! * **Selection.** The policy is evaluated (mean action) on held-out maps
//!   after cloning and every `eval_every_iterations`; the best mean reward
//!   is what `policy.safetensors` receives.
//! * **Checkpoints.** Weights, Adam's moments and a JSON state (phase,
//!   counters, curve, best so far) are written to the checkpoint folder
//!   after every cloning epoch and every `checkpoint_every_iterations` PPO
//!   iterations; `--resume` continues from there bit for bit, so a run can
//!   span several sittings (`--sitting-s` ends one at the first checkpoint
//!   after that long). Nothing else needs saving: demonstrations are a pure
//!   function of the seeds and are regenerated, every random draw is
//!   seeded by its epoch or iteration, and the PPO environments start
//!   fresh episodes (seeded by the iteration, LSTM state zero) at every
//!   checkpoint, in an uninterrupted run as in a resumed one.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{anyhow, bail, Context};
use serde::{Deserialize, Serialize};
use tch::nn;
use tch::Device;

use crate::config::{ExperimentConfig, Scenario};
use crate::env::MapPool;
use crate::learned::network::{save_weights, ObservationShape, PolicyNet};
use crate::planners::PlannerFiles;
use crate::recommender::names;
use crate::util::{write_atomic, Progress};
use checkpoint::Checkpoint;
use curve::{plot_curve, write_curve};

mod adam;
mod bench;
mod checkpoint;
mod cloning;
mod config;
mod curve;
mod eval;
mod lockstep;
mod ppo;
mod store;
mod takeover;

pub use bench::{with_ppo_bench, PpoBench};
pub use config::{
    ActionLoss, CloningConfig, CurriculumStage, PpoConfig, RevisitConfig, TakeoverConfig,
    TrainConfig,
};
pub use curve::CurveRow;
pub use eval::{evaluate_network, evaluate_planner, EvalSummary};

/// What `wtln train` was asked to do.
#[derive(Debug, Clone)]
pub struct TrainOptions {
    /// The recipe (`train.toml`).
    pub config: PathBuf,
    /// Where `policy.safetensors`, `training.csv`, `training.png` and
    /// `training.json` go.
    pub out: PathBuf,
    /// Where checkpoints go.
    pub checkpoints: PathBuf,
    /// Continue from the checkpoint instead of starting afresh.
    pub resume: bool,
    /// End this sitting at the first checkpoint written after this many
    /// seconds; `resume` continues it. None: run to the end.
    pub sitting_s: Option<f64>,
    /// Planner configuration files (the expert's and greedy's for the baseline).
    pub planners_dir: PathBuf,
}

/// Phases of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    Cloning,
    Ppo,
    Done,
}

/// Which policy is the best so far.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Best {
    phase: Phase,
    iteration: usize,
    eval: EvalSummary,
}

/// The checkpointed state of a run.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct TrainState {
    config: TrainConfig,
    phase: Phase,
    cloning_epochs_done: usize,
    ppo_iterations_done: usize,
    policy_steps: u64,
    rows: Vec<CurveRow>,
    greedy_eval: EvalSummary,
    best: Option<Best>,
    wall_s: f64,
    /// FNV-1a of the checkpoint's weights and optimiser files, by file
    /// name, as the state was saved with them (absent in checkpoints of
    /// before 17 December 2026, which are not checked).
    #[serde(default)]
    fingerprints: BTreeMap<String, u64>,
}

/// What `training.json` records.
#[derive(Debug, Serialize)]
struct TrainingRecord<'a> {
    config: &'a TrainConfig,
    config_file: String,
    policy_steps: u64,
    wall_s: f64,
    threads: usize,
    best: &'a Option<Best>,
    greedy_eval: &'a EvalSummary,
}

/// Everything a run works with.
struct Trainer<'a> {
    recipe: &'a TrainConfig,
    files: PlannerFiles,
    shape: ObservationShape,
    vs: nn::VarStore,
    net: PolicyNet,
    train_pool: &'a MapPool,
    eval_pool: &'a MapPool,
    checkpoint: Checkpoint,
    state: TrainState,
    started: Instant,
    wall_before_s: f64,
    /// The bar of the running phase; its lines are the log.
    progress: Progress,
    /// How long this sitting may run, s.
    sitting_s: Option<f64>,
    /// Set when the sitting ended at a checkpoint before the recipe did.
    paused: bool,
}

/// `wtln train`: runs (or resumes) the whole recipe and writes the policy.
pub fn run(opts: &TrainOptions) -> anyhow::Result<()> {
    if let Some(s) = opts.sitting_s {
        if !(s.is_finite() && s >= 0.0) {
            bail!("--sitting-s takes a number of seconds, 0 or more, not {s}");
        }
    }
    let cfg = TrainConfig::load(&opts.config)?;
    let scenario = Scenario::load(&cfg.scenario)?;
    let threads = rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.threads)
        .build()
        .context("cannot start the worker threads")?;
    threads.install(|| train(&cfg, &scenario.experiment, opts))
}

fn train(cfg: &TrainConfig, config: &ExperimentConfig, opts: &TrainOptions) -> anyhow::Result<()> {
    tch::set_num_threads(cfg.threads as i32);
    tch::manual_seed(cfg.seed as i64);
    let started = Instant::now();
    let files = PlannerFiles::new(opts.planners_dir.clone());
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("cannot create {}", opts.out.display()))?;
    let checkpoint = Checkpoint {
        dir: opts.checkpoints.clone(),
    };
    if !opts.resume && checkpoint.state_path().exists() {
        bail!(
            "{} holds a checkpoint; pass --resume to continue it, or remove the folder to start afresh",
            checkpoint.dir.display()
        );
    }
    eprintln!(
        "drawing {} training and {} evaluation maps per count",
        cfg.train_maps_per_count, cfg.eval_maps_per_count
    );
    let (train_pool, eval_pool) = map_pools(cfg, config)?;

    let (shape, vs, net) = network(cfg, config);
    let state = if opts.resume {
        let mut state = checkpoint.load()?;
        if &state.config != cfg {
            for change in recipe_changes(&state, cfg).map_err(|why| {
                anyhow!(
                    "{} was made with a different recipe than {}: {why}; resume with the same train.toml",
                    checkpoint.state_path().display(),
                    opts.config.display()
                )
            })? {
                eprintln!("{change}");
            }
            state.config = cfg.clone();
        }
        crate::learned::network::load_weights(&vs, &checkpoint.weights_path())?;
        eprintln!(
            "resuming: phase {:?}, {} cloning epochs and {} PPO iterations done",
            state.phase, state.cloning_epochs_done, state.ppo_iterations_done
        );
        state
    } else {
        load_initial_weights(cfg, &vs)?;
        let greedy_eval = evaluate_planner(names::GREEDY, &files, &eval_pool)?;
        eprintln!(
            "greedy on the held-out maps: {:.2} reward, {:.1} % failures",
            greedy_eval.reward_mean, greedy_eval.failure_pct
        );
        TrainState::fresh(cfg, greedy_eval)
    };
    let wall_before_s = state.wall_s;
    let mut trainer = Trainer {
        recipe: cfg,
        files,
        shape,
        vs,
        net,
        train_pool: &train_pool,
        eval_pool: &eval_pool,
        checkpoint,
        state,
        started,
        wall_before_s,
        progress: Progress::hidden(),
        sitting_s: opts.sitting_s,
        paused: false,
    };
    if trainer.state.phase == Phase::Cloning {
        trainer.clone_expert()?;
        if trainer.state.phase == Phase::Ppo && !trainer.paused {
            // PPO starts from the cloned weights in a network of its own,
            // as a resumed run does: the cloned network's tensors (their
            // gradients) left PPO's first update a float rounding off the
            // resumed run's for the coarse-scale maps.
            let (_, mut vs, net) = network(cfg, config);
            vs.copy(&trainer.vs)
                .map_err(|e| anyhow!("cannot hand the cloned weights to PPO: {e}"))?;
            (trainer.vs, trainer.net) = (vs, net);
        }
    }
    if trainer.state.phase == Phase::Ppo && !trainer.paused {
        trainer.ppo()?;
    }
    if trainer.paused {
        eprintln!(
            "sitting over after {:.0} s: checkpoint in {} ({:?}, {} cloning epochs and {} PPO iterations done); continue with --resume",
            started.elapsed().as_secs_f64(),
            trainer.checkpoint.dir.display(),
            trainer.state.phase,
            trainer.state.cloning_epochs_done,
            trainer.state.ppo_iterations_done
        );
        return Ok(());
    }
    trainer.finish(opts)
}

/// Whether a run checkpointed at `state` may go on as `new`'s run, and
/// what differs (for the log): only changes that leave everything the run
/// has done as `new` would have done it. A run still cloning may gain
/// aggregation rounds (and the maps they need); the PPO stop rule may
/// change if the new one would not have stopped the run already.
fn recipe_changes(state: &TrainState, new: &TrainConfig) -> Result<Vec<String>, String> {
    let mut old = state.config.clone();
    let mut changes = Vec::new();
    let stop = new.ppo.stop_when_flat_steps;
    if old.ppo.stop_when_flat_steps != stop {
        if let Some(steps) = stop {
            if let Some(row) = curve::plateau_row(&state.rows, steps) {
                return Err(format!(
                    "its ppo.stop_when_flat_steps = {steps} would have ended PPO at iteration {}, and the checkpoint is at iteration {}",
                    state.rows[row].iteration, state.ppo_iterations_done
                ));
            }
        }
        changes.push(match stop {
            Some(steps) => {
                format!("PPO now ends once the held-out reward is flat for {steps} policy steps")
            }
            None => "PPO now runs every iteration".to_string(),
        });
        old.ppo.stop_when_flat_steps = stop;
    }
    if old != *new {
        if !(state.phase == Phase::Cloning && old.is_extended_by(new)) {
            return Err(
                "a run still cloning may only gain aggregation rounds and the training maps they need, \
                 and the PPO stop rule may change only where it would not have stopped the run already"
                    .to_string(),
            );
        }
        changes.push(format!(
            "extending the recipe: {} aggregation rounds instead of {}",
            new.cloning.dagger_rounds, old.cloning.dagger_rounds
        ));
    }
    Ok(changes)
}

impl TrainState {
    /// The state of a run that has not started.
    fn fresh(cfg: &TrainConfig, greedy_eval: EvalSummary) -> Self {
        Self {
            config: cfg.clone(),
            phase: Phase::Cloning,
            cloning_epochs_done: 0,
            ppo_iterations_done: 0,
            policy_steps: 0,
            rows: Vec::new(),
            greedy_eval,
            best: None,
            wall_s: 0.0,
            fingerprints: BTreeMap::new(),
        }
    }
}

/// The recipe's training and held-out maps: its scenario's random maps,
/// then its families'. Every family must give the network the same
/// observation and action sizes.
fn map_pools(cfg: &TrainConfig, config: &ExperimentConfig) -> anyhow::Result<(MapPool, MapPool)> {
    let mut train = training_maps(cfg, config)?;
    let mut eval = MapPool::generate(
        config,
        cfg.eval_map_seed,
        &cfg.obstacle_counts,
        cfg.eval_maps_per_count,
    )?;
    let shape = ObservationShape::of(config, &cfg.network);
    for (k, family) in cfg.families.iter().enumerate() {
        let scenario = Scenario::load(&family.scenario)?;
        let theirs = &scenario.experiment;
        if ObservationShape::of(theirs, &cfg.network) != shape
            || theirs.episode.action_half_extent_m != config.episode.action_half_extent_m
        {
            bail!(
                "family `{}` ({}): its world, egocentric grid or action square give the network other sizes than {} does; the policy sees one observation in every family",
                family.name,
                family.scenario.display(),
                cfg.scenario.display()
            );
        }
        train.add_family(
            k,
            &family.name,
            &scenario,
            family.train_map_seed,
            family.train_maps,
        )?;
        eval.add_family(
            k,
            &family.name,
            &scenario,
            family.eval_map_seed,
            family.eval_maps,
        )?;
    }
    Ok((train, eval))
}

/// The recipe's own training maps.
fn training_maps(cfg: &TrainConfig, config: &ExperimentConfig) -> anyhow::Result<MapPool> {
    MapPool::generate(
        config,
        cfg.train_map_seed,
        &cfg.obstacle_counts,
        cfg.train_maps_per_count,
    )
}

/// The recipe's network, freshly initialised.
fn network(
    cfg: &TrainConfig,
    config: &ExperimentConfig,
) -> (ObservationShape, nn::VarStore, PolicyNet) {
    let shape = ObservationShape::of(config, &cfg.network);
    let vs = nn::VarStore::new(Device::Cpu);
    let net = PolicyNet::new(
        &vs.root(),
        &cfg.network,
        shape,
        config.episode.action_half_extent_m,
    );
    (shape, vs, net)
}

/// The recipe's `initial_weights`, if it names any, into `vs`.
fn load_initial_weights(cfg: &TrainConfig, vs: &nn::VarStore) -> anyhow::Result<()> {
    let Some(path) = &cfg.initial_weights else {
        return Ok(());
    };
    if cfg.grow_initial_weights {
        let grown = crate::learned::network::grow_weights(vs, path)?;
        eprintln!(
            "starting from {}, grown at {}",
            path.display(),
            if grown.is_empty() {
                "no tensor".to_string()
            } else {
                grown.join(", ")
            }
        );
    } else {
        crate::learned::network::load_weights(vs, path)?;
        eprintln!("starting from {}", path.display());
    }
    Ok(())
}

impl<'a> Trainer<'a> {
    fn wall_s(&self) -> f64 {
        self.wall_before_s + self.started.elapsed().as_secs_f64()
    }

    /// Saves the checkpoint with the running phase's optimiser; returns
    /// whether the sitting is over.
    fn save_checkpoint(&mut self, optimizer: Option<&adam::Adam>) -> anyhow::Result<bool> {
        self.state.wall_s = self.wall_s();
        self.checkpoint.save(&self.vs, optimizer, &mut self.state)?;
        self.paused = self.state.phase != Phase::Done
            && self
                .sitting_s
                .is_some_and(|s| self.started.elapsed().as_secs_f64() >= s);
        Ok(self.paused)
    }

    /// Writes the best policy, the curve, the plot and the record.
    fn finish(&mut self, opts: &TrainOptions) -> anyhow::Result<()> {
        self.state.wall_s = self.wall_s();
        let best = self.checkpoint.best_path();
        let target = opts.out.join("policy.safetensors");
        if best.is_file() {
            std::fs::copy(&best, &target).with_context(|| {
                format!("cannot copy {} to {}", best.display(), target.display())
            })?;
        } else {
            save_weights(&self.vs, &target)?;
        }
        write_curve(&opts.out.join("training.csv"), &self.state.rows)?;
        plot_curve(
            &opts.out.join("training.png"),
            &self.state.rows,
            &self.state.greedy_eval,
        )?;
        let record = TrainingRecord {
            config: self.recipe,
            config_file: opts.config.display().to_string(),
            policy_steps: self.state.policy_steps,
            wall_s: self.state.wall_s,
            threads: self.recipe.threads,
            best: &self.state.best,
            greedy_eval: &self.state.greedy_eval,
        };
        write_atomic(
            &opts.out.join("training.json"),
            &serde_json::to_vec_pretty(&record)?,
        )?;
        self.state.phase = Phase::Done;
        self.checkpoint.save(&self.vs, None, &mut self.state)?;
        if let Some(b) = &self.state.best {
            eprintln!(
                "wrote {} (from {:?} {}: held-out reward {:.2}, {:.1} % failures; greedy {:.2}, {:.1} %) after {:.0} s",
                target.display(),
                b.phase,
                b.iteration,
                b.eval.reward_mean,
                b.eval.failure_pct,
                self.state.greedy_eval.reward_mean,
                self.state.greedy_eval.failure_pct,
                self.state.wall_s
            );
        }
        Ok(())
    }
}
