//! The episode loop: 0.1 s simulation steps; every N_a steps the robot
//! measures, the belief is updated, the reward is counted and the
//! recommender is asked for a new reference; a controller drives towards it.
//! As in the original environment's reset, the robot also measures once at
//! its start pose, before the first recommender call, and that measurement
//! earns no reward (a correction to the original code's reward, docs/experiment.md).

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::belief::BeliefMap;
use crate::cells::CellSet;
use crate::config::ExperimentConfig;
use crate::control::{ControlStats, Controller};
use crate::geometry::Vec2;
use crate::observation::LocalGrid;
use crate::recommender::{PlanningContext, ViewpointRecommender};
use crate::robot::{self, RobotState};
use crate::sensing;
use crate::util::mix_seed;
use crate::util::Fnv1a;
use crate::world::Scene;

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
    /// Wall time of one recommender call, mean and max, s.
    pub runtime_mean_s: f64,
    pub runtime_max_s: f64,
    /// Mean wall time of one controller solve, s (0 for non-optimising controllers).
    pub mpc_mean_s: f64,
    /// Mean interior-point iterations per controller QP (0 for non-optimising controllers).
    pub mpc_iterations_mean: f64,
    /// Controller steps that fell back to a previous plan or braking.
    pub mpc_fallbacks: usize,
    /// Entropy of the free cells at the end over their prior entropy.
    pub entropy_ratio: f64,
    /// Smallest distance between the robot disc and any obstacle or wall, m (negative: overlap).
    pub min_clearance_m: f64,
    pub path_length_m: f64,
}

impl EpisodeRecord {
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
    path_length_m: f64,
}

impl From<EpisodeRecord> for EpisodeRow {
    fn from(r: EpisodeRecord) -> Self {
        Self {
            planner: r.planner,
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
            path_length_m: r.path_length_m,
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
        Ok(Self {
            planner: r.planner,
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
            path_length_m: r.path_length_m,
        })
    }
}

/// Columns of [`EpisodeRecord`] that measure wall time and so differ
/// between runs of the same episode; everything else is reproducible.
pub const WALL_TIME_FIELDS: &[&str] = &["runtime_mean_s", "runtime_max_s", "mpc_mean_s"];

/// Where the episode is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Status {
    Running,
    Ended(Outcome),
}

impl Status {
    /// Whether the episode ended at the coverage goal.
    pub fn succeeded(self) -> bool {
        matches!(self, Status::Ended(o) if o.succeeded())
    }
}

/// What one policy step gave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolicyStepOutcome {
    /// Normalised reward of the step.
    pub reward: f64,
    /// Mutual information of the measurement, nats.
    pub information_nats: f64,
    pub status: Status,
}

/// What happened, for figures and animations: the path, the references,
/// a frame per policy step and the final belief.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// Robot position after every simulation step, starting with the start.
    pub positions: Vec<Vec2>,
    /// Reference of every policy step.
    pub references: Vec<Vec2>,
    /// The episode at the end of every policy step.
    pub frames: Vec<Frame>,
    /// Belief at the end.
    pub final_belief: Option<BeliefMap>,
}

/// The episode at the end of one policy step, after its measurement.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Simulated time, s.
    pub time_s: f64,
    pub state: RobotState,
    /// The (clamped) reference the step drove to, world frame, m.
    pub reference: Vec2,
    /// The controller's predicted positions at the step's last solve (empty
    /// for controllers that do not plan), world frame, m.
    pub plan: Vec<Vec2>,
    /// Belief cells the step's measurement saw.
    pub seen: CellSet,
    /// Belief after the measurement.
    pub belief: BeliefMap,
    /// How many of [`Trace::positions`] the robot had passed: the path so far.
    pub path_points: usize,
}

/// A running episode on one scene. Drive it with [`Episode::advance`]; the
/// learned policy's training steps it this way too.
pub struct Episode<'s> {
    scene: &'s Scene,
    config: &'s ExperimentConfig,
    state: RobotState,
    belief: BeliefMap,
    information: Vec<f64>,
    local_grid: LocalGrid,
    steps: usize,
    policy_steps: usize,
    reward: f64,
    min_clearance: f64,
    path_length: f64,
    prior_entropy: f64,
    status: Status,
    trace: Option<Trace>,
}

