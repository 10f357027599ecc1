//! Viewpoint recommenders: every policy step they propose where the robot
//! should go next; the shared controller takes it from there.

pub mod dec_mcts;
pub mod frontier;
pub mod greedy;
pub mod mcts;
mod observer;
mod random;

pub use dec_mcts::{DecMctsConfig, DecMctsRecommender};
pub use frontier::{FrontierConfig, FrontierRecommender};
pub use greedy::{GreedyConfig, GreedyRecommender};
pub use mcts::{MctsConfig, MctsRecommender};
pub use observer::PolicyObserver;
pub use random::RandomRecommender;

/// Names of the recommenders the harness ships: on the command line, in
/// reports, and hashed into every per-episode seed (a rename changes every
/// seed), so each is written here only.
pub mod names {
    pub const MCTS: &str = "mcts";
    pub const GREEDY: &str = "greedy";
    pub const LEARNED: &str = "learned";
    /// The paper's learned policy, its Gaussian head (`learned` is our grid-head variant).
    pub const LEARNED_PAPER: &str = "learned_paper";
    pub const RANDOM: &str = "random";
    /// Frontier-based exploration (Yamauchi 1997): beyond the paper's table.
    pub const FRONTIER: &str = "frontier";
    /// Dec-MCTS with plan exchange between the robots of a team (Best et al. 2019).
    pub const DEC_MCTS: &str = "dec_mcts";
}

use std::sync::Arc;

use crate::belief::BeliefMap;
use crate::config::ExperimentConfig;
use crate::geometry::Vec2;
use crate::observation::{ActionGrid, LocalGrid, PolicyObservation};
use crate::robot::RobotState;
use crate::world::World;

/// What a recommender may read when it plans. Everything here is what the
/// robot knows: the global obstacle map (as in the paper), its own state,
/// the belief (the team's, shared) and what its teammates have told it.
/// The targets are not here.
#[derive(Debug, Clone, Copy)]
pub struct PlanningContext<'a> {
    /// Obstacles, walls, the distance field and the free belief cells.
    pub world: &'a World,
    /// Every setting of the experiment (sensor model, robot bounds, action square, …).
    pub config: &'a ExperimentConfig,
    /// The robot now.
    pub state: &'a RobotState,
    /// The belief after the latest measurement.
    pub belief: &'a BeliefMap,
    /// Mutual information of measuring each belief cell now, nats (from `belief`).
    pub information: &'a [f64],
    /// Egocentric occupancy around the robot.
    pub local_grid: &'a LocalGrid,
    /// Simulated time, s.
    pub time_s: f64,
    /// Index of this policy step within the episode, from 0.
    pub policy_step: usize,
    /// This robot's index in the team (0 for a single robot).
    pub robot: usize,
    /// The other robots of the team, in team order (empty for a single robot).
    pub teammates: &'a [TeammateView],
}

/// What a robot sends its teammates in a round of plan exchange: a
/// probability distribution over its candidate plans (Dec-MCTS's
/// compressed tree).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanMessage {
    /// Each plan's probability (they sum to 1) and its viewpoints: the
    /// position at the end of each of its steps, world frame, m.
    pub plans: Vec<(f64, Vec<Vec2>)>,
}

/// A teammate as a recommender sees it: where it is, what it decided and
/// the latest message it sent.
#[derive(Debug, Clone, PartialEq)]
pub struct TeammateView {
    /// Its index in the team.
    pub robot: usize,
    pub state: RobotState,
    /// The reference it chose at this policy step if it has decided already
    /// (it comes earlier in the team's order), else at the step before;
    /// `None` before its first decision. World frame, m.
    pub reference: Option<Vec2>,
    /// Where it is heading beyond that reference, if its recommender says
    /// ([`ViewpointRecommender::goal`]). World frame, m.
    pub goal: Option<Vec2>,
    /// Whether `reference` and `goal` are this policy step's.
    pub decided_this_step: bool,
    /// The latest plan message it sent (of the latest exchange round, or of
    /// the step before), if any. Whether it arrives is the receiver's to
    /// model (a lossy channel); the same `Arc` is the same message.
    pub message: Option<Arc<PlanMessage>>,
}

impl PlanningContext<'_> {
    /// The learned policy's input in this situation, with the feasibility
    /// of the points of `action_grid` for a policy that picks one of them.
    pub fn policy_observation(&self, action_grid: Option<&ActionGrid>) -> PolicyObservation {
        let mut obs = PolicyObservation::new(
            self.world,
            &self.config.robot,
            self.state,
            self.belief,
            self.local_grid,
        );
        if let Some(grid) = action_grid {
            obs.feasible_actions =
                Some(grid.feasibility(self.world, self.config, self.state.position));
        }
        obs
    }

    /// The square of admissible references around the robot, as (min, max) corners, m.
    pub fn action_square(&self) -> (Vec2, Vec2) {
        let e = self.config.episode.action_half_extent_m;
        let d = Vec2::new(e, e);
        (self.state.position - d, self.state.position + d)
    }
}

/// A planner that recommends the next reference position.
///
/// An episode calls [`reset`](Self::reset) once with the map and a seed
/// that is a pure function of map and planner, then
/// [`recommend`](Self::recommend) once per policy step. Implementations
/// must be deterministic given that seed: rerunning an episode must give
/// the same references.
pub trait ViewpointRecommender: Send {
    /// Short name used on the command line and in reports.
    fn name(&self) -> &str;

    /// The algorithm this recommender runs, whose random stream it draws:
    /// an episode's seed comes from the map and this, never from the
    /// row's name or settings, so that every variant of one algorithm
    /// (`mcts:iterations=25`, Dec-MCTS alone) draws common random numbers
    /// on a map. The default is [`name`](Self::name).
    fn family(&self) -> &str {
        self.name()
    }

    /// Prepares for a new episode on `world`.
    fn reset(&mut self, world: &World, seed: u64) -> anyhow::Result<()>;

    /// The reference position (world frame, m), normally inside the action
    /// square around the robot; the episode clamps it there.
    fn recommend(&mut self, ctx: &PlanningContext<'_>) -> anyhow::Result<Vec2>;

    /// Where the latest [`recommend`](Self::recommend) is heading beyond
    /// its reference (a frontier planner's goal), told to the teammates;
    /// `None` (the default) when the reference is the whole intent.
    fn goal(&self) -> Option<Vec2> {
        None
    }

    /// Rounds of plan exchange with the teammates before each
    /// [`recommend`](Self::recommend): 0 (the default) for a planner that
    /// sends nothing.
    fn exchange_rounds(&self) -> usize {
        0
    }

    /// Round `round` of this policy step's plan exchange: plan further with
    /// what the teammates sent (`ctx.teammates[j].message`, of the round
    /// before) and return the message for them. Every robot of the team
    /// takes each round before any takes the next.
    fn exchange(
        &mut self,
        _ctx: &PlanningContext<'_>,
        _round: usize,
    ) -> anyhow::Result<Option<PlanMessage>> {
        Ok(None)
    }

    /// The weighted references the latest [`recommend`](Self::recommend)
    /// chose among (world frame, m; weights sum to 1), for a learner that
    /// distils the planner's preferences rather than only its answer.
    /// Empty (the default) for a planner that has none.
    fn alternatives(&self) -> Vec<(f64, Vec2)> {
        Vec::new()
    }
}
