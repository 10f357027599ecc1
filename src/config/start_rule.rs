//! How a team's starts are placed.

use serde::{Deserialize, Serialize};

/// How a team's starts are placed (robot 0's is the map's start either way).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartRule {
    /// Each teammate where a single robot could start.
    Scattered,
    /// Every teammate within `team.depot_radius_m` of robot 0's start.
    Depot,
}

impl StartRule {
    /// Its name in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            StartRule::Scattered => "scattered",
            StartRule::Depot => "depot",
        }
    }
}
