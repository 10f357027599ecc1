//! The `[network]` settings of a recipe or a `learned.toml`: sizes, map
//! frame and the actor head, with their validation.

use serde::{Deserialize, Serialize};

use crate::config::{check, Invalid};
use crate::observation::{ActionGrid, MapExtras, MapFrame, MapLayout};

/// Sizes of the network. The shipped weights use the defaults; a weights
/// file is checked against these shapes before it is used.
///
/// In TOML the head is implied: `action_grid = { … }` gives the grid head,
/// its absence the Gaussian one, whose settings (`log_std_min`,
/// `log_std_max`, `initial_std_m`) are refused beside a grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "NetworkToml", into = "NetworkToml")]
pub struct NetworkConfig {
    /// Output channels of the three encoder convolutions.
    pub conv_channels: [i64; 3],
    /// Kernel sides of the three encoder convolutions, cells.
    pub conv_kernels: [i64; 3],
    /// Stride of every encoder convolution, cells.
    pub conv_stride: i64,
    /// Width of each encoder's code (the FC after the convolutions).
    pub latent: i64,
    /// Channels of the two hidden transposed convolutions of each decoder
    /// (kept small: the decoder only shapes the encoders).
    pub decoder_channels: [i64; 2],
    /// Widths of the two fully connected layers after the concatenation.
    pub hidden: [i64; 2],
    /// Width of the LSTM state (h and c each).
    pub lstm_hidden: i64,
    /// Whether the map encoder also sees the global obstacle map
    /// ([`crate::observation::PolicyObservation::blocked`]) as a third
    /// channel beside the paper's entropy and robot-cell maps.
    pub obstacle_map: bool,
    /// Where the maps are centred: the world (the paper) or the robot's cell.
    pub map_frame: MapFrame,
    /// A coarser scale of the maps, each of its cells this many cells of
    /// the maps per side (4: 4 m on the paper's 1 m lattice), as extra
    /// channels ([`crate::observation::context`]); `None` for the paper's
    /// single scale.
    pub context_cells: Option<usize>,
    /// Frontier's shortest path to its goal as a channel at every scale
    /// ([`crate::recommender::frontier::guide`]).
    pub frontier_path: bool,
    /// What the actor outputs.
    pub action_head: ActionHead,
}

/// The actor's head: the paper's Gaussian over δ, or a categorical over the
/// feasible points of a grid (a variant, RECORD.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActionHead {
    Gaussian(GaussianHead),
    Grid(ActionGrid),
}

/// Settings of the Gaussian head.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussianHead {
    /// Bounds of the actor's log standard deviation, ln m.
    pub log_std_min: f64,
    pub log_std_max: f64,
    /// Standard deviation of the action Gaussian at initialisation, m.
    pub initial_std_m: f64,
}

impl Default for GaussianHead {
    fn default() -> Self {
        Self {
            log_std_min: -3.0,
            log_std_max: 1.0,
            initial_std_m: 0.7,
        }
    }
}

impl Default for NetworkConfig {
    fn default() -> Self {
        Self {
            conv_channels: [64, 32, 8],
            conv_kernels: [5, 3, 3],
            conv_stride: 2,
            latent: 64,
            decoder_channels: [16, 16],
            hidden: [256, 256],
            lstm_hidden: 128,
            obstacle_map: false,
            map_frame: MapFrame::World,
            context_cells: None,
            frontier_path: false,
            action_head: ActionHead::Gaussian(GaussianHead::default()),
        }
    }
}

impl NetworkConfig {
    /// The grid of a categorical head; `None` for the Gaussian.
    pub fn action_grid(&self) -> Option<ActionGrid> {
        match self.action_head {
            ActionHead::Grid(grid) => Some(grid),
            ActionHead::Gaussian(_) => None,
        }
    }

    /// How the maps are laid out as the network's channels.
    pub fn layout(&self) -> MapLayout {
        MapLayout {
            frame: self.map_frame,
            obstacle_channel: self.obstacle_map,
            extras: self.map_extras(),
        }
    }

    /// The channels beyond the paper's maps.
    pub fn map_extras(&self) -> MapExtras {
        MapExtras {
            context_factor: self.context_cells,
            frontier_path: self.frontier_path,
        }
    }

    pub fn validate(&self) -> Result<(), Invalid> {
        for (key, v) in [
            ("network.conv_channels", self.conv_channels.iter().min()),
            ("network.conv_kernels", self.conv_kernels.iter().min()),
            (
                "network.decoder_channels",
                self.decoder_channels.iter().min(),
            ),
            ("network.hidden", self.hidden.iter().min()),
        ] {
            check::at_least(key, v.copied().unwrap_or(0).max(0) as usize, 1)?;
        }
        check::at_least("network.conv_stride", self.conv_stride.max(0) as usize, 1)?;
        check::at_least("network.latent", self.latent.max(0) as usize, 1)?;
        check::at_least("network.lstm_hidden", self.lstm_hidden.max(0) as usize, 1)?;
        if let Some(k) = self.context_cells {
            check::at_least("network.context_cells", k, 2)?;
        }
        if self.map_extras() != MapExtras::default() && self.map_frame != MapFrame::World {
            return Err(Invalid::new(
                "network.map_frame",
                "is \"robot\"; the coarse scale (context_cells) and frontier_path are laid over the world frame's maps: use map_frame = \"world\"",
            ));
        }
        match &self.action_head {
            ActionHead::Gaussian(g) => {
                check::ordered("network.log_std_max", g.log_std_min, g.log_std_max)?;
                check::positive("network.initial_std_m", g.initial_std_m)
            }
            ActionHead::Grid(grid) => {
                let n = grid.points_per_side;
                if n < 3 || n % 2 == 0 {
                    return Err(Invalid::new(
                        "network.action_grid.points_per_side",
                        format!(
                            "is {n}; it must be odd and at least 3 (the centre point is δ = 0)"
                        ),
                    ));
                }
                Ok(())
            }
        }
    }
}

