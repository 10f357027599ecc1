//! Local controllers: they turn the current reference position into inputs
//! every simulation step.

mod mpc;
mod pursuit;

pub use mpc::MpcController;
pub use pursuit::PursuitController;

/// Names of the controllers, on the command line.
pub mod names {
    pub const MPC: &str = "mpc";
    pub const PURSUIT: &str = "pursuit";
}

use crate::geometry::Vec2;
use crate::robot::{Input, RobotState};
use crate::world::World;

/// Counters a controller keeps over an episode.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ControlStats {
    /// Optimisation problems solved (0 for controllers that do not optimise).
    pub solves: usize,
    /// Steps where the solver failed and a fallback input was used.
    pub fallbacks: usize,
    /// Quadratic programs solved (a step may solve more than one).
    pub qp_solves: usize,
    /// Interior-point iterations over all quadratic programs.
    pub solver_iterations: usize,
    /// Wall time spent solving, s.
    pub solve_time_s: f64,
}

impl ControlStats {
    /// Mean wall time of one solve, s (0 without solves).
    pub fn mean_solve_s(&self) -> f64 {
        if self.solves == 0 {
            0.0
        } else {
            self.solve_time_s / self.solves as f64
        }
    }

    /// Mean interior-point iterations per quadratic program (0 without any).
    pub fn mean_solver_iterations(&self) -> f64 {
        if self.qp_solves == 0 {
            0.0
        } else {
            self.solver_iterations as f64 / self.qp_solves as f64
        }
    }
}

/// Turns a reference position into an input, once per simulation step.
pub trait Controller: Send {
    /// Prepares for a new episode: forgets any previous plan and counters.
    fn reset(&mut self, world: &World, state: &RobotState);

    /// The input to apply now to drive towards `reference`.
    fn control(&mut self, world: &World, state: &RobotState, reference: Vec2) -> Input;

    /// Predicted positions of the latest plan (empty when the controller does not plan).
    fn plan(&self) -> &[Vec2];

    fn stats(&self) -> ControlStats;
}
