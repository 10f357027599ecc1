//! Training in Rust: behaviour cloning from an expert driving the MPC, then
//! recurrent PPO with the MPC in the loop, evaluated on held-out maps.
//!
//! * **Cloning.** The expert (greedy NBV by default, MCTS possible) runs
//!   whole episodes on the training maps. Each policy step is labelled with
//!   the last position of the MPC plan made for the expert's reference,
//!   minus the robot position (the SPEC), or with the expert's reference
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
//!   episode starts. GAE(λ) on the SPEC reward, clipped surrogate, several
//!   epochs over minibatches of whole environment sequences replayed from
//!   the stored LSTM state with the same reset masks. The obstacle counts
//!   follow the curriculum. The first `critic_warmup_iterations` fit only
//!   the critic (and the decoders), so the cloned actor is not pushed around
//!   by a critic that has not seen its returns yet.
//! * **Selection.** The policy is evaluated (mean action) on held-out maps
//!   after cloning and every `eval_every_iterations`; the best mean reward
//!   is what `policy.safetensors` receives.
//! * **Checkpoints.** Weights and a JSON state (phase, counters, curve,
//!   best so far) are written to the checkpoint folder; `--resume`
//!   continues from there. Adam's moments are not saved: they restart on
//!   resume. Demonstrations are regenerated (they are a pure function of the
//!   seeds); PPO environments restart on fresh episodes seeded by the
//!   iteration.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Once;
use std::time::Instant;

use anyhow::{anyhow, bail, Context};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tch::nn::{self, OptimizerConfig};
use tch::{Device, Kind, Tensor};

use super::env::{demonstrate, CloningLabel, Demonstration, MapPool, PlanEndRecorder, TrainEnv};
use super::network::{
    save_weights, LstmState, NetworkConfig, ObservationBatch, ObservationShape, PolicyNet,
};
use super::symmetry::Symmetry;
use crate::config::{check, read_toml, ConfigError, ExperimentConfig, Invalid, Scenario};
use crate::control::{Controller, MpcController};
use crate::episode::{planner_seed, run_episode, Episode, Status};
use crate::generator::mix_seed;
use crate::geometry::Vec2;
use crate::observation::PolicyObservation;
use crate::planners::{self, PlannerFiles};
use crate::recommender::{GreedyConfig, GreedyRecommender, ViewpointRecommender};
use crate::util::{write_atomic, Progress};
use crate::world::Scene;

/// `planners/learned/train.toml`: the whole training recipe.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Scenario whose experiment settings (world, sensor, reward, robot,
    /// MPC) the policy is trained in. Its map seed is not used.
    pub scenario: PathBuf,
    /// Seed of the network initialisation, of the episode draws and of the
    /// action noise.
    pub seed: u64,
    /// Generator seed of the training maps (disjoint from the table's).
    pub train_map_seed: u64,
    /// Training maps per obstacle count.
    pub train_maps_per_count: usize,
    /// Generator seed of the held-out evaluation maps.
    pub eval_map_seed: u64,
    /// Evaluation maps per obstacle count.
    pub eval_maps_per_count: usize,
    /// Obstacle counts of the training and evaluation maps.
    pub obstacle_counts: Vec<usize>,
    /// Worker threads for the environments and for libtorch.
    pub threads: usize,
    /// Weights to start from instead of a random initialisation (a
    /// `.safetensors` file of this network, e.g. a cloned policy), relative
    /// to the working directory like `scenario`. With no cloning epochs and
    /// no aggregation rounds the run is PPO alone.
    pub initial_weights: Option<PathBuf>,
    pub network: NetworkConfig,
    pub cloning: CloningConfig,
    pub ppo: PpoConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            scenario: crate::config::default_scenario_path(),
            seed: 1,
            train_map_seed: 7001,
            train_maps_per_count: 200,
            eval_map_seed: 7002,
            eval_maps_per_count: 10,
            obstacle_counts: vec![1, 2, 3],
            threads: 2,
            initial_weights: None,
            network: NetworkConfig::default(),
            cloning: CloningConfig::default(),
            ppo: PpoConfig::default(),
        }
    }
}

/// Behaviour cloning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CloningConfig {
    /// The expert: a planner of the registry ("greedy" or "mcts"), with its
    /// configuration from the planners folder.
    pub expert: String,
    /// For the greedy expert: candidates per call instead of the planners
    /// file's (more candidates make a less noisy teacher). Omitted: as in
    /// the file.
    pub expert_greedy_samples: Option<usize>,
    pub label: CloningLabel,
    /// How the mean action is fitted to the labels.
    pub action_loss: ActionLoss,
    /// With `action_loss = "direction_and_length"`: the length the mean
    /// action is fitted to, m. Omitted: the label's own length.
    pub label_length_m: Option<f64>,
    /// Present each batch of demonstrations rotated or mirrored by a random
    /// symmetry of the square world (eight times the data for free).
    pub symmetry_augmentation: bool,
    /// Expert episodes per obstacle count (on the first training maps).
    pub episodes_per_count: usize,
    /// Passes over the demonstrations.
    pub epochs: usize,
    /// Whole episodes per gradient step.
    pub batch_episodes: usize,
    /// Adam step size.
    pub learning_rate: f64,
    /// Weight of the critic's Huber loss against the expert's returns.
    pub value_weight: f64,
    /// Weight of the decoders' reconstruction loss.
    pub reconstruction_weight: f64,
    /// Gradients are clipped to this global norm.
    pub max_grad_norm: f64,
    /// DAgger rounds after plain cloning: the policy drives, the expert
    /// labels the states it reaches, the network is fitted on all data.
    pub dagger_rounds: usize,
    /// Policy episodes per obstacle count and round (on training maps not
    /// used before).
    pub dagger_episodes_per_count: usize,
    /// Passes over all data after each round.
    pub dagger_epochs: usize,
    /// Aggregation with expert takeover (HG-DAgger) instead of an expert
    /// label on every state: omitted, the expert labels every state the
    /// policy reaches.
    pub takeover: Option<TakeoverConfig>,
}

/// `[cloning.takeover]`: in each aggregation round the policy drives until
/// it stalls, then the expert drives for a while. The expert labels the
/// steps it drove and the stall window before them; every other step is
/// labelled with the policy's own mean action, so fitting keeps the policy
/// where it did well and teaches it the way out of the traps it meets
/// itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TakeoverConfig {
    /// Policy steps over which the robot's progress is measured.
    pub stall_window_steps: usize,
    /// The policy has stalled when the robot ended up less than this far
    /// from where it was `stall_window_steps` policy steps before, m.
    pub stall_distance_m: f64,
    /// Policy steps the expert drives once the policy stalled.
    pub expert_steps: usize,
    /// Weight of an expert label in the action loss, relative to a label
    /// of the policy's own action (expert steps are few).
    pub expert_weight: f64,
    /// A second trigger, for a robot that keeps moving but circles.
    #[serde(default)]
    pub revisit: Option<RevisitConfig>,
}

/// `[cloning.takeover.revisit]`: the expert also takes over when the robot
/// comes back to where it was a while ago: it passes within `distance_m`
/// of a position it had between `after_steps` and `within_steps` policy
/// steps before. Closed orbits through explored space do that; the stall
/// test (net distance over its window) does not see them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RevisitConfig {
    /// Youngest earlier position compared, policy steps back (older than
    /// the stall window, or a slow robot would count).
    pub after_steps: usize,
    /// Oldest earlier position compared, policy steps back.
    pub within_steps: usize,
    /// How close counts as the same place, m.
    pub distance_m: f64,
}

impl Default for CloningConfig {
    fn default() -> Self {
        Self {
            expert: "greedy".into(),
            expert_greedy_samples: None,
            label: CloningLabel::MpcPlanEnd,
            action_loss: ActionLoss::SquaredError,
            label_length_m: None,
            symmetry_augmentation: true,
            episodes_per_count: 100,
            epochs: 20,
            batch_episodes: 8,
            learning_rate: 1e-3,
            value_weight: 0.5,
            reconstruction_weight: 0.1,
            max_grad_norm: 1.0,
            dagger_rounds: 0,
            dagger_episodes_per_count: 30,
            dagger_epochs: 4,
            takeover: None,
        }
    }
}

