//! The policy network laid out for acting: one observation per call, as
//! the recommender runs it, in three dozen libtorch operations on tensors
//! allocated once.
//!
//! [`PolicyNet::step`] runs the same network as about ninety small
//! operations that each allocate their result, which for one observation
//! cost more than its 3.7 million multiply-adds. Here every convolution is
//! one matrix product over its patches, whose columns go tap by tap with
//! each tap's input channels together (the weights are permuted to match
//! once). A layer's output is position-major, so the next layer's patches
//! are rows of it picked by one `index_select`, a zero row standing in for
//! the padding; the last layer's is channel-major, as the encoder's fully
//! connected layer reads it. The first layer's patches are gathered on the
//! host while the observation is staged. Every product writes into a view
//! of the buffer the next one reads (the codes beside the state, the
//! LSTM's input x beside its h), and the LSTM's input and recurrent
//! products are one. The actor's outputs are read back and decoded on the
//! host: the grid's most likely feasible point, or the Gaussian's mean.
//!
//! Acting is deterministic and gives the heads' mode of [`PolicyNet::step`]
//! to float rounding (its products are summed in another order). It is not
//! differentiable, and the recommender is its only user.

use anyhow::{anyhow, bail, Context};
use tch::{Device, Kind, Tensor};

use super::coders::{conv_side, Encoder};
use super::heads::INFEASIBLE_LOGIT;
use super::net::{Head, PolicyNet};
use super::shape::ObservationShape;
use crate::geometry::Vec2;
use crate::learned::policy::torch_message;
use crate::observation::{PolicyObservation, STATE_FEATURES};

const FLOAT: (Kind, Device) = (Kind::Float, Device::Cpu);

/// The network of a [`PolicyNet`] for acting, with its LSTM state.
pub struct ActingNet {
    shape: ObservationShape,
    action_half_extent_m: f64,
    head: ActingHead,
    /// The map encoder, then the egocentric grid's.
    encoders: [ActingEncoder; 2],
    /// The observation's maps, channel-major, refilled each call.
    planes: Vec<f32>,
    /// The host side of `staged`: both first layers' patches, then the
    /// state. Entries in the padding are never written, so stay zero.
    host: Vec<f32>,
    /// The staged observation, [host.len()]; the first layers' patches and
    /// `state` are views of it.
    staged: Tensor,
    /// The state features in `staged`, [1, 6].
    state: Tensor,
    /// Where the state goes beside the two codes: the last six entries of
    /// the first fully connected layer's input.
    joint_state: Tensor,
    /// The two fully connected layers; the second writes x of [x | h].
    fc: [Affine; 2],
    /// The LSTM's gate pre-activations from [x | h] at once, in the order
    /// input, forget, output, cell: the sigmoid gates side by side.
    gates: Affine,
    /// Views of the gates, [1, 3·lstm_hidden] and [1, lstm_hidden].
    sigmoid_gates: Tensor,
    cell_gate: Tensor,
    /// Views of the gates, [1, lstm_hidden] each.
    input_gate: Tensor,
    forget_gate: Tensor,
    output_gate: Tensor,
    /// The LSTM's cell state, [1, lstm_hidden].
    c: Tensor,
    /// tanh of `c`, [1, lstm_hidden].
    tanh_c: Tensor,
    /// h, [1, lstm_hidden]: the second half of [x | h].
    h: Tensor,
    actor: Affine,
    /// The actor's outputs read back.
    outputs: Vec<f32>,
}

/// What the actor's outputs mean.
enum ActingHead {
    /// The first two are the Gaussian's mean before its tanh.
    Gaussian,
    /// One logit per point of the grid.
    Grid(crate::observation::ActionGrid),
}

/// `out = [relu](bias + left · right)`, into `out`. (libtorch's fused
/// `_addmm_activation` drops a one-dimensional bias for a one-row `left`
/// on the CPU, so the ReLU is an operation of its own.)
struct Affine {
    bias: Tensor,
    left: Tensor,
    right: Tensor,
    out: Tensor,
    relu: bool,
}

