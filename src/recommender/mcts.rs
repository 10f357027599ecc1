//! MCTS viewpoint recommender: a one-robot Rust port of Dec-MCTS (Best et
//! al., IJRR 2019) as used in the paper.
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
        check::at_least("iterations", self.iterations, 1)?;
        check::at_least("rollouts", self.rollouts, 1)?;
        check::at_least("horizon", self.horizon, 1)?;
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
        check::at_least("distribution_size", self.distribution_size, 1)
    }
}

impl MctsConfig {
    fn primitives(&self) -> Vec<(f64, f64)> {
        self.speeds_mps
            .iter()
            .flat_map(|&v| self.yaw_rates_radps.iter().map(move |&w| (v, w)))
            .collect()
    }
}

/// A planar pose, m and rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub position: Vec2,
    pub heading: f64,
}

/// A search-tree node.
#[derive(Debug, Clone)]
pub struct Node {
    pub pose: Pose,
    pub depth: usize,
    pub parent: Option<usize>,
    pub children: Vec<usize>,
    pub expanded: bool,
    /// Cells visible at the end of each primitive from the root to here.
    pub seen: CellSet,
    /// Discounted visit count N.
    pub visits: f64,
    /// Discounted mean rollout reward μ, nats.
    pub mean: f64,
    /// Best rollout below this node: its reward and its poses from the root.
    pub best: Option<(f64, Vec<Pose>)>,
}

