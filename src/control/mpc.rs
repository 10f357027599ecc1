//! The shared model-predictive controller (paper Sec. III-B), solved with
//! Clarabel as a convex QP around the shifted previous plan (real-time
//! iteration; more QP iterations per step are a config value).
//!
//! The horizon of N = 15 steps of 0.1 s is split into QP stages
//! (`mpc.stage_steps`, default 1, 2, 3, 4, 5 steps): a stage holds its input
//! u_k = [u_a, u_α] over its steps (move blocking) and has its end state
//! [x, y, ψ, v, ω] and a collision slack s_k ≥ 0 as variables. Speed, yaw
//! rate and heading are linear in the inputs; the positions of every step,
//! p_{t+1} = p_t + T v_{t+1}[cos ψ_{t+1}, sin ψ_{t+1}], are linearised at
//! the nominal (v̄, ψ̄) of the shifted plan. At every one of the N steps
//! (not only at stage ends) the robot disc stays on the free side of the
//! half-plane through the closest point of each nearby obstacle (paper
//! eq. 3), softened by the stage's slack. One stage per step
//! (`stage_steps = [1, 1, …]`) is the paper's formulation exactly.
//!
//! When the true first step of a plan ends inside the safety margin, the
//! QP is solved again linearised around that plan (`margin_refinements`).
//!
//! Rows go only to the shapes the robot can reach before the horizon ends
//! (top speed × horizon + clearance + `constraint_reach_margin_m`), at most
//! `constrained_obstacles` of them; one QP per row count is built once
//! (its sparsity pattern never changes) and only its values are updated
//! before each solve.
//!
//! Clarabel sees the cost scaled by `mpc.objective_scale` (same
//! minimiser): with the 1e4 slack weights brought to order ten it needs
//! ≈ 7.5 interior-point iterations per QP instead of ≈ 10.
//!
//! Measured (README, "MPC speed" and "MPC cost scaling"): on the same
//! replayed states the default is ≈ 2× faster than one stage per step,
//! which itself is ≈ 1.7× faster than four rows per stage with iterative
//! refinement, and the cost scaling gives another 1.2–1.35×; what is left
//! is Clarabel's LDL factorisation and triangular solves (half the samples
//! in perf). Looser tolerances, fewer or no equilibration passes, fewer
//! stages and a condensed QP (states eliminated) gained too little or cost
//! safety and were not kept.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT,
    SolverStatus, SupportedConeT, ZeroConeT,
};

use super::{ControlStats, Controller, PursuitController};
use crate::config::{ExperimentConfig, MpcConfig, RobotConfig};
use crate::geometry::Vec2;
use crate::robot::{self, braking_input, Input, RobotState};
use crate::world::World;

const INPUTS: usize = 2;
const STATES: usize = 5;
/// Offsets of the state variables within a stage's state x_{k+1}.
const X: usize = 0;
const Y: usize = 1;
const HEADING: usize = 2;
const SPEED: usize = 3;
const YAW_RATE: usize = 4;
/// Offsets of the inputs within a stage's input.
const ACCEL: usize = 0;
const YAW_ACCEL: usize = 1;
/// Variables per stage: input, next state, slack.
const STAGE_VARS: usize = INPUTS + STATES + 1;
/// Equality rows per stage: one per state.
const STAGE_EQ: usize = STATES;
/// Input and state bound rows per stage, plus the slack's sign: the
/// length of the bounds table in `assemble_constraints`, which the compiler checks.
const STAGE_BOUNDS: usize = 2 * INPUTS + 2 * 2 + 1;

/// One entry of a fixed sparsity pattern, filled in the same order every time.
struct Triplets {
    rows: Vec<usize>,
    cols: Vec<usize>,
    values: Vec<f64>,
}

impl Triplets {
    fn clear(&mut self) {
        self.rows.clear();
        self.cols.clear();
        self.values.clear();
    }

    fn push(&mut self, row: usize, col: usize, value: f64) {
        self.rows.push(row);
        self.cols.push(col);
        self.values.push(value);
    }
}

/// Where the i-th pushed triplet lands in a CSC matrix's value array.
struct CscLayout {
    matrix: CscMatrix<f64>,
    slot: Vec<usize>,
}

