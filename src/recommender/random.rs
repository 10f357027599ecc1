//! The simplest honest baseline: a uniform reference in the action square.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{PlanningContext, ViewpointRecommender};
use crate::geometry::Vec2;
use crate::world::World;

pub struct RandomRecommender {
    rng: ChaCha8Rng,
}

impl Default for RandomRecommender {
    fn default() -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }
}

impl ViewpointRecommender for RandomRecommender {
    fn name(&self) -> &str {
        super::names::RANDOM
    }

    fn reset(&mut self, _world: &World, seed: u64) -> anyhow::Result<()> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        Ok(())
    }

    fn recommend(&mut self, ctx: &PlanningContext<'_>) -> anyhow::Result<Vec2> {
        let (lo, hi) = ctx.action_square();
        Ok(Vec2::new(
            self.rng.random_range(lo.x..=hi.x),
            self.rng.random_range(lo.y..=hi.y),
        ))
    }
}