impl Affine {
    fn run(&mut self) -> Result<(), tch::TchError> {
        let _ = self.bias.f_addmm_out(&self.out, &self.left, &self.right)?;
        if self.relu {
            let _ = self.out.f_relu_()?;
        }
        Ok(())
    }
}

/// An encoder as gathers and products.
struct ActingEncoder {
    /// How the first layer's patches are gathered on the host.
    first: FirstPatches,
    /// Each later layer's patches, picked as rows of the layer before's
    /// output: (that output, the row of each patch entry, the patches).
    gathers: Vec<(Tensor, Tensor, Tensor)>,
    /// The convolutions, then the fully connected layer into the code.
    products: Vec<Affine>,
}

impl ActingEncoder {
    fn run(&mut self) -> Result<(), tch::TchError> {
        let (first, rest) = self
            .products
            .split_first_mut()
            .expect("an encoder has layers");
        first.run()?;
        let (convolutions, fc) = rest.split_at_mut(self.gathers.len());
        for ((source, rows, patches), product) in self.gathers.iter().zip(convolutions) {
            let _ = source.f_index_select_out(patches, 0, rows)?;
            product.run()?;
        }
        fc.iter_mut().try_for_each(Affine::run)
    }
}

/// The first layer's patches, tap-major: row (ki, kj, c) holds, for each
/// output position (oy, ox), input pixel (c, oy·stride + ki − k/2,
/// ox·stride + kj − k/2), or 0 in the padding. With the input's rows split
/// by column phase (column mod stride), each output row's stretch of a
/// patch row is one contiguous copy.
struct FirstPatches {
    channels: usize,
    side: usize,
    kernel: usize,
    stride: usize,
    out_side: usize,
    /// For each kernel offset, the output indices o whose input index
    /// o·stride + offset − k/2 lies inside the input: [first, end).
    inside: Vec<(usize, usize)>,
    /// The input by phase: entry ((c·side + y)·stride + p)·phase_len + j
    /// is pixel (c, y, j·stride + p).
    phases: Vec<f32>,
}

impl FirstPatches {
    fn new(channels: usize, side: usize, kernel: usize, stride: usize) -> Self {
        let pad = kernel / 2;
        let out_side = conv_side(side as i64, kernel as i64, stride as i64) as usize;
        let inside = (0..kernel)
            .map(|offset| {
                let first = pad.saturating_sub(offset).div_ceil(stride).min(out_side);
                let end = (side + pad)
                    .saturating_sub(offset)
                    .div_ceil(stride)
                    .min(out_side);
                (first, end.max(first))
            })
            .collect();
        Self {
            channels,
            side,
            kernel,
            stride,
            out_side,
            inside,
            phases: vec![0.0; channels * side * stride * side.div_ceil(stride)],
        }
    }

    fn len(&self) -> usize {
        self.kernel * self.kernel * self.channels * self.out_side * self.out_side
    }

    /// Writes the patches of `image` ([channels, side, side], row-major)
    /// into `out`, whose entries in the padding are left as they are (zero).
    fn gather(&mut self, image: &[f32], out: &mut [f32]) {
        let (side, stride, pad) = (self.side, self.stride, self.kernel / 2);
        let phase_len = side.div_ceil(stride);
        for (row, phased) in image
            .chunks_exact(side)
            .zip(self.phases.chunks_exact_mut(stride * phase_len))
        {
            for (j, pixels) in row.chunks(stride).enumerate() {
                for (p, &v) in pixels.iter().enumerate() {
                    phased[p * phase_len + j] = v;
                }
            }
        }
        let cols = self.out_side * self.out_side;
        let mut rows = out.chunks_exact_mut(cols);
        for (ki, &(y0, y1)) in self.inside.iter().enumerate() {
            for (kj, &(x0, x1)) in self.inside.iter().enumerate() {
                for c in 0..self.channels {
                    let row = rows.next().expect("one row per kernel offset and channel");
                    // The first input column read, as (phase, index in the phase).
                    let x = x0 * stride + kj - pad;
                    let (p, j) = (x % stride, x / stride);
                    for oy in y0..y1 {
                        let y = oy * stride + ki - pad;
                        let start = ((c * side + y) * stride + p) * phase_len + j;
                        let at = oy * self.out_side;
                        row[at + x0..at + x1].copy_from_slice(&self.phases[start..start + x1 - x0]);
                    }
                }
            }
        }
    }
}

