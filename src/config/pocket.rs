//! The pocket generator's settings (`[world.pocket]` of a scenario): random
//! maps whose robot starts in a walled pocket with one exit.

use serde::{Deserialize, Serialize};

use super::{check, Invalid};

/// A pocket in a corner of the paper's square world: two walls close off a
/// rectangle against the world's walls, with one exit the robot passes and
/// windows it does not, through which the sensor sees out. As on the hand-made
/// `scenarios/maps/pocket.toml`, the view out draws a planner that looks
/// for nearby information to the windows; only one that plans paths finds
/// the exit. Lengths are m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PocketConfig {
    /// The pocket's inner width and height, each uniform in [min, max], m
    /// (from the world walls' inner faces to the pocket walls').
    pub side_min_m: f64,
    pub side_max_m: f64,
    /// Thickness of the pocket's walls, m.
    pub wall_thickness_m: f64,
    /// Width of the exit, uniform in [min, max], m: more than the robot's
    /// diameter plus the controller's margins.
    pub exit_width_min_m: f64,
    pub exit_width_max_m: f64,
    /// Windows in the pocket's walls: uniform count in 0..=max.
    pub windows_max: usize,
    /// Width of a window, uniform in [min, max], m: less than the robot's
    /// diameter, so that only the sensor passes.
    pub window_width_min_m: f64,
    pub window_width_max_m: f64,
    /// Gaps (the exit and windows) keep at least this much wall between
    /// each other and from the walls' ends, m.
    pub gap_spacing_m: f64,
    /// The robot starts at least this far from the pocket's walls, in the
    /// half of the pocket away from the exit, m.
    pub start_margin_m: f64,
}

impl Default for PocketConfig {
    fn default() -> Self {
        Self {
            side_min_m: 6.0,
            side_max_m: 10.0,
            wall_thickness_m: 0.4,
            exit_width_min_m: 1.2,
            exit_width_max_m: 1.4,
            windows_max: 4,
            window_width_min_m: 0.5,
            window_width_max_m: 0.9,
            gap_spacing_m: 0.5,
            start_margin_m: 1.0,
        }
    }
}

impl PocketConfig {
    /// Checks the settings against the world's free half-width `inner_m`
    /// and the robot's `radius_m`.
    pub fn validate(&self, inner_m: f64, radius_m: f64) -> Result<(), Invalid> {
        check::positive("world.pocket.side_min_m", self.side_min_m)?;
        check::ordered("world.pocket.side_max_m", self.side_min_m, self.side_max_m)?;
        check::positive("world.pocket.wall_thickness_m", self.wall_thickness_m)?;
        if self.side_max_m + self.wall_thickness_m >= 2.0 * inner_m {
            return Err(Invalid::new(
                "world.pocket.side_max_m",
                format!(
                    "with the wall, the pocket must fit inside the world's walls ({} m)",
                    2.0 * inner_m
                ),
            ));
        }
        check::positive("world.pocket.exit_width_min_m", self.exit_width_min_m)?;
        check::ordered(
            "world.pocket.exit_width_max_m",
            self.exit_width_min_m,
            self.exit_width_max_m,
        )?;
        if self.exit_width_min_m <= 2.0 * radius_m {
            return Err(Invalid::new(
                "world.pocket.exit_width_min_m",
                format!(
                    "is {} m; the robot ({} m across) must pass the exit",
                    self.exit_width_min_m,
                    2.0 * radius_m
                ),
            ));
        }
        check::positive("world.pocket.window_width_min_m", self.window_width_min_m)?;
        check::ordered(
            "world.pocket.window_width_max_m",
            self.window_width_min_m,
            self.window_width_max_m,
        )?;
        if self.window_width_max_m >= 2.0 * radius_m {
            return Err(Invalid::new(
                "world.pocket.window_width_max_m",
                format!(
                    "is {} m; a window must be narrower than the robot ({} m across)",
                    self.window_width_max_m,
                    2.0 * radius_m
                ),
            ));
        }
        check::count("world.pocket.windows_max", self.windows_max, 0, 16)?;
        check::non_negative("world.pocket.gap_spacing_m", self.gap_spacing_m)?;
        check::non_negative("world.pocket.start_margin_m", self.start_margin_m)?;
        if 2.0 * self.start_margin_m >= self.side_min_m / 2.0 {
            return Err(Invalid::new(
                "world.pocket.start_margin_m",
                "leaves no room for the start in the pocket's half away from the exit: lower it or raise side_min_m",
            ));
        }
        Ok(())
    }
}
