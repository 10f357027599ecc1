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
//! Teammates are discs moving along their latest plans (shifted by the
//! step that has passed): at every step of the horizon the robot stays on
//! the far side of the half-plane through teammate j's predicted disc,
//! facing the robot's nominal position at that step, `teammate_margin_m`
//! away, softened by the same slack (the linearised form of Brito et al.
//! 2019 and of the original authors' MPC with other agents). Those rows
//! are scaled by `teammate_row_weight` so that, when a teammate and an
//! obstacle leave no room, the teammate's margin gives way first. Only teammates that either robot could
//! reach within the horizon get rows.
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
//! Measured (docs/performance.md, "MPC"): on the same
//! replayed states the default is ≈ 2× faster than one stage per step,
//! which itself is ≈ 1.7× faster than four rows per stage with iterative
//! refinement, and the cost scaling gives another 1.2–1.35×; what is left
//! is Clarabel's LDL factorisation and triangular solves (half the samples
//! in perf). Looser tolerances, fewer or no equilibration passes, fewer
//! stages and a condensed QP (states eliminated) gained too little or cost
//! safety and were not kept.
//!
//! This file is the controller (guesses, solves, fallbacks); `qp.rs` holds
//! the variable layout, the cost and the Clarabel problem of each row
//! count, `constraints.rs` the rows.

use clarabel::solver::SolverStatus;

use super::{ControlStats, Controller, PursuitController, Teammate};
use crate::clock::CallTimer;
use crate::config::{ExperimentConfig, MpcConfig, RobotConfig, MAX_ROBOTS};
use crate::geometry::Vec2;
use crate::robot::{self, braking_input, Input, RobotState};
use crate::world::World;

mod constraints;
mod qp;

/// Each stage's top speed, m/s; on the stack for the default five stages,
/// since every solve makes one.
type SpeedCaps = smallvec::SmallVec<[f64; 8]>;

use qp::{input_var, slack, StepQp, ACCEL, YAW_ACCEL};

/// The MPC controller. Build it once; [`Controller::reset`] prepares it for an episode.
pub struct MpcController {
    cfg: MpcConfig,
    robot: RobotConfig,
    /// `qps[m]` has m half-plane rows per step, m = 0..=`constrained_obstacles`
    /// shapes plus up to `MAX_ROBOTS − 1` teammates: shapes and teammates
    /// the robot cannot reach within the horizon get no rows, since every
    /// row costs interior-point work whether it binds or not. The counts
    /// beyond the shapes' are set up when a team first needs them.
    qps: Vec<Option<StepQp>>,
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
        let mut qps = (0..=cfg.constrained_obstacles)
            .map(|m| StepQp::new(&cfg, &robot, m).map(Some))
            .collect::<anyhow::Result<Vec<_>>>()?;
        qps.resize_with(cfg.constrained_obstacles + MAX_ROBOTS, || None);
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

