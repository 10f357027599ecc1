//! The checkpoint folder: weights, the optimiser's state, the JSON state
//! and the weights each aggregation round collected with.

use std::path::PathBuf;

use anyhow::Context;
use tch::nn;

use super::adam::Adam;
use super::TrainState;
use crate::learned::network::save_weights;
use crate::util::write_atomic;

pub(super) struct Checkpoint {
    pub(super) dir: PathBuf,
}

impl Checkpoint {
    pub(super) fn state_path(&self) -> PathBuf {
        self.dir.join("state.json")
    }
    pub(super) fn weights_path(&self) -> PathBuf {
        self.dir.join("weights.safetensors")
    }
    pub(super) fn optimizer_path(&self) -> PathBuf {
        self.dir.join("optimizer.safetensors")
    }
    pub(super) fn best_path(&self) -> PathBuf {
        self.dir.join("best.safetensors")
    }
    /// The weights aggregation round `round` collected its episodes with.
    pub(super) fn round_path(&self, round: usize) -> PathBuf {
        self.dir
            .join(format!("aggregation{}.safetensors", round + 1))
    }

    /// Writes the weights, the optimiser of the running phase (if any) and
    /// then the state, which names what the others belong to.
    pub(super) fn save(
        &self,
        vs: &nn::VarStore,
        optimizer: Option<&Adam>,
        state: &TrainState,
    ) -> anyhow::Result<()> {
        std::fs::create_dir_all(&self.dir)
            .with_context(|| format!("cannot create {}", self.dir.display()))?;
        save_weights(vs, &self.weights_path())?;
        if let Some(adam) = optimizer {
            adam.save(&self.optimizer_path())?;
        }
        write_atomic(&self.state_path(), &serde_json::to_vec_pretty(state)?)
    }

    pub(super) fn load(&self) -> anyhow::Result<TrainState> {
        let path = self.state_path();
        let text = std::fs::read(&path)
            .with_context(|| format!("cannot read {} (nothing to resume?)", path.display()))?;
        serde_json::from_slice(&text)
            .with_context(|| format!("{}: not a training state", path.display()))
    }
}
