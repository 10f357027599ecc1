//! The learned recommender: the trained network (or a TorchScript module)
//! on CPU, deterministic, with its LSTM state carried through an episode.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context};
use serde::{Deserialize, Serialize};
use tch::{nn, CModule, Device, IValue, Kind, Tensor};

use super::network::{
    load_weights, ActingNet, LstmState, NetworkConfig, ObservationBatch, ObservationShape,
    PolicyNet,
};
use crate::config::{
    check, load_validated, ConfigError, ExperimentConfig, Invalid, Overrides, Validate,
};
use crate::geometry::Vec2;
use crate::observation::PolicyObservation;
use crate::recommender::{names, PlanningContext, PolicyObserver, ViewpointRecommender};
use crate::world::World;

/// `planners/learned.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearnedConfig {
    /// The policy, relative to the planners folder: `.safetensors` (weights
    /// of [`PolicyNet`] with the `[network]` sizes) or `.pt` (a TorchScript
    /// module with the contract of [`super`]).
    pub weights: PathBuf,
    /// Intra-op threads of libtorch. It is a process-wide setting; 1 keeps
    /// parallel sweeps (one episode per core) from oversubscribing the CPU.
    pub torch_threads: usize,
    /// Width of the h and c tensors handed to a TorchScript module.
    pub torchscript_lstm_hidden: i64,
    /// Sizes of the network the `.safetensors` weights belong to.
    pub network: NetworkConfig,
}

impl Default for LearnedConfig {
    fn default() -> Self {
        Self {
            weights: PathBuf::from("learned/policy.safetensors"),
            torch_threads: 1,
            torchscript_lstm_hidden: NetworkConfig::default().lstm_hidden,
            network: NetworkConfig::default(),
        }
    }
}

impl LearnedConfig {
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        load_validated(path)
    }
}

impl Validate for LearnedConfig {
    fn validate(&self) -> Result<(), Invalid> {
        check::at_least("torch_threads", self.torch_threads, 1)?;
        check::at_least(
            "torchscript_lstm_hidden",
            self.torchscript_lstm_hidden.max(0) as usize,
            1,
        )?;
        self.network.validate()
    }
}

/// libtorch's message of a tch error, without the C++ stack frames that
/// follow it (which name no file or value a user could act on).
pub(crate) fn torch_message(e: tch::TchError) -> String {
    let text = e.to_string();
    let end = ["\nException raised from", "\nframe #"]
        .iter()
        .filter_map(|marker| text.find(marker))
        .min()
        .unwrap_or(text.len());
    text[..end].trim_end().to_string()
}

/// The folder `weights` in a `learned.toml` is relative to: the file's own.
pub fn weights_dir(config_file: &Path) -> &Path {
    config_file.parent().unwrap_or(Path::new(""))
}

/// What computes the actions, with the LSTM state it carries.
enum Backend {
    /// Our network, laid out for acting on one observation.
    Native(Box<ActingNet>),
    Script(ScriptPolicy),
}

/// A TorchScript module: (maps, local, state, h, c[, feasible]) → (δ, h, c).
struct ScriptPolicy {
    module: CModule,
    /// Whether `forward` takes the action grid's feasibility as a sixth input.
    takes_feasibility: bool,
    /// Width of h and c.
    lstm_hidden: i64,
    state: LstmState,
}

/// The learned viewpoint policy as a recommender.
pub struct LearnedRecommender {
    /// The planner name of reports: `learned`, or the name a policy file was given.
    name: String,
    backend: Backend,
    /// The file the policy came from, named in every error.
    path: PathBuf,
    shape: ObservationShape,
    /// Builds the observations `shape` asks for, through an episode.
    observer: PolicyObserver,
    action_half_extent_m: f64,
}

impl LearnedRecommender {
    /// Reads a `learned.toml` and loads the policy it names (relative to the file's folder).
    pub fn from_config(config_file: &Path, config: &ExperimentConfig) -> anyhow::Result<Self> {
        Self::from_config_with(config_file, &Overrides::none(), config)
    }

