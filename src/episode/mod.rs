//! The episode loop: 0.1 s simulation steps; every N_a steps the robot
//! measures, the belief is updated, the reward is counted and the
//! recommender is asked for a new reference; a controller drives towards it.
//! As in the original environment's reset, the robot also measures once at
//! its start pose, before the first recommender call, and that measurement
//! earns no reward (a correction to the original code's reward, docs/experiment.md).

use crate::belief::BeliefMap;
use crate::cells::CellSet;
use crate::comms::{Measurement, Radio};
use crate::config::{CommsModel, ExperimentConfig, SensedTeammates};
use crate::control::{ControlStats, Controller};
use crate::geometry::Vec2;
use crate::observation::LocalGrid;
use crate::recommender::{PlanningContext, TeammateView, ViewpointRecommender};
use crate::robot::{self, RobotState};
use crate::sensing;
use crate::util::mix_seed;
use crate::util::Fnv1a;
use crate::world::Scene;

mod record;
mod team;

pub use record::{EpisodeRecord, Outcome, COVERAGE_LEVELS, LATER_FIELDS, WALL_TIME_FIELDS};
pub use team::{decide, Intent, TeamTalk};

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

/// What happened, for figures and animations: each robot's path and
/// references, a frame per policy step and the final belief.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// Per robot, in team order.
    pub robots: Vec<RobotTrace>,
    /// The episode at the end of every policy step.
    pub frames: Vec<Frame>,
    /// Belief at the end.
    pub final_belief: Option<BeliefMap>,
}

/// One robot's part of a [`Trace`].
#[derive(Debug, Clone, Default)]
pub struct RobotTrace {
    /// Position after every simulation step, starting with the start, m.
    pub positions: Vec<Vec2>,
    /// Reference of every policy step, m.
    pub references: Vec<Vec2>,
}

/// The episode at the end of one policy step, after its measurement.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Simulated time, s.
    pub time_s: f64,
    /// Per robot, in team order.
    pub robots: Vec<RobotFrame>,
    /// Belief cells the step's measurements saw.
    pub seen: CellSet,
    /// Belief after the measurements.
    pub belief: BeliefMap,
    /// How many of each robot's [`RobotTrace::positions`] it had passed: the path so far.
    pub path_points: usize,
}

/// One robot at the end of a policy step.
#[derive(Debug, Clone)]
pub struct RobotFrame {
    pub state: RobotState,
    /// The (clamped) reference the step drove to, world frame, m.
    pub reference: Vec2,
    /// The controller's predicted positions at the step's last solve (empty
    /// for controllers that do not plan), world frame, m.
    pub plan: Vec<Vec2>,
}

/// One robot of a running episode: what is its own. The belief, the
/// reward and the clock belong to the team.
struct Member {
    state: RobotState,
    local_grid: LocalGrid,
    path_length: f64,
}

/// A running episode on one scene: a team of one or more robots (one per
/// start of the scene) sharing one belief, or under the radio each with its own. Drive it with
/// [`Episode::advance_team`] (or [`Episode::advance`] for a single robot);
/// the learned policy's training steps it this way too.
pub struct Episode<'s> {
    scene: &'s Scene,
    config: &'s ExperimentConfig,
    robots: Vec<Member>,
    /// The team's one belief (under the radio: the prior; the team's
    /// knowledge is the radio's).
    belief: BeliefMap,
    information: Vec<f64>,
    /// The channel and each robot's own belief, under `team.comms.model = "radio"`.
    radio: Option<Radio>,
    steps: usize,
    policy_steps: usize,
    reward: f64,
    min_clearance: f64,
    /// Smallest distance between two robots' discs, m; `None` for one robot.
    min_robot_clearance: Option<f64>,
    prior_entropy: f64,
    /// Belief cells some robot has seen.
    seen: CellSet,
    coverage_times_s: [Option<f64>; COVERAGE_LEVELS.len()],
    /// The team's total distance driven when each level was reached, m.
    coverage_paths_m: [Option<f64>; COVERAGE_LEVELS.len()],
    coverage_curve: Vec<u16>,
    entropy_curve: Vec<u16>,
    status: Status,
    trace: Option<Trace>,
}

