//! The shared model-predictive controller (paper Sec. III-B), solved with
//! Clarabel as a convex QP around the shifted previous plan (real-time
//! iteration; more QP iterations per step are a config value).
//!
//! Decision variables, stage k = 0..N−1: the input u_k = [u_a, u_α], the
//! next state x_{k+1} = [x, y, ψ, v, ω] and a collision slack s_{k+1} ≥ 0.
//! Speed, yaw rate and heading are linear in the inputs; the position
//! update p_{k+1} = p_k + T v_{k+1}[cos ψ_{k+1}, sin ψ_{k+1}] is linearised
//! at the nominal (v̄, ψ̄) of the shifted plan. Each stage keeps the robot
//! disc on the free side of the half-plane through the closest point of
//! each of the nearest obstacles (paper eq. 3), softened by the slack.
//!
//! The sparsity pattern never changes, so the solver is built once and
//! only its values are updated before each solve.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT,
    SolverStatus, SupportedConeT, ZeroConeT,
};

use super::{ControlStats, Controller, PursuitConfig, PursuitController};
use crate::config::{MpcConfig, RobotConfig};
use crate::geometry::Vec2;
use crate::robot::{self, braking_input, Input, RobotState};
use crate::world::World;

const INPUTS: usize = 2;
const STATES: usize = 5;
/// Variables per stage: input, next state, slack.
const STAGE_VARS: usize = INPUTS + STATES + 1;
/// Equality rows per stage: one per state.
const STAGE_EQ: usize = STATES;
/// Input and state bound rows per stage, plus the slack's sign.
const STAGE_BOUNDS: usize = 9;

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

/// The MPC controller. Build it once; [`Controller::reset`] prepares it for an episode.
pub struct MpcController {
    cfg: MpcConfig,
    robot: RobotConfig,
    solver: DefaultSolver<f64>,
    a: CscLayout,
    p: CscMatrix<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    triplets: Triplets,
    /// Inputs of the latest plan, u_0..u_{N−1}.
    inputs: Vec<Input>,
    /// Positions of the latest plan, p_1..p_N.
    plan: Vec<Vec2>,
    stats: ControlStats,
}

impl MpcController {
    pub fn new(cfg: MpcConfig, robot: RobotConfig) -> anyhow::Result<Self> {
        let n = cfg.horizon_steps;
        let vars = n * STAGE_VARS;
        let rows = n * (STAGE_EQ + STAGE_BOUNDS + cfg.constrained_obstacles);
        let mut triplets = Triplets {
            rows: vec![],
            cols: vec![],
            values: vec![],
        };
        let mut b = vec![0.0; rows];
        let state = RobotState::at_rest(Vec2::zeros(), 0.0);
        let nominal = vec![state; n];
        let dummy = vec![DUMMY_HALF_PLANE; n * cfg.constrained_obstacles];
        assemble_constraints(
            &cfg,
            &robot,
            &state,
            &nominal,
            &dummy,
            &mut triplets,
            &mut b,
        );
        let a = CscLayout::new(rows, vars, &triplets);
        let p = objective_matrix(&cfg, n, 1.0);
        let q = vec![0.0; vars];
        let cones: Vec<SupportedConeT<f64>> = vec![
            ZeroConeT(n * STAGE_EQ),
            NonnegativeConeT(rows - n * STAGE_EQ),
        ];
        let solver = DefaultSolver::new(&p, &q, &a.matrix, &b, &cones, settings(&cfg))
            .map_err(|e| anyhow::anyhow!("cannot set up the MPC problem: {e:?}"))?;
        Ok(Self {
            cfg,
            robot,
            solver,
            a,
            p,
            q,
            b,
            triplets,
            inputs: Vec::new(),
            plan: Vec::new(),
            stats: ControlStats::default(),
        })
    }

