//! Where a sweep's maps come from: the paper's random boxes, a scenario's
//! floor-plan family, or one map file with seeded draws of the starts and
//! targets. Every episode of a sweep, and every re-simulation of one (the
//! report's figures, `verify`), makes its scene here.

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::{Deserialize, Serialize};

use crate::config::Scenario;
use crate::generator;
use crate::maps;
use crate::util::Fnv1a;
use crate::world::Scene;

/// The maps of a sweep. Map `i` is a pure function of the scenario, the
/// source and `i` (and the obstacle count for random maps).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum MapSource {
    /// The paper's random maps: map `i` of each obstacle count.
    #[default]
    Random,
    /// The scenario's `[floorplan]` family: plan `i`, robot 0 at its entrance.
    FloorPlans,
    /// One map file (a ROS `map_server` YAML or a TOML map): draw `i` of
    /// the starts and targets on it.
    File {
        /// As given on the command line.
        path: PathBuf,
        /// FNV-1a of the file's bytes and of its image's, so that an edited
        /// map is not mixed into old rows.
        fingerprint: String,
    },
}

impl MapSource {
    pub fn is_random(&self) -> bool {
        *self == MapSource::Random
    }

    /// The source of map file `path`, fingerprinted.
    pub fn file(path: &Path) -> anyhow::Result<MapSource> {
        Ok(MapSource::File {
            path: path.to_path_buf(),
            fingerprint: fingerprint(path)?,
        })
    }

    /// A name for the family in tables and figures: "random maps", "floor
    /// plans of `floorplans`", or the map file's stem.
    pub fn family(&self, scenario: &Scenario) -> String {
        match self {
            MapSource::Random => "random maps".into(),
            MapSource::FloorPlans => format!("floor plans of `{}`", scenario.name),
            MapSource::File { path, .. } => path.file_stem().map_or_else(
                || path.display().to_string(),
                |s| s.to_string_lossy().into(),
            ),
        }
    }

    /// The scene of map `map` (of `obstacles` random boxes, for random maps)
    /// with a team of `robots`.
    pub fn scene(
        &self,
        scenario: &Scenario,
        obstacles: usize,
        map: usize,
        robots: usize,
    ) -> anyhow::Result<Scene> {
        let config = &scenario.experiment;
        match self {
            MapSource::Random => {
                let single = generator::generate(config, scenario.seed, obstacles, map)?;
                Ok(generator::place_team(config, single, robots)?)
            }
            MapSource::FloorPlans => maps::floorplan_scene(scenario, map, robots, 0),
            MapSource::File { path, .. } => {
                maps::load_scene(path, config, scenario.seed, robots, map)
            }
        }
    }

    /// Checks that the map file is still the one the sweep was made on.
    pub fn check_unchanged(&self) -> anyhow::Result<()> {
        if let MapSource::File { path, .. } = self {
            let now = MapSource::file(path)?;
            if now != *self {
                anyhow::bail!(
                    "{}; restore it to rerun the sweep's episodes",
                    self.difference(&now)
                );
            }
        }
        Ok(())
    }

    /// How `self` (a sweep's) and `other` differ, in words.
    pub fn difference(&self, other: &MapSource) -> String {
        match (self, other) {
            (
                MapSource::File {
                    path,
                    fingerprint: was,
                },
                MapSource::File {
                    path: now_path,
                    fingerprint: now,
                },
            ) if path == now_path => format!(
                "the map file {} changed since the sweep was made on it (fingerprint {now}, the sweep's {was})",
                path.display()
            ),
            _ => format!("maps {self:?} vs {other:?}"),
        }
    }
}

/// FNV-1a of a map file's bytes, and of its image's for a ROS map.
fn fingerprint(path: &Path) -> anyhow::Result<String> {
    let mut h = Fnv1a::default();
    h.write(&fs::read(path).with_context(|| format!("cannot read map file {}", path.display()))?);
    if maps::is_occupancy_map(path) {
        let image = maps::ros::read(path)?.image;
        h.write(&fs::read(&image).with_context(|| {
            format!(
                "cannot read {} (the image of {})",
                image.display(),
                path.display()
            )
        })?);
    }
    Ok(h.hex())
}
