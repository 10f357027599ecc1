//! What the learned policy sees: the entropy map, the robot-cell map, the
//! global obstacle map, the egocentric obstacle grid and the robot state.

pub mod context;

use std::sync::Arc;

use crate::belief::BeliefMap;
use crate::config::{EpisodeConfig, ExperimentConfig, RobotConfig};
use crate::geometry::Vec2;
use crate::robot::RobotState;
use crate::world::World;

/// Occupancy around the robot in its own frame: `side` × `side` cells of
/// `cell_m`, row `a` at local x (forward) and column `b` at local y (left),
/// both from −side·cell/2 to +side·cell/2. Cells outside the world count as
/// occupied. Values are 1.0 (occupied) or 0.0, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalGrid {
    pub side: usize,
    pub cell_m: f64,
    pub occupied: Vec<f32>,
}

impl LocalGrid {
    pub fn around(world: &World, state: &RobotState, episode: &EpisodeConfig) -> Self {
        let side = episode.local_grid_cells;
        let cell = episode.local_grid_cell_m;
        let half = side as f64 * cell / 2.0;
        let (s, c) = state.heading.sin_cos();
        let mut occupied = Vec::with_capacity(side * side);
        for a in 0..side {
            let lx = (a as f64 + 0.5) * cell - half;
            for b in 0..side {
                let ly = (b as f64 + 0.5) * cell - half;
                let p = state.position + Vec2::new(c * lx - s * ly, s * lx + c * ly);
                occupied.push(if world.grid().is_occupied(p) {
                    1.0
                } else {
                    0.0
                });
            }
        }
        Self {
            side,
            cell_m: cell,
            occupied,
        }
    }
}

/// A lattice of displacements over the action square, for a policy that
/// picks one of them: `points_per_side`² points δ from −e to +e per axis (e
/// the action half extent), row-major with row = δy and column = δx, as the
/// belief maps. `points_per_side` is odd, so the centre point is δ = 0.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionGrid {
    /// Points per axis (odd); `cells_per_side` in files written before the name said what it counts.
    #[serde(alias = "cells_per_side")]
    pub points_per_side: usize,
}

impl ActionGrid {
    /// Number of points, `points_per_side`².
    pub fn points(&self) -> usize {
        self.points_per_side * self.points_per_side
    }

    /// Spacing of the points for an action square of half side `half_extent_m`, m.
    pub fn spacing_m(&self, half_extent_m: f64) -> f64 {
        2.0 * half_extent_m / (self.points_per_side - 1) as f64
    }

    /// The displacement of point `index`, m, world frame.
    pub fn delta(&self, index: usize, half_extent_m: f64) -> Vec2 {
        let (row, col) = (index / self.points_per_side, index % self.points_per_side);
        let h = self.spacing_m(half_extent_m);
        Vec2::new(
            col as f64 * h - half_extent_m,
            row as f64 * h - half_extent_m,
        )
    }

    /// 1.0 where robot position + δ is an admissible viewpoint
    /// ([`World::admissible_viewpoint`] with the experiment's clearance),
    /// else 0.0. Staying (the centre point) is always feasible, so a choice exists.
    pub fn feasibility(
        &self,
        world: &World,
        config: &ExperimentConfig,
        position: Vec2,
    ) -> Vec<f32> {
        let min_edf = config.viewpoint_min_edf_m();
        let half_extent_m = config.episode.action_half_extent_m;
        let n = self.points();
        (0..n)
            .map(|i| {
                let stay = i == n / 2;
                let p = position + self.delta(i, half_extent_m);
                if stay || world.admissible_viewpoint(position, p, min_edf) {
                    1.0
                } else {
                    0.0
                }
            })
            .collect()
    }
}

/// The frame of the policy's belief-resolution maps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MapFrame {
    /// The paper's maps: side × side over the world, with the robot's cell
    /// marked in channel 1.
    #[default]
    World,
    /// The same maps shifted so that the robot's cell is the centre of a
    /// (2·side − 1)² grid, which covers the whole world from any cell;
    /// channel 1 marks the cells inside the world instead of the robot's.
    /// Convolutions are translation-equivariant, so "unexplored space to the
    /// left" looks the same wherever the robot is, which the world frame
    /// leaves for the fully connected layers to learn.
    Robot,
}

