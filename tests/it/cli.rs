//! End-to-end runs of the command line on small sweeps.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the binary from the repository root. Shared with the other test modules.
pub(crate) fn wtln<S: AsRef<std::ffi::OsStr> + std::fmt::Debug>(args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wtln"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("binary runs")
}

/// `wtln episode ARGS --json`: how the episode failed ("none" if it did
/// not) and the closest two robots came, m.
pub(crate) fn team_episode_outcome(args: &[&str]) -> (String, f64) {
    let args: Vec<&str> = ["episode"]
        .iter()
        .chain(args)
        .chain(&["--json"])
        .copied()
        .collect();
    let record: serde_json::Value = serde_json::from_str(&ok(&args)).unwrap();
    let apart = record["min_robot_clearance_m"].as_f64().unwrap();
    (record["failure"].as_str().unwrap().to_string(), apart)
}

/// Its stdout, asserting success.
pub(crate) fn ok<S: AsRef<std::ffi::OsStr> + std::fmt::Debug>(args: &[S]) -> String {
    let out = wtln(args);
    assert!(
        out.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Its stderr, asserting failure.
pub(crate) fn err<S: AsRef<std::ffi::OsStr> + std::fmt::Debug>(args: &[S]) -> String {
    let out = wtln(args);
    assert!(!out.status.success(), "{args:?} should fail");
    String::from_utf8(out.stderr).unwrap()
}

/// `table` on `maps` maps of each obstacle count in `obstacles` with
/// `planners`, into `out`.
pub(crate) fn table_args(maps: &str, obstacles: &str, planners: &str, out: &Path) -> Vec<String> {
    [
        "table",
        "--maps",
        maps,
        "--obstacles",
        obstacles,
        "--planners",
        planners,
        "--out",
    ]
    .iter()
    .map(|a| a.to_string())
    .chain([out.display().to_string()])
    .collect()
}

const RUNTIME_COLUMNS: [&str; 3] = ["runtime_mean_s", "runtime_max_s", "mpc_mean_s"];

/// episodes.csv with the runtime columns blanked.
fn rows_without_runtimes(dir: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(dir.join("episodes.csv")).unwrap();
    let header = r.headers().unwrap().clone();
    let skip: Vec<usize> = RUNTIME_COLUMNS
        .iter()
        .map(|c| header.iter().position(|h| h == *c).unwrap())
        .collect();
    r.records()
        .map(|row| {
            row.unwrap()
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    if skip.contains(&i) {
                        String::new()
                    } else {
                        v.to_string()
                    }
                })
                .collect()
        })
        .collect()
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn path(d: &tempfile::TempDir, name: &str) -> PathBuf {
    d.path().join(name)
}

#[test]
fn episode_json_is_reproducible_apart_from_runtimes() {
    let args = [
        "episode",
        "--planner",
        "random",
        "--obstacles",
        "2",
        "--map",
        "0",
        "--json",
    ];
    let strip = |s: String| {
        let mut v: serde_json::Value = serde_json::from_str(&s).unwrap();
        for c in RUNTIME_COLUMNS {
            v.as_object_mut().unwrap().remove(c);
        }
        v
    };
    let a = strip(ok(&args));
    assert_eq!(a, strip(ok(&args)));
    for key in [
        "planner",
        "obstacles",
        "map",
        "map_hash",
        "success",
        "failure",
        "reward",
        "completion_time_s",
        "sim_time_s",
        "policy_steps",
        "mpc_fallbacks",
        "entropy_ratio",
        "min_clearance_m",
        "path_length_m",
    ] {
        assert!(a.get(key).is_some(), "missing {key}");
    }
    assert!(a["min_clearance_m"].as_f64().unwrap() >= 0.0);
}

#[test]
fn table_writes_the_contract_files_and_ignores_thread_count() {
    let d = tmp();
    let (one, two) = (path(&d, "one"), path(&d, "two"));
    let common = [
        "table",
        "--maps",
        "2",
        "--obstacles",
        "1",
        "--planners",
        "greedy,random",
    ];
    ok(&[
        &common[..],
        &["--out", one.to_str().unwrap(), "--threads", "1"],
    ]
    .concat());
    ok(&[
        &common[..],
        &["--out", two.to_str().unwrap(), "--threads", "2"],
    ]
    .concat());
    let header = std::fs::read_to_string(one.join("episodes.csv"))
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string();
    assert_eq!(
        header,
        "planner,robots,obstacles,map,map_hash,success,failure,reward,completion_time_s,sim_time_s,policy_steps,runtime_mean_s,runtime_max_s,mpc_mean_s,mpc_iterations_mean,mpc_fallbacks,entropy_ratio,min_clearance_m,min_robot_clearance_m,path_length_m,robot_path_lengths_m,coverage_90_s,coverage_99_s,coverage_curve,entropy_curve,coverage_90_path_m,coverage_99_path_m,robot_coverage"
    );
    let summary = std::fs::read_to_string(one.join("summary.csv")).unwrap();
    assert!(summary.starts_with("planner,robots,obstacles,episodes,reward_mean,reward_std,reward_ci95,failure_pct,completion_time_mean_s,runtime_mean_s,runtime_p95_s"));
    assert_eq!(summary.lines().count(), 3);
    let rows = rows_without_runtimes(&one);
    assert_eq!(rows.len(), 4);
    assert_eq!(rows, rows_without_runtimes(&two));
    // Both planners ran on the same maps.
    assert_eq!(rows[0][4], rows[1][4]);
    let table = std::fs::read_to_string(one.join("table.md")).unwrap();
    assert!(table.contains("| greedy |") && table.contains("(18.98 ± 2.25)"));
    assert!(
        table.contains("Reward and restricted completion time against compute"),
        "{table}"
    );
    assert!(
        table.contains("restricted completion s n=1") && table.contains("Wilson"),
        "{table}"
    );
    for f in [
        "reward",
        "failure",
        "completion_time",
        "runtime",
        "compute",
        "trajectory_greedy_n1_map0",
    ] {
        for ext in ["png", "svg"] {
            let p = one.join("plots").join(format!("{f}.{ext}"));
            assert!(
                std::fs::metadata(&p).map(|m| m.len() > 0).unwrap_or(false),
                "{} missing",
                p.display()
            );
        }
    }
}

#[test]
fn interrupted_sweep_resumes_to_the_same_rows() {
    let d = tmp();
    let (whole, cut) = (path(&d, "whole"), path(&d, "cut"));
    let args = |out: &Path| -> Vec<String> {
        [
            "table",
            "--maps",
            "3",
            "--obstacles",
            "1",
            "--planners",
            "greedy,random",
            "--out",
            out.to_str().unwrap(),
        ]
        .map(String::from)
        .to_vec()
    };
    let run = |out: &Path| ok(&args(out).iter().map(String::as_str).collect::<Vec<_>>());
    run(&whole);
    // A crash after two rows and half of a third.
    std::fs::create_dir_all(&cut).unwrap();
    std::fs::copy(whole.join("sweep.json"), cut.join("sweep.json")).unwrap();
    let text = std::fs::read_to_string(whole.join("episodes.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let partial = format!(
        "{}\n{}\n{}\n{}",
        lines[0],
        lines[1],
        lines[2],
        &lines[3][..lines[3].len() / 2]
    );
    std::fs::write(cut.join("episodes.csv"), partial).unwrap();
    run(&cut);
    assert_eq!(rows_without_runtimes(&whole), rows_without_runtimes(&cut));
}

/// The README's main command resumes the committed reference run: a change
/// to a planner's config or weights without a rerun of `results/` would
/// make it refuse the folder instead.
#[cfg(feature = "learned")]
#[test]
fn committed_results_belong_to_the_committed_planners() {
    let d = tmp();
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
    for f in ["sweep.json", "episodes.csv"] {
        std::fs::copy(committed.join(f), d.path().join(f)).unwrap();
    }
    ok(&["table", "--out", d.path().to_str().unwrap()]);
    assert_eq!(
        rows_without_runtimes(&committed),
        rows_without_runtimes(d.path())
    );
}

#[test]
fn shards_merge_into_the_unsharded_sweep() {
    let d = tmp();
    let (whole, a, b, merged) = (
        path(&d, "whole"),
        path(&d, "a"),
        path(&d, "b"),
        path(&d, "merged"),
    );
    let common = [
        "table",
        "--maps",
        "3",
        "--obstacles",
        "1,2",
        "--planners",
        "random",
    ];
    ok(&[&common[..], &["--out", whole.to_str().unwrap()]].concat());
    ok(&[
        &common[..],
        &["--out", a.to_str().unwrap(), "--shard", "1/2"],
    ]
    .concat());
    ok(&[
        &common[..],
        &["--out", b.to_str().unwrap(), "--shard", "2/2"],
    ]
    .concat());
    assert!(err(&[
        "merge",
        a.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap()
    ])
    .contains("finish every shard"));
    ok(&[
        "merge",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(
        rows_without_runtimes(&whole),
        rows_without_runtimes(&merged)
    );
    assert!(merged.join("table.md").exists() && merged.join("plots/reward.png").exists());
}

#[test]
fn bad_input_gets_clear_errors() {
    let d = tmp();
    let scenario = path(&d, "bad.toml");
    std::fs::write(&scenario, "name = \"x\"\nseed = 1\nmaps_per_count = 2\nobstacle_counts = [1]\n[episode]\ncoverage_beta = 1.5\n").unwrap();
    let e = err(&[
        "table",
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        path(&d, "o").to_str().unwrap(),
    ]);
    assert!(
        e.contains("bad.toml") && e.contains("episode.coverage_beta") && e.contains("[0, 1)"),
        "{e}"
    );
    std::fs::write(&scenario, "name = \"x\"\nseed = 1\nmaps_per_count = 2\nobstacle_counts = [1]\n[sensor]\nrange_metres = 3.0\n").unwrap();
    let e = err(&[
        "episode",
        "--planner",
        "random",
        "--scenario",
        scenario.to_str().unwrap(),
    ]);
    assert!(e.contains("bad.toml") && e.contains("range_metres"), "{e}");
    std::fs::write(
        &scenario,
        "name = \"x\"\nseed = \"many\"\nmaps_per_count = 2\nobstacle_counts = [1]\n",
    )
    .unwrap();
    let e = err(&[
        "episode",
        "--planner",
        "random",
        "--scenario",
        scenario.to_str().unwrap(),
    ]);
    assert!(
        e.contains("bad.toml") && e.contains("seed") && e.contains("invalid type"),
        "{e}"
    );
    let out = path(&d, "r");
    ok(&table_args("1", "1", "random", &out));
    let e = err(&table_args("2", "1", "random", &out));
    assert!(
        e.contains("different sweep") && e.contains("1 vs 2 maps"),
        "{e}"
    );
    let e = err(&["episode", "--planner", "nope"]);
    assert!(e.contains("unknown planner `nope`"), "{e}");
    let e = err(&[
        "episode",
        "--planner",
        "random",
        "--map-file",
        "scenarios/maps/missing.toml",
    ]);
    assert!(e.contains("missing.toml"), "{e}");
}

#[test]
fn render_draws_a_map_file() {
    let d = tmp();
    let out = path(&d, "room.png");
    ok(&[
        "render",
        "--planner",
        "greedy",
        "--map-file",
        "scenarios/maps/room_with_door.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(std::fs::metadata(&out).unwrap().len() > 1000);
    assert!(out.with_extension("svg").exists());
}

/// Frames of a GIF, decoded; panics on an invalid file.
fn gif_frames(path: &Path) -> (u16, u16, usize) {
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options
        .read_info(std::fs::File::open(path).unwrap())
        .unwrap();
    let mut frames = 0;
    while decoder.read_next_frame().unwrap().is_some() {
        frames += 1;
    }
    (decoder.width(), decoder.height(), frames)
}

#[test]
fn render_animates_one_frame_per_policy_step() {
    let d = tmp();
    let gif = path(&d, "room.gif");
    let map = ["--map-file", "scenarios/maps/room_with_door.toml"];
    ok(&[
        &[
            "render",
            "--planner",
            "greedy",
            "--animate",
            gif.to_str().unwrap(),
        ][..],
        &map,
    ]
    .concat());
    let record: serde_json::Value = serde_json::from_str(&ok(&[
        &["episode", "--planner", "greedy", "--json"][..],
        &map,
    ]
    .concat()))
    .unwrap();
    let steps = record["policy_steps"].as_u64().unwrap() as usize;
    assert!(steps > 20);
    let (w, h, frames) = gif_frames(&gif);
    assert_eq!((w, h, frames), (480, 480, steps));
    let bytes = std::fs::metadata(&gif).unwrap().len();
    // A few MB at most for a whole 128 s episode (256 frames).
    assert!(bytes < 3_000_000 * steps as u64 / 256, "{bytes} bytes");
    assert!(err(&["render", "--planner", "greedy"]).contains("--out"));
}

#[test]
fn sweeps_that_would_run_nothing_or_twice_are_refused() {
    let d = tmp();
    let out = path(&d, "o");
    let out = out.to_str().unwrap();
    for (args, expected) in [
        (vec!["--maps", "0"], "--maps 0 would run no episode"),
        (
            vec!["--planners", ""],
            "--planners needs a comma-separated list",
        ),
        (
            vec!["--planners", "greedy,greedy"],
            "planner `greedy` is listed twice",
        ),
        (
            vec!["--obstacles", "2,2"],
            "obstacle count 2 is listed twice",
        ),
    ] {
        let mut all = vec!["table", "--out", out];
        all.extend(args);
        let e = err(&all);
        assert!(e.contains(expected), "{all:?}: {e}");
    }
    assert!(!Path::new(out).exists(), "a refused sweep writes nothing");
    // A missing file's OS error is said once.
    let e = err(&[
        "table",
        "--scenario",
        "scenarios/missing.toml",
        "--out",
        out,
    ]);
    assert!(e.contains("scenarios/missing.toml"), "{e}");
    assert_eq!(e.matches("os error 2").count(), 1, "{e}");
}

#[test]
fn episode_prints_a_human_summary() {
    let text = ok(&[
        "episode",
        "--planner",
        "greedy",
        "--obstacles",
        "1",
        "--map",
        "2",
    ]);
    assert!(
        text.starts_with("greedy on random map 2 with 1 obstacles"),
        "{text}"
    );
    for line in [
        "outcome:",
        "reward:",
        "entropy left:",
        "path length:",
        "min clearance:",
        "recommender:",
        "controller:",
    ] {
        assert!(text.contains(line), "{line} missing in\n{text}");
    }
    assert!(
        !text.contains("Some(") && !text.contains("EpisodeRecord"),
        "{text}"
    );
}

/// Every file under `dir` with its bytes, in path order; the writer's lock
/// file aside, which names its latest holder.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if !p.ends_with(wtln::sweep::LOCK) {
                out.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_finished_sweep_says_so_and_rewrites_nothing() {
    let d = tmp();
    let out = path(&d, "o");
    let args = table_args("1", "1", "random,greedy", &out);
    let first = ok(&args);
    let before = snapshot(&out);
    assert!(before.len() > 5);
    let again = wtln(&args);
    assert!(again.status.success());
    let stderr = String::from_utf8(again.stderr).unwrap();
    assert!(
        stderr.contains("all 2 episodes are already in") && stderr.contains("nothing to run"),
        "{stderr}"
    );
    assert_eq!(String::from_utf8(again.stdout).unwrap(), first);
    assert_eq!(snapshot(&out), before, "a finished sweep's files changed");
    // It names the run that made the episodes, as the table does.
    let wall: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("wall.json")).unwrap()).unwrap();
    let commit = wall["runs"][0]["commit"].as_str().unwrap();
    assert_eq!(wall["runs"].as_array().unwrap().len(), 1);
    assert!(
        stderr.contains(&format!("2 episodes at commit {commit} on")),
        "{stderr}"
    );
    assert!(
        stderr.contains("--rerun") && stderr.contains("--out DIR"),
        "{stderr}"
    );
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(table.contains(&format!("| {commit} | ")), "{table}");
    // --rerun starts over: one run again, the same rows.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    ok(&[&args[..], &["--rerun".to_string()]].concat());
    let wall: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("wall.json")).unwrap()).unwrap();
    assert_eq!(wall["runs"].as_array().unwrap().len(), 1);
    assert_eq!(wall["runs"][0]["episodes"], 2);
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
}

#[test]
fn a_resumed_sweep_lists_every_run_that_made_it() {
    let d = tmp();
    let (whole, cut) = (path(&d, "whole"), path(&d, "cut"));
    let args = |out: &Path| {
        ok(&[
            "table",
            "--maps",
            "2",
            "--obstacles",
            "1",
            "--planners",
            "greedy,random",
            "--threads",
            "2",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    args(&whole);
    // The first run, elsewhere, made one row before it stopped.
    std::fs::create_dir_all(&cut).unwrap();
    std::fs::copy(whole.join("sweep.json"), cut.join("sweep.json")).unwrap();
    let text = std::fs::read_to_string(whole.join("episodes.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    std::fs::write(
        cut.join("episodes.csv"),
        format!("{}\n{}\n", lines[0], lines[1]),
    )
    .unwrap();
    std::fs::write(
        cut.join("wall.json"),
        r#"{"runs": [{"commit": "abc1234", "cpu": "Old CPU", "threads": 1, "command": "cargo run --release -- table", "episodes": 1, "wall_s": 0.5}]}"#,
    )
    .unwrap();
    args(&cut);
    let table = std::fs::read_to_string(cut.join("table.md")).unwrap();
    assert!(
        table.contains("| abc1234 | Old CPU | 1 | 1 | 0.5 |"),
        "{table}"
    );
    // The old run and this one, recorded as the binary was invoked.
    assert_eq!(
        table.lines().filter(|l| l.contains("| `cargo run")).count(),
        1,
        "{table}"
    );
    let binary = Path::new(env!("CARGO_BIN_EXE_wtln"));
    let invoked = binary
        .strip_prefix(env!("CARGO_MANIFEST_DIR"))
        .unwrap_or(binary)
        .display()
        .to_string();
    let this_run = format!("| `{invoked} table");
    assert_eq!(
        table.lines().filter(|l| l.contains(&this_run)).count(),
        1,
        "{table}"
    );
    assert!(
        table.contains(" | 2 | 3 | "),
        "the second run made 3 episodes: {table}"
    );
}

#[test]
fn verify_reruns_stored_episodes_and_names_a_changed_field() {
    let d = tmp();
    let out = path(&d, "o");
    ok(&table_args("1", "1,2", "greedy,random", &out));
    let dir = out.to_str().unwrap();
    let passed = ok(&["verify", dir, "--episodes", "4"]);
    assert_eq!(
        passed.lines().filter(|l| l.contains("same")).count(),
        4,
        "{passed}"
    );
    assert!(passed.contains("every field matches"), "{passed}");
    // Alter one stored row's path length.
    let text = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    let mut rows: Vec<Vec<String>> = text
        .lines()
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    let col = rows[0].iter().position(|h| h == "path_length_m").unwrap();
    rows[2][col] = "1.5".into();
    let altered: String = rows.iter().map(|r| r.join(",") + "\n").collect();
    std::fs::write(out.join("episodes.csv"), altered).unwrap();
    let out = wtln(&["verify", dir, "--episodes", "4"]);
    assert!(!out.status.success());
    let stdout = String::from_utf8(out.stdout).unwrap();
    let stderr = String::from_utf8(out.stderr).unwrap();
    let differs: Vec<&str> = stdout.lines().filter(|l| l.contains("DIFFERS")).collect();
    assert_eq!(differs.len(), 1, "{stdout}");
    assert!(
        differs[0].contains("path_length_m: stored 1.5, rerun "),
        "{stdout}"
    );
    assert!(stderr.contains("1 of 4 rerun episodes differ"), "{stderr}");
    assert!(!stderr.contains("Only learned-policy rows"), "{stderr}");
    assert!(err(&["verify", dir, "--planners", "mcts"]).contains("not in the sweep"));
    assert!(err(&["verify", d.path().to_str().unwrap()]).contains("not a results folder"));
}

/// How the learned rows of a results folder were checked.
#[cfg(feature = "learned")]
#[derive(Debug, PartialEq)]
enum LearnedCheck {
    /// Rerun here; every field matched.
    Verified,
    /// Not rerun: "skipped: other CPU (here vs there)".
    Skipped(String),
}

/// Reruns `episodes` learned rows of `dir` and requires every field to
/// match, where this CPU is the one every run of the folder's `wall.json`
/// was made on. Learned rows go through libtorch's CPU kernels, whose
/// rounding depends on the processor, so on another CPU they are skipped,
/// and the skip is printed.
#[cfg(feature = "learned")]
fn verify_learned_rows(dir: &Path, episodes: &str) -> LearnedCheck {
    let here = wtln::provenance::cpu_model();
    let made_on: std::collections::BTreeSet<String> = wtln::provenance::Provenance::read(dir)
        .unwrap()
        .runs
        .into_iter()
        .map(|r| r.cpu)
        .collect();
    assert!(
        !made_on.is_empty(),
        "{}: wall.json names no run",
        dir.display()
    );
    if made_on.iter().any(|cpu| *cpu != here) {
        let there: Vec<String> = made_on.into_iter().collect();
        let note = format!("skipped: other CPU ({here} vs {})", there.join(", "));
        // Straight to stderr, not `eprintln!`: the test harness swallows the
        // macros' output of a passing test, and the skip must be seen.
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "learned rows of {}: {note}; only mcts and greedy rows were checked",
            dir.display()
        );
        return LearnedCheck::Skipped(note);
    }
    let learned = ok(&[
        "verify",
        dir.to_str().unwrap(),
        "--episodes",
        episodes,
        "--planners",
        "learned",
        "--seed",
        "1",
    ]);
    assert!(learned.contains("every field matches"), "{learned}");
    LearnedCheck::Verified
}

/// The committed table reproduces here: a draw of its non-learned rows
/// matches exactly on any machine; its learned rows are checked exactly
/// where the CPU is the one that made `results/`, and skipped, saying so,
/// elsewhere.
#[cfg(feature = "learned")]
#[test]
fn the_committed_results_verify() {
    let mcts_greedy = ok(&[
        "verify",
        "results",
        "--episodes",
        "6",
        "--planners",
        "mcts,greedy",
    ]);
    assert!(mcts_greedy.contains("every field matches"), "{mcts_greedy}");
    let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
    verify_learned_rows(&results, "3");
}

/// The learned check is real on the CPU that made the rows, and a skip,
/// naming both CPUs, on any other.
#[cfg(feature = "learned")]
#[test]
fn learned_rows_are_checked_on_their_own_cpu_and_skipped_on_another() {
    let d = tmp();
    let out = path(&d, "o");
    ok(&table_args("1", "1", "learned", &out));
    assert_eq!(verify_learned_rows(&out, "1"), LearnedCheck::Verified);
    let wall = out.join("wall.json");
    let mut runs: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&wall).unwrap()).unwrap();
    runs["runs"][0]["cpu"] = "Another CPU".into();
    std::fs::write(&wall, runs.to_string()).unwrap();
    assert_eq!(
        verify_learned_rows(&out, "1"),
        LearnedCheck::Skipped(format!(
            "skipped: other CPU ({} vs Another CPU)",
            wtln::provenance::cpu_model()
        ))
    );
}

#[test]
fn a_row_whose_success_and_failure_disagree_is_refused_naming_it() {
    let d = tmp();
    let out = path(&d, "o");
    let args = table_args("1", "1", "greedy,random", &out);
    ok(&args);
    let csv_path = out.join("episodes.csv");
    let text = std::fs::read_to_string(&csv_path).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let (s, f) = (
        header.iter().position(|h| *h == "success").unwrap(),
        header.iter().position(|h| *h == "failure").unwrap(),
    );
    let mut cells: Vec<String> = lines[1].split(',').map(String::from).collect();
    cells[s] = "true".into();
    cells[f] = "collision".into();
    lines[1] = cells.join(",");
    std::fs::write(&csv_path, lines.join("\n") + "\n").unwrap();
    let e = err(&args);
    assert!(
        e.contains("episodes.csv: row 2 is malformed")
            && e.contains("success true disagrees with failure collision"),
        "{e}"
    );
}

/// A row with settings over a planner's file runs that planner with them,
/// on the planner's seeds: at the file's own values it is the planner's
/// row under another name, at other values another row; bad settings are
/// refused naming the key.
#[test]
fn planner_settings_are_overridden_per_row() {
    let d = tmp();
    let out = path(&d, "rows");
    ok(&table_args(
        "2",
        "1",
        "mcts,mcts:iterations=100,mcts:iterations=5:rollouts=1",
        &out,
    ));
    let rows = rows_without_runtimes(&out);
    let of = |name: &str| -> Vec<Vec<String>> {
        rows.iter()
            .filter(|r| r[0] == name)
            .map(|r| r[1..].to_vec())
            .collect()
    };
    assert_eq!(of("mcts").len(), 2);
    assert_eq!(
        of("mcts"),
        of("mcts:iterations=100"),
        "the file's own value"
    );
    assert_ne!(of("mcts"), of("mcts:iterations=5:rollouts=1"));
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(
        table.contains("| mcts:iterations=5:rollouts=1 |"),
        "{table}"
    );

    for (row, says) in [
        ("mcts:iteratoins=5", "unknown field `iteratoins`"),
        ("mcts:iterations=0", "key `iterations`"),
        ("mcts:iterations", "KEY=VALUE"),
        ("random:speed=1", "no settings to override"),
        ("nothing:iterations=1", "none of"),
    ] {
        let e = err(&table_args("1", "1", row, &path(&d, "bad")));
        assert!(e.contains(says), "{row}: {e}");
    }
    assert!(!path(&d, "bad").join("episodes.csv").exists());
}

/// `--include DIR` reports rows made elsewhere beside the sweep's own,
/// paired on the same maps, and refuses rows that are not complete runs
/// on this sweep's maps or that reuse one of its planners' names.
#[test]
fn included_rows_are_reported_beside_the_sweep_and_checked() {
    let d = tmp();
    let made = path(&d, "made");
    ok(&table_args("2", "1,2", "mcts", &made));
    let text = std::fs::read_to_string(made.join("episodes.csv")).unwrap();
    let write = |name: &str, body: &str| {
        let dir = path(&d, name);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("episodes.csv"), body).unwrap();
        dir.display().to_string()
    };
    let renamed = text.replace("\nmcts,", "\nelsewhere,");
    let good = write("good", &renamed);
    let out = path(&d, "out");
    let mut args = table_args("2", "1,2", "greedy,mcts", &out);
    args.extend(["--include".to_string(), good.clone()]);
    let table = ok(&args);
    assert!(table.contains("| elsewhere † |"), "{table}");
    assert!(
        table.contains("| elsewhere | +0.00 ± 0.00 | +0.00 ± 0.00 |"),
        "{table}"
    );
    // A rerun with the same include rewrites the report from the same rows.
    assert_eq!(ok(&args), table);

    let short: String = renamed.lines().take(3).map(|l| format!("{l}\n")).collect();
    for (name, body, says) in [
        ("short", short, "include complete runs only"),
        ("clash", text.clone(), "is a planner of this sweep"),
    ] {
        let mut args = table_args("2", "1,2", "greedy,mcts", &path(&d, "bad"));
        args.extend(["--include".to_string(), write(name, &body)]);
        let e = err(&args);
        assert!(
            e.contains(says) && e.contains("episodes.csv"),
            "{name}: {e}"
        );
    }
    let mut none = table_args("2", "1,2", "greedy", &path(&d, "none"));
    none.extend([
        "--include".to_string(),
        path(&d, "nowhere").display().to_string(),
    ]);
    assert!(err(&none).contains("no episodes.csv"));
}

/// The commit that `wall.json` records is this crate's, taken when the
/// binary was built, wherever it runs: inside another git repository
/// (whose HEAD it must not take) or in a folder outside any repository.
/// The command is recorded as invoked.
#[test]
fn a_sweep_records_the_commit_of_this_crate_wherever_it_runs() {
    let crate_head = Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    let other = tempfile::tempdir().unwrap();
    let git = |args: &[&str]| {
        let status = Command::new("git")
            .args([
                "-c",
                "user.name=t",
                "-c",
                "user.email=t@t",
                "-c",
                "commit.gpgsign=false",
            ])
            .args(args)
            .current_dir(other.path())
            .output()
            .unwrap();
        assert!(status.status.success(), "git {args:?}");
        String::from_utf8_lossy(&status.stdout).trim().to_string()
    };
    git(&["init", "-q"]);
    git(&["commit", "-q", "--allow-empty", "-m", "another project"]);
    let others_head = git(&["rev-parse", "--short", "HEAD"]);
    let plain = tempfile::tempdir().unwrap();
    for here in [other.path(), plain.path()] {
        let args = [
            "table",
            "--maps",
            "1",
            "--obstacles",
            "1",
            "--planners",
            "greedy",
            "--out",
            "out",
        ];
        let out = Command::new(env!("CARGO_BIN_EXE_wtln"))
            .args(args)
            .current_dir(here)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let wall: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(here.join("out/wall.json")).unwrap())
                .unwrap();
        let run = &wall["runs"][0];
        let commit = run["commit"].as_str().unwrap();
        assert_eq!(commit, wtln::provenance::BUILD_COMMIT);
        assert!(
            !commit.starts_with(&others_head),
            "{commit} is the other repository's"
        );
        if let Some(head) = &crate_head {
            assert!(
                commit.starts_with(head.as_str()),
                "{commit} is not this crate's {head}"
            );
        }
        assert_eq!(
            run["command"].as_str().unwrap(),
            format!("{} {}", env!("CARGO_BIN_EXE_wtln"), args.join(" "))
        );
    }
}

/// A sweep killed mid-run is on record with the rows it wrote (all but at
/// most the one it was writing when killed): the run is recorded in
/// `wall.json` before its first episode and after each.
#[test]
fn a_killed_sweep_is_credited_with_the_rows_it_wrote() {
    let d = tmp();
    let out = path(&d, "killed");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_wtln"))
        .args([
            "table",
            "--maps",
            "50",
            "--obstacles",
            "1",
            "--planners",
            "greedy",
        ])
        .args(["--threads", "1", "--out", out.to_str().unwrap()])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let rows = || {
        std::fs::read_to_string(out.join("episodes.csv"))
            .map_or(0, |t| t.lines().count().saturating_sub(1))
    };
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while rows() < 3 && std::time::Instant::now() < deadline {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let written = wtln::sweep::read_episodes(&out).unwrap().len();
    assert!((3..50).contains(&written), "{written} rows");
    let runs = wtln::provenance::Provenance::read(&out).unwrap().runs;
    assert_eq!(runs.len(), 1);
    assert!(
        runs[0].episodes + 1 >= written && runs[0].episodes <= written,
        "credited {} of {written} rows",
        runs[0].episodes
    );
    assert!(runs[0].wall_s > 0.0 && runs[0].command.contains("table"));
}