/// The cloning loss of the mean action δ̂ against the label δ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionLoss {
    /// ‖δ̂ − δ‖² / a² (a: the action half extent).
    SquaredError,
    /// (1 − cos∠(δ̂, δ)) + (‖δ̂‖ − L)² / a², L the label length or
    /// `label_length_m`. Squared error shrinks δ̂ wherever the expert's
    /// choices scatter (the mean of vectors pointing different ways is
    /// short), and a short reference makes the MPC drive slowly: the
    /// direction and the length are fitted separately instead.
    DirectionAndLength,
}

/// Recurrent PPO.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Rollout-and-update iterations.
    pub iterations: usize,
    /// Environments stepped in parallel.
    pub envs: usize,
    /// Policy steps per environment per iteration (S).
    pub horizon_steps: usize,
    /// Passes over each rollout.
    pub epochs: usize,
    /// Minibatches per pass (each holds envs / minibatches whole sequences).
    pub minibatches: usize,
    /// Adam step size.
    pub learning_rate: f64,
    /// Discount per policy step.
    pub gamma: f64,
    /// GAE λ.
    pub gae_lambda: f64,
    /// Clip range of the probability ratio.
    pub clip: f64,
    /// Weight of the critic's Huber loss.
    pub value_weight: f64,
    /// Weight of the Gaussian's entropy bonus.
    pub entropy_weight: f64,
    /// Weight of the decoders' reconstruction loss.
    pub reconstruction_weight: f64,
    /// Gradients are clipped to this global norm.
    pub max_grad_norm: f64,
    /// First iterations that train only the critic and the decoders.
    pub critic_warmup_iterations: usize,
    /// Held-out evaluation every this many iterations (and after the last).
    pub eval_every_iterations: usize,
    /// Checkpoint every this many iterations.
    pub checkpoint_every_iterations: usize,
    /// Obstacle counts of the training episodes, by iteration.
    pub curriculum: Vec<CurriculumStage>,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            iterations: 200,
            envs: 8,
            horizon_steps: 128,
            epochs: 2,
            minibatches: 4,
            learning_rate: 1e-4,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip: 0.2,
            value_weight: 0.5,
            entropy_weight: 0.0,
            reconstruction_weight: 0.1,
            max_grad_norm: 0.5,
            critic_warmup_iterations: 5,
            eval_every_iterations: 20,
            checkpoint_every_iterations: 10,
            curriculum: vec![
                CurriculumStage {
                    from_iteration: 0,
                    obstacles: vec![1],
                },
                CurriculumStage {
                    from_iteration: 40,
                    obstacles: vec![1, 2],
                },
                CurriculumStage {
                    from_iteration: 80,
                    obstacles: vec![1, 2, 3],
                },
            ],
        }
    }
}

/// From iteration `from_iteration` on, episodes draw their obstacle count
/// uniformly from `obstacles`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurriculumStage {
    pub from_iteration: usize,
    pub obstacles: Vec<usize>,
}

