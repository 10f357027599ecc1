//! Map sources that are not random boxes: occupancy grids, what reads or
//! makes them, and the one door from a map file to a [`Scene`].
//!
//! - [`occupancy`]: the world-frame grid every source hands over, and its
//!   conservative resampling onto another cell size.
//! - [`ros`]: ROS `map_server` maps (a YAML file and a PGM or PNG image),
//!   read as nav2 reads them, and written.
//! - [`rectangles`]: a grid's blocked cells as the world's shapes.
//! - [`scene`]: a grid as a [`World`](crate::world::World), and the starts
//!   and targets placed on it.
//! - [`MapSource`]: which of these (or the paper's random boxes) a sweep or
//!   an environment draws its maps from.

pub mod floorplan;
pub mod occupancy;
pub mod rectangles;
pub mod ros;
pub mod scene;
mod source;

use std::path::Path;

pub use occupancy::{Occupancy, OccupancyGrid};
pub use source::MapSource;

use crate::config::{ExperimentConfig, Scenario};
use crate::world::Scene;
use crate::{generator, mapfile};

/// Whether `path` names an occupancy map (a ROS `map_server` YAML) by its extension.
pub fn is_occupancy_map(path: &Path) -> bool {
    let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    matches!(extension.to_ascii_lowercase().as_str(), "yaml" | "yml")
}

/// A map file as a scene with a team of `robots`, by its extension: a ROS
/// `map_server` YAML (`.yaml`, `.yml`) or a hand-made TOML map (`.toml`).
/// On an occupancy map, `(seed, draw)` seed the starts and targets.
pub fn load_scene(
    path: &Path,
    config: &ExperimentConfig,
    seed: u64,
    robots: usize,
    draw: usize,
) -> anyhow::Result<Scene> {
    if is_occupancy_map(path) {
        let map = ros::read(path)?;
        let world = scene::world_of(config, &map.grid, "image").map_err(|e| e.in_file(path))?;
        let label = path.file_stem().map_or_else(
            || path.display().to_string(),
            |s| s.to_string_lossy().into_owned(),
        );
        return Ok(
            scene::place(config, world, None, robots, (seed, draw), label)
                .map_err(|e| e.in_file(path))?,
        );
    }
    let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    if extension.eq_ignore_ascii_case("toml") {
        let single = mapfile::load(path, config)?;
        return Ok(generator::place_team(config, single, robots)?);
    }
    anyhow::bail!(
        "{}: unknown map format; give a ROS map_server file (.yaml, with its PGM or PNG image) or a hand-made map (.toml)",
        path.display()
    )
}

/// Plan `index` of a scenario's floor-plan family as a scene with a team
/// of `robots`: robot 0 starts at the entrance, and `draw` seeds the
/// teammates and targets.
pub fn floorplan_scene(
    scenario: &Scenario,
    index: usize,
    robots: usize,
    draw: usize,
) -> anyhow::Result<Scene> {
    let Some(plans) = &scenario.floorplan else {
        anyhow::bail!("scenario `{}` has no [floorplan] table", scenario.name);
    };
    let config = &scenario.experiment;
    let plan = floorplan::generate(plans, scenario.seed, index)?;
    let world = scene::world_of(config, &plan.grid, "floorplan")?;
    let seed = floorplan::plan_seed(scenario.seed, index);
    let label = format!("floor plan {index} of {}", scenario.name);
    let scene = scene::place(
        config,
        world,
        Some(plan.entrance),
        robots,
        (seed, draw),
        label,
    )?;
    // The plan is the map; the draw only seeds what is placed on it.
    Ok(Scene {
        map_index: index,
        ..scene
    })
}
