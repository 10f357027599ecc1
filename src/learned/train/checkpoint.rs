//! The checkpoint folder: weights, the optimiser's state, the JSON state
//! and the weights each aggregation round collected with.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use tch::nn;

use super::adam::Adam;
use super::TrainState;
use crate::learned::network::save_weights;
use crate::util::{write_atomic, Fnv1a};

pub(super) struct Checkpoint {
    pub(super) dir: PathBuf,
}

impl Checkpoint {
    pub(super) fn state_path(&self) -> PathBuf {
        self.dir.join("state.json")
    }
    pub(super) fn weights_path(&self) -> PathBuf {
        self.dir.join(WEIGHTS)
    }
    pub(super) fn optimizer_path(&self) -> PathBuf {
        self.dir.join(OPTIMIZER)
    }
    pub(super) fn best_path(&self) -> PathBuf {
        self.dir.join("best.safetensors")
    }
    /// The weights aggregation round `round` collected its episodes with.
    pub(super) fn round_path(&self, round: usize) -> PathBuf {
        self.dir
            .join(format!("aggregation{}.safetensors", round + 1))
    }

    /// Writes the weights and the optimiser of the running phase (if any)
    /// beside their places, then the state, which names them by their
    /// fingerprints, then moves them into place. A sitting stopped at any
    /// point of this leaves a checkpoint that [`Checkpoint::load`] resumes:
    /// the old one if the state was not written yet, the new one if it was.
    pub(super) fn save(
        &self,
        vs: &nn::VarStore,
        optimizer: Option<&Adam>,
        state: &mut TrainState,
    ) -> anyhow::Result<()> {
        std::fs::create_dir_all(&self.dir)
            .with_context(|| format!("cannot create {}", self.dir.display()))?;
        let mut written = vec![WEIGHTS];
        save_weights(vs, &self.incoming(WEIGHTS))?;
        if let Some(adam) = optimizer {
            adam.save(&self.incoming(OPTIMIZER))?;
            written.push(OPTIMIZER);
        }
        for &name in &written {
            let fingerprint = fingerprint(&self.incoming(name))?;
            state.fingerprints.insert(name.to_string(), fingerprint);
        }
        write_atomic(&self.state_path(), &serde_json::to_vec_pretty(state)?)?;
        for name in written {
            self.move_into_place(name)?;
        }
        Ok(())
    }

    /// The state, with the weights and optimiser files it names in place:
    /// where a sitting stopped before moving them, they are moved now; a
    /// file that matches neither is refused.
    pub(super) fn load(&self) -> anyhow::Result<TrainState> {
        let path = self.state_path();
        let text = std::fs::read(&path)
            .with_context(|| format!("cannot read {} (nothing to resume?)", path.display()))?;
        let state: TrainState = serde_json::from_slice(&text)
            .with_context(|| format!("{}: not a training state", path.display()))?;
        for (name, &expected) in &state.fingerprints {
            let placed = self.dir.join(name);
            if placed.is_file() && fingerprint(&placed)? == expected {
                continue;
            }
            let incoming = self.incoming(name);
            if incoming.is_file() && fingerprint(&incoming)? == expected {
                eprintln!(
                    "completing the checkpoint the last sitting was saving when it stopped: {}",
                    placed.display()
                );
                self.move_into_place(name)?;
                continue;
            }
            bail!(
                "{} is not the file {} names (changed since, or lost while the checkpoint was saved); \
                 restore the checkpoint folder as it was saved (for a committed one: git checkout -- {}), \
                 or start afresh without --resume",
                placed.display(),
                path.display(),
                self.dir.display()
            );
        }
        Ok(state)
    }

    /// Where file `name` is written before the state names it.
    fn incoming(&self, name: &str) -> PathBuf {
        self.dir.join(format!("{name}.incoming"))
    }

    fn move_into_place(&self, name: &str) -> anyhow::Result<()> {
        let (from, to) = (self.incoming(name), self.dir.join(name));
        std::fs::rename(&from, &to)
            .with_context(|| format!("cannot move {} to {}", from.display(), to.display()))
    }
}

const WEIGHTS: &str = "weights.safetensors";
const OPTIMIZER: &str = "optimizer.safetensors";

/// FNV-1a of a file's bytes.
fn fingerprint(path: &Path) -> anyhow::Result<u64> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut hash = Fnv1a::default();
    hash.write(&bytes);
    Ok(hash.0)
}

#[cfg(test)]
mod tests {
    use tch::{nn, Device};

    use super::*;
    use crate::learned::train::eval::EvalSummary;
    use crate::learned::train::TrainConfig;

    #[test]
    fn a_sitting_stopped_while_saving_resumes_from_a_whole_checkpoint() {
        let dir = tempfile::tempdir().unwrap();
        let vs = nn::VarStore::new(Device::Cpu);
        let mut w = vs.root().var("w", &[4], nn::Init::Const(1.0));
        let adam = Adam::new(&vs, 1e-3);
        let ck = Checkpoint {
            dir: dir.path().join("checkpoint"),
        };
        let greedy = EvalSummary {
            reward_mean: 18.0,
            failure_pct: 3.0,
            per_count: Vec::new(),
            per_family: Vec::new(),
        };
        let mut state = TrainState::fresh(&TrainConfig::default(), greedy);
        state.cloning_epochs_done = 1;
        ck.save(&vs, Some(&adam), &mut state).unwrap();
        let read = |name: &str| std::fs::read(ck.dir.join(name)).unwrap();
        let first = read(WEIGHTS);

        // Stopped after writing the next state, before moving the weights.
        tch::no_grad(|| {
            let _ = w.fill_(2.0);
        });
        state.cloning_epochs_done = 2;
        ck.save(&vs, Some(&adam), &mut state).unwrap();
        let second = read(WEIGHTS);
        assert_ne!(first, second);
        std::fs::rename(ck.dir.join(WEIGHTS), ck.incoming(WEIGHTS)).unwrap();
        std::fs::write(ck.dir.join(WEIGHTS), &first).unwrap();
        assert_eq!(ck.load().unwrap().cloning_epochs_done, 2);
        assert_eq!(read(WEIGHTS), second);
        assert!(!ck.incoming(WEIGHTS).exists());

        // Stopped before writing the state: the files it names are in place.
        std::fs::write(ck.incoming(WEIGHTS), &first).unwrap();
        assert_eq!(ck.load().unwrap().cloning_epochs_done, 2);
        assert_eq!(read(WEIGHTS), second);

        // A file that matches neither is refused, named.
        std::fs::write(ck.dir.join(OPTIMIZER), b"something else").unwrap();
        let e = format!("{:#}", ck.load().unwrap_err());
        assert!(
            e.contains("optimizer.safetensors is not the file") && e.contains("state.json"),
            "{e}"
        );

        // Checkpoints saved before fingerprints are not checked.
        let mut legacy: serde_json::Value = serde_json::from_slice(&read("state.json")).unwrap();
        legacy.as_object_mut().unwrap().remove("fingerprints");
        std::fs::write(ck.state_path(), serde_json::to_vec(&legacy).unwrap()).unwrap();
        assert_eq!(ck.load().unwrap().cloning_epochs_done, 2);
    }
}
