//! MCTS viewpoint recommender: a one-robot Rust port of Dec-MCTS (Best et
//! al., IJRR 2019) as used in the paper. The team part, plan exchange, is
//! `dec_mcts.rs`; what it needs of the tree (growing it a round at a
//! time, rollouts scored for the team) is here.
//!
//! The tree is rebuilt every call. A node is a sequence of motion
//! primitives from the robot's pose; its reward is the mutual information
//! (current belief, no update inside the tree) of the union of the cells
//! visible at the end of each primitive. Growth: discounted-UCT selection,
//! expansion of every feasible child, `rollouts` random rollouts to the
//! horizon from the new leaf, discounted backup that carries the best
//! rollout upwards. The answer is the pose after the first primitive of the
//! best plan found (the first one that moves: see `recommend`).
//!
//! Visible-cell sets are cached per 0.1 m grid cell of the current map as
//! bitsets, so after warm-up a rollout step costs a few word operations.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{PlanningContext, ViewpointRecommender};
use crate::cells::CellSet;
use crate::config::{check, load_validated, ConfigError, Invalid, SensorConfig, Validate};
use crate::geometry::Vec2;
use crate::sensing;
use crate::world::World;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MctsConfig {
    /// Tree growth iterations per call (N_tree; the original code had 50).
    pub iterations: usize,
    /// Random rollouts per new leaf (N_sim).
    pub rollouts: usize,
    /// Primitives per plan (H).
    pub horizon: usize,
    /// Forward speeds of the primitives, m/s.
    pub speeds_mps: Vec<f64>,
    /// Yaw rates of the primitives, rad/s.
    pub yaw_rates_radps: Vec<f64>,
    /// Duration of one primitive, s.
    pub primitive_duration_s: f64,
    /// Integration step inside a primitive, s.
    pub substep_s: f64,
    /// Discount γ of the backup.
    pub discount: f64,
    /// UCT exploration parameter c_p (the bonus is 2·c_p·√(2 ln n / n_j)).
    pub exploration: f64,
    /// Nodes in Dec-MCTS's action distribution (top by μ, probability ∝ μ²).
    pub distribution_size: usize,
}

impl Default for MctsConfig {
    fn default() -> Self {
        use std::f64::consts::PI;
        Self {
            iterations: 100,
            rollouts: 10,
            horizon: 4,
            speeds_mps: vec![0.0, 1.0, 3.0],
            yaw_rates_radps: vec![-PI / 4.0, -PI / 10.0, 0.0, PI / 10.0, PI / 4.0],
            primitive_duration_s: 1.2,
            substep_s: 0.1,
            discount: 0.99,
            exploration: 1.0,
            distribution_size: 5,
        }
    }
}

impl MctsConfig {
    /// Reads and validates a configuration file.
    pub fn load(path: &std::path::Path) -> Result<Self, ConfigError> {
        load_validated(path)
    }
}

impl Validate for MctsConfig {
    fn validate(&self) -> Result<(), Invalid> {
        check::count("iterations", self.iterations, 1, 1_000_000)?;
        check::count("rollouts", self.rollouts, 1, 100_000)?;
        check::count("horizon", self.horizon, 1, 1_000)?;
        if self.speeds_mps.is_empty() || self.yaw_rates_radps.is_empty() {
            return Err(Invalid::new(
                "speeds_mps",
                "need at least one speed and one yaw rate",
            ));
        }
        if self.speeds_mps.iter().any(|v| !v.is_finite() || *v < 0.0) {
            return Err(Invalid::new("speeds_mps", "speeds must be finite and ≥ 0"));
        }
        check::positive("primitive_duration_s", self.primitive_duration_s)?;
        check::positive("substep_s", self.substep_s)?;
        check::positive_at_most("discount", self.discount, 1.0)?;
        check::non_negative("exploration", self.exploration)?;
        check::count("distribution_size", self.distribution_size, 1, 10_000)
    }
}

/// A motion primitive: forward speed v (m/s) and yaw rate ω (rad/s) held
/// for the primitive's duration.
#[derive(Debug, Clone, Copy)]
struct Primitive {
    speed_mps: f64,
    yaw_rate_radps: f64,
}

