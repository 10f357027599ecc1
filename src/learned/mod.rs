//! The learned viewpoint policy (scratch).
pub mod network;
