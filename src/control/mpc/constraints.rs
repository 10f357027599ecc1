//! The MPC's constraint rows: the move-blocked dynamics linearised around
//! the nominal trajectory, the input and state bounds, and the softened
//! half-plane collision rows at every step of the horizon.

use super::qp::{
    input_var, slack, state_var, Triplets, ACCEL, HEADING, SPEED, STAGE_BOUNDS, STAGE_EQ, STATES,
    X, Y, YAW_ACCEL, YAW_RATE,
};
use crate::config::{MpcConfig, RobotConfig};
use crate::geometry::Vec2;
use crate::robot::RobotState;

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

/// Where a stage's start state (x, y, ψ, v, ω) comes from in its rows.
enum StageStart {
    /// The previous stage's end-state variables, from this index on.
    Variables(usize),
    /// The measured state x0 (first stage): constants, moved to the right-hand side.
    Measured([f64; STATES]),
}

impl StageStart {
    /// Adds `coef · (start state)_i` to row `r`: an entry on the previous
    /// stage's end state, or for the first stage a constant moved to the
    /// right, which is returned for the caller to add to the row's b.
    fn add(&self, t: &mut Triplets, r: usize, i: usize, coef: f64) -> f64 {
        match self {
            Self::Variables(first) => {
                t.push(r, first + i, coef);
                0.0
            }
            Self::Measured(x0) => -coef * x0[i],
        }
    }
}

/// Stage k of the horizon as its rows see it.
struct Stage {
    k: usize,
    /// Steps L over which the stage's input is held.
    steps: usize,
    start: StageStart,
    /// The position after each of its steps, as maps of the start state and input.
    maps: Vec<PositionMap>,
}

impl Stage {
    /// Stage k, whose steps have the nominal states `nominal`.
    fn new(k: usize, x0: &RobotState, nominal: &[RobotState], dt: f64) -> Self {
        let start = if k > 0 {
            StageStart::Variables(state_var(k - 1))
        } else {
            StageStart::Measured([
                x0.position.x,
                x0.position.y,
                x0.heading,
                x0.speed,
                x0.yaw_rate,
            ])
        };
        let mut maps = Vec::with_capacity(nominal.len());
        let mut map = PositionMap::default();
        for (i, nom) in nominal.iter().enumerate() {
            map.add_step(i + 1, nom, dt);
            maps.push(map);
        }
        Self {
            k,
            steps: nominal.len(),
            start,
            maps,
        }
    }

    /// Index of the end-state variable with offset `i`.
    fn end(&self, i: usize) -> usize {
        state_var(self.k) + i
    }

    /// Indices of the stage's two input variables, u_a and u_α.
    fn inputs(&self) -> (usize, usize) {
        (input_var(self.k) + ACCEL, input_var(self.k) + YAW_ACCEL)
    }

    /// The five equality rows of the end state, each end − start − (…) = b.
    fn dynamics_rows(&self, dt: f64, t: &mut Triplets, b: &mut [f64]) {
        let (xx, yy, psi, v, om) = (X, Y, HEADING, SPEED, YAW_RATE);
        let row = self.k * STAGE_EQ;
        let (ua, ualpha) = self.inputs();
        let start = &self.start;
        let l = self.steps as f64;
        let map = self.maps[self.steps - 1];

        t.push(row, self.end(v), 1.0);
        b[row] = start.add(t, row, v, -1.0);
        t.push(row, ua, -l * dt);

        t.push(row + 1, self.end(om), 1.0);
        b[row + 1] = start.add(t, row + 1, om, -1.0);
        t.push(row + 1, ualpha, -l * dt);

        t.push(row + 2, self.end(psi), 1.0);
        b[row + 2] = start.add(t, row + 2, psi, -1.0) + start.add(t, row + 2, om, -l * dt);
        t.push(row + 2, ualpha, -l * (l + 1.0) / 2.0 * dt * dt);

        for (r, axis, pos) in [(row + 3, 0, xx), (row + 4, 1, yy)] {
            t.push(r, self.end(pos), 1.0);
            b[r] = start.add(t, r, pos, -1.0)
                + start.add(t, r, v, -map.a_v[axis])
                + start.add(t, r, psi, -map.a_psi[axis])
                + start.add(t, r, om, -map.a_omega[axis])
                + map.c[axis];
            t.push(r, ua, -map.a_accel[axis]);
            t.push(r, ualpha, -map.a_yaw_accel[axis]);
        }
    }

