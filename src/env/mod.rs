//! The exploration task as a reinforcement-learning environment: an
//! [`Episode`] with its own MPC, stepped one policy step (0.5 s) at a time
//! by a displacement δ. `wtln train` steps its PPO batch through
//! [`ExplorationEnv`], and so does the Python binding (`python/`), which is
//! why this module needs neither libtorch nor anything of the learned
//! policy. Like every planner, an agent acting here sees the world only
//! through the observation; the hidden targets stay inside the episode.
//!
//! A scene with several starts makes a team: one agent per robot, each
//! with its own MPC, stepped together (the PettingZoo front in Python); a
//! team of one is the single-robot task.

mod batch;

pub use batch::{
    ActionForm, Actions, BatchEnv, BatchOptions, ExpertFactory, ObservationBuffers,
    ObservationSizes, StepResult,
};

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use anyhow::Context;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::config::{ExperimentConfig, Scenario};
use crate::control::{Controller, MpcController};
use crate::episode::{self, robot_seed, Episode, EpisodeRecord, Intent, Outcome, Status, TeamTalk};
use crate::geometry::Vec2;
use crate::maps::MapSource;
use crate::observation::PolicyObservation;
use crate::recommender::{PlanningContext, PolicyObserver, ViewpointRecommender};
use crate::robot::RobotState;
use crate::world::Scene;

/// Maps drawn up front (training's fixed map sets), in groups: one per
/// obstacle count of the recipe's random maps, then those of its other
/// families (another scenario's random maps or floor plans), each with
/// the settings its episodes run under.
pub struct MapPool {
    pub groups: Vec<MapGroup>,
}

/// The maps of one obstacle count of one family.
pub struct MapGroup {
    /// "n=2" for the recipe's own maps; "FAMILY n=2", or the family's
    /// name for floor plans.
    pub label: String,
    /// Obstacle count of its maps (0 for floor plans).
    pub count: usize,
    /// The family it belongs to, as an index into the recipe's families;
    /// `None` for the recipe's own maps.
    pub family: Option<usize>,
    pub config: Arc<ExperimentConfig>,
    pub scenes: Vec<Arc<Scene>>,
}

