//! Labelled episodes as the cloning stage keeps them: observations packed
//! without loss. A [`PolicyObservation`] holds its egocentric grid, robot
//! cell and action mask as `f32` maps (about 11 KB with a 17 × 17 grid);
//! the grid and the mask are binary and the robot-cell map is a one-hot,
//! so they pack into bits and an index (about 1.9 KB, the entropy map's
//! `f32` values most of it), which lets 10⁶ labelled steps fit in about
//! 2 GB instead of 11 GB. Unpacking gives the very same observation.

use std::sync::Arc;

use crate::learned::env::Demonstration;
use crate::observation::{PolicyObservation, STATE_FEATURES};

/// A labelled episode with its observations packed.
#[derive(Default)]
pub(super) struct StoredEpisode {
    /// The episode's labels, rewards and outcome; its `observations` are empty.
    pub(super) record: Demonstration,
    /// Its observations, step by step.
    pub(super) observations: Vec<PackedObservation>,
}

impl StoredEpisode {
    pub(super) fn new(mut record: Demonstration) -> Self {
        let observations = record
            .observations
            .drain(..)
            .map(|o| PackedObservation::new(&o))
            .collect();
        Self {
            record,
            observations,
        }
    }

    /// Bytes the episode holds on the heap (its observations' shared
    /// obstacle maps aside), for the memory the cloning data takes.
    pub(super) fn heap_bytes(&self) -> usize {
        let alternatives: usize = self
            .record
            .alternatives
            .iter()
            .map(|a| 24 + a.len() * std::mem::size_of::<(f32, [f32; 2])>())
            .sum();
        self.observations
            .iter()
            .map(PackedObservation::heap_bytes)
            .sum::<usize>()
            + alternatives
            + self.record.labels.len() * (8 + 1 + 4)
    }
}

/// A [`PolicyObservation`] whose binary maps are bits and whose robot-cell
/// map is its index.
#[derive(Debug)]
pub(super) struct PackedObservation {
    entropy: Box<[f32]>,
    robot_cell: Option<u32>,
    /// Cells of the robot-cell map (the belief lattice's).
    cells: u32,
    /// Shared with the world, as in the observation.
    blocked: Arc<[f32]>,
    local_grid: Bits,
    state: [f32; STATE_FEATURES],
    feasible_actions: Option<Bits>,
    /// Empty for the paper's networks.
    extra_maps: Box<[f32]>,
}

impl PackedObservation {
    pub(super) fn new(obs: &PolicyObservation) -> Self {
        Self {
            entropy: obs.entropy.clone().into_boxed_slice(),
            robot_cell: obs.robot_cell.map(|c| c as u32),
            cells: obs.position.len() as u32,
            blocked: Arc::clone(&obs.blocked),
            local_grid: Bits::new(&obs.local_grid),
            state: obs.state,
            feasible_actions: obs.feasible_actions.as_deref().map(Bits::new),
            extra_maps: obs.extra_maps.clone().into_boxed_slice(),
        }
    }

    fn heap_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.entropy.len() * 4
            + self.extra_maps.len() * 4
            + self.local_grid.words.len() * 8
            + self
                .feasible_actions
                .as_ref()
                .map_or(0, |b| b.words.len() * 8)
    }

    pub(super) fn unpack(&self) -> PolicyObservation {
        let robot_cell = self.robot_cell.map(|c| c as usize);
        let mut position = vec![0.0; self.cells as usize];
        if let Some(c) = robot_cell {
            position[c] = 1.0;
        }
        PolicyObservation {
            entropy: self.entropy.to_vec(),
            position,
            robot_cell,
            blocked: Arc::clone(&self.blocked),
            local_grid: self.local_grid.values(),
            state: self.state,
            feasible_actions: self.feasible_actions.as_ref().map(Bits::values),
            extra_maps: self.extra_maps.to_vec(),
        }
    }
}

/// A map of 0.0 / 1.0 values, one bit each.
#[derive(Debug)]
struct Bits {
    words: Box<[u64]>,
    len: usize,
}

impl Bits {
    /// Packs `values`, reading every value other than 0.0 as 1.0 (the maps
    /// packed here hold only these two).
    fn new(values: &[f32]) -> Self {
        let mut words = vec![0u64; values.len().div_ceil(64)];
        for (i, &v) in values.iter().enumerate() {
            if v != 0.0 {
                words[i / 64] |= 1 << (i % 64);
            }
        }
        Self {
            words: words.into_boxed_slice(),
            len: values.len(),
        }
    }

    fn values(&self) -> Vec<f32> {
        (0..self.len)
            .map(|i| ((self.words[i / 64] >> (i % 64)) & 1) as f32)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_observation_unpacks_to_itself() {
        let cells = 9;
        let local: Vec<f32> = (0..130).map(|i| ((i * 7) % 3 == 0) as u8 as f32).collect();
        let obs = PolicyObservation {
            entropy: (0..cells).map(|i| i as f32 * 0.37).collect(),
            position: (0..cells).map(|i| (i == 4) as u8 as f32).collect(),
            robot_cell: Some(4),
            blocked: (0..cells)
                .map(|i| i as f32 / 9.0)
                .collect::<Vec<_>>()
                .into(),
            local_grid: local,
            state: [0.1, -0.2, 0.3, -0.4, 0.5, -0.6],
            feasible_actions: Some((0..25).map(|i| (i % 2) as f32).collect()),
            extra_maps: (0..2 * cells).map(|i| i as f32 * 0.1).collect(),
        };
        assert_eq!(PackedObservation::new(&obs).unpack(), obs);
        let outside = PolicyObservation {
            position: vec![0.0; cells],
            robot_cell: None,
            feasible_actions: None,
            ..obs
        };
        assert_eq!(PackedObservation::new(&outside).unpack(), outside);
    }
}
