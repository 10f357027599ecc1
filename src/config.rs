//! Typed configuration of the experiment.
//!
//! Every number of the study is a field here, named with its unit, and
//! defaults to the value in docs/experiment.md (the paper's, or the marked decision
//! where paper and original code disagree). Files are TOML; unknown keys,
//! wrong types and impossible values are refused with an error that names
//! the file, the key and the reason.

use std::fmt::Display;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

// The controllers' sections live in their own file; they are part of this
// module's interface like every other section.
mod comms;
mod control;
pub mod floorplan;
mod overrides;
pub mod pocket;
mod start_rule;
mod world;

pub use comms::{CommsConfig, CommsModel, SensedTeammates};
pub use control::{MpcConfig, PursuitConfig};
pub use floorplan::FloorPlanConfig;
pub use overrides::Overrides;
pub use start_rule::StartRule;
pub use world::WorldConfig;

/// A configuration or input file that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    // The OS error is part of the message, not a separate source, so a
    // user sees it once.
    #[error("cannot read {path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: key `{key}`: {reason}")]
    Invalid {
        path: PathBuf,
        key: String,
        reason: String,
    },
}

impl ConfigError {
    /// The same error naming the file as `path` (the user's name for it,
    /// not the cache copy that was read).
    pub fn named(self, path: PathBuf) -> Self {
        match self {
            Self::Io { error, .. } => Self::Io { path, error },
            Self::Parse { message, .. } => Self::Parse { path, message },
            Self::Invalid { key, reason, .. } => Self::Invalid { path, key, reason },
        }
    }
}

/// A value that fails validation: the dotted key and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    pub key: String,
    pub reason: String,
}

/// "key: reason", for messages that are not about a file.
impl Display for Invalid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.key, self.reason)
    }
}

impl std::error::Error for Invalid {}

impl Invalid {
    pub fn new(key: impl Into<String>, reason: impl Display) -> Self {
        Self {
            key: key.into(),
            reason: reason.to_string(),
        }
    }

    pub fn in_file(self, path: &Path) -> ConfigError {
        ConfigError::Invalid {
            path: path.to_path_buf(),
            key: self.key,
            reason: self.reason,
        }
    }
}

pub mod check;

/// Reads a TOML file into `T`, naming the file in every error.
pub fn read_toml<T: DeserializeOwned>(path: &Path) -> Result<T, ConfigError> {
    parse_toml(&read_text(path)?, path)
}

/// Reads a UTF-8 text file, naming it in the error.
pub fn read_text(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|error| ConfigError::Io {
        path: path.to_path_buf(),
        error,
    })
}

/// A configuration section that can check its own values.
pub trait Validate {
    fn validate(&self) -> Result<(), Invalid>;
}

/// Reads a TOML file into `T` and validates it, naming the file in every error.
pub fn load_validated<T: DeserializeOwned + Validate>(path: &Path) -> Result<T, ConfigError> {
    Overrides::none().load(path)
}

/// Parses TOML text; `path` is only used to name the source in errors.
pub fn parse_toml<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T, ConfigError> {
    toml::from_str(text).map_err(|e| ConfigError::Parse {
        path: path.to_path_buf(),
        message: e.to_string().trim_end().to_string(),
    })
}

/// Most cells a side of the obstacle grid and of the egocentric grid: ten
/// times the paper's 200, so that a mistyped cell size is refused instead
/// of allocating gigabytes (a 2000² grid of f64 is 32 MB).
pub const MAX_GRID_SIDE: usize = 2000;

/// Which belief cells the sensor considers before its range and occlusion tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorWindow {
    /// Every cell whose centre may lie in range: the full disc (default).
    Disc,
    /// The 2021 original's window: cell indices from ⌊(p − d_max)/cell⌋ to
    /// ⌊(p + d_max)/cell⌋ per axis (corners clamped to the world) with an
    /// exclusive end, so the +x column and the +y row are never seen. The
    /// paper's numbers were made with it; the authors fixed it in mid-2022.
    #[serde(rename = "original_2021")]
    Original2021,
}