impl MapPool {
    /// Draws `per_count` random maps of every count with the generator's
    /// `seed` under `config`, in parallel.
    pub fn generate(
        config: &ExperimentConfig,
        seed: u64,
        counts: &[usize],
        per_count: usize,
    ) -> anyhow::Result<Self> {
        let config = Arc::new(config.clone());
        let groups = counts
            .iter()
            .map(|&n| {
                Ok(MapGroup {
                    label: format!("n={n}"),
                    count: n,
                    family: None,
                    config: Arc::clone(&config),
                    scenes: Self::scenes(per_count, |i| {
                        Ok(crate::generator::generate(&config, seed, n, i)?)
                    })?,
                })
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(Self { groups })
    }

    /// Adds family `family` (named `name`): `maps` maps of every obstacle
    /// count of `scenario`'s random maps, or `maps` of its floor plans,
    /// under generator seed `seed` and its settings, single-robot.
    pub fn add_family(
        &mut self,
        family: usize,
        name: &str,
        scenario: &Scenario,
        seed: u64,
        maps: usize,
    ) -> anyhow::Result<()> {
        let scenario = Scenario {
            seed,
            ..scenario.clone()
        };
        let (source, counts) = if scenario.floorplan.is_some() {
            (MapSource::FloorPlans, vec![0])
        } else {
            (MapSource::Random, scenario.obstacle_counts.clone())
        };
        let config = Arc::new(scenario.experiment.clone());
        for n in counts {
            let label = match source {
                MapSource::FloorPlans => name.to_string(),
                _ => format!("{name} n={n}"),
            };
            let scenes = Self::scenes(maps, |i| source.scene(&scenario, n, i, 1))?;
            self.groups.push(MapGroup {
                label,
                count: n,
                family: Some(family),
                config: Arc::clone(&config),
                scenes,
            });
        }
        Ok(())
    }

    fn scenes(
        count: usize,
        make: impl Fn(usize) -> anyhow::Result<Scene> + Sync,
    ) -> anyhow::Result<Vec<Arc<Scene>>> {
        use rayon::prelude::*;
        (0..count)
            .into_par_iter()
            .map(|i| make(i).map(Arc::new))
            .collect()
    }

    /// Every map with its group, group by group.
    pub fn maps(&self) -> impl Iterator<Item = (&MapGroup, &Arc<Scene>)> {
        self.groups
            .iter()
            .flat_map(|g| g.scenes.iter().map(move |s| (g, s)))
    }

    /// A uniformly drawn map of a uniformly drawn group: one of the
    /// recipe's own counts in `allowed` (which must be counts of the pool)
    /// or of another family (always allowed).
    pub fn draw(&self, allowed: &[usize], rng: &mut ChaCha8Rng) -> anyhow::Result<&MapGroup> {
        let own = |n: usize| {
            self.groups
                .iter()
                .find(|g| g.family.is_none() && g.count == n)
                .with_context(|| format!("no maps with {n} obstacles in the pool"))
        };
        let families: Vec<&MapGroup> = self.groups.iter().filter(|g| g.family.is_some()).collect();
        let k = rng.random_range(0..allowed.len() + families.len());
        match allowed.get(k) {
            Some(&n) => own(n),
            None => Ok(families[k - allowed.len()]),
        }
    }
}

impl MapGroup {
    /// A uniformly drawn map of the group.
    pub fn draw(&self, rng: &mut ChaCha8Rng) -> Arc<Scene> {
        Arc::clone(&self.scenes[rng.random_range(0..self.scenes.len())])
    }
}

/// Maps made when first asked for and kept: map `index` (with `obstacles`
/// obstacles, for random maps) of a [`MapSource`] under the scenario's
/// seed, with a team of `robots` placed on it, shared by every environment
/// that draws it. For environments whose map set is too large to draw up
/// front.
pub struct MapCache {
    scenario: Scenario,
    source: MapSource,
    robots: usize,
    scenes: Mutex<HashMap<(usize, usize), Arc<Scene>>>,
}

impl MapCache {
    /// Maps of `source` for a team of `robots`.
    pub fn new(scenario: Scenario, source: MapSource, robots: usize) -> Self {
        Self {
            scenario,
            source,
            robots,
            scenes: Mutex::new(HashMap::new()),
        }
    }

    /// The map, the same as `wtln episode --obstacles N --map K --robots R`
    /// (or `--map FILE --draw K`) makes under this seed.
    pub fn get(&self, obstacles: usize, index: usize) -> anyhow::Result<Arc<Scene>> {
        let key = (obstacles, index);
        if let Some(s) = self.lock().get(&key) {
            return Ok(Arc::clone(s));
        }
        // Made outside the lock: two environments asking at once both
        // make the same (deterministic) map, and one copy is kept.
        let scene = Arc::new(
            self.source
                .scene(&self.scenario, obstacles, index, self.robots)?,
        );
        Ok(Arc::clone(self.lock().entry(key).or_insert(scene)))
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<(usize, usize), Arc<Scene>>> {
        // A panic elsewhere cannot leave the map half-written: entries are inserted whole.
        self.scenes.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// What an episode borrows, owned together so that an environment can keep its episode.
struct EpisodeInputs {
    scene: Arc<Scene>,
    config: Arc<ExperimentConfig>,
}

self_cell::self_cell!(
    /// An [`Episode`] together with the scene and configuration it borrows.
    struct LiveEpisode {
        owner: EpisodeInputs,
        #[covariant]
        dependent: Episode,
    }
);

impl LiveEpisode {
    fn start(scene: Arc<Scene>, config: Arc<ExperimentConfig>, record_trace: bool) -> Self {
        LiveEpisode::new(EpisodeInputs { scene, config }, |i| {
            Episode::new(&i.scene, &i.config, record_trace)
        })
    }
}

/// What one policy step gave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// Normalised reward of the step.
    pub reward: f64,
    /// How the episode ended with this step; `None` while it runs. A
    /// collision or the coverage goal terminates it, the timeout truncates it.
    pub ended: Option<Outcome>,
}

/// One environment: an episode on a scene, an MPC per robot and the
/// return so far. [`step`](Self::step) it (or [`step_team`](Self::step_team))
/// with displacements until the episode ends, then
/// [`restart`](Self::restart) it on the next scene.
pub struct ExplorationEnv {
    episode: LiveEpisode,
    controllers: Vec<MpcController>,
    /// What the robots told each other: where each drove at the latest
    /// step, and the experts' plan messages.
    talk: TeamTalk,
    /// Sum of normalised step rewards of this episode.
    episode_return: f64,
    /// Whether episodes keep their [`Trace`](crate::episode::Trace), for drawing them.
    record_frames: bool,
}

impl ExplorationEnv {
    /// An environment at the start of an episode on `scene` (a team if it
    /// has several starts); its episodes keep their trace if
    /// `record_frames` (which changes nothing else).
    pub fn new(
        config: Arc<ExperimentConfig>,
        scene: Arc<Scene>,
        record_frames: bool,
    ) -> anyhow::Result<Self> {
        let mut controllers = (0..scene.robots())
            .map(|_| MpcController::for_experiment(&config))
            .collect::<anyhow::Result<Vec<_>>>()?;
        reset_controllers(&mut controllers, &scene);
        Ok(Self {
            episode: LiveEpisode::start(scene, config, record_frames),
            controllers,
            talk: TeamTalk::default(),
            episode_return: 0.0,
            record_frames,
        })
    }

    /// Starts a new episode on `scene` (the controllers start afresh too).
    /// The scene must have as many robots as the environment's first.
    pub fn restart(&mut self, scene: Arc<Scene>) {
        assert_eq!(
            scene.robots(),
            self.controllers.len(),
            "an environment keeps its team size"
        );
        let config = Arc::clone(&self.episode.borrow_owner().config);
        reset_controllers(&mut self.controllers, &scene);
        self.episode = LiveEpisode::start(scene, config, self.record_frames);
        self.talk = TeamTalk::default();
        self.episode_return = 0.0;
    }

    /// Robots in the team.
    pub fn robots(&self) -> usize {
        self.controllers.len()
    }

    pub fn scene(&self) -> &Arc<Scene> {
        &self.episode.borrow_owner().scene
    }

    /// The settings its episodes run under.
    pub fn config(&self) -> &Arc<ExperimentConfig> {
        &self.episode.borrow_owner().config
    }

    pub fn episode(&self) -> &Episode<'_> {
        self.episode.borrow_dependent()
    }

    pub fn status(&self) -> Status {
        self.episode().status()
    }

    /// Sum of normalised step rewards of this episode so far.
    pub fn episode_return(&self) -> f64 {
        self.episode_return
    }

    /// What robot `robot`'s recommender would see now, knowing what the
    /// robots before it decided at this step (`this_step`).
    fn with_context_of<R>(
        &self,
        robot: usize,
        this_step: &[Intent],
        f: impl FnOnce(&PlanningContext<'_>) -> R,
    ) -> R {
        let episode = self.episode();
        let teammates = episode.teammates_of(robot, this_step, &self.talk);
        f(&episode.context_of(robot, &teammates))
    }

    /// What a (single) robot's recommender would see now.
    pub fn with_context<R>(&self, f: impl FnOnce(&PlanningContext<'_>) -> R) -> R {
        self.with_context_of(0, &[], f)
    }

    /// The states of robot `robot`'s teammates, in team order, as it knows
    /// them: where they are under the perfect channel, what their latest
    /// beacons said under the radio.
    pub fn known_teammates(&self, robot: usize) -> Vec<RobotState> {
        self.episode()
            .teammates_of(robot, &[], &self.talk)
            .into_iter()
            .map(|t| t.state)
            .collect()
    }

    /// The policy input of robot `robot` now, built by `observer` (with
    /// the channels beyond the paper's that it makes); the observer must
    /// have been reset for this episode.
    pub fn observe_with(
        &self,
        robot: usize,
        observer: &mut PolicyObserver,
    ) -> anyhow::Result<PolicyObservation> {
        self.with_context_of(robot, &[], |ctx| observer.observe(ctx))
    }

    /// Runs one policy step of a single robot towards its position +
    /// `delta` (m, world frame; the episode clamps the reference into the
    /// action square). The episode must be running.
    pub fn step(&mut self, delta: Vec2) -> Transition {
        self.step_team(&[delta])
    }

    /// Runs one policy step of the team, robot i towards its position +
    /// `deltas[i]`. The episode must be running.
    pub fn step_team(&mut self, deltas: &[Vec2]) -> Transition {
        let mut controllers: Vec<&mut dyn Controller> = self
            .controllers
            .iter_mut()
            .map(|c| c as &mut dyn Controller)
            .collect();
        let episode = self.episode.borrow_dependent();
        self.talk.last_step = deltas
            .iter()
            .enumerate()
            .map(|(r, &d)| Intent {
                reference: episode.state_of(r).position + d,
                goal: None,
            })
            .collect();
        let out = self
            .episode
            .with_dependent_mut(|_, e| e.advance_team_by(deltas, &mut controllers));
        self.episode_return += out.reward;
        Transition {
            reward: out.reward,
            ended: match out.status {
                Status::Running => None,
                Status::Ended(o) => Some(o),
            },
        }
    }

    /// The displacement `recommender` recommends a single robot now, m,
    /// world frame: what [`step`](Self::step) takes. The recommender must
    /// have been reset for this episode ([`reset_expert`](Self::reset_expert)).
    pub fn recommend(
        &mut self,
        recommender: &mut dyn ViewpointRecommender,
    ) -> anyhow::Result<Vec2> {
        Ok(self.recommend_team(&mut [recommender])?[0])
    }

    /// The displacement each robot's recommender (`recommenders[i]` for
    /// robot i) recommends now, the team deciding as in an episode
    /// ([`episode::decide`]: plan exchange, then team order), m, world
    /// frame: what [`step_team`](Self::step_team) takes.
    pub fn recommend_team(
        &mut self,
        recommenders: &mut [&mut dyn ViewpointRecommender],
    ) -> anyhow::Result<Vec<Vec2>> {
        let talk = &mut self.talk;
        let (intents, _) = self
            .episode
            .with_dependent_mut(|_, episode| episode::decide(episode, recommenders, talk))
            .with_context(|| format!("`{}` on {}", recommenders[0].name(), self.scene().label))?;
        Ok(self.episode().deltas_to(&intents))
    }

    /// Resets `recommender` for this episode with the seed `wtln` gives
    /// robot `robot`'s recommender on this map, so that following the
    /// advice step by step repeats `wtln episode --planner NAME` on the map.
    pub fn reset_expert_of(
        &self,
        robot: usize,
        recommender: &mut dyn ViewpointRecommender,
    ) -> anyhow::Result<()> {
        let scene = self.scene();
        recommender.reset(&scene.world, robot_seed(scene, recommender.family(), robot))
    }

    /// [`reset_expert_of`](Self::reset_expert_of) for a single robot.
    pub fn reset_expert(&self, recommender: &mut dyn ViewpointRecommender) -> anyhow::Result<()> {
        self.reset_expert_of(0, recommender)
    }

    /// The `episodes.csv` row of this episode as it stands, under the name
    /// `planner`; recommender runtimes are not measured here (0).
    pub fn record(&self, planner: &str) -> EpisodeRecord {
        let control = self.controllers.iter().map(|c| c.stats()).sum();
        self.episode().record(planner, &[], control)
    }
}

/// Prepares robot i's controller for an episode from the scene's start i.
fn reset_controllers(controllers: &mut [MpcController], scene: &Scene) {
    for (controller, start) in controllers.iter_mut().zip(&scene.starts) {
        controller.reset(&scene.world, start);
    }
}
