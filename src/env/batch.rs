//! A batch of [`ExplorationEnv`]s stepped together on a thread pool, with
//! gymnasium's semantics (automatic reset on the step after an episode
//! ends, per-environment seeds), writing observations into caller-owned
//! buffers: the core of the Python vector environment, and usable from Rust.
//!
//! With a team (`robots` > 1) every environment has one agent per robot:
//! actions, observations and expert advice are per agent, agent `i · R + r`
//! being robot r of environment i; rewards and endings stay per
//! environment (the team's).

use std::sync::{Arc, Mutex};

use anyhow::{bail, ensure, Context};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::{ExplorationEnv, MapCache};
use crate::config::{ExperimentConfig, Scenario};
use crate::episode::{EpisodeRecord, Outcome};
use crate::geometry::Vec2;
use crate::maps::MapSource;
use crate::observation::{
    ActionGrid, MapExtras, MapFrame, MapLayout, PolicyObservation, STATE_FEATURES,
};
use crate::recommender::{PolicyObserver, ViewpointRecommender};
use crate::util::mix_seed;

/// How agents act.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActionForm {
    /// A displacement δ in the ±e action square, m, world frame (the paper's).
    Delta,
    /// The index of a point of this lattice over the action square.
    Grid(ActionGrid),
}

/// What a batch is made of.
#[derive(Debug, Clone)]
pub struct BatchOptions {
    /// Obstacle counts maps are drawn with (uniformly).
    pub obstacle_counts: Vec<usize>,
    /// Seed of the map generator; map k of count n is what `wtln episode
    /// --obstacles n --map k` draws under a scenario with this seed.
    pub map_seed: u64,
    /// Maps per obstacle count to draw from: indices 0..map_count.
    pub map_count: usize,
    pub actions: ActionForm,
    pub layout: MapLayout,
    /// The `planner` column of the records of finished episodes.
    pub planner_name: String,
    /// Whether episodes keep their trace, so that they can be drawn.
    pub record_frames: bool,
    /// Robots per environment (1 to [`crate::config::MAX_ROBOTS`]).
    pub robots: usize,
    /// Where the maps come from: random maps, or draws of the starts and
    /// targets on a map file (`obstacle_counts` is then `[0]`).
    pub source: MapSource,
}

/// Sizes of one environment's observation, in floats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ObservationSizes {
    /// Channels, rows, columns of the belief-resolution maps.
    pub maps: [usize; 3],
    /// Rows, columns of the egocentric obstacle grid.
    pub local: [usize; 2],
    pub state: usize,
    /// Points of the action grid whose feasibility is given (0 for δ actions).
    pub feasible: usize,
}

/// Caller-owned observation buffers of a whole batch: agent `k`'s part
/// (robot k mod R of environment k div R) is the `k`-th chunk of each.
pub struct ObservationBuffers<'a> {
    pub maps: &'a mut [f32],
    pub local: &'a mut [f32],
    pub state: &'a mut [f32],
    /// Empty for δ actions.
    pub feasible: &'a mut [f32],
}

/// Actions for a whole batch, one per agent.
pub enum Actions<'a> {
    /// δ per agent, m, world frame.
    Deltas(&'a [[f64; 2]]),
    /// Grid point per agent.
    Points(&'a [i64]),
}

/// What one batch step gave each environment.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResult {
    pub reward: f64,
    /// Ended by a collision or at the coverage goal.
    pub terminated: bool,
    /// Ended by the timeout.
    pub truncated: bool,
    /// The `episodes.csv` row of the episode that ended with this step.
    pub record: Option<EpisodeRecord>,
    /// This step was the automatic reset after an ended episode: the action
    /// was ignored and the observation is the new episode's first.
    pub reset: bool,
}

/// Builds the recommender called `name` (in `wtln`, the planner registry:
/// [`crate::planners::recommender`]), refusing names it does not know.
pub type ExpertFactory =
    Box<dyn Fn(&str) -> anyhow::Result<Box<dyn ViewpointRecommender>> + Send + Sync>;

/// One built-in planner advising every robot of an environment.
struct Expert {
    name: String,
    /// One per robot.
    recommenders: Vec<Box<dyn ViewpointRecommender>>,
    /// The episode it was last reset for.
    episode: u64,
}

struct Slot {
    env: ExplorationEnv,
    rng: ChaCha8Rng,
    /// Counts episodes, so experts and observers know when to reset.
    episode: u64,
    /// One per robot: builds its observations (the layout's extra channels).
    observers: Vec<Mutex<Observer>>,
    /// The last step ended the episode: the next is a reset step.
    ended: bool,
}

/// A robot's [`PolicyObserver`] and the episode it was last reset for.
struct Observer {
    episode: Option<u64>,
    observer: PolicyObserver,
}

