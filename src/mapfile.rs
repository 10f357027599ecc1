//! Hand-made maps in TOML, for structured worlds (a room with a door, a
//! dead-end corridor, …). The format:
//!
//! ```toml
//! name = "room with a door"          # optional, shown in reports
//! targets = [[3.0, 4.0], [-5.0, 2.0]] # target centres, m
//!
//! [start]
//! position = [-6.0, -6.0]             # m
//! heading_deg = 45.0                  # counter-clockwise from +x
//!
//! [[obstacles]]                       # a rectangle at any angle
//! center = [0.0, 0.0]                 # m
//! size = [8.0, 0.4]                   # width along the angle, height; m
//! angle_deg = 0.0                     # optional, default 0
//!
//! [[obstacles]]                       # or a convex polygon, either winding
//! vertices = [[1.0, 1.0], [3.0, 1.0], [2.0, 3.0]]
//! ```
//!
//! The walls are added as for random maps. A file is refused when an
//! obstacle leaves the world, the start disc or a target touches an
//! obstacle, or some free cell cannot be seen from any reachable pose.

use std::path::Path;

use serde::Deserialize;

use crate::config::{parse_toml, read_text, ConfigError, ExperimentConfig, Invalid};
use crate::geometry::{ConvexPolygon, Vec2};
use crate::robot::RobotState;
use crate::world::{Scene, World};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    #[serde(default)]
    name: Option<String>,
    start: StartSpec,
    targets: Vec<[f64; 2]>,
    #[serde(default)]
    obstacles: Vec<ObstacleSpec>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StartSpec {
    position: [f64; 2],
    #[serde(default)]
    heading_deg: f64,
}

/// A rectangle (`center`, `size`, optional `angle_deg`) or a polygon (`vertices`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleSpec {
    center: Option<[f64; 2]>,
    size: Option<[f64; 2]>,
    angle_deg: Option<f64>,
    vertices: Option<Vec<[f64; 2]>>,
}

/// Shortest side of a rectangular obstacle, m: a hundredth of the 0.1 m
/// obstacle grid's cell. Thinner ones, or ones centred far outside the
/// world, round to a degenerate rectangle (a side of 1e-300 m, or of 0.4 m
/// at 6e38 m, once reached a panic in the rectangle's construction).
const MIN_SIDE_M: f64 = 1e-3;

fn v([x, y]: [f64; 2]) -> Vec2 {
    Vec2::new(x, y)
}

/// Loads and checks a map file.
pub fn load(path: &Path, config: &ExperimentConfig) -> Result<Scene, ConfigError> {
    parse(&read_text(path)?, path, config)
}

/// Parses and checks map-file text; `path` names its source in errors.
pub fn parse(text: &str, path: &Path, config: &ExperimentConfig) -> Result<Scene, ConfigError> {
    let file: MapFile = parse_toml(text, path)?;
    build(file, config).map_err(|e| e.in_file(path))
}

/// Refuses a NaN or infinite number under `key`: TOML writes them
/// (`nan`, `inf`), and no geometry is made of them.
fn finite(key: &str, values: impl IntoIterator<Item = f64>) -> Result<(), Invalid> {
    match values.into_iter().find(|v| !v.is_finite()) {
        Some(v) => Err(Invalid::new(
            key,
            format!("must be a finite number, got {v}"),
        )),
        None => Ok(()),
    }
}

