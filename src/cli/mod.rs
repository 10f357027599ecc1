//! The command line: argument parsing and the commands.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::{Args, Parser, Subcommand};

mod render;

use crate::config::{check_team_size, scenario_or_buildings, scenario_or_built_in, Scenario};
use crate::control;
use crate::episode::EpisodeRecord;
use crate::maps::MapSource;
use crate::outputs::{self, IncludedSource, ReportState};
use crate::planners::{self, PlannerFiles};
use crate::provenance::{self, Provenance};
use crate::publish::{self, DrawnRows};
use crate::sweep::{self, RunOptions, Shard, SweepManifest, WriterLock};
use crate::world::Scene;
use crate::{generator, maps, report, util, verify};

#[derive(Debug, Parser)]
#[command(
    name = "wtln",
    version,
    about = "Where to Look Next: a benchmark of viewpoint recommenders with an MPC in the loop"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one episode and print its record.
    Episode(EpisodeArgs),
    /// Sweep planners over the scenario's maps and write the paper's table, CSVs and plots.
    Table(TableArgs),
    /// Combine shard folders of one sweep and write its table, CSVs and plots.
    Merge(MergeArgs),
    /// Draw one episode: world, path, recommended viewpoints, final belief; or animate it.
    Render(RenderArgs),
    /// Rerun some episodes of a results folder and compare them with its stored rows.
    Verify(VerifyArgs),
    /// Rewrite finished folders' summaries, tables and figures from their rows (no sweep episode
    /// runs), or, with --docs, the numbers that pages quote from the committed folders.
    Report(ReportArgs),
    /// Train the learned policy: behaviour cloning, then recurrent PPO with the MPC in the loop.
    Train(TrainArgs),
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Training recipe.
    #[arg(long, default_value = "planners/learned/train.toml")]
    pub config: PathBuf,
    /// Where the policy, its training curve and record go.
    #[arg(long, default_value = "planners/learned")]
    pub out: PathBuf,
    /// Checkpoint folder.
    #[arg(long, default_value = "target/learned-checkpoint")]
    pub checkpoints: PathBuf,
    /// Continue from the checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// End this sitting at the first checkpoint after this many seconds;
    /// continue it later, bit for bit, with --resume.
    #[arg(long, value_name = "SECONDS")]
    pub sitting_s: Option<f64>,
    /// Folder of planner configuration files (the expert's and greedy's).
    #[arg(long, default_value = "planners")]
    pub planners_dir: PathBuf,
}

/// Which rows' map-0 episodes a report draws (`table`, `merge`, `report`).
#[derive(Debug, Args)]
pub struct DrawingsArg {
    /// Rows whose map-0 episodes are drawn (trajectory figures, GIFs):
    /// `plain` the rows without settings (not `mcts:iterations=25`), `all`, or `none`.
    #[arg(long, value_enum, default_value_t = DrawnRows::Plain)]
    pub drawings: DrawnRows,
}

#[derive(Debug, Args)]
pub struct TableArgs {
    /// Scenario file (default: scenarios/paper.toml, built into the binary).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Maps per obstacle count, plans of a floor-plan family, or draws of
    /// the starts and targets on `--map` (default: the scenario's).
    #[arg(long)]
    pub maps: Option<usize>,
    /// Sweep one map file instead of random maps: a ROS `map_server` YAML
    /// (with scenarios/buildings.toml as the default scenario) or a TOML map;
    /// `--maps` seeded draws of the starts and targets on it.
    #[arg(long, value_name = "FILE")]
    pub map: Option<PathBuf>,
    /// Obstacle counts, comma-separated (default: the scenario's).
    #[arg(long, value_delimiter = ',')]
    pub obstacles: Option<Vec<usize>>,
    /// Team sizes, comma-separated: every planner runs with each on the
    /// same maps (default: the scenario's `team.robots`, 1 for the paper).
    #[arg(long, value_delimiter = ',')]
    pub robots: Option<Vec<usize>>,
    /// Planners, comma-separated, in table order; `NAME=FILE` adds a policy
    /// file (.pt TorchScript or .safetensors weights) as a row named NAME;
    /// `NAME:KEY=VALUE[:KEY=VALUE…]` runs a shipped planner with settings
    /// over its file (`mcts:iterations=25`) as a row of that whole name.
    #[arg(long, value_delimiter = ',', default_values_t = planners::table_planners())]
    pub planners: Vec<String>,
    /// Output folder.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Start the output folder's sweep over: delete its rows, table and plots first.
    #[arg(long)]
    pub rerun: bool,
    /// Worker threads (default: one per core). Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Map seed (default: the scenario's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run only the K-th of N disjoint slices of the maps; combine them with `merge`.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Folder of planner configuration files (default: the repository's
    /// planners/ as built into the binary).
    #[arg(long)]
    pub planners_dir: Option<PathBuf>,
    /// Folders of rows made elsewhere (e.g. by `wtln.evaluate` in Python) on
    /// this sweep's maps, comma-separated: reported beside the sweep's
    /// planners (table, intervals, paired differences, charts), not rerun.
    #[arg(long, value_delimiter = ',', value_name = "DIR")]
    pub include: Vec<PathBuf>,
    #[command(flatten)]
    pub drawings: DrawingsArg,
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Shard folders written by `table --shard K/N`.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
    /// Output folder of the merged sweep.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Replace what the tool wrote into --out when it holds another sweep
    /// (a user's own files there are kept).
    #[arg(long)]
    pub replace: bool,
    /// Folder of planner configuration files (default: the repository's
    /// planners/ as built into the binary).
    #[arg(long)]
    pub planners_dir: Option<PathBuf>,
    #[command(flatten)]
    pub drawings: DrawingsArg,
}