/// For each output position of a convolution padded by k/2 (row-major)
/// and each tap of its kernel (row-major), the input position it reads
/// (row-major), or `None` in the padding.
fn tap_sources(side: usize, kernel: usize, stride: usize) -> Vec<Option<usize>> {
    let pad = kernel / 2;
    let out = conv_side(side as i64, kernel as i64, stride as i64) as usize;
    let mut sources = Vec::with_capacity(out * out * kernel * kernel);
    for (oy, ox) in (0..out).flat_map(|oy| (0..out).map(move |ox| (oy, ox))) {
        for (ki, kj) in (0..kernel).flat_map(|ki| (0..kernel).map(move |kj| (ki, kj))) {
            let iy = (oy * stride + ki).checked_sub(pad).filter(|&y| y < side);
            let ix = (ox * stride + kj).checked_sub(pad).filter(|&x| x < side);
            sources.push(iy.zip(ix).map(|(y, x)| y * side + x));
        }
    }
    sources
}

/// A weight or bias as a tensor of its own, outside autograd.
fn detached(t: &Tensor) -> Tensor {
    t.detach().contiguous()
}

fn bias_of(layer_bias: &Option<Tensor>) -> Tensor {
    detached(
        layer_bias
            .as_ref()
            .expect("the network's layers are built with biases"),
    )
}

impl ActingEncoder {
    /// The encoder whose first layer reads `first_patches` (tap-major,
    /// staged from the host as `first` gathers them) and whose code goes to
    /// `code` ([1, latent]).
    fn new(encoder: &Encoder, first_patches: Tensor, first: FirstPatches, code: Tensor) -> Self {
        let stride = encoder.stride as usize;
        let last = encoder.convs.len() - 1;
        let (mut side, mut channels) = (first.side, first.channels);
        let mut gathers = Vec::new();
        let mut products = Vec::new();
        // The previous layer's output with its zero row: what the next gathers from.
        let mut previous: Option<Tensor> = None;
        for (i, conv) in encoder.convs.iter().enumerate() {
            let [out_channels, _, kernel, _] = conv.ws.size()[..] else {
                unreachable!("a 2-d convolution has a 4-d weight")
            };
            let out_side = conv_side(side as i64, kernel, stride as i64);
            let positions = out_side * out_side;
            let columns = kernel * kernel * channels as i64;
            // [positions, columns], as a view.
            let patches = match &previous {
                None => first_patches.tr(),
                Some(source) => {
                    let zero_row = (side * side) as i64;
                    let rows: Vec<i64> = tap_sources(side, kernel as usize, stride)
                        .iter()
                        .map(|s| s.map_or(zero_row, |p| p as i64))
                        .collect();
                    let picked = Tensor::zeros([rows.len() as i64, channels as i64], FLOAT);
                    let patches = picked.view([positions, columns]);
                    gathers.push((source.shallow_clone(), Tensor::from_slice(&rows), picked));
                    patches
                }
            };
            // Weight columns as the patches': tap by tap, channels together.
            let weight = detached(
                &conv
                    .ws
                    .permute([0, 2, 3, 1])
                    .reshape([out_channels, columns]),
            );
            let bias = bias_of(&conv.bs);
            if i == last {
                // Channel-major, as the fully connected layer reads it.
                let out = Tensor::zeros([out_channels, positions], FLOAT);
                products.push(Affine {
                    bias: bias.view([out_channels, 1]),
                    left: weight,
                    right: patches.tr(),
                    out: out.shallow_clone(),
                    relu: true,
                });
                products.push(Affine {
                    bias: bias_of(&encoder.fc.bs),
                    left: out.view([1, -1]),
                    right: detached(&encoder.fc.ws.tr()),
                    out: code.shallow_clone(),
                    relu: true,
                });
            } else {
                // Position-major, and a zero row for the next layer's padding.
                let out = Tensor::zeros([positions + 1, out_channels], FLOAT);
                products.push(Affine {
                    bias,
                    left: patches,
                    right: detached(&weight.tr()),
                    out: out.narrow(0, 0, positions),
                    relu: true,
                });
                previous = Some(out);
            }
            side = out_side as usize;
            channels = out_channels as usize;
        }
        Self {
            first,
            gathers,
            products,
        }
    }
}

