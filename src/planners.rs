//! The registry of recommenders and controllers, by name, with their
//! configuration files under `planners/`, and policy files given by name on
//! the command line (`mine=path/to/policy.pt`). The command line's planner
//! list, the sweep, its fingerprint of planner files and training's expert
//! all read [`PLANNERS`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};

use crate::config::{ExperimentConfig, Overrides, PursuitConfig};
use crate::control::{self, Controller, MpcController, PursuitController};
use crate::episode::{self, EpisodeRecord, Trace};
use crate::recommender::{
    names, DecMctsConfig, DecMctsRecommender, FrontierConfig, FrontierRecommender, GreedyConfig,
    GreedyRecommender, MctsConfig, MctsRecommender, RandomRecommender, ViewpointRecommender,
};
use crate::util::Fnv1a;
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
    build: fn(
        &PlannerFiles,
        &Overrides,
        &ExperimentConfig,
    ) -> anyhow::Result<Box<dyn ViewpointRecommender>>,
    /// Files its configuration names (the learned policy's weights).
    named_files: fn(&PlannerFiles, &Overrides) -> anyhow::Result<Vec<PathBuf>>,
}

const MCTS_TOML: &str = "mcts.toml";
pub const GREEDY_TOML: &str = "greedy.toml";
const LEARNED_TOML: &str = "learned.toml";
const LEARNED_PAPER_TOML: &str = "learned_paper.toml";
const FRONTIER_TOML: &str = "frontier.toml";
const DEC_MCTS_TOML: &str = "dec_mcts.toml";

/// Every shipped recommender, in table order.
pub const PLANNERS: &[Planner] = &[
    Planner {
        name: names::MCTS,
        config_file: Some(MCTS_TOML),
        in_table: true,
        build: |files, overrides, _| {
            let cfg: MctsConfig = files.load(MCTS_TOML, overrides)?;
            Ok(Box::new(MctsRecommender::new(cfg)))
        },
        named_files: |_, _| Ok(Vec::new()),
    },
    Planner {
        name: names::GREEDY,
        config_file: Some(GREEDY_TOML),
        in_table: true,
        build: |files, overrides, _| {
            let cfg: GreedyConfig = files.load(GREEDY_TOML, overrides)?;
            Ok(Box::new(GreedyRecommender::new(cfg)))
        },
        named_files: |_, _| Ok(Vec::new()),
    },
    #[cfg(feature = "learned")]
    Planner {
        name: names::LEARNED,
        config_file: Some(LEARNED_TOML),
        in_table: true,
        build: |files, overrides, experiment| {
            learned_policy(names::LEARNED, LEARNED_TOML, files, overrides, experiment)
        },
        named_files: |files, overrides| learned_weights(LEARNED_TOML, files, overrides),
    },
    #[cfg(feature = "learned")]
    Planner {
        name: names::LEARNED_PAPER,
        config_file: Some(LEARNED_PAPER_TOML),
        // The paper's method, a row beside our grid-head variant.
        in_table: true,
        build: |files, overrides, experiment| {
            learned_policy(
                names::LEARNED_PAPER,
                LEARNED_PAPER_TOML,
                files,
                overrides,
                experiment,
            )
        },
        named_files: |files, overrides| learned_weights(LEARNED_PAPER_TOML, files, overrides),
    },
    Planner {
        name: names::FRONTIER,
        config_file: Some(FRONTIER_TOML),
        // Beyond the paper's table: the classical baseline it lacks.
        in_table: true,
        build: |files, overrides, _| {
            let cfg: FrontierConfig = files.load(FRONTIER_TOML, overrides)?;
            Ok(Box::new(FrontierRecommender::new(cfg)))
        },
        named_files: |_, _| Ok(Vec::new()),
    },
    Planner {
        name: names::DEC_MCTS,
        config_file: Some(DEC_MCTS_TOML),
        // A planner for teams, beyond the paper's single-robot table.
        in_table: false,
        build: |files, overrides, _| {
            let cfg: DecMctsConfig = files.load(DEC_MCTS_TOML, overrides)?;
            Ok(Box::new(DecMctsRecommender::new(cfg)))
        },
        named_files: |_, _| Ok(Vec::new()),
    },
    Planner {
        name: names::RANDOM,
        config_file: None,
        in_table: false,
        build: |_, _, _| Ok(Box::new(RandomRecommender::default())),
        named_files: |_, _| Ok(Vec::new()),
    },
];