#[derive(Debug, Args)]
pub struct RenderArgs {
    #[arg(long)]
    pub planner: String,
    #[command(flatten)]
    pub map: MapArgs,
    /// Image of the episode's end to write (PNG; an SVG is written beside it).
    #[arg(long, required_unless_present = "animate")]
    pub out: Option<PathBuf>,
    /// GIF to write: one frame per policy step.
    #[arg(long)]
    pub animate: Option<PathBuf>,
    /// Folder of planner configuration files (default: the repository's
    /// planners/ as built into the binary).
    #[arg(long)]
    pub planners_dir: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct VerifyArgs {
    /// Results folder written by `table`.
    #[arg(default_value = "results")]
    pub dir: PathBuf,
    /// Episodes to rerun, drawn at random from the folder's rows.
    #[arg(long, default_value_t = 20)]
    pub episodes: usize,
    /// Seed of the draw.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Draw only rows of these planners, comma-separated (default: all).
    #[arg(long, value_delimiter = ',')]
    pub planners: Vec<String>,
    /// Worker threads (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Folder of planner configuration files; they must be the sweep's
    /// (default: the repository's planners/ as built into the binary).
    #[arg(long)]
    pub planners_dir: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Results folders of finished sweeps to rewrite the reports of.
    pub dirs: Vec<PathBuf>,
    /// Report the rows of these folders beside each folder's, as `table --include` does.
    #[arg(long, value_delimiter = ',')]
    pub include: Vec<PathBuf>,
    /// Pages (Markdown) whose quotes, `<!--wtln QUERY-->…<!--/wtln-->`, to rewrite from the
    /// folders they name, relative to the current folder (the repository's root).
    #[arg(long, num_args = 1..)]
    pub docs: Vec<PathBuf>,
    /// With --docs: write nothing, and fail naming every page whose quotes differ from the data.
    #[arg(long, requires = "docs")]
    pub check: bool,
    /// Folder of planner configuration files; they must be the sweep's
    /// (default: the repository's planners/ as built into the binary).
    #[arg(long)]
    pub planners_dir: Option<PathBuf>,
    #[command(flatten)]
    pub drawings: DrawingsArg,
}

/// Which map to run: a random map of the scenario or a map file.
#[derive(Debug, Args)]
pub struct MapArgs {
    /// Scenario file: seed and experiment settings (default:
    /// scenarios/paper.toml, or scenarios/buildings.toml for an occupancy
    /// map; both built into the binary).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Obstacle count of the random map.
    #[arg(long, default_value_t = 2)]
    pub obstacles: usize,
    /// The index of a random map (or of a floor plan, with a floor-plan
    /// scenario such as scenarios/floorplans.toml), or a map file: a ROS `map_server` YAML
    /// (.yaml, with its PGM or PNG image) or a hand-made TOML map (.toml,
    /// see scenarios/maps/).
    #[arg(long, default_value = "0")]
    pub map: MapChoice,
    /// A hand-made map file instead of a random map (as `--map FILE.toml`).
    #[arg(long)]
    pub map_file: Option<PathBuf>,
    /// On an occupancy map, which seeded draw of starts and targets.
    #[arg(long, default_value_t = 0)]
    pub draw: usize,
    /// Robots in the team (default: the scenario's `team.robots`, 1 for the paper).
    #[arg(long)]
    pub robots: Option<usize>,
}

/// `--map`: an index or a file.
#[derive(Debug, Clone)]
pub enum MapChoice {
    Index(usize),
    File(PathBuf),
}

impl std::str::FromStr for MapChoice {
    type Err = std::convert::Infallible;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(s.parse()
            .map_or_else(|_| MapChoice::File(s.into()), MapChoice::Index))
    }
}