impl CscLayout {
    fn new(rows: usize, cols: usize, t: &Triplets) -> Self {
        let mut order: Vec<usize> = (0..t.rows.len()).collect();
        order.sort_by_key(|&i| (t.cols[i], t.rows[i]));
        let mut colptr = vec![0usize; cols + 1];
        for &c in &t.cols {
            colptr[c + 1] += 1;
        }
        for c in 0..cols {
            colptr[c + 1] += colptr[c];
        }
        let mut slot = vec![0usize; order.len()];
        for (pos, &i) in order.iter().enumerate() {
            slot[i] = pos;
        }
        let rowval = order.iter().map(|&i| t.rows[i]).collect();
        let nzval = order.iter().map(|&i| t.values[i]).collect();
        Self {
            matrix: CscMatrix::new(rows, cols, colptr, rowval, nzval),
            slot,
        }
    }

    fn scatter(&mut self, t: &Triplets) {
        for (i, &v) in t.values.iter().enumerate() {
            self.matrix.nzval[self.slot[i]] = v;
        }
    }
}

/// The QP of one step with `rows` half-plane rows per stage. Its sparsity
/// pattern never changes, so Clarabel is set up once and only its values
/// are updated before each solve.
struct StepQp {
    rows: usize,
    solver: DefaultSolver<f64>,
    a: CscLayout,
    p: CscMatrix<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    triplets: Triplets,
}

impl StepQp {
    fn new(cfg: &MpcConfig, robot: &RobotConfig, rows: usize) -> anyhow::Result<Self> {
        let n = cfg.stage_steps.len();
        let vars = n * STAGE_VARS;
        let total_rows = n * (STAGE_EQ + STAGE_BOUNDS) + cfg.horizon_steps * rows;
        let mut triplets = Triplets {
            rows: vec![],
            cols: vec![],
            values: vec![],
        };
        let mut b = vec![0.0; total_rows];
        let state = RobotState::at_rest(Vec2::zeros(), 0.0);
        let nominal = vec![state; cfg.horizon_steps];
        let dummy = vec![DUMMY_HALF_PLANE; cfg.horizon_steps * rows];
        assemble_constraints(
            cfg,
            robot,
            &state,
            &nominal,
            &dummy,
            rows,
            &mut triplets,
            &mut b,
        );
        let a = CscLayout::new(total_rows, vars, &triplets);
        let p = objective_matrix(cfg, n, 1.0);
        let q = vec![0.0; vars];
        let cones: Vec<SupportedConeT<f64>> = vec![
            ZeroConeT(n * STAGE_EQ),
            NonnegativeConeT(total_rows - n * STAGE_EQ),
        ];
        let solver = DefaultSolver::new(&p, &q, &a.matrix, &b, &cones, settings(cfg))
            .map_err(|e| anyhow::anyhow!("cannot set up the MPC problem: {e:?}"))?;
        Ok(Self {
            rows,
            solver,
            a,
            p,
            q,
            b,
            triplets,
        })
    }
}

/// The MPC controller. Build it once; [`Controller::reset`] prepares it for an episode.
pub struct MpcController {
    cfg: MpcConfig,
    robot: RobotConfig,
    /// `qps[m]` constrains m shapes per stage, m = 0..=`constrained_obstacles`:
    /// shapes the robot cannot reach within the horizon get no rows, since
    /// every row costs interior-point work whether it binds or not.
    qps: Vec<StepQp>,
    /// Inputs of the latest plan, u_0..u_{N−1}.
    inputs: Vec<Input>,
    /// Positions of the latest plan, p_1..p_N.
    plan: Vec<Vec2>,
    stats: ControlStats,
}

impl MpcController {
    /// The MPC with the experiment's settings and robot.
    pub fn for_experiment(config: &ExperimentConfig) -> anyhow::Result<Self> {
        Self::new(config.mpc.clone(), config.robot.clone())
    }

    pub fn new(cfg: MpcConfig, robot: RobotConfig) -> anyhow::Result<Self> {
        let qps = (0..=cfg.constrained_obstacles)
            .map(|m| StepQp::new(&cfg, &robot, m))
            .collect::<anyhow::Result<_>>()?;
        Ok(Self {
            cfg,
            robot,
            qps,
            inputs: Vec::new(),
            plan: Vec::new(),
            stats: ControlStats::default(),
        })
    }