/// The range sensor and its error model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Cells whose centre is strictly closer than this are in range, m (360° field of view).
    pub range_m: f64,
    /// The cell window the range test runs over (docs/experiment.md: the original code's window).
    pub window: SensorWindow,
    /// Probability of missing a target in a visible cell.
    pub p_false_negative: f64,
    /// Probability of a false alarm in a visible empty cell.
    pub p_false_positive: f64,
    /// Odds ratio of a positive measurement (l_occ = ln r).
    pub odds_occupied: f64,
    /// Odds ratio of a negative measurement (l_emp = ln r).
    pub odds_empty: f64,
    /// A visible cell is measured positive when a detected target lies within this of its centre, m
    /// (√0.5 + 0.01: the half diagonal of a 1 m cell plus a little).
    pub target_association_m: f64,
    /// Log-odds are clipped to ±this; MI is 0 at the clip.
    pub logodds_clip: f64,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            range_m: 3.5,
            window: SensorWindow::Disc,
            p_false_negative: 0.1,
            p_false_positive: 0.05,
            odds_occupied: 3.0,
            odds_empty: 0.33,
            target_association_m: 0.5f64.sqrt() + 0.01,
            logodds_clip: 30.0,
        }
    }
}

impl SensorConfig {
    pub fn validate(&self) -> Result<(), Invalid> {
        check::positive("sensor.range_m", self.range_m)?;
        check::probability_open("sensor.p_false_negative", self.p_false_negative)?;
        check::probability_open("sensor.p_false_positive", self.p_false_positive)?;
        check::positive("sensor.odds_occupied", self.odds_occupied)?;
        check::positive("sensor.odds_empty", self.odds_empty)?;
        if self.odds_occupied <= 1.0 {
            return Err(Invalid::new(
                "sensor.odds_occupied",
                format!(
                    "a positive measurement needs odds > 1, got {}",
                    self.odds_occupied
                ),
            ));
        }
        if self.odds_empty >= 1.0 {
            return Err(Invalid::new(
                "sensor.odds_empty",
                format!(
                    "a negative measurement needs odds < 1, got {}",
                    self.odds_empty
                ),
            ));
        }
        check::positive("sensor.target_association_m", self.target_association_m)?;
        check::positive("sensor.logodds_clip", self.logodds_clip)
    }
}

/// The per-policy-step reward.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// Subtracted every policy step, nats.
    pub step_penalty: f64,
    /// Subtracted more on a collision, nats.
    pub collision_penalty: f64,
    /// The raw step reward is clipped to [clip_min, clip_max] …
    pub clip_min: f64,
    pub clip_max: f64,
    /// … then divided by this.
    pub normaliser: f64,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            step_penalty: 0.1,
            collision_penalty: 0.25,
            clip_min: -0.35,
            clip_max: 3.9,
            normaliser: 4.25,
        }
    }
}

impl RewardConfig {
    pub fn validate(&self) -> Result<(), Invalid> {
        check::non_negative("reward.step_penalty", self.step_penalty)?;
        check::non_negative("reward.collision_penalty", self.collision_penalty)?;
        check::ordered("reward.clip_max", self.clip_min, self.clip_max)?;
        check::positive("reward.normaliser", self.normaliser)
    }

    /// Normalised reward of one policy step from the information gained (nats).
    pub fn step_reward(&self, information_nats: f64, collided: bool) -> f64 {
        let mut r = information_nats - self.step_penalty;
        if collided {
            r -= self.collision_penalty;
        }
        r.clamp(self.clip_min, self.clip_max) / self.normaliser
    }
}