impl MctsConfig {
    /// Every (speed, yaw rate), speeds outer: the children's order.
    fn primitives(&self) -> Vec<Primitive> {
        self.speeds_mps
            .iter()
            .flat_map(|&v| {
                self.yaw_rates_radps.iter().map(move |&w| Primitive {
                    speed_mps: v,
                    yaw_rate_radps: w,
                })
            })
            .collect()
    }

    /// Integration sub-steps in one primitive.
    fn substeps(&self) -> usize {
        (self.primitive_duration_s / self.substep_s).round() as usize
    }
}

/// A planar pose, m and rad.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    pub position: Vec2,
    pub heading: f64,
}

/// The best rollout found below a node: its reward (nats) and where its
/// poses are kept (see [`MctsRecommender::plan`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Best {
    pub reward: f64,
    plan: usize,
}

/// A search-tree node.
#[derive(Debug, Clone)]
pub struct Node {
    pub pose: Pose,
    pub depth: usize,
    pub parent: Option<usize>,
    /// The children, which expansion adds side by side in the tree.
    pub children: std::ops::Range<usize>,
    pub expanded: bool,
    /// Cells visible at the end of each primitive from the root to here.
    pub seen: CellSet,
    /// Discounted visit count N.
    pub visits: f64,
    /// Discounted mean rollout reward μ, nats.
    pub mean: f64,
    /// Best rollout below this node.
    pub best: Option<Best>,
}

impl Node {
    /// A node not yet visited or expanded.
    fn new(pose: Pose, depth: usize, parent: Option<usize>, seen: CellSet) -> Self {
        Self {
            pose,
            depth,
            parent,
            children: 0..0,
            expanded: false,
            seen,
            visits: 0.0,
            mean: 0.0,
            best: None,
        }
    }
}

/// The discounted UCT score of a child (∞ when unvisited, so those come first).
pub fn uct(mean: f64, visits: f64, parent_visits: f64, exploration: f64) -> f64 {
    uct_with_log(mean, visits, parent_visits.max(1.0).ln(), exploration)
}

/// [`uct`] with ln(max(1, parent visits)) computed once for all children.
fn uct_with_log(mean: f64, visits: f64, log_parent_visits: f64, exploration: f64) -> f64 {
    if visits <= 0.0 {
        return f64::INFINITY;
    }
    mean + 2.0 * exploration * (2.0 * log_parent_visits / visits).sqrt()
}

/// The discounted backup of one reward into (μ, N):
/// μ ← (γ μ N + r̄)/(N + 1), N ← γ N + 1 (docs/experiment.md).
pub fn backup(mean: f64, visits: f64, reward: f64, discount: f64) -> (f64, f64) {
    (
        (discount * mean * visits + reward) / (visits + 1.0),
        discount * visits + 1.0,
    )
}

pub struct MctsRecommender {
    cfg: MctsConfig,
    motion: Motion,
    rng: ChaCha8Rng,
    cache: VisibilityCache,
    tree: Vec<Node>,
    /// The poses of every node's best rollout, `horizon` per plan, from
    /// the root's first child on; kept between calls for their capacity.
    plans: Vec<Pose>,
    /// Scratch of one call: the primitives' end poses from the leaf rolled
    /// out from, and the rollout poses.
    successors: Successors,
    rollout: Vec<Pose>,
    best_rollout: Vec<Pose>,
    distribution: Vec<(f64, Vec<Pose>)>,
    /// Dec-MCTS: what each heard teammate may do, as (cumulative
    /// probability, cells its plan sees) per plan. Empty for a robot alone.
    teammates: Vec<Vec<(f64, CellSet)>>,
}

impl MctsRecommender {
    pub fn new(cfg: MctsConfig) -> Self {
        Self {
            motion: Motion::new(&cfg),
            cfg,
            rng: ChaCha8Rng::seed_from_u64(0),
            cache: VisibilityCache::default(),
            tree: Vec::new(),
            plans: Vec::new(),
            successors: Successors::default(),
            rollout: Vec::new(),
            best_rollout: Vec::new(),
            distribution: Vec::new(),
            teammates: Vec::new(),
        }
    }

    /// The tree of the latest call.
    pub fn tree(&self) -> &[Node] {
        &self.tree
    }

    /// The poses of a best rollout, from the root's first child to the horizon.
    pub fn plan(&self, best: &Best) -> &[Pose] {
        &self.plans[best.plan..best.plan + self.cfg.horizon]
    }

