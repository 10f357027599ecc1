//! Who made a results folder's episodes: one [`Run`] per call of `table`
//! that ran episodes into it (commit, machine, threads, command, count and
//! wall time), kept in the folder's `wall.json` so that a report rendered
//! later, at another commit or on another machine, still names them.

use std::fs;
use std::path::Path;

use anyhow::Context;
use serde::{Deserialize, Serialize};

use crate::util::write_atomic;

/// One call that ran episodes into a folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Run {
    /// Short git commit of the code that ran ([`BUILD_COMMIT`]), `-dirty`
    /// when the files that decide the rows (src, planners, scenarios,
    /// Cargo files) had changes when it was built.
    pub commit: String,
    /// CPU model name.
    pub cpu: String,
    pub threads: usize,
    /// The command line, as a user would type it.
    pub command: String,
    pub episodes: usize,
    /// Wall time spent on the episodes, s.
    pub wall_s: f64,
}

impl Run {
    /// A run of `episodes` episodes made here and now.
    pub fn here(command: String, threads: usize, episodes: usize, wall_s: f64) -> Self {
        Self {
            commit: BUILD_COMMIT.into(),
            cpu: cpu_model(),
            threads,
            command,
            episodes,
            wall_s,
        }
    }

    /// "commit X on CPU (T threads)".
    pub fn describe(&self) -> String {
        format!(
            "commit {} on {} ({} threads)",
            self.commit, self.cpu, self.threads
        )
    }
}

/// Every run that made a folder's episodes, oldest first. Stored as `wall.json`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    pub runs: Vec<Run>,
}

/// `wall.json` as written before runs were recorded one by one.
#[derive(Deserialize)]
struct UnattributedWall {
    wall_s: f64,
    episodes_run: usize,
    threads: usize,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum WallFile {
    Runs(Provenance),
    Unattributed(UnattributedWall),
}

impl Provenance {
    pub const FILE: &'static str = "wall.json";

    /// The folder's provenance: empty when it has none yet.
    pub fn read(dir: &Path) -> anyhow::Result<Self> {
        let path = dir.join(Self::FILE);
        if !path.exists() {
            return Ok(Self::default());
        }
        let text =
            fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
        let file: WallFile = serde_json::from_str(&text).with_context(|| {
            format!(
                "{} is not a record of runs (expected {{\"runs\": [...]}})",
                path.display()
            )
        })?;
        Ok(match file {
            WallFile::Runs(p) => p,
            WallFile::Unattributed(w) => Self {
                runs: vec![Run {
                    commit: "unknown".into(),
                    cpu: "unknown".into(),
                    threads: w.threads,
                    command: "unknown".into(),
                    episodes: w.episodes_run,
                    wall_s: w.wall_s,
                }],
            },
        })
    }

    pub fn write(&self, dir: &Path) -> anyhow::Result<()> {
        write_atomic(
            &dir.join(Self::FILE),
            serde_json::to_string_pretty(self)?.as_bytes(),
        )
    }

    /// Wall time of all runs, s.
    pub fn wall_s(&self) -> f64 {
        self.runs.iter().map(|r| r.wall_s).sum()
    }

    /// Episodes of all runs.
    pub fn episodes(&self) -> usize {
        self.runs.iter().map(|r| r.episodes).sum()
    }

    /// One line naming the runs: "commit X on CPU (T threads) in Z s", joined
    /// with "; " when there were several.
    pub fn summary(&self) -> String {
        if self.runs.is_empty() {
            return "by no recorded run".into();
        }
        self.runs
            .iter()
            .map(|r| {
                format!(
                    "{} episodes at {} in {:.1} s",
                    r.episodes,
                    r.describe(),
                    r.wall_s
                )
            })
            .collect::<Vec<_>>()
            .join("; ")
    }
}

/// The commit of this crate that the binary was built from, `-dirty` when
/// its row-defining files had changes (set by `build.rs`, from the crate's
/// own repository, whatever folder the binary runs in).
pub const BUILD_COMMIT: &str = env!("WTLN_BUILD_COMMIT");

/// The command line as it was invoked, quoted for a shell: `args` (the
/// program first) with the program as typed, relative to the current
/// folder when it lies inside it (`cargo run` runs `target/release/wtln`,
/// and is recorded so).
pub fn invoked_command(args: impl Iterator<Item = String>) -> String {
    let mut args = args;
    let program = args.next().unwrap_or_else(|| "wtln".into());
    let relative = std::env::current_dir().ok().and_then(|here| {
        Path::new(&program)
            .strip_prefix(here)
            .ok()
            .map(Path::to_path_buf)
    });
    let program = relative.map_or(program, |p| p.display().to_string());
    std::iter::once(program)
        .chain(args.map(|a| shell_quoted(&a)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// `arg` as a shell reads it back: as it is when it holds only plain
/// characters, else in single quotes.
fn shell_quoted(arg: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "_-./:=,+@%".contains(c);
    if !arg.is_empty() && arg.chars().all(plain) {
        arg.to_string()
    } else {
        format!("'{}'", arg.replace('\'', "'\\''"))
    }
}

/// This machine's CPU model as runs record it (`/proc/cpuinfo`'s model name).
pub fn cpu_model() -> String {
    fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_invoked_command_keeps_its_program_and_quotes_what_a_shell_would_split() {
        let args = [
            "/opt/bin/wtln",
            "table",
            "--out",
            "my results",
            "--planners",
            "mcts,greedy",
        ];
        assert_eq!(
            invoked_command(args.iter().map(|a| a.to_string())),
            "/opt/bin/wtln table --out 'my results' --planners mcts,greedy"
        );
        assert_eq!(shell_quoted("it's"), "'it'\\''s'");
    }

    #[test]
    fn a_wall_file_from_before_runs_were_recorded_reads_as_one_unknown_run() {
        let dir = tempfile::tempdir().unwrap();
        fs::write(
            dir.path().join(Provenance::FILE),
            r#"{"wall_s": 150.2, "episodes_run": 900, "threads": 2}"#,
        )
        .unwrap();
        let p = Provenance::read(dir.path()).unwrap();
        assert_eq!(p.runs.len(), 1);
        assert_eq!((p.episodes(), p.wall_s()), (900, 150.2));
        assert_eq!(p.runs[0].commit, "unknown");
        fs::write(dir.path().join(Provenance::FILE), "{\"runs\": 3}").unwrap();
        let e = Provenance::read(dir.path()).unwrap_err().to_string();
        assert!(e.contains("wall.json is not a record of runs"), "{e}");
    }
}