    /// The shapes that can matter within the horizon, nearest first: at
    /// most `constrained_obstacles`, and only those closer to the robot than
    /// it can travel in the horizon plus its clearance and a margin.
    fn relevant_shapes(&self, world: &World, state: &RobotState) -> Vec<usize> {
        let horizon_s = self.cfg.horizon_steps as f64 * self.robot.dt_s;
        let reach = self.robot.speed_max_mps * horizon_s
            + self.robot.radius_m
            + self.cfg.safety_margin_m
            + self.cfg.constraint_reach_margin_m;
        world
            .nearest_shapes(state.position, self.cfg.constrained_obstacles)
            .into_iter()
            .filter(|&(_, d)| d <= reach)
            .map(|(k, _)| k)
            .collect()
    }

    /// One QP around `nominal` with rows for the `shapes`; returns the
    /// inputs and the total collision slack (m), or `None` if Clarabel did
    /// not solve it.
    fn solve_once(
        &mut self,
        world: &World,
        state: &RobotState,
        nominal: &[RobotState],
        shapes: &[usize],
        reference: Vec2,
    ) -> Option<(Vec<Input>, f64)> {
        let n = self.cfg.stage_steps.len();
        let m = shapes.len();
        let mut half_planes = Vec::with_capacity(nominal.len() * m);
        // Per shape, the last nominal point outside it (the robot to start with).
        let mut last_outside = vec![state.position; m];
        for s in nominal {
            for (j, &k) in shapes.iter().enumerate() {
                let shape = &world.shapes()[k];
                // A nominal point inside an obstacle says little about
                // which side to pass it on: take the face where the
                // nominal path went in.
                let anchor = if shape.contains(s.position) {
                    last_outside[j]
                } else {
                    last_outside[j] = s.position;
                    s.position
                };
                let h = shape.separating_half_plane(anchor);
                half_planes.push((h.normal, h.normal.dot(&h.point)));
            }
        }
        let qp = &mut self.qps[m];
        qp.triplets.clear();
        assemble_constraints(
            &self.cfg,
            &self.robot,
            state,
            nominal,
            &half_planes,
            qp.rows,
            &mut qp.triplets,
            &mut qp.b,
        );
        qp.a.scatter(&qp.triplets);

        let w = terminal_weight(&self.cfg, state.position, reference);
        let scale = self.cfg.objective_scale;
        qp.p = objective_matrix(&self.cfg, n, w);
        qp.q.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..n {
            qp.q[slack(k)] = scale * self.cfg.slack_weight;
        }
        qp.q[state_var(n - 1) + X] = -2.0 * scale * w * reference.x;
        qp.q[state_var(n - 1) + Y] = -2.0 * scale * w * reference.y;

        // The sparsity pattern and sizes are fixed when the problem is
        // built, so an update can only fail on a bug here.
        const FIXED: &str = "the MPC's problem data keep the sizes and pattern of construction";
        qp.solver.update_P(&qp.p.nzval).expect(FIXED);
        qp.solver.update_q(&qp.q).expect(FIXED);
        qp.solver.update_A(&qp.a.matrix.nzval).expect(FIXED);
        qp.solver.update_b(&qp.b).expect(FIXED);
        qp.solver.solve();
        self.stats.qp_solves += 1;
        self.stats.solver_iterations += qp.solver.info.iterations as usize;
        let sol = &qp.solver.solution;
        if !matches!(
            sol.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ) {
            return None;
        }
        let z = &sol.x;
        // A stage's input is held over each of its steps.
        let inputs: Vec<Input> = self
            .cfg
            .stage_steps
            .iter()
            .enumerate()
            .flat_map(|(k, &steps)| {
                let u = Input {
                    accel: z[input_var(k) + ACCEL],
                    yaw_accel: z[input_var(k) + YAW_ACCEL],
                };
                std::iter::repeat_n(u, steps)
            })
            .collect();
        let slack_total: f64 = (0..n).map(|k| z[slack(k)].max(0.0)).sum();
        inputs
            .iter()
            .all(|u| u.accel.is_finite() && u.yaw_accel.is_finite())
            .then_some((inputs, slack_total))
    }

    /// The nominal trajectory: the true dynamics rolled out from `state` under `inputs`.
    fn rollout(&self, state: &RobotState, inputs: &[Input]) -> Vec<RobotState> {
        let mut s = *state;
        inputs
            .iter()
            .map(|&u| {
                s = robot::step(&self.robot, &s, u);
                s
            })
            .collect()
    }

