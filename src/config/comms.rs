//! How the robots of a team talk: `[team.comms]`.

use serde::{Deserialize, Serialize};

use super::{check, Invalid};

/// The channel between a team's robots (docs/teams.md, "The channel").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommsConfig {
    /// `perfect` (the default): one belief for the team, every intent and
    /// plan message heard at once. `radio`: a belief per robot and the
    /// messages below.
    pub model: CommsModel,
    /// Under `radio`, the distance over which two robots hear each other,
    /// centre to centre, m (`inf`: any).
    pub range_m: f64,
    /// Under `radio`, whether obstacles and walls cut the segment between
    /// two robots, so that they cannot hear each other through them.
    pub line_of_sight: bool,
    /// Under `radio`, decision periods between a message's sending and its
    /// arrival (0: within the period it was sent).
    pub latency_periods: usize,
    /// Under `radio`, the probability that a message is lost on a link,
    /// each message and link drawn on its own.
    pub loss: f64,
    /// Under `radio`, whether robots pass on what they hear in the same
    /// period (multi-hop over the links that stand), or only hear who
    /// they reach directly.
    pub relay: bool,
    /// Under `radio`, the distance within which a robot senses its
    /// teammates directly, without the radio (ranging through walls, as
    /// UWB does), for its controller to keep clear of them, m.
    pub sensing_range_m: f64,
    /// Under `radio`, how a robot's controller predicts a teammate it senses.
    pub sensed_teammates: SensedTeammates,
    /// Under `radio`, whether a robot's controller keeps, towards each
    /// teammate it senses, a speed from which it stops at full braking
    /// (`robot.accel_max_mps2`) within half their predicted gap, so that
    /// two robots stop short of each other however stale the decisions
    /// that sent them at each other.
    pub brake_for_sensed: bool,
}

/// How a controller predicts a teammate within `sensing_range_m`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensedTeammates {
    /// Along its latest MPC plan, which nearby robots share over a
    /// short-range link of their own, apart from the radio.
    Plan,
    /// On at its sensed speed and heading: nothing shared at all.
    ConstantVelocity,
}

/// Which channel the team has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommsModel {
    Perfect,
    Radio,
}

impl Default for CommsConfig {
    fn default() -> Self {
        Self {
            model: CommsModel::Perfect,
            range_m: f64::INFINITY,
            line_of_sight: false,
            latency_periods: 0,
            loss: 0.0,
            relay: false,
            sensing_range_m: 3.5,
            sensed_teammates: SensedTeammates::Plan,
            brake_for_sensed: true,
        }
    }
}

/// Most decision periods a message may take to arrive.
const MAX_LATENCY_PERIODS: usize = 1000;

impl CommsConfig {
    /// The ideal radio: every message arrives at once, but each robot keeps
    /// its own belief.
    pub fn radio() -> Self {
        Self {
            model: CommsModel::Radio,
            ..Self::default()
        }
    }

    /// Whether this is the team's one shared belief, which files omit.
    pub fn is_perfect(&self) -> bool {
        self.model == CommsModel::Perfect
    }

    /// Checks the settings; `stopping_m` is the distance in which a robot
    /// at top speed can stop, which two robots closing on each other must
    /// sense each other beyond.
    pub fn validate(&self, robot_radius_m: f64, stopping_m: f64) -> Result<(), Invalid> {
        if self.model == CommsModel::Perfect {
            let d = Self::default();
            let radio_keys = [
                ("team.comms.range_m", self.range_m != d.range_m),
                (
                    "team.comms.line_of_sight",
                    self.line_of_sight != d.line_of_sight,
                ),
                (
                    "team.comms.latency_periods",
                    self.latency_periods != d.latency_periods,
                ),
                ("team.comms.loss", self.loss != d.loss),
                ("team.comms.relay", self.relay != d.relay),
                (
                    "team.comms.sensing_range_m",
                    self.sensing_range_m != d.sensing_range_m,
                ),
                (
                    "team.comms.sensed_teammates",
                    self.sensed_teammates != d.sensed_teammates,
                ),
                (
                    "team.comms.brake_for_sensed",
                    self.brake_for_sensed != d.brake_for_sensed,
                ),
            ];
            if let Some((key, _)) = radio_keys.iter().find(|(_, set)| *set) {
                return Err(Invalid::new(
                    *key,
                    "applies to team.comms.model = \"radio\"; the perfect channel has no range, walls, latency or loss",
                ));
            }
        }
        if self.range_m.is_nan() || self.range_m <= 0.0 {
            return Err(Invalid::new(
                "team.comms.range_m",
                format!(
                    "must be positive (inf for any distance), got {}",
                    self.range_m
                ),
            ));
        }
        if !(0.0..=1.0).contains(&self.loss) {
            return Err(Invalid::new(
                "team.comms.loss",
                format!("must be a probability in [0, 1], got {}", self.loss),
            ));
        }
        check::count(
            "team.comms.latency_periods",
            self.latency_periods,
            0,
            MAX_LATENCY_PERIODS,
        )?;
        if self.model == CommsModel::Perfect {
            return Ok(());
        }
        check::positive("team.comms.sensing_range_m", self.sensing_range_m)?;
        // Two robots closing head-on at top speed need both stopping
        // distances and both radii between them when they first sense each other.
        let needed = 2.0 * (stopping_m + robot_radius_m);
        if self.sensing_range_m < needed {
            return Err(Invalid::new(
                "team.comms.sensing_range_m",
                format!(
                    "robots closing at top speed need to sense each other {needed} m apart (two stopping distances and two radii), got {} m",
                    self.sensing_range_m
                ),
            ));
        }
        Ok(())
    }
}
