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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ExperimentConfig;
    use crate::episode::Episode;
    use crate::geometry::{Aabb, ConvexPolygon, Vec2};
    use crate::recommender::frontier::{FrontierConfig, FrontierRecommender};
    use crate::recommender::ViewpointRecommender;
    use crate::robot::RobotState;
    use crate::world::{Scene, World};

    fn scene(world: World, start: Vec2) -> Scene {
        Scene {
            world,
            starts: vec![RobotState::at_rest(start, 0.0)],
            targets: vec![Vec2::new(1.0, 1.0)],
            obstacle_count: 0,
            map_index: 0,
            label: "test".into(),
        }
    }

    /// Without extras the observer gives the paper's observation; with
    /// them, its paper channels are the same and the path channels mark
    /// exactly the cells of frontier's path, at both scales.
    #[test]
    fn the_path_channels_mark_frontiers_path_and_the_paper_channels_stay() {
        let cfg = ExperimentConfig::default();
        let side = cfg.world.belief_side();
        let extent = Aabb {
            min: Vec2::new(0.0, 0.0),
            max: Vec2::new(60.0, 20.0),
        };
        // A wall across the building with a door at its north end.
        let wall = ConvexPolygon::rectangle(Vec2::new(8.0, 8.0), 0.4, 16.0, 0.0);
        let scene = scene(
            World::build(&cfg.world, extent, vec![wall]),
            Vec2::new(4.0, 4.0),
        );
        let episode = Episode::new(&scene, &cfg, false);
        let ctx = episode.context();
        let grid = ActionGrid {
            points_per_side: 17,
        };
        let mut plain = PolicyObserver::new(MapExtras::default(), Some(grid));
        plain.reset(&scene.world).unwrap();
        let paper = plain.observe(&ctx).unwrap();
        assert_eq!(paper, ctx.policy_observation(Some(&grid)));

        let extras = MapExtras {
            context_factor: Some(4),
            frontier_path: true,
        };
        let mut observer = PolicyObserver::new(extras, Some(grid));
        observer.reset(&scene.world).unwrap();
        let obs = observer.observe(&ctx).unwrap();
        assert_eq!(obs.extra_maps.len(), 4 * side * side);
        assert_eq!(
            PolicyObservation {
                extra_maps: Vec::new(),
                ..obs.clone()
            },
            paper
        );
        // Frontier's own plan in the same situation.
        let mut frontier = FrontierRecommender::new(FrontierConfig::default());
        frontier.reset(&scene.world, 0).unwrap();
        frontier.recommend(&ctx).unwrap();
        let plan = frontier.last_plan().unwrap();
        assert!(plan.path.len() > 1, "frontier has somewhere to go");
        let window = Window::around(&scene.world, ctx.state.position, side);
        let grid_map = frontier.map().unwrap().grid();
        let mut fine = vec![0.0f32; side * side];
        for &g in &plan.path {
            let (r, c) = window.cell_of(&scene.world, grid_map.center(g));
            fine[r as usize * side + c as usize] = 1.0;
        }
        let path_fine = &obs.extra_maps[2 * side * side..3 * side * side];
        assert_eq!(path_fine, &fine[..]);
        let (r, c) = window.cell_of(&scene.world, ctx.state.position);
        assert_eq!(
            path_fine[r as usize * side + c as usize],
            1.0,
            "from the robot"
        );
        // The robot's coarse cell, and no more cells than the fine ones.
        let path_coarse = &obs.extra_maps[3 * side * side..];
        let offset = crate::observation::context::coarse_offset(side, 4);
        let (cr, cc) = ((r - offset) / 4, (c - offset) / 4);
        assert_eq!(path_coarse[cr as usize * side + cc as usize], 1.0);
        let marked = |m: &[f32]| m.iter().filter(|&&v| v == 1.0).count();
        assert!(marked(path_coarse) >= 1 && marked(path_coarse) <= marked(path_fine));
    }
}