impl ActingNet {
    /// The acting form of `net`, its weights copied, with a zero LSTM state.
    pub fn new(net: &PolicyNet) -> Self {
        tch::no_grad(|| Self::build(net))
    }

    fn build(net: &PolicyNet) -> Self {
        let shape = net.shape();
        let cfg = net.config();
        let features = STATE_FEATURES as i64;
        let first_of = |encoder: &Encoder, channels: i64, side: i64| {
            let kernel = encoder.convs[0].ws.size()[2] as usize;
            let stride = encoder.stride as usize;
            FirstPatches::new(channels as usize, side as usize, kernel, stride)
        };
        let map_first = first_of(&net.map_encoder, shape.map_channels, shape.map_side);
        let local_first = first_of(&net.local_encoder, 1, shape.local_side);
        let (map_len, local_len) = (map_first.len() as i64, local_first.len() as i64);
        let staged = Tensor::zeros([map_len + local_len + features], FLOAT);
        // The first layer's patches in `staged`, [k²·channels, positions].
        let patches = |first: &FirstPatches, offset: i64| {
            let rows = (first.kernel * first.kernel * first.channels) as i64;
            staged
                .narrow(0, offset, first.len() as i64)
                .view([rows, -1])
        };
        let joint = Tensor::zeros([1, 2 * cfg.latent + features], FLOAT);
        let encoders = [
            ActingEncoder::new(
                &net.map_encoder,
                patches(&map_first, 0),
                map_first,
                joint.narrow(1, 0, cfg.latent),
            ),
            ActingEncoder::new(
                &net.local_encoder,
                patches(&local_first, map_len),
                local_first,
                joint.narrow(1, cfg.latent, cfg.latent),
            ),
        ];
        let state = staged
            .narrow(0, map_len + local_len, features)
            .view([1, features]);
        let joint_state = joint.narrow(1, 2 * cfg.latent, features);
        let linear = |layer: &tch::nn::Linear, left: &Tensor, out: Tensor, relu: bool| Affine {
            bias: bias_of(&layer.bs),
            left: left.shallow_clone(),
            right: detached(&layer.ws.tr()),
            out,
            relu,
        };
        let hidden = cfg.lstm_hidden;
        let fc1_out = Tensor::zeros([1, cfg.hidden[0]], FLOAT);
        let lstm_input = Tensor::zeros([1, cfg.hidden[1] + hidden], FLOAT);
        let h = lstm_input.narrow(1, cfg.hidden[1], hidden);
        let fc = [
            linear(&net.fc1, &joint, fc1_out.shallow_clone(), true),
            linear(
                &net.fc2,
                &fc1_out,
                lstm_input.narrow(1, 0, cfg.hidden[1]),
                true,
            ),
        ];
        // The network's gate order is input, forget, cell, output.
        let order: Vec<i64> = [0, 1, 3, 2]
            .iter()
            .flat_map(|g| g * hidden..(g + 1) * hidden)
            .collect();
        let order = Tensor::from_slice(&order);
        let weight = Tensor::cat(&[&net.lstm_ih.ws, &net.lstm_hh.ws], 1).index_select(0, &order);
        let gate_out = Tensor::zeros([1, 4 * hidden], FLOAT);
        let gates = Affine {
            bias: (bias_of(&net.lstm_ih.bs) + bias_of(&net.lstm_hh.bs)).index_select(0, &order),
            left: lstm_input.shallow_clone(),
            right: detached(&weight.tr()),
            out: gate_out.shallow_clone(),
            relu: false,
        };
        let gate = |g: i64, n: i64| gate_out.narrow(1, g * hidden, n * hidden);
        let head = match &net.head {
            Head::Gaussian(_) => ActingHead::Gaussian,
            Head::Grid { grid, .. } => ActingHead::Grid(*grid),
        };
        let actor_outputs = net.actor.ws.size()[0];
        let actor = linear(
            &net.actor,
            &h,
            Tensor::zeros([1, actor_outputs], FLOAT),
            false,
        );
        Self {
            shape,
            action_half_extent_m: net.action_half_extent_m(),
            head,
            encoders,
            planes: Vec::new(),
            host: vec![0.0; staged.size()[0] as usize],
            staged,
            state,
            joint_state,
            fc,
            gates,
            sigmoid_gates: gate(0, 3),
            cell_gate: gate(3, 1),
            input_gate: gate(0, 1),
            forget_gate: gate(1, 1),
            output_gate: gate(2, 1),
            c: Tensor::zeros([1, hidden], FLOAT),
            tanh_c: Tensor::zeros([1, hidden], FLOAT),
            h,
            actor,
            outputs: vec![0.0; actor_outputs as usize],
        }
    }

