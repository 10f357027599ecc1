//! Shortest paths on the 0.1 m grid: Dijkstra from the robot's cell over
//! the passable cells, 8-connected without cutting corners, stopped by the
//! caller as soon as its goal rule cannot change its answer. Step costs are
//! integers, 5 per orthogonal and 7 per diagonal step (7/5 = 1.4 against
//! √2 = 1.414), so the queue is a ring of buckets (Dial's algorithm): a push
//! and a pop cost a few instructions instead of a heap's logarithm. The
//! buffers live across calls and are invalidated by a call counter, so a
//! call touches only the cells it reaches.

use super::map::{FrontierMap, GRID_STEPS};

/// Whether the search goes on after a settled cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Visit {
    Continue,
    Stop,
}

#[derive(Debug, Clone, Default)]
pub struct Search {
    /// The call whose values `dist` and `parent` hold, per grid cell.
    reached: Vec<u32>,
    /// The call in which the cell was settled.
    settled: Vec<u32>,
    /// Path length from the start, in step-cost units.
    dist: Vec<u32>,
    parent: Vec<u32>,
    call: u32,
    /// Queued cells by path length modulo the ring's size; the ring covers
    /// the largest step, so every queued cell is in it once.
    ring: [Vec<u32>; RING],
}

/// Step costs of an orthogonal and a diagonal step, units per grid cell.
const ORTHOGONAL: u32 = 5;
const DIAGONAL: u32 = 7;
const RING: usize = DIAGONAL as usize + 1;

impl Search {
    /// Settles the grid cells reachable from `start` in order of path
    /// length, calling `visit(cell, length_m)` on each, until it returns
    /// [`Visit::Stop`] or nothing is left. From a passable cell the search
    /// enters only passable cells, and a diagonal step needs both cells it
    /// passes between; from an impassable start (the robot inside the
    /// clearance, which the controller's margin allows) it climbs the
    /// distance field, one step to a neighbour farther from every obstacle,
    /// until it is out.
    pub fn run(
        &mut self,
        map: &FrontierMap,
        start: usize,
        mut visit: impl FnMut(usize, f64) -> Visit,
    ) {
        let grid = map.grid();
        let (width, cells) = (grid.width, grid.cells());
        if self.reached.len() != cells {
            *self = Self {
                reached: vec![0; cells],
                settled: vec![0; cells],
                dist: vec![0; cells],
                parent: vec![0; cells],
                ..Self::default()
            };
        }
        self.call = self.call.wrapping_add(1);
        if self.call == 0 {
            // The counter wrapped: stale stamps could match again.
            self.reached.fill(0);
            self.settled.fill(0);
            self.call = 1;
        }
        let call = self.call;
        let metres_per_unit = grid.cell_m / ORTHOGONAL as f64;
        for bucket in &mut self.ring {
            bucket.clear();
        }
        self.reached[start] = call;
        self.dist[start] = 0;
        self.parent[start] = start as u32;
        self.ring[0].push(start as u32);
        let (mut queued, mut d) = (1usize, 0u32);
        while queued > 0 {
            let Some(u) = self.ring[d as usize % RING].pop() else {
                d += 1;
                continue;
            };
            queued -= 1;
            let u = u as usize;
            if self.settled[u] == call || self.dist[u] != d {
                continue;
            }
            self.settled[u] = call;
            if visit(u, d as f64 * metres_per_unit) == Visit::Stop {
                return;
            }
            let (i, j) = ((u % width) as isize, (u / width) as isize);
            let moves = if map.passable(u) {
                map.moves(u)
            } else {
                climb_out(map, u)
            };
            for (k, (di, dj)) in GRID_STEPS.iter().enumerate() {
                if moves & (1 << k) == 0 {
                    continue;
                }
                let v = ((j + dj) * width as isize + i + di) as usize;
                if self.settled[v] == call {
                    continue;
                }
                // Orthogonal steps come first in GRID_STEPS.
                let nd = d + if k < 4 { ORTHOGONAL } else { DIAGONAL };
                if self.reached[v] != call || nd < self.dist[v] {
                    self.reached[v] = call;
                    self.dist[v] = nd;
                    self.parent[v] = u as u32;
                    self.ring[nd as usize % RING].push(v as u32);
                    queued += 1;
                }
            }
        }
    }

    /// The cells from the start to `goal`, a cell settled by the latest run.
    pub fn path_to(&self, goal: usize) -> Vec<usize> {
        debug_assert_eq!(
            self.settled[goal], self.call,
            "goal not settled by the latest run"
        );
        let mut path = vec![goal];
        let mut k = goal;
        while self.parent[k] as usize != k {
            k = self.parent[k] as usize;
            path.push(k);
        }
        path.reverse();
        path
    }
}

/// The steps out of impassable cell `u`: to each neighbour inside the grid
/// with a larger distance field.
fn climb_out(map: &FrontierMap, u: usize) -> u8 {
    let (width, height) = (map.grid().width as isize, map.grid().height as isize);
    let (i, j) = ((u as isize) % width, (u as isize) / width);
    let mut mask = 0u8;
    for (k, (di, dj)) in GRID_STEPS.iter().enumerate() {
        let (a, b) = (i + di, j + dj);
        if (0..width).contains(&a)
            && (0..height).contains(&b)
            && map.edf((b * width + a) as usize) > map.edf(u)
        {
            mask |= 1 << k;
        }
    }
    mask
}
