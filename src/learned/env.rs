//! Training's environments: the PPO batch's [`TrainEnv`] (the shared
//! [`ExplorationEnv`] with automatic resets from a map pool), and the
//! expert episodes for cloning.

use std::sync::Arc;

use anyhow::Context;
use rand_chacha::ChaCha8Rng;

use crate::config::ExperimentConfig;
use crate::control::{ControlStats, Controller, MpcController, Teammate};
use crate::env::{ExplorationEnv, MapPool};
use crate::episode::{planner_seed, Episode, Status};
use crate::geometry::Vec2;
use crate::observation::{ActionGrid, MapExtras, PolicyObservation};
use crate::recommender::{PolicyObserver, ViewpointRecommender};
use crate::robot::{Input, RobotState};
use crate::world::{Scene, World};

/// Forwards to the MPC and remembers the last position of the first plan it
/// makes after [`arm`](Self::arm): the behaviour-cloning label.
pub struct PlanEndRecorder {
    pub mpc: MpcController,
    armed: bool,
    pub plan_end: Option<Vec2>,
}

impl PlanEndRecorder {
    pub fn new(config: &ExperimentConfig) -> anyhow::Result<Self> {
        Ok(Self {
            mpc: MpcController::for_experiment(config)?,
            armed: false,
            plan_end: None,
        })
    }

    /// Records the plan of the next control call.
    pub fn arm(&mut self) {
        self.armed = true;
        self.plan_end = None;
    }
}

impl Controller for PlanEndRecorder {
    fn reset(&mut self, world: &World, state: &RobotState) {
        self.mpc.reset(world, state);
    }

    fn control(
        &mut self,
        world: &World,
        state: &RobotState,
        reference: Vec2,
        teammates: &[Teammate<'_>],
    ) -> Input {
        let u = self.mpc.control(world, state, reference, teammates);
        if self.armed {
            self.armed = false;
            self.plan_end = self.mpc.plan().last().copied();
        }
        u
    }

    fn plan(&self) -> &[Vec2] {
        self.mpc.plan()
    }

    fn stats(&self) -> ControlStats {
        self.mpc.stats()
    }
}

/// How an episode ended, for the training statistics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeEnd {
    /// Sum of normalised step rewards.
    pub reward: f64,
    pub succeeded: bool,
}

/// One environment of the PPO batch: an [`ExplorationEnv`] on maps drawn
/// from the pool, starting a new episode as soon as one ends.
pub struct TrainEnv {
    env: ExplorationEnv,
    /// Builds the network's observations.
    observer: PolicyObserver,
    rng: ChaCha8Rng,
}

/// What one policy step of a [`TrainEnv`] gave.
pub struct EnvStep {
    /// Normalised reward of the step.
    pub reward: f64,
    /// The episode ended with this step (the environment has already started the next).
    pub done: bool,
    pub ended: Option<EpisodeEnd>,
}

impl TrainEnv {
    /// An environment whose observations `observer` builds.
    pub fn new(
        config: Arc<ExperimentConfig>,
        scene: Arc<Scene>,
        mut observer: PolicyObserver,
        rng: ChaCha8Rng,
    ) -> anyhow::Result<Self> {
        observer.reset(&scene.world)?;
        Ok(Self {
            env: ExplorationEnv::new(config, scene, false)?,
            observer,
            rng,
        })
    }

    /// The policy input now.
    pub fn observation(&mut self) -> anyhow::Result<PolicyObservation> {
        let observer = &mut self.observer;
        self.env.with_context(|ctx| observer.observe(ctx))
    }

    /// Moves towards robot position + `delta` (m, world frame) for one
    /// policy step; on the end of the episode starts a new one on a map
    /// drawn from `pool` ([`MapPool::draw`] with the `allowed` counts), under
    /// its group's settings.
    pub fn step(
        &mut self,
        delta: Vec2,
        pool: &MapPool,
        allowed: &[usize],
    ) -> anyhow::Result<EnvStep> {
        let step = self.env.step(delta);
        let ended = step.ended.map(|outcome| EpisodeEnd {
            reward: self.env.episode_return(),
            succeeded: outcome.succeeded(),
        });
        if ended.is_some() {
            let group = pool.draw(allowed, &mut self.rng)?;
            let scene = group.draw(&mut self.rng);
            self.observer.reset(&scene.world)?;
            if Arc::ptr_eq(self.env.config(), &group.config) {
                self.env.restart(scene);
            } else {
                self.env = ExplorationEnv::new(Arc::clone(&group.config), scene, false)?;
            }
        }
        Ok(EnvStep {
            reward: step.reward,
            done: ended.is_some(),
            ended,
        })
    }
}

/// Which displacement the cloned policy learns from the expert.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CloningLabel {
    /// The last position of the MPC plan made for the expert's reference,
    /// minus the robot position (the paper).
    MpcPlanEnd,
    /// The expert's reference (clamped to the action square) minus the robot position.
    Reference,
}

