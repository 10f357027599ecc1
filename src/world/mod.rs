//! The world as the robot's planners know it: obstacles and walls as exact
//! geometry over a rectangular extent, the 0.1 m occupancy grid with its
//! Euclidean distance field, and the belief lattice's cells to cover.
//! Targets are not here: they belong to the [`Scene`], which planners
//! never see.
//!
//! Every map source (the paper's random boxes, hand-made TOML maps,
//! occupancy maps) ends in [`World::build`].

mod grid;
mod index;
mod scene;

use std::sync::Arc;

pub use grid::{distance_transform, ObstacleGrid};
pub use index::{Candidates, ShapeIndex};
pub use scene::Scene;

use crate::cells::{CellSet, Lattice};
use crate::config::{RobotConfig, SensorConfig, WorldConfig};
use crate::geometry::{segment_aabb, Aabb, ConvexPolygon, Vec2};

/// Shapes closer than this count as touching, m: a numerical tolerance for
/// edges that lie on grid lines, so that 0.5 and −10 + 105 · 0.1 agree.
const TOUCH_TOLERANCE_M: f64 = 1e-9;

/// Obstacles, walls and the grids derived from them.
#[derive(Debug, Clone)]
pub struct World {
    config: WorldConfig,
    /// The rectangle the world covers, m; the walls lie inside it.
    extent: Aabb,
    obstacles: Vec<ConvexPolygon>,
    /// Obstacles followed by the four walls.
    shapes: Vec<ConvexPolygon>,
    index: ShapeIndex,
    grid: ObstacleGrid,
    lattice: Lattice,
    free_cells: CellSet,
    /// Free cells left out of [`Self::free_cells`] because no robot can
    /// see them ([`Self::restrict_to_seen_from`]).
    excluded_cells: usize,
    /// Per belief cell, the fraction of its 0.1 m grid cells that are
    /// occupied; shared with every policy observation of this world.
    blocked_fraction: Arc<[f32]>,
}

/// The paper's world: the square of side `world.size_m` centred on the origin.
pub fn paper_extent(config: &WorldConfig) -> Aabb {
    let h = config.size_m / 2.0;
    Aabb {
        min: Vec2::new(-h, -h),
        max: Vec2::new(h, h),
    }
}

/// Cells of `cell_m` along a side of `length_m` (a whole number of them:
/// extents are multiples of the belief cell, which the grid cell divides).
fn cells_along(length_m: f64, cell_m: f64) -> usize {
    (length_m / cell_m).round() as usize
}

impl World {
    /// The paper's world ([`paper_extent`]) with these obstacles.
    pub fn new(config: &WorldConfig, obstacles: Vec<ConvexPolygon>) -> Self {
        Self::build(config, paper_extent(config), obstacles)
    }

    /// A world over `extent`, whose sides are whole multiples of the belief
    /// cell (the map sources ensure it). The walls are added here: their
    /// inner faces lie `wall_thickness_m` inside the extent.
    pub fn build(config: &WorldConfig, extent: Aabb, obstacles: Vec<ConvexPolygon>) -> Self {
        let t = config.wall_thickness_m;
        let size = extent.max - extent.min;
        // Outwards the walls extend far beyond the extent, so that no point
        // near the world is closer to a wall's outer face than to its inner one.
        let far = size.x.max(size.y);
        let (lo, hi) = (
            extent.min - Vec2::new(far, far),
            extent.max + Vec2::new(far, far),
        );
        let wall = |min: (f64, f64), max: (f64, f64)| {
            ConvexPolygon::from_aabb(Aabb {
                min: Vec2::new(min.0, min.1),
                max: Vec2::new(max.0, max.1),
            })
        };
        let walls = [
            wall((lo.x, lo.y), (extent.min.x + t, hi.y)),
            wall((extent.max.x - t, lo.y), (hi.x, hi.y)),
            wall((lo.x, lo.y), (hi.x, extent.min.y + t)),
            wall((lo.x, extent.max.y - t), (hi.x, hi.y)),
        ];
        let shapes: Vec<ConvexPolygon> = obstacles.iter().cloned().chain(walls).collect();
        let index = ShapeIndex::new(&extent, &shapes);
        let grid = ObstacleGrid::build(
            Lattice {
                width: cells_along(size.x, config.grid_cell_m),
                height: cells_along(size.y, config.grid_cell_m),
                cell_m: config.grid_cell_m,
                origin: extent.min,
            },
            &shapes,
        );
        let lattice = Lattice {
            width: cells_along(size.x, config.belief_cell_m),
            height: cells_along(size.y, config.belief_cell_m),
            cell_m: config.belief_cell_m,
            origin: extent.min,
        };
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
            if grid_free && nearest_distance(&shapes, &index, centre) > TOUCH_TOLERANCE_M {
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
            extent,
            obstacles,
            shapes,
            index,
            grid,
            lattice,
            free_cells,
            excluded_cells: 0,
            blocked_fraction: blocked_fraction.into(),
        }
    }

    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// The rectangle the world covers, walls included, m.
    pub fn extent(&self) -> &Aabb {
        &self.extent
    }

