//! A results folder's `outputs.json`: parsed as `table`, `--rerun` and
//! `merge` read it before they delete or rebuild anything.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(outputs) = wtln::outputs::parse(text, Path::new("outputs.json")) {
        // What is accepted stays inside the folder that `--rerun` clears.
        for f in &outputs.files {
            assert!(Path::new(f)
                .components()
                .all(|c| matches!(c, std::path::Component::Normal(_))));
        }
    }
});