    /// Inputs to linearise around, in order of preference: a pursuit
    /// rollout towards the reference when it ends closer than the shifted
    /// previous plan and stays clear of obstacles, then the shifted plan.
    /// At rest the linearised model cannot see that turning helps (position
    /// does not depend on heading at zero speed), so without the pursuit
    /// guess a reference behind the robot would never be reached.
    fn initial_guesses(
        &self,
        world: &World,
        state: &RobotState,
        reference: Vec2,
    ) -> Vec<Vec<Input>> {
        let shifted = self.shifted_inputs();
        let pursuit =
            PursuitController::new(self.cfg.warm_start_pursuit.clone(), self.robot.clone());
        let mut s = *state;
        let chase: Vec<Input> = (0..self.cfg.horizon_steps)
            .map(|_| {
                let u = pursuit.control_towards(&s, reference);
                s = robot::step(&self.robot, &s, u);
                u
            })
            .collect();
        let clearance = self.robot.radius_m + self.cfg.safety_margin_m;
        let chased = self.rollout(state, &chase);
        let chase_clear = chased
            .iter()
            .all(|s| world.distance_to_obstacles(s.position) >= clearance);
        let end_distance = |states: &[RobotState]| {
            states
                .last()
                .map_or(f64::INFINITY, |e| (e.position - reference).norm())
        };
        if chase_clear && end_distance(&chased) < end_distance(&self.rollout(state, &shifted)) {
            vec![chase, shifted]
        } else {
            vec![shifted, chase]
        }
    }

    /// The previous plan shifted by one step, its last input repeated.
    /// The linearised model is exact only along its nominal trajectory, so
    /// the first step of a plan that turns away from it can end a little
    /// inside the safety margin. Re-linearising around the plan itself (an
    /// SQP iteration) shrinks that error; it is done, up to
    /// `margin_refinements` times, only while the first step's true
    /// clearance is short of the margin.
    fn refine_first_step(
        &mut self,
        world: &World,
        state: &RobotState,
        shapes: &[usize],
        reference: Vec2,
        mut inputs: Vec<Input>,
    ) -> Vec<Input> {
        let clearance = self.robot.radius_m + self.cfg.safety_margin_m;
        for _ in 0..self.cfg.margin_refinements {
            let before = self.first_step_distance(world, state, &inputs);
            if before >= clearance {
                break;
            }
            let nominal = self.rollout(state, &inputs);
            match self.solve_once(world, state, &nominal, shapes, reference) {
                Some((refined, _)) if self.first_step_distance(world, state, &refined) > before => {
                    inputs = refined
                }
                _ => break,
            }
        }
        inputs
    }

    /// Distance from the obstacles of the robot's centre after the plan's first step, m.
    fn first_step_distance(&self, world: &World, state: &RobotState, inputs: &[Input]) -> f64 {
        world.distance_to_obstacles(robot::step(&self.robot, state, inputs[0]).position)
    }

    fn shifted_inputs(&self) -> Vec<Input> {
        let n = self.cfg.horizon_steps;
        let mut u: Vec<Input> = self.inputs.iter().skip(1).copied().collect();
        let last = u.last().copied().unwrap_or_default();
        u.resize(n, last);
        u
    }
}

/// A constraint row that never binds: placeholder values for setting up a pattern.
const DUMMY_HALF_PLANE: (Vec2, f64) = (Vec2::new(0.0, 0.0), -1e6);

fn settings(cfg: &MpcConfig) -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .max_iter(cfg.max_solver_iterations)
        // The absolute gap in the units of the unscaled cost.
        .tol_gap_abs(cfg.solver_tolerance * cfg.objective_scale)
        .tol_gap_rel(cfg.solver_tolerance)
        .tol_feas(cfg.solver_tolerance)
        // Refining each KKT solve cost 40 % of a step (half of Clarabel's
        // triangular solves and all its residual products, by perf) for
        // accuracy far below the 1e-4 tolerances; the static and dynamic
        // regularisation keep the factorisation stable without it.
        .iterative_refinement_enable(false)
        .build()
        .expect("valid Clarabel settings")
}

fn input_var(k: usize) -> usize {
    k * STAGE_VARS
}

/// Index of the first variable of the state x_{k+1} (offsets [`X`] … [`YAW_RATE`]).
fn state_var(k: usize) -> usize {
    k * STAGE_VARS + INPUTS
}

fn slack(k: usize) -> usize {
    k * STAGE_VARS + INPUTS + STATES
}

