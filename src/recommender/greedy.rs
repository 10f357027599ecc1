//! Greedy next-best-view: sample candidate viewpoints, score each by the
//! mutual information of the cells it would see, take the best.
//!
//! In a team, greedy coordinates sequentially by default: robot i scores
//! its candidates on the information left once the cells that robots
//! 0…i−1 will see from this step's chosen viewpoints are taken out (the
//! classic rule for a monotone submodular objective such as the
//! information of the union of the views, within 1 − 1/e of the best joint
//! choice; Nemhauser, Wolsey and Fisher 1978). `coordination = "none"`
//! lets every robot score on the whole belief (the ablation).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{PlanningContext, ViewpointRecommender};
use crate::config::{check, load_validated, ConfigError, Invalid, Validate};
use crate::geometry::Vec2;
use crate::sensing;
use crate::world::World;

/// Where candidates are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sampling {
    /// Uniform in the action square around the robot (the paper).
    Square,
    /// In a disc around the robot as the original code draws it: radius
    /// uniform in [0, R] and angle uniform, so not area-uniform (denser
    /// near the robot).
    Disc,
}

/// How the robots of a team share the views (a single robot has no one to share with).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Coordination {
    /// Sequential greedy: the cells the robots before it will see are worth nothing.
    Sequential,
    /// Every robot scores on the whole belief.
    None,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GreedyConfig {
    /// Candidates per call (N_nbv).
    pub samples: usize,
    pub sampling: Sampling,
    /// Radius of the disc when `sampling = "disc"`, m.
    pub disc_radius_m: f64,
    /// How a team's robots share the views.
    pub coordination: Coordination,
}

impl Default for GreedyConfig {
    fn default() -> Self {
        Self {
            samples: 30,
            sampling: Sampling::Square,
            disc_radius_m: 6.0,
            coordination: Coordination::Sequential,
        }
    }
}

impl GreedyConfig {
    /// Reads and validates a configuration file.
    pub fn load(path: &std::path::Path) -> Result<Self, ConfigError> {
        load_validated(path)
    }
}

impl Validate for GreedyConfig {
    fn validate(&self) -> Result<(), Invalid> {
        check::count("samples", self.samples, 1, 1_000_000)?;
        check::positive("disc_radius_m", self.disc_radius_m)
    }
}

pub struct GreedyRecommender {
    cfg: GreedyConfig,
    rng: ChaCha8Rng,
}

impl GreedyRecommender {
    pub fn new(cfg: GreedyConfig) -> Self {
        Self {
            cfg,
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }

    /// Draws this call's candidates.
    pub fn candidates(&mut self, ctx: &PlanningContext<'_>) -> Vec<Vec2> {
        let p = ctx.state.position;
        (0..self.cfg.samples)
            .map(|_| match self.cfg.sampling {
                Sampling::Square => {
                    let (lo, hi) = ctx.action_square();
                    Vec2::new(
                        self.rng.random_range(lo.x..=hi.x),
                        self.rng.random_range(lo.y..=hi.y),
                    )
                }
                Sampling::Disc => {
                    let r = self.rng.random_range(0.0..=self.cfg.disc_radius_m);
                    let a = self
                        .rng
                        .random_range(-std::f64::consts::PI..std::f64::consts::PI);
                    p + r * Vec2::new(a.cos(), a.sin())
                }
            })
            .collect()
    }

    /// The candidate's score: `None` when it is too close to an obstacle or
    /// out of the robot's sight, else the MI of the cells visible from it.
    pub fn score(&self, ctx: &PlanningContext<'_>, candidate: Vec2) -> Option<f64> {
        score_on(ctx, ctx.information, candidate)
    }

    /// The mutual information each cell is worth to this robot now: the
    /// context's, with the cells that teammates who decided earlier in this
    /// step will see taken out under sequential coordination.
    fn information_left<'c>(&self, ctx: &PlanningContext<'c>) -> std::borrow::Cow<'c, [f64]> {
        let decided: Vec<Vec2> = ctx
            .teammates
            .iter()
            .filter(|t| t.decided_this_step)
            .filter_map(|t| t.reference)
            .collect();
        if self.cfg.coordination == Coordination::None || decided.is_empty() {
            return std::borrow::Cow::Borrowed(ctx.information);
        }
        let mut left = ctx.information.to_vec();
        for v in decided {
            for cell in sensing::visible_cells(ctx.world, &ctx.config.sensor, v).iter() {
                left[cell] = 0.0;
            }
        }
        std::borrow::Cow::Owned(left)
    }
}

/// The score of `candidate` on the cell values `information`.
fn score_on(ctx: &PlanningContext<'_>, information: &[f64], candidate: Vec2) -> Option<f64> {
    let min_edf = ctx.config.viewpoint_min_edf_m();
    if !ctx
        .world
        .admissible_viewpoint(ctx.state.position, candidate, min_edf)
    {
        return None;
    }
    Some(sensing::visible_cells(ctx.world, &ctx.config.sensor, candidate).sum_over(information))
}

impl ViewpointRecommender for GreedyRecommender {
    fn name(&self) -> &str {
        super::names::GREEDY
    }

    fn reset(&mut self, _world: &World, seed: u64) -> anyhow::Result<()> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        Ok(())
    }

    /// The best-scoring valid candidate (the first on ties); the robot's own
    /// position when no candidate is valid.
    fn recommend(&mut self, ctx: &PlanningContext<'_>) -> anyhow::Result<Vec2> {
        let information = self.information_left(ctx);
        let mut best = (f64::NEG_INFINITY, ctx.state.position);
        for c in self.candidates(ctx) {
            if let Some(s) = score_on(ctx, &information, c) {
                if s > best.0 {
                    best = (s, c);
                }
            }
        }
        Ok(best.1)
    }
}