/// The robot: a disc with second-order unicycle dynamics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// Disc radius, m.
    pub radius_m: f64,
    /// Integration step, s.
    pub dt_s: f64,
    /// Forward speed bounds, m/s.
    pub speed_min_mps: f64,
    pub speed_max_mps: f64,
    /// Yaw-rate bound (symmetric), rad/s.
    pub yaw_rate_max_radps: f64,
    /// Acceleration input bound (symmetric), m/s².
    pub accel_max_mps2: f64,
    /// Angular acceleration input bound (symmetric), rad/s².
    pub yaw_accel_max_radps2: f64,
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self {
            radius_m: 0.5,
            dt_s: 0.1,
            speed_min_mps: 0.0,
            speed_max_mps: 2.0,
            yaw_rate_max_radps: 3.0,
            accel_max_mps2: 2.0,
            yaw_accel_max_radps2: 3.0,
        }
    }
}

impl RobotConfig {
    /// The distance in which the robot stops from top speed at full
    /// deceleration, m.
    pub fn stopping_distance_m(&self) -> f64 {
        self.speed_max_mps * self.speed_max_mps / (2.0 * self.accel_max_mps2)
    }

    pub fn validate(&self) -> Result<(), Invalid> {
        check::non_negative("robot.speed_min_mps", self.speed_min_mps)?;
        check::ordered(
            "robot.speed_max_mps",
            self.speed_min_mps,
            self.speed_max_mps,
        )?;
        // No ground robot is wider than 20 m.
        check::positive_within("robot.radius_m", self.radius_m, 10.0, "a 20 m wide robot")?;
        check::all_positive(&[
            ("robot.dt_s", self.dt_s),
            ("robot.speed_max_mps", self.speed_max_mps),
            ("robot.yaw_rate_max_radps", self.yaw_rate_max_radps),
            ("robot.accel_max_mps2", self.accel_max_mps2),
            ("robot.yaw_accel_max_radps2", self.yaw_accel_max_radps2),
        ])
    }
}

/// The episode: policy rate, horizon and the coverage goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeConfig {
    /// Simulation steps per policy step (N_a).
    pub policy_period_steps: usize,
    /// Timeout in simulated time, s (our decision, docs/experiment.md: 128 s, the original code's).
    pub t_max_s: f64,
    /// Coverage goal: success when H(free) ≤ (1 − β)·H0(free).
    pub coverage_beta: f64,
    /// And, for success, at least this share of the cells to cover seen
    /// (0: the paper's entropy rule alone; buildings ask 0.99).
    pub coverage_goal: f64,
    /// Recommended references lie in the robot position ± this square, m.
    pub action_half_extent_m: f64,
    /// A viewpoint is admissible when the distance field there is at least
    /// the robot radius plus this, m (the original code's greedy candidate
    /// rule; MCTS's primitives, the grid head's mask and the Python
    /// environment use the same rule: [`crate::world::World::admissible_viewpoint`]).
    pub viewpoint_clearance_margin_m: f64,
    /// Cells per side of the egocentric obstacle grid handed to planners.
    pub local_grid_cells: usize,
    /// Cell side of the egocentric obstacle grid, m.
    pub local_grid_cell_m: f64,
    /// The coverage and entropy curves of an episode's record take one
    /// value every this many policy steps (2: every 1 s), and one at the start.
    pub curve_period_policy_steps: usize,
    /// Worlds whose area to cover exceeds this get a timeout longer than
    /// `t_max_s` in proportion (the paper's world, 20 m × 20 m, never does), m².
    pub t_max_reference_area_m2: f64,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            policy_period_steps: 5,
            t_max_s: 128.0,
            coverage_beta: 0.9,
            coverage_goal: 0.0,
            action_half_extent_m: 4.0,
            viewpoint_clearance_margin_m: 0.1,
            local_grid_cells: 40,
            local_grid_cell_m: 0.1,
            curve_period_policy_steps: 2,
            t_max_reference_area_m2: 400.0,
        }
    }
}