/// The learned policy of the `config_file` in the planners folder, as the planner `name`.
#[cfg(feature = "learned")]
fn learned_policy(
    name: &str,
    config_file: &str,
    files: &PlannerFiles,
    overrides: &Overrides,
    experiment: &ExperimentConfig,
) -> anyhow::Result<Box<dyn ViewpointRecommender>> {
    let policy = crate::learned::LearnedRecommender::from_config_with(
        &files.path(config_file),
        overrides,
        experiment,
    )?;
    Ok(Box::new(policy.named(name)))
}

/// The weights file a learned policy's `config_file` names.
#[cfg(feature = "learned")]
fn learned_weights(
    config_file: &str,
    files: &PlannerFiles,
    overrides: &Overrides,
) -> anyhow::Result<Vec<PathBuf>> {
    let config = files.path(config_file);
    let weights = overrides
        .load::<crate::learned::LearnedConfig>(&config)?
        .weights;
    Ok(vec![
        crate::learned::policy::weights_dir(&config).join(weights)
    ])
}

/// Whether `name` is one of the shipped learned policies (registered only
/// in builds with libtorch).
fn is_learned(name: &str) -> bool {
    [names::LEARNED, names::LEARNED_PAPER].contains(&name)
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

/// How sweeps fingerprint the built-in planner files, and how messages
/// name them: as the repository folder they were built from.
pub const BUILT_IN_NAME: &str = "planners";

/// The files of `planners/` that the shipped planners read, built into the
/// binary so that it runs from any working directory: (path in the
/// planners folder, bytes). The learned configurations' `weights` files
/// are among them (a unit test holds the two lists together).
const BUILT_IN: &[(&str, &[u8])] = &[
    (MCTS_TOML, include_bytes!("../planners/mcts.toml")),
    (GREEDY_TOML, include_bytes!("../planners/greedy.toml")),
    (LEARNED_TOML, include_bytes!("../planners/learned.toml")),
    (FRONTIER_TOML, include_bytes!("../planners/frontier.toml")),
    (DEC_MCTS_TOML, include_bytes!("../planners/dec_mcts.toml")),
    (
        LEARNED_PAPER_TOML,
        include_bytes!("../planners/learned_paper.toml"),
    ),
    #[cfg(feature = "learned")]
    (
        "learned/grid_ppo_long/iteration1400.safetensors",
        include_bytes!("../planners/learned/grid_ppo_long/iteration1400.safetensors"),
    ),
    #[cfg(feature = "learned")]
    (
        "learned/paper_dagger/policy.safetensors",
        include_bytes!("../planners/learned/paper_dagger/policy.safetensors"),
    ),
];

/// The built-in files written out into a folder of the user's cache, once
/// per content: the planners' loaders read files. Named by a hash of the
/// contents, so that binaries of other commits never share one.
fn built_in_dir() -> anyhow::Result<PathBuf> {
    static DIR: std::sync::OnceLock<Result<PathBuf, String>> = std::sync::OnceLock::new();
    DIR.get_or_init(|| write_built_in().map_err(|e| format!("{e:#}")))
        .clone()
        .map_err(|e| anyhow::anyhow!(e))
}

fn write_built_in() -> anyhow::Result<PathBuf> {
    let mut hash = Fnv1a::default();
    for (name, bytes) in BUILT_IN {
        hash.write(name.as_bytes());
        hash.write(bytes);
    }
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .filter(|p| p.is_absolute())
        .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".cache")))
        .unwrap_or_else(std::env::temp_dir);
    let dir = cache
        .join("where-to-look-next")
        .join(format!("planners-{:016x}", hash.0));
    for (name, bytes) in BUILT_IN {
        let path = dir.join(name);
        if std::fs::read(&path).is_ok_and(|on_disk| on_disk == *bytes) {
            continue;
        }
        let parent = path.parent().expect("a file in the folder");
        std::fs::create_dir_all(parent).with_context(|| {
            format!(
                "cannot create {} for the built-in planner files",
                parent.display()
            )
        })?;
        // A name of this process's own: processes starting together each
        // write a whole copy and rename it into place.
        let tmp = path.with_extension(format!("{}.tmp", std::process::id()));
        std::fs::write(&tmp, bytes)
            .and_then(|()| std::fs::rename(&tmp, &path))
            .with_context(|| {
                format!("cannot write the built-in planner file {}", path.display())
            })?;
    }
    Ok(dir)
}