/// How the belief-resolution maps of a [`PolicyObservation`] are laid out
/// as the policy's `maps` input: C × s × s, row-major (row = y, column = x).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MapLayout {
    pub frame: MapFrame,
    /// Whether the global obstacle map ([`PolicyObservation::blocked`]) is a third channel.
    pub obstacle_channel: bool,
    /// Channels beyond those (world frame only).
    pub extras: MapExtras,
}

/// Channels a network may see beyond the paper's maps, each as many cells
/// as they (world frame), after them in this order: the coarse scale's
/// entropy and obstacle maps, then frontier's path at the maps' scale and
/// at the coarse one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MapExtras {
    /// A coarser scale of `k` × `k` belief cells per cell, as many cells
    /// per side as the maps and centred on them (`context.rs`).
    pub context_factor: Option<usize>,
    /// Frontier's shortest path to its goal, at every scale (`FrontierGuide`).
    pub frontier_path: bool,
}

impl MapExtras {
    /// How many scales the maps have: 1, or 2 with the coarse one.
    pub fn scales(&self) -> usize {
        1 + usize::from(self.context_factor.is_some())
    }

    /// Channels beyond the paper's.
    pub fn channels(&self) -> usize {
        let coarse = 2 * usize::from(self.context_factor.is_some());
        coarse + usize::from(self.frontier_path) * self.scales()
    }
}

impl MapLayout {
    /// 2, or 3 with the obstacle channel, plus the extras.
    pub fn channels(&self) -> usize {
        2 + usize::from(self.obstacle_channel) + self.extras.channels()
    }

    /// Cells per side of the maps for a belief lattice of `belief_side`:
    /// the same in the world frame, 2·side − 1 in the robot frame.
    pub fn side(&self, belief_side: usize) -> usize {
        match self.frame {
            MapFrame::World => belief_side,
            MapFrame::Robot => 2 * belief_side - 1,
        }
    }

    /// Floats of the maps input.
    pub fn len(&self, belief_side: usize) -> usize {
        let side = self.side(belief_side);
        self.channels() * side * side
    }

    /// Writes the maps of `obs` (of a `belief_side`² lattice) into `out`
    /// ([`len`](Self::len) floats). In the robot frame the robot must be on
    /// the lattice (it always is inside the world); off it, the maps show
    /// nothing of the world.
    pub fn write(&self, obs: &PolicyObservation, belief_side: usize, out: &mut [f32]) {
        let cells = belief_side * belief_side;
        match self.frame {
            MapFrame::World => {
                out[..cells].copy_from_slice(&obs.entropy);
                out[cells..2 * cells].copy_from_slice(&obs.position);
                let mut at = 2 * cells;
                if self.obstacle_channel {
                    out[at..at + cells].copy_from_slice(&obs.blocked);
                    at += cells;
                }
                let extra = self.extras.channels() * cells;
                out[at..at + extra].copy_from_slice(&obs.extra_maps);
            }
            MapFrame::Robot => {
                let side = belief_side;
                let m = self.side(side);
                // Map cell (a, b) of the (2·side − 1)² grid shows world cell
                // (row + a − (side − 1), col + b − (side − 1)).
                let shifted = |a: usize, b: usize| -> Option<usize> {
                    let cell = obs.robot_cell?;
                    let (col, row) = (cell % side, cell / side);
                    let r = (row + a).checked_sub(side - 1)?;
                    let c = (col + b).checked_sub(side - 1)?;
                    (r < side && c < side).then_some(r * side + c)
                };
                let mut channel = |k: usize, inside: &dyn Fn(usize) -> f32, outside: f32| {
                    for a in 0..m {
                        for b in 0..m {
                            out[k * m * m + a * m + b] = shifted(a, b).map_or(outside, inside);
                        }
                    }
                };
                channel(0, &|c| obs.entropy[c], 0.0);
                channel(1, &|_| 1.0, 0.0);
                if self.obstacle_channel {
                    // Outside the world is as blocked as a wall.
                    channel(2, &|c| obs.blocked[c], 1.0);
                }
            }
        }
    }
}

