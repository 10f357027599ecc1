//! Every numeric key of a scenario file, fed its extremes: each run of
//! `episode` either completes within a bound or is refused naming the key,
//! and none aborts (no allocation failure, panic or backtrace reaches a
//! user).

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use wtln::config::{CommsConfig, ExperimentConfig};

/// What a case of the radio's settings is run with: a team of two that
/// talks over the radio.
const RADIO_TEAM: &str = "[team]\nrobots = 2\n[team.comms]\nmodel = \"radio\"\n";

/// Wall time an accepted setting's episode may take: the paper's
/// episodes take well under a second.
const RUN_BOUND: Duration = Duration::from_secs(60);

/// Every numeric leaf of the default experiment, and of the radio's
/// settings (which the perfect channel leaves out), as (section, key, is_float).
fn numeric_keys() -> Vec<(String, String, bool)> {
    let mut experiment = ExperimentConfig::default();
    experiment.team.comms = CommsConfig::radio();
    let table: toml::Table = toml::Table::try_from(experiment).expect("the settings serialise");
    let mut out = Vec::new();
    for (section, value) in &table {
        let Some(keys) = value.as_table() else {
            continue;
        };
        walk(section, keys, &mut out);
    }
    out
}

fn walk(prefix: &str, table: &toml::Table, out: &mut Vec<(String, String, bool)>) {
    for (key, value) in table {
        match value {
            toml::Value::Integer(_) => out.push((prefix.to_string(), key.clone(), false)),
            toml::Value::Float(_) => out.push((prefix.to_string(), key.clone(), true)),
            toml::Value::Table(inner) => walk(&format!("{prefix}.{key}"), inner, out),
            _ => {}
        }
    }
}

/// Runs `episode` on `scenario`, killing it past [`RUN_BOUND`]; returns
/// (success, stderr), or `None` if it had to be killed.
fn run_episode(scenario: &Path) -> Option<(bool, String)> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_wtln"))
        .args([
            "episode",
            "--planner",
            "random",
            "--obstacles",
            "1",
            "--scenario",
        ])
        .arg(scenario)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("binary runs");
    let started = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            let mut stderr = String::new();
            use std::io::Read;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut stderr)
                .unwrap();
            return Some((status.success(), stderr));
        }
        if started.elapsed() > RUN_BOUND {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn every_numeric_key_at_its_extremes_runs_or_is_refused_by_name() {
    let keys = numeric_keys();
    assert!(keys.len() > 60, "only {} numeric keys found", keys.len());
    let d = tempfile::tempdir().unwrap();
    let floats = ["-1.0", "0.0", "1e300", "nan", "inf"];
    let integers = ["0", "4294967296", "9223372036854775807"];
    let cases: Vec<(String, &str, &str)> = keys
        .iter()
        .flat_map(|(section, key, is_float)| {
            let values: &[&str] = if *is_float { &floats } else { &integers };
            values
                .iter()
                .map(move |v| (section.clone(), key.as_str(), *v))
        })
        .collect();
    // Two at a time: most are refused at once, the rest run an episode.
    let failures: Vec<String> = std::thread::scope(|scope| {
        let halves: Vec<_> = cases
            .chunks(cases.len().div_ceil(2))
            .enumerate()
            .map(|(i, chunk)| {
                let scenario = d.path().join(format!("extreme{i}.toml"));
                scope.spawn(move || check_cases(&scenario, chunk))
            })
            .collect();
        halves.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// Runs each (section, key, value) of `cases` from `scenario`; returns what went wrong.
fn check_cases(scenario: &Path, cases: &[(String, &str, &str)]) -> Vec<String> {
    let mut failures = Vec::new();
    for (section, key, value) in cases {
        let setting = if section == "team.comms" {
            format!("{RADIO_TEAM}{key} = {value}\n")
        } else {
            format!("[{section}]\n{key} = {value}\n")
        };
        let text = format!(
            "name = \"extreme\"\nseed = 1\nmaps_per_count = 1\nobstacle_counts = [1]\n{setting}"
        );
        std::fs::write(scenario, &text).unwrap();
        let full_key = format!("{section}.{key}");
        match run_episode(scenario) {
            None => failures.push(format!(
                "{full_key} = {value}: still running after {RUN_BOUND:?}"
            )),
            Some((_, stderr))
                if ["panicked", "backtrace", "memory allocation"]
                    .iter()
                    .any(|s| stderr.contains(s)) =>
            {
                failures.push(format!("{full_key} = {value}: aborted: {stderr}"))
            }
            Some((false, stderr)) if !stderr.contains(*key) => failures.push(format!(
                "{full_key} = {value}: refused without naming the key: {stderr}"
            )),
            Some(_) => {}
        }
    }
    failures
}
