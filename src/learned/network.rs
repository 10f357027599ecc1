//! The policy network of the SPEC in `tch`: two CNN encoders with
//! reconstruction decoders, two fully connected layers, an LSTM cell and the
//! Gaussian actor and critic heads.
//!
//! ```text
//! [H, X] 2×20×20 ─ conv 64@5×5/2 ─ conv 32@3×3/2 ─ conv 8@3×3/2 ─ FC ─ z_map ─┐   (decoder: z_map → [H, X])
//! O      1×40×40 ─ conv 64@5×5/2 ─ conv 32@3×3/2 ─ conv 8@3×3/2 ─ FC ─ z_obs ─┤   (decoder: z_obs → O)
//! x      6 ──────────────────────────────────────────────────────────────────┤
//!                                         concat ─ FC ─ FC ─ LSTM ─┬─ actor: mean, log-std of δ (2 + 2)
//!                                                                  └─ critic: value (1)
//! ```
//!
//! With `[network.action_grid]` the actor is a categorical head instead
//! (a variant of the SPEC's, RECORD.md): one logit per point of an
//! [`ActionGrid`] over the action square, infeasible points masked out
//! (outside the world, too close to an obstacle, out of sight), so every
//! action is a viewpoint the robot can reach and see, and the head can
//! hold several good answers without averaging them into a bad one.
//!
//! With `map_frame = "robot"` the map encoder sees 39 × 39 maps centred on
//! the robot's cell ([`MapFrame::Robot`]).
//!
//! Convolutions pad by half the kernel, so every stride-2 layer halves the
//! side (rounding up). The actor's mean is `a·tanh(·)` with `a` the action
//! half extent, so it always lies in the action square; δ is in metres in
//! the global (world) frame.

use std::collections::HashMap;
use std::path::Path;

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};
use tch::nn;
use tch::{Device, Kind, Tensor};

use crate::config::{check, ExperimentConfig, Invalid};
pub use crate::observation::MapFrame;
use crate::observation::{ActionGrid, MapLayout, PolicyObservation, STATE_FEATURES};

/// Sizes of the network. The shipped weights use the defaults; a weights
/// file is checked against these shapes before it is used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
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
    /// Bounds of the actor's log standard deviation, ln m.
    pub log_std_min: f64,
    pub log_std_max: f64,
    /// Standard deviation of the action Gaussian at initialisation, m.
    pub initial_std_m: f64,
    /// Whether the map encoder also sees the global obstacle map
    /// ([`PolicyObservation::blocked`]) as a third channel beside the
    /// SPEC's entropy and robot-cell maps.
    pub obstacle_map: bool,
    /// Where the maps are centred: the world (the SPEC) or the robot's cell.
    pub map_frame: MapFrame,
    /// A categorical actor over these feasible points instead of the SPEC's
    /// Gaussian; omitted: the Gaussian.
    pub action_grid: Option<ActionGrid>,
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
            log_std_min: -3.0,
            log_std_max: 1.0,
            initial_std_m: 0.7,
            obstacle_map: false,
            map_frame: MapFrame::World,
            action_grid: None,
        }
    }
}

impl NetworkConfig {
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
        check::ordered("network.log_std_max", self.log_std_min, self.log_std_max)?;
        check::positive("network.initial_std_m", self.initial_std_m)?;
        if let Some(grid) = &self.action_grid {
            let n = grid.points_per_side;
            if n < 3 || n % 2 == 0 {
                return Err(Invalid::new(
                    "network.action_grid.points_per_side",
                    format!("is {n}; it must be odd and at least 3 (the centre point is δ = 0)"),
                ));
            }
        }
        Ok(())
    }
}

/// Sizes of the observation the network is built for: map sides from the
/// experiment, map channels and frame from the network.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObservationShape {
    /// Cells per side of the maps the network sees: the belief lattice's
    /// side in the world frame, 2·side − 1 in the robot frame.
    pub map_side: i64,
    /// 2 (entropy, robot cell or world mask) or 3 (and the obstacle map).
    pub map_channels: i64,
    /// Cells per side of the egocentric obstacle grid.
    pub local_side: i64,
    /// Cells per side of the belief lattice the observation's maps cover.
    pub belief_side: i64,
    pub map_frame: MapFrame,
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
            map_channels: if network.obstacle_map { 3 } else { 2 },
            local_side: config.episode.local_grid_cells as i64,
            belief_side,
            map_frame: network.map_frame,
            action_grid: network.action_grid,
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
        {
            bail!(
                "observation has maps of {}, {}, {} and {} cells; the network expects {m}, {m}, {m} and {l}",
                obs.entropy.len(),
                obs.position.len(),
                obs.blocked.len(),
                obs.local_grid.len()
            );
        }
        if obs.feasible_actions.len() != self.action_points() {
            bail!(
                "observation has the feasibility of {} action points; the network's action grid has {}",
                obs.feasible_actions.len(),
                self.action_points()
            );
        }
        if self.map_frame == MapFrame::Robot && obs.robot_cell.is_none() {
            bail!("observation has the robot outside the belief lattice; robot-frame maps need its cell");
        }
        Ok(())
    }

    /// Appends the map channels of `obs` (checked) in this shape's frame.
    fn push_maps(&self, obs: &PolicyObservation, out: &mut Vec<f32>) {
        let layout = MapLayout {
            frame: self.map_frame,
            obstacle_channel: self.map_channels == 3,
        };
        let start = out.len();
        out.resize(start + layout.len(self.belief_side as usize), 0.0);
        layout.write(obs, self.belief_side as usize, &mut out[start..]);
    }
}