    /// [`from_config`](Self::from_config) with `overrides` laid over the file.
    pub fn from_config_with(
        config_file: &Path,
        overrides: &Overrides,
        config: &ExperimentConfig,
    ) -> anyhow::Result<Self> {
        let cfg: LearnedConfig = overrides.load(config_file)?;
        tch::set_num_threads(cfg.torch_threads as i32);
        Self::load(&weights_dir(config_file).join(&cfg.weights), &cfg, config)
    }

    /// The policy in `path` as the planner `name`, with the sizes and
    /// settings of the `learned.toml` at `config_file` (its `weights` key aside).
    pub fn from_policy_file(
        name: &str,
        path: &Path,
        config_file: &Path,
        config: &ExperimentConfig,
    ) -> anyhow::Result<Self> {
        let cfg = LearnedConfig::load(config_file)?;
        tch::set_num_threads(cfg.torch_threads as i32);
        Ok(Self::load(path, &cfg, config)?.named(name))
    }

    /// The same policy as the planner `name` (of reports and seeds).
    pub fn named(mut self, name: &str) -> Self {
        self.name = name.to_string();
        self
    }

    /// Loads a policy file: `.safetensors` weights for [`PolicyNet`] or a
    /// `.pt` TorchScript module. Refuses, naming the file, anything missing,
    /// unreadable or whose shapes do not fit the observation.
    pub fn load(
        path: &Path,
        cfg: &LearnedConfig,
        config: &ExperimentConfig,
    ) -> anyhow::Result<Self> {
        let shape = ObservationShape::of(config, &cfg.network);
        let action_half_extent_m = config.episode.action_half_extent_m;
        let backend = match path.extension().and_then(|e| e.to_str()) {
            Some("safetensors") => {
                let vs = nn::VarStore::new(Device::Cpu);
                let net = PolicyNet::new(&vs.root(), &cfg.network, shape, action_half_extent_m);
                load_weights(&vs, path)?;
                Backend::Native(Box::new(ActingNet::new(&net)))
            }
            Some("pt") => {
                if !path.is_file() {
                    bail!("policy module {}: no such file", path.display());
                }
                let mut module = CModule::load_on_device(path, Device::Cpu)
                    .map_err(torch_message).map_err(|e| anyhow!("policy module {}: not a loadable TorchScript module: {e}", path.display()))?;
                module
                    .f_set_eval()
                    .map_err(torch_message).map_err(|e| anyhow!("policy module {}: {e}", path.display()))?;
                // A module takes the feasibility of `[network.action_grid]`'s
                // points when the probe below finds that its forward accepts it.
                let takes_feasibility = shape.action_grid.is_some();
                let lstm_hidden = cfg.torchscript_lstm_hidden;
                Backend::Script(ScriptPolicy {
                    module,
                    takes_feasibility,
                    lstm_hidden,
                    state: LstmState::zeros(1, lstm_hidden),
                })
            }
            _ => bail!(
                "policy file {}: unknown kind; expected a .safetensors weights file or a .pt TorchScript module",
                path.display()
            ),
        };
        let mut policy = Self {
            name: names::LEARNED.into(),
            backend,
            path: path.to_path_buf(),
            shape,
            observer: PolicyObserver::new(shape.extras, shape.action_grid),
            action_half_extent_m,
        };
        let Backend::Script(script) = &mut policy.backend else {
            // The weights were checked name by name and shape by shape.
            return Ok(policy);
        };
        // One call on a blank observation checks the module's contract now
        // rather than in the middle of an episode.
        let tried_mask = script.takes_feasibility;
        if let Err(with_mask) = script.probe(policy.shape, &policy.path) {
            if !tried_mask {
                return Err(with_mask);
            }
            // A module of the five-input contract: it sees no mask.
            script.takes_feasibility = false;
            policy.shape.action_grid = None;
            policy.observer = PolicyObserver::new(policy.shape.extras, None);
            script
                .probe(policy.shape, &policy.path)
                .map_err(|without| {
                    anyhow!(
                        "{without:#} (and with the feasibility as a sixth input: {with_mask:#})"
                    )
                })?;
        }
        Ok(policy)
    }