impl<'s> Episode<'s> {
    /// A new episode at the scene's starts, after the unrewarded start measurement.
    pub fn new(scene: &'s Scene, config: &'s ExperimentConfig, record_trace: bool) -> Self {
        let world = &scene.world;
        let belief = BeliefMap::prior(world.lattice().cells());
        let information = belief.information_map(&config.sensor);
        let prior_entropy = belief.entropy_of(world.free_cells());
        let radius = config.robot.radius_m;
        let robots: Vec<Member> = scene
            .starts
            .iter()
            .map(|&state| Member {
                state,
                local_grid: LocalGrid::around(world, &state, &config.episode),
                path_length: 0.0,
            })
            .collect();
        let min_clearance = robots
            .iter()
            .map(|r| world.distance_to_obstacles(r.state.position) - radius)
            .fold(f64::INFINITY, f64::min);
        let mut episode = Self {
            scene,
            config,
            min_robot_clearance: robot_clearance(&robots, radius),
            robots,
            belief,
            information,
            radio: (config.team.comms.model == CommsModel::Radio).then(|| {
                Radio::new(
                    &config.team.comms,
                    world.lattice().cells(),
                    scene.robots(),
                    channel_seed(scene),
                )
            }),
            steps: 0,
            policy_steps: 0,
            reward: 0.0,
            min_clearance,
            prior_entropy,
            seen: CellSet::EMPTY,
            coverage_times_s: [None; COVERAGE_LEVELS.len()],
            coverage_paths_m: [None; COVERAGE_LEVELS.len()],
            coverage_curve: Vec::new(),
            entropy_curve: Vec::new(),
            status: Status::Running,
            trace: record_trace.then(|| Trace {
                robots: scene
                    .starts
                    .iter()
                    .map(|s| RobotTrace {
                        positions: vec![s.position],
                        references: Vec::new(),
                    })
                    .collect(),
                ..Trace::default()
            }),
        };
        episode.measure();
        episode.sample_curves();
        episode
    }

    pub fn scene(&self) -> &Scene {
        self.scene
    }

    /// How many robots the team has.
    pub fn robots(&self) -> usize {
        self.robots.len()
    }

    /// Robot 0's state: the single robot's.
    pub fn state(&self) -> &RobotState {
        &self.robots[0].state
    }

    /// The state of robot `robot`.
    pub fn state_of(&self, robot: usize) -> &RobotState {
        &self.robots[robot].state
    }

    /// The team's belief: under the radio, of every measurement any robot made.
    pub fn belief(&self) -> &BeliefMap {
        match &self.radio {
            Some(radio) => radio.team_belief(),
            None => &self.belief,
        }
    }

    /// The channel and what each robot knows, under the radio.
    pub fn radio(&self) -> Option<&Radio> {
        self.radio.as_ref()
    }

    pub fn status(&self) -> Status {
        self.status
    }

    pub fn time_s(&self) -> f64 {
        self.steps as f64 * self.config.robot.dt_s
    }

    /// Entropy of the free cells over their prior entropy.
    pub fn entropy_ratio(&self) -> f64 {
        self.belief().entropy_of(self.scene.world.free_cells()) / self.prior_entropy
    }

    /// The share of the free cells that some robot has seen.
    pub fn coverage(&self) -> f64 {
        let free = self.scene.world.free_cells();
        self.seen.intersection_len(free) as f64 / free.len().max(1) as f64
    }

    /// Appends the coverage and the entropy ratio to the curves, per mille.
    fn sample_curves(&mut self) {
        let per_mille = |x: f64| (1000.0 * x).round().clamp(0.0, 1000.0) as u16;
        self.coverage_curve.push(per_mille(self.coverage()));
        self.entropy_curve.push(per_mille(self.entropy_ratio()));
    }

