//! When the expert takes over under HG-DAgger: a stalled or circling robot.

use std::collections::VecDeque;

use super::config::TakeoverConfig;
use crate::geometry::Vec2;

/// Who drives a policy step under takeover.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Driver {
    Policy,
    /// The expert; `stall_start` on the first step of a takeover.
    Expert {
        stall_start: bool,
    },
}

/// Decides, with takeover, who drives: the expert once the robot made less
/// than the stall distance over the stall window (or, with `revisit`, came
/// back to an earlier position), for the takeover's number of policy steps;
/// the policy otherwise.
#[derive(Debug, Default)]
pub(super) struct StallWatch {
    /// Robot positions at the starts of the latest policy steps.
    recent: VecDeque<Vec2>,
    /// Policy steps the expert still drives.
    expert_drives_for: usize,
}

impl StallWatch {
    /// Who drives the policy step that starts at `position`.
    pub(super) fn driver(&mut self, takeover: &TakeoverConfig, position: Vec2) -> Driver {
        let memory = takeover
            .revisit
            .as_ref()
            .map_or(0, |r| r.within_steps)
            .max(takeover.stall_window_steps);
        self.recent.push_back(position);
        if self.recent.len() > memory + 1 {
            self.recent.pop_front();
        }
        // The position `back` policy steps before this one.
        let before = |back: usize| {
            let n = self.recent.len();
            (back < n).then(|| self.recent[n - 1 - back])
        };
        let stalled = before(takeover.stall_window_steps)
            .is_some_and(|p| (position - p).norm() < takeover.stall_distance_m);
        let revisited = takeover.revisit.as_ref().is_some_and(|r| {
            (r.after_steps..=r.within_steps)
                .filter_map(before)
                .any(|p| (position - p).norm() < r.distance_m)
        });
        let stall_start = self.expert_drives_for == 0 && (stalled || revisited);
        if stall_start {
            self.expert_drives_for = takeover.expert_steps;
        }
        if self.expert_drives_for == 0 {
            return Driver::Policy;
        }
        self.expert_drives_for -= 1;
        // Progress is measured afresh once the policy drives again.
        if self.expert_drives_for == 0 {
            self.recent.clear();
        }
        Driver::Expert { stall_start }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learned::train::config::RevisitConfig;

    #[test]
    fn the_expert_takes_over_a_stalled_robot_for_its_steps() {
        let t = TakeoverConfig {
            stall_window_steps: 3,
            stall_distance_m: 1.0,
            expert_steps: 2,
            expert_weight: 5.0,
            revisit: None,
        };
        let mut watch = StallWatch::default();
        let at = |x: f64| Vec2::new(x, 0.0);
        // Moving 0.5 m per step: 1.5 m over the window, never a stall.
        assert!((0..10).all(|i| watch.driver(&t, at(0.5 * i as f64)) == Driver::Policy));
        // Stopped at 5 m: the window still reaches back to 3.5 m, then 4 m,
        // then 4.5 m (0.5 m < 1 m): the expert drives that step and the
        // next, then progress is measured afresh.
        let stopped: Vec<Driver> = (0..8).map(|_| watch.driver(&t, at(5.0))).collect();
        let (p, start, then) = (
            Driver::Policy,
            Driver::Expert { stall_start: true },
            Driver::Expert { stall_start: false },
        );
        assert_eq!(stopped, [p, p, start, then, p, p, p, start]);
    }

    #[test]
    fn the_expert_takes_over_a_robot_that_circles() {
        let t = TakeoverConfig {
            stall_window_steps: 3,
            stall_distance_m: 1.0,
            expert_steps: 2,
            expert_weight: 5.0,
            revisit: Some(RevisitConfig {
                after_steps: 6,
                within_steps: 30,
                distance_m: 0.5,
            }),
        };
        // A circle of 10 steps of about 1.9 m: never stalled, but back at
        // the start after 10 steps.
        let on_circle = |i: usize| {
            let a = std::f64::consts::TAU * i as f64 / 10.0;
            Vec2::new(3.0 * a.cos(), 3.0 * a.sin())
        };
        let mut watch = StallWatch::default();
        let drivers: Vec<Driver> = (0..14).map(|i| watch.driver(&t, on_circle(i))).collect();
        let (p, start, then) = (
            Driver::Policy,
            Driver::Expert { stall_start: true },
            Driver::Expert { stall_start: false },
        );
        assert_eq!(drivers[..10], [p; 10]);
        assert_eq!(drivers[10..], [start, then, p, p]);
        // A straight run is never a revisit.
        let mut watch = StallWatch::default();
        assert!((0..40).all(|i| watch.driver(&t, Vec2::new(0.5 * i as f64, 0.0)) == p));
    }
}
