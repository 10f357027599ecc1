//! The MPC's quadratic program as Clarabel sees it: the layout of its
//! variables, the cost, the solver settings, and one problem per row count
//! whose sparsity pattern is fixed at construction so that a solve only
//! updates values.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolution, DefaultSolver, IPSolver,
    NonnegativeConeT, SupportedConeT, ZeroConeT,
};

use super::constraints::assemble_constraints;
use crate::config::{MpcConfig, RobotConfig};
use crate::geometry::Vec2;
use crate::robot::RobotState;

pub(super) const INPUTS: usize = 2;
pub(super) const STATES: usize = 5;
/// Offsets of the state variables within a stage's state x_{k+1}.
pub(super) const X: usize = 0;
pub(super) const Y: usize = 1;
pub(super) const HEADING: usize = 2;
pub(super) const SPEED: usize = 3;
pub(super) const YAW_RATE: usize = 4;
/// Offsets of the inputs within a stage's input.
pub(super) const ACCEL: usize = 0;
pub(super) const YAW_ACCEL: usize = 1;
/// Variables per stage: input, next state, slack.
pub(super) const STAGE_VARS: usize = INPUTS + STATES + 1;
/// Equality rows per stage: one per state.
pub(super) const STAGE_EQ: usize = STATES;
/// Input and state bound rows per stage, plus the slack's sign: the
/// length of the bounds table in `assemble_constraints`, which the compiler checks.
pub(super) const STAGE_BOUNDS: usize = 2 * INPUTS + 2 * 2 + 1;

pub(super) fn input_var(k: usize) -> usize {
    k * STAGE_VARS
}

/// Index of the first variable of the state x_{k+1} (offsets [`X`] … [`YAW_RATE`]).
pub(super) fn state_var(k: usize) -> usize {
    k * STAGE_VARS + INPUTS
}

pub(super) fn slack(k: usize) -> usize {
    k * STAGE_VARS + INPUTS + STATES
}

/// One entry of a fixed sparsity pattern, filled in the same order every time.
pub(super) struct Triplets {
    pub(super) rows: Vec<usize>,
    pub(super) cols: Vec<usize>,
    pub(super) values: Vec<f64>,
}

impl Triplets {
    pub(super) fn new() -> Self {
        Self {
            rows: vec![],
            cols: vec![],
            values: vec![],
        }
    }

    fn clear(&mut self) {
        self.rows.clear();
        self.cols.clear();
        self.values.clear();
    }

    pub(super) fn push(&mut self, row: usize, col: usize, value: f64) {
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

/// A constraint row that never binds: placeholder values for setting up a pattern.
const DUMMY_HALF_PLANE: (Vec2, f64) = (Vec2::new(0.0, 0.0), -1e6);

/// The QP of one step with `rows` half-plane rows per stage. Its sparsity
/// pattern never changes, so Clarabel is set up once and only its values
/// are updated before each solve.
pub(super) struct StepQp {
    rows: usize,
    solver: DefaultSolver<f64>,
    a: CscLayout,
    p: CscMatrix<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    triplets: Triplets,
}

impl StepQp {
    pub(super) fn new(cfg: &MpcConfig, robot: &RobotConfig, rows: usize) -> anyhow::Result<Self> {
        let n = cfg.stage_steps.len();
        let vars = n * STAGE_VARS;
        let total_rows = n * (STAGE_EQ + STAGE_BOUNDS) + cfg.horizon_steps * rows;
        let mut triplets = Triplets::new();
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
            &vec![robot.speed_max_mps; n],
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

    /// Fills in the values of the QP linearised around `nominal` from
    /// `state`, with `half_planes` as `assemble_constraints` takes them and
    /// the terminal cost towards `reference`, and solves it. Returns
    /// Clarabel's solution and its interior-point iterations.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn solve(
        &mut self,
        cfg: &MpcConfig,
        robot: &RobotConfig,
        state: &RobotState,
        nominal: &[RobotState],
        half_planes: &[(Vec2, f64)],
        speed_caps: &[f64],
        reference: Vec2,
    ) -> (&DefaultSolution<f64>, u32) {
        let n = cfg.stage_steps.len();
        self.triplets.clear();
        assemble_constraints(
            cfg,
            robot,
            state,
            nominal,
            half_planes,
            self.rows,
            speed_caps,
            &mut self.triplets,
            &mut self.b,
        );
        self.a.scatter(&self.triplets);

        let w = terminal_weight(cfg, state.position, reference);
        let scale = cfg.objective_scale;
        self.p = objective_matrix(cfg, n, w);
        self.q.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..n {
            self.q[slack(k)] = scale * cfg.slack_weight;
        }
        self.q[state_var(n - 1) + X] = -2.0 * scale * w * reference.x;
        self.q[state_var(n - 1) + Y] = -2.0 * scale * w * reference.y;

        // The sparsity pattern and sizes are fixed when the problem is
        // built, so an update can only fail on a bug here.
        const FIXED: &str = "the MPC's problem data keep the sizes and pattern of construction";
        self.solver.update_P(&self.p.nzval).expect(FIXED);
        self.solver.update_q(&self.q).expect(FIXED);
        self.solver.update_A(&self.a.matrix.nzval).expect(FIXED);
        self.solver.update_b(&self.b).expect(FIXED);
        self.solver.solve();
        (&self.solver.solution, self.solver.info.iterations)
    }
}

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
