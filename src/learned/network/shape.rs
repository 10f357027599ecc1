//! The observation a network is built for, and the packing of one
//! [`PolicyObservation`] into the network's map channels.

use anyhow::bail;

use super::config::NetworkConfig;
use crate::config::ExperimentConfig;
use crate::observation::{ActionGrid, MapExtras, MapFrame, MapLayout, PolicyObservation};

/// Sizes of the observation the network is built for: map sides from the
/// experiment, map channels and frame from the network.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObservationShape {
    /// Cells per side of the maps the network sees: the belief lattice's
    /// side in the world frame, 2·side − 1 in the robot frame.
    pub map_side: i64,
    /// 2 (entropy, robot cell or world mask) or 3 (and the obstacle map),
    /// plus the extras'.
    pub map_channels: i64,
    /// Cells per side of the egocentric obstacle grid.
    pub local_side: i64,
    /// Cells per side of the belief lattice the observation's maps cover.
    pub belief_side: i64,
    pub map_frame: MapFrame,
    /// Whether the obstacle map is a channel.
    pub obstacle_channel: bool,
    /// The channels beyond the paper's.
    pub extras: MapExtras,
    /// The points of a categorical actor, whose feasibility the observation carries.
    pub action_grid: Option<ActionGrid>,
}

impl ObservationShape {
    pub fn of(config: &ExperimentConfig, network: &NetworkConfig) -> Self {
        let belief_side = config.world.belief_side() as i64;
        Self {
            map_side: match network.map_frame {
                MapFrame::World => belief_side,
                MapFrame::Robot => 2 * belief_side - 1,
            },
            map_channels: network.layout().channels() as i64,
            local_side: config.episode.local_grid_cells as i64,
            belief_side,
            map_frame: network.map_frame,
            obstacle_channel: network.obstacle_map,
            extras: network.map_extras(),
            action_grid: network.action_grid(),
        }
    }

    /// How the maps are laid out as channels.
    pub fn layout(&self) -> MapLayout {
        MapLayout {
            frame: self.map_frame,
            obstacle_channel: self.obstacle_channel,
            extras: self.extras,
        }
    }

    /// Points of the action grid (0 without one).
    pub fn action_points(&self) -> usize {
        self.action_grid.map_or(0, |g| g.points())
    }

    /// Refuses an observation whose maps do not have these sides.
    pub fn check(&self, obs: &PolicyObservation) -> anyhow::Result<()> {
        let m = (self.belief_side * self.belief_side) as usize;
        let l = (self.local_side * self.local_side) as usize;
        if [obs.entropy.len(), obs.position.len(), obs.blocked.len()]
            .iter()
            .any(|&cells| cells != m)
            || obs.local_grid.len() != l
            || obs.extra_maps.len() != self.extras.channels() * m
        {
            bail!(
                "observation has maps of {}, {}, {} and {} cells and {} extra values; the network expects {m}, {m}, {m} and {l} cells and {} ({} extra channels)",
                obs.entropy.len(),
                obs.position.len(),
                obs.blocked.len(),
                obs.local_grid.len(),
                obs.extra_maps.len(),
                self.extras.channels() * m,
                self.extras.channels(),
            );
        }
        match (&obs.feasible_actions, self.action_grid) {
            (None, None) => {}
            (Some(f), Some(_)) if f.len() == self.action_points() => {}
            (Some(f), _) => bail!(
                "observation has the feasibility of {} action points; the network's action grid has {}",
                f.len(),
                self.action_points()
            ),
            (None, Some(_)) => bail!(
                "observation has no action-grid feasibility; the network's grid head has {} points",
                self.action_points()
            ),
        }
        if self.map_frame == MapFrame::Robot && obs.robot_cell.is_none() {
            bail!("observation has the robot outside the belief lattice; robot-frame maps need its cell");
        }
        Ok(())
    }

    /// Appends the map channels of `obs` in this shape's frame (after [`Self::check`]).
    pub(super) fn push_maps(
        &self,
        obs: &PolicyObservation,
        out: &mut Vec<f32>,
    ) -> anyhow::Result<()> {
        if self.map_frame == MapFrame::Robot && obs.robot_cell.is_none() {
            bail!("observation has the robot outside the belief lattice; robot-frame maps need its cell");
        }
        let layout = self.layout();
        let belief_side = self.belief_side as usize;
        let start = out.len();
        out.resize(start + layout.len(belief_side), 0.0);
        layout.write(obs, belief_side, &mut out[start..]);
        Ok(())
    }
}