/// Entries of the robot-state vector of the policy input.
pub const STATE_FEATURES: usize = 6;

/// The policy input s_t = [H_t, X_t, O_t, x_t], as `f32`, row-major maps
/// with row = belief-lattice row (y) and column = x, as in [`crate::cells`].
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyObservation {
    /// Entropy of each free belief cell, bits; 0 in cells whose centre is in
    /// an obstacle (side × side). Those cells can hold no target and are
    /// never seen, so their prior bit would never fall: left in, it looks
    /// like unexplored space the policy is drawn to forever. The obstacle
    /// map is known to every planner (the MPC's constraints, greedy's EDF,
    /// MCTS's feasibility), so this gives the policy nothing the others lack.
    pub entropy: Vec<f32>,
    /// 1.0 in the belief cell holding the robot centre, 0.0 elsewhere (side × side).
    pub position: Vec<f32>,
    /// Index of that cell (row-major, as in [`crate::cells::Lattice`]).
    pub robot_cell: Option<usize>,
    /// Fraction of each belief cell's area in an obstacle or wall (side ×
    /// side): the global obstacle map at the belief's resolution. With zero
    /// entropy in obstacles, the entropy map alone cannot tell an obstacle
    /// from explored space, and the egocentric grid sees only ±2 m, so
    /// without it the policy cannot tell whether a reference 4 m away lies
    /// in an obstacle. Used when the network has `obstacle_map = true`.
    /// Constant per world, so shared with it rather than copied every step.
    pub blocked: Arc<[f32]>,
    /// The egocentric obstacle grid (local side × local side).
    pub local_grid: Vec<f32>,
    /// [x / (world half size), y / (world half size), cos ψ, sin ψ, v / v_max,
    /// ω / ω_max], x and y from the world's centre (in a building: the
    /// window's, [`PolicyObservation::new`]).
    pub state: [f32; STATE_FEATURES],
    /// For a policy with an [`ActionGrid`]: the feasibility of each of its
    /// points ([`ActionGrid::feasibility`]); `None` for a policy without one.
    pub feasible_actions: Option<Vec<f32>>,
    /// The channels of [`MapExtras`] beyond the paper's, side × side
    /// cells each, in [`MapExtras`]' order; empty for the paper's networks.
    pub extra_maps: Vec<f32>,
}

impl PolicyObservation {
    pub fn new(
        world: &World,
        robot: &RobotConfig,
        state: &RobotState,
        belief: &BeliefMap,
        local_grid: &LocalGrid,
    ) -> Self {
        let side = world.config().belief_side();
        let lattice = world.lattice();
        if (lattice.width, lattice.height) != (side, side) {
            return Self::windowed(world, robot, state, belief, local_grid, side);
        }
        let mut position = vec![0.0; belief.cells()];
        let robot_cell = lattice.cell_of(state.position);
        if let Some(c) = robot_cell {
            position[c] = 1.0;
        }
        Self {
            entropy: belief
                .entropy_map()
                .into_iter()
                .enumerate()
                .map(|(c, e)| {
                    if world.free_cells().contains(c) {
                        e as f32
                    } else {
                        0.0
                    }
                })
                .collect(),
            position,
            robot_cell,
            blocked: Arc::clone(world.blocked_fraction()),
            local_grid: local_grid.occupied.clone(),
            state: state_features(robot, state, world.extent().min, world.extent().max),
            feasible_actions: None,
            extra_maps: Vec::new(),
        }
    }