    /// Dec-MCTS's action distribution of the latest call: the best plans of
    /// the top nodes by μ with probabilities ∝ μ². This is what robots
    /// exchange in the multi-robot algorithm.
    pub fn distribution(&self) -> &[(f64, Vec<Pose>)] {
        &self.distribution
    }

    /// Rebuilds the tree from the robot's pose and grows it by the whole budget.
    fn grow(&mut self, ctx: &PlanningContext<'_>) {
        self.plant(ctx);
        self.grow_by(ctx, self.cfg.iterations);
    }

    /// Starts a new tree at the robot's pose.
    pub(super) fn plant(&mut self, ctx: &PlanningContext<'_>) {
        self.tree.clear();
        self.plans.clear();
        let root = Pose {
            position: ctx.state.position,
            heading: ctx.state.heading,
        };
        self.tree.push(Node::new(root, 0, None, CellSet::EMPTY));
    }

    /// Grows the tree by `iterations`: each samples what the heard
    /// teammates do (none for a robot alone), selects a node, expands it,
    /// rolls out from the new leaf and backs the result up.
    pub(super) fn grow_by(&mut self, ctx: &PlanningContext<'_>, iterations: usize) {
        for _ in 0..iterations {
            let others = draw_plans(&self.teammates, &mut self.rng);
            let selected = self.select();
            let leaf = self.expand(ctx, selected);
            let (mean_reward, best) = self.simulate(ctx, leaf, others.as_ref());
            self.back_up(leaf, mean_reward, best);
        }
    }

    /// Sets what each heard teammate may do: its plans' probabilities and
    /// the cells each plan sees. Rollouts then score what this robot adds
    /// to the team.
    pub(super) fn hear(&mut self, teammates: Vec<Vec<(f64, CellSet)>>) {
        self.teammates = teammates
            .into_iter()
            .filter(|plans| !plans.is_empty())
            .map(|plans| {
                let mut cumulative = 0.0;
                plans
                    .into_iter()
                    .map(|(p, seen)| {
                        cumulative += p;
                        (cumulative, seen)
                    })
                    .collect()
            })
            .collect();
    }

    /// Whether any teammate's plans were heard.
    pub(super) fn hears_anyone(&self) -> bool {
        !self.teammates.is_empty()
    }

    /// One plan per heard teammate drawn with `rng`, by its probability:
    /// the cells they see together (pyDecMCTS's system state); `None` alone.
    pub(super) fn draw_heard(&self, rng: &mut ChaCha8Rng) -> Option<CellSet> {
        draw_plans(&self.teammates, rng)
    }

    /// The cells seen from the ends of a plan's steps (a node's `seen`).
    pub(super) fn seen_along(&mut self, ctx: &PlanningContext<'_>, positions: &[Vec2]) -> CellSet {
        let mut seen = CellSet::EMPTY;
        for &p in positions {
            seen.union_with(self.cache.get(ctx.world, &ctx.config.sensor, p));
        }
        seen
    }

    /// The reference of the tree's best plan (what MCTS answers).
    pub(super) fn answer(&self) -> Vec2 {
        self.answer_below(0)
    }

    /// The reference a plan stands for: its first pose that moves (the
    /// robot's position when none does).
    pub(super) fn answer_of(&self, plan: &[Pose]) -> Vec2 {
        let here = self.tree[0].pose.position;
        plan.iter()
            .find(|p| (p.position - here).norm() > 1e-9)
            .map_or(here, |p| p.position)
    }

    /// Selection: from the root down through expanded nodes by discounted
    /// UCT (ties to the lower index) to a node that is not expanded or has
    /// no feasible child.
    fn select(&self) -> usize {
        let mut at = 0;
        while self.tree[at].expanded && !self.tree[at].children.is_empty() {
            let log_parent_visits = self.tree[at].visits.max(1.0).ln();
            let mut best = (f64::NEG_INFINITY, usize::MAX);
            for k in self.tree[at].children.clone() {
                let n = &self.tree[k];
                let score = uct_with_log(n.mean, n.visits, log_parent_visits, self.cfg.exploration);
                // Strictly greater: the first of equal scores stays.
                if best.1 == usize::MAX || score.total_cmp(&best.0).is_gt() {
                    best = (score, k);
                }
            }
            at = best.1;
        }
        at
    }