impl EpisodeConfig {
    pub fn validate(&self) -> Result<(), Invalid> {
        check::count(
            "episode.policy_period_steps",
            self.policy_period_steps,
            1,
            10_000,
        )?;
        check::positive_within("episode.t_max_s", self.t_max_s, 1e7, "about four months")?;
        if !(self.coverage_beta >= 0.0 && self.coverage_beta < 1.0) {
            return Err(Invalid::new(
                "episode.coverage_beta",
                format!("must be in [0, 1), got {}", self.coverage_beta),
            ));
        }
        if !(0.0..=1.0).contains(&self.coverage_goal) {
            return Err(Invalid::new(
                "episode.coverage_goal",
                format!("must be a share in [0, 1], got {}", self.coverage_goal),
            ));
        }
        check::positive("episode.action_half_extent_m", self.action_half_extent_m)?;
        check::non_negative(
            "episode.viewpoint_clearance_margin_m",
            self.viewpoint_clearance_margin_m,
        )?;
        check::at_least("episode.local_grid_cells", self.local_grid_cells, 1)?;
        check::count(
            "episode.curve_period_policy_steps",
            self.curve_period_policy_steps,
            1,
            1_000_000,
        )?;
        if self.local_grid_cells > MAX_GRID_SIDE {
            return Err(Invalid::new(
                "episode.local_grid_cells",
                format!(
                    "at most {MAX_GRID_SIDE} are supported, got {}",
                    self.local_grid_cells
                ),
            ));
        }
        check::positive(
            "episode.t_max_reference_area_m2",
            self.t_max_reference_area_m2,
        )?;
        check::positive("episode.local_grid_cell_m", self.local_grid_cell_m)
    }

    /// The timeout in a world with `area_m2` to cover, s: `t_max_s`, grown
    /// in proportion to the area beyond `t_max_reference_area_m2`.
    pub fn t_max_for(&self, area_m2: f64) -> f64 {
        self.t_max_s * (area_m2 / self.t_max_reference_area_m2).max(1.0)
    }

    /// Number of simulation steps before a timeout in a world with
    /// `area_m2` to cover.
    pub fn max_steps(&self, dt_s: f64, area_m2: f64) -> usize {
        (self.t_max_for(area_m2) / dt_s).round() as usize
    }
}

/// Most robots a team may have: the controller builds one QP per row
/// count, and every teammate adds rows.
pub const MAX_ROBOTS: usize = 8;

/// The team: how many robots explore the world together and how their
/// starts are placed (docs/teams.md). One robot is the paper's experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TeamConfig {
    /// Robots in the team, 1 to [`MAX_ROBOTS`]; a sweep's `--robots` takes precedence.
    pub robots: usize,
    /// Smallest distance between two robots' start positions, centre to centre, m.
    pub start_separation_m: f64,
    /// Draws per teammate start before placement gives up.
    pub max_start_draws: usize,
    /// Where the teammates start: anywhere (`scattered`, the team table's
    /// rule) or around robot 0's start (`depot`, as a team is deployed at
    /// a building's entrance).
    pub start_rule: StartRule,
    /// Under the `depot` rule, teammates start within this distance of
    /// robot 0's start (centre to centre), m.
    pub depot_radius_m: f64,
    /// How the robots talk; left out of written files while it is the
    /// perfect channel, so that records of earlier team sweeps read as before.
    #[serde(skip_serializing_if = "CommsConfig::is_perfect")]
    pub comms: CommsConfig,
}

impl Default for TeamConfig {
    fn default() -> Self {
        Self {
            robots: 1,
            start_separation_m: 1.5,
            max_start_draws: 1000,
            start_rule: StartRule::Scattered,
            depot_radius_m: 3.0,
            comms: CommsConfig::default(),
        }
    }
}