impl<'s> Episode<'s> {
    /// A new episode at the scene's start, after the unrewarded start measurement.
    pub fn new(scene: &'s Scene, config: &'s ExperimentConfig, record_trace: bool) -> Self {
        let world = &scene.world;
        let belief = BeliefMap::prior(world.lattice().cells());
        let information = belief.information_map(&config.sensor);
        let prior_entropy = belief.entropy_of(world.free_cells());
        let state = scene.start;
        let mut episode = Self {
            scene,
            config,
            local_grid: LocalGrid::around(world, &state, &config.episode),
            state,
            belief,
            information,
            steps: 0,
            policy_steps: 0,
            reward: 0.0,
            min_clearance: world.distance_to_obstacles(state.position) - config.robot.radius_m,
            path_length: 0.0,
            prior_entropy,
            status: Status::Running,
            trace: record_trace.then(|| Trace {
                positions: vec![state.position],
                ..Trace::default()
            }),
        };
        episode.measure();
        episode
    }

    pub fn scene(&self) -> &Scene {
        self.scene
    }

    pub fn state(&self) -> &RobotState {
        &self.state
    }

    pub fn belief(&self) -> &BeliefMap {
        &self.belief
    }

    pub fn status(&self) -> Status {
        self.status
    }

    pub fn time_s(&self) -> f64 {
        self.steps as f64 * self.config.robot.dt_s
    }

    /// Entropy of the free cells over their prior entropy.
    pub fn entropy_ratio(&self) -> f64 {
        self.belief.entropy_of(self.scene.world.free_cells()) / self.prior_entropy
    }

