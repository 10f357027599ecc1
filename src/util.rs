//! Small helpers with no home of their own.

use std::fs;
use std::path::Path;

use anyhow::Context;

/// Writes `contents` to `path` through a temporary file and a rename, so a
/// crash never leaves a half-written file.
pub fn write_atomic(path: &Path, contents: &[u8]) -> anyhow::Result<()> {
    let tmp = path.with_extension("tmp");
    fs::write(&tmp, contents).with_context(|| format!("cannot write {}", tmp.display()))?;
    fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}
