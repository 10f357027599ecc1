//! The range sensor: which belief cells are visible from a position, and
//! which targets are detected.

use smallvec::SmallVec;

use crate::cells::CellSet;
use crate::config::{SensorConfig, SensorWindow};
use crate::geometry::{Aabb, Vec2};
use crate::world::World;

/// Blockers of one measurement held without a heap allocation: more than
/// the paper's boxes and walls, about a room's worth of a building's.
const INLINE_BLOCKERS: usize = 32;

/// Belief cells visible from `p`: free, centre strictly closer than the
/// range, and the segment from `p` to the centre crosses no obstacle or
/// wall. The sensor sees all around (360°), so heading does not matter.
pub fn visible_cells(world: &World, sensor: &SensorConfig, p: Vec2) -> CellSet {
    let r = sensor.range_m;
    let lattice = world.lattice();
    let free = world.free_cells();
    // Only shapes that reach into the sensor's disc can block a ray.
    let reach = Aabb {
        min: p - Vec2::new(r, r),
        max: p + Vec2::new(r, r),
    };
    let shapes = world.shapes();
    let blockers: SmallVec<[usize; INLINE_BLOCKERS]> = world
        .shapes_near(&reach)
        .filter(|&k| {
            let s = &shapes[k];
            s.aabb().intersects(&reach) && s.aabb().distance(p) < r
        })
        .collect();
    let (cols, rows) = match sensor.window {
        SensorWindow::Disc => lattice.index_window(p, r),
        SensorWindow::Original2021 => lattice.original_window(p, r),
    };
    let mut visible = CellSet::EMPTY;
    for j in rows {
        for i in cols.clone() {
            let cell = j * lattice.width + i;
            if !free.contains(cell) {
                continue;
            }
            let c = lattice.center(cell);
            if (c - p).norm_squared() >= r * r {
                continue;
            }
            let blocked = blockers.iter().any(|&k| shapes[k].intersects_segment(p, c));
            if !blocked {
                visible.insert(cell);
            }
        }
    }
    visible
}

/// Targets within range of `p` (the original does not test occlusion for
/// detection; only visible cells are updated with it).
pub fn detected_targets<'t>(sensor: &SensorConfig, p: Vec2, targets: &'t [Vec2]) -> Vec<&'t Vec2> {
    targets
        .iter()
        .filter(|t| (*t - p).norm() < sensor.range_m)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::WorldConfig;
    use crate::geometry::ConvexPolygon;
    use rand::{Rng, SeedableRng};

    /// Independent reference: every cell of the lattice, distance by
    /// hypot, and occlusion by edge-against-edge crossing tests.
    fn brute_force(world: &World, sensor: &SensorConfig, p: Vec2) -> CellSet {
        let cross = |a: Vec2, b: Vec2, c: Vec2, d: Vec2| {
            let o = |p: Vec2, q: Vec2, r: Vec2| (q - p).perp(&(r - p));
            o(c, d, a) * o(c, d, b) <= 0.0 && o(a, b, c) * o(a, b, d) <= 0.0
        };
        let mut out = CellSet::EMPTY;
        for cell in 0..world.lattice().cells() {
            let c = world.lattice().center(cell);
            if !world.free_cells().contains(cell) || (c - p).x.hypot((c - p).y) >= sensor.range_m {
                continue;
            }
            let blocked = world.shapes().iter().any(|s| {
                let v = s.vertices();
                s.contains(p)
                    || s.contains(c)
                    || (0..v.len()).any(|i| cross(p, c, v[i], v[(i + 1) % v.len()]))
            });
            if !blocked {
                out.insert(cell);
            }
        }
        out
    }

    #[test]
    fn visibility_matches_brute_force_on_random_poses() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let sensor = SensorConfig::default();
        for _ in 0..30 {
            let obstacles = (0..3)
                .map(|_| {
                    ConvexPolygon::rectangle(
                        Vec2::new(rng.random_range(-7.0..7.0), rng.random_range(-7.0..7.0)),
                        rng.random_range(1.0..8.0),
                        rng.random_range(1.0..4.0),
                        rng.random_range(-1.6..1.6),
                    )
                })
                .collect();
            let world = World::new(&WorldConfig::default(), obstacles);
            for _ in 0..40 {
                let p = Vec2::new(rng.random_range(-9.7..9.7), rng.random_range(-9.7..9.7));
                assert_eq!(
                    visible_cells(&world, &sensor, p),
                    brute_force(&world, &sensor, p),
                    "at {p:?}"
                );
            }
        }
    }

    #[test]
    fn open_field_sees_the_disc() {
        let world = World::new(&WorldConfig::default(), vec![]);
        let v = visible_cells(&world, &SensorConfig::default(), Vec2::new(0.0, 0.0));
        // Centres (±0.5 + k) strictly within 3.5 m of the origin.
        let expected = (0..400)
            .filter(|&c| world.lattice().center(c).norm() < 3.5)
            .count();
        assert_eq!(v.len(), expected);
        assert_eq!(expected, 32);
    }

    /// Cell centres (x, y) of a set, for hand-checked comparisons.
    fn centres(world: &World, cells: &CellSet) -> Vec<(f64, f64)> {
        cells
            .iter()
            .map(|c| {
                let q = world.lattice().center(c);
                (q.x, q.y)
            })
            .collect()
    }

    #[test]
    fn the_original_window_misses_the_plus_x_column_and_plus_y_row() {
        let world = World::new(&WorldConfig::default(), vec![]);
        let disc = SensorConfig::default();
        let original = SensorConfig {
            window: SensorWindow::Original2021,
            ..SensorConfig::default()
        };
        let missed = |p: Vec2| {
            let full = visible_cells(&world, &disc, p);
            let window = visible_cells(&world, &original, p);
            assert!(window.iter().all(|c| full.contains(c)));
            let mut diff = CellSet::EMPTY;
            for c in full.iter().filter(|&c| !window.contains(c)) {
                diff.insert(c);
            }
            centres(&world, &diff)
        };
        // From (0.2, 0.3) the window ends before column x = 3.5 and row
        // y = 3.5; in range there: (3.5, −0.5), (3.5, 0.5) and (−0.5, 3.5),
        // (0.5, 3.5), (1.5, 3.5).
        let mut m = missed(Vec2::new(0.2, 0.3));
        m.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(
            m,
            vec![(-0.5, 3.5), (0.5, 3.5), (1.5, 3.5), (3.5, -0.5), (3.5, 0.5)]
        );
        // Next to the +x wall the excluded column is the world's last one.
        let mut m = missed(Vec2::new(6.2, 0.3));
        m.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(
            m,
            vec![(5.5, 3.5), (6.5, 3.5), (7.5, 3.5), (9.5, -0.5), (9.5, 0.5)]
        );
        // In the upper-right part of its cell the robot misses nothing in
        // range: the excluded column and row lie 3.8 m away.
        assert!(missed(Vec2::new(-4.3, -4.3)).is_empty());
    }

    #[test]
    fn wall_blocks_sight() {
        let world = World::new(
            &WorldConfig::default(),
            vec![ConvexPolygon::rectangle(Vec2::new(1.0, 0.0), 0.2, 8.0, 0.0)],
        );
        let v = visible_cells(&world, &SensorConfig::default(), Vec2::new(0.0, 0.0));
        let behind = world.lattice().cell_of(Vec2::new(2.5, 0.5)).unwrap();
        let front = world.lattice().cell_of(Vec2::new(-1.5, 0.5)).unwrap();
        assert!(!v.contains(behind) && v.contains(front));
    }
}
