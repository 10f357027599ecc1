//! Dec-MCTS (Best, Cliff, Patten, Mettu and Fitch, IJRR 2019): every robot
//! searches its own motion-primitive sequences, as [`MctsRecommender`]
//! does, and the robots of a team exchange what they intend to do as
//! probability distributions over their best plans.
//!
//! A planning call is `rounds` exchange rounds, the search budget split
//! between them. In a round each robot
//! 1. listens: takes its teammates' latest distributions, each new one
//!    lost with probability `message_loss` (a lost message leaves the last
//!    one heard in place);
//! 2. grows its tree: every iteration samples one plan per heard teammate
//!    from its distribution, and rollouts score the robot's local utility,
//!    the mutual information the team gains with this robot's plan minus
//!    without it (the paper's difference reward). Here "without it" is the
//!    robot seeing nothing; pyDecMCTS's "null state" keeps it at the root
//!    instead, which only shifts every plan's reward by the same amount;
//!    the discounted statistics of D-UCT (γ of the MCTS settings) follow
//!    the teammates' distributions as they change;
//! 3. sends its `distribution_size` best plans (the nodes of the highest μ)
//!    with their probabilities: ∝ μ² (`update = "mu_squared"`, the
//!    pyDecMCTS library the authors used), or one step of the paper's
//!    variational update (`"variational"`),
//!    q ← q − α q [(E_q f − E_q[f | x]) / β + H(q) + ln q], normalised,
//!    with E_q[f | x] estimated on `samples` draws of the teammates' plans
//!    and β cooled from `temperature` by `temperature_cooling` per round.
//!
//! The robot then drives towards its most probable plan. A robot that has
//! heard from no one is MCTS: the same tree, grown by the same random
//! stream, and MCTS's answer (a test checks it against [`MctsRecommender`]).

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::mcts::{mu_squared, Pose};
use super::{MctsConfig, MctsRecommender, PlanMessage, PlanningContext, ViewpointRecommender};
use crate::cells::CellSet;
use crate::config::{check, load_validated, ConfigError, Invalid, Validate};
use crate::geometry::Vec2;
use crate::util::mix_seed;
use crate::world::World;

/// How a robot sets the probabilities of the plans it sends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DistributionUpdate {
    /// p ∝ μ² of the plans' nodes, anew every round (pyDecMCTS).
    MuSquared,
    /// One step of the paper's variational update per round.
    Variational,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DecMctsConfig {
    /// Each robot's search: MCTS's settings (its budget is split between the rounds).
    pub search: MctsConfig,
    /// Exchange rounds per planning call.
    pub rounds: usize,
    pub update: DistributionUpdate,
    /// Probability that a message does not reach a teammate.
    pub message_loss: f64,
    /// Step size α of the variational update.
    pub step_size: f64,
    /// Temperature β of the variational update in the first round, nats.
    pub temperature: f64,
    /// β is multiplied by this every round.
    pub temperature_cooling: f64,
    /// Draws of the teammates' plans per estimate of E_q[f | x].
    pub samples: usize,
}

impl Default for DecMctsConfig {
    fn default() -> Self {
        Self {
            search: MctsConfig::default(),
            rounds: 4,
            update: DistributionUpdate::MuSquared,
            message_loss: 0.0,
            step_size: 0.1,
            temperature: 1.0,
            temperature_cooling: 0.5,
            samples: 10,
        }
    }
}

impl DecMctsConfig {
    /// Reads and validates a configuration file.
    pub fn load(path: &std::path::Path) -> Result<Self, ConfigError> {
        load_validated(path)
    }
}

impl Validate for DecMctsConfig {
    fn validate(&self) -> Result<(), Invalid> {
        self.search.validate().map_err(|e| Invalid {
            key: format!("search.{}", e.key),
            ..e
        })?;
        check::count("rounds", self.rounds, 1, 10_000)?;
        if self.rounds > self.search.iterations {
            return Err(Invalid::new(
                "rounds",
                format!(
                    "{} rounds cannot share {} iterations (search.iterations): at most one round per iteration",
                    self.rounds, self.search.iterations
                ),
            ));
        }
        if !(0.0..1.0).contains(&self.message_loss) {
            return Err(Invalid::new(
                "message_loss",
                format!("must be in [0, 1), got {}", self.message_loss),
            ));
        }
        check::positive_at_most("step_size", self.step_size, 1.0)?;
        check::positive("temperature", self.temperature)?;
        check::positive_at_most("temperature_cooling", self.temperature_cooling, 1.0)?;
        check::count("samples", self.samples, 1, 100_000)
    }
}