/// A batch of observations as tensors: `maps` [N, C, s, s] (channel 0 the
/// entropy in bits, channel 1 the robot-cell one-hot (world frame) or the
/// inside-the-world mask (robot frame), with C = 3 channel 2 the obstacle
/// fraction; row = y, column = x), `local` [N, 1, l, l] (1 = occupied, row
/// = forward, column = left, as in [`crate::observation::LocalGrid`]),
/// `state` [N, 6] (the normalised robot state of [`PolicyObservation`])
/// and, for a network with an action grid, `feasible` [N, G, G] (1.0 where
/// the point is feasible; row = δy, column = δx).
#[derive(Debug)]
pub struct ObservationBatch {
    pub maps: Tensor,
    pub local: Tensor,
    pub state: Tensor,
    pub feasible: Option<Tensor>,
}

impl ObservationBatch {
    /// The batches one after another, `[Σ N, …]`.
    pub fn concat(batches: &[&ObservationBatch]) -> Self {
        let cat = |field: &dyn Fn(&ObservationBatch) -> &Tensor| {
            Tensor::cat(&batches.iter().map(|b| field(b)).collect::<Vec<_>>(), 0)
        };
        Self {
            maps: cat(&|b| &b.maps),
            local: cat(&|b| &b.local),
            state: cat(&|b| &b.state),
            feasible: batches
                .iter()
                .all(|b| b.feasible.is_some())
                .then(|| cat(&|b| b.feasible.as_ref().expect("checked"))),
        }
    }

    /// Of `steps` × `envs` observations, step by step, the whole sequences
    /// of the environments `idx`, step by step: `[steps · |idx|, …]`.
    pub fn sequences(&self, steps: i64, envs: i64, idx: &Tensor) -> Self {
        let pick = |x: &Tensor| {
            let item = x.size()[1..].to_vec();
            let by_env: Vec<i64> = [steps, envs].iter().chain(&item).copied().collect();
            let flat: Vec<i64> = std::iter::once(-1).chain(item.iter().copied()).collect();
            x.view(by_env.as_slice())
                .index_select(1, idx)
                .reshape(flat.as_slice())
        };
        Self {
            maps: pick(&self.maps),
            local: pick(&self.local),
            state: pick(&self.state),
            feasible: self.feasible.as_ref().map(pick),
        }
    }

    /// One all-zero observation of `shape` (for probing and tracing a network).
    pub fn zeros(shape: ObservationShape) -> Self {
        let (c, m, l) = (shape.map_channels, shape.map_side, shape.local_side);
        let opts = (Kind::Float, Device::Cpu);
        Self {
            maps: Tensor::zeros([1, c, m, m], opts),
            local: Tensor::zeros([1, 1, l, l], opts),
            state: Tensor::zeros([1, STATE_FEATURES as i64], opts),
            feasible: shape.action_grid.map(|g| {
                let side = g.points_per_side as i64;
                Tensor::ones([1, side, side], opts)
            }),
        }
    }

    /// Stacks observations; every one must fit `shape` (checked).
    pub fn from_observations(
        shape: ObservationShape,
        obs: &[&PolicyObservation],
    ) -> anyhow::Result<Self> {
        let (m, l) = (
            (shape.map_side * shape.map_side) as usize,
            (shape.local_side * shape.local_side) as usize,
        );
        let mut maps = Vec::with_capacity(obs.len() * shape.map_channels as usize * m);
        let mut local = Vec::with_capacity(obs.len() * l);
        let mut state = Vec::with_capacity(obs.len() * STATE_FEATURES);
        let mut feasible = Vec::with_capacity(obs.len() * shape.action_points());
        for o in obs {
            shape.check(o)?;
            shape.push_maps(o, &mut maps);
            local.extend_from_slice(&o.local_grid);
            state.extend_from_slice(&o.state);
            feasible.extend_from_slice(&o.feasible_actions);
        }
        Ok(Self::from_parts(
            shape,
            obs.len(),
            &maps,
            &local,
            &state,
            &feasible,
        ))
    }

    /// From flat row-major buffers of `n` observations, laid out as the
    /// tensors (`feasible` empty without an action grid).
    pub fn from_parts(
        shape: ObservationShape,
        n: usize,
        maps: &[f32],
        local: &[f32],
        state: &[f32],
        feasible: &[f32],
    ) -> Self {
        let n = n as i64;
        let feasible = shape.action_grid.map(|g| {
            let side = g.points_per_side as i64;
            Tensor::from_slice(feasible).view([n, side, side])
        });
        Self {
            maps: Tensor::from_slice(maps).view([
                n,
                shape.map_channels,
                shape.map_side,
                shape.map_side,
            ]),
            local: Tensor::from_slice(local).view([n, 1, shape.local_side, shape.local_side]),
            state: Tensor::from_slice(state).view([n, STATE_FEATURES as i64]),
            feasible,
        }
    }

