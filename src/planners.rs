//! The registry of recommenders and controllers, by name, with their
//! configuration files under `planners/`, and policy files given by name on
//! the command line (`mine=path/to/policy.pt`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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

/// Where planners are defined: the folder of configuration files, and
/// policy files that run as planners of their own name.
#[derive(Debug, Clone)]
pub struct PlannerFiles {
    pub dir: PathBuf,
    /// Named policy files (`.pt` or `.safetensors`), each run like `learned`
    /// with the sizes and settings of `learned.toml`.
    pub policies: BTreeMap<String, PathBuf>,
}

impl Default for PlannerFiles {
    fn default() -> Self {
        Self::new("planners")
    }
}

impl PlannerFiles {
    /// The configuration files in `dir`, no named policies.
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self {
            dir: dir.into(),
            policies: BTreeMap::new(),
        }
    }

    pub fn with_policies(self, policies: BTreeMap<String, PathBuf>) -> Self {
        Self { policies, ..self }
    }

    pub fn path(&self, file: &str) -> PathBuf {
        self.dir.join(file)
    }

    /// Whether `name` is a registered planner or one of the named policies.
    pub fn knows(&self, name: &str) -> bool {
        all_planners().contains(&name) || self.policies.contains_key(name)
    }

    /// Whether `name` runs a network on libtorch, whose kernels may round
    /// differently on another CPU.
    pub fn runs_libtorch(&self, name: &str) -> bool {
        name == "learned" || self.policies.contains_key(name)
    }
}

/// Splits `--planners` entries into planner names, in order, and named
/// policy files (`name=path`). Refuses names that clash with a registered
/// planner or would not make a file name.
pub fn parse_entries(
    entries: &[String],
) -> anyhow::Result<(Vec<String>, BTreeMap<String, PathBuf>)> {
    let mut names = Vec::new();
    let mut policies = BTreeMap::new();
    for entry in entries {
        let Some((name, path)) = entry.split_once('=') else {
            names.push(entry.clone());
            continue;
        };
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            bail!("`{entry}`: a policy's name (before `=`) must be letters, digits, `_` or `-`, e.g. mine=path/to/policy.pt");
        }
        if all_planners().contains(&name) {
            bail!("`{entry}`: `{name}` is a registered planner; give the policy another name");
        }
        if path.is_empty() {
            bail!("`{entry}`: no policy file after `=`; e.g. {name}=path/to/policy.pt");
        }
        names.push(name.to_string());
        policies.insert(name.to_string(), PathBuf::from(path));
    }
    Ok((names, policies))
}

/// Builds the recommender called `name`.
pub fn recommender(
    name: &str,
    files: &PlannerFiles,
    _config: &ExperimentConfig,
) -> anyhow::Result<Box<dyn ViewpointRecommender>> {
    if let Some(path) = files.policies.get(name) {
        return policy_file_recommender(name, path, files, _config);
    }
    match name {
        "random" => Ok(Box::new(RandomRecommender::default())),
        "greedy" => Ok(Box::new(GreedyRecommender::new(GreedyConfig::load(&files.path("greedy.toml"))?))),
        "mcts" => Ok(Box::new(MctsRecommender::new(MctsConfig::load(&files.path("mcts.toml"))?))),
        #[cfg(feature = "learned")]
        "learned" => Ok(Box::new(crate::learned::LearnedRecommender::from_config(&files.path("learned.toml"), _config)?)),
        #[cfg(not(feature = "learned"))]
        "learned" => bail!("planner `learned` needs libtorch: rebuild with the `learned` feature (the default; see README)"),
        other => bail!("unknown planner `{other}`; known planners: {}", all_planners().join(", ")),
    }
}

#[cfg(feature = "learned")]
fn policy_file_recommender(
    name: &str,
    path: &Path,
    files: &PlannerFiles,
    config: &ExperimentConfig,
) -> anyhow::Result<Box<dyn ViewpointRecommender>> {
    Ok(Box::new(
        crate::learned::LearnedRecommender::from_policy_file(
            name,
            path,
            &files.path("learned.toml"),
            config,
        )?,
    ))
}

#[cfg(not(feature = "learned"))]
fn policy_file_recommender(
    name: &str,
    _path: &Path,
    _files: &PlannerFiles,
    _config: &ExperimentConfig,
) -> anyhow::Result<Box<dyn ViewpointRecommender>> {
    bail!("policy `{name}` needs libtorch: rebuild with the `learned` feature (the default; see README)")
}

/// The files that define a planner: its configuration and, for a learned
/// policy, its weights. A sweep fingerprints them so that changed files are
/// never mixed into old rows.
pub fn defining_files(name: &str, files: &PlannerFiles) -> anyhow::Result<Vec<PathBuf>> {
    if let Some(path) = files.policies.get(name) {
        return Ok(vec![files.path("learned.toml"), path.clone()]);
    }
    Ok(match name {
        "greedy" => vec![files.path("greedy.toml")],
        "mcts" => vec![files.path("mcts.toml")],
        #[cfg(feature = "learned")]
        "learned" => {
            let config = files.path("learned.toml");
            let weights = crate::learned::policy::weights_dir(&config)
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
