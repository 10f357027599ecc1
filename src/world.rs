//! The world as the robot's planners know it: obstacles and walls as exact
//! geometry, the 0.1 m occupancy grid with its Euclidean distance field,
//! and the free cells of the belief lattice. Targets are not here: they
//! belong to the [`Scene`], which planners never see.

use std::sync::Arc;

use crate::cells::{CellSet, Lattice, MAX_CELLS};
use crate::config::{RobotConfig, SensorConfig, WorldConfig};
use crate::geometry::{segment_aabb, Aabb, ConvexPolygon, Vec2};
use crate::robot::RobotState;
use crate::util::Fnv1a;

/// Shapes closer than this count as touching, m: a numerical tolerance for
/// edges that lie on grid lines, so that 0.5 and −10 + 105 · 0.1 agree.
const TOUCH_TOLERANCE_M: f64 = 1e-9;

/// The 0.1 m occupancy grid and its Euclidean distance field.
#[derive(Debug, Clone)]
pub struct ObstacleGrid {
    /// Where the cells are; row-major, y rows and x columns.
    pub lattice: Lattice,
    /// Some part of the cell lies in an obstacle or wall.
    occupied: Vec<bool>,
    /// Distance from the cell centre to the nearest occupied cell centre, m.
    edf: Vec<f32>,
}

impl ObstacleGrid {
    /// Rasterises conservatively, as the original environment does: a cell
    /// is occupied when a shape covers any part of it, not only its centre.
    /// A shape that merely touches a cell along an edge leaves it free, so
    /// walls and obstacles whose edges lie on grid lines do not grow.
    fn build(lattice: Lattice, shapes: &[ConvexPolygon]) -> Self {
        let side = lattice.side;
        let mut occupied = vec![false; lattice.cells()];
        let index = |v: f64, origin: f64| {
            (((v - origin) / lattice.cell_m).floor().max(0.0) as usize).min(side)
        };
        for shape in shapes {
            let bb = shape.aabb();
            let cols = index(bb.min.x, lattice.origin.x)..index(bb.max.x, lattice.origin.x) + 1;
            let rows = index(bb.min.y, lattice.origin.y)..index(bb.max.y, lattice.origin.y) + 1;
            for j in rows.start..rows.end.min(side) {
                for i in cols.start..cols.end.min(side) {
                    let k = j * side + i;
                    if !occupied[k] && shape.overlaps_aabb(&lattice.cell_box(k), TOUCH_TOLERANCE_M)
                    {
                        occupied[k] = true;
                    }
                }
            }
        }
        let edf = distance_transform(&occupied, side)
            .into_iter()
            .map(|d2| (d2.sqrt() * lattice.cell_m) as f32)
            .collect();
        Self {
            lattice,
            occupied,
            edf,
        }
    }

    /// The cell the original's image indexing picks for a point on grid
    /// lines, such as a belief cell centre: x rounded down and y rounded up
    /// (its image rows run from the top), i.e. the cell to the right of and
    /// below `p`.
    fn cell_below_right_of(&self, p: Vec2) -> Option<usize> {
        let half = self.lattice.cell_m / 2.0;
        self.cell_of(p + Vec2::new(half, -half))
    }

    /// Index of the cell containing `p`, `None` outside the grid.
    pub fn cell_of(&self, p: Vec2) -> Option<usize> {
        self.lattice.cell_of(p)
    }

    /// Occupancy at `p`; outside the grid counts as occupied.
    pub fn is_occupied(&self, p: Vec2) -> bool {
        self.cell_of(p).is_none_or(|k| self.occupied[k])
    }

    /// The distance field at `p` (nearest cell), 0 outside the grid, m.
    pub fn edf(&self, p: Vec2) -> f64 {
        self.cell_of(p).map_or(0.0, |k| self.edf[k] as f64)
    }

    pub fn edf_values(&self) -> &[f32] {
        &self.edf
    }

    pub fn occupancy(&self) -> &[bool] {
        &self.occupied
    }
}