    /// One QP around `nominal`; returns the inputs and the total collision
    /// slack (m), or `None` if Clarabel did not solve it.
    fn solve_once(
        &mut self,
        world: &World,
        state: &RobotState,
        nominal: &[RobotState],
        reference: Vec2,
    ) -> Option<(Vec<Input>, f64)> {
        let n = self.cfg.horizon_steps;
        let m = self.cfg.constrained_obstacles;
        let mut half_planes = Vec::with_capacity(n * m);
        // Per shape, the last nominal point outside it (the robot to start with).
        let mut last_outside = vec![state.position; world.shapes().len()];
        for s in nominal {
            let nearest = world.nearest_shapes(s.position, m);
            for j in 0..m {
                half_planes.push(nearest.get(j).map_or(DUMMY_HALF_PLANE, |&(k, _)| {
                    let shape = &world.shapes()[k];
                    // A nominal point inside an obstacle says little about
                    // which side to pass it on: take the face where the
                    // nominal path went in.
                    let anchor = if shape.contains(s.position) {
                        last_outside[k]
                    } else {
                        s.position
                    };
                    let h = shape.separating_half_plane(anchor);
                    (h.normal, h.normal.dot(&h.point))
                }));
            }
            for (k, shape) in world.shapes().iter().enumerate() {
                if !shape.contains(s.position) {
                    last_outside[k] = s.position;
                }
            }
        }
        self.triplets.clear();
        assemble_constraints(
            &self.cfg,
            &self.robot,
            state,
            nominal,
            &half_planes,
            &mut self.triplets,
            &mut self.b,
        );
        self.a.scatter(&self.triplets);

        let w = terminal_weight(&self.cfg, state.position, reference);
        self.p = objective_matrix(&self.cfg, n, w);
        self.q.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..n {
            self.q[slack(k)] = self.cfg.slack_weight;
        }
        self.q[pos_x(n - 1)] = -2.0 * w * reference.x;
        self.q[pos_x(n - 1) + 1] = -2.0 * w * reference.y;

        let updated = self.solver.update_P(&self.p.nzval).is_ok()
            && self.solver.update_q(&self.q).is_ok()
            && self.solver.update_A(&self.a.matrix.nzval).is_ok()
            && self.solver.update_b(&self.b).is_ok();
        if !updated {
            return None;
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        if !matches!(
            sol.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ) {
            return None;
        }
        let z = &sol.x;
        let inputs: Vec<Input> = (0..n)
            .map(|k| Input {
                accel: z[k * STAGE_VARS],
                yaw_accel: z[k * STAGE_VARS + 1],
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
        let pursuit = PursuitController::new(PursuitConfig::default(), self.robot.clone());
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
    fn shifted_inputs(&self) -> Vec<Input> {
        let n = self.cfg.horizon_steps;
        let mut u: Vec<Input> = self.inputs.iter().skip(1).copied().collect();
        let last = u.last().copied().unwrap_or_default();
        u.resize(n, last);
        u
    }
}

/// A constraint row that never binds, for stages with fewer shapes than rows.
const DUMMY_HALF_PLANE: (Vec2, f64) = (Vec2::new(0.0, 0.0), -1e6);

fn settings(cfg: &MpcConfig) -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .max_iter(cfg.max_solver_iterations)
        .tol_gap_abs(cfg.solver_tolerance)
        .tol_gap_rel(cfg.solver_tolerance)
        .tol_feas(cfg.solver_tolerance)
        // A control step needs far less than the default refinement accuracy.
        .iterative_refinement_reltol(1e-10)
        .iterative_refinement_max_iter(3)
        .build()
        .expect("valid Clarabel settings")
}

fn input_var(k: usize) -> usize {
    k * STAGE_VARS
}

/// Index of x in the state x_{k+1}; y, ψ, v, ω follow.
fn pos_x(k: usize) -> usize {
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
fn objective_matrix(cfg: &MpcConfig, n: usize, w: f64) -> CscMatrix<f64> {
    let vars = n * STAGE_VARS;
    let mut diag = vec![0.0; vars];
    for k in 0..n {
        diag[input_var(k)] = 2.0 * cfg.accel_weight;
        diag[input_var(k) + 1] = 2.0 * cfg.yaw_accel_weight;
        diag[pos_x(k) + 4] = 2.0 * cfg.yaw_rate_weight;
        diag[slack(k)] = 2.0 * cfg.slack_weight_quadratic;
    }
    diag[pos_x(n - 1)] += 2.0 * w;
    diag[pos_x(n - 1) + 1] += 2.0 * w;
    // Keep every diagonal entry in the pattern, zero or not.
    let colptr = (0..=vars).collect();
    let rowval = (0..vars).collect();
    CscMatrix::new(vars, vars, colptr, rowval, diag)
}

/// Pushes the constraint matrix in a fixed order and writes the right-hand side.
/// `half_planes[k·M + j]` is (n, nᵀc) of obstacle j at stage k.
fn assemble_constraints(
    cfg: &MpcConfig,
    robot: &RobotConfig,
    x0: &RobotState,
    nominal: &[RobotState],
    half_planes: &[(Vec2, f64)],
    t: &mut Triplets,
    b: &mut [f64],
) {
    let n = cfg.horizon_steps;
    let m = cfg.constrained_obstacles;
    let dt = robot.dt_s;
    let (xx, yy, psi, v, om) = (0, 1, 2, 3, 4);
    for (k, nom) in nominal.iter().enumerate().take(n) {
        let row = k * STAGE_EQ;
        let next = |i: usize| pos_x(k) + i;
        let prev = |i: usize| (k > 0).then(|| pos_x(k - 1) + i);
        let x0v = [
            x0.position.x,
            x0.position.y,
            x0.heading,
            x0.speed,
            x0.yaw_rate,
        ];
        // Each row: next − prev − (…) = b, with prev moved to b at k = 0.
        let link = |r: usize, i: usize, t: &mut Triplets| {
            t.push(r, next(i), 1.0);
            match prev(i) {
                Some(c) => {
                    t.push(r, c, -1.0);
                    0.0
                }
                None => x0v[i],
            }
        };
        let (sn, cs) = nom.heading.sin_cos();
        let vn = nom.speed;
        b[row] = link(row, v, t);
        t.push(row, input_var(k), -dt);
        b[row + 1] = link(row + 1, om, t);
        t.push(row + 1, input_var(k) + 1, -dt);
        b[row + 2] = link(row + 2, psi, t);
        t.push(row + 2, next(om), -dt);
        b[row + 3] = link(row + 3, xx, t) + dt * vn * sn * nom.heading;
        t.push(row + 3, next(v), -dt * cs);
        t.push(row + 3, next(psi), dt * vn * sn);
        b[row + 4] = link(row + 4, yy, t) - dt * vn * cs * nom.heading;
        t.push(row + 4, next(v), -dt * sn);
        t.push(row + 4, next(psi), -dt * vn * cs);
    }
    let base = n * STAGE_EQ;
    let per_stage = STAGE_BOUNDS + m;
    for k in 0..n {
        let row = base + k * per_stage;
        let bounds = [
            (input_var(k), 1.0, robot.accel_max_mps2),
            (input_var(k), -1.0, robot.accel_max_mps2),
            (input_var(k) + 1, 1.0, robot.yaw_accel_max_radps2),
            (input_var(k) + 1, -1.0, robot.yaw_accel_max_radps2),
            (pos_x(k) + v, 1.0, robot.speed_max_mps),
            (pos_x(k) + v, -1.0, -robot.speed_min_mps),
            (pos_x(k) + om, 1.0, robot.yaw_rate_max_radps),
            (pos_x(k) + om, -1.0, robot.yaw_rate_max_radps),
            (slack(k), -1.0, 0.0),
        ];
        for (i, &(col, sign, bound)) in bounds.iter().enumerate() {
            t.push(row + i, col, sign);
            b[row + i] = bound;
        }
        let clearance = robot.radius_m + cfg.safety_margin_m;
        for j in 0..m {
            let r = row + STAGE_BOUNDS + j;
            let (normal, offset) = half_planes[k * m + j];
            // nᵀp ≥ nᵀc + clearance − s   ⇔   −nᵀp − s ≤ −(nᵀc + clearance)
            t.push(r, pos_x(k) + xx, -normal.x);
            t.push(r, pos_x(k) + yy, -normal.y);
            t.push(r, slack(k), -1.0);
            b[r] = -(offset + clearance);
        }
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
        let mut solved: Option<(Vec<Input>, f64)> = None;
        for mut guess in self.initial_guesses(world, state, reference) {
            let mut attempt = None;
            for _ in 0..self.cfg.sqp_iterations {
                let nominal = self.rollout(state, &guess);
                match self.solve_once(world, state, &nominal, reference) {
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
        let solved = solved.map(|(inputs, _)| inputs);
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
