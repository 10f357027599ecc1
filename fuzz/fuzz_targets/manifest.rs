//! A results folder's `sweep.json`: parsed as every command that reads a
//! folder does; a manifest that parses is also asked for its episodes, as
//! `table` and `merge` do.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

/// Episodes taken from a parsed manifest: enough to walk its shard
/// filter, few enough for a quick run.
const JOBS_TAKEN: usize = 1000;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(m) = wtln::sweep::parse_manifest(text, Path::new("sweep.json")) {
        let _ = m.job_count();
        let _ = m.jobs().take(JOBS_TAKEN).count();
    }
});
