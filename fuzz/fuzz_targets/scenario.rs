//! A scenario file (`--scenario`): parsed and validated as `wtln` loads it;
//! a scenario that loads also draws its first map, as `episode` would.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use wtln::config::Scenario;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(s) = Scenario::parse(text, Path::new("fuzz.toml")) {
        if let Some(&n) = s.obstacle_counts.first() {
            let _ = wtln::generator::generate(&s.experiment, s.seed, n, 0);
        }
    }
});