impl MapArgs {
    pub fn load(&self) -> anyhow::Result<(Scenario, Scene)> {
        let occupancy_map = matches!(&self.map, MapChoice::File(p) if maps::is_occupancy_map(p));
        let scenario = if occupancy_map {
            scenario_or_buildings(self.scenario.as_deref())?
        } else {
            scenario_or_built_in(self.scenario.as_deref())?
        };
        let robots = self.robots.unwrap_or(scenario.experiment.team.robots);
        check_team_size("--robots", robots)?;
        let scene = match (&self.map_file, &self.map) {
            (Some(path), _) | (None, MapChoice::File(path)) => {
                maps::load_scene(path, &scenario.experiment, scenario.seed, robots, self.draw)?
            }
            (None, MapChoice::Index(index)) if scenario.floorplan.is_some() => {
                maps::floorplan_scene(&scenario, *index, robots, self.draw)?
            }
            (None, MapChoice::Index(index)) => {
                let single = generator::generate(
                    &scenario.experiment,
                    scenario.seed,
                    self.obstacles,
                    *index,
                )?;
                generator::place_team(&scenario.experiment, single, robots)?
            }
        };
        Ok((scenario, scene))
    }
}

#[derive(Debug, Args)]
pub struct EpisodeArgs {
    /// Recommender: one of the registered planners.
    #[arg(long)]
    pub planner: String,
    #[command(flatten)]
    pub map: MapArgs,
    /// Local controller.
    #[arg(long, default_value = control::names::MPC)]
    pub controller: String,
    /// Folder of planner configuration files (default: the repository's
    /// planners/ as built into the binary).
    #[arg(long)]
    pub planners_dir: Option<PathBuf>,
    /// Print the record as one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Episode(args) => episode(args),
        Command::Table(args) => table(args),
        Command::Merge(args) => merge(args),
        Command::Render(args) => render::render(args),
        Command::Verify(args) => verify(args),
        Command::Report(args) => report(args),
        Command::Train(args) => train(args),
    }
}

#[cfg(feature = "learned")]
fn train(args: TrainArgs) -> anyhow::Result<()> {
    crate::learned::train::run(&crate::learned::train::TrainOptions {
        config: args.config,
        out: args.out,
        checkpoints: args.checkpoints,
        resume: args.resume,
        sitting_s: args.sitting_s,
        planners_dir: args.planners_dir,
    })
}

#[cfg(not(feature = "learned"))]
fn train(_args: TrainArgs) -> anyhow::Result<()> {
    bail!("`train` needs libtorch: rebuild with the `learned` feature (the default; see README)")
}

fn command_line() -> String {
    provenance::invoked_command(std::env::args())
}

