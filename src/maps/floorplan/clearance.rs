//! Where the robot disc fits on a grid: the cells its centre may take, whether
//! they form one region, and whether every free cell lies within its reach.
//!
//! Distances are between cell centres, in cells, and only matter up to the
//! robot's reach (a few cells), so they come from a bounded Euclidean
//! distance transform: exact up to the bound, "farther" past it, in one
//! pass along the rows and one over a few rows either side.

use super::layout::Rect;
use crate::maps::{Occupancy, OccupancyGrid};

/// The robot's thresholds on squared centre distances, cells².
#[derive(Debug, Clone, Copy)]
pub(super) struct Reach {
    /// A cell may hold the robot's centre when every occupied cell's centre
    /// is at least this far: r + √2/2, so that the disc clears the whole
    /// square of every occupied cell (the square lies within half a
    /// diagonal of its centre).
    centre_d2: f64,
    /// A free cell is within reach when some allowed centre is at most this
    /// far: √2·r + 1, how far the cell in the corner of a square room lies
    /// from the nearest allowed centre. A free cell farther than that from
    /// every allowed centre is a pocket the robot cannot get into.
    reach_d2: f64,
}

/// Whole cells at least `d2`'s root, the bound the distance transform
/// needs to decide `≥ d2` exactly.
fn bound(d2: f64) -> usize {
    d2.sqrt().ceil() as usize
}

impl Reach {
    pub fn new(robot_radius_cells: f64) -> Self {
        let centre = robot_radius_cells + std::f64::consts::FRAC_1_SQRT_2;
        let reach = std::f64::consts::SQRT_2 * robot_radius_cells + 1.0;
        Self {
            centre_d2: centre * centre,
            reach_d2: reach * reach,
        }
    }
}

/// Why a region fails the robot, with a cell of the window `(column, row)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Defect {
    /// A cell that must hold the robot (a door's middle, the entrance) does not.
    Blocked(usize, usize),
    /// An allowed centre not connected to the first one.
    Split(usize, usize),
    /// A free cell out of the robot's reach.
    Unreached(usize, usize),
}

/// A rectangular window of a grid: which cells are free, and which of them
/// belong to the region checked (the rest only shape the distances).
#[derive(Debug, Clone)]
pub(super) struct Window {
    pub width: usize,
    pub height: usize,
    /// Row-major from the bottom row, like the grid.
    pub free: Vec<bool>,
    pub inside: Vec<bool>,
}

impl Window {
    /// The cells of `grid` in `area` (clipped to the grid), with the
    /// region made of `parts` (grid cells; `None`: the whole window).
    pub fn of_grid(grid: &OccupancyGrid, area: Rect, parts: Option<&[Rect]>) -> Self {
        let area = Rect {
            x1: area.x1.min(grid.width),
            y1: area.y1.min(grid.height),
            ..area
        };
        let (width, height) = (area.width(), area.height());
        let free = area
            .cells()
            .map(|(i, j)| grid.get(i, j) == Occupancy::Free)
            .collect();
        let inside = match parts {
            None => vec![true; width * height],
            Some(parts) => {
                let mut inside = vec![false; width * height];
                for part in parts.iter().filter_map(|p| p.intersection(&area)) {
                    for j in part.y0..part.y1 {
                        let row = (j - area.y0) * width;
                        inside[row + part.x0 - area.x0..row + part.x1 - area.x0].fill(true);
                    }
                }
                inside
            }
        };
        Self {
            width,
            height,
            free,
            inside,
        }
    }

    /// The cells inside that may hold the robot's centre.
    pub fn allowed(&self, reach: Reach) -> Vec<bool> {
        let (w, h) = (self.width, self.height);
        let to_obstacle = squared_distances(w, h, bound(reach.centre_d2), |k| !self.free[k]);
        (0..w * h)
            .map(|k| self.inside[k] && self.free[k] && f64::from(to_obstacle[k]) >= reach.centre_d2)
            .collect()
    }

    /// Checks that the allowed centres inside the window form one
    /// 4-connected region holding every anchor (cell index) and reaching
    /// every free cell inside. Cells beyond the window count as free, so a
    /// caller's window must reach farther than the robot's reach past its
    /// region.
    pub fn check(&self, anchors: &[usize], reach: Reach) -> Result<(), Defect> {
        let (w, h) = (self.width, self.height);
        let at = |k: usize| (k % w, k / w);
        let allowed = self.allowed(reach);
        if let Some(&k) = anchors.iter().find(|&&k| !allowed[k]) {
            let (i, j) = at(k);
            return Err(Defect::Blocked(i, j));
        }
        if let Some(first) = anchors
            .first()
            .copied()
            .or_else(|| allowed.iter().position(|&a| a))
        {
            let seen = flood(w, h, first, &allowed);
            if let Some(k) = (0..w * h).find(|&k| allowed[k] && !seen[k]) {
                let (i, j) = at(k);
                return Err(Defect::Split(i, j));
            }
        }
        let to_centre = squared_distances(w, h, bound(reach.reach_d2), |k| allowed[k]);
        let unreached = |k: usize| f64::from(to_centre[k]) > reach.reach_d2;
        match (0..w * h).find(|&k| self.inside[k] && self.free[k] && unreached(k)) {
            Some(k) => {
                let (i, j) = at(k);
                Err(Defect::Unreached(i, j))
            }
            None => Ok(()),
        }
    }
}