    /// Expansion of every feasible child of `at` above the horizon; returns
    /// the node to roll out from: the first new child, or `at` itself when
    /// it gets none.
    fn expand(&mut self, ctx: &PlanningContext<'_>, at: usize) -> usize {
        if self.tree[at].expanded || self.tree[at].depth >= self.cfg.horizon {
            return at;
        }
        self.tree[at].expanded = true;
        let min_edf = ctx.config.viewpoint_min_edf_m();
        let first = self.tree.len();
        for k in 0..self.motion.primitives.len() {
            let Some(end) = self.motion.apply(ctx.world, min_edf, self.tree[at].pose, k) else {
                continue;
            };
            let seen = self.tree[at].seen.clone().union(self.cache.get(
                ctx.world,
                &ctx.config.sensor,
                end.position,
            ));
            self.tree
                .push(Node::new(end, self.tree[at].depth + 1, Some(at), seen));
        }
        self.tree[at].children = first..self.tree.len();
        if self.tree[at].children.is_empty() {
            at
        } else {
            first
        }
    }

    /// Simulation: `rollouts` random rollouts from node `from` to the horizon.
    /// Returns their mean reward and the best of them (its poses from the
    /// root appended to the plans). A rollout's reward is the mutual
    /// information of the cells it sees; with teammates' cells `others`,
    /// of those it sees beyond them (Dec-MCTS's local utility: the team's
    /// information with this plan minus without it).
    fn simulate(
        &mut self,
        ctx: &PlanningContext<'_>,
        from: usize,
        others: Option<&CellSet>,
    ) -> (f64, Option<Best>) {
        let (world, sensor) = (ctx.world, &ctx.config.sensor);
        let min_edf = ctx.config.viewpoint_min_edf_m();
        let (leaf_pose, leaf_seen, leaf_depth) = {
            let leaf = &self.tree[from];
            (leaf.pose, leaf.seen.clone(), leaf.depth)
        };
        let mut rollout = std::mem::take(&mut self.rollout);
        let mut best_rollout = std::mem::take(&mut self.best_rollout);
        self.path_into(from, &mut rollout);
        // Every rollout's first primitive starts from the leaf: computed once each.
        let mut first_steps = std::mem::take(&mut self.successors);
        first_steps.start(leaf_pose, self.motion.primitives.len());
        let mut total = 0.0;
        let mut best_reward: Option<f64> = None;
        for _ in 0..self.cfg.rollouts {
            let mut pose = leaf_pose;
            let mut seen = leaf_seen.clone();
            rollout.truncate(leaf_depth);
            for step in leaf_depth..self.cfg.horizon {
                let k = self.rng.random_range(0..self.motion.primitives.len());
                let next = if step == leaf_depth {
                    first_steps.end(k, &mut self.motion, world, min_edf)
                } else {
                    self.motion.apply(world, min_edf, pose, k)
                };
                // An infeasible random primitive means "stay".
                if let Some(next) = next {
                    pose = next;
                    seen.union_with(self.cache.get(world, sensor, pose.position));
                }
                rollout.push(pose);
            }
            let r = match others {
                None => seen.sum_over(ctx.information),
                Some(o) => seen.sum_over_difference(o, ctx.information),
            };
            total += r;
            if best_reward.is_none_or(|b| r > b) {
                best_reward = Some(r);
                best_rollout.clone_from(&rollout);
            }
        }
        let best = best_reward.map(|reward| {
            let plan = self.plans.len();
            self.plans.extend_from_slice(&best_rollout);
            Best { reward, plan }
        });
        self.successors = first_steps;
        self.rollout = rollout;
        self.best_rollout = best_rollout;
        (total / self.cfg.rollouts as f64, best)
    }

    /// Backup from `leaf` to the root: the discounted mean of every node
    /// on the way takes `mean_reward`, and each keeps the better of its
    /// best rollout and `best`.
    fn back_up(&mut self, leaf: usize, mean_reward: f64, best: Option<Best>) {
        let mut node = Some(leaf);
        while let Some(k) = node {
            let n = &mut self.tree[k];
            (n.mean, n.visits) = backup(n.mean, n.visits, mean_reward, self.cfg.discount);
            if let Some(b) = best {
                if n.best.is_none_or(|nb| b.reward > nb.reward) {
                    n.best = Some(b);
                }
            }
            node = n.parent;
        }
    }