impl CloningLabel {
    /// The δ label, m, world frame, each axis clamped to ±`half_extent_m`:
    /// the expert's `reference` or the `plan_end` of the MPC plan made for
    /// it (the reference when there is no plan), minus the robot `position`.
    pub fn delta(
        self,
        position: Vec2,
        reference: Vec2,
        plan_end: Option<Vec2>,
        half_extent_m: f64,
    ) -> [f32; 2] {
        let target = match self {
            CloningLabel::Reference => reference,
            CloningLabel::MpcPlanEnd => plan_end.unwrap_or(reference),
        };
        let d = target - position;
        let e = half_extent_m;
        [d.x.clamp(-e, e) as f32, d.y.clamp(-e, e) as f32]
    }
}

/// One labelled episode (the expert's, or the policy's with the expert's
/// labels): the observation, label and reward of every policy step.
#[derive(Default)]
pub struct Demonstration {
    pub observations: Vec<PolicyObservation>,
    /// δ labels, m, world frame.
    pub labels: Vec<[f32; 2]>,
    /// The expert's weighted alternatives at each step (δ as the labels;
    /// weights sum to 1), when they are recorded and the expert labelled
    /// the step; empty otherwise.
    pub alternatives: Vec<Alternatives>,
    /// Whether each label is the expert's; otherwise it is the driving
    /// policy's own mean action, a target that keeps what the policy does
    /// where the expert did not take over.
    pub expert_labelled: Vec<bool>,
    /// Normalised step rewards.
    pub rewards: Vec<f32>,
    pub succeeded: bool,
}

impl Demonstration {
    /// Sum of the step rewards.
    pub fn reward(&self) -> f64 {
        self.rewards.iter().map(|&r| r as f64).sum()
    }

    /// Discounted reward-to-go of every step (0 after the end).
    pub fn returns(&self, gamma: f64) -> Vec<f32> {
        let mut g = 0.0;
        let mut out = vec![0.0; self.rewards.len()];
        for (t, &r) in self.rewards.iter().enumerate().rev() {
            g = r as f64 + gamma * g;
            out[t] = g as f32;
        }
        out
    }
}

/// Weighted δ, m, world frame.
pub type Alternatives = Vec<(f32, [f32; 2])>;

/// What a labelled episode records.
#[derive(Debug, Clone, Copy)]
pub struct Labelling {
    pub label: CloningLabel,
    /// Whether the expert's [`ViewpointRecommender::alternatives`] are recorded too.
    pub alternatives: bool,
    /// The action grid of the policy the observations are for.
    pub action_grid: Option<ActionGrid>,
    /// The channels beyond the paper's maps that its network sees.
    pub extras: MapExtras,
}

impl Labelling {
    /// The expert's alternatives after its latest call as δ from `position`
    /// (clamped like the labels), when they are recorded.
    pub fn alternatives_of(
        &self,
        expert: &dyn ViewpointRecommender,
        position: Vec2,
        half_extent_m: f64,
    ) -> Alternatives {
        if !self.alternatives {
            return Vec::new();
        }
        expert
            .alternatives()
            .into_iter()
            .map(|(w, p)| {
                let d = CloningLabel::Reference.delta(position, p, None, half_extent_m);
                (w as f32, d)
            })
            .collect()
    }
}

/// Runs the expert with the MPC on `scene` and records what it did.
pub fn demonstrate(
    scene: &Scene,
    config: &ExperimentConfig,
    expert: &mut dyn ViewpointRecommender,
    labelling: Labelling,
) -> anyhow::Result<Demonstration> {
    let mut controller = PlanEndRecorder::new(config)?;
    controller.reset(&scene.world, scene.start());
    expert.reset(&scene.world, planner_seed(scene, expert.family()))?;
    let mut observer = PolicyObserver::new(labelling.extras, labelling.action_grid);
    observer.reset(&scene.world)?;
    let mut episode = Episode::new(scene, config, false);
    let mut demo = Demonstration::default();
    let half_extent = config.episode.action_half_extent_m;
    while episode.status() == Status::Running {
        let ctx = episode.context();
        let position = ctx.state.position;
        demo.observations.push(observer.observe(&ctx)?);
        let reference = expert
            .recommend(&ctx)
            .with_context(|| format!("expert `{}` on {}", expert.name(), scene.label))?;
        let reference = episode.clamp_reference(reference);
        demo.alternatives
            .push(labelling.alternatives_of(expert, position, half_extent));
        controller.arm();
        let out = episode.advance(reference, &mut controller);
        demo.labels.push(labelling.label.delta(
            position,
            reference,
            controller.plan_end,
            half_extent,
        ));
        demo.expert_labelled.push(true);
        demo.rewards.push(out.reward as f32);
        demo.succeeded = out.status.succeeded();
    }
    Ok(demo)
}
