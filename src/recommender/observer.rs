//! A learned policy's observations through an episode: the paper's
//! ([`PlanningContext::policy_observation`]), with the channels beyond
//! them that its network asks for ([`MapExtras`]).

use super::frontier::guide::FrontierGuide;
use super::PlanningContext;
use crate::observation::context::push_coarse_maps;
use crate::observation::{ActionGrid, MapExtras, PolicyObservation, Window};
use crate::world::World;

/// Builds one robot's observations; [`reset`](Self::reset) it at the
/// start of every episode.
pub struct PolicyObserver {
    extras: MapExtras,
    action_grid: Option<ActionGrid>,
    /// Frontier's planner for the path channels, when they are asked for.
    guide: Option<FrontierGuide>,
}

impl PolicyObserver {
    pub fn new(extras: MapExtras, action_grid: Option<ActionGrid>) -> Self {
        Self {
            extras,
            action_grid,
            guide: extras.frontier_path.then(FrontierGuide::default),
        }
    }

    /// Prepares for an episode on `world`.
    pub fn reset(&mut self, world: &World) -> anyhow::Result<()> {
        match &mut self.guide {
            Some(guide) => guide.reset(world),
            None => Ok(()),
        }
    }

    /// The observation in `ctx`.
    pub fn observe(&mut self, ctx: &PlanningContext<'_>) -> anyhow::Result<PolicyObservation> {
        let mut obs = ctx.policy_observation(self.action_grid.as_ref());
        if self.extras == MapExtras::default() {
            return Ok(obs);
        }
        let side = ctx.world.config().belief_side();
        let window = Window::around(ctx.world, ctx.state.position, side);
        let mut extra = Vec::with_capacity(self.extras.channels() * side * side);
        if let Some(factor) = self.extras.context_factor {
            push_coarse_maps(ctx.world, ctx.belief, &window, factor, &mut extra);
        }
        if let Some(guide) = &mut self.guide {
            guide.push_path_maps(ctx, &window, self.extras.context_factor, &mut extra)?;
        }
        obs.extra_maps = extra;
        Ok(obs)
    }
}
