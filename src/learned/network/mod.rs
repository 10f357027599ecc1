//! The policy network of the paper in `tch`: two CNN encoders with
//! reconstruction decoders, two fully connected layers, an LSTM cell and the
//! Gaussian actor and critic heads.
//!
//! ```text
//! [H, X] 2×20×20 ─ conv 64@5×5/2 ─ conv 32@3×3/2 ─ conv 8@3×3/2 ─ FC ─ z_map ─┐   (decoder: z_map → [H, X])
//! O      1×40×40 ─ conv 64@5×5/2 ─ conv 32@3×3/2 ─ conv 8@3×3/2 ─ FC ─ z_obs ─┤   (decoder: z_obs → O)
//! x      6 ──────────────────────────────────────────────────────────────────┤
//!                                         concat ─ FC ─ FC ─ LSTM ─┬─ actor: mean, log-std of δ (2 + 2)
//!                                                                  └─ critic: value (1)
//! ```
//!
//! With `[network] action_grid = { … }` ([`ActionHead::Grid`]) the actor is a categorical head instead
//! (a variant of the paper's, RECORD.md): one logit per point of an
//! [`crate::observation::ActionGrid`] over the action square, infeasible points masked out
//! (outside the world, too close to an obstacle, out of sight), so every
//! action is a viewpoint the robot can reach and see, and the head can
//! hold several good answers without averaging them into a bad one.
//!
//! With `map_frame = "robot"` the map encoder sees 39 × 39 maps centred on
//! the robot's cell ([`MapFrame::Robot`]).
//!
//! [`PolicyNet`] is the network as training runs it (batches and
//! sequences, differentiable); [`ActingNet`] is the same network laid out
//! for the recommender's one observation per call.
//!
//! Convolutions pad by half the kernel, so every stride-2 layer halves the
//! side (rounding up). The actor's mean is `a·tanh(·)` with `a` the action
//! half extent, so it always lies in the action square; δ is in metres in
//! the global (world) frame.

mod acting;
mod batch;
mod coders;
mod config;
mod heads;
mod net;
mod shape;
mod weights;

pub use crate::observation::MapFrame;
pub use acting::ActingNet;
pub use batch::{sequence_rows, ObservationBatch};
pub use coders::conv_side;
pub use config::{ActionHead, GaussianHead, NetworkConfig};
pub use heads::{gaussian_entropy, gaussian_log_prob, ActionDistribution, Heads, LstmState};
pub use net::PolicyNet;
pub use shape::ObservationShape;
pub use weights::{grow_weights, load_weights, save_weights, write_safetensors_atomic};
