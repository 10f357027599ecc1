//! The record of an episode, one row of `episodes.csv`: its outcome and
//! measures, written as the file's columns and checked when read back.

use serde::{Deserialize, Serialize};

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// The coverage goal was reached, after this much simulated time, s.
    Succeeded { completion_time_s: f64 },
    /// No coverage by `t_max`.
    TimedOut,
    /// The robot touched an obstacle or a wall.
    Collided,
}

impl Outcome {
    pub fn succeeded(self) -> bool {
        matches!(self, Outcome::Succeeded { .. })
    }

    /// Simulated time to the coverage goal, s; `None` on failure.
    pub fn completion_time_s(self) -> Option<f64> {
        match self {
            Outcome::Succeeded { completion_time_s } => Some(completion_time_s),
            Outcome::TimedOut | Outcome::Collided => None,
        }
    }

    /// The `failure` column of `episodes.csv`.
    pub fn failure_str(self) -> &'static str {
        FailureColumn::from(self).as_str()
    }
}

/// The outcome of one episode: one row of `episodes.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(into = "EpisodeRow", try_from = "EpisodeRow")]
pub struct EpisodeRecord {
    pub planner: String,
    /// Robots in the team (1: the paper's single robot).
    pub robots: usize,
    pub obstacles: usize,
    pub map: usize,
    pub map_hash: String,
    /// Written as the `success`, `failure` and `completion_time_s` columns.
    pub outcome: Outcome,
    /// Sum of normalised step rewards.
    pub reward: f64,
    /// Simulated time when the episode ended, s.
    pub sim_time_s: f64,
    pub policy_steps: usize,
    /// CPU time of one recommender call (`crate::clock`), mean and max, s.
    pub runtime_mean_s: f64,
    pub runtime_max_s: f64,
    /// Mean CPU time of one controller solve, s (0 for non-optimising controllers).
    pub mpc_mean_s: f64,
    /// Mean interior-point iterations per controller QP (0 for non-optimising controllers).
    pub mpc_iterations_mean: f64,
    /// Controller steps that fell back to a previous plan or braking.
    pub mpc_fallbacks: usize,
    /// Entropy of the free cells at the end over their prior entropy.
    pub entropy_ratio: f64,
    /// Smallest distance between a robot disc and any obstacle or wall, m (negative: overlap).
    pub min_clearance_m: f64,
    /// Smallest distance between two robots' discs, m (negative: overlap);
    /// `None` (an empty cell) for a single robot.
    pub min_robot_clearance_m: Option<f64>,
    /// Distance driven, summed over the team, m.
    pub path_length_m: f64,
    /// Each robot's distance driven, m, in team order (empty in rows
    /// written before it was recorded).
    pub robot_path_lengths_m: Vec<f64>,
    /// Simulated time at which the share of the free cells seen first
    /// reached each of [`COVERAGE_LEVELS`], s; `None` when it had not by
    /// the episode's end.
    pub coverage_times_s: [Option<f64>; COVERAGE_LEVELS.len()],
    /// The team's total distance driven when each of [`COVERAGE_LEVELS`]
    /// was reached, m; `None` exactly when its time is.
    pub coverage_paths_m: [Option<f64>; COVERAGE_LEVELS.len()],
    /// The share of the free cells seen so far, per mille, at the start
    /// and then every `episode.curve_period_policy_steps` policy steps;
    /// the last value is the episode's end, at or before its nominal time
    /// ([`EpisodeRecord::curve_time_s`]).
    pub coverage_curve: Vec<u16>,
    /// The entropy of the free cells over its prior, per mille, at the
    /// times of `coverage_curve`.
    pub entropy_curve: Vec<u16>,
    /// Under the radio, each robot's coverage at the end by what it knows
    /// (the share of the free cells that the measurements it holds saw),
    /// in team order; empty under the perfect channel, where every robot
    /// knows what the team knows.
    pub robot_coverage: Vec<f64>,
}

/// The levels of coverage (share of the free belief cells seen at least
/// once) whose times every record holds: the explored-area levels that
/// exploration benchmarks report.
pub const COVERAGE_LEVELS: [f64; 2] = [0.90, 0.99];

impl EpisodeRecord {
    /// The simulated time of sample `k` of the curves, s: `k` curve
    /// periods of `period_s`, or the episode's end if that came first.
    pub fn curve_time_s(&self, k: usize, period_s: f64) -> f64 {
        (k as f64 * period_s).min(self.sim_time_s)
    }

    /// Each robot's distance driven, m: [`Self::robot_path_lengths_m`], or
    /// the team's total for a single robot's row written before it.
    pub fn robot_paths_m(&self) -> Vec<f64> {
        if self.robot_path_lengths_m.is_empty() && self.robots == 1 {
            vec![self.path_length_m]
        } else {
            self.robot_path_lengths_m.clone()
        }
    }

