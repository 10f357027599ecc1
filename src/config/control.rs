//! The controllers' sections: the pursuit controller's gains and the
//! shared MPC's horizon, weights, constraints and solver settings.

use serde::{Deserialize, Serialize};

use super::{check, Invalid};

/// Gains of the pursuit controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PursuitConfig {
    /// Desired yaw rate per radian of heading error, 1/s.
    pub heading_gain_per_s: f64,
    /// Desired speed per metre of distance to the reference, 1/s.
    pub speed_gain_per_s: f64,
}

impl Default for PursuitConfig {
    fn default() -> Self {
        Self {
            heading_gain_per_s: 3.0,
            speed_gain_per_s: 1.0,
        }
    }
}

impl PursuitConfig {
    pub fn validate(&self, key: &str) -> Result<(), Invalid> {
        check::positive(
            &format!("{key}.heading_gain_per_s"),
            self.heading_gain_per_s,
        )?;
        check::positive(&format!("{key}.speed_gain_per_s"), self.speed_gain_per_s)
    }
}

/// The shared model-predictive controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MpcConfig {
    /// Prediction horizon, steps of `robot.dt_s`.
    pub horizon_steps: usize,
    /// Steps each QP stage spans, adding up to `horizon_steps`: the stage's
    /// input is held over its steps (move blocking); the collision
    /// constraints still apply at every step. One step per stage is the
    /// paper's formulation; fewer, longer stages make each solve cheaper.
    pub stage_steps: Vec<usize>,
    /// Terminal position weight per axis, divided by max(‖p_t − p_ref‖, normalisation floor).
    pub terminal_weight: f64,
    /// Floor of the terminal-cost normalisation distance, m.
    pub terminal_normalisation_floor_m: f64,
    /// Weight of u_a², (m/s²)⁻².
    pub accel_weight: f64,
    /// Weight of u_α², (rad/s²)⁻².
    pub yaw_accel_weight: f64,
    /// Weight of ω², (rad/s)⁻².
    pub yaw_rate_weight: f64,
    /// Obstacles (walls included) constrained at each step, nearest first.
    pub constrained_obstacles: usize,
    /// Shapes farther from the robot than it can travel in the horizon
    /// (top speed × horizon) plus its clearance plus this get no
    /// constraint rows: they cannot bind before the next solve, m.
    pub constraint_reach_margin_m: f64,
    /// Drop the rows of a shape that lies, at every step of the horizon,
    /// wholly behind the half-plane of a nearer shape that keeps its rows:
    /// that row already holds the robot the clearance away from it. Not in
    /// the paper (its world has four shapes); a building's walls and
    /// furniture hide one another, and every row costs the solver work.
    pub drop_shadowed_shapes: bool,
    /// Deceleration the speed bound assumes near obstacles, m/s²; 0: off
    /// (the paper's top speed everywhere). With b > 0 each stage's speed is
    /// at most √(2 b d), d the clearance of its nominal path beyond the
    /// radius and the safety margin, so that the robot can stop before
    /// what it drives towards. Not in the paper: among a map's many small
    /// shapes, the half-planes linearised at top speed let a robot into
    /// corners it cannot leave in time.
    pub braking_deceleration_mps2: f64,
    /// Deceleration the speed bound assumes towards teammates, m/s²; 0: off
    /// (the paper's formulation, with one robot). With b > 0 each stage's
    /// speed is at most √(b g) towards a teammate it closes in on, g their
    /// predicted gap less both radii and `teammate_margin_m`: a speed from
    /// which it stops within half the gap, the other half being the
    /// teammate's. Not in the paper: two controllers that each trust the
    /// other's last plan can swerve to the same side, and robots that
    /// keep the bound stop short of each other whatever they planned. Under
    /// a radio, `team.comms.brake_for_sensed` applies it at full braking.
    pub teammate_braking_deceleration_mps2: f64,
    /// Added to the robot radius in the collision constraints, m. Not in the
    /// paper: it absorbs the linearisation error of one step, so that a
    /// plan that grazes an obstacle never becomes contact.
    pub safety_margin_m: f64,
    /// Kept between the robot's disc and a teammate's instead of
    /// `safety_margin_m`, m. Not in the paper (one robot): a teammate's
    /// predicted path is its plan of the step before, which it revises
    /// while both move, so the margin must absorb two robots' changes of
    /// plan besides the linearisation.
    pub teammate_margin_m: f64,
    /// A teammate row is scaled by this (0 < w ≤ 1) against the obstacle
    /// rows, which share its slack: violating a teammate's margin by d
    /// takes a slack of w·d, which lets an obstacle row be violated by
    /// only w·d. Obstacles thus come first when the two conflict, and the
    /// teammate margin absorbs what gives.
    pub teammate_row_weight: f64,
    /// Linear weight of the collision slack, per metre of violation.
    pub slack_weight: f64,
    /// Quadratic weight of the collision slack, per m².
    pub slack_weight_quadratic: f64,
    /// A plan whose collision slacks add up to more than this is re-solved
    /// around the other initial guess, m.
    pub slack_tolerance_m: f64,
    /// QP iterations per control step (1 = real-time iteration).
    pub sqp_iterations: usize,
    /// Extra QP iterations, each linearised around the plan just found,
    /// while the plan's first step ends inside the safety margin.
    pub margin_refinements: usize,
    /// Factor on the whole cost as Clarabel sees it (the absolute gap
    /// tolerance goes with it): the minimiser is the same, but with the
    /// 1e4 slack weights scaled down the solver needs about a quarter fewer
    /// interior-point iterations (docs/performance.md, "MPC"), dimensionless.
    pub objective_scale: f64,
    /// Clarabel iteration cap per QP.
    pub max_solver_iterations: u32,
    /// Clarabel's duality-gap and feasibility tolerances (absolute and relative).
    pub solver_tolerance: f64,
    /// The pursuit rollout that is one of the two initial guesses of every solve.
    pub warm_start_pursuit: PursuitConfig,
}

