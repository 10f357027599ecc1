//! The integration tests, in one binary (every test binary links libtorch:
//! one link instead of one per area). A module per area.

mod architecture;
mod cli;
mod comms;
mod docs;
mod env;
mod episode;
mod frontier;
#[cfg(feature = "learned")]
mod learned;
mod maps;
mod mpc;
mod planners;
mod reliability;
mod settings;
mod store;
mod team;