/// Exact squared Euclidean distance transform in cell units (Felzenszwalb
/// and Huttenlocher's separable lower-envelope algorithm): for every cell,
/// the squared distance to the nearest `true` cell.
pub fn distance_transform(seeds: &[bool], side: usize) -> Vec<f64> {
    const FAR: f64 = 1e20;
    let mut d: Vec<f64> = seeds.iter().map(|&s| if s { 0.0 } else { FAR }).collect();
    let mut line = vec![0.0; side];
    let mut out = vec![0.0; side];
    let mut v = vec![0usize; side];
    let mut z = vec![0.0; side + 1];
    let mut pass = |d: &mut Vec<f64>, index: &dyn Fn(usize, usize) -> usize| {
        for a in 0..side {
            for b in 0..side {
                line[b] = d[index(a, b)];
            }
            lower_envelope(&line, &mut out, &mut v, &mut z);
            for b in 0..side {
                d[index(a, b)] = out[b];
            }
        }
    };
    pass(&mut d, &|row, col| row * side + col);
    pass(&mut d, &|col, row| row * side + col);
    d
}

fn lower_envelope(f: &[f64], out: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let mut k = 0;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    let sq = |q: usize| (q * q) as f64;
    for q in 1..n {
        loop {
            let p = v[k];
            let s = ((f[q] + sq(q)) - (f[p] + sq(p))) / (2.0 * (q as f64 - p as f64));
            if s <= z[k] && k > 0 {
                k -= 1;
            } else {
                k += 1;
                v[k] = q;
                z[k] = s;
                z[k + 1] = f64::INFINITY;
                break;
            }
        }
    }
    k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let dq = q as f64 - p as f64;
        *o = dq * dq + f[p];
    }
}

/// Obstacles, walls and the grids derived from them.
#[derive(Debug, Clone)]
pub struct World {
    config: WorldConfig,
    obstacles: Vec<ConvexPolygon>,
    /// Obstacles followed by the four walls.
    shapes: Vec<ConvexPolygon>,
    grid: ObstacleGrid,
    lattice: Lattice,
    free_cells: CellSet,
    /// Per belief cell, the fraction of its 0.1 m grid cells that are
    /// occupied; shared with every policy observation of this world.
    blocked_fraction: Arc<[f32]>,
}

impl World {
    /// Builds the world from its obstacles; the walls are added here.
    pub fn new(config: &WorldConfig, obstacles: Vec<ConvexPolygon>) -> Self {
        let h = config.size_m / 2.0;
        let t = config.wall_thickness_m;
        let wall = |min: (f64, f64), max: (f64, f64)| {
            ConvexPolygon::from_aabb(Aabb {
                min: Vec2::new(min.0, min.1),
                max: Vec2::new(max.0, max.1),
            })
        };
        // The walls' inner faces lie `t` inside the world's edge; outwards
        // they extend far beyond it, so that no point near the world is
        // closer to a wall's outer face than to its inner one.
        let o = h + config.size_m;
        let walls = [
            wall((-o, -o), (-h + t, o)),
            wall((h - t, -o), (o, o)),
            wall((-o, -o), (o, -h + t)),
            wall((-o, h - t), (o, o)),
        ];
        let shapes: Vec<ConvexPolygon> = obstacles.iter().cloned().chain(walls).collect();
        let origin = Vec2::new(-h, -h);
        let grid = ObstacleGrid::build(
            Lattice {
                side: config.grid_side(),
                cell_m: config.grid_cell_m,
                origin,
            },
            &shapes,
        );
        let lattice = Lattice {
            side: config.belief_side(),
            cell_m: config.belief_cell_m,
            origin,
        };
        assert!(lattice.cells() <= MAX_CELLS, "validated by WorldConfig");
        // One rule with visibility (exact segments to cell centres): a cell
        // is free when the grid cell at its centre is free (the experiment's EDF
        // test) and its centre lies strictly outside every shape, so no free
        // cell has its centre on an edge, where no segment could reach it.
        let mut free_cells = CellSet::EMPTY;
        for c in 0..lattice.cells() {
            let centre = lattice.center(c);
            let grid_free = grid
                .cell_below_right_of(centre)
                .is_some_and(|k| grid.edf[k] as f64 >= config.free_cell_min_edf_m);
            let clear = distance_to_shapes(&shapes, centre) > TOUCH_TOLERANCE_M;
            if grid_free && clear {
                free_cells.insert(c);
            }
        }
        let mut blocked_fraction = vec![0.0f32; lattice.cells()];
        let mut counted = vec![0u32; lattice.cells()];
        for (k, &occupied) in grid.occupancy().iter().enumerate() {
            if let Some(c) = lattice.cell_of(grid.lattice.center(k)) {
                counted[c] += 1;
                if occupied {
                    blocked_fraction[c] += 1.0;
                }
            }
        }
        for (f, &n) in blocked_fraction.iter_mut().zip(&counted) {
            *f /= n.max(1) as f32;
        }
        Self {
            config: config.clone(),
            obstacles,
            shapes,
            grid,
            lattice,
            free_cells,
            blocked_fraction: blocked_fraction.into(),
        }
    }

    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// The obstacles, walls excluded.
    pub fn obstacles(&self) -> &[ConvexPolygon] {
        &self.obstacles
    }

