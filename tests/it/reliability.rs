//! A results folder under stress: two writers, duplicated or overlapping
//! rows, a full disk.

use std::path::{Path, PathBuf};
use std::process::Command;

use wtln::sweep::{WriterLock, EPISODES};

use crate::cli::{err, ok, table_args, wtln};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `table` of greedy on `maps` maps with one obstacle into `out`, plus `extra`.
fn table<'a>(maps: &'a str, out: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        "table",
        "--maps",
        maps,
        "--obstacles",
        "1",
        "--planners",
        "greedy",
        "--out",
        s(out),
    ];
    args.extend_from_slice(extra);
    args
}

fn rows(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join(EPISODES))
        .unwrap()
        .lines()
        .map(String::from)
        .collect()
}

/// The rows with the runtime columns blanked.
fn rows_without_runtimes(dir: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(dir.join(EPISODES)).unwrap();
    let header = r.headers().unwrap().clone();
    r.records()
        .map(|row| {
            row.unwrap()
                .iter()
                .zip(header.iter())
                .map(|(v, h)| {
                    if wtln::episode::WALL_TIME_FIELDS.contains(&h) {
                        String::new()
                    } else {
                        v.to_string()
                    }
                })
                .collect()
        })
        .collect()
}

#[test]
fn a_second_writer_is_refused_naming_the_first_and_readers_go_on() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    ok(&table("2", &out, &[]));
    let before = rows(&out);
    let lock = WriterLock::acquire(&out, "wtln table (held by the test)").unwrap();
    let me = format!("process {}", std::process::id());
    for args in [
        table("2", &out, &[]),
        table("2", &out, &["--rerun"]),
        table("3", &out, &[]),
        vec!["merge", s(&out), "--out", s(&out)],
    ] {
        let e = err(&args);
        assert!(
            e.contains("is being written by") && e.contains(&me) && e.contains("held by the test"),
            "{args:?}: {e}"
        );
    }
    assert_eq!(rows(&out), before, "a refused writer touched the rows");
    // A reader works beside the writer.
    let checked = ok(&["verify", s(&out), "--episodes", "1"]);
    assert!(checked.contains("every field matches"), "{checked}");
    drop(lock);
    ok(&table("2", &out, &["--rerun"]));
    assert_eq!(rows(&out).len(), before.len());
}

#[test]
fn a_folder_with_a_row_twice_is_refused_naming_both_rows() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    ok(&table("2", &out, &[]));
    let mut lines = rows(&out);
    lines.push(lines[1].clone());
    std::fs::write(out.join(EPISODES), lines.join("\n") + "\n").unwrap();
    let want = "rows 2 and 4 are the same episode (planner greedy, 1 obstacles, map 0)";
    let e = err(&["verify", s(&out), "--episodes", "1"]);
    assert!(e.contains(want), "{e}");
    let e = err(&table("2", &out, &[]));
    assert!(e.contains(want), "{e}");
}

#[test]
fn merge_takes_overlapping_shards_only_when_they_agree() {
    let d = tempfile::tempdir().unwrap();
    let dir = |name: &str| -> PathBuf { d.path().join(name) };
    let (a, b, merged) = (dir("a"), dir("b"), dir("merged"));
    ok(&table("4", &a, &["--shard", "1/2"]));
    ok(&table("4", &b, &["--shard", "2/2"]));
    // The same shard twice agrees with itself, runtime columns aside.
    let again = dir("a_again");
    ok(&table("4", &again, &["--shard", "1/2"]));
    ok(&["merge", s(&a), s(&b), s(&again), "--out", s(&merged)]);
    assert_eq!(rows(&merged).len(), 5);
    // A shard whose row of an episode differs is refused, naming both folders and the field.
    let text = std::fs::read_to_string(again.join(EPISODES)).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let reward = header.iter().position(|h| *h == "reward").unwrap();
    let mut cells: Vec<String> = lines[1].split(',').map(String::from).collect();
    cells[reward] = "-1.5".into();
    lines[1] = cells.join(",");
    std::fs::write(again.join(EPISODES), lines.join("\n") + "\n").unwrap();
    let e = err(&["merge", s(&a), s(&b), s(&again), "--out", s(&dir("m2"))]);
    assert!(
        e.contains(s(&a))
            && e.contains(s(&again))
            && e.contains("both hold episode planner greedy, 1 obstacles, map 0")
            && e.contains("reward"),
        "{e}"
    );
}

/// A small filesystem for the sweep's output: a tmpfs where this process
/// may mount one (root), unmounted when dropped.
struct Tmpfs {
    dir: PathBuf,
}

impl Tmpfs {
    fn mount(dir: PathBuf, bytes: u64) -> Option<Self> {
        std::fs::create_dir_all(&dir).unwrap();
        let mounted = Command::new("mount")
            .args([
                "-t",
                "tmpfs",
                "-o",
                &format!("size={bytes}"),
                "tmpfs",
                s(&dir),
            ])
            .output()
            .is_ok_and(|o| o.status.success());
        mounted.then_some(Self { dir })
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.dir).status();
    }
}