/// The terminal weight, normalised by the current distance to the reference.
fn terminal_weight(cfg: &MpcConfig, position: Vec2, reference: Vec2) -> f64 {
    cfg.terminal_weight
        / (position - reference)
            .norm()
            .max(cfg.terminal_normalisation_floor_m)
}

/// ½ zᵀPz of the cost (diagonal, upper-triangular CSC): input effort, the
/// yaw-rate penalty, the quadratic slack and the terminal position weight `w`.
/// Effort and yaw rate count once per step: a stage of L steps weighs its
/// input and its end yaw rate L times.
fn objective_matrix(cfg: &MpcConfig, n: usize, w: f64) -> CscMatrix<f64> {
    let vars = n * STAGE_VARS;
    let mut diag = vec![0.0; vars];
    for (k, &steps) in cfg.stage_steps.iter().enumerate() {
        let l = steps as f64;
        diag[input_var(k) + ACCEL] = 2.0 * l * cfg.accel_weight;
        diag[input_var(k) + YAW_ACCEL] = 2.0 * l * cfg.yaw_accel_weight;
        diag[state_var(k) + YAW_RATE] = 2.0 * l * cfg.yaw_rate_weight;
        diag[slack(k)] = 2.0 * cfg.slack_weight_quadratic;
    }
    diag[state_var(n - 1) + X] += 2.0 * w;
    diag[state_var(n - 1) + Y] += 2.0 * w;
    diag.iter_mut().for_each(|d| *d *= cfg.objective_scale);
    // Keep every diagonal entry in the pattern, zero or not.
    let colptr = (0..=vars).collect();
    let rowval = (0..vars).collect();
    CscMatrix::new(vars, vars, colptr, rowval, diag)
}

/// The linearised position after i steps of a stage, as an affine map of
/// the stage's start state and input:
/// p_i = p + a_v v + a_ψ ψ + a_ω ω + a_ua u_a + a_uα u_α + c.
#[derive(Debug, Clone, Copy, Default)]
struct PositionMap {
    a_v: Vec2,
    a_psi: Vec2,
    a_omega: Vec2,
    a_accel: Vec2,
    a_yaw_accel: Vec2,
    c: Vec2,
}

impl PositionMap {
    /// Adds step i (1-based) of the stage: T v_i [cos ψ_i, sin ψ_i] linearised
    /// at the step's nominal (v̄, ψ̄), with v_i = v + i T u_a and
    /// ψ_i = ψ + i T ω + i(i+1)/2 T² u_α.
    fn add_step(&mut self, i: usize, nominal: &RobotState, dt: f64) {
        let i = i as f64;
        let ramp = i * (i + 1.0) / 2.0;
        let (sn, cs) = nominal.heading.sin_cos();
        let vn = nominal.speed;
        // ∂/∂v and ∂/∂ψ of v [cos ψ, sin ψ] at the nominal.
        let d_speed = Vec2::new(cs, sn);
        let d_heading = Vec2::new(-vn * sn, vn * cs);
        self.a_v += dt * d_speed;
        self.a_accel += dt * dt * i * d_speed;
        self.a_psi += dt * d_heading;
        self.a_omega += dt * dt * i * d_heading;
        self.a_yaw_accel += dt * dt * dt * ramp * d_heading;
        self.c -= dt * nominal.heading * d_heading;
    }
}

