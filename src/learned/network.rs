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
use crate::observation::{PolicyObservation, STATE_FEATURES};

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
}

/// The frame of the policy's belief-resolution maps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MapFrame {
    /// The SPEC's maps: side × side over the world, with the robot's cell
    /// marked in channel 1.
    #[default]
    World,
    /// The same maps shifted so that the robot's cell is the centre of a
    /// (2·side − 1)² grid, which covers the whole world from any cell;
    /// channel 1 marks the cells inside the world instead of the robot's.
    /// Convolutions are translation-equivariant, so "unexplored space to the
    /// left" looks the same wherever the robot is, which the world frame
    /// leaves for the fully connected layers to learn.
    Robot,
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
        check::positive("network.initial_std_m", self.initial_std_m)
    }
}

/// Sizes of the observation the network is built for: map sides from the
/// experiment, map channels and frame from the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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
        }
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
        if self.map_frame == MapFrame::Robot && obs.robot_cell.is_none() {
            bail!("observation has the robot outside the belief lattice; robot-frame maps need its cell");
        }
        Ok(())
    }

    /// Appends the map channels of `obs` (checked) in this shape's frame.
    fn push_maps(&self, obs: &PolicyObservation, out: &mut Vec<f32>) {
        let with_obstacles = self.map_channels == 3;
        match self.map_frame {
            MapFrame::World => {
                out.extend_from_slice(&obs.entropy);
                out.extend_from_slice(&obs.position);
                if with_obstacles {
                    out.extend_from_slice(&obs.blocked);
                }
            }
            MapFrame::Robot => {
                let side = self.belief_side as usize;
                let cell = obs.robot_cell.expect("checked");
                let (col, row) = (cell % side, cell / side);
                // Map cell (a, b) of the (2·side − 1)² grid shows world cell
                // (row + a − (side − 1), col + b − (side − 1)).
                let shifted = |a: usize, b: usize| -> Option<usize> {
                    let r = (row + a).checked_sub(side - 1)?;
                    let c = (col + b).checked_sub(side - 1)?;
                    (r < side && c < side).then_some(r * side + c)
                };
                let m = self.map_side as usize;
                let channel = |out: &mut Vec<f32>, inside: &dyn Fn(usize) -> f32, outside: f32| {
                    for a in 0..m {
                        for b in 0..m {
                            out.push(shifted(a, b).map_or(outside, inside));
                        }
                    }
                };
                channel(out, &|c| obs.entropy[c], 0.0);
                channel(out, &|_| 1.0, 0.0);
                if with_obstacles {
                    // Outside the world is as blocked as a wall.
                    channel(out, &|c| obs.blocked[c], 1.0);
                }
            }
        }
    }
}

/// A batch of observations as tensors: `maps` [N, C, s, s] (channel 0 the
/// entropy in bits, channel 1 the robot-cell one-hot (world frame) or the
/// inside-the-world mask (robot frame), with C = 3 channel 2 the obstacle
/// fraction; row = y, column = x), `local` [N, 1, l, l] (1 = occupied, row
/// = forward, column = left, as in [`crate::observation::LocalGrid`]) and
/// `state` [N, 6] (the normalised robot state of [`PolicyObservation`]).
#[derive(Debug)]
pub struct ObservationBatch {
    pub maps: Tensor,
    pub local: Tensor,
    pub state: Tensor,
}