/// Obstacle `i` of a map file as a polygon inside the world.
fn obstacle(
    i: usize,
    o: &ObstacleSpec,
    config: &ExperimentConfig,
) -> Result<ConvexPolygon, Invalid> {
    let key = format!("obstacles[{i}]");
    finite(&format!("{key}.center"), o.center.into_iter().flatten())?;
    finite(&format!("{key}.size"), o.size.into_iter().flatten())?;
    finite(&format!("{key}.angle_deg"), o.angle_deg)?;
    finite(
        &format!("{key}.vertices"),
        o.vertices.iter().flatten().flatten().copied(),
    )?;
    let shape = match (o.center, o.size, &o.vertices) {
        (Some(center), Some(size), None) => {
            if !(size[0] >= MIN_SIDE_M && size[1] >= MIN_SIDE_M) {
                return Err(Invalid::new(
                    format!("{key}.size"),
                    format!("both sides must be at least {MIN_SIDE_M} m"),
                ));
            }
            // A longer side cannot lie inside the world, and one many
            // orders longer than the other rounds the corners onto a
            // line (a side of 1e89 m by 0.5 m panicked in the
            // rectangle's construction: the mapfile fuzz target).
            let diagonal_m = config.world.size_m * std::f64::consts::SQRT_2;
            if size.iter().any(|&side| side > diagonal_m) {
                return Err(Invalid::new(
                    format!("{key}.size"),
                    format!(
                        "{size:?}: a side longer than the world's diagonal ({diagonal_m:.1} m) cannot lie inside it"
                    ),
                ));
            }
            if center.iter().any(|c| c.abs() > config.world.size_m / 2.0) {
                return Err(Invalid::new(
                    format!("{key}.center"),
                    format!("{center:?} lies outside the world"),
                ));
            }
            ConvexPolygon::rectangle(v(center), size[0], size[1], o.angle_deg.unwrap_or(0.0).to_radians())
        }
        (None, None, Some(vertices)) if o.angle_deg.is_none() => {
            ConvexPolygon::new(vertices.iter().copied().map(v).collect())
                .map_err(|e| Invalid::new(format!("{key}.vertices"), e))?
        }
        _ => {
            return Err(Invalid::new(
                key,
                "give either `center` and `size` (and optionally `angle_deg`) for a rectangle, or `vertices` for a polygon",
            ))
        }
    };
    let h = config.world.size_m / 2.0;
    if shape
        .vertices()
        .iter()
        .any(|p| p.x.abs() > h || p.y.abs() > h)
    {
        return Err(Invalid::new(
            key,
            format!("lies partly outside the world [-{h}, {h}]²"),
        ));
    }
    Ok(shape)
}