/// Pushes the constraint matrix in a fixed order and writes the right-hand side.
/// `nominal` holds one state per step; `half_planes[t·m + j]` is (n, nᵀc)
/// of shape j at step t.
///
/// Stage k holds u_k for its L steps from its start state (x, y, ψ, v, ω)
/// (the previous stage's end, or x0). Speed and yaw rate are linear:
/// v' = v + L T u_a, ω' = ω + L T u_α, and ψ' = ψ + L T ω + L(L+1)/2 T² u_α
/// (each step turns by its new yaw rate, as the robot model does). The
/// position is a [`PositionMap`] of the start state and input; the
/// collision rows of a stage's inner steps use it directly, those of its
/// last step the end-state variables. With one step per stage this is the
/// step-by-step model exactly.
#[allow(clippy::too_many_arguments)]
fn assemble_constraints(
    cfg: &MpcConfig,
    robot: &RobotConfig,
    x0: &RobotState,
    nominal: &[RobotState],
    half_planes: &[(Vec2, f64)],
    m: usize,
    t: &mut Triplets,
    b: &mut [f64],
) {
    let n = cfg.stage_steps.len();
    let dt = robot.dt_s;
    let (xx, yy, psi, v, om) = (X, Y, HEADING, SPEED, YAW_RATE);
    let x0v = [
        x0.position.x,
        x0.position.y,
        x0.heading,
        x0.speed,
        x0.yaw_rate,
    ];
    let clearance = robot.radius_m + cfg.safety_margin_m;
    // Inequality rows follow the equalities: per stage, its bounds, then
    // the collision rows of each of its steps.
    let mut inequality_row = n * STAGE_EQ;
    let mut step = 0;
    for (k, &steps) in cfg.stage_steps.iter().enumerate() {
        let row = k * STAGE_EQ;
        let end = |i: usize| state_var(k) + i;
        // Adds `coef · (start state)_i` to row r: an entry on the previous
        // stage's end state, or at k = 0 a constant moved to the right (x0).
        let on_start = |r: usize, i: usize, coef: f64, t: &mut Triplets| {
            if k > 0 {
                t.push(r, state_var(k - 1) + i, coef);
                0.0
            } else {
                -coef * x0v[i]
            }
        };
        let (ua, ualpha) = (input_var(k) + ACCEL, input_var(k) + YAW_ACCEL);
        let l = steps as f64;
        let mut maps = Vec::with_capacity(steps);
        let mut map = PositionMap::default();
        for (i, nom) in nominal[step..step + steps].iter().enumerate() {
            map.add_step(i + 1, nom, dt);
            maps.push(map);
        }

        // Each row: end − start − (…) = b.
        t.push(row, end(v), 1.0);
        b[row] = on_start(row, v, -1.0, t);
        t.push(row, ua, -l * dt);

        t.push(row + 1, end(om), 1.0);
        b[row + 1] = on_start(row + 1, om, -1.0, t);
        t.push(row + 1, ualpha, -l * dt);

        t.push(row + 2, end(psi), 1.0);
        b[row + 2] = on_start(row + 2, psi, -1.0, t) + on_start(row + 2, om, -l * dt, t);
        t.push(row + 2, ualpha, -l * (l + 1.0) / 2.0 * dt * dt);

        for (r, axis, pos) in [(row + 3, 0, xx), (row + 4, 1, yy)] {
            t.push(r, end(pos), 1.0);
            b[r] = on_start(r, pos, -1.0, t)
                + on_start(r, v, -map.a_v[axis], t)
                + on_start(r, psi, -map.a_psi[axis], t)
                + on_start(r, om, -map.a_omega[axis], t)
                + map.c[axis];
            t.push(r, ua, -map.a_accel[axis]);
            t.push(r, ualpha, -map.a_yaw_accel[axis]);
        }

        let bounds: [(usize, f64, f64); STAGE_BOUNDS] = [
            (ua, 1.0, robot.accel_max_mps2),
            (ua, -1.0, robot.accel_max_mps2),
            (ualpha, 1.0, robot.yaw_accel_max_radps2),
            (ualpha, -1.0, robot.yaw_accel_max_radps2),
            (end(v), 1.0, robot.speed_max_mps),
            (end(v), -1.0, -robot.speed_min_mps),
            (end(om), 1.0, robot.yaw_rate_max_radps),
            (end(om), -1.0, robot.yaw_rate_max_radps),
            (slack(k), -1.0, 0.0),
        ];
        // Speed and yaw rate change monotonically within a stage, so bounds
        // at its end hold at every step.
        for &(col, sign, bound) in &bounds {
            t.push(inequality_row, col, sign);
            b[inequality_row] = bound;
            inequality_row += 1;
        }

        // nᵀp ≥ nᵀc + clearance − s   ⇔   −nᵀp − s ≤ −(nᵀc + clearance)
        for (i, map) in maps.iter().enumerate() {
            for j in 0..m {
                let r = inequality_row;
                inequality_row += 1;
                let (normal, offset) = half_planes[(step + i) * m + j];
                b[r] = -(offset + clearance);
                if i + 1 == steps {
                    t.push(r, end(xx), -normal.x);
                    t.push(r, end(yy), -normal.y);
                } else {
                    let along = |a: Vec2| -normal.dot(&a);
                    b[r] += on_start(r, xx, -normal.x, t)
                        + on_start(r, yy, -normal.y, t)
                        + on_start(r, v, along(map.a_v), t)
                        + on_start(r, psi, along(map.a_psi), t)
                        + on_start(r, om, along(map.a_omega), t)
                        - along(map.c);
                    t.push(r, ua, along(map.a_accel));
                    t.push(r, ualpha, along(map.a_yaw_accel));
                }
                t.push(r, slack(k), -1.0);
            }
        }
        step += steps;
    }
}