    /// The deterministic action δ (m, world frame, clamped to the action
    /// square; the heads' mode) for an observation; advances the LSTM state.
    pub fn action(&mut self, obs: &PolicyObservation) -> anyhow::Result<Vec2> {
        let delta = match &mut self.backend {
            Backend::Native(net) => net.act(obs),
            Backend::Script(script) => ObservationBatch::from_observations(self.shape, &[obs])
                .and_then(|batch| script.action(&batch, self.shape, &self.path)),
        }
        .with_context(|| format!("policy {}", self.path.display()))?;
        let e = self.action_half_extent_m;
        Ok(Vec2::new(delta.x.clamp(-e, e), delta.y.clamp(-e, e)))
    }

    /// Forgets the LSTM state, as at the start of an episode.
    pub fn reset_state(&mut self) -> anyhow::Result<()> {
        match &mut self.backend {
            Backend::Native(net) => net.reset(),
            Backend::Script(script) => {
                script.reset();
                Ok(())
            }
        }
    }
}

impl ScriptPolicy {
    /// Runs the module once on an all-zero observation of `shape` and
    /// forgets the state.
    fn probe(&mut self, shape: ObservationShape, path: &Path) -> anyhow::Result<()> {
        self.action(&ObservationBatch::zeros(shape), shape, path)?;
        self.reset();
        Ok(())
    }

    fn reset(&mut self) {
        self.state = LstmState::zeros(1, self.lstm_hidden);
    }

    /// The module's action δ (m, world frame) for one observation of
    /// `shape`; advances the LSTM state. Errors name the module's `path`.
    fn action(
        &mut self,
        obs: &ObservationBatch,
        shape: ObservationShape,
        path: &Path,
    ) -> anyhow::Result<Vec2> {
        let shown = path.display();
        let hidden = self.lstm_hidden;
        let (delta, next) = tch::no_grad(|| -> anyhow::Result<(Tensor, LstmState)> {
            let state = &self.state;
            let mut inputs: Vec<IValue> = [&obs.maps, &obs.local, &obs.state, &state.h, &state.c]
                .map(|t| IValue::Tensor(t.shallow_clone()))
                .into();
            if self.takes_feasibility {
                let feasible = obs
                    .feasible
                    .as_ref()
                    .context("the observation lacks the action grid's feasibility")?;
                inputs.push(IValue::Tensor(feasible.view([1, -1])));
            }
            let out = self.module
                .forward_is(&inputs)
                .map_err(torch_message).map_err(|e| anyhow!("policy module {shown}: forward failed (inputs maps [1,{c},{m},{m}], local [1,1,{l},{l}], state [1,6], h and c [1,{hidden}]): {e}",
                    c = shape.map_channels, m = shape.map_side, l = shape.local_side))?;
            let (delta, h, c) =
                script_outputs(out, hidden).with_context(|| format!("policy module {shown}"))?;
            for (what, t) in [("h", &h), ("c", &c)] {
                if t.size() != [1, hidden] {
                    bail!("policy module {shown}: output {what} has shape {:?}, expected [1, {hidden}]", t.size());
                }
            }
            Ok((
                delta,
                LstmState {
                    h: h.to_kind(Kind::Float),
                    c: c.to_kind(Kind::Float),
                },
            ))
        })?;
        if delta.size() != [1, 2] {
            bail!(
                "policy {shown}: action has shape {:?}, expected [1, 2]",
                delta.size()
            );
        }
        let d: Vec<f64> = Vec::<f64>::try_from(delta.to_kind(Kind::Double).flatten(0, -1))
            .map_err(torch_message)
            .map_err(|e| anyhow!("policy {shown}: reading the action: {e}"))?;
        if d.iter().any(|v| !v.is_finite()) {
            bail!("policy {shown}: the action is not finite ({d:?})");
        }
        self.state = next;
        Ok(Vec2::new(d[0], d[1]))
    }
}