    /// In a world whose belief map is not the maps' `side` × `side` cells
    /// (a building), the maps are the [`Window`] of that size around the
    /// robot. Cells of the window outside the world are blocked, with no
    /// entropy. The state's position is relative to the window, as it is to
    /// the world in the paper's, so a policy trained there sees what it
    /// knows.
    fn windowed(
        world: &World,
        robot: &RobotConfig,
        state: &RobotState,
        belief: &BeliefMap,
        local_grid: &LocalGrid,
        side: usize,
    ) -> Self {
        let window = Window::around(world, state.position, side);
        let here = world.lattice().cell_of(state.position);
        let cells = side * side;
        let (mut entropy, mut position, mut blocked) =
            (vec![0.0; cells], vec![0.0; cells], vec![1.0; cells]);
        let mut robot_cell = None;
        for r in 0..side {
            for c in 0..side {
                let Some(w) = window.world_cell(world, r as isize, c as isize) else {
                    continue;
                };
                let k = r * side + c;
                if world.free_cells().contains(w) {
                    entropy[k] = crate::belief::entropy_bits(belief.logodds()[w]) as f32;
                }
                blocked[k] = world.blocked_fraction()[w];
                if here == Some(w) {
                    position[k] = 1.0;
                    robot_cell = Some(k);
                }
            }
        }
        let (lo, hi) = window.corners(world);
        Self {
            entropy,
            position,
            robot_cell,
            blocked: blocked.into(),
            local_grid: local_grid.occupied.clone(),
            state: state_features(robot, state, lo, hi),
            feasible_actions: None,
            extra_maps: Vec::new(),
        }
    }
}

/// The belief cells the policy's `side` × `side` maps show: the whole
/// world when its lattice is that size (the paper's), else a window
/// centred on the robot's cell and kept inside the world along an axis
/// where the world is larger, centred on the world where it is smaller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// World lattice column and row of the window's first cell (negative
    /// when the window starts outside the world).
    pub col0: isize,
    pub row0: isize,
    /// Cells per side.
    pub side: usize,
}

impl Window {
    /// The window of `side` cells the maps of a robot at `position` show.
    pub fn around(world: &World, position: Vec2, side: usize) -> Self {
        let lattice = world.lattice();
        if (lattice.width, lattice.height) == (side, side) {
            return Self {
                col0: 0,
                row0: 0,
                side,
            };
        }
        let q = (position - lattice.origin) / lattice.cell_m;
        let start = |at: f64, cells: usize| -> isize {
            let (cells, side) = (cells as isize, side as isize);
            if cells >= side {
                (at.floor() as isize - side / 2).clamp(0, cells - side)
            } else {
                -(side - cells) / 2
            }
        };
        Self {
            col0: start(q.x, lattice.width),
            row0: start(q.y, lattice.height),
            side,
        }
    }

    /// The world lattice cell at window row `r` and column `c` (either may
    /// lie outside the window, as for a coarser scale), or `None` outside
    /// the world.
    pub fn world_cell(&self, world: &World, r: isize, c: isize) -> Option<usize> {
        let lattice = world.lattice();
        let (row, col) = (self.row0 + r, self.col0 + c);
        let inside = (0..lattice.height as isize).contains(&row)
            && (0..lattice.width as isize).contains(&col);
        inside.then(|| row as usize * lattice.width + col as usize)
    }

    /// Window row and column of the belief cell holding `p` (outside the
    /// window when `p` is).
    pub fn cell_of(&self, world: &World, p: Vec2) -> (isize, isize) {
        let lattice = world.lattice();
        let q = (p - lattice.origin) / lattice.cell_m;
        (
            q.y.floor() as isize - self.row0,
            q.x.floor() as isize - self.col0,
        )
    }

    /// The window's lower-left and upper-right corners, m.
    pub fn corners(&self, world: &World) -> (Vec2, Vec2) {
        let lattice = world.lattice();
        let corner = |col: isize, row: isize| {
            lattice.origin + Vec2::new(col as f64, row as f64) * lattice.cell_m
        };
        let side = self.side as isize;
        (
            corner(self.col0, self.row0),
            corner(self.col0 + side, self.row0 + side),
        )
    }
}