/// A teammate's latest message that arrived, with the cells each plan sees.
struct Heard {
    message: Arc<PlanMessage>,
    plans: Vec<(f64, CellSet)>,
}

/// A plan this robot may send: its poses and its probability.
struct Candidate {
    plan: Vec<Pose>,
    q: f64,
}

pub struct DecMctsRecommender {
    cfg: DecMctsConfig,
    mcts: MctsRecommender,
    /// Message losses and the variational update's draws: a stream of its
    /// own, so that the tree's is MCTS's.
    channel: ChaCha8Rng,
    /// Per teammate (by robot index), the latest message heard.
    heard: Vec<Option<Heard>>,
    candidates: Vec<Candidate>,
    /// Rounds taken in this planning call.
    rounds_done: usize,
}

/// Mixed into the seed for the channel's stream.
const CHANNEL_STREAM: u64 = 0x6368_616e; // "chan"

impl DecMctsRecommender {
    pub fn new(cfg: DecMctsConfig) -> Self {
        Self {
            mcts: MctsRecommender::new(cfg.search.clone()),
            cfg,
            channel: ChaCha8Rng::seed_from_u64(0),
            heard: Vec::new(),
            candidates: Vec::new(),
            rounds_done: 0,
        }
    }

    /// Iterations of round `round`: the budget split as evenly as it goes.
    fn iterations_of(&self, round: usize) -> usize {
        let (total, rounds) = (self.cfg.search.iterations, self.cfg.rounds);
        total / rounds + usize::from(round < total % rounds)
    }

    /// Takes the teammates' new messages that arrive, and hands what they
    /// may do to the search.
    fn listen(&mut self, ctx: &PlanningContext<'_>) {
        for t in ctx.teammates {
            let Some(message) = &t.message else { continue };
            if self.heard.len() <= t.robot {
                self.heard.resize_with(t.robot + 1, || None);
            }
            let known = self.heard[t.robot]
                .as_ref()
                .is_some_and(|h| Arc::ptr_eq(&h.message, message));
            if known || self.channel.random_bool(self.cfg.message_loss) {
                continue;
            }
            let plans = message
                .plans
                .iter()
                .map(|(p, positions)| (*p, self.mcts.seen_along(ctx, positions)))
                .collect();
            self.heard[t.robot] = Some(Heard {
                message: Arc::clone(message),
                plans,
            });
        }
        let teammates = self
            .heard
            .iter()
            .flatten()
            .map(|h| h.plans.clone())
            .collect();
        self.mcts.hear(teammates);
    }

    /// The plans to send after round `round`, with their probabilities.
    fn update_candidates(&mut self, ctx: &PlanningContext<'_>, round: usize) {
        let top = self.mcts.top_plans();
        let previous = std::mem::take(&mut self.candidates);
        let q: Vec<f64> = match self.cfg.update {
            DistributionUpdate::MuSquared => {
                mu_squared(top.iter().map(|(m, _)| (*m, ())).collect())
                    .into_iter()
                    .map(|(p, _)| p)
                    .collect()
            }
            DistributionUpdate::Variational => {
                // Plans kept from the round before keep their probability;
                // new ones start from the uniform share.
                let uniform = 1.0 / top.len().max(1) as f64;
                let start: Vec<f64> = top
                    .iter()
                    .map(|(_, plan)| {
                        previous
                            .iter()
                            .find(|c| c.plan == *plan)
                            .map_or(uniform, |c| c.q)
                    })
                    .collect();
                let seen: Vec<CellSet> = top
                    .iter()
                    .map(|(_, plan)| {
                        let positions: Vec<Vec2> = plan.iter().map(|p| p.position).collect();
                        self.mcts.seen_along(ctx, &positions)
                    })
                    .collect();
                let beta = self.cfg.temperature * self.cfg.temperature_cooling.powi(round as i32);
                self.variational_step(ctx, normalised(start), &seen, beta)
            }
        };
        self.candidates = top
            .into_iter()
            .zip(q)
            .map(|((_, plan), q)| Candidate { plan, q })
            .collect();
    }