impl TeamConfig {
    pub fn validate(&self) -> Result<(), Invalid> {
        check_team_size("team.robots", self.robots)?;
        check::non_negative("team.start_separation_m", self.start_separation_m)?;
        check::positive("team.depot_radius_m", self.depot_radius_m)?;
        check::count("team.max_start_draws", self.max_start_draws, 1, 1_000_000)
    }

    /// Whether this is the default (single-robot) team, which files omit.
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// Checks a team size: 1 to [`MAX_ROBOTS`].
pub fn check_team_size(key: &str, robots: usize) -> Result<(), Invalid> {
    if (1..=MAX_ROBOTS).contains(&robots) {
        Ok(())
    } else {
        Err(Invalid::new(
            key,
            format!("a team has 1 to {MAX_ROBOTS} robots, got {robots}"),
        ))
    }
}

/// Everything that defines the simulated experiment, shared by all planners.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExperimentConfig {
    pub world: WorldConfig,
    pub sensor: SensorConfig,
    pub reward: RewardConfig,
    pub robot: RobotConfig,
    pub episode: EpisodeConfig,
    pub mpc: MpcConfig,
    /// Left out of written files while it is the single robot, so that
    /// records of single-robot sweeps read as before teams existed.
    #[serde(skip_serializing_if = "TeamConfig::is_default")]
    pub team: TeamConfig,
}

impl ExperimentConfig {
    pub fn validate(&self) -> Result<(), Invalid> {
        self.world.validate()?;
        if let Some(pocket) = &self.world.pocket {
            pocket.validate(self.world.inner_half_m(), self.robot.radius_m)?;
        }
        self.sensor.validate()?;
        self.reward.validate()?;
        self.robot.validate()?;
        self.episode.validate()?;
        self.mpc.validate()?;
        self.team.validate()?;
        self.team
            .comms
            .validate(self.robot.radius_m, self.robot.stopping_distance_m())?;
        // Finite but absurd clocks: a decision period longer than the
        // episode, or more control steps than an episode can be run for.
        let period_s = self.robot.dt_s * self.episode.policy_period_steps as f64;
        if period_s > self.episode.t_max_s {
            return Err(Invalid::new(
                "robot.dt_s",
                format!(
                    "a decision period of {period_s} s (robot.dt_s × episode.policy_period_steps) is longer than the episode (episode.t_max_s = {} s)",
                    self.episode.t_max_s
                ),
            ));
        }
        if self.episode.t_max_s / self.robot.dt_s > 1e8 {
            return Err(Invalid::new(
                "robot.dt_s",
                format!(
                    "{} s steps make more than 10⁸ of them in an episode of {} s",
                    self.robot.dt_s, self.episode.t_max_s
                ),
            ));
        }
        Ok(())
    }

    /// The distance field an admissible viewpoint needs: robot radius plus
    /// `episode.viewpoint_clearance_margin_m`, m.
    pub fn viewpoint_min_edf_m(&self) -> f64 {
        self.robot.radius_m + self.episode.viewpoint_clearance_margin_m
    }
}

/// A scenario set: which maps to draw and under which experiment settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// Short name, shown in reports.
    pub name: String,
    /// Seed of the map generator; map i of obstacle count n is a pure function of (seed, n, i).
    pub seed: u64,
    /// Maps per obstacle count.
    pub maps_per_count: usize,
    /// Obstacle counts to sweep (none in a scenario for map files).
    pub obstacle_counts: Vec<usize>,
    /// Experiment settings; omitted sections and keys take the paper's defaults.
    pub experiment: ExperimentConfig,
    /// A family of generated floor plans (`maps_per_count` of them)
    /// instead of random boxes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub floorplan: Option<FloorPlanConfig>,
}

