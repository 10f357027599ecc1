//! Reading and writing a network's weights as safetensors.

use std::collections::HashMap;
use std::path::Path;

use anyhow::{bail, Context};
use tch::nn;
use tch::{Kind, Tensor};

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