/// `[network]` as written in TOML: the head's settings flat, the grid as
/// `action_grid`. Keys left out take [`NetworkConfig::default`]'s values.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct NetworkToml {
    conv_channels: [i64; 3],
    conv_kernels: [i64; 3],
    conv_stride: i64,
    latent: i64,
    decoder_channels: [i64; 2],
    hidden: [i64; 2],
    lstm_hidden: i64,
    #[serde(skip_serializing_if = "Option::is_none")]
    log_std_min: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    log_std_max: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    initial_std_m: Option<f64>,
    obstacle_map: bool,
    map_frame: MapFrame,
    #[serde(skip_serializing_if = "Option::is_none")]
    context_cells: Option<usize>,
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    frontier_path: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    action_grid: Option<ActionGrid>,
}

impl Default for NetworkToml {
    fn default() -> Self {
        let d = NetworkConfig::default();
        Self {
            conv_channels: d.conv_channels,
            conv_kernels: d.conv_kernels,
            conv_stride: d.conv_stride,
            latent: d.latent,
            decoder_channels: d.decoder_channels,
            hidden: d.hidden,
            lstm_hidden: d.lstm_hidden,
            log_std_min: None,
            log_std_max: None,
            initial_std_m: None,
            obstacle_map: d.obstacle_map,
            map_frame: d.map_frame,
            context_cells: d.context_cells,
            frontier_path: d.frontier_path,
            action_grid: None,
        }
    }
}

impl TryFrom<NetworkToml> for NetworkConfig {
    type Error = String;

    fn try_from(t: NetworkToml) -> Result<Self, String> {
        let gaussian_keys = [
            ("log_std_min", t.log_std_min),
            ("log_std_max", t.log_std_max),
            ("initial_std_m", t.initial_std_m),
        ];
        let action_head = match t.action_grid {
            Some(grid) => {
                if let Some((key, _)) = gaussian_keys.iter().find(|(_, v)| v.is_some()) {
                    return Err(format!(
                        "network.{key} is a setting of the Gaussian head, but this network has a grid head (network.action_grid): remove `{key}`"
                    ));
                }
                ActionHead::Grid(grid)
            }
            None => {
                let d = GaussianHead::default();
                ActionHead::Gaussian(GaussianHead {
                    log_std_min: t.log_std_min.unwrap_or(d.log_std_min),
                    log_std_max: t.log_std_max.unwrap_or(d.log_std_max),
                    initial_std_m: t.initial_std_m.unwrap_or(d.initial_std_m),
                })
            }
        };
        Ok(Self {
            conv_channels: t.conv_channels,
            conv_kernels: t.conv_kernels,
            conv_stride: t.conv_stride,
            latent: t.latent,
            decoder_channels: t.decoder_channels,
            hidden: t.hidden,
            lstm_hidden: t.lstm_hidden,
            obstacle_map: t.obstacle_map,
            map_frame: t.map_frame,
            context_cells: t.context_cells,
            frontier_path: t.frontier_path,
            action_head,
        })
    }
}

impl From<NetworkConfig> for NetworkToml {
    fn from(c: NetworkConfig) -> Self {
        let (gaussian, action_grid) = match c.action_head {
            ActionHead::Gaussian(g) => (Some(g), None),
            ActionHead::Grid(grid) => (None, Some(grid)),
        };
        Self {
            conv_channels: c.conv_channels,
            conv_kernels: c.conv_kernels,
            conv_stride: c.conv_stride,
            latent: c.latent,
            decoder_channels: c.decoder_channels,
            hidden: c.hidden,
            lstm_hidden: c.lstm_hidden,
            log_std_min: gaussian.map(|g| g.log_std_min),
            log_std_max: gaussian.map(|g| g.log_std_max),
            initial_std_m: gaussian.map(|g| g.initial_std_m),
            obstacle_map: c.obstacle_map,
            map_frame: c.map_frame,
            context_cells: c.context_cells,
            frontier_path: c.frontier_path,
            action_grid,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<NetworkConfig, String> {
        toml::from_str(text).map_err(|e| e.to_string())
    }

    #[test]
    fn the_toml_gives_one_head_and_refuses_the_other_heads_settings() {
        let gaussian = parse("log_std_min = -2.0").unwrap();
        assert_eq!(
            gaussian.action_head,
            ActionHead::Gaussian(GaussianHead {
                log_std_min: -2.0,
                ..GaussianHead::default()
            })
        );
        let grid = parse("action_grid = { points_per_side = 9 }").unwrap();
        assert_eq!(grid.action_grid().map(|g| g.points_per_side), Some(9));
        // Older files name the points `cells_per_side`.
        let old = parse("action_grid = { cells_per_side = 9 }").unwrap();
        assert_eq!(old, grid);
        let both = parse("initial_std_m = 0.7\naction_grid = { points_per_side = 9 }").unwrap_err();
        assert!(
            both.contains("network.initial_std_m") && both.contains("grid head"),
            "{both}"
        );
        // Written and read again, a config is the same.
        for cfg in [gaussian, grid] {
            let text = toml::to_string(&cfg).unwrap();
            assert_eq!(parse(&text).unwrap(), cfg, "{text}");
        }
    }
}