/// The on-disk form of a scenario: header keys and the experiment sections side by side.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: String,
    seed: u64,
    maps_per_count: usize,
    #[serde(default)]
    obstacle_counts: Vec<usize>,
    #[serde(default)]
    world: WorldConfig,
    #[serde(default)]
    sensor: SensorConfig,
    #[serde(default)]
    reward: RewardConfig,
    #[serde(default)]
    robot: RobotConfig,
    #[serde(default)]
    episode: EpisodeConfig,
    #[serde(default)]
    mpc: MpcConfig,
    #[serde(default)]
    team: TeamConfig,
    #[serde(default)]
    floorplan: Option<FloorPlanConfig>,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            name: "paper".into(),
            seed: 2022,
            maps_per_count: 100,
            obstacle_counts: vec![1, 2, 3],
            experiment: ExperimentConfig::default(),
            floorplan: None,
        }
    }
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = read_text(path)?;
        Self::parse(&text, path)
    }

    /// The scenario shipped as `scenarios/paper.toml`, built into the binary
    /// so that it runs from any working directory.
    pub fn built_in() -> Result<Self, ConfigError> {
        Self::parse(BUILT_IN_SCENARIO, Path::new(BUILT_IN_SCENARIO_NAME))
    }

    /// Parses and validates scenario text; `path` names its source in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let file: ScenarioFile = parse_toml(text, path)?;
        let scenario = Scenario {
            name: file.name,
            seed: file.seed,
            maps_per_count: file.maps_per_count,
            obstacle_counts: file.obstacle_counts,
            experiment: ExperimentConfig {
                world: file.world,
                sensor: file.sensor,
                reward: file.reward,
                robot: file.robot,
                episode: file.episode,
                mpc: file.mpc,
                team: file.team,
            },
            floorplan: file.floorplan,
        };
        scenario.validate().map_err(|e| e.in_file(path))?;
        Ok(scenario)
    }

    pub fn validate(&self) -> Result<(), Invalid> {
        check::count("maps_per_count", self.maps_per_count, 1, 1_000_000)?;
        if let Some(plan) = &self.floorplan {
            plan.validate()?;
            let robot = self.experiment.robot.radius_m;
            if plan.robot_radius_m < robot {
                return Err(Invalid::new(
                    "floorplan.robot_radius_m",
                    format!("the plans must let the robot pass: at least robot.radius_m ({robot} m), got {} m", plan.robot_radius_m),
                ));
            }
        }
        if let Some(&n) = self.obstacle_counts.iter().find(|&&n| n > 16) {
            return Err(Invalid::new(
                "obstacle_counts",
                format!("{n} obstacles do not fit a random map (at most 16)"),
            ));
        }
        self.experiment.validate()
    }
}

/// The default scenario file shipped with the project.
pub fn default_scenario_path() -> PathBuf {
    PathBuf::from("scenarios/paper.toml")
}

/// How errors in the built-in scenario name it.
pub const BUILT_IN_SCENARIO_NAME: &str = "scenarios/paper.toml (built in)";

/// `scenarios/paper.toml` as it was when the binary was built.
const BUILT_IN_SCENARIO: &str = include_str!("../scenarios/paper.toml");

/// The scenario for buildings, `scenarios/buildings.toml`, built in: the
/// default for occupancy map files.
pub const BUILT_IN_BUILDINGS_NAME: &str = "scenarios/buildings.toml (built in)";
const BUILT_IN_BUILDINGS: &str = include_str!("../scenarios/buildings.toml");

/// A scenario file given on the command line, or the built-in one.
pub fn scenario_or_built_in(path: Option<&Path>) -> Result<Scenario, ConfigError> {
    match path {
        Some(path) => Scenario::load(path),
        None => Scenario::built_in(),
    }
}

/// The scenario file at `path`, or the built-in buildings scenario.
pub fn scenario_or_buildings(path: Option<&Path>) -> Result<Scenario, ConfigError> {
    match path {
        Some(path) => Scenario::load(path),
        None => Scenario::parse(BUILT_IN_BUILDINGS, Path::new(BUILT_IN_BUILDINGS_NAME)),
    }
}