/// Where planners are defined: the folder of configuration files, and
/// policy files that run as planners of their own name.
#[derive(Debug, Clone)]
pub struct PlannerFiles {
    pub dir: PathBuf,
    /// How fingerprints and messages name `dir`: `dir` itself, or
    /// [`BUILT_IN_NAME`] for the built-in files.
    pub name: PathBuf,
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
        let dir = dir.into();
        Self {
            name: dir.clone(),
            dir,
            policies: BTreeMap::new(),
        }
    }

    /// The shipped planner files, built into the binary.
    pub fn built_in() -> anyhow::Result<Self> {
        Ok(Self {
            dir: built_in_dir()?,
            name: PathBuf::from(BUILT_IN_NAME),
            policies: BTreeMap::new(),
        })
    }

    /// The files in `dir`, or the built-in ones when there is none.
    pub fn dir_or_built_in(dir: Option<&Path>) -> anyhow::Result<Self> {
        match dir {
            Some(dir) => Ok(Self::new(dir)),
            None => Self::built_in(),
        }
    }

    /// How messages name `path`: a file of the folder by the folder's
    /// name, any other file as given.
    pub fn shown(&self, path: &Path) -> PathBuf {
        match path.strip_prefix(&self.dir) {
            Ok(within) => self.name.join(within),
            Err(_) => path.to_path_buf(),
        }
    }

    /// How fingerprints name `path`: a file of the folder as
    /// `planners/FILE` whatever the folder is called or however its path
    /// was typed (`mypl`, `./mypl`, an absolute path or a copy are one
    /// sweep: the bytes decide), any other file as given.
    pub fn fingerprint_name(&self, path: &Path) -> PathBuf {
        match path.strip_prefix(&self.dir) {
            Ok(within) => Path::new(BUILT_IN_NAME).join(within),
            Err(_) => path.to_path_buf(),
        }
    }

    pub fn with_policies(self, policies: BTreeMap<String, PathBuf>) -> Self {
        Self { policies, ..self }
    }

    /// Reads the configuration `file` of the folder with `overrides` laid
    /// over it; errors name the file as [`PlannerFiles::shown`] does.
    pub fn load<T: serde::de::DeserializeOwned + crate::config::Validate>(
        &self,
        file: &str,
        overrides: &Overrides,
    ) -> Result<T, crate::config::ConfigError> {
        let path = self.path(file);
        overrides
            .load(&path)
            .map_err(|e| e.named(self.shown(&path)))
    }

    pub fn path(&self, file: &str) -> PathBuf {
        self.dir.join(file)
    }

    /// Whether the row `name` is of a registered planner or one of the named policies.
    pub fn knows(&self, name: &str) -> bool {
        let planner = planner_of(name);
        registered(planner).is_some() || self.policies.contains_key(planner)
    }

    /// Whether the row `name` runs a network on libtorch, whose kernels may
    /// round differently on another CPU.
    pub fn runs_libtorch(&self, name: &str) -> bool {
        let planner = planner_of(name);
        is_learned(planner) || self.policies.contains_key(planner)
    }
}

/// The planner of a row: `mcts` for `mcts`, `mcts:iterations=25` and
/// `mcts@range_m=5`.
pub fn planner_of(row: &str) -> &str {
    row.split([':', '@']).next().unwrap_or(row)
}

/// A row without its channel: `greedy:candidates=9` for
/// `greedy:candidates=9@range_m=5`.
pub fn without_channel(row: &str) -> &str {
    row.split_once(CHANNEL_MARK).map_or(row, |(rest, _)| rest)
}

/// What starts a row's channel.
const CHANNEL_MARK: char = '@';

/// The word for the ideal radio in a row: `greedy@radio`.
const IDEAL_RADIO: &str = "radio";

/// The experiment a row runs under: `experiment` itself, or with the
/// row's channel ([`with_channel`]) after its `@`.
pub fn row_experiment(
    row: &str,
    experiment: &ExperimentConfig,
) -> anyhow::Result<ExperimentConfig> {
    match row.split_once(CHANNEL_MARK) {
        None => Ok(experiment.clone()),
        Some((_, channel)) => {
            with_channel(experiment, channel).map_err(|e| anyhow::anyhow!("`{row}`: {e}"))
        }
    }
}