    /// Zeroes the LSTM state, as at the start of an episode.
    pub fn reset(&mut self) -> anyhow::Result<()> {
        let _ = self.h.f_zero_().map_err(torch)?;
        let _ = self.c.f_zero_().map_err(torch)?;
        Ok(())
    }

    /// The action δ (m, world frame, inside the action square) for `obs`:
    /// the heads' mode; advances the LSTM state.
    pub fn act(&mut self, obs: &PolicyObservation) -> anyhow::Result<Vec2> {
        self.shape.check(obs)?;
        self.stage(obs)?;
        tch::no_grad(|| self.forward()).map_err(torch)?;
        self.decode(obs)
    }

    /// Gathers the first layers' patches and copies them, with the state, into `staged`.
    fn stage(&mut self, obs: &PolicyObservation) -> anyhow::Result<()> {
        self.planes.clear();
        self.shape.push_maps(obs, &mut self.planes)?;
        let mut rest = &mut self.host[..];
        for (encoder, image) in self
            .encoders
            .iter_mut()
            .zip([&self.planes, &obs.local_grid])
        {
            let (patches, after) = rest.split_at_mut(encoder.first.len());
            encoder.first.gather(image, patches);
            rest = after;
        }
        rest.copy_from_slice(&obs.state);
        let host = Tensor::f_from_slice(&self.host).map_err(torch)?;
        self.staged.f_copy_(&host).map_err(torch)
    }

    fn forward(&mut self) -> Result<(), tch::TchError> {
        for encoder in &mut self.encoders {
            encoder.run()?;
        }
        self.joint_state.f_copy_(&self.state)?;
        for layer in &mut self.fc {
            layer.run()?;
        }
        self.gates.run()?;
        let _ = self.sigmoid_gates.f_sigmoid_()?;
        let _ = self.cell_gate.f_tanh_()?;
        // c ← f·c + i·g, h ← o·tanh(c)
        let _ = self.c.f_mul_(&self.forget_gate)?;
        let _ = self.c.f_addcmul_(&self.input_gate, &self.cell_gate)?;
        let _ = self.c.f_tanh_out(&self.tanh_c)?;
        let _ = self.output_gate.f_mul_out(&self.h, &self.tanh_c)?;
        self.actor.run()?;
        let n = self.outputs.len();
        self.actor.out.f_copy_data(&mut self.outputs, n)
    }

