//! The policy network: encoders, the fully connected layers, the LSTM
//! and the actor and critic heads.

use tch::nn;
use tch::{Device, Kind, Tensor};

use super::batch::ObservationBatch;
use super::coders::{Decoder, Encoder};
use super::config::{ActionHead, GaussianHead, NetworkConfig};
use super::heads::{grid_mask, masked_logits, ActionDistribution, Heads, LstmState};
use super::shape::ObservationShape;
use crate::observation::{ActionGrid, STATE_FEATURES};

/// What a policy step gives: `T` and the LSTM state after the step.
pub type Stepped<T> = anyhow::Result<(T, LstmState)>;

/// The policy network. Build it in a [`nn::VarStore`]; variable names are
/// stable (`map_encoder.conv0.weight`, …, `lstm.ih.weight`, `actor.weight`),
/// and a weights file must hold exactly these names with these shapes.
pub struct PolicyNet {
    cfg: NetworkConfig,
    shape: ObservationShape,
    action_half_extent_m: f64,
    pub(super) map_encoder: Encoder,
    pub(super) local_encoder: Encoder,
    map_decoder: Decoder,
    local_decoder: Decoder,
    pub(super) fc1: nn::Linear,
    pub(super) fc2: nn::Linear,
    pub(super) lstm_ih: nn::Linear,
    pub(super) lstm_hh: nn::Linear,
    pub(super) actor: nn::Linear,
    critic: nn::Linear,
    pub(super) head: Head,
}

