//! The learned viewpoint policy (the paper's, docs/experiment.md): the network, the
//! recommender that runs it and its training (behaviour cloning, then
//! recurrent PPO with the MPC in the loop).
//!
//! # Policy files
//!
//! [`LearnedRecommender`] loads the file named by `weights` in
//! `planners/learned.toml` (relative to the planners folder):
//!
//! * **`.safetensors`**: the weights of [`network::PolicyNet`], as written by
//!   `wtln train`. Every tensor name and shape is checked against the
//!   network built from `[network]` and the experiment's observation sizes
//!   before anything is copied; a missing, truncated, corrupt, wrong-shaped
//!   or non-finite file is refused with an error naming it.
//! * **`.pt`**: a TorchScript module (for a policy trained in PyTorch) whose
//!   `forward` has this contract, all tensors `float32` on CPU, batch 1:
//!
//!   | input | shape | meaning |
//!   |---|---|---|
//!   | `maps` | [1, C, 20, 20] | channel 0: entropy of each belief cell, bits (0 in cells that are not free); channel 1: 1.0 in the robot's cell, else 0.0; channel 2 (C = 3, when `[network] obstacle_map = true`, else C = 2): fraction of the cell in an obstacle or wall. Row = belief row (y, from −10 m up), column = x (from −10 m right). With `[network] map_frame = "robot"`: [1, C, 39, 39], the same maps shifted so that the robot's cell is at (19, 19), channel 1 then 1.0 inside the world and 0.0 outside (where the entropy is 0 and the obstacle fraction 1) |
//!   | `local` | [1, 1, 40, 40] | egocentric obstacle grid, 0.1 m cells, 1.0 occupied (outside the world too); row = forward axis, column = left axis, both from −2 m to +2 m |
//!   | `state` | [1, 6] | x/10 m, y/10 m, cos ψ, sin ψ, v / v_max, ω / ω_max |
//!   | `h`, `c` | [1, H] | recurrent state, zeros at the start of an episode; H = `torchscript_lstm_hidden` |
//!   | `feasible` (optional sixth input) | [1, P] | 1.0 where robot position + δ of point k of the P = G² lattice of `[network.action_grid]` (in the `learned.toml` the policy runs with) is an admissible viewpoint, else 0.0; row-major with row = δy, column = δx, as the Python environment's `feasible` observation |
//!
//!   It returns a tuple `(delta, h, c)`, or the three side by side in one
//!   [1, 2 + 2H] tensor (what [`policy::export_torchscript`] writes, since a
//!   saved traced method has a single output): `delta` [1, 2] is the
//!   recommended displacement in metres in the world frame (the harness
//!   clamps it to the ±4 m action square and adds it to the robot
//!   position), `h` and `c` are the next recurrent state ([1, H] each),
//!   passed back on the next call.
//!   A stateless module returns its inputs `h` and `c` unchanged. Sizes
//!   follow the experiment (belief side, local grid side); the module is
//!   called once on a blank observation at load time, so a contract
//!   violation is refused before any episode. [`policy::export_torchscript`]
//!   writes our network in this form.
//!
//!   When `learned.toml` has an `[network.action_grid]` and the module's
//!   `forward` accepts the sixth input, it gets it (a grid policy trained
//!   in Python keeps its mask); a module with five inputs is called with
//!   five. Either way it returns δ. Our grid-head network cannot be
//!   exported: the traced form would return its logits, not δ.
//!
//! The recommender is deterministic (the Gaussian's mean, or the grid
//! head's most likely feasible point), keeps the LSTM state through an
//! episode and zeroes it in `reset`.

mod env;
pub mod network;
pub mod policy;
pub mod symmetry;
pub mod train;

pub use policy::{LearnedConfig, LearnedRecommender};
