//! Records which commit of this crate the binaries are built from (for the
//! provenance of results folders), and gives them an rpath to libtorch, so
//! that they run without LD_LIBRARY_PATH (see scripts/setup-libtorch.sh).

use std::path::{Path, PathBuf};
use std::process::Command;

/// Files whose changes can change episode rows; a build from a tree that
/// differs from its commit in them is recorded as `-dirty`.
const ROW_DEFINING_PATHS: &[&str] = &[
    "src",
    "planners",
    "scenarios",
    "Cargo.toml",
    "Cargo.lock",
    "build.rs",
];

fn main() {
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    record_commit();
    if std::env::var_os("CARGO_FEATURE_LEARNED").is_none() {
        return;
    }
    if let Ok(dir) = std::env::var("LIBTORCH") {
        let lib = Path::new(&dir).join("lib");
        // The real path: libtorch finds its CUDA runtime relative to it.
        let lib = lib.canonicalize().unwrap_or(lib);
        println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
    }
}

/// Sets `WTLN_BUILD_COMMIT`: the short commit of this crate's own
/// repository, `-dirty` when the row-defining files differ from it, or
/// `unknown (built outside git)` when the crate is not the top of a
/// repository (a source archive, a vendored copy inside another project).
fn record_commit() {
    let dir = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    for path in ROW_DEFINING_PATHS {
        println!("cargo:rerun-if-changed={path}");
    }
    let commit = own_repository(&dir)
        .and_then(|git_dir| {
            watch_head(&dir, &git_dir);
            let commit = git(&dir, &["rev-parse", "--short", "HEAD"])?;
            let mut status = vec!["status", "--porcelain", "--untracked-files=normal", "--"];
            status.extend_from_slice(ROW_DEFINING_PATHS);
            Some(match git(&dir, &status) {
                Some(changes) if changes.is_empty() => commit,
                _ => format!("{commit}-dirty"),
            })
        })
        .unwrap_or_else(|| "unknown (built outside git)".into());
    println!("cargo:rustc-env=WTLN_BUILD_COMMIT={commit}");
}

/// Reruns this script when HEAD moves: a commit, checkout or reset
/// rewrites HEAD, its reflog or the branch's ref (loose, or packed in the
/// common folder of a worktree). Only files that exist are watched: cargo
/// reruns a script whose watched file is missing on every build.
fn watch_head(dir: &Path, git_dir: &Path) {
    let common = git(
        dir,
        &["rev-parse", "--path-format=absolute", "--git-common-dir"],
    )
    .map_or_else(|| git_dir.to_path_buf(), PathBuf::from);
    let mut watched = vec![
        git_dir.join("HEAD"),
        git_dir.join("logs/HEAD"),
        common.join("packed-refs"),
    ];
    if let Some(branch) = git(dir, &["symbolic-ref", "-q", "HEAD"]) {
        watched.push(common.join(branch));
    }
    for path in watched.iter().filter(|p| p.exists()) {
        println!("cargo:rerun-if-changed={}", path.display());
    }
}

/// The git directory of the repository whose top is `dir`, if there is one.
fn own_repository(dir: &Path) -> Option<PathBuf> {
    let top = git(dir, &["rev-parse", "--show-toplevel"])?;
    let same = Path::new(&top).canonicalize().ok()? == dir.canonicalize().ok()?;
    same.then(|| git(dir, &["rev-parse", "--absolute-git-dir"]))
        .flatten()
        .map(PathBuf::from)
}

/// `git ARGS` in `dir`, without taking the index lock (a build must not
/// touch the repository, or it would trigger its own rerun).
fn git(dir: &Path, args: &[&str]) -> Option<String> {
    Command::new("git")
        .arg("--no-optional-locks")
        .arg("-C")
        .arg(dir)
        .args(args)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
}
