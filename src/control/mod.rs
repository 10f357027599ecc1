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
    /// CPU time spent solving (`crate::clock`), s.
    pub solve_time_s: f64,
}

impl ControlStats {
    /// Mean CPU time of one solve, s (0 without solves).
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

/// A teammate as a robot's controller sees it, to keep clear of it.
#[derive(Debug, Clone, Copy)]
pub struct Teammate<'a> {
    /// Its position now, world frame, m.
    pub position: Vec2,
    /// Positions p_1..p_N of its controller's latest plan, made one
    /// simulation step ago (empty when it has none), world frame, m.
    pub plan: &'a [Vec2],
    /// Its disc's radius, m.
    pub radius_m: f64,
    /// Deceleration at which the robot keeps able to stop short of it,
    /// m/s²: at each stage of the horizon a speed from which it stops
    /// within half the predicted gap, the other half being the teammate's
    /// to brake in, so that the two stop short of each other whatever
    /// either planned. 0: none, its plan is trusted.
    pub braking_mps2: f64,
}

impl Teammate<'_> {
    /// Where it is predicted to be `steps` simulation steps from now: its
    /// plan shifted by the step that has passed, the plan's end held after
    /// it, its position now without a plan.
    pub fn predicted(&self, steps: usize) -> Vec2 {
        self.plan
            .get(steps)
            .or(self.plan.last())
            .copied()
            .unwrap_or(self.position)
    }
}

/// The counters of a team's controllers together.
impl std::iter::Sum for ControlStats {
    fn sum<I: Iterator<Item = ControlStats>>(stats: I) -> Self {
        stats.fold(ControlStats::default(), |a, b| ControlStats {
            solves: a.solves + b.solves,
            fallbacks: a.fallbacks + b.fallbacks,
            qp_solves: a.qp_solves + b.qp_solves,
            solver_iterations: a.solver_iterations + b.solver_iterations,
            solve_time_s: a.solve_time_s + b.solve_time_s,
        })
    }
}

/// Turns a reference position into an input, once per simulation step.
pub trait Controller: Send {
    /// Prepares for a new episode: forgets any previous plan and counters.
    fn reset(&mut self, world: &World, state: &RobotState);

    /// The input to apply now to drive towards `reference`, keeping clear
    /// of the obstacles and of the `teammates` (none for a single robot).
    fn control(
        &mut self,
        world: &World,
        state: &RobotState,
        reference: Vec2,
        teammates: &[Teammate<'_>],
    ) -> Input;

    /// Predicted positions of the latest plan (empty when the controller does not plan).
    fn plan(&self) -> &[Vec2];

    fn stats(&self) -> ControlStats;
}
