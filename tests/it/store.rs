//! The results store never loses, double-counts or misattributes rows:
//! `merge`, `--rerun`, `--include`, interrupted reports, hand-edited rows,
//! planner folders however their path is typed, and `render`'s paths.

use std::path::{Path, PathBuf};

use super::cli::{err, ok, table_args};

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

fn rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("episodes.csv"))
        .unwrap()
        .lines()
        .count()
        - 1
}

/// Two finished shards of a 3-map sweep of `random`, and a finished other sweep.
fn shards(d: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let (a, b, other) = (d.join("a"), d.join("b"), d.join("other"));
    for (dir, shard) in [(&a, "1/2"), (&b, "2/2")] {
        let mut args = table_args("3", "1,2", "random", dir);
        args.extend(["--shard".into(), shard.into()]);
        ok(&args);
    }
    ok(&table_args("2", "1", "random", &other));
    (a, b, other)
}

#[test]
fn merge_refuses_an_out_with_another_sweep_an_input_or_a_shard_given_twice() {
    let d = tmp();
    let (a, b, other) = shards(d.path());
    let before = rows(&other);
    let e = err(&["merge", &s(&a), &s(&b), "--out", &s(&other)]);
    assert!(
        e.contains("holds a different sweep") && e.contains("--replace"),
        "{e}"
    );
    assert_eq!(rows(&other), before, "the other sweep's rows are kept");
    let e = err(&["merge", &s(&a), &s(&b), "--out", &s(&a)]);
    assert!(e.contains("is one of the shards"), "{e}");
    let e = err(&[
        "merge",
        &s(&a),
        &s(&b),
        &s(&b),
        "--out",
        &s(&d.path().join("m")),
    ]);
    assert!(e.contains("given twice"), "{e}");
    let dotted = d.path().join(".").join("b");
    let e = err(&[
        "merge",
        &s(&a),
        &s(&b),
        &s(&dotted),
        "--out",
        &s(&d.path().join("m")),
    ]);
    assert!(e.contains("given twice"), "{e}");
    // Told to replace: the tool's files go, the user's stay.
    std::fs::write(other.join("plots/thesis_fig.png"), "mine").unwrap();
    ok(&["merge", &s(&a), &s(&b), "--out", &s(&other), "--replace"]);
    assert_eq!(rows(&other), 6);
    assert!(other.join("plots/thesis_fig.png").exists());
    let wall = std::fs::read_to_string(other.join("wall.json")).unwrap();
    assert_eq!(wall.matches("\"command\"").count(), 2, "{wall}");
}

