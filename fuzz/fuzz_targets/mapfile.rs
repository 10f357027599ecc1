//! A map file (`--map-file`): parsed and checked as `wtln` loads it, with
//! the paper's experiment settings. Any input must give a scene or an
//! error, never a panic or a hang.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use wtln::config::ExperimentConfig;

fuzz_target!(|data: &[u8]| {
    // `wtln` reads the file as UTF-8 and refuses it otherwise.
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = wtln::mapfile::parse(text, Path::new("fuzz.toml"), &ExperimentConfig::default());
});
