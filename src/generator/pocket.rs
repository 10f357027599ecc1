//! Random maps with a pocket: the robot starts in a walled corner of the
//! paper's world with one exit, beside the paper's random boxes outside it
//! (`[world.pocket]`, [`PocketConfig`]). A seeded family of the hand-made
//! `scenarios/maps/pocket.toml`: the pocket's windows let the sensor see
//! out and not the robot pass, so a planner that looks for information in
//! sight is drawn to them; the way out is the exit, which may lie behind
//! the robot.
//!
//! Map `i` with `n` boxes is a pure function of (scenario seed, n, i), as
//! a paper map is, on a stream of its own.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{complete, draw_obstacle, map_seed, GenerationError};
use crate::config::pocket::PocketConfig;
use crate::config::ExperimentConfig;
use crate::geometry::{Aabb, ConvexPolygon, Vec2};
use crate::util::mix_seed;
use crate::world::{Scene, World};

/// Mixed into the map's seed so that pocket maps are not the paper's.
const POCKET_STREAM: u64 = 0x706f_636b; // "pock"

/// A gap along a wall: from `at` to `at + width`, in the wall's own coordinate, m.
#[derive(Debug, Clone, Copy)]
struct Gap {
    at: f64,
    width: f64,
}

/// The pocket in the frame of its corner: u along x and v along y from the
/// world walls' inner faces, into the world.
#[derive(Debug, Clone)]
struct Layout {
    width: f64,
    height: f64,
    /// Whether the exit is in the side wall (at its end on the world's
    /// wall, v ∈ [0, exit]) rather than the top one (u ∈ [0, exit]).
    exit_in_side: bool,
    /// Gaps of the top wall (v ∈ [h, h + t], u from 0) and of the side
    /// wall (u ∈ [w, w + t], v from 0), the exit among them.
    top: Vec<Gap>,
    side: Vec<Gap>,
}

/// Draws map `index` with `obstacles` boxes beside the pocket.
pub fn generate(
    config: &ExperimentConfig,
    pocket: &PocketConfig,
    scenario_seed: u64,
    obstacles: usize,
    index: usize,
) -> Result<Scene, GenerationError> {
    let seed = mix_seed(&[map_seed(scenario_seed, obstacles, index), POCKET_STREAM]);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let w = &config.world;
    let inner = w.inner_half_m();
    let t = pocket.wall_thickness_m;
    let clearance = config.robot.radius_m + w.spawn_margin_m;
    for _ in 0..w.max_map_draws {
        let signs = Vec2::new(
            if rng.random_bool(0.5) { 1.0 } else { -1.0 },
            if rng.random_bool(0.5) { 1.0 } else { -1.0 },
        );
        let to_world = |u: f64, v: f64| Vec2::new(signs.x * (u - inner), signs.y * (v - inner));
        let rect = |u0: f64, v0: f64, u1: f64, v1: f64| {
            let (a, b) = (to_world(u0, v0), to_world(u1, v1));
            ConvexPolygon::from_aabb(Aabb {
                min: a.inf(&b),
                max: a.sup(&b),
            })
        };
        let layout = draw_layout(pocket, &mut rng);
        let (width, height) = (layout.width, layout.height);
        let mut shapes = Vec::new();
        for (u0, u1) in pieces(width + t, &layout.top) {
            shapes.push(rect(u0, height, u1, height + t));
        }
        for (v0, v1) in pieces(height, &layout.side) {
            shapes.push(rect(width, v0, width + t, v1));
        }
        let footprint = rect(0.0, 0.0, width + t, height + t)
            .aabb()
            .grown(2.0 * config.robot.radius_m);
        let boxes: Vec<ConvexPolygon> = (0..obstacles)
            .map(|_| draw_obstacle(config, &mut rng))
            .collect();
        if boxes.iter().any(|b| b.aabb().intersects(&footprint)) {
            continue;
        }
        shapes.extend(boxes);
        let world = World::new(w, shapes);
        // In the half of the pocket away from the exit.
        let m = pocket.start_margin_m.max(clearance);
        let (us, vs) = if layout.exit_in_side {
            ((m, width / 2.0), (height / 2.0, height - m))
        } else {
            ((width / 2.0, width - m), (m, height / 2.0))
        };
        if us.0 >= us.1 || vs.0 >= vs.1 {
            continue;
        }
        let start = to_world(rng.random_range(us.0..us.1), rng.random_range(vs.0..vs.1));
        // Observable everywhere from where the robot can go: the exit is passable.
        let label = || format!("pocket map {index} with {obstacles} obstacles");
        if let Some(scene) = complete(config, world, start, &mut rng, (obstacles, index), label) {
            return Ok(scene);
        }
    }
    Err(GenerationError {
        obstacles,
        index,
        draws: w.max_map_draws,
    })
}