    pub fn len(&self) -> i64 {
        self.state.size()[0]
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The LSTM state, h and c, each [N, lstm_hidden].
#[derive(Debug)]
pub struct LstmState {
    pub h: Tensor,
    pub c: Tensor,
}

impl LstmState {
    pub fn zeros(batch: i64, hidden: i64) -> Self {
        Self {
            h: Tensor::zeros([batch, hidden], (Kind::Float, Device::Cpu)),
            c: Tensor::zeros([batch, hidden], (Kind::Float, Device::Cpu)),
        }
    }

    pub fn detach(&self) -> Self {
        Self {
            h: self.h.detach(),
            c: self.c.detach(),
        }
    }

    /// Zeroes the rows where `keep` ([N], 1.0 = keep, 0.0 = reset) is 0.
    pub fn masked(&self, keep: &Tensor) -> Self {
        let k = keep.unsqueeze(1);
        Self {
            h: &self.h * &k,
            c: &self.c * &k,
        }
    }
}

/// What the heads give for a batch: the distribution of δ (m, world
/// frame), its deterministic action and the value.
#[derive(Debug)]
pub struct Heads {
    /// The action at evaluation, [N, 2], m, inside the action square: the
    /// Gaussian's mean, or the grid's most likely feasible point.
    pub mean: Tensor,
    pub distribution: ActionDistribution,
    /// State value, [N], in units of the normalised episode reward.
    pub value: Tensor,
}

/// The actor's distribution over δ.
#[derive(Debug)]
pub enum ActionDistribution {
    /// Diagonal Gaussian around [`Heads::mean`] (the SPEC's head).
    Gaussian {
        /// Log standard deviation of δ, [N, 2], ln m.
        log_std: Tensor,
    },
    /// Categorical over the points of an action grid.
    Grid {
        /// Log-probability of each point, [N, G²]; about −10⁹ where infeasible.
        log_probs: Tensor,
        /// 1.0 where the point is feasible, [N, G²].
        feasible: Tensor,
        /// δ of each point, [G², 2], m.
        points: Tensor,
        grid: ActionGrid,
        half_extent_m: f64,
    },
}

/// Added to the logits of infeasible points: finite (0 · it stays 0 in a
/// cross-entropy), and far below any logit a trained network produces.
const INFEASIBLE_LOGIT: f64 = -1e9;

impl Heads {
    /// Draws δ, [N, 2], m: Gaussian noise around the mean, or a point of the grid.
    pub fn sample(&self) -> Tensor {
        match &self.distribution {
            ActionDistribution::Gaussian { log_std } => {
                &self.mean + log_std.exp() * Tensor::randn_like(&self.mean)
            }
            ActionDistribution::Grid {
                log_probs, points, ..
            } => {
                let index = log_probs.exp().multinomial(1, true).squeeze_dim(1);
                points.index_select(0, &index)
            }
        }
    }

    /// Log-density (Gaussian) or log-probability (grid; `actions` must be
    /// grid points) of `actions` [N, 2], [N].
    pub fn log_prob(&self, actions: &Tensor) -> Tensor {
        match &self.distribution {
            ActionDistribution::Gaussian { log_std } => {
                gaussian_log_prob(actions, &self.mean, log_std)
            }
            ActionDistribution::Grid {
                log_probs,
                grid,
                half_extent_m,
                ..
            } => {
                let h = grid.spacing_m(*half_extent_m);
                let cr = ((actions + *half_extent_m) / h)
                    .round()
                    .to_kind(Kind::Int64)
                    .clamp(0, grid.points_per_side as i64 - 1);
                let index = cr.select(1, 1) * grid.points_per_side as i64 + cr.select(1, 0);
                log_probs
                    .gather(1, &index.unsqueeze(1), false)
                    .squeeze_dim(1)
            }
        }
    }

    /// Entropy of the distribution, [N] (nats; differential for the Gaussian).
    pub fn entropy(&self) -> Tensor {
        match &self.distribution {
            ActionDistribution::Gaussian { log_std } => gaussian_entropy(log_std),
            ActionDistribution::Grid { log_probs, .. } => {
                -(log_probs.exp() * log_probs).sum_dim_intlist(1, false, Kind::Float)
            }
        }
    }

    /// Mean spread of the actions, m: the Gaussian's standard deviation, or
    /// the grid distribution's root-mean-square distance from its mean.
    pub fn spread_m(&self) -> f64 {
        let spread = match &self.distribution {
            ActionDistribution::Gaussian { log_std } => log_std.exp().mean(Kind::Float),
            ActionDistribution::Grid {
                log_probs, points, ..
            } => {
                let p = log_probs.exp();
                let mean = p.matmul(points);
                let second = p.matmul(&points.square().sum_dim_intlist(1, true, Kind::Float));
                (second.squeeze_dim(1) - mean.square().sum_dim_intlist(1, false, Kind::Float))
                    .clamp_min(0.0)
                    .sqrt()
                    .mean(Kind::Float)
            }
        };
        spread.double_value(&[])
    }

    /// Cross-entropy of the grid distribution against a mixture of targets,
    /// [N]: each of the A labels of a step ([N, A, 2], m) spread over the
    /// feasible points by a Gaussian kernel of width `spread_m` (onto the
    /// nearest feasible point alone when `spread_m` is 0), mixed with
    /// `weights` [N, A] (summing to 1 per step). `None` for the Gaussian head.
    pub fn grid_cross_entropy(
        &self,
        labels: &Tensor,
        weights: &Tensor,
        spread_m: f64,
    ) -> Option<Tensor> {
        let ActionDistribution::Grid {
            log_probs,
            feasible,
            points,
            ..
        } = &self.distribution
        else {
            return None;
        };
        // [N, A, K]: every label against every point.
        let squared_distance = (points.view([1, 1, -1, 2]) - labels.unsqueeze(2))
            .square()
            .sum_dim_intlist(3, false, Kind::Float);
        let infeasible = ((feasible.ones_like() - feasible) * -INFEASIBLE_LOGIT).unsqueeze(1);
        let per_label = if spread_m > 0.0 {
            (squared_distance / (-2.0 * spread_m * spread_m) - infeasible).softmax(2, Kind::Float)
        } else {
            let nearest = (squared_distance + &infeasible).argmin(2, true);
            let shape = [labels.size()[0], labels.size()[1], feasible.size()[1]];
            Tensor::zeros(shape, (Kind::Float, Device::Cpu)).scatter_value(2, &nearest, 1.0)
        };
        let target = (per_label * weights.unsqueeze(2)).sum_dim_intlist(1, false, Kind::Float);
        Some(-(target * log_probs).sum_dim_intlist(1, false, Kind::Float))
    }
}

/// Log-density of a diagonal Gaussian, summed over the action axes, [N].
pub fn gaussian_log_prob(x: &Tensor, mean: &Tensor, log_std: &Tensor) -> Tensor {
    let z = (x - mean) / log_std.exp();
    (z.square() * -0.5 - log_std - 0.5 * (2.0 * std::f64::consts::PI).ln()).sum_dim_intlist(
        1,
        false,
        Kind::Float,
    )
}

/// Differential entropy of a diagonal Gaussian, [N].
pub fn gaussian_entropy(log_std: &Tensor) -> Tensor {
    (log_std + 0.5 * (1.0 + (2.0 * std::f64::consts::PI).ln())).sum_dim_intlist(
        1,
        false,
        Kind::Float,
    )
}

/// An observation batch's action-grid mask, flattened to [N, G²].
fn grid_mask(feasible: Option<&Tensor>) -> Tensor {
    feasible
        .expect("an observation batch of a grid-head network carries the mask (ObservationShape::check)")
        .flatten(1, -1)
}

/// The grid actor's logits with the infeasible points pushed out of reach.
fn masked_logits(logits: &Tensor, feasible: &Tensor) -> Tensor {
    logits + (feasible.ones_like() - feasible) * INFEASIBLE_LOGIT
}

fn conv_side(side: i64, kernel: i64, stride: i64) -> i64 {
    (side + 2 * (kernel / 2) - kernel) / stride + 1
}

struct Encoder {
    convs: Vec<nn::Conv2D>,
    stride: i64,
    fc: nn::Linear,
}

/// How the encoders convolve.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Convolutions {
    /// libtorch's kernels: differentiable, and recorded by a trace.
    Libtorch,
    /// [`conv_single`] for a batch of one observation, libtorch's otherwise.
    GatheredForOne,
}

/// A convolution of one observation (`x` [1, C, H, W], square, padding
/// k/2) as one matrix product over its k × k patches, gathered in plain
/// Rust: no gradient reaches `x`, and a trace would record the patches as a
/// constant. For these small maps libtorch's own batch-1 paths (im2col, or
/// oneDNN with a weight reorder per call) take about twice as long, and a
/// strided-view gather through its generic copy loop took a quarter of a
/// recommender call; a call is mostly its convolutions.
fn conv_single(conv: &nn::Conv2D, x: &Tensor, stride: i64) -> Tensor {
    debug_assert!(!x.requires_grad(), "the patch gather is not differentiable");
    let [out_ch, in_ch, k, _] = conv.ws.size()[..] else {
        unreachable!("a 2-d convolution has a 4-d weight")
    };
    let side = x.size()[2];
    let out = conv_side(side, k, stride);
    let input = Vec::<f32>::try_from(x.flatten(0, -1))
        .expect("an encoder's input is a float tensor on the CPU");
    let patches = Tensor::from_slice(&gather_patches(
        &input,
        [in_ch, side, k, stride, out].map(|v| v as usize),
    ))
    .view([in_ch * k * k, out * out]);
    let bias = conv.bs.as_ref().expect("nn::conv2d has a bias");
    bias.view([out_ch, 1])
        .addmm(&conv.ws.view([out_ch, -1]), &patches)
        .view([1, out_ch, out, out])
}

/// The patch matrix of a zero-padded (by k/2) convolution of a
/// [C, side, side] row-major image: row (c, ki, kj), column (oy, ox) holds
/// pixel (c, oy·stride + ki − k/2, ox·stride + kj − k/2), or 0 outside.
fn gather_patches(image: &[f32], [channels, side, k, stride, out]: [usize; 5]) -> Vec<f32> {
    let pad = k / 2;
    // For each kernel offset, the output indices o whose input index
    // o·stride + offset − pad lies in [0, side).
    let inside: Vec<(usize, usize)> = (0..k)
        .map(|offset| {
            let first = pad.saturating_sub(offset).div_ceil(stride).min(out);
            let end = (side + pad)
                .saturating_sub(offset)
                .div_ceil(stride)
                .min(out);
            (first, end.max(first))
        })
        .collect();
    let cols = out * out;
    let mut patches = vec![0.0; channels * k * k * cols];
    let mut rows = patches.chunks_exact_mut(cols);
    for plane in image.chunks_exact(side * side).take(channels) {
        for (ki, &(y0, y1)) in inside.iter().enumerate() {
            for (kj, &(x0, x1)) in inside.iter().enumerate() {
                let row = rows.next().expect("one row per channel and kernel offset");
                if x0 == x1 {
                    continue; // this offset sees only padding
                }
                for oy in y0..y1 {
                    let start = (oy * stride + ki - pad) * side + x0 * stride + kj - pad;
                    let src = plane[start..].iter().step_by(stride);
                    for (d, &v) in row[oy * out + x0..oy * out + x1].iter_mut().zip(src) {
                        *d = v;
                    }
                }
            }
        }
    }
    patches
}

impl Encoder {
    /// The encoder and the side of its last feature map.
    fn new(p: &nn::Path, in_channels: i64, side: i64, cfg: &NetworkConfig) -> (Self, Vec<i64>) {
        let mut convs = Vec::new();
        let mut sides = vec![side];
        let mut ch = in_channels;
        for (i, (&c, &k)) in cfg.conv_channels.iter().zip(&cfg.conv_kernels).enumerate() {
            let conv_cfg = nn::ConvConfig {
                stride: cfg.conv_stride,
                padding: k / 2,
                ..Default::default()
            };
            convs.push(nn::conv2d(p / format!("conv{i}"), ch, c, k, conv_cfg));
            sides.push(conv_side(
                *sides.last().expect("non-empty"),
                k,
                cfg.conv_stride,
            ));
            ch = c;
        }
        let last = *sides.last().expect("non-empty");
        let fc = nn::linear(p / "fc", ch * last * last, cfg.latent, Default::default());
        let stride = cfg.conv_stride;
        (Self { convs, stride, fc }, sides)
    }