    /// What a single robot's recommender may read now.
    pub fn context(&self) -> PlanningContext<'_> {
        self.context_of(0, &[])
    }

    /// What robot `robot`'s recommender may read now, with what it knows
    /// of its `teammates` ([`Episode::teammates_of`]).
    pub fn context_of<'a>(
        &'a self,
        robot: usize,
        teammates: &'a [TeammateView],
    ) -> PlanningContext<'a> {
        let member = &self.robots[robot];
        let (belief, information) = match &self.radio {
            Some(radio) => (radio.belief_of(robot), radio.information_of(robot)),
            None => (&self.belief, self.information.as_slice()),
        };
        PlanningContext {
            world: &self.scene.world,
            config: self.config,
            state: &member.state,
            belief,
            information,
            local_grid: &member.local_grid,
            time_s: self.time_s(),
            policy_step: self.policy_steps,
            robot,
            teammates,
        }
    }

    /// The displacement from each robot to its intent's reference, m,
    /// world frame: the form in which the team is advanced.
    pub fn deltas_to(&self, intents: &[Intent]) -> Vec<Vec2> {
        intents
            .iter()
            .zip(&self.robots)
            .map(|(i, r)| i.reference - r.state.position)
            .collect()
    }

    /// The reference clamped into the action square around robot `robot`.
    pub fn clamp_reference_of(&self, robot: usize, reference: Vec2) -> Vec2 {
        let e = self.config.episode.action_half_extent_m;
        let p = self.robots[robot].state.position;
        Vec2::new(
            reference.x.clamp(p.x - e, p.x + e),
            reference.y.clamp(p.y - e, p.y + e),
        )
    }

    /// The reference clamped into the action square around the (single) robot.
    pub fn clamp_reference(&self, reference: Vec2) -> Vec2 {
        self.clamp_reference_of(0, reference)
    }

    /// Runs one policy step of a single robot towards its position +
    /// `delta` (m, world frame): the form in which learned policies and
    /// [`crate::env`] act. [`run_episode`] hands a recommender's reference
    /// over in this form too, so that an environment driven by a
    /// recommender's advice repeats its episode bit for bit.
    pub fn advance_by(
        &mut self,
        delta: Vec2,
        controller: &mut dyn Controller,
    ) -> PolicyStepOutcome {
        self.advance(self.state().position + delta, controller)
    }

    /// Runs one policy step of a single robot towards `reference`.
    pub fn advance(
        &mut self,
        reference: Vec2,
        controller: &mut dyn Controller,
    ) -> PolicyStepOutcome {
        self.advance_team(&[reference], &mut [controller])
    }

    /// Runs one policy step of the team, each robot towards its position +
    /// its `deltas` entry (m, world frame).
    pub fn advance_team_by(
        &mut self,
        deltas: &[Vec2],
        controllers: &mut [&mut dyn Controller],
    ) -> PolicyStepOutcome {
        let references: Vec<Vec2> = self
            .robots
            .iter()
            .zip(deltas)
            .map(|(r, &d)| r.state.position + d)
            .collect();
        self.advance_team(&references, controllers)
    }

    /// Runs one policy step of the team, robot i towards `references[i]`
    /// with `controllers[i]`: N_a simulation steps (fewer on a collision or
    /// the timeout), then every robot's measurement, the one belief update,
    /// the reward and the termination check. In each simulation step the
    /// robots' controllers solve in team order, each from its teammates'
    /// plans of the step before, so the step does not depend on who solves
    /// first. Touching an obstacle, a wall or a teammate ends the episode.
    pub fn advance_team(
        &mut self,
        references: &[Vec2],
        controllers: &mut [&mut dyn Controller],
    ) -> PolicyStepOutcome {
        assert_eq!(
            self.status,
            Status::Running,
            "advance called on a finished episode"
        );
        let n = self.robots.len();
        assert!(
            references.len() == n && controllers.len() == n,
            "one reference and one controller per robot"
        );
        let cfg = self.config;
        let world = &self.scene.world;
        let radius = cfg.robot.radius_m;
        let references: Vec<Vec2> = (0..n)
            .map(|r| self.clamp_reference_of(r, references[r]))
            .collect();
        let cell_m = world.lattice().cell_m;
        let area_m2 = world.free_cells().len() as f64 * cell_m * cell_m;
        let max_steps = cfg.episode.max_steps(cfg.robot.dt_s, area_m2);
        let mut collided = false;
        let mut inputs = Vec::with_capacity(n);
        for _ in 0..cfg.episode.policy_period_steps {
            // The plans of the step before (or what sensing predicts),
            // fixed before anyone solves.
            let constant_velocity = self.radio.is_some()
                && cfg.team.comms.sensed_teammates == SensedTeammates::ConstantVelocity;
            let plans: Vec<Vec<Vec2>> = if n == 1 {
                Vec::new()
            } else if constant_velocity {
                self.sensed_plans()
            } else {
                controllers.iter().map(|c| c.plan().to_vec()).collect()
            };
            inputs.clear();
            for (r, controller) in controllers.iter_mut().enumerate() {
                let teammates = self.controller_teammates(r, &plans);
                let state = &self.robots[r].state;
                inputs.push(controller.control(world, state, references[r], &teammates));
            }
            for (r, member) in self.robots.iter_mut().enumerate() {
                let next = robot::step(&cfg.robot, &member.state, inputs[r]);
                member.path_length += (next.position - member.state.position).norm();
                member.state = next;
                let clearance = world.distance_to_obstacles(next.position) - radius;
                self.min_clearance = self.min_clearance.min(clearance);
                collided |= clearance < 0.0;
                if let Some(t) = &mut self.trace {
                    t.robots[r].positions.push(next.position);
                }
            }
            self.steps += 1;
            if let Some(c) = robot_clearance(&self.robots, radius) {
                let least = self.min_robot_clearance.map_or(c, |m| m.min(c));
                self.min_robot_clearance = Some(least);
                collided |= c < 0.0;
            }
            if collided || self.steps >= max_steps {
                break;
            }
        }
        self.policy_steps += 1;
        let (information_nats, seen) = self.measure();
        let time_s = self.time_s();
        if let Some(t) = &mut self.trace {
            for (trace, &reference) in t.robots.iter_mut().zip(&references) {
                trace.references.push(reference);
            }
            t.frames.push(Frame {
                time_s,
                robots: self
                    .robots
                    .iter()
                    .zip(&references)
                    .zip(controllers.iter())
                    .map(|((member, &reference), controller)| RobotFrame {
                        state: member.state,
                        reference,
                        plan: controller.plan().to_vec(),
                    })
                    .collect(),
                seen,
                belief: match &self.radio {
                    Some(radio) => radio.team_belief().clone(),
                    None => self.belief.clone(),
                },
                path_points: t.robots[0].positions.len(),
            });
        }
        let reward = cfg.reward.step_reward(information_nats, collided);
        self.reward += reward;
        let goal = (1.0 - cfg.episode.coverage_beta) * self.prior_entropy;
        self.status = if collided {
            Status::Ended(Outcome::Collided)
        } else if self.belief().entropy_of(world.free_cells()) <= goal
            && self.coverage() >= cfg.episode.coverage_goal
        {
            Status::Ended(Outcome::Succeeded {
                completion_time_s: time_s,
            })
        } else if self.steps >= max_steps {
            Status::Ended(Outcome::TimedOut)
        } else {
            Status::Running
        };
        let period = cfg.episode.curve_period_policy_steps;
        if self.policy_steps.is_multiple_of(period) || self.status != Status::Running {
            self.sample_curves();
        }
        PolicyStepOutcome {
            reward,
            information_nats,
            status: self.status,
        }
    }

    /// Every robot measures at its position, the measurements are pooled
    /// (a cell seen by several robots is one observation of it, and a
    /// target is detected when any robot detects it), and the belief, its
    /// mutual information map and the egocentric grids are updated.
    /// Returns the information the measurements gained (the MI of the
    /// union of the visible cells before the update, each cell once),
    /// nats, and that union.
    fn measure(&mut self) -> (f64, CellSet) {
        let cfg = self.config;
        let scene = self.scene;
        let world = &scene.world;
        let (information_nats, visible) = match &mut self.radio {
            None => {
                let mut visible =
                    sensing::visible_cells(world, &cfg.sensor, self.robots[0].state.position);
                let mut detected = Vec::new();
                for (r, member) in self.robots.iter().enumerate() {
                    let p = member.state.position;
                    if r > 0 {
                        visible.union_with(&sensing::visible_cells(world, &cfg.sensor, p));
                    }
                    detected.extend(sensing::detected_targets(&cfg.sensor, p, &scene.targets));
                }
                let information_nats = visible.sum_over(&self.information);
                self.belief.update(world, &cfg.sensor, &visible, &detected);
                self.information = self.belief.information_map(&cfg.sensor);
                (information_nats, visible)
            }
            Some(radio) => {
                let measurements: Vec<Measurement> = self
                    .robots
                    .iter()
                    .map(|member| {
                        let p = member.state.position;
                        let detected = sensing::detected_targets(&cfg.sensor, p, &scene.targets);
                        let seen = sensing::visible_cells(world, &cfg.sensor, p);
                        Measurement::new(world, &cfg.sensor, seen, &detected)
                    })
                    .collect();
                let mut visible = CellSet::EMPTY;
                for m in &measurements {
                    visible.union_with(&m.visible);
                }
                let information_nats = radio.measure(&cfg.sensor, measurements);
                radio.deliver_due(&cfg.sensor, self.policy_steps);
                (information_nats, visible)
            }
        };
        // Under the radio every robot then tells what it knows, in team order.
        for r in 0..self.robots.len() {
            self.beacon(r);
        }
        self.seen.union_with(&visible);
        let coverage = self.coverage();
        let time_s = self.time_s();
        let path_m: f64 = self.robots.iter().map(|r| r.path_length).sum();
        for ((time, path), &level) in self
            .coverage_times_s
            .iter_mut()
            .zip(&mut self.coverage_paths_m)
            .zip(&COVERAGE_LEVELS)
        {
            if time.is_none() && coverage >= level {
                *time = Some(time_s);
                *path = Some(path_m);
            }
        }
        for member in &mut self.robots {
            member.local_grid = LocalGrid::around(world, &member.state, &cfg.episode);
        }
        (information_nats, visible)
    }

    /// Under the radio, robot `robot` sends a beacon with what it knows
    /// now; nothing under the perfect channel.
    fn beacon(&mut self, robot: usize) {
        let Some(radio) = &mut self.radio else {
            return;
        };
        let sensor = &self.config.sensor;
        let states: Vec<RobotState> = self.robots.iter().map(|m| m.state).collect();
        radio.broadcast(&self.scene.world, sensor, &states, robot, self.policy_steps);
        radio.refresh(sensor);
    }

    /// Each robot's coverage by what it knows (the cells the measurements
    /// it holds saw, over the free cells), under the radio; empty under
    /// the perfect channel, where each knows what the team knows.
    pub fn robot_coverage(&self) -> Vec<f64> {
        let Some(radio) = &self.radio else {
            return Vec::new();
        };
        let free = self.scene.world.free_cells();
        (0..self.robots.len())
            .map(|r| radio.seen_by(r).intersection_len(free) as f64 / free.len().max(1) as f64)
            .collect()
    }

    /// The record of a finished (or abandoned) episode; `runtimes_s` holds
    /// the CPU time of every recommender call of every robot.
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
            robots: self.robots.len(),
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
            min_robot_clearance_m: self.min_robot_clearance,
            path_length_m: self.robots.iter().map(|r| r.path_length).sum(),
            robot_path_lengths_m: self.robots.iter().map(|r| r.path_length).collect(),
            coverage_times_s: self.coverage_times_s,
            coverage_paths_m: self.coverage_paths_m,
            coverage_curve: self.coverage_curve.clone(),
            entropy_curve: self.entropy_curve.clone(),
            robot_coverage: self.robot_coverage(),
        }
    }

    /// The trace so far, if one is recorded (its final belief is set by
    /// [`into_trace`](Self::into_trace)).
    pub fn trace(&self) -> Option<&Trace> {
        self.trace.as_ref()
    }

    /// The trace, with the final belief, if one was recorded.
    pub fn into_trace(self) -> Option<Trace> {
        let belief = self.belief().clone();
        self.trace.map(|mut t| {
            t.final_belief = Some(belief);
            t
        })
    }
}