    /// The outcome in words, with its time: "covered in 55.5 s",
    /// "collision at 12.3 s" or "timeout: not covered by 128.0 s".
    pub fn outcome_in_words(&self) -> String {
        match self.outcome {
            Outcome::Succeeded { completion_time_s } => {
                format!("covered in {completion_time_s:.1} s")
            }
            Outcome::Collided => format!("collision at {:.1} s", self.sim_time_s),
            Outcome::TimedOut => format!("timeout: not covered by {:.1} s", self.sim_time_s),
        }
    }
}

/// The `failure` column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum FailureColumn {
    None,
    Timeout,
    Collision,
}

impl FailureColumn {
    fn as_str(self) -> &'static str {
        match self {
            FailureColumn::None => "none",
            FailureColumn::Timeout => "timeout",
            FailureColumn::Collision => "collision",
        }
    }
}

impl From<Outcome> for FailureColumn {
    fn from(o: Outcome) -> Self {
        match o {
            Outcome::Succeeded { .. } => FailureColumn::None,
            Outcome::TimedOut => FailureColumn::Timeout,
            Outcome::Collided => FailureColumn::Collision,
        }
    }
}

/// A row of `episodes.csv` as written: the outcome as the two columns
/// `success` and `failure` (kept for readers of the file), checked to agree
/// when read.
#[derive(Serialize, Deserialize)]
struct EpisodeRow {
    planner: String,
    /// Absent from files written before teams: a single robot.
    #[serde(default = "single_robot")]
    robots: usize,
    obstacles: usize,
    map: usize,
    map_hash: String,
    success: bool,
    failure: FailureColumn,
    reward: f64,
    completion_time_s: Option<f64>,
    sim_time_s: f64,
    policy_steps: usize,
    runtime_mean_s: f64,
    runtime_max_s: f64,
    mpc_mean_s: f64,
    mpc_iterations_mean: f64,
    mpc_fallbacks: usize,
    entropy_ratio: f64,
    min_clearance_m: f64,
    #[serde(default)]
    min_robot_clearance_m: Option<f64>,
    path_length_m: f64,
    // The columns below are absent from files written before they were
    // recorded, and read as empty.
    #[serde(default)]
    robot_path_lengths_m: SpaceSeparated<f64>,
    #[serde(default)]
    coverage_90_s: Option<f64>,
    #[serde(default)]
    coverage_99_s: Option<f64>,
    #[serde(default)]
    coverage_curve: SpaceSeparated<u16>,
    #[serde(default)]
    entropy_curve: SpaceSeparated<u16>,
    #[serde(default)]
    coverage_90_path_m: Option<f64>,
    #[serde(default)]
    coverage_99_path_m: Option<f64>,
    #[serde(default)]
    robot_coverage: SpaceSeparated<f64>,
}

/// A list in one CSV field, its values separated by spaces.
#[derive(Debug, Clone, Default, PartialEq)]
struct SpaceSeparated<T>(Vec<T>);

impl<T: std::fmt::Display> Serialize for SpaceSeparated<T> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let words: Vec<String> = self.0.iter().map(|v| v.to_string()).collect();
        s.serialize_str(&words.join(" "))
    }
}

impl<'de, T: std::str::FromStr> Deserialize<'de> for SpaceSeparated<T> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.split_whitespace()
            .map(|w| {
                w.parse()
                    .map_err(|_| serde::de::Error::custom(format!("{w:?} is not a number")))
            })
            .collect::<Result<Vec<T>, D::Error>>()
            .map(SpaceSeparated)
    }
}

fn single_robot() -> usize {
    1
}

impl From<EpisodeRecord> for EpisodeRow {
    fn from(r: EpisodeRecord) -> Self {
        Self {
            planner: r.planner,
            robots: r.robots,
            obstacles: r.obstacles,
            map: r.map,
            map_hash: r.map_hash,
            success: r.outcome.succeeded(),
            failure: r.outcome.into(),
            reward: r.reward,
            completion_time_s: r.outcome.completion_time_s(),
            sim_time_s: r.sim_time_s,
            policy_steps: r.policy_steps,
            runtime_mean_s: r.runtime_mean_s,
            runtime_max_s: r.runtime_max_s,
            mpc_mean_s: r.mpc_mean_s,
            mpc_iterations_mean: r.mpc_iterations_mean,
            mpc_fallbacks: r.mpc_fallbacks,
            entropy_ratio: r.entropy_ratio,
            min_clearance_m: r.min_clearance_m,
            min_robot_clearance_m: r.min_robot_clearance_m,
            path_length_m: r.path_length_m,
            robot_path_lengths_m: SpaceSeparated(r.robot_path_lengths_m),
            coverage_90_s: r.coverage_times_s[0],
            coverage_99_s: r.coverage_times_s[1],
            coverage_curve: SpaceSeparated(r.coverage_curve),
            entropy_curve: SpaceSeparated(r.entropy_curve),
            coverage_90_path_m: r.coverage_paths_m[0],
            coverage_99_path_m: r.coverage_paths_m[1],
            robot_coverage: SpaceSeparated(r.robot_coverage),
        }
    }
}

