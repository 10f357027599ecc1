//! A results folder's `episodes.csv`: parsed as every command that reads
//! a folder does; parsed rows are also written back, as a sweep does.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(rows) = wtln::sweep::parse_episodes(text, Path::new("episodes.csv")) {
        let _ = wtln::sweep::episodes_csv(&rows);
    }
});