    /// One step of the variational update of `q` over plans that see
    /// `seen`, at temperature `beta`.
    fn variational_step(
        &mut self,
        ctx: &PlanningContext<'_>,
        q: Vec<f64>,
        seen: &[CellSet],
        beta: f64,
    ) -> Vec<f64> {
        if q.is_empty() {
            return q;
        }
        // E[f | x] on the same draws of the teammates for every x.
        let draws: Vec<CellSet> = (0..self.cfg.samples)
            .map(|_| self.mcts.draw_heard(&mut self.channel).unwrap_or_default())
            .collect();
        let expected: Vec<f64> = seen
            .iter()
            .map(|s| {
                draws
                    .iter()
                    .map(|o| s.sum_over_difference(o, ctx.information))
                    .sum::<f64>()
                    / draws.len() as f64
            })
            .collect();
        let mean: f64 = q.iter().zip(&expected).map(|(p, f)| p * f).sum();
        let entropy: f64 = -q
            .iter()
            .filter(|&&p| p > 0.0)
            .map(|p| p * p.ln())
            .sum::<f64>();
        let alpha = self.cfg.step_size;
        let stepped = q
            .iter()
            .zip(&expected)
            .map(|(&p, &f)| {
                let ln_p = p.max(f64::MIN_POSITIVE).ln();
                (p - alpha * p * ((mean - f) / beta + entropy + ln_p)).max(0.0)
            })
            .collect();
        normalised(stepped)
    }

    /// The message of the latest round.
    fn message(&self) -> PlanMessage {
        PlanMessage {
            plans: self
                .candidates
                .iter()
                .map(|c| (c.q, c.plan.iter().map(|p| p.position).collect()))
                .collect(),
        }
    }
}

/// `q` scaled to sum to 1 (uniform if it sums to nothing).
fn normalised(q: Vec<f64>) -> Vec<f64> {
    let total: f64 = q.iter().sum();
    if total > 0.0 && total.is_finite() {
        q.into_iter().map(|p| p / total).collect()
    } else {
        let n = q.len() as f64;
        q.into_iter().map(|_| 1.0 / n).collect()
    }
}

impl ViewpointRecommender for DecMctsRecommender {
    fn name(&self) -> &str {
        super::names::DEC_MCTS
    }

    /// MCTS's: a robot alone plans exactly as MCTS does.
    fn family(&self) -> &str {
        super::names::MCTS
    }

    fn reset(&mut self, world: &World, seed: u64) -> anyhow::Result<()> {
        self.mcts.reset(world, seed)?;
        self.channel = ChaCha8Rng::seed_from_u64(mix_seed(&[seed, CHANNEL_STREAM]));
        self.heard.clear();
        self.candidates.clear();
        self.rounds_done = 0;
        Ok(())
    }

    fn exchange_rounds(&self) -> usize {
        self.cfg.rounds
    }

    fn exchange(
        &mut self,
        ctx: &PlanningContext<'_>,
        round: usize,
    ) -> anyhow::Result<Option<PlanMessage>> {
        if round == 0 {
            self.mcts.plant(ctx);
        }
        self.listen(ctx);
        self.mcts.grow_by(ctx, self.iterations_of(round));
        self.update_candidates(ctx, round);
        self.rounds_done = round + 1;
        Ok(Some(self.message()))
    }

    /// Towards the most probable plan of the last round (the first of
    /// equal ones); MCTS's answer for a robot that heard from no one.
    /// Called without the exchange (a robot driven alone), it takes its
    /// rounds first, with nobody to hear.
    fn recommend(&mut self, ctx: &PlanningContext<'_>) -> anyhow::Result<Vec2> {
        for round in self.rounds_done..self.cfg.rounds {
            self.exchange(ctx, round)?;
        }
        self.rounds_done = 0;
        if !self.mcts.hears_anyone() {
            return Ok(self.mcts.answer());
        }
        let best = self
            .candidates
            .iter()
            .reduce(|a, b| if b.q > a.q { b } else { a });
        Ok(best.map_or(self.mcts.answer(), |c| self.mcts.answer_of(&c.plan)))
    }
}