/// The smallest distance between two robots' discs, m; `None` for one robot.
fn robot_clearance(robots: &[Member], radius_m: f64) -> Option<f64> {
    robots
        .iter()
        .enumerate()
        .flat_map(|(i, a)| {
            robots[i + 1..]
                .iter()
                .map(move |b| (a.state.position - b.state.position).norm() - 2.0 * radius_m)
        })
        .reduce(f64::min)
}

/// Mixed into the map's seed for the radio's stream of losses.
const CHANNEL_STREAM: u64 = 0x0063_6861_6e6e_656c; // "channel"

/// The seed of the radio's losses in an episode on `scene`: the same for
/// every planner, so that rows meet the same channel draws where they send alike.
fn channel_seed(scene: &Scene) -> u64 {
    let map = u64::from_str_radix(&scene.content_hash(), 16).expect("hash is hex");
    mix_seed(&[map, CHANNEL_STREAM])
}

/// The recommender's seed for an episode: a pure function of the map's
/// content and the recommender's algorithm
/// ([`ViewpointRecommender::family`]).
pub fn planner_seed(scene: &Scene, family: &str) -> u64 {
    let map = u64::from_str_radix(&scene.content_hash(), 16).expect("hash is hex");
    mix_seed(&[map, Fnv1a::hash_str(family)])
}