    fn forward(&self, x: &Tensor, convolutions: Convolutions) -> Tensor {
        let single = convolutions == Convolutions::GatheredForOne && x.size()[0] == 1;
        let mut h = x.shallow_clone();
        for c in &self.convs {
            h = if single {
                conv_single(c, &h, self.stride)
            } else {
                h.apply(c)
            }
            .relu();
        }
        h.flatten(1, -1).apply(&self.fc).relu()
    }
}

/// Reconstructs an encoder's input from its code: FC to the last feature
/// map's shape, then transposed convolutions mirroring the encoder.
struct Decoder {
    fc: nn::Linear,
    deconvs: Vec<nn::ConvTranspose2D>,
    seed: [i64; 3],
}

impl Decoder {
    /// `sides` are the encoder's feature-map sides, input first.
    fn new(p: &nn::Path, out_channels: i64, sides: &[i64], cfg: &NetworkConfig) -> Self {
        let seed_ch = cfg.conv_channels[2];
        let seed_side = sides[3];
        let fc = nn::linear(
            p / "fc",
            cfg.latent,
            seed_ch * seed_side * seed_side,
            Default::default(),
        );
        let chans = [
            seed_ch,
            cfg.decoder_channels[0],
            cfg.decoder_channels[1],
            out_channels,
        ];
        let mut deconvs = Vec::new();
        for i in 0..3 {
            // Layer i undoes encoder layer 2 − i: from sides[3 − i] to sides[2 − i].
            let k = cfg.conv_kernels[2 - i];
            let (from, to) = (sides[3 - i], sides[2 - i]);
            let pad = k / 2;
            let natural = (from - 1) * cfg.conv_stride - 2 * pad + k;
            let deconv_cfg = nn::ConvTransposeConfig {
                stride: cfg.conv_stride,
                padding: pad,
                output_padding: to - natural,
                ..Default::default()
            };
            deconvs.push(nn::conv_transpose2d(
                p / format!("deconv{i}"),
                chans[i],
                chans[i + 1],
                k,
                deconv_cfg,
            ));
        }
        Self {
            fc,
            deconvs,
            seed: [seed_ch, seed_side, seed_side],
        }
    }