/// The cells 4-connected to `start` through `open` cells (a scan-line
/// fill: whole runs of a row at a time).
fn flood(w: usize, h: usize, start: usize, open: &[bool]) -> Vec<bool> {
    let mut seen = vec![false; w * h];
    let mut stack = vec![(start % w, start / w)];
    while let Some((i, j)) = stack.pop() {
        let row = j * w;
        if seen[row + i] {
            continue;
        }
        let fresh = |x: usize, seen: &[bool]| open[row + x] && !seen[row + x];
        let (mut a, mut b) = (i, i);
        while a > 0 && fresh(a - 1, &seen) {
            a -= 1;
        }
        while b + 1 < w && fresh(b + 1, &seen) {
            b += 1;
        }
        seen[row + a..=row + b].fill(true);
        // A run once reached is filled whole, so each open run of the
        // rows beside needs one seed.
        for next in [j.checked_sub(1), (j + 1 < h).then_some(j + 1)]
            .into_iter()
            .flatten()
        {
            let r = next * w;
            let mut x = a;
            while x <= b {
                if open[r + x] && !seen[r + x] {
                    stack.push((x, next));
                    while x <= b && open[r + x] {
                        x += 1;
                    }
                } else {
                    x += 1;
                }
            }
        }
    }
    seen
}

/// Squared distance, cells², from each cell centre of a `w × h` grid
/// (row-major from the bottom) to the nearest centre of a cell for which
/// `seed` holds: exact where it is at most `limit²`, some larger value
/// otherwise.
pub(super) fn squared_distances(
    w: usize,
    h: usize,
    limit: usize,
    seed: impl Fn(usize) -> bool,
) -> Vec<u32> {
    // Along each row, the distance to the nearest seed in that row, clipped
    // past the limit; then d² = min over rows within the limit of
    // (row offset)² + (that row's distance)².
    let far = limit as u32 + 1;
    let mut along = vec![far; w * h];
    for (j, row) in along.chunks_mut(w).enumerate() {
        let mut last = far;
        for (i, d) in row.iter_mut().enumerate() {
            last = if seed(j * w + i) {
                0
            } else {
                (last + 1).min(far)
            };
            *d = last;
        }
        let mut last = far;
        for d in row.iter_mut().rev() {
            last = if *d == 0 { 0 } else { (last + 1).min(far) };
            *d = (*d).min(last);
        }
    }
    let squared: Vec<u32> = along.iter().map(|&d| d * d).collect();
    let mut out = squared.clone();
    for j in 0..h {
        let row = &mut out[j * w..(j + 1) * w];
        for dj in 1..=limit.min(h) {
            let offset = (dj * dj) as u32;
            for other in [j.checked_sub(dj), Some(j + dj).filter(|&o| o < h)]
                .into_iter()
                .flatten()
            {
                let src = &squared[other * w..(other + 1) * w];
                for (d, &s) in row.iter_mut().zip(src) {
                    *d = (*d).min(s + offset);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bounded_distance_transform_matches_brute_force() {
        let (w, h) = (37, 23);
        let seed = |k: usize| (k * 7919).is_multiple_of(97) || k == 5;
        for limit in [1, 3, 6, 40] {
            let d = squared_distances(w, h, limit, seed);
            for (k, &dk) in d.iter().enumerate() {
                let (i, j) = ((k % w) as i64, (k / w) as i64);
                let brute = (0..w * h)
                    .filter(|&s| seed(s))
                    .map(|s| ((s % w) as i64 - i).pow(2) + ((s / w) as i64 - j).pow(2))
                    .min()
                    .unwrap() as u32;
                let lim2 = (limit * limit) as u32;
                if brute <= lim2 {
                    assert_eq!(dk, brute, "cell {k}, limit {limit}");
                } else {
                    assert!(dk > lim2, "cell {k}, limit {limit}: {dk} ≤ {lim2}");
                }
            }
        }
        assert!(squared_distances(4, 3, 2, |_| false).iter().all(|&v| v > 4));
    }

    /// A `w × h` window, free within a one-cell border, with the
    /// rectangles `walls` (x0, y0, x1, y1) occupied.
    fn walled(w: usize, h: usize, walls: &[(usize, usize, usize, usize)]) -> Window {
        let free = (0..w * h)
            .map(|k| {
                let (i, j) = (k % w, k / w);
                let border = i == 0 || j == 0 || i + 1 == w || j + 1 == h;
                let wall = walls
                    .iter()
                    .any(|&(x0, y0, x1, y1)| (x0..x1).contains(&i) && (y0..y1).contains(&j));
                !border && !wall
            })
            .collect();
        Window {
            width: w,
            height: h,
            free,
            inside: vec![true; w * h],
        }
    }

    #[test]
    fn the_check_finds_splits_pockets_and_blocked_anchors() {
        let reach = Reach::new(2.0);
        let centre = 15 * 30 + 15;
        assert_eq!(walled(30, 30, &[]).check(&[centre], reach), Ok(()));
        // A wall across with a gap of 3 cells: too narrow for a disc of 4.
        let split = walled(30, 30, &[(15, 0, 16, 13), (15, 16, 16, 30)]);
        assert!(matches!(split.check(&[], reach), Err(Defect::Split(..))));
        // A slot 3 cells wide and 9 deep in a block against the bottom wall.
        let slot = walled(30, 30, &[(0, 0, 14, 12), (17, 0, 30, 12), (14, 0, 17, 3)]);
        assert!(matches!(
            slot.check(&[centre], reach),
            Err(Defect::Unreached(..))
        ));
        // Wide enough (6 cells), the same slot is reached.
        let wide = walled(30, 30, &[(0, 0, 12, 12), (18, 0, 30, 12), (12, 0, 18, 3)]);
        assert_eq!(wide.check(&[centre], reach), Ok(()));
        let corner = 30 + 1;
        assert_eq!(
            walled(30, 30, &[]).check(&[corner], reach),
            Err(Defect::Blocked(1, 1))
        );
    }
}