    /// δ from the actor's outputs read back.
    fn decode(&self, obs: &PolicyObservation) -> anyhow::Result<Vec2> {
        if let Some(bad) = self.outputs.iter().find(|v| !v.is_finite()) {
            bail!("the actor's output is not finite ({bad})");
        }
        let e = self.action_half_extent_m;
        match &self.head {
            ActingHead::Gaussian => {
                let mean = |a: f32| f64::from(a.tanh() * e as f32);
                Ok(Vec2::new(mean(self.outputs[0]), mean(self.outputs[1])))
            }
            ActingHead::Grid(grid) => {
                let feasible = obs
                    .feasible_actions
                    .as_ref()
                    .context("the observation lacks the action grid's feasibility")?;
                // The first of the largest masked logits, as argmax takes it.
                let masked = self
                    .outputs
                    .iter()
                    .zip(feasible)
                    .map(|(&logit, &f)| logit + (1.0 - f) * INFEASIBLE_LOGIT as f32);
                let (best, _) =
                    masked
                        .enumerate()
                        .fold((0, f32::NEG_INFINITY), |(bi, bv), (i, v)| {
                            if v > bv {
                                (i, v)
                            } else {
                                (bi, bv)
                            }
                        });
                Ok(grid.delta(best, e))
            }
        }
    }
}

