//! Frontier-based exploration (Yamauchi, CIRA 1997), the classical
//! baseline of exploration planning, beyond the paper's table: drive along
//! a shortest path to the nearest boundary between explored and unexplored
//! space.
//!
//! Here the map to explore is the belief over targets (the obstacles are
//! known, as for every planner of the paper): a free belief cell is
//! explored when its entropy is at most a threshold; the frontier is the
//! unexplored cells next to explored ones (neighbours whose centres see
//! each other), clustered by adjacency. Exploration runs in passes of
//! falling thresholds (`explored_entropy_bits`): a coarse pass that sweeps
//! the map, then one at the coverage goal's level for what is left. The goal is the cluster
//! nearest by path length, or, with `goal = "information_per_metre"`, the
//! one with the most mutual information per metre of path (utility-based
//! frontier selection). Paths are shortest 8-connected paths on the 0.1 m
//! grid inflated by the robot radius plus the controller's safety margin,
//! one Dijkstra per call from the robot, stopped once the answer is
//! settled. The reference handed to the controller is the farthest point of
//! the path within `lookahead_m` of path length that the robot reaches in a
//! straight line inside the inflated free space, so the controller and
//! everything after it are shared with the other planners.
//!
//! In a team, robots are assigned goals one after another in the team's
//! order, as in coordinated exploration (Burgard, Moors, Stachniss and
//! Schneider, T-RO 2005): a goal cell's utility starts at 1 and loses, for
//! every teammate assigned before it this step, the probability that the
//! teammate's goal sees it (falling linearly from 1 at the goal to 0 at the
//! sensor's range); the robot takes the goal of the highest utility minus
//! `assignment_cost_per_m` × path length. `assignment = "none"` is the
//! uncoordinated ablation: every robot goes for its own nearest frontier
//! (Yamauchi 1998). A robot with no one assigned before it (a single
//! robot, or robot 0) plans as it would alone.
//!
//! The planner draws no random numbers: its answers depend on the map, the
//! belief and the teammates' goals only.

pub mod guide;
pub mod map;
mod search;

use serde::{Deserialize, Serialize};

use super::{PlanningContext, ViewpointRecommender};
use crate::config::{check, load_validated, ConfigError, Invalid, Validate};
use crate::geometry::Vec2;
use crate::robot::RobotState;
use crate::world::World;
use map::{FrontierMap, FrontierSet};
use search::{Search, Visit};

/// Which frontier cluster the robot heads for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GoalRule {
    /// The nearest by path length (Yamauchi 1997).
    Nearest,
    /// The most mutual information of the cluster's cells per metre of
    /// path (utility-based frontier selection).
    InformationPerMetre,
}

/// How a team's robots divide the frontier.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Assignment {
    /// One after another, each discounting the goals near its teammates' (Burgard et al. 2005).
    Coordinated,
    /// Each robot on its own (Yamauchi 1998).
    None,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrontierConfig {
    /// Exploration passes: in each, a free belief cell is explored when its
    /// entropy is at most the pass's value, bits; the next pass starts when
    /// every free cell is explored. The last pass's default, (1 − β) of a
    /// cell's 1-bit prior, ends at the coverage goal: every free cell
    /// explored then means the goal is met.
    pub explored_entropy_bits: Vec<f64>,
    pub goal: GoalRule,
    /// A belief cell with no passable grid cell inside (squeezed between
    /// obstacles) is looked at from passable grid cells closer than this to
    /// its centre; less than the sensor's range, so that a robot stopped
    /// a few centimetres off such a grid cell still sees the cell, m.
    pub view_distance_m: f64,
    /// The reference is at most this far along the path, m.
    pub lookahead_m: f64,
    /// A reference farther than this off the robot's heading is turned to
    /// this bearing, on the side of the path (or the other side, when that
    /// one is blocked), deg. The shared MPC's horizon (1.5 s) is shorter
    /// than a turn on the spot, so a reference behind a robot at rest is a
    /// local minimum where it stays: at a wall, the way back along the
    /// path was exactly that.
    pub max_bearing_deg: f64,
    /// Path lengths below this count as this in information per metre, so
    /// that a cluster at the robot does not win by a division by almost
    /// nothing, m.
    pub distance_floor_m: f64,
    /// How a team divides the frontier.
    pub assignment: Assignment,
    /// Under coordinated assignment with the `nearest` rule, the utility
    /// a metre of path costs (Burgard et al.'s β; a goal's utility is at
    /// most 1), 1/m: 0.1 walks up to 10 m farther to a goal no teammate covers.
    pub assignment_cost_per_m: f64,
}