#[test]
fn merge_refuses_shards_made_on_different_maps() {
    let d = tmp();
    let (a, b, _) = shards(d.path());
    let path = b.join("episodes.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    // Map 1 of one obstacle count in shard b, as if drawn by another build.
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let hash = lines[1].split(',').nth(4).unwrap().to_string();
    lines[1] = lines[1].replace(&hash, "0123456789abcdef");
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    let e = err(&["merge", &s(&a), &s(&b), "--out", &s(&d.path().join("m"))]);
    assert!(
        e.contains("map hash 0123456789abcdef") && e.contains(&s(&path)),
        "{e}"
    );
}

#[test]
fn rerun_replaces_only_the_tools_files() {
    let d = tmp();
    let out = d.path().join("r");
    ok(&table_args("1", "1", "random", &out));
    std::fs::write(out.join("plots/thesis_fig.png"), "mine").unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let mut args = table_args("1", "1", "random", &out);
    args.push("--rerun".into());
    ok(&args);
    assert!(out.join("plots/thesis_fig.png").exists() && out.join("notes.txt").exists());
    assert!(out.join("plots/reward.png").exists());
    // A folder that held no sweep: nothing of the user's goes either.
    let empty = d.path().join("e");
    std::fs::create_dir_all(empty.join("plots")).unwrap();
    std::fs::write(empty.join("plots/mine.png"), "mine").unwrap();
    let mut args = table_args("1", "1", "random", &empty);
    args.push("--rerun".into());
    ok(&args);
    assert!(empty.join("plots/mine.png").exists());
}

#[test]
fn included_rows_count_once_and_keep_their_source() {
    let d = tmp();
    let made = d.path().join("made");
    ok(&table_args("2", "1", "greedy", &made));
    let text = std::fs::read_to_string(made.join("episodes.csv")).unwrap();
    let lend = |name: &str| {
        let dir = d.path().join(name);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("episodes.csv"), &text).unwrap();
        s(&dir)
    };
    let (a, copy) = (lend("a"), lend("copy"));
    let out = d.path().join("out");
    let with = |includes: &[&str]| {
        let mut args = table_args("2", "1", "mcts", &out);
        for i in includes {
            args.extend(["--include".to_string(), i.to_string()]);
        }
        args
    };
    assert!(err(&with(&[&a, &a])).contains("twice"));
    let e = err(&with(&[&a, &copy]));
    assert!(e.contains("is in both") && e.contains("copy"), "{e}");
    // Rows of a shipped planner's name, made elsewhere: no figure of
    // today's planner stands beside them, and their source is on record.
    ok(&with(&[&a]));
    let plots: Vec<String> = std::fs::read_dir(out.join("plots"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        plots.iter().any(|p| p.starts_with("trajectory_mcts")),
        "{plots:?}"
    );
    assert!(!plots.iter().any(|p| p.contains("greedy")), "{plots:?}");
    let outputs = std::fs::read_to_string(out.join("outputs.json")).unwrap();
    assert!(
        outputs.contains(&a) && outputs.contains("\"greedy\": 2"),
        "{outputs}"
    );
}

#[test]
fn a_report_that_is_missing_or_cut_off_is_rebuilt_without_rerunning() {
    let d = tmp();
    let out = d.path().join("r");
    let args = table_args("1", "1", "random", &out);
    ok(&args);
    let rows_before = std::fs::read(out.join("episodes.csv")).unwrap();
    std::fs::remove_file(out.join("plots/reward.png")).unwrap();
    let run = super::cli::wtln(&args);
    let said = String::from_utf8_lossy(&run.stderr);
    assert!(
        run.status.success() && said.contains("rebuilding the report"),
        "{said}"
    );
    assert!(out.join("plots/reward.png").exists());
    assert_eq!(
        std::fs::read(out.join("episodes.csv")).unwrap(),
        rows_before
    );
    // A report killed while drawing is marked unfinished.
    let outputs = out.join("outputs.json");
    let text = std::fs::read_to_string(&outputs).unwrap();
    std::fs::write(
        &outputs,
        text.replace("\"complete\": true", "\"complete\": false"),
    )
    .unwrap();
    let said = String::from_utf8_lossy(&super::cli::wtln(&args).stderr).into_owned();
    assert!(
        said.contains("interrupted") && said.contains("rebuilding"),
        "{said}"
    );
    // Then it is current: nothing to run, nothing rewritten.
    let said = String::from_utf8_lossy(&super::cli::wtln(&args).stderr).into_owned();
    assert!(said.contains("nothing rewritten"), "{said}");
}

#[test]
fn rows_no_episode_makes_or_from_outside_the_sweep_are_refused_by_file_and_row() {
    let d = tmp();
    let out = d.path().join("r");
    let args = table_args("2", "1", "random", &out);
    ok(&args);
    let path = out.join("episodes.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut fields: Vec<String> = lines[2].split(',').map(String::from).collect();
    fields[7] = "NaN".into(); // reward
    let nan = format!("{}\n{}\n{}\n", lines[0], lines[1], fields.join(","));
    std::fs::write(&path, nan).unwrap();
    let e = err(&args);
    assert!(
        e.contains("episodes.csv") && e.contains("row 3") && e.contains("reward"),
        "{e}"
    );
    // A hand-added row for a map the sweep does not have.
    let mut stray: Vec<String> = lines[2].split(',').map(String::from).collect();
    stray[3] = "7".into(); // map
    std::fs::write(
        &path,
        format!("{}\n{}\n{}\n", lines[0], lines[1], stray.join(",")),
    )
    .unwrap();
    let e = err(&args);
    assert!(
        e.contains("episodes.csv") && e.contains("map 7") && e.contains("not one of this sweep's"),
        "{e}"
    );
}

#[test]
fn verify_reports_a_cut_off_last_row() {
    let d = tmp();
    let out = d.path().join("r");
    ok(&table_args("1", "1", "random", &out));
    let path = out.join("episodes.csv");
    let mut text = std::fs::read_to_string(&path).unwrap();
    text.push_str("random,1,1,0,abc");
    std::fs::write(&path, text).unwrap();
    let said = ok(&["verify", &s(&out)]);
    assert!(
        said.contains("cut off") && said.contains("episodes.csv"),
        "{said}"
    );
}

#[test]
fn a_planner_folder_is_one_sweep_however_its_path_is_typed() {
    let d = tmp();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mine = d.path().join("mypl");
    let copy = d.path().join("copy");
    for dir in [&mine, &copy] {
        std::fs::create_dir_all(dir.join("learned")).unwrap();
        for entry in std::fs::read_dir(root.join("planners")).unwrap() {
            let p = entry.unwrap().path();
            if p.is_file() {
                std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
            }
        }
    }
    let out = d.path().join("r");
    let with = |dir: &Path| {
        let mut args = table_args("1", "1", "greedy", &out);
        args.extend(["--planners-dir".to_string(), s(dir)]);
        args
    };
    ok(&with(&mine));
    for same in [d.path().join(".").join("mypl"), copy.clone()] {
        let run = super::cli::wtln(&with(&same));
        let said = String::from_utf8_lossy(&run.stderr);
        assert!(
            run.status.success() && said.contains("nothing to run"),
            "{}: {said}",
            same.display()
        );
    }
    let said = ok(&[
        "verify",
        &s(&out),
        "--planners-dir",
        &s(&copy),
        "--episodes",
        "1",
    ]);
    assert!(said.contains("every field matches"), "{said}");
}

#[test]
fn render_refuses_paths_that_name_no_file_of_their_own() {
    let d = tmp();
    let render = |extra: &[&str]| {
        let mut args = vec!["render", "--planner", "random", "--obstacles", "1"];
        args.extend_from_slice(extra);
        err(&args)
    };
    let here = s(d.path());
    assert!(render(&["--out", &here]).contains("is a folder"));
    assert!(render(&["--out", "."]).contains("is a folder"));
    let png = s(&d.path().join("fig.png"));
    assert!(render(&["--out", &png, "--animate", &png]).contains("same file"));
    assert!(
        std::fs::read_dir(d.path()).unwrap().next().is_none(),
        "nothing written"
    );
}

#[test]
fn absurd_settings_are_refused_by_key() {
    let d = tmp();
    let scenario = d.path().join("absurd.toml");
    for (section, key, value) in [
        ("world", "targets", "4294967296"),
        ("mpc", "constrained_obstacles", "4294967296"),
        ("mpc", "sqp_iterations", "1000000000"),
        ("world", "belief_cell_m", "1e300"),
        ("robot", "dt_s", "1e300"),
    ] {
        std::fs::write(
            &scenario,
            format!("name = \"x\"\nseed = 1\nmaps_per_count = 1\nobstacle_counts = [1]\n[{section}]\n{key} = {value}\n"),
        )
        .unwrap();
        let e = err(&[
            "episode",
            "--planner",
            "random",
            "--scenario",
            &s(&scenario),
        ]);
        assert!(
            e.contains("absurd.toml") && e.contains(key),
            "{section}.{key}: {e}"
        );
    }
    // A planner setting names the shipped file, not the cache copy read.
    let e = err(&["episode", "--planner", "mcts:iterations=99999999"]);
    assert!(
        e.contains("planners/mcts.toml") && !e.contains(".cache"),
        "{e}"
    );
}

#[test]
fn errors_name_only_options_the_command_has() {
    let d = tmp();
    let out = d.path().join("r");
    ok(&table_args("1", "1", "random", &out));
    std::fs::write(out.join("sweep.json"), "{ damaged").unwrap();
    for args in [
        vec!["verify".to_string(), s(&out)],
        vec!["report".to_string(), s(&out)],
    ] {
        let e = err(&args);
        assert!(
            e.contains("sweep.json") && !e.contains("--out"),
            "{args:?}: {e}"
        );
    }
}