    /// Logits of the reconstruction.
    fn forward(&self, code: &Tensor) -> Tensor {
        let n = code.size()[0];
        let mut h = code
            .apply(&self.fc)
            .relu()
            .view([n, self.seed[0], self.seed[1], self.seed[2]]);
        let last = self.deconvs.len() - 1;
        for (i, d) in self.deconvs.iter().enumerate() {
            h = h.apply(d);
            if i < last {
                h = h.relu();
            }
        }
        h
    }
}

/// The policy network. Build it in a [`nn::VarStore`]; variable names are
/// stable (`map_encoder.conv0.weight`, …, `lstm.ih.weight`, `actor.weight`),
/// and a weights file must hold exactly these names with these shapes.
pub struct PolicyNet {
    cfg: NetworkConfig,
    shape: ObservationShape,
    action_half_extent_m: f64,
    map_encoder: Encoder,
    local_encoder: Encoder,
    map_decoder: Decoder,
    local_decoder: Decoder,
    fc1: nn::Linear,
    fc2: nn::Linear,
    lstm_ih: nn::Linear,
    lstm_hh: nn::Linear,
    actor: nn::Linear,
    critic: nn::Linear,
    /// δ of each action-grid point, [G², 2], m (a constant, not a weight).
    grid_points: Option<Tensor>,
}

impl PolicyNet {
    /// Builds the network under `root` for observations of `shape` and
    /// actions in ±`action_half_extent_m` (m) per axis.
    pub fn new(
        root: &nn::Path,
        cfg: &NetworkConfig,
        shape: ObservationShape,
        action_half_extent_m: f64,
    ) -> Self {
        let (map_encoder, map_sides) = Encoder::new(
            &(root / "map_encoder"),
            shape.map_channels,
            shape.map_side,
            cfg,
        );
        let (local_encoder, local_sides) =
            Encoder::new(&(root / "local_encoder"), 1, shape.local_side, cfg);
        let map_decoder =
            Decoder::new(&(root / "map_decoder"), shape.map_channels, &map_sides, cfg);
        let local_decoder = Decoder::new(&(root / "local_decoder"), 1, &local_sides, cfg);
        let joint = 2 * cfg.latent + STATE_FEATURES as i64;
        let fc1 = nn::linear(root / "fc1", joint, cfg.hidden[0], Default::default());
        let fc2 = nn::linear(
            root / "fc2",
            cfg.hidden[0],
            cfg.hidden[1],
            Default::default(),
        );
        let lstm = root / "lstm";
        let gates = 4 * cfg.lstm_hidden;
        let lstm_ih = nn::linear(&lstm / "ih", cfg.hidden[1], gates, Default::default());
        let lstm_hh = nn::linear(&lstm / "hh", cfg.lstm_hidden, gates, Default::default());
        let actor = match &cfg.action_grid {
            None => gaussian_actor(&(root / "actor"), cfg),
            // Near-uniform over the feasible points at first.
            Some(grid) => nn::linear(
                root / "actor",
                cfg.lstm_hidden,
                grid.points() as i64,
                nn::LinearConfig {
                    ws_init: nn::Init::Randn {
                        mean: 0.0,
                        stdev: 0.01,
                    },
                    bs_init: Some(nn::Init::Const(0.0)),
                    bias: true,
                },
            ),
        };
        let grid_points = cfg.action_grid.map(|grid| {
            let n = grid.points();
            let flat: Vec<f32> = (0..n)
                .flat_map(|i| {
                    let d = grid.delta(i, action_half_extent_m);
                    [d.x as f32, d.y as f32]
                })
                .collect();
            Tensor::from_slice(&flat).view([n as i64, 2])
        });
        let critic = nn::linear(root / "critic", cfg.lstm_hidden, 1, Default::default());
        Self {
            cfg: cfg.clone(),
            shape,
            action_half_extent_m,
            map_encoder,
            local_encoder,
            map_decoder,
            local_decoder,
            fc1,
            fc2,
            lstm_ih,
            lstm_hh,
            actor,
            critic,
            grid_points,
        }
    }

    pub fn config(&self) -> &NetworkConfig {
        &self.cfg
    }

    pub fn shape(&self) -> ObservationShape {
        self.shape
    }

    pub fn action_half_extent_m(&self) -> f64 {
        self.action_half_extent_m
    }

    /// The LSTM input of every observation, [N, hidden[1]], and the two codes.
    fn features(
        &self,
        obs: &ObservationBatch,
        convolutions: Convolutions,
    ) -> (Tensor, Tensor, Tensor) {
        let zm = self.map_encoder.forward(&obs.maps, convolutions);
        let zl = self.local_encoder.forward(&obs.local, convolutions);
        let x = Tensor::cat(&[&zm, &zl, &obs.state], 1)
            .apply(&self.fc1)
            .relu()
            .apply(&self.fc2)
            .relu();
        (x, zm, zl)
    }