impl Controller for MpcController {
    fn reset(&mut self, _world: &World, _state: &RobotState) {
        self.inputs.clear();
        self.plan.clear();
        self.stats = ControlStats::default();
    }

    fn control(&mut self, world: &World, state: &RobotState, reference: Vec2) -> Input {
        let started = Instant::now();
        // Solve around the preferred guess; if the plan needs slack (the
        // linearisation thinks contact is unavoidable), try the other guess
        // and keep the plan with less violation.
        let shapes = self.relevant_shapes(world, state);
        let mut solved: Option<(Vec<Input>, f64)> = None;
        for mut guess in self.initial_guesses(world, state, reference) {
            let mut attempt = None;
            for _ in 0..self.cfg.sqp_iterations {
                let nominal = self.rollout(state, &guess);
                match self.solve_once(world, state, &nominal, &shapes, reference) {
                    Some((inputs, slack)) => {
                        guess = inputs.clone();
                        attempt = Some((inputs, slack));
                    }
                    None => break,
                }
            }
            if let Some(a) = attempt {
                if solved.as_ref().is_none_or(|b| a.1 < b.1) {
                    solved = Some(a);
                }
            }
            if solved
                .as_ref()
                .is_some_and(|b| b.1 <= self.cfg.slack_tolerance_m)
            {
                break;
            }
        }
        let solved = solved
            .map(|(inputs, _)| self.refine_first_step(world, state, &shapes, reference, inputs));
        self.stats.solves += 1;
        let input = match solved {
            Some(inputs) => {
                self.plan = self
                    .rollout(state, &inputs)
                    .iter()
                    .map(|s| s.position)
                    .collect();
                self.inputs = inputs;
                self.inputs[0]
            }
            None => {
                self.stats.fallbacks += 1;
                if self.inputs.len() > 1 {
                    // The rest of the previous plan, one step further on.
                    self.inputs.remove(0);
                    self.plan = self
                        .rollout(state, &self.inputs)
                        .iter()
                        .map(|s| s.position)
                        .collect();
                    self.inputs[0]
                } else {
                    self.inputs.clear();
                    self.plan.clear();
                    braking_input(&self.robot, state)
                }
            }
        };
        self.stats.solve_time_s += started.elapsed().as_secs_f64();
        input.clipped(&self.robot)
    }

    fn plan(&self) -> &[Vec2] {
        &self.plan
    }

    fn stats(&self) -> ControlStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::WorldConfig;
    use crate::geometry::ConvexPolygon;
    use crate::robot;

    /// Rows times z minus b, per row, from the pushed triplets.
    fn residuals(t: &Triplets, b: &[f64], z: &[f64]) -> Vec<f64> {
        let mut r: Vec<f64> = b.iter().map(|v| -v).collect();
        for ((&row, &col), &v) in t.rows.iter().zip(&t.cols).zip(&t.values) {
            r[row] += v * z[col];
        }
        r
    }