impl Default for FrontierConfig {
    fn default() -> Self {
        Self {
            explored_entropy_bits: vec![0.9, 0.1],
            goal: GoalRule::Nearest,
            view_distance_m: 3.0,
            lookahead_m: 4.0,
            max_bearing_deg: 90.0,
            distance_floor_m: 1.0,
            assignment: Assignment::Coordinated,
            assignment_cost_per_m: 0.1,
        }
    }
}

impl FrontierConfig {
    /// Reads and validates a configuration file.
    pub fn load(path: &std::path::Path) -> Result<Self, ConfigError> {
        load_validated(path)
    }
}

impl Validate for FrontierConfig {
    fn validate(&self) -> Result<(), Invalid> {
        if self.explored_entropy_bits.is_empty() {
            return Err(Invalid::new(
                "explored_entropy_bits",
                "give at least one pass",
            ));
        }
        for (k, &bits) in self.explored_entropy_bits.iter().enumerate() {
            // A binary cell holds at most 1 bit; 0 would never be reached.
            check::probability_open(&format!("explored_entropy_bits[{k}]"), bits)?;
        }
        check::positive("view_distance_m", self.view_distance_m)?;
        check::positive("lookahead_m", self.lookahead_m)?;
        check::positive_at_most("max_bearing_deg", self.max_bearing_deg, 180.0)?;
        check::positive("distance_floor_m", self.distance_floor_m)?;
        check::positive("assignment_cost_per_m", self.assignment_cost_per_m)
    }
}

/// What the latest call decided, for tests and figures.
#[derive(Debug, Clone)]
pub struct Plan {
    pub frontier: FrontierSet,
    /// The belief-cell clusters the goal was chosen among: the frontier's,
    /// or, while nothing borders explored space, the connected parts of the
    /// unexplored cells.
    pub clusters: Vec<Vec<usize>>,
    /// Index into `clusters` of the goal; `None` when no cluster can be
    /// looked at from a cell the robot can reach.
    pub goal: Option<usize>,
    /// Grid cells from the robot's to the goal's (empty without a goal).
    pub path: Vec<usize>,
    /// Path length to the goal, m.
    pub path_length_m: f64,
    pub reference: Vec2,
}

pub struct FrontierRecommender {
    cfg: FrontierConfig,
    /// The current map's part, built at the episode's first call.
    map: Option<FrontierMap>,
    search: Search,
    /// Per grid cell, the call in which it was marked a goal, and the
    /// cluster it serves then.
    goal_marked: Vec<u32>,
    goal_cluster: Vec<u32>,
    call: u32,
    last: Option<Plan>,
    /// The centre of the latest plan's goal cell, told to the teammates.
    last_goal: Option<Vec2>,
}

impl FrontierRecommender {
    pub fn new(cfg: FrontierConfig) -> Self {
        Self {
            cfg,
            map: None,
            search: Search::default(),
            goal_marked: Vec::new(),
            goal_cluster: Vec::new(),
            call: 0,
            last: None,
            last_goal: None,
        }
    }

    /// The plan of the latest [`recommend`](ViewpointRecommender::recommend).
    pub fn last_plan(&self) -> Option<&Plan> {
        self.last.as_ref()
    }

    /// The map part of the current episode, once the first call built it.
    pub fn map(&self) -> Option<&FrontierMap> {
        self.map.as_ref()
    }