    /// Poses from the root's first child down to node `k`, into `poses`.
    fn path_into(&self, mut k: usize, poses: &mut Vec<Pose>) {
        poses.clear();
        while let Some(parent) = self.tree[k].parent {
            poses.push(self.tree[k].pose);
            k = parent;
        }
        poses.reverse();
    }

    /// The reference node `k` stands for: the first pose of its best plan
    /// that moves. The MPC tracks positions only, so a turn on the spot
    /// would hand it the robot's own position again; that position is the
    /// answer only when no plan moves.
    fn answer_below(&self, k: usize) -> Vec2 {
        let here = self.tree[0].pose.position;
        self.tree[k]
            .best
            .as_ref()
            .map_or(here, |b| self.answer_of(self.plan(b)))
    }

    /// The `distribution_size` visited nodes of the highest μ, best first,
    /// each as (μ, its best plan): Dec-MCTS's candidate plans.
    pub(super) fn top_plans(&self) -> Vec<(f64, Vec<Pose>)> {
        let mut nodes: Vec<&Node> = self
            .tree
            .iter()
            .skip(1)
            .filter(|n| n.visits > 0.0 && n.best.is_some())
            .collect();
        nodes.sort_by(|a, b| b.mean.total_cmp(&a.mean));
        nodes.truncate(self.cfg.distribution_size);
        nodes
            .iter()
            .map(|n| {
                (
                    n.mean,
                    self.plan(n.best.as_ref().expect("filtered")).to_vec(),
                )
            })
            .collect()
    }

    fn update_distribution(&mut self) {
        self.distribution = mu_squared(self.top_plans());
    }
}

/// One plan of each teammate's (cumulative probability, cells seen) list,
/// drawn with `rng`: the cells they see together; `None` without teammates.
fn draw_plans(teammates: &[Vec<(f64, CellSet)>], rng: &mut ChaCha8Rng) -> Option<CellSet> {
    if teammates.is_empty() {
        return None;
    }
    let mut seen = CellSet::EMPTY;
    for plans in teammates {
        let total = plans.last().map_or(0.0, |p| p.0);
        let u = rng.random_range(0.0..1.0) * total;
        let k = plans.partition_point(|p| p.0 <= u).min(plans.len() - 1);
        seen.union_with(&plans[k].1);
    }
    Some(seen)
}

/// Probabilities ∝ μ² of plans given as (μ, plan) (uniform when every μ
/// is 0): the distribution of the pyDecMCTS library.
pub(super) fn mu_squared<P>(plans: Vec<(f64, P)>) -> Vec<(f64, P)> {
    let total: f64 = plans.iter().map(|(mean, _)| mean * mean).sum();
    let uniform = 1.0 / plans.len() as f64;
    plans
        .into_iter()
        .map(|(mean, plan)| {
            let p = if total > 0.0 {
                mean * mean / total
            } else {
                uniform
            };
            (p, plan)
        })
        .collect()
}

/// The motion primitives and how a pose moves along them.
struct Motion {
    primitives: Vec<Primitive>,
    substeps: usize,
    substep_s: f64,
    directions: DirectionCache,
}

impl Motion {
    fn new(cfg: &MctsConfig) -> Self {
        Self {
            primitives: cfg.primitives(),
            substeps: cfg.substeps(),
            substep_s: cfg.substep_s,
            directions: DirectionCache::new(),
        }
    }

    /// The end pose of primitive `k` from `pose`, or `None` if infeasible:
    /// every sub-step turns by ω·dt and then moves by v·dt along the new
    /// heading, and must stay clear of obstacles unless v = 0.
    fn apply(&mut self, world: &World, min_edf: f64, pose: Pose, k: usize) -> Option<Pose> {
        let p = self.primitives[k];
        let dt = self.substep_s;
        let mut end = pose;
        if p.speed_mps == 0.0 {
            // Turning on the spot: the position never changes.
            for _ in 0..self.substeps {
                end.heading += p.yaw_rate_radps * dt;
            }
            return Some(end);
        }
        for _ in 0..self.substeps {
            end.heading += p.yaw_rate_radps * dt;
            end.position += p.speed_mps * dt * self.directions.of(end.heading);
            if !world.clear_at(end.position, min_edf) {
                return None;
            }
        }
        Some(end)
    }
}