fn table(args: TableArgs) -> anyhow::Result<()> {
    let mut scenario = match &args.map {
        Some(path) if maps::is_occupancy_map(path) => {
            scenario_or_buildings(args.scenario.as_deref())?
        }
        _ => scenario_or_built_in(args.scenario.as_deref())?,
    };
    let source = match &args.map {
        Some(_) if scenario.floorplan.is_some() => bail!(
            "scenario `{}` is a floor-plan family: sweep its plans without --map, or give --map with another scenario",
            scenario.name
        ),
        Some(path) => MapSource::file(path)?,
        None if scenario.floorplan.is_some() => MapSource::FloorPlans,
        None => MapSource::Random,
    };
    if !source.is_random() {
        if args.obstacles.is_some() {
            bail!(
                "--obstacles counts random boxes, and {} has no random boxes: leave --obstacles out",
                source.family(&scenario)
            );
        }
        // Every map of the family is one group of the table.
        scenario.obstacle_counts = vec![0];
    }
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    let (planner_names, policy_files) = planners::parse_entries(&args.planners)?;
    let files = PlannerFiles::dir_or_built_in(args.planners_dir.as_deref())?
        .with_policies(policy_files.clone());
    let maps = args.maps.unwrap_or(scenario.maps_per_count);
    let obstacle_counts = args
        .obstacles
        .unwrap_or_else(|| scenario.obstacle_counts.clone());
    let robots = args
        .robots
        .unwrap_or_else(|| vec![scenario.experiment.team.robots]);
    check_sweep(maps, &obstacle_counts, &robots, &planner_names, &files)?;
    let manifest = SweepManifest {
        maps,
        obstacle_counts,
        robots,
        planner_configs: sweep::planner_configs(&planner_names, &files)?,
        planners: planner_names,
        policy_files,
        shard: args.shard,
        scenario,
        source,
    };
    let writer = WriterLock::acquire(&args.out, &command_line())?;
    if args.rerun {
        outputs::remove_owned(&args.out)
            .with_context(|| format!("--rerun: cannot clear {}", args.out.display()))?;
    }
    let options = RunOptions {
        threads: args.threads.unwrap_or_else(rayon::current_num_threads),
        progress: true,
        command: command_line(),
    };
    let outcome = sweep::run(&manifest, &files, &args.out, &writer, &options)?;
    let records = outcome.records;
    let table_path = args.out.join(publish::TABLE);
    let report_state = outputs::state(&args.out)?;
    if outcome.ran == 0
        && manifest.shard.is_none()
        && report_state == ReportState::Current
        && args.include.is_empty()
    {
        eprintln!(
            "all {} episodes are already in {} (made by {}); nothing to run, nothing rewritten. \
             To start the folder over: --rerun; for a fresh sweep elsewhere: --out DIR. \
             To check the stored rows on this machine: `wtln verify {}`.",
            records.len(),
            args.out.display(),
            Provenance::read(&args.out)?.summary(),
            args.out.display()
        );
        println!("{}", std::fs::read_to_string(&table_path)?);
        return Ok(());
    }
    if let Some(shard) = manifest.shard {
        eprintln!(
            "shard {shard}: {} episodes in {}; combine the shards with `merge`",
            records.len(),
            args.out.display()
        );
        return Ok(());
    }
    if outcome.ran == 0 && args.include.is_empty() {
        if let ReportState::Outdated(why) = &report_state {
            eprintln!(
                "all {} episodes are already in {}, but {why}: rebuilding the report from the rows (no episode is rerun)",
                records.len(),
                args.out.display()
            );
        }
    }
    report_with_included(
        &args.out,
        &manifest,
        records,
        &files,
        &args.include,
        args.drawings.drawings,
    )?;
    println!("{}", std::fs::read_to_string(table_path)?);
    Ok(())
}

/// Writes the report of the sweep in `dir` from its `records`, with the
/// rows of the `include` folders beside them, each folder's loan on record.
fn report_with_included(
    dir: &Path,
    manifest: &SweepManifest,
    records: Vec<EpisodeRecord>,
    files: &PlannerFiles,
    include: &[PathBuf],
    drawn: DrawnRows,
) -> anyhow::Result<()> {
    let (report, records, lent) = sweep::with_included(manifest, records, include)?;
    let included = lent
        .iter()
        .map(IncludedSource::of)
        .collect::<anyhow::Result<_>>()?;
    publish::write_report(dir, &report, &records, files, drawn, included)
}

fn merge(args: MergeArgs) -> anyhow::Result<()> {
    let writer = WriterLock::acquire(&args.out, &command_line())?;
    let merged = sweep::merge(&args.shards, &args.out, args.replace)?;
    outputs::remove_owned(&args.out)?;
    let (manifest, records) = sweep::write_merged(&args.out, &writer, merged)?;
    let files = manifest.planner_files(args.planners_dir.as_deref())?;
    publish::write_report(
        &args.out,
        &manifest,
        &records,
        &files,
        args.drawings.drawings,
        Vec::new(),
    )?;
    println!(
        "{}",
        std::fs::read_to_string(args.out.join(publish::TABLE))?
    );
    Ok(())
}