    /// The obstacles, walls excluded.
    pub fn obstacles(&self) -> &[ConvexPolygon] {
        &self.obstacles
    }

    /// Obstacles and walls: everything the robot can hit or that blocks sight.
    pub fn shapes(&self) -> &[ConvexPolygon] {
        &self.shapes
    }

    /// Indices into [`Self::shapes`] of every shape whose bounding box may
    /// meet `area`, ascending (a superset of those that do).
    pub fn shapes_near(&self, area: &Aabb) -> Candidates {
        self.index.near(area)
    }

    pub fn grid(&self) -> &ObstacleGrid {
        &self.grid
    }

    pub fn lattice(&self) -> &Lattice {
        &self.lattice
    }

    /// The cells to cover: belief cells whose centre lies strictly outside
    /// every obstacle and wall and whose centre grid cell is free (and, in
    /// a world restricted to what its robots can reach, that some
    /// reachable pose sees).
    pub fn free_cells(&self) -> &CellSet {
        &self.free_cells
    }

    /// Free cells that [`Self::restrict_to_seen_from`] left out.
    pub fn excluded_cells(&self) -> usize {
        self.excluded_cells
    }

    /// Per belief cell (row-major, as [`Self::lattice`]), the fraction of
    /// its area in an obstacle or wall, counted on the 0.1 m grid: a coarse
    /// global obstacle map.
    pub fn blocked_fraction(&self) -> &Arc<[f32]> {
        &self.blocked_fraction
    }

    /// Whether `p` lies inside the world's extent.
    pub fn contains(&self, p: Vec2) -> bool {
        self.extent.contains(p)
    }

    /// The grid distance field at `p`, m (0 outside the world).
    pub fn edf(&self, p: Vec2) -> f64 {
        self.grid.edf(p)
    }

    /// Exact distance from `p` to the nearest obstacle or wall, 0 inside one, m.
    pub fn distance_to_obstacles(&self, p: Vec2) -> f64 {
        nearest_distance(&self.shapes, &self.index, p)
    }