impl TrainConfig {
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let cfg: Self = read_toml(path)?;
        cfg.validate().map_err(|e| e.in_file(path))?;
        Ok(cfg)
    }

    pub fn validate(&self) -> Result<(), Invalid> {
        check::at_least("train_maps_per_count", self.train_maps_per_count, 1)?;
        check::at_least("eval_maps_per_count", self.eval_maps_per_count, 1)?;
        check::at_least("threads", self.threads, 1)?;
        if self.obstacle_counts.is_empty() {
            return Err(Invalid::new(
                "obstacle_counts",
                "must list at least one count",
            ));
        }
        self.network.validate()?;
        let c = &self.cloning;
        if !["greedy", "mcts"].contains(&c.expert.as_str()) {
            return Err(Invalid::new(
                "cloning.expert",
                format!("must be \"greedy\" or \"mcts\", got \"{}\"", c.expert),
            ));
        }
        if let Some(l) = c.label_length_m {
            check::positive("cloning.label_length_m", l)?;
        }
        if let Some(n) = c.expert_greedy_samples {
            check::at_least("cloning.expert_greedy_samples", n, 1)?;
        }
        check::at_least("cloning.batch_episodes", c.batch_episodes, 1)?;
        check::positive("cloning.learning_rate", c.learning_rate)?;
        check::non_negative("cloning.value_weight", c.value_weight)?;
        check::non_negative("cloning.reconstruction_weight", c.reconstruction_weight)?;
        check::positive("cloning.max_grad_norm", c.max_grad_norm)?;
        let maps_needed = c.episodes_per_count + c.dagger_rounds * c.dagger_episodes_per_count;
        if maps_needed > self.train_maps_per_count {
            return Err(Invalid::new(
                "cloning.episodes_per_count",
                format!(
                    "cloning and its aggregation rounds use {maps_needed} maps per count; train_maps_per_count has {}",
                    self.train_maps_per_count
                ),
            ));
        }
        if c.dagger_rounds > 0 {
            check::at_least(
                "cloning.dagger_episodes_per_count",
                c.dagger_episodes_per_count,
                1,
            )?;
            check::at_least("cloning.dagger_epochs", c.dagger_epochs, 1)?;
        }
        if let Some(t) = &c.takeover {
            check::at_least(
                "cloning.takeover.stall_window_steps",
                t.stall_window_steps,
                1,
            )?;
            check::positive("cloning.takeover.stall_distance_m", t.stall_distance_m)?;
            check::at_least("cloning.takeover.expert_steps", t.expert_steps, 1)?;
            check::positive("cloning.takeover.expert_weight", t.expert_weight)?;
            if let Some(r) = &t.revisit {
                check::at_least("cloning.takeover.revisit.after_steps", r.after_steps, 1)?;
                check::at_least(
                    "cloning.takeover.revisit.within_steps",
                    r.within_steps,
                    r.after_steps,
                )?;
                check::positive("cloning.takeover.revisit.distance_m", r.distance_m)?;
            }
        }
        let p = &self.ppo;
        check::at_least("ppo.envs", p.envs, 1)?;
        check::at_least("ppo.horizon_steps", p.horizon_steps, 1)?;
        check::at_least("ppo.minibatches", p.minibatches, 1)?;
        if !p.envs.is_multiple_of(p.minibatches) {
            return Err(Invalid::new(
                "ppo.minibatches",
                format!("must divide ppo.envs ({})", p.envs),
            ));
        }
        check::positive("ppo.learning_rate", p.learning_rate)?;
        check::probability_open("ppo.gamma", p.gamma)?;
        if !(0.0..=1.0).contains(&p.gae_lambda) {
            return Err(Invalid::new(
                "ppo.gae_lambda",
                format!("must be in [0, 1], got {}", p.gae_lambda),
            ));
        }
        check::positive("ppo.clip", p.clip)?;
        check::non_negative("ppo.value_weight", p.value_weight)?;
        check::non_negative("ppo.entropy_weight", p.entropy_weight)?;
        check::non_negative("ppo.reconstruction_weight", p.reconstruction_weight)?;
        check::positive("ppo.max_grad_norm", p.max_grad_norm)?;
        check::at_least("ppo.eval_every_iterations", p.eval_every_iterations, 1)?;
        check::at_least(
            "ppo.checkpoint_every_iterations",
            p.checkpoint_every_iterations,
            1,
        )?;
        if p.curriculum.first().map(|s| s.from_iteration) != Some(0) {
            return Err(Invalid::new(
                "ppo.curriculum",
                "the first stage must start at iteration 0",
            ));
        }
        for (i, s) in p.curriculum.iter().enumerate() {
            if i > 0 && s.from_iteration <= p.curriculum[i - 1].from_iteration {
                return Err(Invalid::new(
                    "ppo.curriculum",
                    "stages must start at increasing iterations",
                ));
            }
            if s.obstacles.is_empty()
                || s.obstacles
                    .iter()
                    .any(|n| !self.obstacle_counts.contains(n))
            {
                return Err(Invalid::new(
                    "ppo.curriculum",
                    format!(
                        "every stage needs obstacle counts out of obstacle_counts {:?}",
                        self.obstacle_counts
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Obstacle counts of PPO iteration `iteration`.
    fn curriculum_at(&self, iteration: usize) -> &[usize] {
        let stage = self
            .ppo
            .curriculum
            .iter()
            .rev()
            .find(|s| s.from_iteration <= iteration);
        &stage.expect("validated: a stage starts at 0").obstacles
    }
}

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
    /// Planner configuration files (the expert's and greedy's for the baseline).
    pub planners_dir: PathBuf,
}

/// Phases of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Phase {
    Cloning,
    Ppo,
    Done,
}

/// One row of `training.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurveRow {
    /// "cloning" (one row per epoch) or "ppo" (one row per iteration).
    pub phase: String,
    /// Epoch or iteration, from 1.
    pub iteration: usize,
    /// Environment policy steps consumed so far (expert steps included).
    pub policy_steps: u64,
    /// Training episodes that ended in this iteration (the demonstrations for cloning).
    pub episodes: usize,
    /// Mean reward of those episodes (sum of normalised step rewards).
    pub mean_episode_reward: Option<f64>,
    /// Cloning: the action loss ([`ActionLoss`]). PPO: the clipped surrogate loss.
    pub actor_loss: f64,
    pub value_loss: f64,
    pub reconstruction_loss: f64,
    /// Mean reward and failure percentage on the held-out maps, when evaluated.
    pub eval_reward: Option<f64>,
    pub eval_failure_pct: Option<f64>,
    /// Wall time since the start of training, s.
    pub wall_s: f64,
}

/// A policy's results on the held-out maps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalSummary {
    pub reward_mean: f64,
    pub failure_pct: f64,
    /// (obstacle count, mean reward, failure %) per count.
    pub per_count: Vec<(usize, f64, f64)>,
}

impl EvalSummary {
    fn of(results: &[(usize, f64, bool)], counts: &[usize]) -> Self {
        let stats = |rs: Vec<&(usize, f64, bool)>| {
            let n = rs.len().max(1) as f64;
            let reward = rs.iter().map(|r| r.1).sum::<f64>() / n;
            let failed = rs.iter().filter(|r| !r.2).count() as f64 / n * 100.0;
            (reward, failed)
        };
        let (reward_mean, failure_pct) = stats(results.iter().collect());
        let per_count = counts
            .iter()
            .map(|&c| {
                let (r, f) = stats(results.iter().filter(|r| r.0 == c).collect());
                (c, r, f)
            })
            .collect();
        Self {
            reward_mean,
            failure_pct,
            per_count,
        }
    }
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

struct Checkpoint {
    dir: PathBuf,
}

impl Checkpoint {
    fn state_path(&self) -> PathBuf {
        self.dir.join("state.json")
    }
    fn weights_path(&self) -> PathBuf {
        self.dir.join("weights.safetensors")
    }
    fn best_path(&self) -> PathBuf {
        self.dir.join("best.safetensors")
    }
    /// The weights aggregation round `round` collected its episodes with.
    fn round_path(&self, round: usize) -> PathBuf {
        self.dir
            .join(format!("aggregation{}.safetensors", round + 1))
    }

    fn save(&self, vs: &nn::VarStore, state: &TrainState) -> anyhow::Result<()> {
        std::fs::create_dir_all(&self.dir)
            .with_context(|| format!("cannot create {}", self.dir.display()))?;
        save_weights(vs, &self.weights_path())?;
        write_atomic(&self.state_path(), &serde_json::to_vec_pretty(state)?)
    }

    fn load(&self) -> anyhow::Result<TrainState> {
        let path = self.state_path();
        let text = std::fs::read(&path)
            .with_context(|| format!("cannot read {} (nothing to resume?)", path.display()))?;
        serde_json::from_slice(&text)
            .with_context(|| format!("{}: not a training state", path.display()))
    }
}

/// Everything a run works with.
struct Trainer<'a> {
    cfg: &'a TrainConfig,
    config: &'a ExperimentConfig,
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
}

/// `wtln train`: runs (or resumes) the whole recipe and writes the policy.
pub fn run(opts: &TrainOptions) -> anyhow::Result<()> {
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
    let train_pool = MapPool::generate(
        config,
        cfg.train_map_seed,
        &cfg.obstacle_counts,
        cfg.train_maps_per_count,
    )?;
    let eval_pool = MapPool::generate(
        config,
        cfg.eval_map_seed,
        &cfg.obstacle_counts,
        cfg.eval_maps_per_count,
    )?;

    let shape = ObservationShape::of(config, &cfg.network);
    let vs = nn::VarStore::new(Device::Cpu);
    let net = PolicyNet::new(
        &vs.root(),
        &cfg.network,
        shape,
        config.episode.action_half_extent_m,
    );
    let state = if opts.resume {
        let state = checkpoint.load()?;
        if &state.config != cfg {
            bail!(
                "{} was made with a different recipe than {}; resume with the same train.toml",
                checkpoint.state_path().display(),
                opts.config.display()
            );
        }
        super::network::load_weights(&vs, &checkpoint.weights_path())?;
        eprintln!(
            "resuming: phase {:?}, {} cloning epochs and {} PPO iterations done",
            state.phase, state.cloning_epochs_done, state.ppo_iterations_done
        );
        state
    } else {
        if let Some(path) = &cfg.initial_weights {
            super::network::load_weights(&vs, path)?;
            eprintln!("starting from {}", path.display());
        }
        let greedy_eval = evaluate_planner("greedy", &files, config, &eval_pool)?;
        eprintln!(
            "greedy on the held-out maps: {:.2} reward, {:.1} % failures",
            greedy_eval.reward_mean, greedy_eval.failure_pct
        );
        TrainState {
            config: cfg.clone(),
            phase: Phase::Cloning,
            cloning_epochs_done: 0,
            ppo_iterations_done: 0,
            policy_steps: 0,
            rows: Vec::new(),
            greedy_eval,
            best: None,
            wall_s: 0.0,
        }
    };
    let wall_before_s = state.wall_s;
    let mut t = Trainer {
        cfg,
        config,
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
    };
    if t.state.phase == Phase::Cloning {
        t.clone_expert()?;
    }
    if t.state.phase == Phase::Ppo {
        t.ppo()?;
    }
    t.finish(opts)
}

impl<'a> Trainer<'a> {
    fn wall_s(&self) -> f64 {
        self.wall_before_s + self.started.elapsed().as_secs_f64()
    }

    fn save_checkpoint(&mut self) -> anyhow::Result<()> {
        self.state.wall_s = self.wall_s();
        self.checkpoint.save(&self.vs, &self.state)
    }

    /// Evaluates the current weights; keeps them as the best if they are.
    fn evaluate_and_keep(&mut self, phase: Phase, iteration: usize) -> anyhow::Result<EvalSummary> {
        let started = Instant::now();
        self.progress.doing("held-out evaluation");
        let eval = evaluate_network(&self.net, self.config, self.eval_pool)?;
        self.progress.doing("");
        let better = self
            .state
            .best
            .as_ref()
            .is_none_or(|b| eval.reward_mean > b.eval.reward_mean);
        self.progress.say(format!(
            "  held-out: {:.2} reward, {:.1} % failures [{}] (greedy {:.2}, {:.1} %), {:.0} s{}",
            eval.reward_mean,
            eval.failure_pct,
            eval.per_count
                .iter()
                .map(|(n, r, f)| format!("n={n}: {r:.2}/{f:.0} %"))
                .collect::<Vec<_>>()
                .join(", "),
            self.state.greedy_eval.reward_mean,
            self.state.greedy_eval.failure_pct,
            started.elapsed().as_secs_f64(),
            if better { "  [best so far]" } else { "" }
        ));
        if better {
            std::fs::create_dir_all(&self.checkpoint.dir)?;
            save_weights(&self.vs, &self.checkpoint.best_path())?;
            self.state.best = Some(Best {
                phase,
                iteration,
                eval: eval.clone(),
            });
        }
        Ok(eval)
    }

    /// Behaviour cloning: demonstrations, then `epochs` passes.
    fn clone_expert(&mut self) -> anyhow::Result<()> {
        let cfg = self.cfg;
        let c = &cfg.cloning;
        let total = c.epochs + c.dagger_rounds * c.dagger_epochs;
        if total == 0 {
            self.state.phase = Phase::Ppo;
            return Ok(());
        }
        let started = Instant::now();
        self.progress = Progress::new(total as u64, self.state.cloning_epochs_done as u64, "cloning epochs");
        self.progress.doing("expert demonstrations");
        let mut data = self.demonstrations()?;
        let steps: usize = data.iter().map(|d| d.labels.len()).sum();
        let mut collected_reward = mean_reward(&data);
        self.progress.say(format!(
            "cloning: {} expert episodes, {steps} policy steps, mean reward {collected_reward:.2}, {:.0} s",
            data.len(),
            started.elapsed().as_secs_f64()
        ));
        if self.state.cloning_epochs_done == 0 {
            self.state.policy_steps = steps as u64;
        }
        let done = self.state.cloning_epochs_done;
        // After a resume, the rounds already collected are collected again
        // from the weights they were collected with (rollouts are deterministic).
        for round in 0..c.dagger_rounds {
            if self.round_start(round) < done {
                let vs = nn::VarStore::new(Device::Cpu);
                let net = PolicyNet::new(
                    &vs.root(),
                    &cfg.network,
                    self.shape,
                    self.net.action_half_extent_m(),
                );
                super::network::load_weights(&vs, &self.checkpoint.round_path(round))?;
                let (new, reward) = self.aggregate(round, &net)?;
                data.extend(new);
                collected_reward = reward;
            }
        }
        let mut opt = nn::Adam::default().build(&self.vs, c.learning_rate)?;
        for epoch in done..total {
            if let Some(round) = (0..c.dagger_rounds).find(|&r| self.round_start(r) == epoch) {
                std::fs::create_dir_all(&self.checkpoint.dir)?;
                save_weights(&self.vs, &self.checkpoint.round_path(round))?;
                let (new, reward) = self.aggregate(round, &self.net)?;
                self.state.policy_steps += new.iter().map(|d| d.labels.len() as u64).sum::<u64>();
                data.extend(new);
                collected_reward = reward;
            }
            let mut rng = ChaCha8Rng::seed_from_u64(mix_seed(&[cfg.seed, 0xc10e, epoch as u64]));
            let batches = episode_batches(&data, c.batch_episodes, &mut rng);
            let (mut sums, mut weight) = ([0.0f64; 3], 0.0);
            for batch in &batches {
                // Each batch sees the world under one of its symmetries (or as drawn).
                let symmetry = Symmetry::new(if c.symmetry_augmentation {
                    rng.random_range(0..Symmetry::COUNT)
                } else {
                    0
                });
                let losses = self.cloning_step(&mut opt, &data, batch, symmetry)?;
                let n = batch.iter().map(|&i| data[i].labels.len()).sum::<usize>() as f64;
                for k in 0..3 {
                    sums[k] += losses[k] * n;
                }
                weight += n;
            }
            let [actor, value, recon] = sums.map(|s| s / weight);
            self.progress.inc();
            self.progress.say(format!(
                "cloning epoch {}/{total}: {} episodes, action {actor:.4}, value {value:.4}, reconstruction {recon:.4}, {:.0} s",
                epoch + 1,
                data.len(),
                self.wall_s()
            ));
            // Evaluate where a stage of the schedule ends: after plain
            // cloning and after each aggregation round.
            let stage_end = (0..=c.dagger_rounds).any(|r| self.round_start(r) == epoch + 1);
            let eval = if stage_end {
                Some(self.evaluate_and_keep(Phase::Cloning, epoch + 1)?)
            } else {
                None
            };
            self.state.rows.push(CurveRow {
                phase: "cloning".into(),
                iteration: epoch + 1,
                policy_steps: self.state.policy_steps,
                episodes: data.len(),
                mean_episode_reward: Some(collected_reward),
                actor_loss: actor,
                value_loss: value,
                reconstruction_loss: recon,
                eval_reward: eval.as_ref().map(|e| e.reward_mean),
                eval_failure_pct: eval.as_ref().map(|e| e.failure_pct),
                wall_s: self.wall_s(),
            });
            self.state.cloning_epochs_done = epoch + 1;
            if epoch + 1 == total {
                self.state.phase = Phase::Ppo;
            }
            self.save_checkpoint()?;
        }
        if self.state.cloning_epochs_done >= total {
            self.state.phase = Phase::Ppo;
        }
        self.progress.finish();
        Ok(())
    }

    /// The cloning epoch before which aggregation round `round` collects its data.
    fn round_start(&self, round: usize) -> usize {
        let c = &self.cfg.cloning;
        c.epochs + round * c.dagger_epochs
    }

    /// DAgger round `round`: `net` (mean action) drives on fresh training
    /// maps while the expert labels every state it visits. Returns the
    /// labelled episodes and their mean reward (the policy's).
    fn aggregate(
        &self,
        round: usize,
        net: &PolicyNet,
    ) -> anyhow::Result<(Vec<Demonstration>, f64)> {
        let c = &self.cfg.cloning;
        let started = Instant::now();
        self.progress.doing(format!("aggregation round {}", round + 1));
        let first = c.episodes_per_count + round * c.dagger_episodes_per_count;
        let scenes: Vec<&Scene> = self
            .train_pool
            .scenes
            .iter()
            .flat_map(|maps| &maps[first..first + c.dagger_episodes_per_count])
            .collect();
        let (files, config) = (&self.files, self.config);
        let make = || make_expert(c, files, config);
        let labeller = Labeller {
            make: &make,
            label: c.label,
            takeover: c.takeover.as_ref(),
        };
        let runs = lockstep(net, self.config, &scenes, Some(&labeller))?;
        let demos: Vec<Demonstration> = runs.into_iter().filter_map(|r| r.demonstration).collect();
        let reward = mean_reward(&demos);
        let expert_steps: usize = demos
            .iter()
            .map(|d| d.expert_labelled.iter().filter(|&&e| e).count())
            .sum();
        self.progress.doing("");
        self.progress.say(format!(
            "aggregation round {}: {} policy episodes (mean reward {reward:.2}, {:.0} % succeeded), {} labelled steps ({expert_steps} by the expert), {:.0} s",
            round + 1,
            demos.len(),
            demos.iter().filter(|d| d.succeeded).count() as f64 / demos.len().max(1) as f64 * 100.0,
            demos.iter().map(|d| d.labels.len()).sum::<usize>(),
            started.elapsed().as_secs_f64()
        ));
        Ok((demos, reward))
    }

    /// Expert episodes on the first `episodes_per_count` training maps of every count.
    fn demonstrations(&self) -> anyhow::Result<Vec<Demonstration>> {
        let (c, files, config, pool) =
            (&self.cfg.cloning, &self.files, self.config, self.train_pool);
        let jobs: Vec<(usize, usize)> = (0..pool.counts.len())
            .flat_map(|k| (0..c.episodes_per_count).map(move |i| (k, i)))
            .collect();
        jobs.par_iter()
            .map(|&(k, i)| {
                let mut expert = make_expert(c, files, config)?;
                demonstrate(&pool.scenes[k][i], config, expert.as_mut(), c.label)
            })
            .collect()
    }

    /// One gradient step on whole episodes; returns the (action, value,
    /// reconstruction) losses.
    fn cloning_step(
        &self,
        opt: &mut nn::Optimizer,
        demos: &[Demonstration],
        batch: &[usize],
        symmetry: Symmetry,
    ) -> anyhow::Result<[f64; 3]> {
        let c = &self.cfg.cloning;
        let b = batch.len();
        let t = batch
            .iter()
            .map(|&i| demos[i].labels.len())
            .max()
            .unwrap_or(0);
        let mut obs: Vec<&PolicyObservation> = Vec::with_capacity(t * b);
        let mut labels = Vec::with_capacity(t * b * 2);
        let mut targets = Vec::with_capacity(t * b);
        let mut valid = Vec::with_capacity(t * b);
        let mut expert = Vec::with_capacity(t * b);
        let returns: Vec<Vec<f32>> = batch
            .iter()
            .map(|&i| demos[i].returns(self.cfg.ppo.gamma))
            .collect();
        for step in 0..t {
            for (&i, returns) in batch.iter().zip(&returns) {
                let d = &demos[i];
                // Past its end an episode repeats its last step, masked out.
                let s = step.min(d.labels.len() - 1);
                obs.push(&d.observations[s]);
                labels.extend_from_slice(&d.labels[s]);
                targets.push(returns[s]);
                valid.push(if step < d.labels.len() { 1.0f32 } else { 0.0 });
                expert.push(if d.expert_labelled[s] { 1.0f32 } else { 0.0 });
            }
        }
        let raw = ObservationBatch::from_observations(self.shape, &obs)?;
        let batch_obs = ObservationBatch {
            maps: symmetry.maps(&raw.maps),
            local: symmetry.local(&raw.local),
            state: symmetry.state(&raw.state),
        };
        let (t, b) = (t as i64, b as i64);
        let keep = Tensor::ones([t, b], (Kind::Float, Device::Cpu));
        let _ = keep.get(0).fill_(0.0);
        let init = LstmState::zeros(b, self.cfg.network.lstm_hidden);
        let (heads, recon) = self.net.sequence(&batch_obs, t, b, &init, &keep);
        let valid = Tensor::from_slice(&valid);
        let n = valid.sum(Kind::Float);
        let scale = self.net.action_half_extent_m();
        let labels = symmetry.vectors(&Tensor::from_slice(&labels).view([t * b, 2]));
        let squared_error = |labels: &Tensor| {
            ((&heads.mean - labels) / scale)
                .square()
                .sum_dim_intlist(1, false, Kind::Float)
        };
        let expert_loss = match c.action_loss {
            ActionLoss::SquaredError => squared_error(&labels),
            ActionLoss::DirectionAndLength => {
                let length = |v: &Tensor| {
                    v.square()
                        .sum_dim_intlist(1, false, Kind::Float)
                        .clamp_min(1e-12)
                        .sqrt()
                };
                let (got, want) = (length(&heads.mean), length(&labels));
                let cosine =
                    (&heads.mean * &labels).sum_dim_intlist(1, false, Kind::Float) / (&got * &want);
                // An expert that stays put (no valid candidate) gives no direction.
                let directed = want.gt(1e-3).to_kind(Kind::Float);
                let target = match c.label_length_m {
                    Some(l) => want.ones_like() * l,
                    None => want,
                };
                (cosine.neg() + 1.0) * directed + ((got - target) / scale).square()
            }
        };
        // Where the policy drove, its own action is kept by squared error,
        // whatever the expert's loss.
        let per_step = match &c.takeover {
            Some(t) => {
                let expert = Tensor::from_slice(&expert);
                &expert * t.expert_weight * expert_loss
                    + (expert.ones_like() - &expert) * squared_error(&labels)
            }
            None => expert_loss,
        };
        let action = (per_step * &valid).sum(Kind::Float) / &n;
        let value =
            (heads
                .value
                .huber_loss(&Tensor::from_slice(&targets), tch::Reduction::None, 1.0)
                * &valid)
                .sum(Kind::Float)
                / &n;
        let recon = (recon * &valid).sum(Kind::Float) / &n;
        let loss = &action + &value * c.value_weight + &recon * c.reconstruction_weight;
        opt.backward_step_clip_norm(&loss, c.max_grad_norm);
        Ok([
            action.double_value(&[]),
            value.double_value(&[]),
            recon.double_value(&[]),
        ])
    }

    /// Recurrent PPO from the current weights.
    fn ppo(&mut self) -> anyhow::Result<()> {
        let cfg = self.cfg;
        let p = &cfg.ppo;
        let mut opt = nn::Adam::default().build(&self.vs, p.learning_rate)?;
        let hidden = self.cfg.network.lstm_hidden;
        let first = self.state.ppo_iterations_done;
        let mut envs = self.make_envs(first)?;
        let mut lstm = LstmState::zeros(p.envs as i64, hidden);
        let mut keep = vec![0.0f32; p.envs];
        self.progress = Progress::new(p.iterations as u64, first as u64, "PPO iterations");
        for iteration in first..p.iterations {
            let iteration_started = Instant::now();
            tch::manual_seed(mix_seed(&[self.cfg.seed, 0x990, iteration as u64]) as i64);
            let allowed = cfg.curriculum_at(iteration).to_vec();
            let rollout = self.rollout(&mut envs, &mut lstm, &mut keep, &allowed)?;
            self.state.policy_steps += (p.envs * p.horizon_steps) as u64;
            let actor_on = iteration >= p.critic_warmup_iterations;
            let losses = self.ppo_update(&mut opt, &rollout, actor_on)?;
            let steps_per_s =
                (p.envs * p.horizon_steps) as f64 / iteration_started.elapsed().as_secs_f64();
            let done = iteration + 1;
            let evaluate = done % p.eval_every_iterations == 0 || done == p.iterations;
            let eval = if evaluate {
                Some(self.evaluate_and_keep(Phase::Ppo, done)?)
            } else {
                None
            };
            let mean_reward = (!rollout.ended.is_empty())
                .then(|| rollout.ended.iter().sum::<f64>() / rollout.ended.len() as f64);
            self.progress.inc();
            self.progress.say(format!(
                "ppo {done}/{}: obstacles {allowed:?}, {} episodes ended{}, policy {:.4}, value {:.4}, std {:.2} m, {steps_per_s:.0} policy steps/s, {:.0} s",
                p.iterations,
                rollout.ended.len(),
                mean_reward.map_or(String::new(), |r| format!(" (mean reward {r:.2})")),
                losses[0],
                losses[1],
                losses[3],
                self.wall_s()
            ));
            self.state.rows.push(CurveRow {
                phase: "ppo".into(),
                iteration: done,
                policy_steps: self.state.policy_steps,
                episodes: rollout.ended.len(),
                mean_episode_reward: mean_reward,
                actor_loss: losses[0],
                value_loss: losses[1],
                reconstruction_loss: losses[2],
                eval_reward: eval.as_ref().map(|e| e.reward_mean),
                eval_failure_pct: eval.as_ref().map(|e| e.failure_pct),
                wall_s: self.wall_s(),
            });
            self.state.ppo_iterations_done = done;
            if done == p.iterations {
                self.state.phase = Phase::Done;
            }
            if done % p.checkpoint_every_iterations == 0 || done == p.iterations {
                self.save_checkpoint()?;
            }
        }
        if p.iterations == 0 || first >= p.iterations {
            self.state.phase = Phase::Done;
        }
        self.progress.finish();
        Ok(())
    }

    /// Fresh environments for PPO starting at `iteration`.
    fn make_envs(&self, iteration: usize) -> anyhow::Result<Vec<TrainEnv<'a>>> {
        let allowed = self.cfg.curriculum_at(iteration);
        (0..self.cfg.ppo.envs)
            .map(|e| {
                let mut rng = ChaCha8Rng::seed_from_u64(mix_seed(&[
                    self.cfg.seed,
                    0xe4,
                    iteration as u64,
                    e as u64,
                ]));
                let scene = self.train_pool.draw(allowed, &mut rng);
                TrainEnv::new(self.config, scene, rng)
            })
            .collect()
    }

    /// Steps every environment `horizon_steps` times with sampled actions.
    /// `lstm` and `keep` (0.0 where an episode starts at the next step)
    /// carry over between iterations.
    fn rollout(
        &self,
        envs: &mut [TrainEnv<'a>],
        lstm: &mut LstmState,
        keep: &mut [f32],
        allowed: &[usize],
    ) -> anyhow::Result<Rollout> {
        let p = &self.cfg.ppo;
        let (s, e) = (p.horizon_steps, p.envs);
        let initial = lstm.detach();
        let mut steps = Vec::with_capacity(s);
        let mut ended = Vec::new();
        let mut keeps = Vec::with_capacity(s * e);
        let mut rewards = Vec::with_capacity(s * e);
        let mut dones = Vec::with_capacity(s * e);
        let scale = self.net.action_half_extent_m();
        let pool = self.train_pool;
        for _ in 0..s {
            let observations: Vec<PolicyObservation> =
                envs.par_iter_mut().map(|env| env.observation()).collect();
            let refs: Vec<&PolicyObservation> = observations.iter().collect();
            let obs = ObservationBatch::from_observations(self.shape, &refs)?;
            let keep_t = Tensor::from_slice(keep);
            keeps.extend_from_slice(keep);
            let (heads, next) = tch::no_grad(|| self.net.step(&obs, &lstm.masked(&keep_t)));
            *lstm = next;
            let std = heads.log_std.exp();
            let action = &heads.mean + &std * Tensor::randn_like(&heads.mean);
            let log_prob = gaussian_log_prob(&action, &heads.mean, &heads.log_std);
            let deltas: Vec<f64> = Vec::<f64>::try_from(
                action
                    .clamp(-scale, scale)
                    .to_kind(Kind::Double)
                    .flatten(0, -1),
            )
            .map_err(|e| anyhow!("reading actions: {e}"))?;
            let outcomes: Vec<_> = envs
                .par_iter_mut()
                .enumerate()
                .map(|(i, env)| {
                    env.step(Vec2::new(deltas[2 * i], deltas[2 * i + 1]), pool, allowed)
                })
                .collect();
            for (i, o) in outcomes.iter().enumerate() {
                rewards.push(o.reward as f32);
                dones.push(if o.done { 1.0f32 } else { 0.0 });
                keep[i] = if o.done { 0.0 } else { 1.0 };
                if let Some(end) = o.ended {
                    ended.push(end.reward);
                }
            }
            steps.push(StepRecord {
                obs,
                action,
                log_prob,
                value: heads.value,
            });
        }
        // The value after the last step bootstraps the unfinished episodes.
        let observations: Vec<PolicyObservation> =
            envs.par_iter_mut().map(|env| env.observation()).collect();
        let refs: Vec<&PolicyObservation> = observations.iter().collect();
        let obs = ObservationBatch::from_observations(self.shape, &refs)?;
        let keep_t = Tensor::from_slice(keep);
        let (heads, _) = tch::no_grad(|| self.net.step(&obs, &lstm.masked(&keep_t)));
        let values: Vec<f32> = Vec::<f32>::try_from(
            Tensor::stack(
                &steps
                    .iter()
                    .map(|r| r.value.shallow_clone())
                    .collect::<Vec<_>>(),
                0,
            )
            .flatten(0, -1),
        )
        .map_err(|e| anyhow!("reading values: {e}"))?;
        let last_value: Vec<f32> =
            Vec::<f32>::try_from(heads.value).map_err(|e| anyhow!("reading values: {e}"))?;
        let (advantages, returns) = gae(
            &rewards,
            &values,
            &dones,
            &last_value,
            e,
            p.gamma,
            p.gae_lambda,
        );
        let t = s as i64;
        let en = e as i64;
        let (c, m, l) = (
            self.shape.map_channels,
            self.shape.map_side,
            self.shape.local_side,
        );
        let stack = |f: &dyn Fn(&StepRecord) -> Tensor| {
            Tensor::stack(&steps.iter().map(f).collect::<Vec<_>>(), 0)
        };
        Ok(Rollout {
            maps: stack(&|r| r.obs.maps.shallow_clone()).view([t, en, c, m, m]),
            local: stack(&|r| r.obs.local.shallow_clone()).view([t, en, 1, l, l]),
            state: stack(&|r| r.obs.state.shallow_clone()).view([t, en, -1]),
            actions: stack(&|r| r.action.shallow_clone()).view([t, en, 2]),
            log_probs: stack(&|r| r.log_prob.shallow_clone()).view([t, en]),
            keep: Tensor::from_slice(&keeps).view([t, en]),
            advantages: Tensor::from_slice(&advantages).view([t, en]),
            returns: Tensor::from_slice(&returns).view([t, en]),
            initial,
            ended,
        })
    }

    /// PPO epochs over minibatches of whole environment sequences; returns
    /// the mean (surrogate, value, reconstruction, action std) over the steps.
    fn ppo_update(
        &self,
        opt: &mut nn::Optimizer,
        r: &Rollout,
        actor_on: bool,
    ) -> anyhow::Result<[f64; 4]> {
        let p = &self.cfg.ppo;
        let (t, e) = (p.horizon_steps as i64, p.envs as i64);
        let per = e / p.minibatches as i64;
        let (c, m, l) = (
            self.shape.map_channels,
            self.shape.map_side,
            self.shape.local_side,
        );
        let mut sums = [0.0f64; 4];
        let mut count = 0.0;
        for _ in 0..p.epochs {
            let order = Tensor::randperm(e, (Kind::Int64, Device::Cpu));
            for k in 0..p.minibatches as i64 {
                let idx = order.narrow(0, k * per, per);
                let n = t * per;
                let obs = ObservationBatch {
                    maps: r.maps.index_select(1, &idx).reshape([n, c, m, m]),
                    local: r.local.index_select(1, &idx).reshape([n, 1, l, l]),
                    state: r.state.index_select(1, &idx).reshape([n, -1]),
                };
                let init = LstmState {
                    h: r.initial.h.index_select(0, &idx),
                    c: r.initial.c.index_select(0, &idx),
                };
                let keep = r.keep.index_select(1, &idx);
                let (heads, recon) = self.net.sequence(&obs, t, per, &init, &keep);
                let actions = r.actions.index_select(1, &idx).reshape([n, 2]);
                let old_log_prob = r.log_probs.index_select(1, &idx).reshape([n]);
                let adv = r.advantages.index_select(1, &idx).reshape([n]);
                let adv = (&adv - adv.mean(Kind::Float)) / (adv.std(true) + 1e-8);
                let returns = r.returns.index_select(1, &idx).reshape([n]);
                let log_prob = gaussian_log_prob(&actions, &heads.mean, &heads.log_std);
                let ratio = (&log_prob - old_log_prob).exp();
                let surrogate = -(&ratio * &adv)
                    .min_other(&(ratio.clamp(1.0 - p.clip, 1.0 + p.clip) * &adv))
                    .mean(Kind::Float);
                let value = heads.value.huber_loss(&returns, tch::Reduction::Mean, 1.0);
                let entropy = gaussian_entropy(&heads.log_std).mean(Kind::Float);
                let recon = recon.mean(Kind::Float);
                let mut loss = &value * p.value_weight + &recon * p.reconstruction_weight;
                if actor_on {
                    loss = loss + &surrogate - &entropy * p.entropy_weight;
                }
                opt.backward_step_clip_norm(&loss, p.max_grad_norm);
                let std = heads.log_std.exp().mean(Kind::Float);
                for (s, v) in sums.iter_mut().zip([&surrogate, &value, &recon, &std]) {
                    *s += v.double_value(&[]);
                }
                count += 1.0;
            }
        }
        Ok(sums.map(|s| s / count))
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
            config: self.cfg,
            config_file: opts.config.display().to_string(),
            policy_steps: self.state.policy_steps,
            wall_s: self.state.wall_s,
            threads: self.cfg.threads,
            best: &self.state.best,
            greedy_eval: &self.state.greedy_eval,
        };
        write_atomic(
            &opts.out.join("training.json"),
            &serde_json::to_vec_pretty(&record)?,
        )?;
        self.state.phase = Phase::Done;
        self.save_checkpoint()?;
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

/// One policy step of the rollout, for all environments.
struct StepRecord {
    obs: ObservationBatch,
    /// Sampled δ before clipping to the square, [E, 2], m.
    action: Tensor,
    log_prob: Tensor,
    value: Tensor,
}

/// A rollout, time-major: `[S, E, …]`.
struct Rollout {
    maps: Tensor,
    local: Tensor,
    state: Tensor,
    actions: Tensor,
    log_probs: Tensor,
    /// 0.0 where an episode starts at that step.
    keep: Tensor,
    advantages: Tensor,
    returns: Tensor,
    /// LSTM state before the first step.
    initial: LstmState,
    /// Rewards of the episodes that ended.
    ended: Vec<f64>,
}

/// The cloning expert: a registered planner, the greedy one possibly with more candidates.
fn make_expert(
    c: &CloningConfig,
    files: &PlannerFiles,
    config: &ExperimentConfig,
) -> anyhow::Result<Box<dyn ViewpointRecommender>> {
    match (c.expert.as_str(), c.expert_greedy_samples) {
        ("greedy", Some(samples)) => {
            let mut g = GreedyConfig::load(&files.path("greedy.toml"))?;
            g.samples = samples;
            Ok(Box::new(GreedyRecommender::new(g)))
        }
        (name, _) => planners::recommender(name, files, config),
    }
}

/// Log density of a diagonal Gaussian, summed over the action's axes.
fn gaussian_log_prob(x: &Tensor, mean: &Tensor, log_std: &Tensor) -> Tensor {
    let z = (x - mean) / log_std.exp();
    (z.square() * -0.5 - log_std - 0.5 * (2.0 * std::f64::consts::PI).ln()).sum_dim_intlist(
        1,
        false,
        Kind::Float,
    )
}

fn gaussian_entropy(log_std: &Tensor) -> Tensor {
    (log_std + 0.5 * (1.0 + (2.0 * std::f64::consts::PI).ln())).sum_dim_intlist(
        1,
        false,
        Kind::Float,
    )
}

/// Generalised advantage estimation over a time-major [S, E] rollout; an
/// episode's end (success, failure or timeout) stops the bootstrap.
/// Returns (advantages, returns = advantages + values).
fn gae(
    rewards: &[f32],
    values: &[f32],
    dones: &[f32],
    last_value: &[f32],
    envs: usize,
    gamma: f64,
    lambda: f64,
) -> (Vec<f32>, Vec<f32>) {
    let steps = rewards.len() / envs;
    let mut adv = vec![0.0f32; rewards.len()];
    for (e, &last) in last_value.iter().enumerate().take(envs) {
        let mut running = 0.0f64;
        for t in (0..steps).rev() {
            let i = t * envs + e;
            let next_value = if t + 1 == steps {
                last
            } else {
                values[i + envs]
            } as f64;
            let live = 1.0 - dones[i] as f64;
            let delta = rewards[i] as f64 + gamma * next_value * live - values[i] as f64;
            running = delta + gamma * lambda * live * running;
            adv[i] = running as f32;
        }
    }
    let returns = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, returns)
}

/// Episodes in batches of about equal length: shuffled, then sorted by
/// length within groups of four batches, so little of a batch is padding.
fn episode_batches(
    demos: &[Demonstration],
    per_batch: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<Vec<usize>> {
    let mut order: Vec<usize> = (0..demos.len()).collect();
    order.shuffle(rng);
    let mut batches = Vec::new();
    for group in order.chunks(4 * per_batch) {
        let mut group = group.to_vec();
        group.sort_by_key(|&i| demos[i].labels.len());
        batches.extend(group.chunks(per_batch).map(<[usize]>::to_vec));
    }
    batches.shuffle(rng);
    batches
}

/// The expert of an aggregation round: its factory, the label kind, and
/// whether it takes over where the policy stalls.
struct Labeller<'f> {
    make: &'f (dyn Fn() -> anyhow::Result<Box<dyn ViewpointRecommender>> + Sync),
    label: CloningLabel,
    takeover: Option<&'f TakeoverConfig>,
}

/// One episode of [`lockstep`].
struct Run<'s> {
    episode: Episode<'s>,
    mpc: MpcController,
    reward: f64,
    /// The expert and a shadow MPC that plans for the expert's reference
    /// (for the plan-end label), when the run is labelled.
    expert: Option<(Box<dyn ViewpointRecommender>, PlanEndRecorder)>,
    demonstration: Option<Demonstration>,
    stall: StallWatch,
    /// The expert's label of every step so far, for relabelling the steps
    /// that led into a stall.
    expert_labels: Vec<[f32; 2]>,
}