/// A sweep that runs out of disk stops with an error that says so, keeps
/// whole rows only, and completes on a resume once there is room: on a
/// tmpfs filled up but for a few rows where the test may mount one;
/// elsewhere with a file-size limit (RLIMIT_FSIZE) on the sweep's process,
/// which fails its writes the same way.
#[test]
fn a_full_disk_stops_the_sweep_cleanly_and_the_resume_completes_it() {
    let d = tempfile::tempdir().unwrap();
    let reference = d.path().join("reference");
    ok(&table("30", &reference, &[]));
    let mount_point = d.path().join("disk");
    let disk = Tmpfs::mount(mount_point.clone(), 1 << 20);
    let out = mount_point.join("o");
    let args = table("30", &out, &[]);
    let failed = match &disk {
        Some(_) => {
            // Fill the disk but for a page each for the lock and the
            // manifest, two for the run's record and its rewrite, and one
            // for the rows (about 22 of the 30).
            let filler = mount_point.join("filler");
            let room = 20 * 1024;
            let free = fs4::available_space(&mount_point).unwrap();
            std::fs::write(&filler, vec![0u8; (free - room) as usize]).unwrap();
            let failed = wtln(&args);
            std::fs::remove_file(&filler).unwrap();
            failed
        }
        None => {
            // 4 blocks of 1 KiB: the manifest and a few rows.
            let script = r#"ulimit -f 4 && trap "" XFSZ && exec "$0" "$@""#;
            Command::new("bash")
                .arg("-c")
                .arg(script)
                .arg(env!("CARGO_BIN_EXE_wtln"))
                .args(&args)
                .current_dir(env!("CARGO_MANIFEST_DIR"))
                .output()
                .unwrap()
        }
    };
    let e = String::from_utf8_lossy(&failed.stderr);
    assert!(!failed.status.success(), "the sweep should fail: {e}");
    assert!(
        e.contains("cannot append to")
            && (e.contains("No space left on device") || e.contains("File too large"))
            && e.contains("rerun the same command to resume"),
        "{e}"
    );
    let text = std::fs::read_to_string(out.join(EPISODES)).unwrap();
    assert!(text.ends_with('\n'), "a partial row was left: {text:?}");
    let kept = rows_without_runtimes(&out);
    assert!(
        !kept.is_empty() && kept.len() < 30,
        "{} rows kept",
        kept.len()
    );
    assert!(!out.join("table.md").exists());
    // Room again: the same command finishes the sweep, with the rows a
    // sweep elsewhere made.
    if let Some(disk) = &disk {
        let grown = Command::new("mount")
            .args(["-o", "remount,size=64m", s(&disk.dir)])
            .status()
            .unwrap();
        assert!(grown.success());
    }
    ok(&args);
    assert_eq!(
        rows_without_runtimes(&out),
        rows_without_runtimes(&reference)
    );
    assert!(out.join("table.md").exists());
}

/// A policy file that libtorch cannot read gets libtorch's message, not its
/// C++ stack, and leaves no manifest behind.
#[cfg(feature = "learned")]
#[test]
fn a_corrupt_policy_file_gets_a_short_error() {
    let d = tempfile::tempdir().unwrap();
    let bad = d.path().join("bad.pt");
    // A zip header and no archive: what a cut-off download looks like.
    std::fs::write(&bad, b"PK\x03\x04 not a TorchScript archive").unwrap();
    let out = d.path().join("o");
    let mine = format!("mine={}", s(&bad));
    let e = err(&table_args("1", "1", &mine, &out));
    assert!(e.lines().count() <= 3, "{e}");
    assert!(
        e.contains(s(&bad)) && e.contains("not a loadable TorchScript module"),
        "{e}"
    );
    assert!(!e.contains("frame #"), "{e}");
    assert!(!out.join("sweep.json").exists());
}

/// The binary alone, copied elsewhere and run from another folder, finds
/// its default scenario, planner files and weights (built in), while the
/// user's relative paths stay relative to where it runs; its sweep's
/// fingerprints of the built-in files are those of the repository's.
#[test]
fn the_binary_runs_from_anywhere() {
    let d = tempfile::tempdir().unwrap();
    let (bin_dir, cwd, cache) = (
        d.path().join("bin"),
        d.path().join("elsewhere"),
        d.path().join("cache"),
    );
    for dir in [&bin_dir, &cwd, &cache] {
        std::fs::create_dir_all(dir).unwrap();
    }
    let bin = bin_dir.join("wtln");
    std::fs::copy(env!("CARGO_BIN_EXE_wtln"), &bin).unwrap();
    let run = |args: &[&str]| -> String {
        let out = Command::new(&bin)
            .args(args)
            .current_dir(&cwd)
            .env("XDG_CACHE_HOME", &cache)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{args:?} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let mut episodes = vec!["greedy"];
    if cfg!(feature = "learned") {
        episodes.push("learned");
    }
    for planner in episodes {
        let summary = run(&["episode", "--planner", planner, "--obstacles", "1"]);
        assert!(summary.contains("outcome:"), "{summary}");
    }
    // The user's own scenario file, relative to the working directory.
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(repo.join("scenarios/paper.toml"), cwd.join("mine.toml")).unwrap();
    run(&["episode", "--planner", "mcts", "--scenario", "mine.toml"]);
    let table = table_args("1", "1", "greedy,mcts", Path::new("out"));
    run(&table.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(cwd.join("out/table.md").exists());
    let fingerprints = |path: &Path| -> serde_json::Value {
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        m["planner_configs"].clone()
    };
    let ours = fingerprints(&cwd.join("out/sweep.json"));
    let committed = fingerprints(&repo.join("results/sweep.json"));
    for file in ["planners/greedy.toml", "planners/mcts.toml"] {
        assert_eq!(ours[file], committed[file], "{file}");
    }
}