    /// The teammates that can matter within the horizon: those the two
    /// robots together could close the distance to, at top speed, before
    /// it ends (plus both radii, the margin and the reach margin).
    fn relevant_teammates<'t>(
        &self,
        state: &RobotState,
        teammates: &[Teammate<'t>],
    ) -> Vec<Teammate<'t>> {
        let horizon_s = self.cfg.horizon_steps as f64 * self.robot.dt_s;
        let reach = 2.0 * self.robot.speed_max_mps * horizon_s
            + self.robot.radius_m
            + self.cfg.teammate_margin_m
            + self.cfg.constraint_reach_margin_m;
        teammates
            .iter()
            .filter(|t| (t.position - state.position).norm() <= reach + t.radius_m)
            .copied()
            .collect()
    }

    /// One QP around `nominal` with rows for the `shapes` and the
    /// `teammates`; returns the inputs and the total collision slack (m),
    /// or `None` if Clarabel did not solve it.
    fn solve_once(
        &mut self,
        world: &World,
        state: &RobotState,
        nominal: &[RobotState],
        keep_clear: &KeepClear<'_>,
        reference: Vec2,
    ) -> Option<(Vec<Input>, f64)> {
        let n = self.cfg.stage_steps.len();
        let shapes = &keep_clear.shapes;
        let shape_planes = shape_half_planes(world, state, nominal, shapes);
        let kept = if self.cfg.drop_shadowed_shapes {
            unshadowed(world, shapes, &shape_planes, nominal.len())
        } else {
            vec![true; shapes.len()]
        };
        let m = kept.iter().filter(|&&k| k).count() + keep_clear.teammates.len();
        let mut half_planes = Vec::with_capacity(nominal.len() * m);
        let w = self.cfg.teammate_row_weight;
        let (radius, teammate_margin) = (self.robot.radius_m, self.cfg.teammate_margin_m);
        let clearance = radius + self.cfg.safety_margin_m;
        for (step, s) in nominal.iter().enumerate() {
            let planes = &shape_planes[step * shapes.len()..(step + 1) * shapes.len()];
            half_planes.extend(
                planes
                    .iter()
                    .zip(&kept)
                    .filter(|(_, &k)| k)
                    .map(|(h, _)| *h),
            );
            for t in &keep_clear.teammates {
                let centre = t.predicted(step + 1);
                // Facing the nominal position; from the robot now if the
                // two coincide, and along x if those do too.
                let away = [s.position - centre, state.position - centre]
                    .into_iter()
                    .find(|d| d.norm() > 1e-9)
                    .map_or(Vec2::new(1.0, 0.0), |d| d.normalize());
                // w·(n·p) ≥ w·(n·c + r_j + r + teammate margin) − s, given
                // as the rows take them: a normal and an offset to which
                // the obstacles' clearance r + safety margin is added.
                let keep = away.dot(&centre) + t.radius_m + radius + teammate_margin;
                half_planes.push((w * away, w * keep - clearance));
            }
        }
        if self.qps[m].is_none() {
            self.qps[m] = StepQp::new(&self.cfg, &self.robot, m).ok();
        }
        let speed_caps = self.speed_caps(world, state, nominal, &keep_clear.teammates);
        let (sol, iterations) = self.qps[m].as_mut()?.solve(
            &self.cfg,
            &self.robot,
            state,
            nominal,
            &half_planes,
            &speed_caps,
            reference,
        );
        self.stats.qp_solves += 1;
        self.stats.solver_iterations += iterations as usize;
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

    /// Each stage's top speed: with `mpc.braking_deceleration_mps2` b > 0,
    /// one from which the robot can stop within its nominal clearance d
    /// (the least over the stage's steps, less the robot radius and the
    /// safety margin), √(2 b d); towards each teammate with a braking
    /// deceleration b_j > 0 ([`Teammate::braking_mps2`]) that it closes in
    /// on, one from which it stops within half their predicted gap g (the
    /// least over the stage's steps, less both radii and the teammate
    /// margin, when less than the gap now), √(b_j g); never
    /// below what braking from the current speed at full deceleration can
    /// reach by the stage's end (the QP stays feasible), nor above the top
    /// speed. Without either, the top speed.
    fn speed_caps(
        &self,
        world: &World,
        state: &RobotState,
        nominal: &[RobotState],
        teammates: &[Teammate<'_>],
    ) -> SpeedCaps {
        let top = self.robot.speed_max_mps;
        let b = self.cfg.braking_deceleration_mps2;
        let braking_for: Vec<&Teammate<'_>> =
            teammates.iter().filter(|t| t.braking_mps2 > 0.0).collect();
        if b <= 0.0 && braking_for.is_empty() {
            return SpeedCaps::from_elem(top, self.cfg.stage_steps.len());
        }
        let clearance = self.robot.radius_m + self.cfg.safety_margin_m;
        let mut end = 0;
        self.cfg
            .stage_steps
            .iter()
            .map(|&steps| {
                let stage = end..end + steps;
                let mut cap = top;
                if b > 0.0 {
                    let d = nominal[stage.clone()]
                        .iter()
                        .map(|s| world.distance_to_obstacles(s.position) - clearance)
                        .fold(f64::INFINITY, f64::min)
                        .max(0.0);
                    cap = cap.min((2.0 * b * d).sqrt());
                }
                for t in &braking_for {
                    let apart = t.radius_m + self.robot.radius_m + self.cfg.teammate_margin_m;
                    let gap = stage
                        .clone()
                        .map(|k| (nominal[k].position - t.predicted(k + 1)).norm() - apart)
                        .fold(f64::INFINITY, f64::min);
                    // Only while closing in: robots passing side by side
                    // or parting keep their speed.
                    if gap < (state.position - t.position).norm() - apart {
                        // √(2 b_j · g/2): its half of the gap.
                        cap = cap.min((t.braking_mps2 * gap.max(0.0)).sqrt());
                    }
                }
                end += steps;
                let reachable =
                    state.speed - self.robot.accel_max_mps2 * self.robot.dt_s * end as f64;
                cap.max(reachable).min(top)
            })
            .collect()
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
        keep_clear: &KeepClear<'_>,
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
            match self.solve_once(world, state, &nominal, keep_clear, reference) {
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

impl Controller for MpcController {
    fn reset(&mut self, _world: &World, _state: &RobotState) {
        self.inputs.clear();
        self.plan.clear();
        self.stats = ControlStats::default();
    }

    fn control(
        &mut self,
        world: &World,
        state: &RobotState,
        reference: Vec2,
        teammates: &[Teammate<'_>],
    ) -> Input {
        let started = CallTimer::start();
        // Solve around the preferred guess; if the plan needs slack (the
        // linearisation thinks contact is unavoidable), try the other guess
        // and keep the plan with less violation.
        let keep_clear = KeepClear {
            shapes: self.relevant_shapes(world, state),
            teammates: self.relevant_teammates(state, teammates),
        };
        let mut solved: Option<(Vec<Input>, f64)> = None;
        for mut guess in self.initial_guesses(world, state, reference) {
            let mut attempt = None;
            for _ in 0..self.cfg.sqp_iterations {
                let nominal = self.rollout(state, &guess);
                match self.solve_once(world, state, &nominal, &keep_clear, reference) {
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
        let solved = solved.map(|(inputs, _)| {
            self.refine_first_step(world, state, &keep_clear, reference, inputs)
        });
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
        self.stats.solve_time_s += started.elapsed_s();
        input.clipped(&self.robot)
    }

    fn plan(&self) -> &[Vec2] {
        &self.plan
    }

    fn stats(&self) -> ControlStats {
        self.stats
    }
}

/// The separating half-plane (n, nᵀc) of each shape at each nominal step,
/// step-major: entry `step · shapes.len() + j` is shape `shapes[j]`'s at
/// `nominal[step]`.
fn shape_half_planes(
    world: &World,
    state: &RobotState,
    nominal: &[RobotState],
    shapes: &[usize],
) -> Vec<(Vec2, f64)> {
    let mut planes = Vec::with_capacity(nominal.len() * shapes.len());
    // Per shape, the last nominal point outside it (the robot to start with).
    let mut last_outside = vec![state.position; shapes.len()];
    for s in nominal {
        for (j, &k) in shapes.iter().enumerate() {
            let shape = &world.shapes()[k];
            // A nominal point inside an obstacle says little about which
            // side to pass it on: take the face where the nominal path went in.
            let anchor = if shape.contains(s.position) {
                last_outside[j]
            } else {
                last_outside[j] = s.position;
                s.position
            };
            let h = shape.separating_half_plane(anchor);
            planes.push((h.normal, h.normal.dot(&h.point)));
        }
    }
    planes
}

/// Which of the `shapes` (nearest first) keep their rows: a shape is
/// dropped when at every step some nearer kept shape's half-plane
/// nᵀp ≥ nᵀc has the whole of it on the far side. The kept row
/// nᵀp ≥ nᵀc + clearance − s then holds the robot at least clearance − s
/// from every point of the dropped shape, which is all its own row would.
fn unshadowed(world: &World, shapes: &[usize], planes: &[(Vec2, f64)], steps: usize) -> Vec<bool> {
    /// Rounding allowance for vertices on the plane itself (collinear wall pieces), m.
    const ON_PLANE_M: f64 = 1e-9;
    let m = shapes.len();
    let mut kept = vec![true; m];
    for j in 1..m {
        let vertices = world.shapes()[shapes[j]].vertices();
        let behind = |(n, c): (Vec2, f64)| vertices.iter().all(|v| n.dot(v) <= c + ON_PLANE_M);
        kept[j] = !(0..steps).all(|step| (0..j).any(|i| kept[i] && behind(planes[step * m + i])));
    }
    kept
}

/// What a step's QPs keep the robot clear of.
struct KeepClear<'t> {
    /// Indices of the world's shapes, nearest first.
    shapes: Vec<usize>,
    teammates: Vec<Teammate<'t>>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::WorldConfig;
    use crate::geometry::ConvexPolygon;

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

    /// A robot at the origin at top speed along x, and a nominal path on
    /// at 0.2 m a step over the 15 steps of the horizon.
    fn at_top_speed_along_x(robot: &RobotConfig) -> (RobotState, Vec<RobotState>) {
        let state = RobotState {
            speed: robot.speed_max_mps,
            ..RobotState::at_rest(Vec2::new(0.0, 0.0), 0.0)
        };
        let nominal = (1..=15)
            .map(|i| RobotState {
                position: Vec2::new(0.2 * i as f64, 0.0),
                ..state
            })
            .collect();
        (state, nominal)
    }

    #[test]
    fn near_obstacles_the_speed_is_one_the_robot_can_stop_from() {
        let robot = RobotConfig::default();
        let block = ConvexPolygon::rectangle(Vec2::new(3.0, 0.0), 1.0, 4.0, 0.0);
        let world = World::new(&WorldConfig::default(), vec![block]);
        // At top speed towards the block's face at x = 2.5, along the x axis.
        let (state, nominal) = at_top_speed_along_x(&robot);
        let paper = MpcController::new(MpcConfig::default(), robot.clone()).unwrap();
        assert!(paper
            .speed_caps(&world, &state, &nominal, &[])
            .iter()
            .all(|&v| v == robot.speed_max_mps));
        let b = 2.0;
        let cfg = MpcConfig {
            braking_deceleration_mps2: b,
            ..MpcConfig::default()
        };
        let mpc = MpcController::new(cfg.clone(), robot.clone()).unwrap();
        let caps = mpc.speed_caps(&world, &state, &nominal, &[]);
        let clearance = robot.radius_m + cfg.safety_margin_m;
        let mut end = 0;
        for (k, &steps) in cfg.stage_steps.iter().enumerate() {
            end += steps;
            let d = (2.5 - 0.2 * end as f64 - clearance).max(0.0);
            let floor = robot.speed_max_mps - robot.accel_max_mps2 * robot.dt_s * end as f64;
            let want = (2.0 * b * d).sqrt().max(floor).min(robot.speed_max_mps);
            assert!(
                (caps[k] - want).abs() < 1e-9,
                "stage {k}: {} vs {want}",
                caps[k]
            );
        }
        // The bound tightens towards the block, never below what braking reaches.
        assert!(caps.windows(2).all(|w| w[1] <= w[0]));
        assert!(caps[4] < robot.speed_max_mps);
    }

    #[test]
    fn closing_in_on_a_teammate_it_brakes_for_the_speed_is_one_it_stops_from_in_half_the_gap() {
        let robot = RobotConfig::default();
        let cfg = MpcConfig::default();
        let world = World::new(&WorldConfig::default(), vec![]);
        let mpc = MpcController::new(cfg.clone(), robot.clone()).unwrap();
        // At top speed along x towards a teammate standing 3 m ahead.
        let (state, nominal) = at_top_speed_along_x(&robot);
        let ahead = [Vec2::new(3.0, 0.0)];
        let teammate = |braking_mps2| Teammate {
            position: ahead[0],
            plan: &ahead,
            radius_m: robot.radius_m,
            braking_mps2,
        };
        let trusted = mpc.speed_caps(&world, &state, &nominal, &[teammate(0.0)]);
        assert!(trusted.iter().all(|&v| v == robot.speed_max_mps));
        let b = robot.accel_max_mps2;
        let caps = mpc.speed_caps(&world, &state, &nominal, &[teammate(b)]);
        let apart = 2.0 * robot.radius_m + cfg.teammate_margin_m;
        let mut end = 0;
        for (k, &steps) in cfg.stage_steps.iter().enumerate() {
            end += steps;
            let gap = ((3.0 - 0.2 * end as f64).abs() - apart).max(0.0);
            let floor = robot.speed_max_mps - robot.accel_max_mps2 * robot.dt_s * end as f64;
            let want = (2.0 * b * gap / 2.0)
                .sqrt()
                .max(floor)
                .min(robot.speed_max_mps);
            assert!(
                (caps[k] - want).abs() < 1e-9,
                "stage {k}: {} vs {want}",
                caps[k]
            );
        }
        assert!(caps[4] < robot.speed_max_mps);
        // One just behind, which it drives away from, does not slow it.
        let behind = [Vec2::new(-1.5, 0.0)];
        let parting = Teammate {
            plan: &behind,
            position: behind[0],
            ..teammate(b)
        };
        let caps = mpc.speed_caps(&world, &state, &nominal, &[parting]);
        assert!(caps.iter().all(|&v| v == robot.speed_max_mps));
    }

    #[test]
    fn a_shape_hidden_behind_a_nearer_one_at_every_step_gets_no_rows() {
        // A wall along y = 1 in two collinear pieces, a table behind it, and
        // a box off to the side of the robot's path along the x axis.
        let wall_near = ConvexPolygon::rectangle(Vec2::new(0.0, 1.1), 2.0, 0.2, 0.0);
        let wall_far = ConvexPolygon::rectangle(Vec2::new(2.0, 1.1), 2.0, 0.2, 0.0);
        let behind = ConvexPolygon::rectangle(Vec2::new(0.5, 2.0), 0.6, 0.6, 0.0);
        let beside = ConvexPolygon::rectangle(Vec2::new(4.0, -1.0), 0.6, 0.6, 0.0);
        let past_the_end = ConvexPolygon::rectangle(Vec2::new(1.8, 1.6), 0.6, 0.6, 0.0);
        let world = World::new(
            &WorldConfig::default(),
            vec![wall_near, wall_far, behind, beside, past_the_end],
        );
        let state = RobotState::at_rest(Vec2::new(0.0, 0.0), 0.0);
        let nominal: Vec<RobotState> = (1..=15)
            .map(|i| RobotState::at_rest(Vec2::new(0.05 * i as f64, 0.0), 0.0))
            .collect();
        let shapes = [0, 1, 2, 3];
        let planes = shape_half_planes(&world, &state, &nominal, &shapes);
        // Along the wall the nearer piece's face hides its collinear
        // neighbour and the table; the box beside the path is seen.
        assert_eq!(
            unshadowed(&world, &shapes, &planes, nominal.len()),
            vec![true, false, false, true]
        );
        // Hidden at some steps only is not hidden: a shelf past the end of
        // the near piece is behind its face from x < 1 but in the open from
        // the far end of a path to x = 3.
        let past: Vec<RobotState> = (1..=15)
            .map(|i| RobotState::at_rest(Vec2::new(0.2 * i as f64, 0.0), 0.0))
            .collect();
        let planes = shape_half_planes(&world, &state, &past[..3], &[0, 4]);
        assert_eq!(unshadowed(&world, &[0, 4], &planes, 3), vec![true, false]);
        let planes = shape_half_planes(&world, &state, &past, &[0, 4]);
        assert_eq!(
            unshadowed(&world, &[0, 4], &planes, past.len()),
            vec![true, true]
        );
        // The nearest shape always keeps its rows, collinear twins included.
        let planes = shape_half_planes(&world, &state, &nominal, &[1, 0]);
        assert!(unshadowed(&world, &[1, 0], &planes, nominal.len())[0]);
    }
}