/// Who drives a policy step under takeover.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Driver {
    Policy,
    /// The expert; `stall_start` on the first step of a takeover.
    Expert {
        stall_start: bool,
    },
}

/// Decides, with takeover, who drives: the expert once the robot made less
/// than the stall distance over the stall window (or, with `revisit`, came
/// back to an earlier position), for the takeover's number of policy steps;
/// the policy otherwise.
#[derive(Debug, Default)]
struct StallWatch {
    /// Robot positions at the starts of the latest policy steps.
    recent: VecDeque<Vec2>,
    /// Policy steps the expert still drives.
    expert_drives_for: usize,
}

impl StallWatch {
    /// Who drives the policy step that starts at `position`.
    fn driver(&mut self, t: &TakeoverConfig, position: Vec2) -> Driver {
        let memory = t
            .revisit
            .as_ref()
            .map_or(0, |r| r.within_steps)
            .max(t.stall_window_steps);
        self.recent.push_back(position);
        if self.recent.len() > memory + 1 {
            self.recent.pop_front();
        }
        // The position `back` policy steps before this one.
        let before = |back: usize| {
            let n = self.recent.len();
            (back < n).then(|| self.recent[n - 1 - back])
        };
        let stalled = before(t.stall_window_steps)
            .is_some_and(|p| (position - p).norm() < t.stall_distance_m);
        let revisited = t.revisit.as_ref().is_some_and(|r| {
            (r.after_steps..=r.within_steps)
                .filter_map(before)
                .any(|p| (position - p).norm() < r.distance_m)
        });
        let stall_start = self.expert_drives_for == 0 && (stalled || revisited);
        if stall_start {
            self.expert_drives_for = t.expert_steps;
        }
        if self.expert_drives_for == 0 {
            return Driver::Policy;
        }
        self.expert_drives_for -= 1;
        // Progress is measured afresh once the policy drives again.
        if self.expert_drives_for == 0 {
            self.recent.clear();
        }
        Driver::Expert { stall_start }
    }
}