    #[test]
    fn stage_rows_are_exact_along_the_nominal_trajectory() {
        // Linearised at the true trajectory of the held inputs, the model's
        // rows must hold exactly: dynamics at stage ends, positions at every
        // step (the inner steps' rows go through the position maps).
        let robot = RobotConfig::default();
        for stage_steps in [vec![1; 15], vec![1, 2, 3, 4, 5], vec![5, 5, 5]] {
            let cfg = MpcConfig {
                stage_steps: stage_steps.clone(),
                ..MpcConfig::default()
            };
            let x0 = RobotState {
                position: Vec2::new(1.0, -2.0),
                heading: 0.3,
                speed: 0.8,
                yaw_rate: -0.4,
            };
            let n = stage_steps.len();
            let phase = |k: usize| std::f64::consts::PI * k as f64 / n as f64;
            let stage_inputs: Vec<Input> = (0..n)
                .map(|k| Input {
                    accel: 0.5 * phase(k).cos(),
                    yaw_accel: 1.5 * (2.0 * phase(k)).sin(),
                })
                .collect();
            let inputs: Vec<Input> = stage_steps
                .iter()
                .zip(&stage_inputs)
                .flat_map(|(&l, &u)| std::iter::repeat_n(u, l))
                .collect();
            let mut s = x0;
            let nominal: Vec<RobotState> = inputs
                .iter()
                .map(|&u| {
                    s = robot::step(&robot, &s, u);
                    s
                })
                .collect();
            assert!(nominal.iter().all(|s| s.speed > 0.0 && s.speed < 2.0));
            let normal = Vec2::new(0.6, 0.8);
            let half_planes = vec![(normal, -3.0); 15];
            let rows = n * (STAGE_EQ + STAGE_BOUNDS) + 15;
            let mut t = Triplets {
                rows: vec![],
                cols: vec![],
                values: vec![],
            };
            let mut b = vec![0.0; rows];
            assemble_constraints(&cfg, &robot, &x0, &nominal, &half_planes, 1, &mut t, &mut b);
            let mut z = vec![0.0; n * STAGE_VARS];
            let mut end = 0;
            for (k, &l) in stage_steps.iter().enumerate() {
                end += l;
                let e = &nominal[end - 1];
                z[input_var(k) + ACCEL] = stage_inputs[k].accel;
                z[input_var(k) + YAW_ACCEL] = stage_inputs[k].yaw_accel;
                let state = [e.position.x, e.position.y, e.heading, e.speed, e.yaw_rate];
                z[state_var(k)..state_var(k) + STATES].copy_from_slice(&state);
            }
            let r = residuals(&t, &b, &z);
            for (row, res) in r[..n * STAGE_EQ].iter().enumerate() {
                assert!(
                    res.abs() < 1e-9,
                    "{stage_steps:?}: dynamics row {row} off by {res}"
                );
            }
            // Collision rows: −nᵀp_t − s + (nᵀc + clearance) with s = 0, in step order.
            let clearance = robot.radius_m + cfg.safety_margin_m;
            let collision: Vec<f64> = (0..n)
                .flat_map(|k| {
                    let first =
                        n * STAGE_EQ + k * STAGE_BOUNDS + stage_steps[..k].iter().sum::<usize>();
                    let start = first + STAGE_BOUNDS;
                    r[start..start + stage_steps[k]].to_vec()
                })
                .collect();
            for (step, (res, s)) in collision.iter().zip(&nominal).enumerate() {
                let expected = -normal.dot(&s.position) - 3.0 + clearance;
                assert!(
                    (res - expected).abs() < 1e-9,
                    "{stage_steps:?}: collision row of step {step}: {res} vs {expected}"
                );
            }
        }
    }

    #[test]
    fn only_shapes_within_reach_of_the_horizon_get_rows() {
        let mpc = MpcController::new(MpcConfig::default(), RobotConfig::default()).unwrap();
        // Reach: 2 m/s × 1.5 s + 0.5 m radius + 0.05 m margin + 1 m = 4.55 m.
        let near = ConvexPolygon::rectangle(Vec2::new(4.0, 0.0), 1.0, 1.0, 0.0);
        let far = ConvexPolygon::rectangle(Vec2::new(0.0, 5.5), 1.0, 1.0, 0.0);
        let world = World::new(&WorldConfig::default(), vec![near, far]);
        let at = |x: f64, y: f64| RobotState::at_rest(Vec2::new(x, y), 0.0);
        // In the middle: the near block (3.5 m away) only; the far one is
        // 5 m away and every wall 9.8 m.
        assert_eq!(mpc.relevant_shapes(&world, &at(0.0, 0.0)), vec![0]);
        // Just inside the reach of the far block's face, 4.5 m away.
        assert_eq!(mpc.relevant_shapes(&world, &at(0.0, 0.5)), vec![0, 1]);
        // In a corner: two walls, nearest first, and no more than four shapes.
        let corner = mpc.relevant_shapes(&world, &at(-9.0, -8.5));
        assert_eq!(corner.len(), 2);
        assert_eq!(world.shapes().len(), 6);
        let crowded: Vec<ConvexPolygon> = (0..6)
            .map(|i| ConvexPolygon::rectangle(Vec2::new(-3.0 + i as f64, 2.0), 0.5, 0.5, 0.0))
            .collect();
        let world = World::new(&WorldConfig::default(), crowded);
        assert_eq!(mpc.relevant_shapes(&world, &at(0.0, 0.0)).len(), 4);
    }
}