/// [x, y in half extents of the rectangle `lo`–`hi` from its centre,
/// cos ψ, sin ψ, v / v_max, ω / ω_max].
fn state_features(
    robot: &RobotConfig,
    state: &RobotState,
    lo: Vec2,
    hi: Vec2,
) -> [f32; STATE_FEATURES] {
    let (centre, half) = ((lo + hi) / 2.0, (hi - lo) / 2.0);
    [
        ((state.position.x - centre.x) / half.x) as f32,
        ((state.position.y - centre.y) / half.y) as f32,
        state.heading.cos() as f32,
        state.heading.sin() as f32,
        (state.speed / robot.speed_max_mps) as f32,
        (state.yaw_rate / robot.yaw_rate_max_radps) as f32,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{ExperimentConfig, WorldConfig};
    use crate::geometry::ConvexPolygon;

    #[test]
    fn local_grid_is_egocentric() {
        let cfg = ExperimentConfig::default();
        // An obstacle 1 m to the robot's world-north; the robot faces north,
        // so the obstacle is straight ahead (high rows, central columns).
        let world = World::new(
            &WorldConfig::default(),
            vec![ConvexPolygon::rectangle(Vec2::new(0.0, 1.5), 4.0, 1.0, 0.0)],
        );
        let state = RobotState::at_rest(Vec2::zeros(), std::f64::consts::FRAC_PI_2);
        let g = LocalGrid::around(&world, &state, &cfg.episode);
        assert_eq!(g.occupied.len(), 1600);
        let at = |a: usize, b: usize| g.occupied[a * 40 + b];
        assert_eq!(at(35, 20), 1.0); // 1.55 m ahead
        assert_eq!(at(5, 20), 0.0); // 1.45 m behind
        assert_eq!(at(20, 35), 0.0); // 1.55 m to the left
                                     // Near a wall the outside of the world is occupied.
        let corner = RobotState::at_rest(Vec2::new(-9.0, 0.0), std::f64::consts::PI);
        let g = LocalGrid::around(&world, &corner, &cfg.episode);
        assert_eq!(g.occupied[39 * 40 + 20], 1.0);
    }

    #[test]
    fn action_grid_points_span_the_square_and_feasibility_follows_greedy_rules() {
        let cfg = ExperimentConfig::default();
        let grid = ActionGrid {
            points_per_side: 17,
        };
        let e = cfg.episode.action_half_extent_m;
        assert_eq!(grid.delta(0, e), Vec2::new(-e, -e));
        assert_eq!(grid.delta(16, e), Vec2::new(e, -e));
        assert_eq!(grid.delta(17 * 17 / 2, e), Vec2::zeros());
        assert_eq!(grid.delta(17 * 17 - 1, e), Vec2::new(e, e));
        // A wall-to-wall obstacle 2 m to the east: every point at or behind
        // it is infeasible, every point west of it is feasible.
        let world = World::new(
            &WorldConfig::default(),
            vec![ConvexPolygon::rectangle(
                Vec2::new(2.5, 0.0),
                1.0,
                20.0,
                0.0,
            )],
        );
        let feasible = grid.feasibility(&world, &cfg, Vec2::zeros());
        for (i, &f) in feasible.iter().enumerate() {
            let d = grid.delta(i, e);
            if d.x >= 1.5 {
                assert_eq!(f, 0.0, "δ = {d:?}");
            } else if d.x <= 1.0 {
                assert_eq!(f, 1.0, "δ = {d:?}");
            }
        }
        // Enclosed by obstacles, only staying remains.
        let boxed = World::new(
            &WorldConfig::default(),
            vec![ConvexPolygon::rectangle(Vec2::zeros(), 20.0, 20.0, 0.0)],
        );
        let only_stay = grid.feasibility(&boxed, &cfg, Vec2::zeros());
        assert_eq!(only_stay.iter().sum::<f32>(), 1.0);
        assert_eq!(only_stay[17 * 17 / 2], 1.0);
    }

    #[test]
    fn position_channel_marks_exactly_the_robot_cell() {
        let cfg = ExperimentConfig::default();
        let world = World::new(&cfg.world, vec![]);
        let state = RobotState::at_rest(Vec2::new(2.3, -4.7), 0.0);
        let g = LocalGrid::around(&world, &state, &cfg.episode);
        let obs = PolicyObservation::new(&world, &cfg.robot, &state, &BeliefMap::prior(400), &g);
        let marked: Vec<usize> = (0..400).filter(|&c| obs.position[c] == 1.0).collect();
        assert_eq!(marked, vec![5 * 20 + 12]);
        assert_eq!(obs.position.iter().sum::<f32>(), 1.0);
        assert!(obs.entropy.iter().all(|&e| e == 1.0));
    }

    #[test]
    fn entropy_channel_is_zero_exactly_in_obstacle_cells() {
        let cfg = ExperimentConfig::default();
        let world = World::new(
            &cfg.world,
            vec![ConvexPolygon::rectangle(Vec2::new(0.0, 0.0), 4.0, 2.0, 0.0)],
        );
        let state = RobotState::at_rest(Vec2::new(5.0, 5.0), 0.0);
        let g = LocalGrid::around(&world, &state, &cfg.episode);
        let obs = PolicyObservation::new(&world, &cfg.robot, &state, &BeliefMap::prior(400), &g);
        for c in 0..400 {
            let want = if world.free_cells().contains(c) {
                1.0
            } else {
                0.0
            };
            assert_eq!(obs.entropy[c], want, "cell {c}");
        }
        assert_eq!(obs.entropy.iter().filter(|&&e| e == 0.0).count(), 8);
    }

    /// In a world larger than the maps, they are the paper's 20 × 20 cells
    /// around the robot: the world's cells there, the robot in the window's
    /// middle and the state's position from the window's centre; at the
    /// world's edge the window stops at the edge; what lies outside a
    /// world smaller than the window is blocked.
    #[test]
    fn a_building_is_seen_through_a_window_of_the_papers_size() {
        let cfg = ExperimentConfig::default();
        let side = cfg.world.belief_side();
        let extent = crate::geometry::Aabb {
            min: Vec2::new(-5.0, 3.0),
            max: Vec2::new(75.0, 43.0),
        };
        let pillar = ConvexPolygon::rectangle(Vec2::new(30.5, 20.5), 1.0, 1.0, 0.0);
        let world = World::build(&cfg.world, extent, vec![pillar]);
        let belief = BeliefMap::prior(world.lattice().cells());
        let observe = |x: f64, y: f64| {
            let state = RobotState::at_rest(Vec2::new(x, y), 0.0);
            let grid = LocalGrid::around(&world, &state, &cfg.episode);
            PolicyObservation::new(&world, &cfg.robot, &state, &belief, &grid)
        };
        let obs = observe(30.2, 25.7);
        assert_eq!(obs.entropy.len(), side * side);
        assert_eq!(
            obs.robot_cell,
            Some(10 * side + 10),
            "the robot in the middle"
        );
        // The pillar's cell, 5 rows below and at the robot's column.
        let pillar_cell = 5 * side + 10;
        assert_eq!(obs.blocked[pillar_cell], 1.0);
        assert_eq!(obs.entropy[pillar_cell], 0.0);
        assert_eq!(
            obs.entropy[pillar_cell + side],
            1.0,
            "free, unseen: one bit"
        );
        let (x, y) = (obs.state[0] as f64, obs.state[1] as f64);
        assert!(
            (x - 0.02).abs() < 1e-6 && (y - 0.07).abs() < 1e-6,
            "({x}, {y})"
        );
        // Near the lower-left corner the window keeps to the world.
        let corner = observe(-4.5, 3.5);
        assert_eq!(corner.robot_cell, Some(0));
        assert!(
            corner.blocked[0] > 0.0 && corner.blocked[0] < 1.0,
            "a wall's part"
        );
        // A world narrower than the window is centred in it, and outside is blocked.
        let narrow = crate::geometry::Aabb {
            min: Vec2::new(0.0, 0.0),
            max: Vec2::new(10.0, 40.0),
        };
        let world = World::build(&cfg.world, narrow, vec![]);
        let belief = BeliefMap::prior(world.lattice().cells());
        let state = RobotState::at_rest(Vec2::new(5.5, 20.5), 0.0);
        let grid = LocalGrid::around(&world, &state, &cfg.episode);
        let obs = PolicyObservation::new(&world, &cfg.robot, &state, &belief, &grid);
        assert_eq!(obs.robot_cell, Some(10 * side + 10));
        assert_eq!((obs.blocked[10 * side], obs.entropy[10 * side]), (1.0, 0.0));
        assert_eq!(obs.blocked[10 * side + 19], 1.0);
    }
}