    /// Whether the segment from `a` to `b` crosses no obstacle or wall.
    pub fn line_of_sight(&self, a: Vec2, b: Vec2) -> bool {
        let bb = segment_aabb(a, b);
        !self.index.near(&bb).any(|k| {
            let s = &self.shapes[k];
            s.aabb().intersects(&bb) && s.intersects_segment(a, b)
        })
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

    /// The `k` obstacles or walls nearest to `p` as (shape index, distance),
    /// nearest first (ties by index).
    pub fn nearest_shapes(&self, p: Vec2, k: usize) -> Vec<(usize, f64)> {
        let ranked = |area: Option<&Aabb>| {
            let candidates = match area {
                Some(a) => self.index.near(a),
                None => Candidates::All(0..self.shapes.len()),
            };
            let mut all: Vec<(usize, f64)> = candidates
                .map(|i| (i, self.shapes[i].distance(p)))
                .collect();
            all.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
            all
        };
        if self.index.scans_all() {
            let mut all = ranked(None);
            all.truncate(k);
            return all;
        }
        // Every shape within `r` of p meets the box p ± r: once the k-th
        // nearest found lies within r, no shape outside the box is nearer.
        let mut r = self.index.bucket_m();
        loop {
            let area = Aabb {
                min: p - Vec2::new(r, r),
                max: p + Vec2::new(r, r),
            };
            let mut all = ranked(Some(&area));
            let done = all.len() >= k && all[k.max(1) - 1].1 <= r;
            if done || r >= self.index.covering_radius() {
                all.truncate(k);
                return all;
            }
            r *= 2.0;
        }
    }

    /// Grid cells the robot disc can reach from `from` without touching an
    /// obstacle (4-connected flood fill over cells with EDF > radius).
    pub fn reachable_cells(&self, from: Vec2, radius_m: f64) -> Vec<bool> {
        let g = &self.grid;
        let mut reached = vec![false; g.lattice.cells()];
        let Some(start) = g.cell_of(from) else {
            return reached;
        };
        let passable = |k: usize| g.edf[k] as f64 > radius_m;
        let mut stack = vec![start];
        reached[start] = true;
        while let Some(k) = stack.pop() {
            for n in g.lattice.neighbours4(k).into_iter().flatten() {
                if !reached[n] && passable(n) {
                    reached[n] = true;
                    stack.push(n);
                }
            }
        }
        reached
    }

    /// Whether some grid cell of `reached` sees the centre of belief cell
    /// `cell` (in range and in line of sight).
    fn observable_from(&self, reached: &[bool], cell: usize, sensor: &SensorConfig) -> bool {
        let g = &self.grid.lattice;
        let c = self.lattice.center(cell);
        let r = sensor.range_m;
        // Coarse lattice of viewpoints first (most cells are seen from
        // nearby), then every reachable grid cell.
        let span = |v: f64, origin: f64, cells: usize| {
            let lo = ((v - r - origin) / g.cell_m).floor().max(0.0) as usize;
            let hi = (((v + r - origin) / g.cell_m).ceil().max(0.0) as usize).min(cells);
            lo..hi
        };
        let seen_from = |stride: usize| {
            span(c.y, g.origin.y, g.height).step_by(stride).any(|j| {
                span(c.x, g.origin.x, g.width).step_by(stride).any(|i| {
                    let k = j * g.width + i;
                    reached[k] && {
                        let p = g.center(k);
                        (p - c).norm() < r && self.line_of_sight(p, c)
                    }
                })
            })
        };
        seen_from(5) || seen_from(1)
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
        self.free_cells
            .iter()
            .find(|&cell| !self.observable_from(&reached, cell, sensor))
    }

    /// Narrows the cells to cover to those seen from some grid cell of
    /// `reached` (where the robots can go: [`Self::reachable_cells`] from
    /// their starts), for occupancy maps, whose free pixels include closed
    /// rooms and laser leaks outside the walls. Returns how many free cells
    /// were left out (also [`Self::excluded_cells`]).
    pub fn restrict_to_seen_from(&mut self, reached: &[bool], sensor: &SensorConfig) -> usize {
        let mut kept = CellSet::EMPTY;
        for cell in self.free_cells.iter() {
            if self.observable_from(reached, cell, sensor) {
                kept.insert(cell);
            }
        }
        self.excluded_cells += self.free_cells.len() - kept.len();
        self.free_cells = kept;
        self.excluded_cells
    }
}

/// Exact distance from `p` to the nearest of `shapes`, 0 inside one, m.
fn nearest_distance(shapes: &[ConvexPolygon], index: &ShapeIndex, p: Vec2) -> f64 {
    let nearest = |candidates: Candidates| {
        let mut best = f64::INFINITY;
        for k in candidates {
            let s = &shapes[k];
            if s.aabb().distance(p) < best {
                best = best.min(s.distance(p));
            }
        }
        best
    };
    if index.scans_all() {
        return nearest(Candidates::All(0..shapes.len()));
    }
    // Every shape within r of p meets the box p ± r.
    let mut r = index.bucket_m();
    loop {
        let best = nearest(index.near(&Aabb {
            min: p - Vec2::new(r, r),
            max: p + Vec2::new(r, r),
        }));
        if best <= r || r >= index.covering_radius() {
            return best;
        }
        r *= 2.0;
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