fn report(args: ReportArgs) -> anyhow::Result<()> {
    if args.dirs.is_empty() && args.docs.is_empty() {
        bail!("nothing to report: name results folders (`wtln report results`) or pages (`wtln report --docs README.md docs/*.md`)");
    }
    for dir in &args.dirs {
        let manifest = sweep::read_manifest(dir)?.with_context(|| {
            format!(
                "{} holds no sweep (no sweep.json); make one with `wtln table --out {}`",
                dir.display(),
                dir.display()
            )
        })?;
        let files = manifest.planner_files(args.planners_dir.as_deref())?;
        if sweep::planner_configs(&manifest.planners, &files)? != manifest.planner_configs {
            bail!("the planner files differ from those that made the rows of {}: pass the sweep's with --planners-dir", dir.display());
        }
        let _writer = WriterLock::acquire(dir, &command_line())?;
        let records = sweep::read_sweep_rows(&manifest, dir)?;
        let done: std::collections::HashSet<sweep::Job> =
            records.iter().map(sweep::Job::of).collect();
        let missing = manifest.jobs().filter(|j| !done.contains(j)).count();
        if missing > 0 {
            bail!("{} lacks {missing} episodes of its sweep: finish it with the `table` command that made it (its wall.json names it)", dir.display());
        }
        let count = records.len();
        report_with_included(
            dir,
            &manifest,
            records,
            &files,
            &args.include,
            args.drawings.drawings,
        )?;
        eprintln!("{}: report rewritten from its {count} rows", dir.display());
    }
    let root = std::env::current_dir().context("cannot read the current folder")?;
    let mut stale = Vec::new();
    for page in &args.docs {
        let text = std::fs::read_to_string(page)
            .with_context(|| format!("cannot read {}", page.display()))?;
        let rendered = report::quotes::render(&text, &root, &page.display().to_string())?;
        if rendered != text {
            if args.check {
                stale.push(page.display().to_string());
            } else {
                util::write_atomic(page, rendered.as_bytes())?;
                eprintln!("{}: quotes rewritten", page.display());
            }
        }
    }
    if !stale.is_empty() {
        bail!(
            "quotes differ from the committed data in {}: run `wtln report --docs` on them",
            stale.join(", ")
        );
    }
    Ok(())
}

fn verify(args: VerifyArgs) -> anyhow::Result<()> {
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    let draw = verify::Draw {
        episodes: args.episodes,
        seed: args.seed,
        planners: args.planners,
    };
    let found = verify::verify(&args.dir, args.planners_dir.as_deref(), &draw, threads)?;
    for c in &found.checked {
        let what = c.job.to_string();
        if c.mismatches.is_empty() {
            println!("  same     {what}");
        } else {
            let fields: Vec<String> = c
                .mismatches
                .iter()
                .map(|m| format!("{}: stored {}, rerun {}", m.field, m.stored, m.rerun))
                .collect();
            println!("  DIFFERS  {what}: {}", fields.join("; "));
        }
    }
    let checked = found.checked.len();
    let rows = args.dir.join(sweep::EPISODES);
    if let Some(bytes) = found.cut_off_bytes {
        println!(
            "note: the last row of {} is cut off ({bytes} bytes after the last whole row, left out): \
             a run was interrupted; its `table` command, run again, repairs the file and reruns that episode",
            rows.display()
        );
    }
    if found.missing > 0 {
        println!(
            "note: {} lacks {} episodes of its sweep; its `table` command (wall.json names it) finishes it",
            args.dir.display(),
            found.missing
        );
    }
    let differing: Vec<_> = found.differing().collect();
    if differing.is_empty() {
        println!(
            "{checked} of {} episodes of {} rerun: every field matches its stored row (runtime columns aside)",
            found.stored,
            args.dir.display()
        );
        return Ok(());
    }
    let why = if differing.iter().all(|c| c.libtorch) {
        " Only learned-policy rows differ: libtorch chooses its kernels by CPU instruction set, \
         so a policy's floats can round differently on another machine (docs/usage.md, \"verify: checking results\")."
    } else {
        ""
    };
    bail!(
        "{} of {checked} rerun episodes differ from their rows in {}.{why}",
        differing.len(),
        args.dir.join(sweep::EPISODES).display()
    )
}

fn episode(args: EpisodeArgs) -> anyhow::Result<()> {
    let (scenario, scene) = args.map.load()?;
    let files = PlannerFiles::dir_or_built_in(args.planners_dir.as_deref())?;
    let (record, _) = planners::run_episode(
        &args.planner,
        &args.controller,
        &files,
        &scene,
        &scenario.experiment,
        false,
    )
    .with_context(|| format!("episode of `{}` on {}", args.planner, scene.label))?;
    if args.json {
        println!("{}", serde_json::to_string(&record)?);
    } else {
        print!("{}", episode_summary(&record, &scene));
    }
    Ok(())
}