/// What the actor's outputs mean, with what reading them needs.
pub(super) enum Head {
    /// Mean and log-std of δ (2 + 2 outputs).
    Gaussian(GaussianHead),
    /// One logit per point of the grid.
    Grid {
        grid: ActionGrid,
        /// δ of each point, [G², 2], m (a constant, not a weight).
        points: Tensor,
    },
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
        let actor = match &cfg.action_head {
            ActionHead::Gaussian(gaussian) => {
                gaussian_actor(&(root / "actor"), cfg.lstm_hidden, gaussian)
            }
            // Near-uniform over the feasible points at first.
            ActionHead::Grid(grid) => nn::linear(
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
        let head = match cfg.action_head {
            ActionHead::Gaussian(gaussian) => Head::Gaussian(gaussian),
            ActionHead::Grid(grid) => {
                let n = grid.points();
                let flat: Vec<f32> = (0..n)
                    .flat_map(|i| {
                        let d = grid.delta(i, action_half_extent_m);
                        [d.x as f32, d.y as f32]
                    })
                    .collect();
                let points = Tensor::from_slice(&flat).view([n as i64, 2]);
                Head::Grid { grid, points }
            }
        };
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
            head,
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

    /// The two encoders' codes of every observation, map code then local
    /// code: [N, 2 · latent].
    pub fn codes(&self, obs: &ObservationBatch) -> Tensor {
        let (zm, zl) = self.encode(obs);
        Tensor::cat(&[zm, zl], 1)
    }

    /// The map and the local encoder's codes.
    fn encode(&self, obs: &ObservationBatch) -> (Tensor, Tensor) {
        (
            self.map_encoder.forward(&obs.maps),
            self.local_encoder.forward(&obs.local),
        )
    }

    /// The LSTM input, [N, hidden[1]], from the `codes` and the robot `state` [N, 6].
    fn features(&self, codes: &Tensor, state: &Tensor) -> Tensor {
        Tensor::cat(&[codes, state], 1)
            .apply(&self.fc1)
            .relu()
            .apply(&self.fc2)
            .relu()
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

    /// The LSTM over `x` [T, B, hidden[1]] from `init`, its state zeroed
    /// before step t of sequence b where `keep[t, b]` is 0.0: the outputs h,
    /// [T, B, lstm_hidden]. Each stretch of steps without a reset is one call
    /// of libtorch's fused LSTM (oneDNN's on the CPU), forward and backward
    /// in C++: a loop over steps in Rust was a dozen small libtorch ops per
    /// step each way and bound the PPO update. Its cell is
    /// [`Self::lstm_step`]'s (gates i, f, g, o; both biases), to rounding.
    fn lstm_sequence(&self, x: &Tensor, init: &LstmState, keep: &Tensor) -> anyhow::Result<Tensor> {
        let t = x.size()[0];
        let keep_host = Vec::<f32>::try_from(keep.flatten(0, -1))
            .map_err(|e| anyhow::anyhow!("reading the LSTM reset mask: {e}"))?;
        let b = keep.size()[1] as usize;
        // The steps at which some sequence starts afresh end a stretch.
        let resets = (1..t as usize).filter(|&k| keep_host[k * b..(k + 1) * b].contains(&0.0));
        let biases = [&self.lstm_ih.bs, &self.lstm_hh.bs].map(|bias| {
            bias.as_ref()
                .map(Tensor::shallow_clone)
                .ok_or_else(|| anyhow::anyhow!("the LSTM layers are built with biases"))
        });
        let [b_ih, b_hh] = biases;
        let params = [
            self.lstm_ih.ws.shallow_clone(),
            self.lstm_hh.ws.shallow_clone(),
            b_ih?,
            b_hh?,
        ];
        let mut s = init.masked(&keep.get(0));
        let mut outputs = Vec::new();
        let mut from = 0;
        for to in resets.chain([t as usize]) {
            if to > from {
                let (out, h, c) = x
                    .narrow(0, from as i64, (to - from) as i64)
                    .f_lstm(
                        &[s.h.unsqueeze(0), s.c.unsqueeze(0)],
                        &params,
                        true,
                        1,
                        0.0,
                        true,
                        false,
                        false,
                    )
                    .map_err(|e| anyhow::anyhow!("the fused LSTM: {e}"))?;
                outputs.push(out);
                s = LstmState {
                    h: h.squeeze_dim(0),
                    c: c.squeeze_dim(0),
                };
            }
            if to < t as usize {
                s = s.masked(&keep.get(to as i64));
            }
            from = to;
        }
        Ok(Tensor::cat(&outputs, 0))
    }

    /// The heads on LSTM outputs `h` [N, lstm_hidden]; `feasible` [N, G, G]
    /// is the observations' action-grid mask (for a grid head).
    fn heads(&self, h: &Tensor, feasible: Option<&Tensor>) -> anyhow::Result<Heads> {
        let a = h.apply(&self.actor);
        let value = h.apply(&self.critic).squeeze_dim(1);
        match &self.head {
            Head::Gaussian(gaussian) => Ok(Heads {
                mode: self.gaussian_mean(&a),
                distribution: ActionDistribution::Gaussian {
                    log_std: a
                        .narrow(1, 2, 2)
                        .clamp(gaussian.log_std_min, gaussian.log_std_max),
                },
                value,
            }),
            Head::Grid { grid, points } => {
                let feasible = grid_mask(feasible)?;
                let log_probs = masked_logits(&a, &feasible).log_softmax(1, Kind::Float);
                let best = log_probs.argmax(1, false);
                Ok(Heads {
                    mode: points.index_select(0, &best),
                    distribution: ActionDistribution::Grid {
                        log_probs,
                        feasible,
                        points: points.shallow_clone(),
                        grid: *grid,
                        half_extent_m: self.action_half_extent_m,
                    },
                    value,
                })
            }
        }
    }

    /// The Gaussian actor's mean δ from its outputs `a` [N, 4], m.
    fn gaussian_mean(&self, a: &Tensor) -> Tensor {
        a.narrow(1, 0, 2).tanh() * self.action_half_extent_m
    }

    /// One policy step for a batch of N independent episodes.
    pub fn step(&self, obs: &ObservationBatch, state: &LstmState) -> Stepped<Heads> {
        self.step_on_codes(&self.codes(obs), obs, state)
    }

    /// [`Self::step`] on the [`codes`](Self::codes) of `obs`, computed
    /// before: `obs` gives the robot state and the action mask.
    pub fn step_on_codes(
        &self,
        codes: &Tensor,
        obs: &ObservationBatch,
        state: &LstmState,
    ) -> Stepped<Heads> {
        let next = self.lstm_step(&self.features(codes, &obs.state), state);
        Ok((self.heads(&next.h, obs.feasible.as_ref())?, next))
    }

    /// Runs sequences: `obs` holds T·B observations, time-major (row t·B + b
    /// is step t of sequence b); `keep` [T, B] is 0.0 where an episode
    /// starts at that step (the LSTM state is reset before it) and 1.0
    /// elsewhere. Returns the heads of every step (time-major) and the
    /// per-observation reconstruction loss, [T·B] (binary cross-entropy of
    /// both decoders, mean over pixels; zeros without `reconstruct`).
    pub fn sequence(
        &self,
        obs: &ObservationBatch,
        t: i64,
        b: i64,
        init: &LstmState,
        keep: &Tensor,
        reconstruct: bool,
    ) -> anyhow::Result<(Heads, Tensor)> {
        let (zm, zl) = self.encode(obs);
        // A loss that weighs the decoders at 0 need not run them.
        let recon = if reconstruct {
            self.reconstruction_loss(obs, &zm, &zl)
        } else {
            Tensor::zeros([t * b], (Kind::Float, Device::Cpu))
        };
        let codes = Tensor::cat(&[zm, zl], 1);
        let heads =
            self.sequence_on_codes(&codes, &obs.state, obs.feasible.as_ref(), t, b, init, keep)?;
        Ok((heads, recon))
    }

    /// [`Self::sequence`]'s heads from the observations' [`codes`](Self::codes),
    /// robot `state` [T·B, 6] and action mask `feasible` [T·B, G, G]
    /// (for a grid head), time-major as there: the encoders do not run.
    #[allow(clippy::too_many_arguments)]
    pub fn sequence_on_codes(
        &self,
        codes: &Tensor,
        state: &Tensor,
        feasible: Option<&Tensor>,
        t: i64,
        b: i64,
        init: &LstmState,
        keep: &Tensor,
    ) -> anyhow::Result<Heads> {
        let x = self.features(codes, state);
        let h = self
            .lstm_sequence(&x.view([t, b, -1]), init, keep)?
            .view([t * b, -1]);
        self.heads(&h, feasible)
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

/// The paper's actor: mean and log-std of δ (2 + 2 outputs). It starts near
/// δ = 0 with the configured spread: small mean weights, and log-std rows
/// that ignore the input at first.
fn gaussian_actor(p: &nn::Path, lstm_hidden: i64, head: &GaussianHead) -> nn::Linear {
    let actor = nn::linear(
        p,
        lstm_hidden,
        4,
        nn::LinearConfig {
            ws_init: nn::Init::Const(0.0),
            bs_init: Some(nn::Init::Const(0.0)),
            bias: true,
        },
    );
    tch::no_grad(|| {
        let mean_rows = Tensor::randn([2, lstm_hidden], (Kind::Float, Device::Cpu)) * 0.01;
        let mut rows = actor.ws.narrow(0, 0, 2);
        rows.copy_(&mean_rows);
        if let Some(b) = &actor.bs {
            let _ = b.narrow(0, 2, 2).fill_(head.initial_std_m.ln());
        }
    });
    actor
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ExperimentConfig;

    #[test]
    fn the_fused_lstm_is_the_cell_stepped_with_its_resets() {
        tch::manual_seed(7);
        let cfg = NetworkConfig::default();
        let shape = ObservationShape::of(&ExperimentConfig::default(), &cfg);
        let vs = nn::VarStore::new(Device::Cpu);
        let net = PolicyNet::new(&vs.root(), &cfg, shape, 4.0);
        let opts = (Kind::Float, Device::Cpu);
        let (t, b) = (9, 3);
        let x = Tensor::randn([t, b, cfg.hidden[1]], opts);
        let init = LstmState {
            h: Tensor::randn([b, cfg.lstm_hidden], opts),
            c: Tensor::randn([b, cfg.lstm_hidden], opts),
        };
        // Sequence 0 starts afresh at step 0, sequence 1 at steps 3 and 4,
        // sequence 2 at step 8 (the last).
        let mut keep = vec![1.0f32; (t * b) as usize];
        for (step, seq) in [(0, 0), (3, 1), (4, 1), (8, 2)] {
            keep[step * b as usize + seq] = 0.0;
        }
        let keep = Tensor::from_slice(&keep).view([t, b]);
        let fused = net.lstm_sequence(&x, &init, &keep).unwrap();
        let mut s = init.masked(&keep.get(0));
        let mut stepped = Vec::new();
        for k in 0..t {
            if k > 0 {
                s = s.masked(&keep.get(k));
            }
            s = net.lstm_step(&x.get(k), &s);
            stepped.push(s.h.shallow_clone());
        }
        let stepped = Tensor::stack(&stepped, 0);
        assert_eq!(fused.size(), stepped.size());
        let worst = (&fused - &stepped).abs().max().double_value(&[]);
        assert!(worst < 1e-5, "largest difference {worst}");
        // The gradients reach the LSTM weights alike.
        let grads = |out: &Tensor| {
            let g = Tensor::run_backward(
                &[out.square().sum(Kind::Float)],
                &[&net.lstm_hh.ws],
                true,
                false,
            );
            g[0].shallow_clone()
        };
        let worst = (grads(&fused) - grads(&stepped))
            .abs()
            .max()
            .double_value(&[]);
        assert!(worst < 1e-4, "largest gradient difference {worst}");
    }

    /// A grid-head network's heads on one blank observation whose mask
    /// allows only the points in `feasible` of a 5 × 5 grid over ±4 m.
    fn grid_heads(feasible: &[usize]) -> Heads {
        let cfg = NetworkConfig {
            action_head: ActionHead::Grid(ActionGrid { points_per_side: 5 }),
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
        tch::no_grad(|| net.step(&obs, &LstmState::zeros(1, cfg.lstm_hidden)))
            .unwrap()
            .0
    }

    fn point(t: &Tensor) -> (f64, f64) {
        (t.double_value(&[0, 0]), t.double_value(&[0, 1]))
    }

    #[test]
    fn the_grid_head_acts_and_samples_only_feasible_points() {
        // Points 3 (δ = (2, −4)), 12 (δ = 0) and 19 (δ = (4, 2)).
        let heads = grid_heads(&[3, 12, 19]);
        let allowed = [(2.0, -4.0), (0.0, 0.0), (4.0, 2.0)];
        assert!(allowed.contains(&point(&heads.mode)));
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
