//! Batches of observations as the network's input tensors.

use tch::{Device, Kind, Tensor};

use super::shape::ObservationShape;
use crate::observation::{PolicyObservation, STATE_FEATURES};

/// A batch of observations as tensors: `maps` [N, C, s, s] (channel 0 the
/// entropy in bits, channel 1 the robot-cell one-hot (world frame) or the
/// inside-the-world mask (robot frame), with C = 3 channel 2 the obstacle
/// fraction; row = y, column = x), `local` [N, 1, l, l] (1 = occupied, row
/// = forward, column = left, as in [`crate::observation::LocalGrid`]),
/// `state` [N, 6] (the normalised robot state of [`PolicyObservation`])
/// and, for a network with an action grid, `feasible` [N, G, G] (1.0 where
/// the point is feasible; row = δy, column = δx).
#[derive(Debug)]
pub struct ObservationBatch {
    pub maps: Tensor,
    pub local: Tensor,
    pub state: Tensor,
    pub feasible: Option<Tensor>,
}

impl ObservationBatch {
    /// The batches one after another, `[Σ N, …]`.
    pub fn concat(batches: &[&ObservationBatch]) -> Self {
        let cat = |field: &dyn Fn(&ObservationBatch) -> &Tensor| {
            Tensor::cat(&batches.iter().map(|b| field(b)).collect::<Vec<_>>(), 0)
        };
        Self {
            maps: cat(&|b| &b.maps),
            local: cat(&|b| &b.local),
            state: cat(&|b| &b.state),
            feasible: batches
                .iter()
                .map(|b| b.feasible.as_ref())
                .collect::<Option<Vec<_>>>()
                .map(|masks| Tensor::cat(&masks, 0)),
        }
    }

    /// Of `steps` × `envs` observations, step by step, the whole sequences
    /// of the environments `idx`, step by step: `[steps · |idx|, …]`.
    pub fn sequences(&self, steps: i64, envs: i64, idx: &Tensor) -> Self {
        let pick = |x: &Tensor| sequence_rows(x, steps, envs, idx);
        Self {
            maps: pick(&self.maps),
            local: pick(&self.local),
            state: pick(&self.state),
            feasible: self.feasible.as_ref().map(pick),
        }
    }

    /// One all-zero observation of `shape` (for probing and tracing a network).
    pub fn zeros(shape: ObservationShape) -> Self {
        let (c, m, l) = (shape.map_channels, shape.map_side, shape.local_side);
        let opts = (Kind::Float, Device::Cpu);
        Self {
            maps: Tensor::zeros([1, c, m, m], opts),
            local: Tensor::zeros([1, 1, l, l], opts),
            state: Tensor::zeros([1, STATE_FEATURES as i64], opts),
            feasible: shape.action_grid.map(|g| {
                let side = g.points_per_side as i64;
                Tensor::ones([1, side, side], opts)
            }),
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
        let mut feasible = Vec::with_capacity(obs.len() * shape.action_points());
        for o in obs {
            shape.check(o)?;
            shape.push_maps(o, &mut maps)?;
            local.extend_from_slice(&o.local_grid);
            state.extend_from_slice(&o.state);
            if let Some(f) = &o.feasible_actions {
                feasible.extend_from_slice(f);
            }
        }
        Ok(Self::from_parts(
            shape,
            obs.len(),
            &maps,
            &local,
            &state,
            &feasible,
        ))
    }

    /// From flat row-major buffers of `n` observations, laid out as the
    /// tensors (`feasible` empty without an action grid).
    pub fn from_parts(
        shape: ObservationShape,
        n: usize,
        maps: &[f32],
        local: &[f32],
        state: &[f32],
        feasible: &[f32],
    ) -> Self {
        let n = n as i64;
        let feasible = shape.action_grid.map(|g| {
            let side = g.points_per_side as i64;
            Tensor::from_slice(feasible).view([n, side, side])
        });
        Self {
            maps: Tensor::from_slice(maps).view([
                n,
                shape.map_channels,
                shape.map_side,
                shape.map_side,
            ]),
            local: Tensor::from_slice(local).view([n, 1, shape.local_side, shape.local_side]),
            state: Tensor::from_slice(state).view([n, STATE_FEATURES as i64]),
            feasible,
        }
    }

    pub fn len(&self) -> i64 {
        self.state.size()[0]
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Of `x`, `[steps · envs, …]` step by step, the rows of the environments
/// `idx` at every step, step by step: `[steps · |idx|, …]`.
pub fn sequence_rows(x: &Tensor, steps: i64, envs: i64, idx: &Tensor) -> Tensor {
    let item = x.size()[1..].to_vec();
    let by_env: Vec<i64> = [steps, envs].iter().chain(&item).copied().collect();
    let flat: Vec<i64> = std::iter::once(-1).chain(item.iter().copied()).collect();
    x.view(by_env.as_slice())
        .index_select(1, idx)
        .reshape(flat.as_slice())
}
