//! The robot: a disc with second-order unicycle dynamics.

use serde::Serialize;

use crate::config::RobotConfig;
use crate::geometry::Vec2;

/// Robot state in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RobotState {
    /// Centre of the disc, m.
    pub position: Vec2,
    /// Heading, rad, counter-clockwise from +x (not wrapped: it stays continuous).
    pub heading: f64,
    /// Forward speed, m/s.
    pub speed: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
}

impl RobotState {
    /// At rest at `position` facing `heading`.
    pub fn at_rest(position: Vec2, heading: f64) -> Self {
        Self {
            position,
            heading,
            speed: 0.0,
            yaw_rate: 0.0,
        }
    }

    /// The angle from the heading to the direction of `point`, rad, in
    /// [−π, π): positive to the left.
    pub fn bearing_to(&self, point: Vec2) -> f64 {
        let d = point - self.position;
        (d.y.atan2(d.x) - self.heading + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI
    }
}

/// Control input.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Input {
    /// Forward acceleration u_a, m/s².
    pub accel: f64,
    /// Angular acceleration u_α, rad/s².
    pub yaw_accel: f64,
}

impl Input {
    /// The input clipped to the robot's bounds.
    pub fn clipped(self, robot: &RobotConfig) -> Input {
        Input {
            accel: self
                .accel
                .clamp(-robot.accel_max_mps2, robot.accel_max_mps2),
            yaw_accel: self
                .yaw_accel
                .clamp(-robot.yaw_accel_max_radps2, robot.yaw_accel_max_radps2),
        }
    }
}

/// One Euler step of `robot.dt_s`: inputs are clipped to their bounds, speed
/// and yaw rate are updated and clipped first, then heading, then position
/// with the new speed and heading (the original code's order).
pub fn step(robot: &RobotConfig, state: &RobotState, input: Input) -> RobotState {
    let u = input.clipped(robot);
    let dt = robot.dt_s;
    let speed = (state.speed + u.accel * dt).clamp(robot.speed_min_mps, robot.speed_max_mps);
    let yaw_rate = (state.yaw_rate + u.yaw_accel * dt)
        .clamp(-robot.yaw_rate_max_radps, robot.yaw_rate_max_radps);
    let heading = state.heading + yaw_rate * dt;
    let position = state.position + speed * dt * Vec2::new(heading.cos(), heading.sin());
    RobotState {
        position,
        heading,
        speed,
        yaw_rate,
    }
}

/// The input that brings speed and yaw rate towards zero as fast as the bounds allow.
pub fn braking_input(robot: &RobotConfig, state: &RobotState) -> Input {
    Input {
        accel: -state.speed / robot.dt_s,
        yaw_accel: -state.yaw_rate / robot.dt_s,
    }
    .clipped(robot)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn dynamics_respect_bounds() {
        let cfg = RobotConfig::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut s = RobotState::at_rest(Vec2::zeros(), 0.0);
        for _ in 0..5000 {
            let u = Input {
                accel: rng.random_range(-10.0..10.0),
                yaw_accel: rng.random_range(-10.0..10.0),
            };
            let n = step(&cfg, &s, u);
            assert!((0.0..=2.0).contains(&n.speed));
            assert!(n.yaw_rate.abs() <= 3.0);
            assert!((n.speed - s.speed).abs() <= 2.0 * 0.1 + 1e-12);
            assert!((n.yaw_rate - s.yaw_rate).abs() <= 3.0 * 0.1 + 1e-12);
            assert!(((n.position - s.position).norm() - n.speed * 0.1).abs() < 1e-12);
            s = n;
        }
    }

    #[test]
    fn step_order_uses_new_speed_and_heading() {
        let cfg = RobotConfig::default();
        let s = RobotState::at_rest(Vec2::zeros(), 0.0);
        let n = step(
            &cfg,
            &s,
            Input {
                accel: 2.0,
                yaw_accel: 3.0,
            },
        );
        assert!((n.speed - 0.2).abs() < 1e-12);
        assert!((n.yaw_rate - 0.3).abs() < 1e-12);
        assert!((n.heading - 0.03).abs() < 1e-12);
        assert!((n.position - 0.02 * Vec2::new(0.03f64.cos(), 0.03f64.sin())).norm() < 1e-12);
    }

    #[test]
    fn braking_stops() {
        let cfg = RobotConfig::default();
        let mut s = RobotState {
            speed: 2.0,
            yaw_rate: -3.0,
            ..RobotState::at_rest(Vec2::zeros(), 1.0)
        };
        for _ in 0..10 {
            s = step(&cfg, &s, braking_input(&cfg, &s));
        }
        assert!(s.speed.abs() < 1e-12 && s.yaw_rate.abs() < 1e-12);
    }
}
