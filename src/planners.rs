//! The registry of recommenders and controllers, by name, with their
//! configuration files under `planners/`, and policy files given by name on
//! the command line (`mine=path/to/policy.pt`). The command line's planner
//! list, the sweep, its fingerprint of planner files and training's expert
//! all read [`PLANNERS`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::bail;

use crate::config::{ExperimentConfig, PursuitConfig};
use crate::control::{self, Controller, MpcController, PursuitController};
use crate::episode::{self, EpisodeRecord, Trace};
use crate::recommender::{
    names, FrontierConfig, FrontierRecommender, GreedyConfig, GreedyRecommender, MctsConfig,
    MctsRecommender, RandomRecommender, ViewpointRecommender,
};
use crate::world::Scene;

/// A recommender the harness ships.
pub struct Planner {
    /// Its name on the command line and in reports; hashed into its seeds.
    pub name: &'static str,
    /// Its configuration file in the planners folder, if it has one.
    pub config_file: Option<&'static str>,
    /// Whether it is a row of the table (the paper's three, and frontier
    /// exploration beside them, which has no published value).
    pub in_table: bool,
    build: fn(&PlannerFiles, &ExperimentConfig) -> anyhow::Result<Box<dyn ViewpointRecommender>>,
    /// Files its configuration names (the learned policy's weights).
    named_files: fn(&PlannerFiles) -> anyhow::Result<Vec<PathBuf>>,
}

const MCTS_TOML: &str = "mcts.toml";
pub const GREEDY_TOML: &str = "greedy.toml";
const LEARNED_TOML: &str = "learned.toml";
const LEARNED_SPEC_TOML: &str = "learned_spec.toml";
const FRONTIER_TOML: &str = "frontier.toml";

/// Every shipped recommender, in table order.
pub const PLANNERS: &[Planner] = &[
    Planner {
        name: names::MCTS,
        config_file: Some(MCTS_TOML),
        in_table: true,
        build: |files, _| {
            let cfg = MctsConfig::load(&files.path(MCTS_TOML))?;
            Ok(Box::new(MctsRecommender::new(cfg)))
        },
        named_files: |_| Ok(Vec::new()),
    },
    Planner {
        name: names::GREEDY,
        config_file: Some(GREEDY_TOML),
        in_table: true,
        build: |files, _| {
            let cfg = GreedyConfig::load(&files.path(GREEDY_TOML))?;
            Ok(Box::new(GreedyRecommender::new(cfg)))
        },
        named_files: |_| Ok(Vec::new()),
    },
    #[cfg(feature = "learned")]
    Planner {
        name: names::LEARNED,
        config_file: Some(LEARNED_TOML),
        in_table: true,
        build: |files, experiment| learned_policy(names::LEARNED, LEARNED_TOML, files, experiment),
        named_files: |files| learned_weights(LEARNED_TOML, files),
    },
    #[cfg(feature = "learned")]
    Planner {
        name: names::LEARNED_SPEC,
        config_file: Some(LEARNED_SPEC_TOML),
        // The paper's table has one learned row: the shipped variant.
        in_table: false,
        build: |files, experiment| {
            learned_policy(names::LEARNED_SPEC, LEARNED_SPEC_TOML, files, experiment)
        },
        named_files: |files| learned_weights(LEARNED_SPEC_TOML, files),
    },
    Planner {
        name: names::FRONTIER,
        config_file: Some(FRONTIER_TOML),
        // Beyond the paper's table: the classical baseline it lacks.
        in_table: true,
        build: |files, _| {
            let cfg = FrontierConfig::load(&files.path(FRONTIER_TOML))?;
            Ok(Box::new(FrontierRecommender::new(cfg)))
        },
        named_files: |_| Ok(Vec::new()),
    },
    Planner {
        name: names::RANDOM,
        config_file: None,
        in_table: false,
        build: |_, _| Ok(Box::new(RandomRecommender::default())),
        named_files: |_| Ok(Vec::new()),
    },
];

/// The learned policy of the `config_file` in the planners folder, as the planner `name`.
#[cfg(feature = "learned")]
fn learned_policy(
    name: &str,
    config_file: &str,
    files: &PlannerFiles,
    experiment: &ExperimentConfig,
) -> anyhow::Result<Box<dyn ViewpointRecommender>> {
    let policy =
        crate::learned::LearnedRecommender::from_config(&files.path(config_file), experiment)?;
    Ok(Box::new(policy.named(name)))
}

/// The weights file a learned policy's `config_file` names.
#[cfg(feature = "learned")]
fn learned_weights(config_file: &str, files: &PlannerFiles) -> anyhow::Result<Vec<PathBuf>> {
    let config = files.path(config_file);
    let weights = crate::learned::LearnedConfig::load(&config)?.weights;
    Ok(vec![
        crate::learned::policy::weights_dir(&config).join(weights)
    ])
}

