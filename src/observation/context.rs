//! The coarse scale of a multi-scale observation: what lies beyond the
//! policy's window, at a resolution it can afford.
//!
//! The paper's maps cover its 20 m world at 1 m. In a building they are a
//! window on the robot ([`Window`]), which shows nothing of the rooms
//! beyond it. The coarse scale has as many cells per side as the window,
//! each `k` × `k` of the window's, centred on the window: with the paper's
//! 20 cells and k = 4, 80 m at 4 m. Its two channels are
//! - the entropy of the free belief cells in each coarse cell, bits,
//!   divided by k² (1 for unseen free space, 0 for explored space or
//!   walls);
//! - the obstacle fraction of each coarse cell, outside the world counting
//!   as blocked.
//!
//! So a coarse cell reads as the mean of its fine cells in the maps'
//! entropy and obstacle channels.

use super::Window;
use crate::belief::{entropy_bits, BeliefMap};
use crate::world::World;

/// Window row (or column) of the first fine cell of coarse row (or
/// column) 0, for coarse cells of `factor` fine ones: the coarse grid's
/// centre is the window's.
pub fn coarse_offset(side: usize, factor: usize) -> isize {
    (side / 2) as isize - (side * factor / 2) as isize
}

/// Appends the coarse entropy and obstacle channels (each `window.side`²
/// values, row-major, row = y) of `factor` × `factor` belief cells per cell.
pub fn push_coarse_maps(
    world: &World,
    belief: &BeliefMap,
    window: &Window,
    factor: usize,
    out: &mut Vec<f32>,
) {
    let side = window.side;
    let offset = coarse_offset(side, factor);
    let per_cell = (factor * factor) as f32;
    let start = out.len();
    out.resize(start + 2 * side * side, 0.0);
    let (entropy, blocked) = out[start..].split_at_mut(side * side);
    let free = world.free_cells();
    let (logodds, fraction) = (belief.logodds(), world.blocked_fraction());
    for row in 0..side {
        for col in 0..side {
            let (mut bits, mut obstacle) = (0.0f32, 0.0f32);
            for i in 0..factor {
                for j in 0..factor {
                    let r = offset + (row * factor + i) as isize;
                    let c = offset + (col * factor + j) as isize;
                    match window.world_cell(world, r, c) {
                        Some(w) => {
                            if free.contains(w) {
                                bits += entropy_bits(logodds[w]) as f32;
                            }
                            obstacle += fraction[w];
                        }
                        None => obstacle += 1.0,
                    }
                }
            }
            entropy[row * side + col] = bits / per_cell;
            blocked[row * side + col] = obstacle / per_cell;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ExperimentConfig;
    use crate::geometry::{Aabb, ConvexPolygon, Vec2};

    /// In an 80 m × 40 m building seen from its middle, each coarse cell is
    /// the mean of its 4 × 4 fine cells: one bit of unseen free space, the
    /// pillar's quarter of a cell blocked, and outside the building all
    /// blocked and no entropy.
    #[test]
    fn a_coarse_cell_is_the_mean_of_its_fine_cells() {
        let cfg = ExperimentConfig::default();
        let side = cfg.world.belief_side();
        let extent = Aabb {
            min: Vec2::new(0.0, 0.0),
            max: Vec2::new(80.0, 40.0),
        };
        // A 2 m × 2 m pillar filling 4 of the 16 fine cells of one coarse cell.
        let pillar = ConvexPolygon::rectangle(Vec2::new(41.0, 21.0), 2.0, 2.0, 0.0);
        let world = World::build(&cfg.world, extent, vec![pillar]);
        let belief = BeliefMap::prior(world.lattice().cells());
        let window = Window::around(&world, Vec2::new(40.5, 20.5), side);
        assert_eq!((window.col0, window.row0), (30, 10));
        let mut out = Vec::new();
        push_coarse_maps(&world, &belief, &window, 4, &mut out);
        assert_eq!(out.len(), 2 * side * side);
        let (entropy, blocked) = out.split_at(side * side);
        // Coarse cell (10, 10) starts at the window's centre cell, world (40, 20).
        assert_eq!(coarse_offset(side, 4), -30);
        let at = |row: usize, col: usize| row * side + col;
        assert_eq!(blocked[at(10, 10)], 4.0 / 16.0);
        assert_eq!(entropy[at(10, 10)], 12.0 / 16.0);
        // Free, unseen, inside: one bit per fine cell.
        assert_eq!((entropy[at(12, 12)], blocked[at(12, 12)]), (1.0, 0.0));
        // Coarse row 0 covers world rows −20..−16: outside the building.
        assert_eq!((entropy[at(0, 10)], blocked[at(0, 10)]), (0.0, 1.0));
        // Column 0 covers world columns 0..4 (x = 0 … 4 m), the west wall's cells partly blocked.
        assert!(blocked[at(12, 0)] > 0.0 && blocked[at(12, 0)] < 1.0);
    }
}