    fn plan(&mut self, ctx: &PlanningContext<'_>) -> Plan {
        let position = ctx.state.position;
        let clearance_m = ctx.config.robot.radius_m + ctx.config.mpc.safety_margin_m;
        let map = self.map.get_or_insert_with(|| {
            FrontierMap::new(ctx.world, clearance_m, &self.cfg.explored_entropy_bits)
        });
        let frontier = map.frontier(ctx.belief);
        let clusters = if frontier.clusters.is_empty() {
            map.components(&frontier.unexplored)
        } else {
            frontier.clusters.clone()
        };
        let gains: Vec<f64> = clusters
            .iter()
            .map(|k| k.iter().map(|&c| ctx.information[c]).sum())
            .collect();
        let mut plan = Plan {
            frontier,
            clusters,
            goal: None,
            path: Vec::new(),
            path_length_m: 0.0,
            reference: position,
        };
        let Some(start) = map.grid().cell_of(position) else {
            return plan;
        };

        // Mark the grid cells each cluster is looked at from; a cell that
        // serves several keeps the one with the most information, which
        // never changes the best information per metre.
        let cells = map.grid().cells();
        if self.goal_marked.len() != cells {
            self.goal_marked = vec![0; cells];
            self.goal_cluster = vec![0; cells];
            self.call = 0;
        }
        self.call = self.call.wrapping_add(1);
        if self.call == 0 {
            self.goal_marked.fill(0);
            self.call = 1;
        }
        let call = self.call;
        // Never farther than the sensor sees.
        let view_m = self.cfg.view_distance_m.min(ctx.config.sensor.range_m);
        for (k, cluster) in plan.clusters.iter().enumerate() {
            for &c in cluster {
                for &g in map.goal_cells(ctx.world, view_m, c) {
                    let g = g as usize;
                    if self.goal_marked[g] != call
                        || gains[k] > gains[self.goal_cluster[g] as usize]
                    {
                        self.goal_marked[g] = call;
                        self.goal_cluster[g] = k as u32;
                    }
                }
            }
        }

        let rule = self.cfg.goal;
        let floor_m = self.cfg.distance_floor_m;
        let cost_per_m = self.cfg.assignment_cost_per_m;
        let best_gain = gains.iter().copied().fold(0.0, f64::max);
        let assigned = assigned_goals(self.cfg.assignment, ctx);
        let range_m = ctx.config.sensor.range_m;
        // Burgard et al.'s utility of a goal cell: 1 less the chance that
        // each assigned teammate's goal already sees it.
        let utility_at = |g: usize| -> f64 {
            let c = map.grid().center(g);
            1.0 - assigned
                .iter()
                .map(|a| (1.0 - (c - *a).norm() / range_m).max(0.0))
                .sum::<f64>()
        };
        let mut reached = vec![false; plan.clusters.len()];
        let mut best: Option<(usize, usize, f64, f64)> = None; // cluster, cell, length, value
        let (marked, owner) = (&self.goal_marked, &self.goal_cluster);
        self.search.run(map, start, |g, length_m| {
            if marked[g] == call {
                let k = owner[g] as usize;
                match rule {
                    GoalRule::Nearest if assigned.is_empty() => {
                        best = Some((k, g, length_m, 0.0));
                        return Visit::Stop;
                    }
                    GoalRule::Nearest => {
                        let bid = utility_at(g) - cost_per_m * length_m;
                        if best.is_none_or(|b| bid > b.3) {
                            best = Some((k, g, length_m, bid));
                        }
                    }
                    GoalRule::InformationPerMetre if !reached[k] => {
                        reached[k] = true;
                        let share = if assigned.is_empty() {
                            1.0
                        } else {
                            utility_at(g).max(0.0)
                        };
                        let utility = share * gains[k] / length_m.max(floor_m);
                        if best.is_none_or(|b| utility > b.3) {
                            best = Some((k, g, length_m, utility));
                        }
                    }
                    GoalRule::InformationPerMetre => {}
                }
            }
            // No goal reached later can be worth more: its utility is at
            // most 1 and its path no shorter.
            let bound = match rule {
                GoalRule::Nearest => 1.0 - cost_per_m * length_m,
                GoalRule::InformationPerMetre => best_gain / length_m.max(floor_m),
            };
            match best {
                Some(b) if bound <= b.3 => Visit::Stop,
                _ => Visit::Continue,
            }
        });
        self.last_goal = None;
        if let Some((k, goal, length_m, _)) = best {
            self.last_goal = Some(map.grid().center(goal));
            plan.goal = Some(k);
            plan.path = self.search.path_to(goal);
            plan.path_length_m = length_m;
            // A straight line is clear when it keeps the clearance, or, for
            // a robot inside it, no less than the robot has now.
            let floor_m = map.clearance_m().min(map.edf_at(position));
            let lookahead_m = self.cfg.lookahead_m;
            let on_path = reference_on_path(map, position, &plan.path, lookahead_m, floor_m);
            let max_bearing = self.cfg.max_bearing_deg.to_radians();
            plan.reference = within_bearing(map, ctx.state, on_path, max_bearing, floor_m);
        }
        plan
    }
}

