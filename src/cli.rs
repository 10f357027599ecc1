//! The command line: argument parsing and the commands.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Parser, Subcommand};

use crate::config::{default_scenario_path, Scenario};
use crate::episode::run_episode;
use crate::planners::{self, PlannerFiles};
use crate::world::Scene;
use crate::{generator, mapfile};

#[derive(Debug, Parser)]
#[command(name = "wtln", version, about = "Where to Look Next: a benchmark of viewpoint recommenders with an MPC in the loop")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one episode and print its record.
    Episode(EpisodeArgs),
}

/// Which map to run: a random map of the scenario or a map file.
#[derive(Debug, Args)]
pub struct MapArgs {
    /// Scenario file (seed and experiment settings).
    #[arg(long, default_value_os_t = default_scenario_path())]
    pub scenario: PathBuf,
    /// Obstacle count of the random map.
    #[arg(long, default_value_t = 2)]
    pub obstacles: usize,
    /// Index of the random map.
    #[arg(long, default_value_t = 0)]
    pub map: usize,
    /// A hand-made map file instead of a random map (see scenarios/maps/).
    #[arg(long)]
    pub map_file: Option<PathBuf>,
}

impl MapArgs {
    pub fn load(&self) -> anyhow::Result<(Scenario, Scene)> {
        let scenario = Scenario::load(&self.scenario)?;
        let scene = match &self.map_file {
            Some(path) => mapfile::load(path, &scenario.experiment)?,
            None => generator::generate(&scenario.experiment, scenario.seed, self.obstacles, self.map)?,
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
    #[arg(long, default_value = "mpc")]
    pub controller: String,
    /// Folder of planner configuration files.
    #[arg(long, default_value = "planners")]
    pub planners_dir: PathBuf,
    /// Print the record as one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Episode(args) => episode(args),
    }
}

fn episode(args: EpisodeArgs) -> anyhow::Result<()> {
    let (scenario, scene) = args.map.load()?;
    let files = PlannerFiles { dir: args.planners_dir };
    let mut recommender = planners::recommender(&args.planner, &files, &scenario.experiment)?;
    let mut controller = planners::controller(&args.controller, &scenario.experiment)?;
    let (record, _) = run_episode(&scene, &scenario.experiment, recommender.as_mut(), controller.as_mut(), false)
        .with_context(|| format!("episode of `{}` on {}", args.planner, scene.label))?;
    if args.json {
        println!("{}", serde_json::to_string(&record)?);
    } else {
        println!("{record:#?}");
    }
    Ok(())
}
