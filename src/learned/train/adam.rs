//! Adam with global gradient-norm clipping, whose state (both moments and
//! the step count) is saved with every checkpoint, so that a resumed run
//! continues bit for bit. libtorch's optimiser keeps its moments where
//! tch cannot reach them.

use std::path::Path;

use anyhow::{bail, Context};
use tch::{nn, Kind, Tensor};

use crate::learned::network::write_safetensors_atomic;

/// Decay rate of the first moment (the usual Adam value, libtorch's default).
const BETA1: f64 = 0.9;
/// Decay rate of the second moment (the usual Adam value, libtorch's default).
const BETA2: f64 = 0.999;
/// Added to the root of the second moment (the usual Adam value, libtorch's default).
const EPSILON: f64 = 1e-8;
/// Added to the gradient norm before dividing by it (libtorch's `clip_grad_norm_`).
const NORM_FLOOR: f64 = 1e-6;
/// Name of the step counter in the saved state.
const STEPS: &str = "adam.steps";

/// One trainable variable and its moments.
struct Parameter {
    name: String,
    value: Tensor,
    first: Tensor,
    second: Tensor,
}

pub(super) struct Adam {
    learning_rate: f64,
    /// The trainable variables of the store, by name.
    parameters: Vec<Parameter>,
    steps: i64,
}

impl Adam {
    /// Fresh moments for every trainable variable of `vs`.
    pub(super) fn new(vs: &nn::VarStore, learning_rate: f64) -> Self {
        let mut variables: Vec<(String, Tensor)> = vs
            .variables()
            .into_iter()
            .filter(|(_, t)| t.requires_grad())
            .collect();
        variables.sort_by(|a, b| a.0.cmp(&b.0));
        let parameters = variables
            .into_iter()
            .map(|(name, value)| Parameter {
                first: value.zeros_like(),
                second: value.zeros_like(),
                name,
                value,
            })
            .collect();
        Self {
            learning_rate,
            parameters,
            steps: 0,
        }
    }

    /// Back-propagates `loss`, scales the gradients to a global norm of at
    /// most `max_norm` and takes one Adam step (libtorch's formulas).
    pub(super) fn backward_step_clip_norm(&mut self, loss: &Tensor, max_norm: f64) {
        for p in &mut self.parameters {
            p.value.zero_grad();
        }
        loss.backward();
        tch::no_grad(|| {
            let mut grads: Vec<(usize, Tensor)> = self
                .parameters
                .iter()
                .enumerate()
                .map(|(i, p)| (i, p.value.grad()))
                .filter(|(_, g)| g.defined())
                .collect();
            if grads.is_empty() {
                return;
            }
            let norms: Vec<Tensor> = grads.iter().map(|(_, g)| g.norm()).collect();
            let total = Tensor::stack(&norms, 0).norm().double_value(&[]);
            let scale = max_norm / (total + NORM_FLOOR);
            if scale < 1.0 {
                for (_, g) in &mut grads {
                    let _ = g.g_mul_scalar_(scale);
                }
            }
            self.steps += 1;
            let first_correction = 1.0 - BETA1.powi(self.steps as i32);
            let second_correction = 1.0 - BETA2.powi(self.steps as i32);
            for (i, g) in &grads {
                let p = &mut self.parameters[*i];
                let _ = p.first.g_mul_scalar_(BETA1);
                let _ = p.first.g_add_(&(g * (1.0 - BETA1)));
                let _ = p.second.g_mul_scalar_(BETA2);
                let _ = p.second.addcmul_(&(g * (1.0 - BETA2)), g);
                let denominator = p.second.sqrt() / second_correction.sqrt() + EPSILON;
                let step = &p.first * (-self.learning_rate / first_correction);
                let _ = p.value.addcdiv_(&step, &denominator);
            }
        })
    }

    /// Writes the moments and the step count as safetensors.
    pub(super) fn save(&self, path: &Path) -> anyhow::Result<()> {
        let mut tensors: Vec<(String, Tensor)> = Vec::with_capacity(2 * self.parameters.len() + 1);
        for p in &self.parameters {
            tensors.push((format!("first.{}", p.name), p.first.shallow_clone()));
            tensors.push((format!("second.{}", p.name), p.second.shallow_clone()));
        }
        tensors.push((STEPS.to_string(), Tensor::from_slice(&[self.steps])));
        write_safetensors_atomic(path, |tmp| Tensor::write_safetensors(&tensors, tmp))
    }

    /// Reads what [`Adam::save`] wrote, refusing a file that does not
    /// belong to these variables.
    pub(super) fn load(&mut self, path: &Path) -> anyhow::Result<()> {
        let shown = path.display();
        let tensors: std::collections::HashMap<String, Tensor> = Tensor::read_safetensors(path)
            .map_err(|e| anyhow::anyhow!("optimiser state {shown}: not readable ({e}); resume needs the checkpoint's optimiser.safetensors"))?
            .into_iter()
            .collect();
        if tensors.len() != 2 * self.parameters.len() + 1 {
            bail!(
                "optimiser state {shown}: holds {} tensors, this network needs {}",
                tensors.len(),
                2 * self.parameters.len() + 1
            );
        }
        let steps = tensors
            .get(STEPS)
            .filter(|t| t.kind() == Kind::Int64 && t.numel() == 1)
            .with_context(|| format!("optimiser state {shown}: no step count"))?;
        self.steps = steps.int64_value(&[0]);
        tch::no_grad(|| {
            for p in &mut self.parameters {
                for (moment, target) in [("first", &mut p.first), ("second", &mut p.second)] {
                    let name = format!("{moment}.{}", p.name);
                    let saved = tensors
                        .get(&name)
                        .filter(|t| t.size() == target.size())
                        .with_context(|| {
                            format!(
                                "optimiser state {shown}: `{name}` is missing or has another shape"
                            )
                        })?;
                    target.copy_(saved);
                }
            }
            Ok(())
        })
    }
}
