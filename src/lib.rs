//! Benchmark harness for viewpoint recommenders in robot information
//! gathering: a reproduction of Lodel et al., "Where to Look Next" (ICRA 2022).
//!
//! Data flows one way: [`config`] and [`generator`]/[`mapfile`] make a
//! [`world::Scene`]; [`episode`] runs it (sensing, belief, recommender,
//! controller, dynamics) into an [`episode::EpisodeRecord`]; the sweep and
//! the report turn records into the table.

pub mod belief;
pub mod cells;
pub mod cli;
pub mod clock;
pub mod comms;
pub mod config;
pub mod control;
pub mod env;
pub mod episode;
pub mod generator;
pub mod geometry;
#[cfg(feature = "learned")]
pub mod learned;
pub mod mapfile;
pub mod maps;
pub mod observation;
pub mod outputs;
pub mod planners;
pub mod plots;
pub mod provenance;
pub mod publish;
pub mod recommender;
pub mod report;
pub mod robot;
pub mod sensing;
pub mod sweep;
pub mod util;
pub mod verify;
pub mod world;

/// mimalloc for every allocation of the process (feature `mimalloc`, on by
/// default; off for the Python extension, which must leave CPython's allocator alone), libtorch's included (its
/// `override` feature exports `malloc` and friends, which take precedence over glibc's).
/// Built with `no_thp`: asked for transparent huge pages, every purge of freed
/// memory cost the kernel a fresh 2 MiB page to zero, about a fifth of the time
/// of a PPO iteration (docs/performance.md, "Training throughput").
#[cfg(feature = "mimalloc")]
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