    /// Obstacles and walls: everything the robot can hit or that blocks sight.
    pub fn shapes(&self) -> &[ConvexPolygon] {
        &self.shapes
    }

    pub fn grid(&self) -> &ObstacleGrid {
        &self.grid
    }

    pub fn lattice(&self) -> &Lattice {
        &self.lattice
    }

    /// Belief cells whose centre lies strictly outside every obstacle and
    /// wall and whose centre grid cell is free; only these count for coverage.
    pub fn free_cells(&self) -> &CellSet {
        &self.free_cells
    }

    /// Per belief cell (row-major, as [`Self::lattice`]), the fraction of
    /// its area in an obstacle or wall, counted on the 0.1 m grid: a coarse
    /// global obstacle map.
    pub fn blocked_fraction(&self) -> &Arc<[f32]> {
        &self.blocked_fraction
    }

    pub fn half_size(&self) -> f64 {
        self.config.size_m / 2.0
    }

    /// Whether `p` lies inside the world square.
    pub fn contains(&self, p: Vec2) -> bool {
        let h = self.half_size();
        p.x.abs() <= h && p.y.abs() <= h
    }

    /// The grid distance field at `p`, m (0 outside the world).
    pub fn edf(&self, p: Vec2) -> f64 {
        self.grid.edf(p)
    }

    /// Exact distance from `p` to the nearest obstacle or wall, 0 inside one, m.
    pub fn distance_to_obstacles(&self, p: Vec2) -> f64 {
        distance_to_shapes(&self.shapes, p)
    }

    /// Whether the segment from `a` to `b` crosses no obstacle or wall.
    pub fn line_of_sight(&self, a: Vec2, b: Vec2) -> bool {
        let bb = segment_aabb(a, b);
        !self
            .shapes
            .iter()
            .any(|s| s.aabb().intersects(&bb) && s.intersects_segment(a, b))
    }

    /// Whether `p` is inside the world and at least `min_edf_m` from every
    /// obstacle and wall (grid distance field): where a viewpoint, or a
    /// moving step of an MCTS primitive, may lie. `min_edf_m` is
    /// [`ExperimentConfig::viewpoint_min_edf_m`](crate::config::ExperimentConfig::viewpoint_min_edf_m).
    pub fn clear_at(&self, p: Vec2, min_edf_m: f64) -> bool {
        self.contains(p) && self.edf(p) >= min_edf_m
    }

    /// Whether a robot at `from` may be sent to look from `p`: [`clear_at`](Self::clear_at)
    /// and in line of sight. Greedy's candidate rule, the feasibility mask
    /// of the learned policy's grid head and of the Python environment's
    /// grid actions.
    pub fn admissible_viewpoint(&self, from: Vec2, p: Vec2, min_edf_m: f64) -> bool {
        self.clear_at(p, min_edf_m) && self.line_of_sight(from, p)
    }

    /// The `k` obstacles or walls nearest to `p` as (shape index, distance), nearest first.
    pub fn nearest_shapes(&self, p: Vec2, k: usize) -> Vec<(usize, f64)> {
        let mut all: Vec<(usize, f64)> = self
            .shapes
            .iter()
            .enumerate()
            .map(|(i, s)| (i, s.distance(p)))
            .collect();
        all.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        all.truncate(k);
        all
    }