    /// One LSTM step (input-, forget-, cell-, output-gate order).
    fn lstm_step(&self, x: &Tensor, s: &LstmState) -> LstmState {
        let gates = x.apply(&self.lstm_ih) + s.h.apply(&self.lstm_hh);
        let g = gates.chunk(4, 1);
        let (i, f, c_new, o) = (g[0].sigmoid(), g[1].sigmoid(), g[2].tanh(), g[3].sigmoid());
        let c = f * &s.c + i * c_new;
        let h = o * c.tanh();
        LstmState { h, c }
    }

    /// The heads on LSTM outputs `h` [N, lstm_hidden]; `feasible` [N, G, G]
    /// is the observations' action-grid mask (for a grid head).
    fn heads(&self, h: &Tensor, feasible: Option<&Tensor>) -> Heads {
        let a = h.apply(&self.actor);
        let value = h.apply(&self.critic).squeeze_dim(1);
        let (Some(grid), Some(points)) = (self.cfg.action_grid, &self.grid_points) else {
            return Heads {
                mean: self.gaussian_mean(&a),
                distribution: ActionDistribution::Gaussian {
                    log_std: a
                        .narrow(1, 2, 2)
                        .clamp(self.cfg.log_std_min, self.cfg.log_std_max),
                },
                value,
            };
        };
        let feasible = grid_mask(feasible);
        let log_probs = masked_logits(&a, &feasible).log_softmax(1, Kind::Float);
        let best = log_probs.argmax(1, false);
        Heads {
            mean: points.index_select(0, &best),
            distribution: ActionDistribution::Grid {
                log_probs,
                feasible,
                points: points.shallow_clone(),
                grid,
                half_extent_m: self.action_half_extent_m,
            },
            value,
        }
    }

    /// The Gaussian actor's mean δ from its outputs `a` [N, 4], m.
    fn gaussian_mean(&self, a: &Tensor) -> Tensor {
        a.narrow(1, 0, 2).tanh() * self.action_half_extent_m
    }

    /// One policy step for a batch of N independent episodes.
    pub fn step(&self, obs: &ObservationBatch, state: &LstmState) -> (Heads, LstmState) {
        let (x, _, _) = self.features(obs, Convolutions::Libtorch);
        let next = self.lstm_step(&x, state);
        (self.heads(&next.h, obs.feasible.as_ref()), next)
    }

    /// The action of one policy step, [N, 2] (m), and the next state: the
    /// heads' `mean` without the critic and the distribution, which acting
    /// needs neither of (a recommender call is mostly per-op overhead), and
    /// one observation convolved by [`conv_single`]. Not differentiable
    /// and not traceable: [`PolicyNet::step`] is both.
    pub fn act(&self, obs: &ObservationBatch, state: &LstmState) -> (Tensor, LstmState) {
        let (x, _, _) = self.features(obs, Convolutions::GatheredForOne);
        let next = self.lstm_step(&x, state);
        let a = next.h.apply(&self.actor);
        let mean = match &self.grid_points {
            None => self.gaussian_mean(&a),
            // The most likely feasible point: log-softmax keeps the order.
            Some(points) => {
                let best = masked_logits(&a, &grid_mask(obs.feasible.as_ref())).argmax(1, false);
                points.index_select(0, &best)
            }
        };
        (mean, next)
    }

    /// Runs sequences: `obs` holds T·B observations, time-major (row t·B + b
    /// is step t of sequence b); `keep` [T, B] is 0.0 where an episode
    /// starts at that step (the LSTM state is reset before it) and 1.0
    /// elsewhere. Returns the heads of every step (time-major) and the
    /// per-observation reconstruction loss, [T·B] (binary cross-entropy of
    /// both decoders, mean over pixels).
    pub fn sequence(
        &self,
        obs: &ObservationBatch,
        t: i64,
        b: i64,
        init: &LstmState,
        keep: &Tensor,
    ) -> (Heads, Tensor) {
        let (x, zm, zl) = self.features(obs, Convolutions::Libtorch);
        let x = x.view([t, b, -1]);
        let mut s = init.masked(&keep.get(0));
        let mut hs = Vec::with_capacity(t as usize);
        for k in 0..t {
            if k > 0 {
                s = s.masked(&keep.get(k));
            }
            s = self.lstm_step(&x.get(k), &s);
            hs.push(s.h.shallow_clone());
        }
        let h = Tensor::stack(&hs, 0).view([t * b, -1]);
        let recon = self.reconstruction_loss(obs, &zm, &zl);
        (self.heads(&h, obs.feasible.as_ref()), recon)
    }