/// (cos θ, sin θ) of headings θ, remembered by θ's exact bits, so that a
/// hit returns exactly what computing them would. The tree's headings
/// recur: primitives of one yaw rate turn through the same headings
/// whatever their speed, and so do the children of those ends.
struct DirectionCache {
    /// Direct-mapped: slot by a hash of the bits, (bits, direction).
    slots: Vec<(u64, Vec2)>,
}

impl DirectionCache {
    const SLOTS_LOG2: u32 = 12;

    fn new() -> Self {
        // The empty slot holds a NaN with its own (NaN) direction, which is
        // also what computing it gives.
        let nan = f64::from_bits(u64::MAX);
        Self {
            slots: vec![(u64::MAX, Vec2::new(nan.cos(), nan.sin())); 1 << Self::SLOTS_LOG2],
        }
    }

    fn of(&mut self, heading: f64) -> Vec2 {
        let bits = heading.to_bits();
        // Fibonacci hashing: the top bits of the product mix every input bit.
        let slot = (bits.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> (64 - Self::SLOTS_LOG2)) as usize;
        let entry = &mut self.slots[slot];
        if entry.0 != bits {
            *entry = (bits, Vec2::new(heading.cos(), heading.sin()));
        }
        entry.1
    }
}

/// The end poses of the primitives from one pose, each computed on first use.
#[derive(Default)]
struct Successors {
    from: Pose,
    /// Per primitive: its end pose (`None` if infeasible), once computed.
    ends: Vec<Option<Option<Pose>>>,
}

impl Successors {
    /// Forgets what it had and starts over from `from`.
    fn start(&mut self, from: Pose, primitives: usize) {
        self.from = from;
        self.ends.clear();
        self.ends.resize(primitives, None);
    }

    /// The end pose of primitive `k` from the start pose, or `None` if infeasible.
    fn end(&mut self, k: usize, motion: &mut Motion, world: &World, min_edf: f64) -> Option<Pose> {
        *self.ends[k].get_or_insert_with(|| motion.apply(world, min_edf, self.from, k))
    }
}

impl ViewpointRecommender for MctsRecommender {
    fn name(&self) -> &str {
        super::names::MCTS
    }

    fn reset(&mut self, world: &World, seed: u64) -> anyhow::Result<()> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.cache.reset(world);
        Ok(())
    }

    fn recommend(&mut self, ctx: &PlanningContext<'_>) -> anyhow::Result<Vec2> {
        self.grow(ctx);
        self.update_distribution();
        Ok(self.answer_below(0))
    }

    /// The root's children, each as the reference it would answer with
    /// (the first moving pose of its best plan), weighted by its share of
    /// the root's discounted visits: where the search spent its effort.
    fn alternatives(&self) -> Vec<(f64, Vec2)> {
        let Some(root) = self.tree.first() else {
            return Vec::new();
        };
        let visited: Vec<usize> = root
            .children
            .clone()
            .filter(|&k| self.tree[k].visits > 0.0)
            .collect();
        let total: f64 = visited.iter().map(|&k| self.tree[k].visits).sum();
        visited
            .into_iter()
            .map(|k| (self.tree[k].visits / total, self.answer_below(k)))
            .collect()
    }
}

/// Visible-cell sets per 0.1 m obstacle-grid cell of one map, computed on
/// first use from the cell centre (so poses are quantised to the grid).
/// The grid holds an index into the sets computed so far, not a set, so
/// that a building's 1.3 million grid cells cost 5 MB before any is used.
#[derive(Default)]
pub struct VisibilityCache {
    /// Per grid cell, 1 + the index of its set in `sets`, or 0.
    slots: Vec<u32>,
    sets: Vec<CellSet>,
}

impl VisibilityCache {
    pub fn reset(&mut self, world: &World) {
        self.slots.clear();
        self.slots.resize(world.grid().lattice.cells(), 0);
        self.sets.clear();
    }

    pub fn get(&mut self, world: &World, sensor: &SensorConfig, p: Vec2) -> &CellSet {
        static NOTHING: CellSet = CellSet::EMPTY;
        let Some(k) = world.grid().cell_of(p) else {
            return &NOTHING;
        };
        if self.slots.len() != world.grid().lattice.cells() {
            self.reset(world);
        }
        if self.slots[k] == 0 {
            let centre = world.grid().lattice.center(k);
            self.sets
                .push(sensing::visible_cells(world, sensor, centre));
            self.slots[k] = self.sets.len() as u32;
        }
        &self.sets[self.slots[k] as usize - 1]
    }
}