    /// Grid cells the robot disc can reach from `from` without touching an
    /// obstacle (4-connected flood fill over cells with EDF > radius).
    pub fn reachable_cells(&self, from: Vec2, radius_m: f64) -> Vec<bool> {
        let g = &self.grid;
        let side = g.lattice.side;
        let mut reached = vec![false; side * side];
        let Some(start) = g.cell_of(from) else {
            return reached;
        };
        let passable = |k: usize| g.edf[k] as f64 > radius_m;
        let mut stack = vec![start];
        reached[start] = true;
        while let Some(k) = stack.pop() {
            let (i, j) = (k % side, k / side);
            let neighbours = [
                (i > 0).then(|| k - 1),
                (i + 1 < side).then(|| k + 1),
                (j > 0).then(|| k - side),
                (j + 1 < side).then(|| k + side),
            ];
            for n in neighbours.into_iter().flatten() {
                if !reached[n] && passable(n) {
                    reached[n] = true;
                    stack.push(n);
                }
            }
        }
        reached
    }

    /// The first free belief cell that no reachable pose can see, if any.
    /// A map is usable only when this is `None` (our decision on map rejection, docs/experiment.md).
    pub fn first_unobservable_cell(
        &self,
        start: Vec2,
        robot: &RobotConfig,
        sensor: &SensorConfig,
    ) -> Option<usize> {
        let reached = self.reachable_cells(start, robot.radius_m);
        let g = &self.grid;
        let r = sensor.range_m;
        let free = self.free_cells;
        let unobservable = free.iter().find(|&cell| {
            let c = self.lattice.center(cell);
            // Coarse lattice of viewpoints first (most cells are seen from
            // nearby), then every reachable grid cell.
            let span = |v: f64, origin: f64| {
                let lo = ((v - r - origin) / g.lattice.cell_m).floor().max(0.0) as usize;
                let hi = (((v + r - origin) / g.lattice.cell_m).ceil().max(0.0) as usize)
                    .min(g.lattice.side);
                lo..hi
            };
            let seen_from = |stride: usize| {
                span(c.y, g.lattice.origin.y).step_by(stride).any(|j| {
                    span(c.x, g.lattice.origin.x).step_by(stride).any(|i| {
                        let k = j * g.lattice.side + i;
                        reached[k] && {
                            let p = g.lattice.center(k);
                            (p - c).norm() < r && self.line_of_sight(p, c)
                        }
                    })
                })
            };
            !(seen_from(5) || seen_from(1))
        });
        unobservable
    }
}

/// Exact distance from `p` to the nearest of `shapes`, 0 inside one, m.
fn distance_to_shapes(shapes: &[ConvexPolygon], p: Vec2) -> f64 {
    let mut best = f64::INFINITY;
    for s in shapes {
        if s.aabb().distance(p) < best {
            best = best.min(s.distance(p));
        }
    }
    best
}

/// One map of the experiment: the world plus the start and the hidden targets.
#[derive(Debug, Clone)]
pub struct Scene {
    pub world: World,
    /// Where each robot of the team starts; never empty. Robot 0's is the
    /// start a single robot has on this map.
    pub starts: Vec<RobotState>,
    /// Target centres, m. Planners never see these.
    pub targets: Vec<Vec2>,
    /// Obstacle count the scene was drawn for (or the count in a map file).
    pub obstacle_count: usize,
    /// Index of the map within its obstacle count (0 for map files).
    pub map_index: usize,
    /// Human-readable origin, e.g. a file name.
    pub label: String,
}

impl Scene {
    /// Robot 0's start: a single robot's.
    pub fn start(&self) -> &RobotState {
        &self.starts[0]
    }

    /// How many robots start in the scene.
    pub fn robots(&self) -> usize {
        self.starts.len()
    }

