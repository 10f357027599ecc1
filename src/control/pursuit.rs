//! A pure-pursuit style controller with no obstacle avoidance at all. It
//! exists for tests that need a controller that does exactly what it is
//! told (driving into a wall, for instance), not for experiments.

use super::{ControlStats, Controller, Teammate};
use crate::config::{PursuitConfig, RobotConfig};
use crate::geometry::Vec2;
use crate::robot::{Input, RobotState};
use crate::world::World;

pub struct PursuitController {
    gains: PursuitConfig,
    robot: RobotConfig,
}

impl PursuitController {
    pub fn new(gains: PursuitConfig, robot: RobotConfig) -> Self {
        Self { gains, robot }
    }

    /// Turn towards the reference and drive at a speed that shrinks with the
    /// distance and the heading error.
    pub fn control_towards(&self, state: &RobotState, reference: Vec2) -> Input {
        let d = reference - state.position;
        let error = state.bearing_to(reference);
        let r = &self.robot;
        let yaw_rate = (self.gains.heading_gain_per_s * error)
            .clamp(-r.yaw_rate_max_radps, r.yaw_rate_max_radps);
        let speed =
            (self.gains.speed_gain_per_s * d.norm()).min(r.speed_max_mps) * error.cos().max(0.0);
        Input {
            accel: (speed - state.speed) / r.dt_s,
            yaw_accel: (yaw_rate - state.yaw_rate) / r.dt_s,
        }
        .clipped(r)
    }
}

impl Controller for PursuitController {
    fn reset(&mut self, _world: &World, _state: &RobotState) {}

    /// Pure pursuit sees neither obstacles nor teammates.
    fn control(
        &mut self,
        _world: &World,
        state: &RobotState,
        reference: Vec2,
        _teammates: &[Teammate<'_>],
    ) -> Input {
        self.control_towards(state, reference)
    }

    fn plan(&self) -> &[Vec2] {
        &[]
    }

    fn stats(&self) -> ControlStats {
        ControlStats::default()
    }
}