    fn reconstruction_loss(&self, obs: &ObservationBatch, zm: &Tensor, zl: &Tensor) -> Tensor {
        let bce = |logits: Tensor, target: &Tensor| {
            logits
                .binary_cross_entropy_with_logits::<Tensor>(
                    target,
                    None,
                    None,
                    tch::Reduction::None,
                )
                .flatten(1, -1)
                .mean_dim(1, false, Kind::Float)
        };
        bce(self.map_decoder.forward(zm), &obs.maps)
            + bce(self.local_decoder.forward(zl), &obs.local)
    }
}

/// The SPEC's actor: mean and log-std of δ (2 + 2 outputs). It starts near
/// δ = 0 with the configured spread: small mean weights, and log-std rows
/// that ignore the input at first.
fn gaussian_actor(p: &nn::Path, cfg: &NetworkConfig) -> nn::Linear {
    let actor = nn::linear(
        p,
        cfg.lstm_hidden,
        4,
        nn::LinearConfig {
            ws_init: nn::Init::Const(0.0),
            bs_init: Some(nn::Init::Const(0.0)),
            bias: true,
        },
    );
    tch::no_grad(|| {
        let mean_rows = Tensor::randn([2, cfg.lstm_hidden], (Kind::Float, Device::Cpu)) * 0.01;
        let mut rows = actor.ws.narrow(0, 0, 2);
        rows.copy_(&mean_rows);
        if let Some(b) = &actor.bs {
            let _ = b.narrow(0, 2, 2).fill_(cfg.initial_std_m.ln());
        }
    });
    actor
}

/// Reads a safetensors file into the variables of `vs`, refusing it unless
/// it holds exactly the variables of the network, with the same shapes,
/// float values and no NaN or infinity. Every error names the file.
pub fn load_weights(vs: &nn::VarStore, path: &Path) -> anyhow::Result<()> {
    let shown = path.display();
    if !path.is_file() {
        bail!("policy weights {shown}: no such file");
    }
    let tensors: HashMap<String, Tensor> = Tensor::read_safetensors(path)
        .map_err(super::policy::torch_message)
        .map_err(|e| {
            anyhow::anyhow!("policy weights {shown}: not a readable safetensors file: {e}")
        })?
        .into_iter()
        .collect();
    let vars = vs.variables();
    let mut names: Vec<&String> = vars.keys().collect();
    names.sort();
    for name in &names {
        let var = &vars[*name];
        let Some(src) = tensors.get(*name) else {
            bail!("policy weights {shown}: tensor `{name}` is missing; the file does not hold this network (see planners/learned.toml [network])");
        };
        if src.size() != var.size() {
            bail!(
                "policy weights {shown}: tensor `{name}` has shape {:?}, the network needs {:?} (the observation or the [network] settings — sizes, obstacle_map, map_frame, action_grid — differ from the ones it was trained with)",
                src.size(),
                var.size()
            );
        }
        if !matches!(
            src.kind(),
            Kind::Float | Kind::Double | Kind::Half | Kind::BFloat16
        ) {
            bail!(
                "policy weights {shown}: tensor `{name}` holds {:?}, not floating-point values",
                src.kind()
            );
        }
        let finite = src.to_kind(Kind::Float).isfinite().all().int64_value(&[]) == 1;
        if !finite {
            bail!("policy weights {shown}: tensor `{name}` holds NaN or infinite values");
        }
    }
    if let Some(extra) = tensors.keys().find(|k| !vars.contains_key(*k)) {
        bail!("policy weights {shown}: unexpected tensor `{extra}`; the file holds a different network");
    }
    tch::no_grad(|| -> anyhow::Result<()> {
        for name in names {
            let mut var = vars[name].shallow_clone();
            var.f_copy_(&tensors[name].to_kind(Kind::Float))
                .with_context(|| format!("policy weights {shown}: copying `{name}`"))?;
        }
        Ok(())
    })
}

/// Saves the variables of `vs` as safetensors (see [`write_safetensors_atomic`]).
pub fn save_weights(vs: &nn::VarStore, path: &Path) -> anyhow::Result<()> {
    write_safetensors_atomic(path, |tmp| vs.save(tmp))
}

/// Writes a safetensors file with `write`, through a temporary file so
/// that a crash never leaves a truncated file under `path`.
pub fn write_safetensors_atomic(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), tch::TchError>,
) -> anyhow::Result<()> {
    let tmp = path.with_extension("tmp.safetensors");
    write(&tmp).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot move {} to {}", tmp.display(), path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_single_observation_convolves_as_libtorch_does() {
        tch::manual_seed(3);
        let vs = nn::VarStore::new(Device::Cpu);
        let cfg = nn::ConvConfig {
            stride: 2,
            padding: 2,
            ..Default::default()
        };
        // The encoder's shapes: 5 × 5 on an even side, 3 × 3 on an even and an odd one.
        let k3 = nn::ConvConfig { padding: 1, ..cfg };
        for (conv, x) in [
            (
                nn::conv2d(vs.root() / "a", 2, 64, 5, cfg),
                Tensor::randn([1, 2, 20, 20], (Kind::Float, Device::Cpu)),
            ),
            (
                nn::conv2d(vs.root() / "c", 64, 32, 3, k3),
                Tensor::randn([1, 64, 10, 10], (Kind::Float, Device::Cpu)),
            ),
            (
                nn::conv2d(vs.root() / "b", 32, 8, 3, k3),
                Tensor::randn([1, 32, 5, 5], (Kind::Float, Device::Cpu)),
            ),
            // A kernel wider than the padded map reaches past it on both sides.
            (
                nn::conv2d(
                    vs.root() / "d",
                    1,
                    4,
                    7,
                    nn::ConvConfig { padding: 3, ..cfg },
                ),
                Tensor::randn([1, 1, 2, 2], (Kind::Float, Device::Cpu)),
            ),
        ] {
            let ours = conv_single(&conv, &x, 2);
            let theirs = x.apply(&conv);
            assert_eq!(ours.size(), theirs.size());
            let worst = (ours - theirs).abs().max().double_value(&[]);
            assert!(worst < 1e-4, "largest difference {worst}");
        }
    }

    #[test]
    fn gaussian_log_density_and_entropy_match_the_formulas() {
        let x = Tensor::from_slice(&[1.0f32, 2.0]).view([1, 2]);
        let mean = Tensor::from_slice(&[0.0f32, 2.0]).view([1, 2]);
        let log_std = Tensor::from_slice(&[0.0f32, 2.0f32.ln()]).view([1, 2]);
        // Axis 0: z = 1, σ = 1; axis 1: z = 0, σ = 2.
        let tau = std::f64::consts::TAU;
        let log_prob = gaussian_log_prob(&x, &mean, &log_std).double_value(&[0]);
        assert!(
            (log_prob - (-0.5 - 2f64.ln() - tau.ln())).abs() < 1e-5,
            "{log_prob}"
        );
        let entropy = gaussian_entropy(&log_std).double_value(&[0]);
        assert!(
            (entropy - (2f64.ln() + 1.0 + tau.ln())).abs() < 1e-5,
            "{entropy}"
        );
    }

    #[test]
    fn acting_takes_the_heads_mean_and_the_next_state() {
        tch::manual_seed(5);
        let grid = NetworkConfig {
            action_grid: Some(ActionGrid {
                points_per_side: 17,
            }),
            ..NetworkConfig::default()
        };
        for cfg in [NetworkConfig::default(), grid] {
            let shape = ObservationShape::of(&ExperimentConfig::default(), &cfg);
            let vs = nn::VarStore::new(Device::Cpu);
            let net = PolicyNet::new(&vs.root(), &cfg, shape, 4.0);
            let opts = (Kind::Float, Device::Cpu);
            let mut obs = ObservationBatch::zeros(shape);
            obs.maps = obs.maps.rand_like();
            obs.local = obs.local.rand_like();
            obs.state = Tensor::randn([1, STATE_FEATURES as i64], opts);
            if let Some(f) = &obs.feasible {
                obs.feasible = Some(f.rand_like().gt(0.5).to_kind(Kind::Float));
            }
            let state = LstmState {
                h: Tensor::randn([1, cfg.lstm_hidden], opts),
                c: Tensor::randn([1, cfg.lstm_hidden], opts),
            };
            let (heads, stepped) = tch::no_grad(|| net.step(&obs, &state));
            let (action, acted) = tch::no_grad(|| net.act(&obs, &state));
            // The same up to the rounding of the two convolution paths.
            let close = |a: &Tensor, b: &Tensor| a.allclose(b, 1e-5, 1e-5, false);
            assert!(
                close(&action, &heads.mean),
                "{action:?} against {:?}",
                heads.mean
            );
            assert!(close(&acted.h, &stepped.h) && close(&acted.c, &stepped.c));
        }
    }

    /// A grid-head network's heads on one blank observation whose mask
    /// allows only the points in `feasible` of a 5 × 5 grid over ±4 m.
    fn grid_heads(feasible: &[usize]) -> Heads {
        let cfg = NetworkConfig {
            action_grid: Some(ActionGrid { points_per_side: 5 }),
            ..NetworkConfig::default()
        };
        let shape = ObservationShape::of(&ExperimentConfig::default(), &cfg);
        let vs = nn::VarStore::new(Device::Cpu);
        let net = PolicyNet::new(&vs.root(), &cfg, shape, 4.0);
        let mut obs = ObservationBatch::zeros(shape);
        let mut mask = vec![0.0f32; 25];
        for &i in feasible {
            mask[i] = 1.0;
        }
        obs.feasible = Some(Tensor::from_slice(&mask).view([1, 5, 5]));
        tch::no_grad(|| net.step(&obs, &LstmState::zeros(1, cfg.lstm_hidden)).0)
    }

    fn point(t: &Tensor) -> (f64, f64) {
        (t.double_value(&[0, 0]), t.double_value(&[0, 1]))
    }

    #[test]
    fn the_grid_head_acts_and_samples_only_feasible_points() {
        // Points 3 (δ = (2, −4)), 12 (δ = 0) and 19 (δ = (4, 2)).
        let heads = grid_heads(&[3, 12, 19]);
        let allowed = [(2.0, -4.0), (0.0, 0.0), (4.0, 2.0)];
        assert!(allowed.contains(&point(&heads.mean)));
        tch::manual_seed(3);
        let mut seen = std::collections::HashSet::new();
        for _ in 0..60 {
            let a = heads.sample();
            let p = point(&a);
            assert!(allowed.contains(&p), "sampled {p:?}");
            seen.insert(format!("{p:?}"));
            // A sampled point's log-probability is its entry of the distribution.
            let lp = heads.log_prob(&a).double_value(&[0]);
            assert!(lp > -2.0 && lp <= 0.0, "{lp}");
        }
        assert_eq!(
            seen.len(),
            3,
            "a near-uniform start reaches every feasible point"
        );
        let entropy = heads.entropy().double_value(&[0]);
        assert!(entropy > 0.0 && entropy <= 3f64.ln() + 1e-6, "{entropy}");
        assert!(heads.spread_m() > 1.0);
    }

    #[test]
    fn grid_cross_entropy_targets_the_nearest_feasible_points() {
        let heads = grid_heads(&[3, 12, 19]);
        let ActionDistribution::Grid { log_probs, .. } = &heads.distribution else {
            panic!("a grid head");
        };
        // A label at δ = (3.6, 2.4): nearest feasible point 19.
        let label = Tensor::from_slice(&[3.6f32, 2.4]).view([1, 2]);
        let one = Tensor::ones([1, 1], (Kind::Float, Device::Cpu));
        let hard = heads
            .grid_cross_entropy(&label.unsqueeze(1), &one, 0.0)
            .unwrap();
        let want = -log_probs.double_value(&[0, 19]);
        assert!((hard.double_value(&[0]) - want).abs() < 1e-5);
        // A label inside an infeasible region is moved to feasible points only:
        // the spread target's cross-entropy stays finite.
        let blocked = Tensor::from_slice(&[-4.0f32, 4.0]).view([1, 2]);
        let soft = heads
            .grid_cross_entropy(&blocked.unsqueeze(1), &one, 0.5)
            .unwrap()
            .double_value(&[0]);
        assert!(soft.is_finite() && soft < 10.0, "{soft}");
        // Two alternatives, 3 : 1, on points 19 and 3: the mixture's cross-entropy.
        let two = Tensor::from_slice(&[4.0f32, 2.0, 2.0, -4.0]).view([1, 2, 2]);
        let weights = Tensor::from_slice(&[0.75f32, 0.25]).view([1, 2]);
        let mixed = heads
            .grid_cross_entropy(&two, &weights, 0.0)
            .unwrap()
            .double_value(&[0]);
        let want =
            -0.75 * log_probs.double_value(&[0, 19]) - 0.25 * log_probs.double_value(&[0, 3]);
        assert!((mixed - want).abs() < 1e-5, "{mixed} vs {want}");
    }
}
