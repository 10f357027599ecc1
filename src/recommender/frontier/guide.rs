//! Frontier's shortest path as channels of a learned policy's maps.
//!
//! A viewpoint policy picks a point within a few metres in line of sight;
//! in a building the unexplored rooms are behind walls and doors, where no
//! such point leads. ARiADNE and its successors give their policies the
//! paths of a graph for this; here the policy sees where frontier's
//! shortest path to its goal runs (the same planner as the `frontier`
//! row, Yamauchi 1997): 1.0 in every cell of the maps, and of their coarse
//! scale, that the path crosses, 0.0 elsewhere. The policy stays free to
//! go elsewhere.

use super::{FrontierConfig, FrontierRecommender};
use crate::observation::context::coarse_offset;
use crate::observation::Window;
use crate::recommender::{PlanningContext, ViewpointRecommender};
use crate::world::World;

/// The path channels of one robot's observations through an episode (the
/// frontier planner keeps what is fixed per map).
pub struct FrontierGuide {
    frontier: FrontierRecommender,
}

impl Default for FrontierGuide {
    fn default() -> Self {
        Self {
            frontier: FrontierRecommender::new(FrontierConfig::default()),
        }
    }
}

impl FrontierGuide {
    /// Prepares for an episode on `world`.
    pub fn reset(&mut self, world: &World) -> anyhow::Result<()> {
        // Frontier draws nothing: the seed is unused.
        self.frontier.reset(world, 0)
    }

    /// Appends the path channel at the maps' scale and, with a coarse
    /// scale of `factor` cells, at that one (`window.side`² values each).
    pub fn push_path_maps(
        &mut self,
        ctx: &PlanningContext<'_>,
        window: &Window,
        factor: Option<usize>,
        out: &mut Vec<f32>,
    ) -> anyhow::Result<()> {
        self.frontier.recommend(ctx)?;
        let side = window.side;
        let scales = 1 + usize::from(factor.is_some());
        let start = out.len();
        out.resize(start + scales * side * side, 0.0);
        let (Some(plan), Some(map)) = (self.frontier.last_plan(), self.frontier.map()) else {
            return Ok(());
        };
        let inside =
            |r: isize, c: isize| (0..side as isize).contains(&r) && (0..side as isize).contains(&c);
        for &g in &plan.path {
            let (r, c) = window.cell_of(ctx.world, map.grid().center(g));
            if inside(r, c) {
                out[start + r as usize * side + c as usize] = 1.0;
            }
            if let Some(k) = factor {
                let offset = coarse_offset(side, k);
                let k = k as isize;
                let (r, c) = ((r - offset).div_euclid(k), (c - offset).div_euclid(k));
                if inside(r, c) {
                    out[start + side * side + r as usize * side + c as usize] = 1.0;
                }
            }
        }
        Ok(())
    }
}
