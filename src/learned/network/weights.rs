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
    copy_weights(vs, path, false).map(|_| ())
}

/// As [`load_weights`], into a network grown from the file's: a tensor may
/// be larger than the file's along any axis (more map channels in, more
/// reconstructed channels out), and the file's values then fill its
/// leading part and zeros the rest. With zero weights on the new inputs
/// the grown network acts exactly as the file's on the inputs they share.
/// Returns the names of the grown tensors.
pub fn grow_weights(vs: &nn::VarStore, path: &Path) -> anyhow::Result<Vec<String>> {
    copy_weights(vs, path, true)
}

fn copy_weights(vs: &nn::VarStore, path: &Path, grow: bool) -> anyhow::Result<Vec<String>> {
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
    let mut grown = Vec::new();
    for name in &names {
        let var = &vars[*name];
        let Some(src) = tensors.get(*name) else {
            bail!("policy weights {shown}: tensor `{name}` is missing; the file does not hold this network (see planners/learned.toml [network])");
        };
        let (have, need) = (src.size(), var.size());
        if have != need {
            let fits = have.len() == need.len() && have.iter().zip(&need).all(|(h, n)| h <= n);
            if !grow || !fits {
                bail!(
                    "policy weights {shown}: tensor `{name}` has shape {have:?}, the network needs {need:?} (the observation or the [network] settings — sizes, obstacle_map, map_frame, context_cells, frontier_path, action_grid — differ from the ones it was trained with){}",
                    if grow { "; a grown network may only be larger along an axis" } else { "" }
                );
            }
            grown.push(name.to_string());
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
            let src = tensors[name].to_kind(Kind::Float);
            let mut var = vars[name].shallow_clone();
            let copied = if src.size() == var.size() {
                var.f_copy_(&src)
            } else {
                // The file's tensor into the leading block, zeros around it.
                var.f_zero_().and_then(|_| {
                    let mut block = var.shallow_clone();
                    for (axis, &len) in src.size().iter().enumerate() {
                        block = block.f_narrow(axis as i64, 0, len)?;
                    }
                    block.f_copy_(&src)
                })
            };
            copied.with_context(|| format!("policy weights {shown}: copying `{name}`"))?;
        }
        Ok(())
    })?;
    Ok(grown)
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