impl ObservationBatch {
    /// One all-zero observation of `shape` (for probing and tracing a network).
    pub fn zeros(shape: ObservationShape) -> Self {
        let (c, m, l) = (shape.map_channels, shape.map_side, shape.local_side);
        let opts = (Kind::Float, Device::Cpu);
        Self {
            maps: Tensor::zeros([1, c, m, m], opts),
            local: Tensor::zeros([1, 1, l, l], opts),
            state: Tensor::zeros([1, STATE_FEATURES as i64], opts),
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
        for o in obs {
            shape.check(o)?;
            shape.push_maps(o, &mut maps);
            local.extend_from_slice(&o.local_grid);
            state.extend_from_slice(&o.state);
        }
        Ok(Self::from_parts(shape, obs.len(), &maps, &local, &state))
    }

    /// From flat row-major buffers of `n` observations, laid out as the tensors.
    pub fn from_parts(
        shape: ObservationShape,
        n: usize,
        maps: &[f32],
        local: &[f32],
        state: &[f32],
    ) -> Self {
        let n = n as i64;
        Self {
            maps: Tensor::from_slice(maps).view([
                n,
                shape.map_channels,
                shape.map_side,
                shape.map_side,
            ]),
            local: Tensor::from_slice(local).view([n, 1, shape.local_side, shape.local_side]),
            state: Tensor::from_slice(state).view([n, STATE_FEATURES as i64]),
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

/// What the heads give for a batch: the Gaussian over δ (m, world frame)
/// and the value.
#[derive(Debug)]
pub struct Heads {
    /// Mean of δ, [N, 2], m; inside the action square.
    pub mean: Tensor,
    /// Log standard deviation of δ, [N, 2], ln m.
    pub log_std: Tensor,
    /// State value, [N], in units of the normalised episode reward.
    pub value: Tensor,
}

fn conv_side(side: i64, kernel: i64, stride: i64) -> i64 {
    (side + 2 * (kernel / 2) - kernel) / stride + 1
}

struct Encoder {
    convs: Vec<nn::Conv2D>,
    fc: nn::Linear,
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
        (Self { convs, fc }, sides)
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        let mut h = x.shallow_clone();
        for c in &self.convs {
            h = h.apply(c).relu();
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
        // The actor starts near δ = 0 with the configured spread: small mean
        // weights, and log-std rows that ignore the input at first.
        let actor = nn::linear(
            root / "actor",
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

    /// The two codes, [N, latent] each.
    fn codes(&self, obs: &ObservationBatch) -> (Tensor, Tensor) {
        (
            self.map_encoder.forward(&obs.maps),
            self.local_encoder.forward(&obs.local),
        )
    }

    /// The LSTM input of every observation, [N, hidden[1]], and the two codes.
    fn features(&self, obs: &ObservationBatch) -> (Tensor, Tensor, Tensor) {
        let (zm, zl) = self.codes(obs);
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

    fn heads(&self, h: &Tensor) -> Heads {
        let a = h.apply(&self.actor);
        let mean = a.narrow(1, 0, 2).tanh() * self.action_half_extent_m;
        let log_std = a
            .narrow(1, 2, 2)
            .clamp(self.cfg.log_std_min, self.cfg.log_std_max);
        let value = h.apply(&self.critic).squeeze_dim(1);
        Heads {
            mean,
            log_std,
            value,
        }
    }

    /// One policy step for a batch of N independent episodes.
    pub fn step(&self, obs: &ObservationBatch, state: &LstmState) -> (Heads, LstmState) {
        let (x, _, _) = self.features(obs);
        let next = self.lstm_step(&x, state);
        (self.heads(&next.h), next)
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
        let (x, zm, zl) = self.features(obs);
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
        (self.heads(&h), recon)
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

/// Reads a safetensors file into the variables of `vs`, refusing it unless
/// it holds exactly the variables of the network, with the same shapes,
/// float values and no NaN or infinity. Every error names the file.
pub fn load_weights(vs: &nn::VarStore, path: &Path) -> anyhow::Result<()> {
    let shown = path.display();
    if !path.is_file() {
        bail!("policy weights {shown}: no such file");
    }
    let tensors: HashMap<String, Tensor> = Tensor::read_safetensors(path)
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
                "policy weights {shown}: tensor `{name}` has shape {:?}, the network needs {:?} (the observation or the [network] settings — sizes, obstacle_map, map_frame — differ from the ones it was trained with)",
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

/// Saves the variables of `vs` as safetensors, through a temporary file so
/// that a crash never leaves a truncated file under `path`.
pub fn save_weights(vs: &nn::VarStore, path: &Path) -> anyhow::Result<()> {
    let tmp = path.with_extension("tmp.safetensors");
    vs.save(&tmp)
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot move {} to {}", tmp.display(), path.display()))
}