/// Whether `name` is one of the shipped learned policies (registered only
/// in builds with libtorch).
fn is_learned(name: &str) -> bool {
    [names::LEARNED, names::LEARNED_SPEC].contains(&name)
}

/// The shipped recommender called `name`.
pub fn registered(name: &str) -> Option<&'static Planner> {
    PLANNERS.iter().find(|p| p.name == name)
}

/// Names of the shipped recommenders, in table order.
pub fn all_planners() -> Vec<&'static str> {
    PLANNERS.iter().map(|p| p.name).collect()
}

/// The planners of the paper's table that this build has.
pub fn table_planners() -> Vec<String> {
    PLANNERS
        .iter()
        .filter(|p| p.in_table)
        .map(|p| p.name.to_string())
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
        registered(name).is_some() || self.policies.contains_key(name)
    }

    /// Whether `name` runs a network on libtorch, whose kernels may round
    /// differently on another CPU.
    pub fn runs_libtorch(&self, name: &str) -> bool {
        is_learned(name) || self.policies.contains_key(name)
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
        if registered(name).is_some() {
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

/// Builds the recommender called `name`: a named policy file or a shipped planner.
pub fn recommender(
    name: &str,
    files: &PlannerFiles,
    experiment: &ExperimentConfig,
) -> anyhow::Result<Box<dyn ViewpointRecommender>> {
    if let Some(path) = files.policies.get(name) {
        return policy_file_recommender(name, path, files, experiment);
    }
    match registered(name) {
        Some(planner) => (planner.build)(files, experiment),
        None if is_learned(name) => bail!(
            "planner `{name}` needs libtorch: rebuild with the `learned` feature (the default; see README)"
        ),
        None => bail!(
            "unknown planner `{name}`; known planners: {}",
            all_planners().join(", ")
        ),
    }
}

#[cfg(feature = "learned")]
fn policy_file_recommender(
    name: &str,
    path: &Path,
    files: &PlannerFiles,
    experiment: &ExperimentConfig,
) -> anyhow::Result<Box<dyn ViewpointRecommender>> {
    let policy = crate::learned::LearnedRecommender::from_policy_file(
        name,
        path,
        &files.path(LEARNED_TOML),
        experiment,
    )?;
    Ok(Box::new(policy))
}

#[cfg(not(feature = "learned"))]
fn policy_file_recommender(
    name: &str,
    _path: &Path,
    _files: &PlannerFiles,
    _experiment: &ExperimentConfig,
) -> anyhow::Result<Box<dyn ViewpointRecommender>> {
    bail!("policy `{name}` needs libtorch: rebuild with the `learned` feature (the default; see README)")
}

/// The files that define a planner: its configuration and, for a learned
/// policy, its weights. A sweep fingerprints them so that changed files are
/// never mixed into old rows.
pub fn defining_files(name: &str, files: &PlannerFiles) -> anyhow::Result<Vec<PathBuf>> {
    if let Some(path) = files.policies.get(name) {
        return Ok(vec![files.path(LEARNED_TOML), path.clone()]);
    }
    let Some(planner) = registered(name) else {
        return Ok(Vec::new());
    };
    let mut out: Vec<PathBuf> = planner
        .config_file
        .map(|f| files.path(f))
        .into_iter()
        .collect();
    out.extend((planner.named_files)(files)?);
    Ok(out)
}

/// A local controller the harness knows.
pub struct ControllerEntry {
    pub name: &'static str,
    build: fn(&ExperimentConfig) -> anyhow::Result<Box<dyn Controller>>,
}

/// Every local controller; the first is the default.
pub const CONTROLLERS: &[ControllerEntry] = &[
    ControllerEntry {
        name: control::names::MPC,
        build: |experiment| Ok(Box::new(MpcController::for_experiment(experiment)?)),
    },
    ControllerEntry {
        name: control::names::PURSUIT,
        build: |experiment| {
            Ok(Box::new(PursuitController::new(
                PursuitConfig::default(),
                experiment.robot.clone(),
            )))
        },
    },
];

pub fn controller(
    name: &str,
    experiment: &ExperimentConfig,
) -> anyhow::Result<Box<dyn Controller>> {
    match CONTROLLERS.iter().find(|c| c.name == name) {
        Some(c) => (c.build)(experiment),
        None => bail!(
            "unknown controller `{name}`; known controllers: {}",
            CONTROLLERS
                .iter()
                .map(|c| c.name)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Runs the recommender `planner` with the controller `controller` on
/// `scene`: one episode, traced if asked.
pub fn run_episode(
    planner: &str,
    controller: &str,
    files: &PlannerFiles,
    scene: &Scene,
    experiment: &ExperimentConfig,
    record_trace: bool,
) -> anyhow::Result<(EpisodeRecord, Option<Trace>)> {
    let mut recommender = recommender(planner, files, experiment)?;
    let mut controller = self::controller(controller, experiment)?;
    episode::run_episode(
        scene,
        experiment,
        recommender.as_mut(),
        controller.as_mut(),
        record_trace,
    )
}
