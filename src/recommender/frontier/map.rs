//! What frontier exploration knows of a map that does not change within an
//! episode: which belief cells border each other in sight, the grid cells
//! the robot disc (with the controller's margin) may pass, and from which
//! of those each belief cell can be looked at. Built once per episode.

use crate::belief::{entropy_bits, BeliefMap};
use crate::cells::{CellSet, Lattice};
use crate::geometry::Vec2;
use crate::world::World;

/// The eight neighbours of a lattice cell as (column, row) offsets; bit `k`
/// of [`FrontierMap::neighbours`] stands for the `k`-th.
const NEIGHBOURS: [(isize, isize); 8] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];

/// The eight steps on the grid as (column, row) offsets, orthogonal first.
pub const GRID_STEPS: [(isize, isize); 8] = [
    (1, 0),
    (0, 1),
    (-1, 0),
    (0, -1),
    (1, 1),
    (-1, 1),
    (-1, -1),
    (1, -1),
];

/// Belief cells that are explored and unexplored, and the frontier between
/// them, at one belief.
#[derive(Debug, Clone, PartialEq)]
pub struct FrontierSet {
    /// The exploration pass (index into the thresholds).
    pub pass: usize,
    /// Free cells whose entropy is at most the pass's threshold.
    pub explored: CellSet,
    /// Free cells whose entropy is above it.
    pub unexplored: CellSet,
    /// Unexplored cells with an explored neighbour in sight.
    pub frontier: CellSet,
    /// The frontier cells in clusters (8-connected through neighbours in
    /// sight), each in increasing cell order; clusters ordered by their
    /// smallest cell.
    pub clusters: Vec<Vec<usize>>,
}

/// The per-map part of the frontier planner.
#[derive(Debug, Clone)]
pub struct FrontierMap {
    belief: Lattice,
    grid: Lattice,
    free: CellSet,
    /// Per belief cell, bit `k` set when its `k`-th neighbour (in
    /// [`NEIGHBOURS`]) is a free cell whose centre it sees.
    neighbours: Vec<u8>,
    /// Grid cells whose distance field is at least `clearance_m`.
    passable: Vec<bool>,
    /// Per passable grid cell, bit `k` set when the step [`GRID_STEPS`]`[k]`
    /// from it is allowed: into a passable cell, and for a diagonal step
    /// between two passable cells (no corner is cut).
    moves: Vec<u8>,
    /// The grid's distance field, m.
    edf: Vec<f32>,
    clearance_m: f64,
    /// Per pass, the absolute log-odds at and above which a cell counts as
    /// explored.
    explored_logodds: Vec<f64>,
    /// Per belief cell, the passable grid cells it is looked at from
    /// ([`Self::goal_cells`]), found the first time it is asked for.
    goals: Vec<Option<Box<[u32]>>>,
}

impl FrontierMap {
    /// The map of `world` for a robot that keeps `clearance_m` between its
    /// centre and every obstacle, exploring in passes: in each, a belief
    /// cell counts as explored at its `explored_entropy_bits` or less (in
    /// (0, 1)).
    pub fn new(world: &World, clearance_m: f64, explored_entropy_bits: &[f64]) -> Self {
        assert!(
            !explored_entropy_bits.is_empty(),
            "validated by FrontierConfig"
        );
        let belief = *world.lattice();
        let grid = world.grid().lattice;
        let free = world.free_cells();
        let (width, height) = (belief.width as isize, belief.height as isize);
        let neighbours = (0..belief.cells())
            .map(|c| {
                if !free.contains(c) {
                    return 0;
                }
                let (i, j) = ((c % belief.width) as isize, (c / belief.width) as isize);
                let mut mask = 0u8;
                for (k, (di, dj)) in NEIGHBOURS.iter().enumerate() {
                    let (ni, nj) = (i + di, j + dj);
                    if !(0..width).contains(&ni) || !(0..height).contains(&nj) {
                        continue;
                    }
                    let n = (nj * width + ni) as usize;
                    if free.contains(n) && world.line_of_sight(belief.center(c), belief.center(n)) {
                        mask |= 1 << k;
                    }
                }
                mask
            })
            .collect();
        let edf = world.grid().edf_values().to_vec();
        let passable: Vec<bool> = edf.iter().map(|&d| d as f64 >= clearance_m).collect();
        let (gwidth, gheight) = (grid.width as isize, grid.height as isize);
        let open = |a: isize, b: isize| {
            (0..gwidth).contains(&a)
                && (0..gheight).contains(&b)
                && passable[(b * gwidth + a) as usize]
        };
        let moves = (0..grid.cells())
            .map(|g| {
                let (i, j) = ((g % grid.width) as isize, (g / grid.width) as isize);
                let mut mask = 0u8;
                if passable[g] {
                    for (k, (di, dj)) in GRID_STEPS.iter().enumerate() {
                        if open(i + di, j + dj) && open(i + di, j) && open(i, j + dj) {
                            mask |= 1 << k;
                        }
                    }
                }
                mask
            })
            .collect();
        Self {
            belief,
            grid,
            free: free.clone(),
            neighbours,
            passable,
            moves,
            edf,
            clearance_m,
            explored_logodds: explored_entropy_bits
                .iter()
                .map(|&bits| logodds_at_entropy(bits))
                .collect(),
            goals: vec![None; belief.cells()],
        }
    }

    pub fn grid(&self) -> &Lattice {
        &self.grid
    }

    pub fn clearance_m(&self) -> f64 {
        self.clearance_m
    }

    /// Whether the robot may stand in grid cell `g`.
    pub fn passable(&self, g: usize) -> bool {
        self.passable[g]
    }

    /// The allowed steps from passable grid cell `g` (bits into [`GRID_STEPS`]).
    pub fn moves(&self, g: usize) -> u8 {
        self.moves[g]
    }

