//! The registry of recommenders and controllers, by name, with their
//! configuration files under `planners/`.

use std::path::PathBuf;

use anyhow::bail;

use crate::config::ExperimentConfig;
use crate::control::{Controller, MpcController, PursuitConfig, PursuitController};
use crate::recommender::{
    GreedyConfig, GreedyRecommender, MctsConfig, MctsRecommender, RandomRecommender,
    ViewpointRecommender,
};

/// Recommenders the harness knows, in table order.
pub fn all_planners() -> Vec<&'static str> {
    let mut p = vec!["mcts", "greedy"];
    if cfg!(feature = "learned") {
        p.push("learned");
    }
    p.push("random");
    p
}

/// The planners of the paper's table that this build has.
pub fn table_planners() -> Vec<String> {
    all_planners()
        .into_iter()
        .filter(|p| *p != "random")
        .map(String::from)
        .collect()
}

/// Where planner configuration files live.
#[derive(Debug, Clone)]
pub struct PlannerFiles {
    pub dir: PathBuf,
}

impl Default for PlannerFiles {
    fn default() -> Self {
        Self {
            dir: PathBuf::from("planners"),
        }
    }
}

impl PlannerFiles {
    pub fn path(&self, file: &str) -> PathBuf {
        self.dir.join(file)
    }
}

/// Builds the recommender called `name`.
pub fn recommender(
    name: &str,
    files: &PlannerFiles,
    _config: &ExperimentConfig,
) -> anyhow::Result<Box<dyn ViewpointRecommender>> {
    match name {
        "random" => Ok(Box::new(RandomRecommender::default())),
        "greedy" => Ok(Box::new(GreedyRecommender::new(GreedyConfig::load(&files.path("greedy.toml"))?))),
        "mcts" => Ok(Box::new(MctsRecommender::new(MctsConfig::load(&files.path("mcts.toml"))?))),
        #[cfg(feature = "learned")]
        "learned" => Ok(Box::new(crate::learned::LearnedRecommender::from_files(files, _config)?)),
        #[cfg(not(feature = "learned"))]
        "learned" => bail!("planner `learned` needs libtorch: rebuild with the `learned` feature (the default; see README)"),
        other => bail!("unknown planner `{other}`; known planners: {}", all_planners().join(", ")),
    }
}

/// The files under the planners folder that define a planner: its
/// configuration and, for the learned policy, its weights. A sweep
/// fingerprints them so that changed files are never mixed into old rows.
pub fn defining_files(name: &str, files: &PlannerFiles) -> anyhow::Result<Vec<PathBuf>> {
    Ok(match name {
        "greedy" => vec![files.path("greedy.toml")],
        "mcts" => vec![files.path("mcts.toml")],
        #[cfg(feature = "learned")]
        "learned" => {
            let config = files.path("learned.toml");
            let weights = files
                .dir
                .join(crate::learned::LearnedConfig::load(&config)?.weights);
            vec![config, weights]
        }
        _ => vec![],
    })
}

/// Local controllers the harness knows.
pub const CONTROLLERS: &[&str] = &["mpc", "pursuit"];

pub fn controller(name: &str, config: &ExperimentConfig) -> anyhow::Result<Box<dyn Controller>> {
    match name {
        "mpc" => Ok(Box::new(MpcController::new(
            config.mpc.clone(),
            config.robot.clone(),
        )?)),
        "pursuit" => Ok(Box::new(PursuitController::new(
            PursuitConfig::default(),
            config.robot.clone(),
        ))),
        other => bail!(
            "unknown controller `{other}`; known controllers: {}",
            CONTROLLERS.join(", ")
        ),
    }
}