/// Runs the network's mean action on every scene, all episodes in lockstep
/// so that each policy step is one batched forward pass. With a labeller,
/// every visited state is also labelled: by the expert, or with takeover
/// by the expert where it drives and by the policy's own action elsewhere.
fn lockstep<'s>(
    net: &PolicyNet,
    config: &'s ExperimentConfig,
    scenes: &[&'s Scene],
    labeller: Option<&Labeller<'_>>,
) -> anyhow::Result<Vec<Run<'s>>> {
    let mut runs: Vec<Run<'s>> = scenes
        .iter()
        .map(|s| {
            let mut mpc = MpcController::new(config.mpc.clone(), config.robot.clone())?;
            mpc.reset(&s.world, &s.start);
            let expert = match labeller {
                Some(l) => {
                    let mut e = (l.make)()?;
                    e.reset(&s.world, planner_seed(s, e.name()))?;
                    let mut shadow = PlanEndRecorder::new(config)?;
                    shadow.reset(&s.world, &s.start);
                    Some((e, shadow))
                }
                None => None,
            };
            Ok(Run {
                episode: Episode::new(s, config, false),
                mpc,
                reward: 0.0,
                demonstration: expert.as_ref().map(|_| Demonstration::default()),
                expert,
                stall: StallWatch::default(),
                expert_labels: Vec::new(),
            })
        })
        .collect::<anyhow::Result<_>>()?;
    let n = runs.len() as i64;
    let mut lstm = LstmState::zeros(n, net.config().lstm_hidden);
    let scale = net.action_half_extent_m();
    let takeover = labeller.and_then(|l| l.takeover);
    while runs.iter().any(|r| r.episode.status() == Status::Running) {
        let observations: Vec<PolicyObservation> = runs
            .par_iter_mut()
            .map(|r| {
                let ctx = r.episode.context();
                PolicyObservation::new(
                    ctx.world,
                    &config.robot,
                    ctx.state,
                    ctx.belief,
                    ctx.local_grid,
                )
            })
            .collect();
        let refs: Vec<&PolicyObservation> = observations.iter().collect();
        let obs = ObservationBatch::from_observations(net.shape(), &refs)?;
        let (heads, next) = tch::no_grad(|| net.step(&obs, &lstm));
        lstm = next;
        let deltas: Vec<f64> = Vec::<f64>::try_from(
            heads
                .mean
                .clamp(-scale, scale)
                .to_kind(Kind::Double)
                .flatten(0, -1),
        )
        .map_err(|e| anyhow!("reading actions: {e}"))?;
        runs.par_iter_mut()
            .zip(observations)
            .enumerate()
            .try_for_each(|(i, (r, o))| -> anyhow::Result<()> {
                if r.episode.status() != Status::Running {
                    return Ok(());
                }
                let position = r.episode.state().position;
                let own = Vec2::new(deltas[2 * i], deltas[2 * i + 1]);
                let mut reference = position + own;
                let driver = match takeover {
                    Some(t) => r.stall.driver(t, position),
                    None => Driver::Policy,
                };
                if let (Some((expert, shadow)), Some(demo), Some(l)) =
                    (&mut r.expert, &mut r.demonstration, labeller)
                {
                    let ctx = r.episode.context();
                    let expert_reference =
                        r.episode
                            .clamp_reference(expert.recommend(&ctx).with_context(|| {
                                format!("expert `{}` on {}", expert.name(), r.episode.scene().label)
                            })?);
                    // Only the plan-end label needs the shadow MPC's plan.
                    let plan_end = (l.label == CloningLabel::MpcPlanEnd)
                        .then(|| {
                            shadow.arm();
                            shadow.control(ctx.world, ctx.state, expert_reference);
                            shadow.plan_end
                        })
                        .flatten();
                    let expert_label = l.label.delta(position, expert_reference, plan_end, scale);
                    r.expert_labels.push(expert_label);
                    demo.observations.push(o);
                    match (takeover, driver) {
                        (None, _) => {
                            demo.labels.push(expert_label);
                            demo.expert_labelled.push(true);
                        }
                        (Some(_), Driver::Policy) => {
                            demo.labels.push([own.x as f32, own.y as f32]);
                            demo.expert_labelled.push(false);
                        }
                        (Some(t), Driver::Expert { stall_start }) => {
                            reference = expert_reference;
                            demo.labels.push(expert_label);
                            demo.expert_labelled.push(true);
                            // The steps that drove into the stall are the
                            // expert's to label too.
                            if stall_start {
                                let n = demo.labels.len();
                                let first = n.saturating_sub(t.stall_window_steps + 1);
                                demo.labels[first..n].copy_from_slice(&r.expert_labels[first..n]);
                                demo.expert_labelled[first..n].fill(true);
                            }
                        }
                    }
                }
                let out = r.episode.advance(reference, &mut r.mpc);
                r.reward += out.reward;
                if let Some(demo) = &mut r.demonstration {
                    demo.rewards.push(out.reward as f32);
                    demo.succeeded = out.status == Status::Succeeded;
                }
                Ok(())
            })?;
    }
    Ok(runs)
}