/// `experiment` under the radio `channel`: `radio` is the ideal radio (a
/// belief per robot, every message arriving at once); `KEY=VALUE:…` lays
/// those `[team.comms]` settings over it (`range_m=5:line_of_sight=true`).
/// Validated.
pub fn with_channel(
    experiment: &ExperimentConfig,
    channel: &str,
) -> anyhow::Result<ExperimentConfig> {
    let mut out = experiment.clone();
    out.team.comms.model = crate::config::CommsModel::Radio;
    if channel != IDEAL_RADIO {
        let overrides = Overrides::parse(channel).map_err(|e| {
            anyhow::anyhow!("{e}; a channel is `radio` or `KEY=VALUE:…` of [team.comms]")
        })?;
        out.team.comms = overrides
            .lay_over(&out.team.comms)
            .map_err(|e| anyhow::anyhow!("the channel {e}"))?;
        out.team.comms.model = crate::config::CommsModel::Radio;
    }
    out.validate()?;
    Ok(out)
}

/// A row's planner and the settings it lays over that planner's
/// configuration file: `mcts:iterations=25:rollouts=5` is `mcts` with
/// `iterations = 25` and `rollouts = 5` over `mcts.toml`. Such a row keeps
/// its whole name in reports and file names, and its episodes take the
/// planner's seeds, so rows of one planner differ only by their settings.
pub fn split_row(row: &str) -> anyhow::Result<(&str, Overrides)> {
    let row = without_channel(row);
    let Some((planner, settings)) = row.split_once(':') else {
        return Ok((row, Overrides::none()));
    };
    let overrides = Overrides::parse(settings).map_err(|e| anyhow::anyhow!("`{row}`: {e}"))?;
    match registered(planner) {
        Some(p) if p.config_file.is_none() => {
            bail!("`{row}`: planner `{planner}` has no settings to override")
        }
        Some(_) => Ok((planner, overrides)),
        None if is_learned(planner) => Ok((planner, overrides)),
        None => bail!(
            "`{row}`: settings override a shipped planner's file, and `{planner}` is none of {}",
            all_planners().join(", ")
        ),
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
        let Some((name, path)) = entry
            .split_once('=')
            .filter(|(name, _)| !name.contains([':', CHANNEL_MARK]))
        else {
            // A planner, or a planner with settings (`mcts:iterations=25`).
            split_row(entry)?;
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
    let (name, overrides) = split_row(name)?;
    if let Some(path) = files.policies.get(name) {
        return policy_file_recommender(name, path, files, experiment);
    }
    match registered(name) {
        Some(planner) => (planner.build)(files, &overrides, experiment),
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
    let (name, overrides) = split_row(name)?;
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
    out.extend((planner.named_files)(files, &overrides)?);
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

/// Runs the row `planner` (a planner, with settings or not) with the
/// controller `controller` on `scene`: one episode, traced if asked. Each
/// robot of the scene's team gets a recommender and a controller of its own.
pub fn run_episode(
    planner: &str,
    controller: &str,
    files: &PlannerFiles,
    scene: &Scene,
    experiment: &ExperimentConfig,
    record_trace: bool,
) -> anyhow::Result<(EpisodeRecord, Option<Trace>)> {
    let robots = scene.robots();
    let experiment = &row_experiment(planner, experiment)?;
    let mut recommenders = (0..robots)
        .map(|_| recommender(planner, files, experiment))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut controllers = (0..robots)
        .map(|_| self::controller(controller, experiment))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let (mut record, trace) = episode::run_team_episode(
        scene,
        experiment,
        &mut recommenders
            .iter_mut()
            .map(|r| r.as_mut() as &mut dyn ViewpointRecommender)
            .collect::<Vec<_>>(),
        &mut controllers
            .iter_mut()
            .map(|c| c.as_mut() as &mut dyn Controller)
            .collect::<Vec<_>>(),
        record_trace,
    )?;
    record.planner = planner.to_string();
    Ok((record, trace))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every configuration file of a shipped planner, and every weights
    /// file a learned one names, is built in, with the bytes of the
    /// repository's file.
    #[test]
    fn the_built_in_files_are_those_the_shipped_planners_read() {
        let repo = PlannerFiles::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("planners"));
        let built_in = PlannerFiles::built_in().unwrap();
        let names: Vec<&str> = BUILT_IN.iter().map(|(n, _)| *n).collect();
        for p in PLANNERS {
            for file in defining_files(p.name, &repo).unwrap() {
                let within = file.strip_prefix(&repo.dir).unwrap();
                let name = within.to_str().unwrap();
                assert!(
                    names.contains(&name),
                    "{name} (planner {}) is not built in",
                    p.name
                );
                assert_eq!(
                    std::fs::read(built_in.dir.join(within)).unwrap(),
                    std::fs::read(&file).unwrap(),
                    "{name}"
                );
            }
        }
        let shown = built_in.shown(&built_in.path(MCTS_TOML));
        assert_eq!(shown, Path::new("planners/mcts.toml"));
    }
}