/// The first item that also appears earlier in `items`.
fn first_repeated<T: PartialEq>(items: &[T]) -> Option<&T> {
    items
        .iter()
        .enumerate()
        .find(|&(i, x)| items[..i].contains(x))
        .map(|(_, x)| x)
}

/// A short human-readable account of one episode.
fn episode_summary(r: &EpisodeRecord, scene: &Scene) -> String {
    let outcome = format!("{} ({} policy steps)", r.outcome_in_words(), r.policy_steps);
    let ms = |s: f64| s * 1e3;
    let mut out = format!(
        "{} on {} (map hash {})\n",
        r.planner, scene.label, r.map_hash
    );
    let world = &scene.world;
    let to_cover = world.free_cells().len();
    let excluded = world.excluded_cells();
    let coverage = format!(
        "{:.1} % of the {to_cover} cells to cover{}",
        r.coverage_curve.last().map_or(0.0, |&c| c as f64 / 10.0),
        if excluded > 0 {
            format!(
                " ({excluded} free cells, {:.1} %, left out: no robot can see them)",
                100.0 * excluded as f64 / (to_cover + excluded) as f64
            )
        } else {
            String::new()
        }
    );
    for (what, value) in [
        ("outcome", outcome),
        ("reward", format!("{:.2}", r.reward)),
        (
            "entropy left",
            format!("{:.1} % of the free cells' prior", 100.0 * r.entropy_ratio),
        ),
        ("coverage", coverage),
        ("path length", format!("{:.1} m", r.path_length_m)),
        ("min clearance", format!("{:.3} m", r.min_clearance_m)),
    ]
    .into_iter()
    .chain(r.min_robot_clearance_m.map(|c| {
        (
            "between robots",
            format!(
                "{c:.3} m closest approach of two robots ({} robots)",
                r.robots
            ),
        )
    }))
    .chain([
        (
            "recommender",
            format!(
                "{:.3} ms per call (max {:.3} ms)",
                ms(r.runtime_mean_s),
                ms(r.runtime_max_s)
            ),
        ),
        (
            "controller",
            format!(
                "{:.3} ms per step, {:.1} interior-point iterations per QP, {} fallbacks",
                ms(r.mpc_mean_s),
                r.mpc_iterations_mean,
                r.mpc_fallbacks
            ),
        ),
    ]) {
        out.push_str(&format!("  {:<14} {value}\n", format!("{what}:")));
    }
    out
}

/// Refuses sweep arguments that would run nothing, name an unknown
/// planner or a team size out of range, or run a planner, an obstacle
/// count or a team size twice.
fn check_sweep(
    maps: usize,
    obstacle_counts: &[usize],
    robots: &[usize],
    planner_names: &[String],
    files: &PlannerFiles,
) -> anyhow::Result<()> {
    for &n in robots {
        check_team_size("--robots", n)?;
    }
    if robots.is_empty() {
        bail!("no team sizes to sweep; give --robots, e.g. --robots 1,2,3");
    }
    if let Some(n) = first_repeated(robots) {
        bail!("team size {n} is listed twice in --robots");
    }
    if maps == 0 {
        bail!("--maps 0 would run no episode and write an empty table; give at least 1");
    }
    if obstacle_counts.is_empty() {
        bail!("no obstacle counts to sweep; give --obstacles, e.g. --obstacles 1,2,3");
    }
    if planner_names.is_empty() || planner_names.iter().any(|p| p.is_empty()) {
        bail!(
            "--planners needs a comma-separated list of planners: {}",
            planners::all_planners().join(", ")
        );
    }
    for p in planner_names {
        if !files.knows(p) {
            bail!(
                "unknown planner `{p}`; known planners: {} (or NAME=FILE for a policy file, NAME:KEY=VALUE for a planner with a setting changed)",
                planners::all_planners().join(", ")
            );
        }
    }
    if let Some(p) = first_repeated(planner_names) {
        bail!("planner `{p}` is listed twice in --planners; each planner is one row of the table");
    }
    if let Some(n) = first_repeated(obstacle_counts) {
        bail!("obstacle count {n} is listed twice in --obstacles");
    }
    Ok(())
}