/// The network's mean action on every held-out map.
pub fn evaluate_network(
    net: &PolicyNet,
    config: &ExperimentConfig,
    pool: &MapPool,
) -> anyhow::Result<EvalSummary> {
    let scenes: Vec<&Scene> = pool.scenes.iter().flatten().collect();
    let results: Vec<(usize, f64, bool)> = lockstep(net, config, &scenes, None)?
        .iter()
        .map(|r| {
            (
                r.episode.scene().obstacle_count,
                r.reward,
                r.episode.status() == Status::Succeeded,
            )
        })
        .collect();
    Ok(EvalSummary::of(&results, &pool.counts))
}

fn mean_reward(demos: &[Demonstration]) -> f64 {
    demos.iter().map(Demonstration::reward).sum::<f64>() / demos.len().max(1) as f64
}

/// Runs a registered planner on every held-out map (in parallel).
pub fn evaluate_planner(
    name: &str,
    files: &PlannerFiles,
    config: &ExperimentConfig,
    pool: &MapPool,
) -> anyhow::Result<EvalSummary> {
    let scenes: Vec<&crate::world::Scene> = pool.scenes.iter().flatten().collect();
    let results = scenes
        .par_iter()
        .map(|scene| {
            let mut planner = planners::recommender(name, files, config)?;
            let mut mpc = MpcController::new(config.mpc.clone(), config.robot.clone())?;
            let (record, _) = run_episode(scene, config, planner.as_mut(), &mut mpc, false)?;
            Ok((scene.obstacle_count, record.reward, record.success))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    Ok(EvalSummary::of(&results, &pool.counts))
}

fn write_curve(path: &Path, rows: &[CurveRow]) -> anyhow::Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))?;
    write_atomic(path, &bytes)
}