impl TryFrom<EpisodeRow> for EpisodeRecord {
    type Error = String;

    fn try_from(r: EpisodeRow) -> Result<Self, String> {
        let outcome = match (r.success, r.failure, r.completion_time_s) {
            (true, FailureColumn::None, Some(completion_time_s)) => {
                Outcome::Succeeded { completion_time_s }
            }
            (false, FailureColumn::Timeout, None) => Outcome::TimedOut,
            (false, FailureColumn::Collision, None) => Outcome::Collided,
            (success, failure, time) if success != (failure == FailureColumn::None) => {
                return Err(format!(
                    "success {success} disagrees with failure {} (completion time {time:?})",
                    failure.as_str()
                ))
            }
            (success, _, _) => {
                return Err(format!(
                    "a completion time is given exactly for successful episodes (success {success})"
                ))
            }
        };
        check_row_values(&r)?;
        Ok(Self {
            planner: r.planner,
            robots: r.robots,
            obstacles: r.obstacles,
            map: r.map,
            map_hash: r.map_hash,
            outcome,
            reward: r.reward,
            sim_time_s: r.sim_time_s,
            policy_steps: r.policy_steps,
            runtime_mean_s: r.runtime_mean_s,
            runtime_max_s: r.runtime_max_s,
            mpc_mean_s: r.mpc_mean_s,
            mpc_iterations_mean: r.mpc_iterations_mean,
            mpc_fallbacks: r.mpc_fallbacks,
            entropy_ratio: r.entropy_ratio,
            min_clearance_m: r.min_clearance_m,
            min_robot_clearance_m: r.min_robot_clearance_m,
            path_length_m: r.path_length_m,
            robot_path_lengths_m: r.robot_path_lengths_m.0,
            coverage_times_s: [r.coverage_90_s, r.coverage_99_s],
            coverage_paths_m: [r.coverage_90_path_m, r.coverage_99_path_m],
            coverage_curve: r.coverage_curve.0,
            entropy_curve: r.entropy_curve.0,
            robot_coverage: r.robot_coverage.0,
        })
    }
}

/// Refuses a row whose numbers no episode makes: a value that is not
/// finite, or a time, distance, count of robots or mean that is negative.
fn check_row_values(r: &EpisodeRow) -> Result<(), String> {
    if r.robots == 0 {
        return Err("robots is 0: a team has at least one robot".into());
    }
    let optional = [
        ("completion_time_s", r.completion_time_s),
        ("coverage_90_s", r.coverage_90_s),
        ("coverage_99_s", r.coverage_99_s),
        ("coverage_90_path_m", r.coverage_90_path_m),
        ("coverage_99_path_m", r.coverage_99_path_m),
    ];
    let paths = r
        .robot_path_lengths_m
        .0
        .iter()
        .map(|&v| ("robot_path_lengths_m", v));
    let non_negative = [
        ("sim_time_s", r.sim_time_s),
        ("runtime_mean_s", r.runtime_mean_s),
        ("runtime_max_s", r.runtime_max_s),
        ("mpc_mean_s", r.mpc_mean_s),
        ("mpc_iterations_mean", r.mpc_iterations_mean),
        ("entropy_ratio", r.entropy_ratio),
        ("path_length_m", r.path_length_m),
    ]
    .into_iter()
    .chain(paths)
    .chain(r.robot_coverage.0.iter().map(|&v| ("robot_coverage", v)))
    .chain(optional.into_iter().filter_map(|(k, v)| v.map(|v| (k, v))));
    for (key, value) in non_negative {
        if !(value.is_finite() && value >= 0.0) {
            return Err(format!(
                "{key} is {value}: no episode makes a negative or non-finite one"
            ));
        }
    }
    let signed = [("reward", r.reward), ("min_clearance_m", r.min_clearance_m)]
        .into_iter()
        .chain(
            r.min_robot_clearance_m
                .map(|v| ("min_robot_clearance_m", v)),
        );
    for (key, value) in signed {
        if !value.is_finite() {
            return Err(format!(
                "{key} is {value}: no episode makes a non-finite one"
            ));
        }
    }
    Ok(())
}

/// Columns of [`EpisodeRecord`] that measure wall time and so differ
/// between runs of the same episode; everything else is reproducible.
pub const WALL_TIME_FIELDS: &[&str] = &["runtime_mean_s", "runtime_max_s", "mpc_mean_s"];

/// Columns added after committed sweeps were written: a stored row without
/// them (empty) is not compared on them. Each is set exactly when another
/// compared column is (a level's path with its time), so nothing goes unchecked.
pub const LATER_FIELDS: &[&str] = &["coverage_90_path_m", "coverage_99_path_m"];