impl Default for MpcConfig {
    fn default() -> Self {
        Self {
            horizon_steps: 15,
            stage_steps: vec![1, 2, 3, 4, 5],
            terminal_weight: 5.0,
            terminal_normalisation_floor_m: 0.2,
            accel_weight: 0.003,
            yaw_accel_weight: 0.003,
            yaw_rate_weight: 0.001,
            constrained_obstacles: 4,
            constraint_reach_margin_m: 1.0,
            drop_shadowed_shapes: false,
            braking_deceleration_mps2: 0.0,
            teammate_braking_deceleration_mps2: 0.0,
            safety_margin_m: 0.05,
            teammate_margin_m: 0.2,
            teammate_row_weight: 0.1,
            slack_weight: 1e4,
            slack_weight_quadratic: 1e4,
            slack_tolerance_m: 1e-3,
            sqp_iterations: 1,
            objective_scale: 1e-3,
            max_solver_iterations: 30,
            solver_tolerance: 1e-4,
            warm_start_pursuit: PursuitConfig::default(),
            margin_refinements: 2,
        }
    }
}

impl MpcConfig {
    pub fn validate(&self) -> Result<(), Invalid> {
        check::count("mpc.horizon_steps", self.horizon_steps, 1, 200)?;
        // Every row costs the solver work at every step: a few hundred shapes is already slow.
        check::count(
            "mpc.constrained_obstacles",
            self.constrained_obstacles,
            0,
            256,
        )?;
        check::count("mpc.margin_refinements", self.margin_refinements, 0, 100)?;
        self.warm_start_pursuit.validate("mpc.warm_start_pursuit")?;
        if self.stage_steps.is_empty() || self.stage_steps.contains(&0) {
            return Err(Invalid::new(
                "mpc.stage_steps",
                "needs at least one stage, each of at least one step",
            ));
        }
        let total: usize = self.stage_steps.iter().sum();
        if total != self.horizon_steps {
            return Err(Invalid::new(
                "mpc.stage_steps",
                format!(
                    "the stages span {total} steps but mpc.horizon_steps is {}; make them add up",
                    self.horizon_steps
                ),
            ));
        }
        use check::Rule::{NonNegative, Positive};
        check::each(&[
            (
                "mpc.terminal_normalisation_floor_m",
                self.terminal_normalisation_floor_m,
                Positive,
            ),
            ("mpc.terminal_weight", self.terminal_weight, Positive),
            ("mpc.accel_weight", self.accel_weight, NonNegative),
            ("mpc.yaw_accel_weight", self.yaw_accel_weight, NonNegative),
            ("mpc.yaw_rate_weight", self.yaw_rate_weight, NonNegative),
            ("mpc.safety_margin_m", self.safety_margin_m, NonNegative),
            (
                "mpc.braking_deceleration_mps2",
                self.braking_deceleration_mps2,
                NonNegative,
            ),
            (
                "mpc.teammate_braking_deceleration_mps2",
                self.teammate_braking_deceleration_mps2,
                NonNegative,
            ),
            ("mpc.teammate_margin_m", self.teammate_margin_m, NonNegative),
            ("mpc.slack_weight", self.slack_weight, Positive),
            ("mpc.slack_tolerance_m", self.slack_tolerance_m, NonNegative),
            ("mpc.objective_scale", self.objective_scale, Positive),
            (
                "mpc.constraint_reach_margin_m",
                self.constraint_reach_margin_m,
                NonNegative,
            ),
        ])?;
        check::non_negative("mpc.slack_weight_quadratic", self.slack_weight_quadratic)?;
        check::positive_at_most("mpc.teammate_row_weight", self.teammate_row_weight, 1.0)?;
        check::count("mpc.sqp_iterations", self.sqp_iterations, 1, 100)?;
        check::probability_open("mpc.solver_tolerance", self.solver_tolerance)?;
        check::count(
            "mpc.max_solver_iterations",
            self.max_solver_iterations as usize,
            1,
            10_000,
        )
    }
}