/// Splits a TorchScript result into (δ, h, c): either a tuple of the three
/// or one [1, 2 + 2H] tensor holding them side by side.
fn script_outputs(out: IValue, hidden: i64) -> anyhow::Result<(Tensor, Tensor, Tensor)> {
    match out {
        IValue::Tensor(t) => {
            if t.size() != [1, 2 + 2 * hidden] {
                bail!("forward returned one tensor of shape {:?}; expected [1, {}] = (delta, h, c) side by side", t.size(), 2 + 2 * hidden);
            }
            Ok((
                t.narrow(1, 0, 2),
                t.narrow(1, 2, hidden),
                t.narrow(1, 2 + hidden, hidden),
            ))
        }
        IValue::Tuple(items) => {
            let mut tensors = Vec::with_capacity(3);
            for item in items {
                match item {
                    IValue::Tensor(t) => tensors.push(t),
                    other => bail!("forward must return tensors, got {other:?}"),
                }
            }
            let [delta, h, c]: [Tensor; 3] = tensors.try_into().map_err(|t: Vec<Tensor>| {
                anyhow!(
                    "forward must return 3 tensors (delta, h, c), got {}",
                    t.len()
                )
            })?;
            Ok((delta, h, c))
        }
        other => bail!("forward must return a tuple (delta, h, c) or one tensor, got {other:?}"),
    }
}

/// Writes the network whose weights are in `vs` as a TorchScript module
/// with the contract of [`super`], by tracing one step.
pub fn export_torchscript(vs: &nn::VarStore, net: &PolicyNet, path: &Path) -> anyhow::Result<()> {
    if net.config().action_grid().is_some() {
        bail!(
            "cannot write {}: the TorchScript contract has no action-grid mask, so only a Gaussian-head network can be exported",
            path.display()
        );
    }
    // Tracing records weights as constants, which must not require gradients:
    // trace a frozen copy.
    let mut frozen_vs = nn::VarStore::new(Device::Cpu);
    let frozen = PolicyNet::new(
        &frozen_vs.root(),
        net.config(),
        net.shape(),
        net.action_half_extent_m(),
    );
    frozen_vs
        .copy(vs)
        .map_err(torch_message)
        .map_err(|e| anyhow!("cannot copy the weights for {}: {e}", path.display()))?;
    frozen_vs.freeze();
    let net = &frozen;
    let shape = net.shape();
    let hidden = net.config().lstm_hidden;
    let blank = ObservationBatch::zeros(shape);
    let start = LstmState::zeros(1, hidden);
    let inputs = [blank.maps, blank.local, blank.state, start.h, start.c];
    // A step that fails inside the trace is kept here and reported after it.
    let mut failed = None;
    let module = tch::no_grad(|| {
        CModule::create_by_tracing(
            "LearnedViewpointPolicy",
            "forward",
            &inputs,
            &mut |t: &[Tensor]| {
                let obs = ObservationBatch {
                    maps: t[0].shallow_clone(),
                    local: t[1].shallow_clone(),
                    state: t[2].shallow_clone(),
                    feasible: None,
                };
                let s = LstmState {
                    h: t[3].shallow_clone(),
                    c: t[4].shallow_clone(),
                };
                match net.step(&obs, &s) {
                    // A saved TorchScript method returns one value: δ, h and c side by side.
                    Ok((heads, next)) => vec![Tensor::cat(&[heads.mode, next.h, next.c], 1)],
                    Err(e) => {
                        failed = Some(e);
                        Vec::new()
                    }
                }
            },
        )
    });
    if let Some(e) = failed {
        bail!("cannot trace the policy for {}: {e}", path.display());
    }
    let module = module
        .map_err(torch_message)
        .map_err(|e| anyhow!("cannot trace the policy for {}: {e}", path.display()))?;
    module
        .save(path)
        .map_err(torch_message)
        .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))
}

impl ViewpointRecommender for LearnedRecommender {
    fn name(&self) -> &str {
        &self.name
    }

    /// One for every policy, whatever its row is named (it draws nothing
    /// at evaluation: the heads' mode).
    fn family(&self) -> &str {
        crate::recommender::names::LEARNED
    }

    /// In any world: its maps are a window of the paper's size around the
    /// robot where the world is larger ([`crate::observation::PolicyObservation::new`]).
    fn reset(&mut self, world: &World, _seed: u64) -> anyhow::Result<()> {
        self.observer.reset(world)?;
        self.reset_state()
    }

    /// The robot position plus the heads' mode (deterministic at evaluation).
    fn recommend(&mut self, ctx: &PlanningContext<'_>) -> anyhow::Result<Vec2> {
        let observation = self.observer.observe(ctx)?;
        Ok(ctx.state.position + self.action(&observation)?)
    }
}