fn build(file: MapFile, config: &ExperimentConfig) -> Result<Scene, Invalid> {
    finite("start.position", file.start.position)?;
    finite("start.heading_deg", [file.start.heading_deg])?;
    for (i, t) in file.targets.iter().enumerate() {
        finite(&format!("targets[{i}]"), *t)?;
    }
    let shapes = file
        .obstacles
        .iter()
        .enumerate()
        .map(|(i, o)| obstacle(i, o, config))
        .collect::<Result<Vec<_>, _>>()?;
    let world = World::new(&config.world, shapes);
    let start = v(file.start.position);
    let r = config.robot.radius_m;
    if !world.contains(start) || world.distance_to_obstacles(start) <= r {
        return Err(Invalid::new(
            "start.position",
            format!("the robot disc (radius {r} m) at {start:?} touches an obstacle, a wall or the world's edge"),
        ));
    }
    if file.targets.is_empty() {
        return Err(Invalid::new("targets", "list at least one target"));
    }
    for (i, t) in file.targets.iter().enumerate() {
        let p = v(*t);
        if !world.contains(p) || world.shapes().iter().any(|s| s.contains(p)) {
            return Err(Invalid::new(
                format!("targets[{i}]"),
                format!("{p:?} lies inside an obstacle or outside the world"),
            ));
        }
    }
    if let Some(cell) = world.first_unobservable_cell(start, &config.robot, &config.sensor) {
        let c = world.lattice().center(cell);
        return Err(Invalid::new(
            "obstacles",
            format!("the free cell centred at ({:.1}, {:.1}) cannot be seen from anywhere the robot can reach; the coverage goal may be unreachable", c.x, c.y),
        ));
    }
    let obstacle_count = world.obstacles().len();
    Ok(Scene {
        world,
        starts: vec![RobotState::at_rest(
            start,
            file.start.heading_deg.to_radians(),
        )],
        targets: file.targets.iter().copied().map(v).collect(),
        obstacle_count,
        map_index: 0,
        label: file.name.unwrap_or_else(|| "map file".into()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(text: &str) -> Result<Scene, String> {
        let file: MapFile = parse_toml(text, Path::new("test.toml")).map_err(|e| e.to_string())?;
        build(file, &ExperimentConfig::default()).map_err(|e| format!("{}: {}", e.key, e.reason))
    }

    const BASE: &str = "targets = [[-3.0, 4.0]]\n[start]\nposition = [-6.0, -6.0]\n";

    #[test]
    fn rectangle_and_polygon_parse() {
        let s = scene(&format!(
            "{BASE}[[obstacles]]\ncenter=[0.0,0.0]\nsize=[6.0,1.0]\nangle_deg=30.0\n[[obstacles]]\nvertices=[[5.0,-5.0],[7.0,-5.0],[6.0,-3.0]]\n"
        ))
        .unwrap();
        assert_eq!(s.world.obstacles().len(), 2);
    }

    #[test]
    fn bad_maps_are_refused_with_the_key() {
        let outside = scene(&format!(
            "{BASE}[[obstacles]]\ncenter=[9.0,0.0]\nsize=[4.0,1.0]\n"
        ))
        .unwrap_err();
        assert!(outside.starts_with("obstacles[0]"), "{outside}");
        let start_inside = scene(&format!(
            "{BASE}[[obstacles]]\ncenter=[-6.0,-6.0]\nsize=[4.0,1.0]\n"
        ))
        .unwrap_err();
        assert!(start_inside.starts_with("start.position"), "{start_inside}");
        let target_inside = scene(&format!(
            "{BASE}[[obstacles]]\ncenter=[-3.0,4.0]\nsize=[4.0,1.0]\n"
        ))
        .unwrap_err();
        assert!(target_inside.starts_with("targets[0]"), "{target_inside}");
        // A closed box around a corner of free space: its inside is unobservable.
        let sealed = scene(&format!(
            "{BASE}[[obstacles]]\ncenter=[6.0,3.0]\nsize=[6.0,0.4]\n[[obstacles]]\ncenter=[6.0,9.0]\nsize=[6.0,0.4]\n[[obstacles]]\ncenter=[3.0,6.0]\nsize=[0.4,6.4]\n[[obstacles]]\ncenter=[9.0,6.0]\nsize=[0.4,6.4]\n"
        ))
        .unwrap_err();
        assert!(
            sealed.starts_with("obstacles:") || sealed.starts_with("obstacles"),
            "{sealed}"
        );
        assert!(sealed.contains("cannot be seen"), "{sealed}");
        // TOML's nan and inf make no geometry (a NaN centre once reached
        // a panic in the rectangle's construction).
        for (bad, key) in [
            (
                "[[obstacles]]\ncenter=[nan,0.0]\nsize=[4.0,1.0]\n",
                "obstacles[0].center",
            ),
            (
                "[[obstacles]]\ncenter=[0.0,0.0]\nsize=[inf,1.0]\n",
                "obstacles[0].size",
            ),
            (
                "[[obstacles]]\ncenter=[0.0,0.0]\nsize=[4.0,1.0]\nangle_deg=inf\n",
                "obstacles[0].angle_deg",
            ),
            (
                "[[obstacles]]\nvertices=[[1.0,1.0],[3.0,nan],[2.0,3.0]]\n",
                "obstacles[0].vertices",
            ),
        ] {
            let e = scene(&format!("{BASE}{bad}")).unwrap_err();
            assert!(e.starts_with(key) && e.contains("finite"), "{e}");
        }
        let e = scene("targets = [[nan, 4.0]]\n[start]\nposition = [-6.0, -6.0]\n").unwrap_err();
        assert!(e.starts_with("targets[0]"), "{e}");
        let e =
            scene("targets = [[3.0, 4.0]]\n[start]\nposition = [-6.0, -6.0]\nheading_deg = -inf\n")
                .unwrap_err();
        assert!(e.starts_with("start.heading_deg"), "{e}");
        // Found by the mapfile fuzz target: corners that round together.
        for (bad, key) in [
            (
                "[[obstacles]]\ncenter=[588888888888888888888888888888888888888.4,0.0]\nsize=[0.4,8.0]\n",
                "obstacles[0].center",
            ),
            ("[[obstacles]]\ncenter=[0.0,0.0]\nsize=[1e-300,1.0]\n", "obstacles[0].size"),
            (
                "[[obstacles]]\ncenter=[-4.0,-5.0]\nsize=[9999999999999999999999999999999999999999999999999999999999999999999999999999999999999999995.0,0.5]\nangle_deg=30.0\n",
                "obstacles[0].size",
            ),
        ] {
            let e = scene(&format!("{BASE}{bad}")).unwrap_err();
            assert!(e.starts_with(key), "{e}");
        }
        let typo = scene(&format!(
            "{BASE}[[obstacles]]\ncentre=[0.0,0.0]\nsize=[4.0,1.0]\n"
        ))
        .unwrap_err();
        assert!(
            typo.contains("test.toml") && typo.contains("centre"),
            "{typo}"
        );
    }
}