/// `num_envs` environments over one map set, stepped in parallel.
pub struct BatchEnv {
    config: Arc<ExperimentConfig>,
    make_expert: ExpertFactory,
    maps: Arc<MapCache>,
    options: BatchOptions,
    slots: Vec<Slot>,
    /// Each environment's experts, built on first use (beside `slots`:
    /// recommenders may be sent between threads but not shared).
    experts: Vec<Vec<Expert>>,
    pool: rayon::ThreadPool,
}

impl BatchEnv {
    /// Environments at the start of episodes on maps drawn with their
    /// default seeds (`mix_seed([map_seed, i])`); experts are built by `make_expert`.
    pub fn new(
        config: Arc<ExperimentConfig>,
        make_expert: ExpertFactory,
        options: BatchOptions,
        num_envs: usize,
        threads: usize,
    ) -> anyhow::Result<Self> {
        ensure!(num_envs >= 1, "num_envs must be at least 1, got {num_envs}");
        ensure!(threads >= 1, "threads must be at least 1, got {threads}");
        ensure!(
            options.map_count >= 1,
            "map_count must be at least 1, got {}",
            options.map_count
        );
        ensure!(
            !options.obstacle_counts.is_empty(),
            "obstacle_counts must list at least one count"
        );
        if matches!(options.source, MapSource::FloorPlans) {
            bail!("a floor-plan family is not served as an environment; give one of its plans as a map file (docs/floorplans.md)");
        }
        if !options.source.is_random() && options.obstacle_counts != [0] {
            bail!("obstacle_counts: a map file has no random boxes; leave them out");
        }
        if let Some(&n) = options.obstacle_counts.iter().find(|&&n| n > 16) {
            bail!("obstacle_counts: {n} obstacles do not fit a random map (at most 16)");
        }
        crate::config::check_team_size("robots", options.robots)?;
        if let ActionForm::Grid(g) = options.actions {
            ensure!(
                g.points_per_side >= 3 && g.points_per_side % 2 == 1,
                "grid_points_per_side must be odd and at least 3 (the centre point is δ = 0), got {}",
                g.points_per_side
            );
        }
        let extras = options.layout.extras;
        if let Some(k) = extras.context_factor {
            ensure!(k >= 2, "context_cells must be at least 2, got {k}");
        }
        ensure!(
            extras == MapExtras::default() || options.layout.frame == MapFrame::World,
            "context_cells and frontier_path are laid over the world frame's maps: use map_frame = \"world\""
        );
        let grid = match options.actions {
            ActionForm::Delta => None,
            ActionForm::Grid(g) => Some(g),
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .context("cannot start the environment threads")?;
        let scenario = Scenario {
            name: "environment".into(),
            seed: options.map_seed,
            maps_per_count: options.map_count,
            obstacle_counts: options.obstacle_counts.clone(),
            experiment: (*config).clone(),
            floorplan: None,
        };
        let maps = Arc::new(MapCache::new(
            scenario,
            options.source.clone(),
            options.robots,
        ));
        let slots = pool.install(|| {
            (0..num_envs as u64)
                .into_par_iter()
                .map(|i| {
                    let mut rng = ChaCha8Rng::seed_from_u64(mix_seed(&[options.map_seed, i]));
                    let scene = draw_map(&maps, &options, &mut rng)?;
                    Ok(Slot {
                        env: ExplorationEnv::new(
                            Arc::clone(&config),
                            scene,
                            options.record_frames,
                        )?,
                        rng,
                        episode: 0,
                        observers: (0..options.robots)
                            .map(|_| {
                                Mutex::new(Observer {
                                    episode: None,
                                    observer: PolicyObserver::new(options.layout.extras, grid),
                                })
                            })
                            .collect(),
                        ended: false,
                    })
                })
                .collect::<anyhow::Result<Vec<_>>>()
        })?;
        Ok(Self {
            config,
            make_expert,
            maps,
            options,
            experts: (0..num_envs).map(|_| Vec::new()).collect(),
            slots,
            pool,
        })
    }

    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// Agents of the batch: robots of every environment.
    pub fn num_agents(&self) -> usize {
        self.slots.len() * self.options.robots
    }

    pub fn options(&self) -> &BatchOptions {
        &self.options
    }

    pub fn config(&self) -> &ExperimentConfig {
        &self.config
    }

    pub fn sizes(&self) -> ObservationSizes {
        let belief_side = self.config.world.belief_side();
        let side = self.options.layout.side(belief_side);
        let local = self.config.episode.local_grid_cells;
        ObservationSizes {
            maps: [self.options.layout.channels(), side, side],
            local: [local, local],
            state: STATE_FEATURES,
            feasible: match self.options.actions {
                ActionForm::Delta => 0,
                ActionForm::Grid(g) => g.points(),
            },
        }
    }

    /// Starts a new episode in environment `env`: with `seed`, its random
    /// stream starts over from it (else it continues); with `map` = (obstacles,
    /// index), on that map (any index of the seed's maps), else on a drawn one.
    pub fn reset(
        &mut self,
        env: usize,
        seed: Option<u64>,
        map: Option<(usize, usize)>,
    ) -> anyhow::Result<()> {
        ensure!(
            env < self.slots.len(),
            "environment {env} of {}",
            self.slots.len()
        );
        if let Some(s) = seed {
            self.slots[env].rng = ChaCha8Rng::seed_from_u64(s);
        }
        let scene = match map {
            Some((n, k)) => {
                if n > 16 {
                    bail!("obstacles: {n} obstacles do not fit a random map (at most 16)");
                }
                self.maps.get(n, k)?
            }
            None => draw_map(&self.maps, &self.options, &mut self.slots[env].rng)?,
        };
        let slot = &mut self.slots[env];
        slot.env.restart(scene);
        slot.episode += 1;
        slot.ended = false;
        Ok(())
    }

    /// The environments, for reading their episodes.
    pub fn envs(&self) -> impl Iterator<Item = &ExplorationEnv> {
        self.slots.iter().map(|s| &s.env)
    }

    /// Writes every agent's observation into `out`.
    pub fn write_observations(&mut self, out: ObservationBuffers<'_>) -> anyhow::Result<()> {
        let sizes = self.sizes();
        let n = self.num_agents();
        let robots = self.options.robots;
        let maps_len = sizes.maps.iter().product::<usize>();
        let local_len = sizes.local.iter().product::<usize>();
        for (name, len, want) in [
            ("maps", out.maps.len(), maps_len),
            ("local", out.local.len(), local_len),
            ("state", out.state.len(), sizes.state),
            ("feasible", out.feasible.len(), sizes.feasible),
        ] {
            ensure!(
                len == n * want,
                "observation buffer `{name}` holds {len} floats; {n} agents need {}",
                n * want
            );
        }
        let layout = self.options.layout;
        let belief_side = self.config.world.belief_side();
        let feasible: Vec<&mut [f32]> = if sizes.feasible > 0 {
            out.feasible.chunks_mut(sizes.feasible).collect()
        } else {
            (0..n).map(|_| <&mut [f32]>::default()).collect()
        };
        let slots = &self.slots;
        self.pool.install(|| {
            (0..n)
                .into_par_iter()
                .map(|k| (&slots[k / robots], k % robots))
                .zip(out.maps.par_chunks_mut(maps_len))
                .zip(out.local.par_chunks_mut(local_len))
                .zip(out.state.par_chunks_mut(sizes.state))
                .zip(feasible)
                .try_for_each(|(((((slot, robot), maps), local), state), feasible)| {
                    // One agent's observer is only ever locked by its own task.
                    let mut o = slot.observers[robot]
                        .lock()
                        .unwrap_or_else(|e| e.into_inner());
                    if o.episode != Some(slot.episode) {
                        o.observer.reset(&slot.env.scene().world)?;
                        o.episode = Some(slot.episode);
                    }
                    let obs: PolicyObservation = slot.env.observe_with(robot, &mut o.observer)?;
                    layout.write(&obs, belief_side, maps);
                    local.copy_from_slice(&obs.local_grid);
                    state.copy_from_slice(&obs.state);
                    if let Some(f) = &obs.feasible_actions {
                        feasible.copy_from_slice(f);
                    }
                    anyhow::Ok(())
                })
        })
    }

    /// The displacement of each agent's action, m, world frame.
    fn deltas(&self, actions: Actions<'_>) -> anyhow::Result<Vec<Vec2>> {
        let n = self.num_agents();
        let e = self.config.episode.action_half_extent_m;
        match (actions, self.options.actions) {
            (Actions::Deltas(d), ActionForm::Delta) => {
                ensure!(d.len() == n, "{} actions for {n} agents", d.len());
                d.iter()
                    .map(|&[x, y]| {
                        ensure!(
                            x.is_finite() && y.is_finite(),
                            "action δ = ({x}, {y}) is not finite"
                        );
                        Ok(Vec2::new(x, y))
                    })
                    .collect()
            }
            (Actions::Points(p), ActionForm::Grid(g)) => {
                ensure!(p.len() == n, "{} actions for {n} agents", p.len());
                p.iter()
                    .map(|&k| {
                        ensure!(
                            (0..g.points() as i64).contains(&k),
                            "action {k} is not a point of the {0} × {0} grid (0..{1})",
                            g.points_per_side,
                            g.points()
                        );
                        Ok(g.delta(k as usize, e))
                    })
                    .collect()
            }
            (Actions::Deltas(_), ActionForm::Grid(_)) => {
                bail!("this environment takes grid point indices (action = \"grid\"), not δ")
            }
            (Actions::Points(_), ActionForm::Delta) => {
                bail!("this environment takes δ in metres (action = \"delta\"), not grid indices")
            }
        }
    }

    /// Steps every environment once: a policy step with its agents'
    /// actions, or, after an ended episode, the reset to a new one (actions
    /// ignored).
    pub fn step(&mut self, actions: Actions<'_>) -> anyhow::Result<Vec<StepResult>> {
        let deltas = self.deltas(actions)?;
        let (maps, options) = (&self.maps, &self.options);
        let planner = options.planner_name.as_str();
        let slots = &mut self.slots;
        self.pool.install(|| {
            slots
                .par_iter_mut()
                .zip(deltas.par_chunks(options.robots))
                .map(|(slot, deltas)| {
                    if slot.ended {
                        // From the slot's own stream, as [`reset`](Self::reset) draws.
                        let scene = draw_map(maps, options, &mut slot.rng)?;
                        slot.env.restart(scene);
                        slot.episode += 1;
                        slot.ended = false;
                        return Ok(StepResult {
                            reward: 0.0,
                            terminated: false,
                            truncated: false,
                            record: None,
                            reset: true,
                        });
                    }
                    let t = slot.env.step_team(deltas);
                    slot.ended = t.ended.is_some();
                    Ok(StepResult {
                        reward: t.reward,
                        terminated: matches!(
                            t.ended,
                            Some(Outcome::Collided | Outcome::Succeeded { .. })
                        ),
                        truncated: t.ended == Some(Outcome::TimedOut),
                        record: t.ended.map(|_| slot.env.record(planner)),
                        reset: false,
                    })
                })
                .collect()
        })
    }

    /// The δ the built-in planner `name` recommends every agent in its
    /// current state, m, world frame (as [`step`](Self::step) takes it). An
    /// expert is built once per robot of each environment and reset at each
    /// new episode with the seed `wtln` gives it on that map; the robots of
    /// an environment are advised in team order, each knowing what the
    /// robots before it were advised. Following it at every step repeats
    /// `wtln episode --planner NAME --robots R`.
    pub fn expert(&mut self, name: &str) -> anyhow::Result<Vec<[f64; 2]>> {
        // Refuse an unknown name before touching any environment.
        let mut probe = Some((self.make_expert)(name)?);
        let robots = self.options.robots;
        for experts in &mut self.experts {
            if !experts.iter().any(|e| e.name == name) {
                let recommenders = (0..robots)
                    .map(|_| match probe.take() {
                        Some(r) => Ok(r),
                        None => (self.make_expert)(name),
                    })
                    .collect::<anyhow::Result<Vec<_>>>()?;
                experts.push(Expert {
                    name: name.to_string(),
                    recommenders,
                    // Never this slot's episode: reset before the first call.
                    episode: u64::MAX,
                });
            }
        }
        let (slots, experts) = (&mut self.slots, &mut self.experts);
        let advice: Vec<Vec<Vec2>> = self.pool.install(|| {
            slots
                .par_iter_mut()
                .zip(experts.par_iter_mut())
                .map(|(slot, experts)| {
                    let expert = experts
                        .iter_mut()
                        .find(|e| e.name == name)
                        .expect("added above");
                    if expert.episode != slot.episode {
                        for (r, recommender) in expert.recommenders.iter_mut().enumerate() {
                            slot.env.reset_expert_of(r, recommender.as_mut())?;
                        }
                        expert.episode = slot.episode;
                    }
                    let mut team: Vec<&mut dyn ViewpointRecommender> = expert
                        .recommenders
                        .iter_mut()
                        .map(|r| r.as_mut() as &mut dyn ViewpointRecommender)
                        .collect();
                    slot.env.recommend_team(&mut team)
                })
                .collect::<anyhow::Result<_>>()
        })?;
        Ok(advice.into_iter().flatten().map(|d| [d.x, d.y]).collect())
    }
}

/// A map with one of the batch's obstacle counts and indices, drawn uniformly from `rng`.
fn draw_map(
    maps: &MapCache,
    options: &BatchOptions,
    rng: &mut ChaCha8Rng,
) -> anyhow::Result<Arc<crate::world::Scene>> {
    let counts = &options.obstacle_counts;
    let n = counts[rng.random_range(0..counts.len())];
    let k = rng.random_range(0..options.map_count);
    maps.get(n, k)
}