/// The goals of the teammates assigned before this robot in this step,
/// under coordinated assignment (their references where they told no
/// goal), world frame, m.
fn assigned_goals(assignment: Assignment, ctx: &PlanningContext<'_>) -> Vec<Vec2> {
    if assignment == Assignment::None {
        return Vec::new();
    }
    ctx.teammates
        .iter()
        .filter(|t| t.decided_this_step)
        .filter_map(|t| t.goal.or(t.reference))
        .collect()
}

/// The farthest cell centre of `path` within `lookahead_m` of path length
/// from `position` that the robot reaches in a straight line without
/// coming closer to an obstacle than `floor_m`; the goal's centre when the
/// robot is in the goal's cell.
fn reference_on_path(
    map: &FrontierMap,
    position: Vec2,
    path: &[usize],
    lookahead_m: f64,
    floor_m: f64,
) -> Vec2 {
    let grid = map.grid();
    let centre = |g: usize| grid.center(g);
    let Some(&next) = path.get(1) else {
        return centre(path[0]);
    };
    let mut reference = centre(next);
    let mut length_m = (reference - position).norm();
    for pair in path[1..].windows(2) {
        let p = centre(pair[1]);
        length_m += (p - centre(pair[0])).norm();
        if length_m > lookahead_m || !segment_clear(map, position, p, floor_m) {
            break;
        }
        reference = p;
    }
    reference
}

/// `reference`, or, when it is more than `max_bearing` (rad) off the
/// robot's heading, the first point the robot reaches in a straight line
/// no closer to an obstacle than `floor_m` among: at that bearing on the
/// side of `reference`, then on the other side, then at half the bearing
/// and straight ahead; each as far away as `reference`, or half or a
/// quarter as far. `reference` itself when none is clear.
fn within_bearing(
    map: &FrontierMap,
    state: &RobotState,
    reference: Vec2,
    max_bearing: f64,
    floor_m: f64,
) -> Vec2 {
    let bearing = state.bearing_to(reference);
    if bearing.abs() <= max_bearing {
        return reference;
    }
    let distance_m = (reference - state.position).norm();
    let side = bearing.signum();
    let turns = [1.0, -1.0, 0.5, -0.5, 0.0].map(|t| side * t * max_bearing);
    turns
        .into_iter()
        .flat_map(|turn| {
            let a = state.heading + turn;
            let direction = Vec2::new(a.cos(), a.sin());
            [1.0, 0.5, 0.25].map(|f| state.position + f * distance_m * direction)
        })
        .find(|&p| segment_clear(map, state.position, p, floor_m))
        .unwrap_or(reference)
}

/// Whether every point of the segment from `a` to `b`, sampled at half the
/// grid's cell, has a distance field of at least `floor_m`.
fn segment_clear(map: &FrontierMap, a: Vec2, b: Vec2, floor_m: f64) -> bool {
    let step = map.grid().cell_m / 2.0;
    let n = ((b - a).norm() / step).ceil() as usize;
    (1..=n).all(|k| map.edf_at(a + (b - a) * (k as f64 / n as f64)) >= floor_m)
}

impl ViewpointRecommender for FrontierRecommender {
    fn name(&self) -> &str {
        super::names::FRONTIER
    }

    /// Forgets the previous map; the seed is unused (nothing is drawn).
    fn reset(&mut self, _world: &World, _seed: u64) -> anyhow::Result<()> {
        self.map = None;
        self.last = None;
        self.last_goal = None;
        Ok(())
    }

    fn recommend(&mut self, ctx: &PlanningContext<'_>) -> anyhow::Result<Vec2> {
        let plan = self.plan(ctx);
        let reference = plan.reference;
        self.last = Some(plan);
        Ok(reference)
    }

    fn goal(&self) -> Option<Vec2> {
        self.last_goal
    }
}
