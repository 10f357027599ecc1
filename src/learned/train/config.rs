//! The training recipe (`train.toml`): its types, defaults and validation.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::{check, read_toml, ConfigError, Invalid};
use crate::learned::env::CloningLabel;
use crate::learned::network::NetworkConfig;
use crate::recommender::names;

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
    /// Whether `initial_weights` are those of a smaller network that this
    /// one grows (more map channels: `network.context_cells`,
    /// `network.frontier_path`, `network.obstacle_map`): they fill the
    /// leading part of each tensor and the new weights start at zero, so
    /// that training starts from exactly the smaller network's policy.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub grow_initial_weights: bool,
    pub network: NetworkConfig,
    /// Training maps beyond the scenario's random boxes: other scenarios'
    /// random maps (pockets) or floor plans, each under its own settings.
    /// Their maps join the cloning episodes, the aggregation rounds, the
    /// PPO environments' draws and the held-out evaluation, group by group
    /// as the obstacle counts do.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub families: Vec<FamilyConfig>,
    pub cloning: CloningConfig,
    pub ppo: PpoConfig,
}

/// `[[families]]` of a recipe: one more family of training maps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FamilyConfig {
    /// Its name in the log and the training curve.
    pub name: String,
    /// Its settings and maps: random maps at the scenario's
    /// `obstacle_counts` (pocket maps with `[world.pocket]`), or its
    /// `[floorplan]` family; relative to the working directory. Its map
    /// seed is not used.
    pub scenario: PathBuf,
    /// Generator seed of its training maps (not the seed of any table).
    pub train_map_seed: u64,
    /// Training maps per obstacle count (of floor plans: in all). At least
    /// the cloning episodes and aggregation rounds use, as for the
    /// recipe's own maps.
    pub train_maps: usize,
    /// Generator seed and number of its held-out evaluation maps.
    pub eval_map_seed: u64,
    pub eval_maps: usize,
    /// The expert of its cloning episodes and aggregation rounds (default:
    /// `cloning.expert`): where the recipe's expert fails, as MCTS does in
    /// buildings, the labels come from one that does not.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expert: Option<String>,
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
            grow_initial_weights: false,
            network: NetworkConfig::default(),
            families: Vec::new(),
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
    /// action is fitted to, m. With `"cross_entropy"`: every expert label
    /// (and alternative) is moved along its direction to this length (each
    /// axis clamped to the action square) before it is spread over the
    /// grid. Omitted: the label's own length.
    pub label_length_m: Option<f64>,
    /// With `action_loss = "cross_entropy"`: width of the Gaussian kernel
    /// that spreads a label over the grid's feasible points, m; 0: the
    /// nearest feasible point alone.
    pub grid_label_spread_m: f64,
    /// Record the expert's weighted alternatives (MCTS: its root children by
    /// visits) and fit the grid head to their mixture, each spread like a
    /// label, instead of the expert's answer alone. Needs
    /// `action_loss = "cross_entropy"` and `label = "reference"`.
    pub expert_alternatives: bool,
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
            expert: names::GREEDY.into(),
            expert_greedy_samples: None,
            label: CloningLabel::MpcPlanEnd,
            action_loss: ActionLoss::SquaredError,
            label_length_m: None,
            grid_label_spread_m: 0.25,
            expert_alternatives: false,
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
    /// For a network with an action grid: cross-entropy of its categorical
    /// head against the label spread over the feasible points
    /// (`grid_label_spread_m`).
    CrossEntropy,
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
    /// Whether PPO trains the map and local encoders. With `false` they
    /// keep the weights PPO starts from (cloned or loaded): the update runs
    /// the fully connected layers, the LSTM and the heads on the codes the
    /// rollout computed, and no convolution, forward or backward. Needs
    /// `reconstruction_weight = 0` (the decoders train only the encoders).
    pub train_encoders: bool,
    /// Gradients are clipped to this global norm.
    pub max_grad_norm: f64,
    /// First iterations that train only the critic and the decoders.
    pub critic_warmup_iterations: usize,
    /// Held-out evaluation every this many iterations (and after the last).
    pub eval_every_iterations: usize,
    /// PPO ends early at the first held-out evaluation that finds the
    /// reward flat for this many policy steps: no PPO evaluation beat the
    /// best held-out reward of the run in that span (counted from the
    /// start of PPO if none has). None: it runs all `iterations`.
    pub stop_when_flat_steps: Option<u64>,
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
            train_encoders: true,
            max_grad_norm: 0.5,
            critic_warmup_iterations: 5,
            eval_every_iterations: 20,
            stop_when_flat_steps: None,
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

    /// Whether `longer` is this recipe with more aggregation rounds (and
    /// the training maps they need) and nothing else changed. A run of this
    /// recipe still in its cloning stage may go on as `longer`: the rounds
    /// and epochs it has done are those `longer` makes first (map i of a
    /// count does not depend on how many maps there are), so the resumed
    /// run is still `longer`'s uninterrupted one.
    pub fn is_extended_by(&self, longer: &TrainConfig) -> bool {
        let same_otherwise = TrainConfig {
            train_maps_per_count: self.train_maps_per_count,
            cloning: CloningConfig {
                dagger_rounds: self.cloning.dagger_rounds,
                ..longer.cloning.clone()
            },
            ..longer.clone()
        };
        longer.cloning.dagger_rounds > self.cloning.dagger_rounds
            && longer.train_maps_per_count >= self.train_maps_per_count
            && same_otherwise == *self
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
        if self.grow_initial_weights && self.initial_weights.is_none() {
            return Err(Invalid::new(
                "grow_initial_weights",
                "is true, but no initial_weights are named: give the smaller network's weights, or remove the key",
            ));
        }
        self.network.validate()?;
        self.validate_cloning()?;
        if let Some(t) = &self.cloning.takeover {
            validate_takeover(t)?;
        }
        self.validate_ppo()?;
        self.validate_families()?;
        self.validate_curriculum()
    }

    /// The `[[families]]`: named once each, with the maps the cloning
    /// stage uses and an expert that can label.
    fn validate_families(&self) -> Result<(), Invalid> {
        let c = &self.cloning;
        let maps_needed = c.episodes_per_count + c.dagger_rounds * c.dagger_episodes_per_count;
        for (k, f) in self.families.iter().enumerate() {
            let key = |field: &str| format!("families[{k}].{field}");
            if f.name.trim().is_empty() || self.families[..k].iter().any(|g| g.name == f.name) {
                return Err(Invalid::new(
                    key("name"),
                    format!("\"{}\" must be a name no other family has", f.name),
                ));
            }
            if f.train_maps < maps_needed.max(1) {
                return Err(Invalid::new(
                    key("train_maps"),
                    format!(
                        "is {}; cloning and its aggregation rounds use {maps_needed} maps per count",
                        f.train_maps
                    ),
                ));
            }
            check::at_least(&key("eval_maps"), f.eval_maps, 1)?;
            let experts = [names::GREEDY, names::MCTS, names::FRONTIER];
            if let Some(e) = &f.expert {
                if !experts.contains(&e.as_str()) {
                    return Err(Invalid::new(
                        key("expert"),
                        format!("must be one of {experts:?}, got \"{e}\""),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The `[cloning]` settings, against the network's head and the map pool.
    fn validate_cloning(&self) -> Result<(), Invalid> {
        let c = &self.cloning;
        let experts = [names::GREEDY, names::MCTS];
        if !experts.contains(&c.expert.as_str()) {
            return Err(Invalid::new(
                "cloning.expert",
                format!("must be one of {experts:?}, got \"{}\"", c.expert),
            ));
        }
        if let Some(l) = c.label_length_m {
            check::positive("cloning.label_length_m", l)?;
        }
        check::non_negative("cloning.grid_label_spread_m", c.grid_label_spread_m)?;
        if c.expert_alternatives
            && (c.action_loss != ActionLoss::CrossEntropy || c.label != CloningLabel::Reference)
        {
            return Err(Invalid::new(
                "cloning.expert_alternatives",
                "needs action_loss = \"cross_entropy\" (a grid head) and label = \"reference\"",
            ));
        }
        let grid_head = self.network.action_grid().is_some();
        if grid_head != (c.action_loss == ActionLoss::CrossEntropy) {
            return Err(Invalid::new(
                "cloning.action_loss",
                if grid_head {
                    "must be \"cross_entropy\" for a network with a grid head ([network] action_grid)"
                } else {
                    "\"cross_entropy\" needs a categorical head: add [network] action_grid"
                },
            ));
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
        Ok(())
    }

    /// The `[ppo]` settings but its curriculum.
    fn validate_ppo(&self) -> Result<(), Invalid> {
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
        if !p.train_encoders && p.reconstruction_weight > 0.0 {
            return Err(Invalid::new(
                "ppo.reconstruction_weight",
                "the decoders train only the encoders, which ppo.train_encoders = false keeps \
                 as they are: set it to 0",
            ));
        }
        check::positive("ppo.max_grad_norm", p.max_grad_norm)?;
        check::at_least("ppo.eval_every_iterations", p.eval_every_iterations, 1)?;
        if p.stop_when_flat_steps == Some(0) {
            return Err(Invalid::new(
                "ppo.stop_when_flat_steps",
                "must be ≥ 1 policy step (leave it out to run every iteration)",
            ));
        }
        check::at_least(
            "ppo.checkpoint_every_iterations",
            p.checkpoint_every_iterations,
            1,
        )?;
        Ok(())
    }

    /// `ppo.curriculum`: stages in order from iteration 0, over the recipe's counts.
    fn validate_curriculum(&self) -> Result<(), Invalid> {
        let p = &self.ppo;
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
    pub(super) fn curriculum_at(&self, iteration: usize) -> &[usize] {
        let stage = self
            .ppo
            .curriculum
            .iter()
            .rev()
            .find(|s| s.from_iteration <= iteration);
        &stage.expect("validated: a stage starts at 0").obstacles
    }
}

/// `[cloning.takeover]`.
fn validate_takeover(t: &TakeoverConfig) -> Result<(), Invalid> {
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
    Ok(())
}