/// The seed of robot `robot`'s recommender: robot 0 takes the episode's
/// [`planner_seed`], so a single robot draws as it always has.
pub fn robot_seed(scene: &Scene, family: &str, robot: usize) -> u64 {
    let seed = planner_seed(scene, family);
    if robot == 0 {
        seed
    } else {
        mix_seed(&[seed, robot as u64])
    }
}

/// Runs a whole single-robot episode: one timed recommender call per policy step.
pub fn run_episode(
    scene: &Scene,
    config: &ExperimentConfig,
    recommender: &mut dyn ViewpointRecommender,
    controller: &mut dyn Controller,
    record_trace: bool,
) -> anyhow::Result<(EpisodeRecord, Option<Trace>)> {
    run_team_episode(
        scene,
        config,
        &mut [recommender],
        &mut [controller],
        record_trace,
    )
}

/// Runs a whole episode of the scene's team, robot i with `recommenders[i]`
/// and `controllers[i]`: every policy step the team [`decide`]s, each
/// robot's time counting as one recommender call. The record's control
/// counters are the team's summed.
pub fn run_team_episode(
    scene: &Scene,
    config: &ExperimentConfig,
    recommenders: &mut [&mut dyn ViewpointRecommender],
    controllers: &mut [&mut dyn Controller],
    record_trace: bool,
) -> anyhow::Result<(EpisodeRecord, Option<Trace>)> {
    let n = scene.robots();
    anyhow::ensure!(
        recommenders.len() == n && controllers.len() == n,
        "a team of {n} needs {n} recommenders and controllers, got {} and {}",
        recommenders.len(),
        controllers.len()
    );
    let name = recommenders[0].name().to_string();
    for (r, (recommender, controller)) in recommenders
        .iter_mut()
        .zip(controllers.iter_mut())
        .enumerate()
    {
        let seed = robot_seed(scene, recommender.family(), r);
        recommender.reset(&scene.world, seed)?;
        controller.reset(&scene.world, &scene.starts[r]);
    }
    let mut episode = Episode::new(scene, config, record_trace);
    let mut runtimes = Vec::new();
    let mut talk = TeamTalk::default();
    while episode.status() == Status::Running {
        let (intents, spent) = decide(&mut episode, recommenders, &mut talk)?;
        runtimes.extend(spent);
        let deltas = episode.deltas_to(&intents);
        episode.advance_team_by(&deltas, controllers);
        talk.last_step = intents;
    }
    let control = controllers.iter().map(|c| c.stats()).sum();
    let record = episode.record(&name, &runtimes, control);
    Ok((record, episode.into_trace()))
}