    /// The input, speed (at most `speed_cap`) and yaw-rate bounds and the
    /// slack's sign, from row `*row` on, which is advanced past them.
    fn bound_rows(
        &self,
        robot: &RobotConfig,
        speed_cap: f64,
        row: &mut usize,
        t: &mut Triplets,
        b: &mut [f64],
    ) {
        let (ua, ualpha) = self.inputs();
        let (v, om) = (self.end(SPEED), self.end(YAW_RATE));
        let bounds: [(usize, f64, f64); STAGE_BOUNDS] = [
            (ua, 1.0, robot.accel_max_mps2),
            (ua, -1.0, robot.accel_max_mps2),
            (ualpha, 1.0, robot.yaw_accel_max_radps2),
            (ualpha, -1.0, robot.yaw_accel_max_radps2),
            (v, 1.0, speed_cap),
            (v, -1.0, -robot.speed_min_mps),
            (om, 1.0, robot.yaw_rate_max_radps),
            (om, -1.0, robot.yaw_rate_max_radps),
            (slack(self.k), -1.0, 0.0),
        ];
        // Speed and yaw rate change monotonically within a stage, so bounds
        // at its end hold at every step.
        for &(col, sign, bound) in &bounds {
            t.push(*row, col, sign);
            b[*row] = bound;
            *row += 1;
        }
    }

    /// The collision rows of each of the stage's steps, from row `*row` on,
    /// which is advanced past them: nᵀp ≥ nᵀc + clearance − s, written as
    /// −nᵀp − s ≤ −(nᵀc + clearance). `half_planes[i·m + j]` is (n, nᵀc) of
    /// shape j at the stage's step i. An inner step's position goes through
    /// its position map, the last step's is the end-state variables.
    fn collision_rows(
        &self,
        half_planes: &[(Vec2, f64)],
        m: usize,
        clearance: f64,
        row: &mut usize,
        t: &mut Triplets,
        b: &mut [f64],
    ) {
        let (xx, yy, psi, v, om) = (X, Y, HEADING, SPEED, YAW_RATE);
        let (ua, ualpha) = self.inputs();
        let start = &self.start;
        for (i, map) in self.maps.iter().enumerate() {
            for j in 0..m {
                let r = *row;
                *row += 1;
                let (normal, offset) = half_planes[i * m + j];
                b[r] = -(offset + clearance);
                if i + 1 == self.steps {
                    t.push(r, self.end(xx), -normal.x);
                    t.push(r, self.end(yy), -normal.y);
                } else {
                    let along = |a: Vec2| -normal.dot(&a);
                    b[r] += start.add(t, r, xx, -normal.x)
                        + start.add(t, r, yy, -normal.y)
                        + start.add(t, r, v, along(map.a_v))
                        + start.add(t, r, psi, along(map.a_psi))
                        + start.add(t, r, om, along(map.a_omega))
                        - along(map.c);
                    t.push(r, ua, along(map.a_accel));
                    t.push(r, ualpha, along(map.a_yaw_accel));
                }
                t.push(r, slack(self.k), -1.0);
            }
        }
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
/// step-by-step model exactly. `speed_caps` bounds each stage's end speed
/// (the top speed, or less near obstacles).
#[allow(clippy::too_many_arguments)]
pub(super) fn assemble_constraints(
    cfg: &MpcConfig,
    robot: &RobotConfig,
    x0: &RobotState,
    nominal: &[RobotState],
    half_planes: &[(Vec2, f64)],
    m: usize,
    speed_caps: &[f64],
    t: &mut Triplets,
    b: &mut [f64],
) {
    let n = cfg.stage_steps.len();
    let clearance = robot.radius_m + cfg.safety_margin_m;
    // Inequality rows follow the equalities: per stage, its bounds, then
    // the collision rows of each of its steps.
    let mut inequality_row = n * STAGE_EQ;
    let mut step = 0;
    for (k, &steps) in cfg.stage_steps.iter().enumerate() {
        let stage = Stage::new(k, x0, &nominal[step..step + steps], robot.dt_s);
        stage.dynamics_rows(robot.dt_s, t, b);
        stage.bound_rows(robot, speed_caps[k], &mut inequality_row, t, b);
        stage.collision_rows(
            &half_planes[step * m..(step + steps) * m],
            m,
            clearance,
            &mut inequality_row,
            t,
            b,
        );
        step += steps;
    }
}

#[cfg(test)]
mod tests {
    use super::super::qp::STAGE_VARS;
    use super::*;
    use crate::robot::{self, Input};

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
            let mut t = Triplets::new();
            let mut b = vec![0.0; rows];
            let caps = vec![robot.speed_max_mps; n];
            assemble_constraints(
                &cfg,
                &robot,
                &x0,
                &nominal,
                &half_planes,
                1,
                &caps,
                &mut t,
                &mut b,
            );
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
}