    /// The grid distance field at cell `g`, m.
    pub fn edf(&self, g: usize) -> f64 {
        self.edf[g] as f64
    }

    /// The distance field at `p` (its grid cell), 0 outside the grid, m.
    pub fn edf_at(&self, p: Vec2) -> f64 {
        self.grid.cell_of(p).map_or(0.0, |g| self.edf(g))
    }

    /// The belief cells on either side of the frontier at `belief`, in the
    /// first pass that has an unexplored cell left (the last pass when none
    /// has). When nothing is explored yet (at the start, when one look
    /// leaves every cell above the threshold), the frontier is empty.
    pub fn frontier(&self, belief: &BeliefMap) -> FrontierSet {
        let logodds = belief.logodds();
        let split = |bound: f64| {
            let mut explored = CellSet::EMPTY;
            let mut unexplored = CellSet::EMPTY;
            for c in self.free.iter() {
                if logodds[c].abs() >= bound {
                    explored.insert(c);
                } else {
                    unexplored.insert(c);
                }
            }
            (explored, unexplored)
        };
        let last = self.explored_logodds.len() - 1;
        let (pass, (explored, unexplored)) = self
            .explored_logodds
            .iter()
            .enumerate()
            .map(|(k, &bound)| (k, split(bound)))
            .find(|(k, (_, unexplored))| !unexplored.is_empty() || *k == last)
            .expect("the last pass is always taken");
        let mut frontier = CellSet::EMPTY;
        for c in unexplored.iter() {
            if self.neighbours_of(c).any(|n| explored.contains(n)) {
                frontier.insert(c);
            }
        }
        let clusters = self.components(&frontier);
        FrontierSet {
            pass,
            explored,
            unexplored,
            frontier,
            clusters,
        }
    }

    /// The connected components of `cells` through neighbours in sight,
    /// each in increasing cell order, ordered by their smallest cell.
    pub fn components(&self, cells: &CellSet) -> Vec<Vec<usize>> {
        let mut seen = CellSet::EMPTY;
        let mut out = Vec::new();
        for start in cells.iter() {
            if seen.contains(start) {
                continue;
            }
            seen.insert(start);
            let mut component = vec![start];
            let mut stack = vec![start];
            while let Some(c) = stack.pop() {
                for n in self.neighbours_of(c) {
                    if cells.contains(n) && !seen.contains(n) {
                        seen.insert(n);
                        component.push(n);
                        stack.push(n);
                    }
                }
            }
            component.sort_unstable();
            out.push(component);
        }
        out
    }

    /// The free neighbours of belief cell `c` that it sees.
    fn neighbours_of(&self, c: usize) -> impl Iterator<Item = usize> + '_ {
        let width = self.belief.width as isize;
        let (i, j) = (
            (c % self.belief.width) as isize,
            (c / self.belief.width) as isize,
        );
        let mask = self.neighbours[c];
        NEIGHBOURS
            .iter()
            .enumerate()
            .filter(move |(k, _)| mask & (1 << k) != 0)
            .map(move |(_, (di, dj))| ((j + dj) * width + i + di) as usize)
    }

    /// The passable grid cells from which the robot looks at belief cell
    /// `c`: those inside the cell whose centre sees the cell's centre, or,
    /// for a cell with none (squeezed between obstacles), every passable
    /// grid cell that sees its centre from less than `view_distance_m`.
    pub fn goal_cells(&mut self, world: &World, view_distance_m: f64, c: usize) -> &[u32] {
        if self.goals[c].is_none() {
            let centre = self.belief.center(c);
            let inside = self.grid_cells_near(centre, self.belief.cell_m / 2.0, |p| {
                self.belief.cell_of(p) == Some(c) && world.line_of_sight(p, centre)
            });
            let cells = if inside.is_empty() {
                self.grid_cells_near(centre, view_distance_m, |p| {
                    (p - centre).norm() < view_distance_m && world.line_of_sight(p, centre)
                })
            } else {
                inside
            };
            self.goals[c] = Some(cells.into_boxed_slice());
        }
        self.goals[c].as_deref().expect("filled above")
    }

    /// Passable grid cells whose centre lies in the square of half side
    /// `half_m` around `centre` and passes `keep`, in index order.
    fn grid_cells_near(&self, centre: Vec2, half_m: f64, keep: impl Fn(Vec2) -> bool) -> Vec<u32> {
        let g = &self.grid;
        let range = |v: f64, origin: f64, cells: usize| {
            let lo = ((v - half_m - origin) / g.cell_m).floor().max(0.0) as usize;
            let hi = (((v + half_m - origin) / g.cell_m).ceil().max(0.0) as usize).min(cells);
            lo..hi
        };
        let cols = range(centre.x, g.origin.x, g.width);
        let mut out = Vec::new();
        for j in range(centre.y, g.origin.y, g.height) {
            for i in cols.clone() {
                let k = j * g.width + i;
                if self.passable[k] && keep(g.center(k)) {
                    out.push(k as u32);
                }
            }
        }
        out
    }
}

/// The absolute log-odds at which a cell's entropy falls to `bits` (in
/// (0, 1)): entropy falls as |log-odds| grows, so a cell is explored when
/// |log-odds| is at least this. Bisection; 100 halvings reach the last bit.
fn logodds_at_entropy(bits: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while entropy_bits(hi) > bits {
        hi *= 2.0;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if entropy_bits(mid) > bits {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_explored_log_odds_bound_the_entropy() {
        for bits in [0.05, 0.1, 0.5, 0.9] {
            let l = logodds_at_entropy(bits);
            assert!(entropy_bits(l) <= bits && entropy_bits(l * (1.0 - 1e-9)) > bits);
        }
    }
}