/// The pocket's sides, its exit and its windows.
fn draw_layout(pocket: &PocketConfig, rng: &mut ChaCha8Rng) -> Layout {
    let (lo, hi) = (pocket.side_min_m, pocket.side_max_m);
    let width = rng.random_range(lo..=hi);
    let height = rng.random_range(lo..=hi);
    let t = pocket.wall_thickness_m;
    let exit_in_side = rng.random_bool(0.5);
    let exit = Gap {
        at: 0.0,
        width: rng.random_range(pocket.exit_width_min_m..=pocket.exit_width_max_m),
    };
    let mut layout = Layout {
        width,
        height,
        exit_in_side,
        top: Vec::new(),
        side: Vec::new(),
    };
    if exit_in_side {
        layout.side.push(exit);
    } else {
        layout.top.push(exit);
    }
    let spacing = pocket.gap_spacing_m;
    let windows = rng.random_range(0..=pocket.windows_max);
    for _ in 0..windows {
        let in_side = rng.random_bool(0.5);
        let window_width = rng.random_range(pocket.window_width_min_m..=pocket.window_width_max_m);
        let (length, gaps) = if in_side {
            (height, &mut layout.side)
        } else {
            (width + t, &mut layout.top)
        };
        let (first, last) = (spacing, length - spacing - window_width);
        if first >= last {
            continue;
        }
        let at = rng.random_range(first..last);
        let apart = gaps
            .iter()
            .all(|g| at >= g.at + g.width + spacing || at + window_width + spacing <= g.at);
        if apart {
            gaps.push(Gap {
                at,
                width: window_width,
            });
        }
    }
    layout
}

/// The wall pieces of a wall of `length` between its `gaps`, (from, to).
fn pieces(length: f64, gaps: &[Gap]) -> Vec<(f64, f64)> {
    let mut gaps = gaps.to_vec();
    gaps.sort_by(|a, b| a.at.total_cmp(&b.at));
    let mut out = Vec::new();
    let mut from = 0.0;
    for g in gaps {
        if g.at > from {
            out.push((from, g.at));
        }
        from = g.at + g.width;
    }
    if length > from {
        out.push((from, length));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Scenario;

    fn pockets() -> Scenario {
        Scenario::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/scenarios/pockets.toml"
        )))
        .unwrap()
    }

    /// Every map starts the robot inside its pocket, and its walls leave
    /// exactly one gap the robot passes: the exit, in the wall's end on the
    /// world's wall; the windows are narrower than the robot.
    #[test]
    fn a_pocket_has_one_exit_and_windows_the_robot_does_not_pass() {
        let scenario = pockets();
        let config = &scenario.experiment;
        let pocket = config.world.pocket.clone().unwrap();
        let diameter = 2.0 * config.robot.radius_m;
        for i in 0..40 {
            let mut rng = ChaCha8Rng::seed_from_u64(i);
            let layout = draw_layout(&pocket, &mut rng);
            let gaps: Vec<Gap> = layout.top.iter().chain(&layout.side).copied().collect();
            let passable: Vec<&Gap> = gaps.iter().filter(|g| g.width > diameter).collect();
            assert_eq!(passable.len(), 1, "map {i}: {layout:?}");
            assert_eq!(passable[0].at, 0.0, "the exit is at the world's wall");
            assert!(passable[0].width >= pocket.exit_width_min_m);
            // Pieces and gaps tile each wall.
            for (length, gaps) in [
                (layout.width + pocket.wall_thickness_m, &layout.top),
                (layout.height, &layout.side),
            ] {
                let walls: f64 = pieces(length, gaps).iter().map(|(a, b)| b - a).sum();
                let open: f64 = gaps.iter().map(|g| g.width).sum();
                assert!((walls + open - length).abs() < 1e-9, "map {i}");
            }
        }
        for n in [0, 2] {
            for i in 0..5 {
                let scene = generate(config, &pocket, scenario.seed, n, i).unwrap();
                let start = scene.start().position;
                // Inside the box of the pocket's walls (the first shapes)
                // and the world's corner they close off.
                let obstacles = scene.world.obstacles();
                let walls = &obstacles[..obstacles.len() - n];
                let inner = config.world.inner_half_m();
                let corner = Vec2::new(inner * start.x.signum(), inner * start.y.signum());
                let (lo, hi) = walls.iter().fold((corner, corner), |(lo, hi), w| {
                    (lo.inf(&w.aabb().min), hi.sup(&w.aabb().max))
                });
                assert!(
                    (lo.x..hi.x).contains(&start.x) && (lo.y..hi.y).contains(&start.y),
                    "n = {n}, map {i}: start {start} outside {lo}–{hi}"
                );
                assert!(hi.x - lo.x <= pocket.side_max_m + pocket.wall_thickness_m + 1e-9);
                assert_eq!(scene.obstacle_count, n);
                let again = generate(config, &pocket, scenario.seed, n, i).unwrap();
                assert_eq!(scene.content_hash(), again.content_hash());
            }
        }
    }

    /// A window the robot fits through is refused by name.
    #[test]
    fn a_window_as_wide_as_the_robot_is_refused() {
        let mut config = pockets().experiment;
        config.world.pocket.as_mut().unwrap().window_width_max_m = 2.0 * config.robot.radius_m;
        let err = config.validate().unwrap_err().to_string();
        assert!(err.contains("world.pocket.window_width_max_m"), "{err}");
    }
}