    /// A stable 64-bit hash of the scene's content (obstacle vertices,
    /// starts, targets), printed as 16 hex digits. Identical maps give
    /// identical hashes on every platform; a single robot's scene hashes as
    /// it did before teams existed (its teammates' starts come after the
    /// targets).
    pub fn content_hash(&self) -> String {
        let mut h = Fnv1a::default();
        for o in self.world.obstacles() {
            h.write_u64(o.vertices().len() as u64);
            for v in o.vertices() {
                h.write_f64(v.x);
                h.write_f64(v.y);
            }
        }
        let write_state = |h: &mut Fnv1a, s: &RobotState| {
            for x in [s.position.x, s.position.y, s.heading, s.speed, s.yaw_rate] {
                h.write_f64(x);
            }
        };
        write_state(&mut h, self.start());
        for t in &self.targets {
            h.write_f64(t.x);
            h.write_f64(t.y);
        }
        for s in &self.starts[1..] {
            write_state(&mut h, s);
        }
        format!("{:016x}", h.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn blocked_fraction_counts_the_occupied_area_of_each_belief_cell() {
        let cfg = WorldConfig::default();
        // Covers the lower half of the belief cell x ∈ [0, 1], y ∈ [0, 1] m.
        let half = ConvexPolygon::rectangle(Vec2::new(0.5, 0.25), 1.0, 0.5, 0.0);
        let world = World::new(&cfg, vec![half]);
        let cell = |x: f64, y: f64| world.lattice().cell_of(Vec2::new(x, y)).unwrap();
        let blocked = world.blocked_fraction();
        assert_eq!(blocked.len(), world.lattice().cells());
        assert!((blocked[cell(0.5, 0.5)] - 0.5).abs() < 1e-6);
        assert_eq!(blocked[cell(0.5, 1.5)], 0.0);
        assert_eq!(blocked[cell(-5.5, 3.5)], 0.0);
        // Cells along the world's edge hold part of a wall.
        let edge = blocked[cell(-9.5, 3.5)];
        assert!(edge > 0.0 && edge < 1.0, "edge cell {edge}");
        assert_eq!(blocked[cell(-9.5, 3.5)], blocked[cell(9.5, 3.5)]);
    }

    #[test]
    fn distance_transform_matches_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for side in [1usize, 7, 40] {
            let seeds: Vec<bool> = (0..side * side).map(|_| rng.random_bool(0.03)).collect();
            let d = distance_transform(&seeds, side);
            for (k, &dk) in d.iter().enumerate() {
                let (x, y) = ((k % side) as f64, (k / side) as f64);
                let brute = (0..side * side)
                    .filter(|&s| seeds[s])
                    .map(|s| {
                        let (sx, sy) = ((s % side) as f64, (s / side) as f64);
                        (sx - x).powi(2) + (sy - y).powi(2)
                    })
                    .fold(f64::INFINITY, f64::min);
                if brute.is_finite() {
                    assert!(
                        (dk - brute).abs() < 1e-9,
                        "side {side} cell {k}: {dk} vs {brute}"
                    );
                } else {
                    assert!(dk >= 1e19);
                }
            }
        }
    }

    #[test]
    fn world_edf_against_brute_force_on_occupied_centres() {
        let cfg = WorldConfig::default();
        let world = World::new(
            &cfg,
            vec![ConvexPolygon::rectangle(
                Vec2::new(1.3, -2.1),
                7.0,
                2.0,
                0.0,
            )],
        );
        let g = world.grid();
        let occupied: Vec<Vec2> = (0..g.lattice.cells())
            .filter(|&k| g.occupancy()[k])
            .map(|k| g.lattice.center(k))
            .collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..300 {
            let k = rng.random_range(0..g.lattice.cells());
            let c = g.lattice.center(k);
            let brute = occupied
                .iter()
                .map(|o| (o - c).norm())
                .fold(f64::INFINITY, f64::min);
            assert!((g.edf_values()[k] as f64 - brute).abs() < 1e-4);
        }
        // Walls are inside the world: the outermost cells are occupied.
        assert!(world.edf(Vec2::new(-9.95, 0.0)) == 0.0);
        assert!((world.edf(Vec2::new(-9.75, 0.0)) - 0.1).abs() < 1e-6);
    }

    /// Area of a convex polygon clipped to a box (Sutherland–Hodgman).
    fn clipped_area(polygon: &ConvexPolygon, b: &Aabb) -> f64 {
        let mut pts: Vec<Vec2> = polygon.vertices().to_vec();
        // Each box side as (axis, bound, keep the side below the bound).
        for (axis, bound, below) in [
            (0, b.max.x, true),
            (0, b.min.x, false),
            (1, b.max.y, true),
            (1, b.min.y, false),
        ] {
            let inside = |p: &Vec2| {
                if below {
                    p[axis] <= bound
                } else {
                    p[axis] >= bound
                }
            };
            let mut out = Vec::new();
            for i in 0..pts.len() {
                let (a, c) = (pts[i], pts[(i + 1) % pts.len()]);
                if inside(&a) {
                    out.push(a);
                }
                if inside(&a) != inside(&c) {
                    let t = (bound - a[axis]) / (c[axis] - a[axis]);
                    out.push(a + t * (c - a));
                }
            }
            pts = out;
            if pts.is_empty() {
                return 0.0;
            }
        }
        let n = pts.len();
        (0..n)
            .map(|i| pts[i].perp(&pts[(i + 1) % n]))
            .sum::<f64>()
            .abs()
            / 2.0
    }

    #[test]
    fn a_grid_cell_is_occupied_exactly_when_an_obstacle_covers_part_of_it() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for _ in 0..6 {
            let obstacle = ConvexPolygon::rectangle(
                Vec2::new(rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)),
                rng.random_range(0.3..4.0),
                rng.random_range(0.3..2.0),
                rng.random_range(-1.6..1.6),
            );
            let world = World::new(&WorldConfig::default(), vec![obstacle.clone()]);
            let g = world.grid();
            for k in 0..g.lattice.cells() {
                let cell = g.lattice.cell_box(k);
                if cell.distance(Vec2::zeros()) > 6.0 {
                    continue;
                }
                let covered = clipped_area(&obstacle, &cell) > 1e-12;
                assert_eq!(g.occupancy()[k], covered, "grid cell {k} {cell:?}");
            }
        }
        // Edges on grid lines (the walls' inner faces, integer-metre
        // rectangles) leave the cells beyond them free: no growth.
        let world = World::new(
            &WorldConfig::default(),
            vec![ConvexPolygon::rectangle(Vec2::new(0.5, 0.5), 1.0, 1.0, 0.0)],
        );
        let occupied = world.grid().occupancy().iter().filter(|&&o| o).count();
        let walls = World::new(&WorldConfig::default(), vec![]);
        let wall_cells = walls.grid().occupancy().iter().filter(|&&o| o).count();
        assert_eq!(wall_cells, 200 * 200 - 196 * 196);
        assert_eq!(occupied, wall_cells + 100);
    }

    #[test]
    fn cells_with_centres_on_obstacle_edges_are_not_free() {
        // A 1 m pillar centred on integer coordinates has its corners on
        // four cell centres; a wall 0.5 m thick with its lower edge on
        // y = 3.5 (a row of centres) and one whose edge is 0.05 m above it.
        let pillar = ConvexPolygon::rectangle(Vec2::new(2.0, -3.0), 1.0, 1.0, 0.0);
        let on_line = ConvexPolygon::rectangle(Vec2::new(5.0, 3.75), 4.0, 0.5, 0.0);
        let near_line = ConvexPolygon::rectangle(Vec2::new(-5.0, 3.8), 4.0, 0.5, 0.0);
        let cfg = WorldConfig::default();
        let world = World::new(&cfg, vec![pillar, on_line, near_line]);
        let free = |x: f64, y: f64| {
            world
                .free_cells()
                .contains(world.lattice().cell_of(Vec2::new(x, y)).unwrap())
        };
        for (x, y) in [(1.5, -3.5), (2.5, -3.5), (1.5, -2.5), (2.5, -2.5)] {
            assert!(!free(x, y), "pillar corner ({x}, {y})");
        }
        assert!(free(2.5, -1.5) && free(0.5, -3.5));
        // On the edge: not free. 0.05 m below an edge: the grid cell right
        // of and below the centre is clear, so free (and seen from below).
        assert!(!free(4.5, 3.5) && free(4.5, 2.5) && free(4.5, 4.5));
        assert!(free(-5.5, 3.5) && free(-5.5, 4.5));
        // Every free cell is seen from some reachable pose.
        let robot = RobotConfig::default();
        let start = Vec2::new(-7.0, -7.0);
        assert_eq!(
            world.first_unobservable_cell(start, &robot, &SensorConfig::default()),
            None
        );
    }

    #[test]
    fn free_cells_exclude_obstacle_centres() {
        let world = World::new(
            &WorldConfig::default(),
            vec![ConvexPolygon::rectangle(Vec2::new(0.0, 0.0), 4.0, 2.0, 0.0)],
        );
        let l = world.lattice();
        assert!(!world
            .free_cells()
            .contains(l.cell_of(Vec2::new(0.5, 0.5)).unwrap()));
        assert!(world
            .free_cells()
            .contains(l.cell_of(Vec2::new(0.5, 2.5)).unwrap()));
        assert_eq!(world.free_cells().len(), 400 - 8);
    }
}