    /// What a recommender may read now.
    pub fn context(&self) -> PlanningContext<'_> {
        PlanningContext {
            world: &self.scene.world,
            config: self.config,
            state: &self.state,
            belief: &self.belief,
            information: &self.information,
            local_grid: &self.local_grid,
            time_s: self.time_s(),
            policy_step: self.policy_steps,
        }
    }

    /// The reference clamped into the action square around the robot.
    pub fn clamp_reference(&self, reference: Vec2) -> Vec2 {
        let e = self.config.episode.action_half_extent_m;
        let p = self.state.position;
        Vec2::new(
            reference.x.clamp(p.x - e, p.x + e),
            reference.y.clamp(p.y - e, p.y + e),
        )
    }

    /// Runs one policy step towards robot position + `delta` (m, world
    /// frame): the form in which learned policies and [`crate::env`] act.
    /// [`run_episode`] hands a recommender's reference over in this form
    /// too, so that an environment driven by a recommender's advice
    /// repeats its episode bit for bit.
    pub fn advance_by(
        &mut self,
        delta: Vec2,
        controller: &mut dyn Controller,
    ) -> PolicyStepOutcome {
        self.advance(self.state.position + delta, controller)
    }

    /// Runs one policy step towards `reference`: N_a simulation steps (fewer
    /// on a collision or the timeout), then the measurement, the belief
    /// update, the reward and the termination check.
    pub fn advance(
        &mut self,
        reference: Vec2,
        controller: &mut dyn Controller,
    ) -> PolicyStepOutcome {
        assert_eq!(
            self.status,
            Status::Running,
            "advance called on a finished episode"
        );
        let cfg = self.config;
        let scene = self.scene;
        let world = &scene.world;
        let reference = self.clamp_reference(reference);
        let max_steps = cfg.episode.max_steps(cfg.robot.dt_s);
        let mut collided = false;
        for _ in 0..cfg.episode.policy_period_steps {
            let input = controller.control(world, &self.state, reference);
            let next = robot::step(&cfg.robot, &self.state, input);
            self.path_length += (next.position - self.state.position).norm();
            self.state = next;
            self.steps += 1;
            let clearance = world.distance_to_obstacles(self.state.position) - cfg.robot.radius_m;
            self.min_clearance = self.min_clearance.min(clearance);
            if let Some(t) = &mut self.trace {
                t.positions.push(self.state.position);
            }
            if clearance < 0.0 {
                collided = true;
                break;
            }
            if self.steps >= max_steps {
                break;
            }
        }
        let (information_nats, seen) = self.measure();
        let time_s = self.time_s();
        if let Some(t) = &mut self.trace {
            t.references.push(reference);
            t.frames.push(Frame {
                time_s,
                state: self.state,
                reference,
                plan: controller.plan().to_vec(),
                seen,
                belief: self.belief.clone(),
                path_points: t.positions.len(),
            });
        }
        let reward = cfg.reward.step_reward(information_nats, collided);
        self.reward += reward;
        self.policy_steps += 1;
        let goal = (1.0 - cfg.episode.coverage_beta) * self.prior_entropy;
        self.status = if collided {
            Status::Ended(Outcome::Collided)
        } else if self.belief.entropy_of(world.free_cells()) <= goal {
            Status::Ended(Outcome::Succeeded {
                completion_time_s: time_s,
            })
        } else if self.steps >= max_steps {
            Status::Ended(Outcome::TimedOut)
        } else {
            Status::Running
        };
        PolicyStepOutcome {
            reward,
            information_nats,
            status: self.status,
        }
    }

    /// Measures at the robot's position: updates the belief, its mutual
    /// information map and the egocentric grid. Returns the information
    /// the measurement gained (MI of the visible cells before the update),
    /// nats, and the cells it saw.
    fn measure(&mut self) -> (f64, CellSet) {
        let cfg = self.config;
        let scene = self.scene;
        let world = &scene.world;
        let p = self.state.position;
        let visible = sensing::visible_cells(world, &cfg.sensor, p);
        let information_nats = visible.sum_over(&self.information);
        let detected = sensing::detected_targets(&cfg.sensor, p, &scene.targets);
        self.belief.update(world, &cfg.sensor, &visible, &detected);
        self.information = self.belief.information_map(&cfg.sensor);
        self.local_grid = LocalGrid::around(world, &self.state, &cfg.episode);
        (information_nats, visible)
    }

    /// The record of a finished (or abandoned) episode.
    pub fn record(
        &self,
        planner: &str,
        runtimes_s: &[f64],
        control: ControlStats,
    ) -> EpisodeRecord {
        let outcome = match self.status {
            Status::Ended(o) => o,
            Status::Running => Outcome::TimedOut,
        };
        EpisodeRecord {
            planner: planner.to_string(),
            obstacles: self.scene.obstacle_count,
            map: self.scene.map_index,
            map_hash: self.scene.content_hash(),
            outcome,
            reward: self.reward,
            sim_time_s: self.time_s(),
            policy_steps: self.policy_steps,
            runtime_mean_s: if runtimes_s.is_empty() {
                0.0
            } else {
                runtimes_s.iter().sum::<f64>() / runtimes_s.len() as f64
            },
            runtime_max_s: runtimes_s.iter().copied().fold(0.0, f64::max),
            mpc_mean_s: control.mean_solve_s(),
            mpc_iterations_mean: control.mean_solver_iterations(),
            mpc_fallbacks: control.fallbacks,
            entropy_ratio: self.entropy_ratio(),
            min_clearance_m: self.min_clearance,
            path_length_m: self.path_length,
        }
    }

    /// The trace so far, if one is recorded (its final belief is set by
    /// [`into_trace`](Self::into_trace)).
    pub fn trace(&self) -> Option<&Trace> {
        self.trace.as_ref()
    }

    /// The trace, with the final belief, if one was recorded.
    pub fn into_trace(self) -> Option<Trace> {
        let belief = self.belief;
        self.trace.map(|mut t| {
            t.final_belief = Some(belief);
            t
        })
    }
}

/// The recommender's seed for an episode: a pure function of the map's
/// content and the planner's name.
pub fn planner_seed(scene: &Scene, planner: &str) -> u64 {
    let map = u64::from_str_radix(&scene.content_hash(), 16).expect("hash is hex");
    mix_seed(&[map, Fnv1a::hash_str(planner)])
}

/// Runs a whole episode: one timed recommender call per policy step.
pub fn run_episode(
    scene: &Scene,
    config: &ExperimentConfig,
    recommender: &mut dyn ViewpointRecommender,
    controller: &mut dyn Controller,
    record_trace: bool,
) -> anyhow::Result<(EpisodeRecord, Option<Trace>)> {
    let name = recommender.name().to_string();
    recommender.reset(&scene.world, planner_seed(scene, &name))?;
    controller.reset(&scene.world, &scene.start);
    let mut episode = Episode::new(scene, config, record_trace);
    let mut runtimes = Vec::new();
    while episode.status() == Status::Running {
        let started = Instant::now();
        let reference = recommender.recommend(&episode.context())?;
        runtimes.push(started.elapsed().as_secs_f64());
        let delta = reference - episode.state().position;
        episode.advance_by(delta, controller);
    }
    let record = episode.record(&name, &runtimes, controller.stats());
    Ok((record, episode.into_trace()))
}
