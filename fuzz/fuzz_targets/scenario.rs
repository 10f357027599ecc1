//! A scenario file (`--scenario`): parsed and validated as `wtln` loads it;
//! a scenario that loads also draws its first map, as `episode` would.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use wtln::config::Scenario;

/// Map draws allowed to one input: a scenario may ask for up to its
/// `world.max_map_draws` (10 000 by default) draws of a map that can never
/// be made, which is slow by design, not a hang.
const MAX_DRAWS: usize = 20;

/// Largest obstacle grid drawn, cells a side: twice the paper's 200. A
/// scenario may ask for up to 2000 (`config::MAX_GRID_SIDE`), whose
/// distance field takes seconds per draw by design.
const MAX_DRAWN_GRID_SIDE: usize = 400;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(mut s) = Scenario::parse(text, Path::new("fuzz.toml")) {
        let world = &mut s.experiment.world;
        world.max_map_draws = world.max_map_draws.min(MAX_DRAWS);
        if world.grid_side() > MAX_DRAWN_GRID_SIDE {
            return;
        }
        if let Some(&n) = s.obstacle_counts.first() {
            let _ = wtln::generator::generate(&s.experiment, s.seed, n, 0);
        }
    }
});