impl Node {
    /// A node not yet visited or expanded.
    fn new(pose: Pose, depth: usize, parent: Option<usize>, seen: CellSet) -> Self {
        Self {
            pose,
            depth,
            parent,
            children: Vec::new(),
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
    if visits <= 0.0 {
        return f64::INFINITY;
    }
    mean + 2.0 * exploration * (2.0 * parent_visits.max(1.0).ln() / visits).sqrt()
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
    primitives: Vec<(f64, f64)>,
    rng: ChaCha8Rng,
    cache: VisibilityCache,
    tree: Vec<Node>,
    distribution: Vec<(f64, Vec<Pose>)>,
}

impl MctsRecommender {
    pub fn new(cfg: MctsConfig) -> Self {
        Self {
            primitives: cfg.primitives(),
            cfg,
            rng: ChaCha8Rng::seed_from_u64(0),
            cache: VisibilityCache::default(),
            tree: Vec::new(),
            distribution: Vec::new(),
        }
    }

    /// The tree of the latest call.
    pub fn tree(&self) -> &[Node] {
        &self.tree
    }

    /// Dec-MCTS's action distribution of the latest call: the best plans of
    /// the top nodes by μ with probabilities ∝ μ². This is what robots
    /// exchange in the multi-robot algorithm.
    pub fn distribution(&self) -> &[(f64, Vec<Pose>)] {
        &self.distribution
    }

    /// The end pose of primitive `(v, ω)` from `pose`, or `None` if infeasible.
    fn apply(&self, world: &World, min_edf: f64, pose: Pose, (v, w): (f64, f64)) -> Option<Pose> {
        let steps = (self.cfg.primitive_duration_s / self.cfg.substep_s).round() as usize;
        let dt = self.cfg.substep_s;
        let mut p = pose;
        for _ in 0..steps {
            p.heading += w * dt;
            p.position += v * dt * Vec2::new(p.heading.cos(), p.heading.sin());
            if v != 0.0 && !world.clear_at(p.position, min_edf) {
                return None;
            }
        }
        Some(p)
    }

    /// Rebuilds the tree from the robot's pose: every iteration selects a
    /// node, expands it, rolls out from the new leaf and backs the result up.
    fn grow(&mut self, ctx: &PlanningContext<'_>) {
        self.tree.clear();
        let root = Pose {
            position: ctx.state.position,
            heading: ctx.state.heading,
        };
        self.tree.push(Node::new(root, 0, None, CellSet::EMPTY));
        for _ in 0..self.cfg.iterations {
            let selected = self.select();
            let leaf = self.expand(ctx, selected);
            let (mean_reward, best) = self.simulate(ctx, leaf);
            self.back_up(leaf, mean_reward, best);
        }
    }

    /// Selection: from the root down through expanded nodes by discounted
    /// UCT (ties to the lower index) to a node that is not expanded or has
    /// no feasible child.
    fn select(&self) -> usize {
        let mut at = 0;
        while self.tree[at].expanded && !self.tree[at].children.is_empty() {
            let parent_visits = self.tree[at].visits;
            at = *self.tree[at]
                .children
                .iter()
                .max_by(|&&a, &&b| {
                    let score = |k: usize| {
                        uct(
                            self.tree[k].mean,
                            self.tree[k].visits,
                            parent_visits,
                            self.cfg.exploration,
                        )
                    };
                    score(a).total_cmp(&score(b)).then(b.cmp(&a))
                })
                .expect("non-empty");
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
        let min_edf = ctx.config.viewpoint_min_edf_m();
        self.tree[at].expanded = true;
        for k in 0..self.primitives.len() {
            let Some(pose) = self.apply(ctx.world, min_edf, self.tree[at].pose, self.primitives[k])
            else {
                continue;
            };
            let seen = self.tree[at].seen.union(self.cache.get(
                ctx.world,
                &ctx.config.sensor,
                pose.position,
            ));
            let child = Node::new(pose, self.tree[at].depth + 1, Some(at), seen);
            self.tree.push(child);
            let id = self.tree.len() - 1;
            self.tree[at].children.push(id);
        }
        self.tree[at].children.first().copied().unwrap_or(at)
    }

    /// Simulation: `rollouts` random rollouts from node `from` to the horizon.
    /// Returns their mean reward and the best of them with its poses from
    /// the root.
    fn simulate(
        &mut self,
        ctx: &PlanningContext<'_>,
        from: usize,
    ) -> (f64, Option<(f64, Vec<Pose>)>) {
        let (world, sensor) = (ctx.world, &ctx.config.sensor);
        let min_edf = ctx.config.viewpoint_min_edf_m();
        let leaf = &self.tree[from];
        let mut total = 0.0;
        let mut best: Option<(f64, Vec<Pose>)> = None;
        let path_to_leaf = self.path(from);
        for _ in 0..self.cfg.rollouts {
            let mut pose = leaf.pose;
            let mut seen = leaf.seen;
            let mut path = path_to_leaf.clone();
            for _ in leaf.depth..self.cfg.horizon {
                let k = self.rng.random_range(0..self.primitives.len());
                // An infeasible random primitive means "stay".
                if let Some(next) = self.apply(world, min_edf, pose, self.primitives[k]) {
                    pose = next;
                    seen.union_with(self.cache.get(world, sensor, pose.position));
                }
                path.push(pose);
            }
            let r = seen.sum_over(ctx.information);
            total += r;
            if best.as_ref().is_none_or(|b| r > b.0) {
                best = Some((r, path));
            }
        }
        (total / self.cfg.rollouts as f64, best)
    }

    /// Backup from `leaf` to the root: the discounted mean of every node
    /// on the way takes `mean_reward`, and each keeps the better of its
    /// best rollout and `best`.
    fn back_up(&mut self, leaf: usize, mean_reward: f64, best: Option<(f64, Vec<Pose>)>) {
        let mut node = Some(leaf);
        while let Some(k) = node {
            let n = &mut self.tree[k];
            (n.mean, n.visits) = backup(n.mean, n.visits, mean_reward, self.cfg.discount);
            if let Some(b) = &best {
                if n.best.as_ref().is_none_or(|nb| b.0 > nb.0) {
                    n.best = Some(b.clone());
                }
            }
            node = n.parent;
        }
    }

    /// Poses from the root's first child down to node `k`.
    fn path(&self, mut k: usize) -> Vec<Pose> {
        let mut poses = Vec::with_capacity(self.cfg.horizon);
        while let Some(parent) = self.tree[k].parent {
            poses.push(self.tree[k].pose);
            k = parent;
        }
        poses.reverse();
        poses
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
            .and_then(|(_, path)| path.iter().find(|p| (p.position - here).norm() > 1e-9))
            .map_or(here, |p| p.position)
    }

    fn update_distribution(&mut self) {
        let mut nodes: Vec<&Node> = self
            .tree
            .iter()
            .skip(1)
            .filter(|n| n.visits > 0.0 && n.best.is_some())
            .collect();
        nodes.sort_by(|a, b| b.mean.total_cmp(&a.mean));
        nodes.truncate(self.cfg.distribution_size);
        let total: f64 = nodes.iter().map(|n| n.mean * n.mean).sum();
        self.distribution = nodes
            .iter()
            .map(|n| {
                let p = if total > 0.0 {
                    n.mean * n.mean / total
                } else {
                    1.0 / nodes.len() as f64
                };
                (p, n.best.as_ref().expect("filtered").1.clone())
            })
            .collect();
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
            .iter()
            .copied()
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
#[derive(Default)]
pub struct VisibilityCache {
    sets: Vec<Option<CellSet>>,
}

impl VisibilityCache {
    pub fn reset(&mut self, world: &World) {
        self.sets.clear();
        self.sets.resize(world.grid().lattice.cells(), None);
    }

    pub fn get(&mut self, world: &World, sensor: &SensorConfig, p: Vec2) -> &CellSet {
        static NOTHING: CellSet = CellSet::EMPTY;
        let Some(k) = world.grid().cell_of(p) else {
            return &NOTHING;
        };
        if self.sets.len() != world.grid().lattice.cells() {
            self.reset(world);
        }
        self.sets[k].get_or_insert_with(|| {
            sensing::visible_cells(world, sensor, world.grid().lattice.center(k))
        })
    }
}