fn torch(e: tch::TchError) -> anyhow::Error {
    anyhow!(torch_message(e))
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use rand::{Rng, SeedableRng};
    use tch::nn;

    use super::*;
    use crate::config::ExperimentConfig;
    use crate::learned::network::{ActionHead, LstmState, NetworkConfig, ObservationBatch};
    use crate::observation::{ActionGrid, MapFrame};

    /// A random observation of `shape`, the robot in cell `cell`.
    pub(super) fn observation(
        shape: ObservationShape,
        cell: usize,
        rng: &mut impl Rng,
    ) -> PolicyObservation {
        let cells = (shape.belief_side * shape.belief_side) as usize;
        let local = (shape.local_side * shape.local_side) as usize;
        let mut position = vec![0.0; cells];
        position[cell] = 1.0;
        let mut state = [0.0; STATE_FEATURES];
        state
            .iter_mut()
            .for_each(|v| *v = rng.random_range(-1.0..1.0));
        PolicyObservation {
            entropy: (0..cells).map(|_| rng.random_range(0.0..1.0)).collect(),
            position,
            robot_cell: Some(cell),
            blocked: (0..cells)
                .map(|_| rng.random_range(0.0..1.0))
                .collect::<Arc<[f32]>>(),
            local_grid: (0..local)
                .map(|_| f32::from(rng.random_bool(0.3)))
                .collect(),
            state,
            feasible_actions: shape.action_grid.map(|g| {
                (0..g.points())
                    .map(|_| f32::from(rng.random_bool(0.6)))
                    .collect()
            }),
            extra_maps: (0..shape.extras.channels() * cells)
                .map(|_| rng.random_range(0.0..1.0))
                .collect(),
        }
    }

    #[test]
    fn acting_gives_the_heads_mode_of_each_step_with_the_state_carried() {
        let grid = ActionHead::Grid(ActionGrid {
            points_per_side: 17,
        });
        let gaussian = NetworkConfig::default().action_head;
        let exp = ExperimentConfig::default();
        // The last: the coarse scale and frontier's path, four channels more.
        for (action_head, obstacle_map, map_frame, context_cells) in [
            (gaussian, false, MapFrame::World, None),
            (grid, false, MapFrame::World, None),
            (grid, true, MapFrame::Robot, None),
            (grid, true, MapFrame::World, Some(4)),
        ] {
            tch::manual_seed(11);
            let cfg = NetworkConfig {
                action_head,
                obstacle_map,
                map_frame,
                context_cells,
                frontier_path: context_cells.is_some(),
                ..NetworkConfig::default()
            };
            let shape = ObservationShape::of(&exp, &cfg);
            let paper_channels = 2 + i64::from(obstacle_map);
            let extra = if context_cells.is_some() { 4 } else { 0 };
            assert_eq!(shape.map_channels, paper_channels + extra);
            let vs = nn::VarStore::new(Device::Cpu);
            let net = PolicyNet::new(&vs.root(), &cfg, shape, 4.0);
            // Spread the actor so that its outputs differ well beyond rounding.
            tch::no_grad(|| {
                let mut ws = net.actor.ws.shallow_clone();
                ws.copy_(&(Tensor::randn(ws.size(), FLOAT) * 0.3));
            });
            let mut acting = ActingNet::new(&net);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
            let mut state = LstmState::zeros(1, cfg.lstm_hidden);
            let mut seen = Vec::new();
            for step in 0..5 {
                let obs = observation(shape, 37 * step + 5, &mut rng);
                let batch = ObservationBatch::from_observations(shape, &[&obs]).unwrap();
                let (heads, next) = tch::no_grad(|| net.step(&batch, &state)).unwrap();
                state = next;
                let want = Vec2::new(
                    heads.mode.double_value(&[0, 0]),
                    heads.mode.double_value(&[0, 1]),
                );
                let got = acting.act(&obs).unwrap();
                assert!(
                    (got - want).norm() < 1e-5,
                    "{action_head:?}, step {step}: acting gave {got}, the step's mode is {want}"
                );
                seen.push(got);
            }
            assert!(
                seen.windows(2).any(|w| (w[0] - w[1]).norm() > 1e-3),
                "actions vary: {seen:?}"
            );
            // A reset starts the sequence afresh.
            acting.reset().unwrap();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
            let again = acting.act(&observation(shape, 5, &mut rng)).unwrap();
            assert_eq!(again, seen[0]);
        }
    }

    /// Weights grown into a network with four more map channels act as
    /// they did: the same action on the channels they share, whatever the
    /// new channels hold. Loaded without growing, they are refused.
    #[test]
    fn a_grown_network_acts_as_the_one_it_grew_from() {
        let exp = ExperimentConfig::default();
        let small_cfg = NetworkConfig {
            action_head: ActionHead::Grid(ActionGrid {
                points_per_side: 17,
            }),
            ..NetworkConfig::default()
        };
        let big_cfg = NetworkConfig {
            context_cells: Some(4),
            frontier_path: true,
            ..small_cfg.clone()
        };
        tch::manual_seed(5);
        let (small_shape, big_shape) = (
            ObservationShape::of(&exp, &small_cfg),
            ObservationShape::of(&exp, &big_cfg),
        );
        let small_vs = nn::VarStore::new(Device::Cpu);
        let small = PolicyNet::new(&small_vs.root(), &small_cfg, small_shape, 4.0);
        tch::no_grad(|| {
            let mut ws = small.actor.ws.shallow_clone();
            ws.copy_(&(Tensor::randn(ws.size(), FLOAT) * 0.3));
        });
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("small.safetensors");
        crate::learned::network::save_weights(&small_vs, &file).unwrap();
        let big_vs = nn::VarStore::new(Device::Cpu);
        let big = PolicyNet::new(&big_vs.root(), &big_cfg, big_shape, 4.0);
        let refused = crate::learned::network::load_weights(&big_vs, &file).unwrap_err();
        assert!(
            format!("{refused:#}").contains("the network needs"),
            "{refused:#}"
        );
        let grown = crate::learned::network::grow_weights(&big_vs, &file).unwrap();
        assert!(
            grown.contains(&"map_encoder.conv0.weight".to_string()),
            "{grown:?}"
        );
        let (mut small_acting, mut big_acting) = (ActingNet::new(&small), ActingNet::new(&big));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for step in 0..4 {
            let obs = observation(big_shape, 41 * step + 3, &mut rng);
            let plain = PolicyObservation {
                extra_maps: Vec::new(),
                ..obs.clone()
            };
            let (want, got) = (
                small_acting.act(&plain).unwrap(),
                big_acting.act(&obs).unwrap(),
            );
            assert!(
                (got - want).norm() < 1e-6,
                "step {step}: {got} against {want}"
            );
        }
        // A network may grow, never shrink.
        let shrunk =
            crate::learned::network::grow_weights(&small_vs, &dir.path().join("big.safetensors"));
        assert!(shrunk.is_err());
        crate::learned::network::save_weights(&big_vs, &dir.path().join("big.safetensors"))
            .unwrap();
        let shrunk =
            crate::learned::network::grow_weights(&small_vs, &dir.path().join("big.safetensors"))
                .unwrap_err();
        assert!(
            format!("{shrunk:#}").contains("only be larger"),
            "{shrunk:#}"
        );
    }
}