static FONT: Once = Once::new();

/// The curve: cloning losses by epoch (left) and rewards by policy step
/// (right: training episodes, held-out evaluations, greedy's held-out reward).
fn plot_curve(path: &Path, rows: &[CurveRow], greedy: &EvalSummary) -> anyhow::Result<()> {
    use plotters::prelude::*;
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/DejaVuSans.ttf");
        // The font is part of the repository; failing to parse it is a build defect.
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .unwrap_or_else(|_| panic!("the shipped font is a valid TTF"));
    });
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::new(path, (1200, 500)).into_drawing_area();
        root.fill(&WHITE)?;
        let cloning: Vec<&CurveRow> = rows.iter().filter(|r| r.phase == "cloning").collect();
        let ppo: Vec<&CurveRow> = rows.iter().filter(|r| r.phase == "ppo").collect();
        // A stage without cloning epochs (PPO alone) gets the reward panel only.
        let right = if cloning.is_empty() {
            root.clone()
        } else {
            let (left, right) = root.split_horizontally(480);
            let max_loss = cloning
                .iter()
                .map(|r| r.actor_loss.max(r.value_loss))
                .fold(1e-3, f64::max);
            let mut chart = ChartBuilder::on(&left)
                .caption("behaviour cloning", ("sans-serif", 20))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(55)
                .build_cartesian_2d(
                    0f64..(cloning.len().max(1) as f64 + 0.5),
                    0f64..max_loss * 1.05,
                )?;
            chart
                .configure_mesh()
                .x_desc("epoch")
                .y_desc("loss")
                .draw()?;
            for (name, color, f) in [
                (
                    "action",
                    BLUE,
                    (|r: &CurveRow| r.actor_loss) as fn(&CurveRow) -> f64,
                ),
                ("value (Huber)", RED, |r: &CurveRow| r.value_loss),
                ("reconstruction (BCE)", GREEN, |r: &CurveRow| {
                    r.reconstruction_loss
                }),
            ] {
                chart
                    .draw_series(LineSeries::new(
                        cloning.iter().map(|r| (r.iteration as f64, f(r))),
                        color.stroke_width(2),
                    ))?
                    .label(name)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;

            right
        };

        let end = rows.last().map_or(1, |r| r.policy_steps) as f64;
        let rewards: Vec<f64> = rows
            .iter()
            .flat_map(|r| [r.mean_episode_reward, r.eval_reward])
            .flatten()
            .chain([greedy.reward_mean])
            .collect();
        let lo = rewards
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .min(0.0);
        let hi = rewards.iter().copied().fold(f64::NEG_INFINITY, f64::max) + 1.0;
        let mut chart = ChartBuilder::on(&right)
            .caption("episode reward", ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..end.max(1.0), lo..hi)?;
        chart
            .configure_mesh()
            .x_desc("policy steps (expert demonstrations included)")
            .y_desc("episode reward")
            .draw()?;
        chart
            .draw_series(LineSeries::new(
                ppo.iter()
                    .filter_map(|r| r.mean_episode_reward.map(|v| (r.policy_steps as f64, v))),
                BLUE.mix(0.6).stroke_width(1),
            ))?
            .label("training episodes (sampled actions)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLUE.stroke_width(2)));
        let evals: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| r.eval_reward.map(|v| (r.policy_steps as f64, v)))
            .collect();
        chart
            .draw_series(LineSeries::new(evals.clone(), RED.stroke_width(2)))?
            .label("held-out maps (mean action)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], RED.stroke_width(2)));
        chart.draw_series(evals.iter().map(|&p| Circle::new(p, 4, RED.filled())))?;
        chart
            .draw_series(LineSeries::new(
                [
                    (0.0, greedy.reward_mean),
                    (end.max(1.0), greedy.reward_mean),
                ],
                BLACK.stroke_width(1),
            ))?
            .label("greedy on the held-out maps")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(1)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_expert_takes_over_a_stalled_robot_for_its_steps() {
        let t = TakeoverConfig {
            stall_window_steps: 3,
            stall_distance_m: 1.0,
            expert_steps: 2,
            expert_weight: 5.0,
            revisit: None,
        };
        let mut watch = StallWatch::default();
        let at = |x: f64| Vec2::new(x, 0.0);
        // Moving 0.5 m per step: 1.5 m over the window, never a stall.
        assert!((0..10).all(|i| watch.driver(&t, at(0.5 * i as f64)) == Driver::Policy));
        // Stopped at 5 m: the window still reaches back to 3.5 m, then 4 m,
        // then 4.5 m (0.5 m < 1 m): the expert drives that step and the
        // next, then progress is measured afresh.
        let stopped: Vec<Driver> = (0..8).map(|_| watch.driver(&t, at(5.0))).collect();
        let (p, start, then) = (
            Driver::Policy,
            Driver::Expert { stall_start: true },
            Driver::Expert { stall_start: false },
        );
        assert_eq!(stopped, [p, p, start, then, p, p, p, start]);
    }

    #[test]
    fn the_expert_takes_over_a_robot_that_circles() {
        let t = TakeoverConfig {
            stall_window_steps: 3,
            stall_distance_m: 1.0,
            expert_steps: 2,
            expert_weight: 5.0,
            revisit: Some(RevisitConfig {
                after_steps: 6,
                within_steps: 30,
                distance_m: 0.5,
            }),
        };
        // A circle of 10 steps of about 1.9 m: never stalled, but back at
        // the start after 10 steps.
        let on_circle = |i: usize| {
            let a = std::f64::consts::TAU * i as f64 / 10.0;
            Vec2::new(3.0 * a.cos(), 3.0 * a.sin())
        };
        let mut watch = StallWatch::default();
        let drivers: Vec<Driver> = (0..14).map(|i| watch.driver(&t, on_circle(i))).collect();
        let (p, start, then) = (
            Driver::Policy,
            Driver::Expert { stall_start: true },
            Driver::Expert { stall_start: false },
        );
        assert_eq!(drivers[..10], [p; 10]);
        assert_eq!(drivers[10..], [start, then, p, p]);
        // A straight run is never a revisit.
        let mut watch = StallWatch::default();
        assert!((0..40).all(|i| watch.driver(&t, Vec2::new(0.5 * i as f64, 0.0)) == p));
    }
}
