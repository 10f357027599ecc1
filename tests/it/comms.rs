//! The radio between robots: merges count every measurement once, walls
//! and range cut links, safety between robots does not hang on the radio,
//! and bad channel settings are refused naming the key.

use wtln::comms::EvidenceMap;
use wtln::config::{CommsConfig, CommsModel, ExperimentConfig};
use wtln::control::{Controller, MpcController};
use wtln::episode::{decide, Episode, Outcome, Status, TeamTalk};
use wtln::generator;
use wtln::geometry::{ConvexPolygon, Vec2};
use wtln::planners::{self, PlannerFiles};
use wtln::robot::RobotState;
use wtln::world::{Scene, World};

use crate::cli::{err, ok};

fn radio(change: impl Fn(&mut CommsConfig)) -> ExperimentConfig {
    let mut cfg = ExperimentConfig::default();
    cfg.team.comms = CommsConfig::radio();
    change(&mut cfg.team.comms);
    cfg.validate().unwrap();
    cfg
}

/// Runs `planner` with a team of three on random map `index` of 3
/// obstacles under `cfg`, calling `check` after every policy step.
fn run_team(
    cfg: &ExperimentConfig,
    planner: &str,
    index: usize,
    mut check: impl FnMut(&Episode<'_>),
) -> Outcome {
    let single = generator::generate(cfg, 2022, 3, index).unwrap();
    let scene = generator::place_team(cfg, single, 3).unwrap();
    let files = PlannerFiles::built_in().unwrap();
    let mut recommenders: Vec<_> = (0..3)
        .map(|_| planners::recommender(planner, &files, cfg).unwrap())
        .collect();
    let mut mpcs: Vec<MpcController> = (0..3)
        .map(|_| MpcController::for_experiment(cfg).unwrap())
        .collect();
    for (r, (rec, mpc)) in recommenders.iter_mut().zip(&mut mpcs).enumerate() {
        rec.reset(&scene.world, r as u64).unwrap();
        mpc.reset(&scene.world, &scene.starts[r]);
    }
    let mut episode = Episode::new(&scene, cfg, false);
    let mut talk = TeamTalk::default();
    check(&episode);
    loop {
        let mut recs: Vec<&mut dyn wtln::recommender::ViewpointRecommender> =
            recommenders.iter_mut().map(|r| r.as_mut() as _).collect();
        let (intents, _) = decide(&mut episode, &mut recs, &mut talk).unwrap();
        let deltas = episode.deltas_to(&intents);
        let mut controllers: Vec<&mut dyn Controller> =
            mpcs.iter_mut().map(|c| c as &mut dyn Controller).collect();
        let out = episode.advance_team_by(&deltas, &mut controllers);
        talk.last_step = intents;
        check(&episode);
        if let Status::Ended(outcome) = out.status {
            return outcome;
        }
    }
}

/// The evidence of one robot that made exactly the measurements robot
/// `robot` holds, each once.
fn one_robot_making(episode: &Episode<'_>, robot: usize) -> EvidenceMap {
    let radio = episode.radio().unwrap();
    let sensor = &ExperimentConfig::default().sensor;
    let mut evidence = EvidenceMap::prior(episode.scene().world.lattice().cells());
    for (origin, &held) in radio.knows(robot).iter().enumerate() {
        for m in &radio.measurements_of(origin)[..held] {
            evidence.add(sensor, m);
        }
    }
    evidence
}

#[test]
fn a_merge_never_counts_a_measurement_twice() {
    // Robots within 5 m hear each other, one period late, half the beacons
    // lost: they meet, part and meet again, relaying what they heard.
    let cfg = radio(|c| {
        c.range_m = 5.0;
        c.latency_periods = 1;
        c.loss = 0.5;
    });
    let (mut merged, mut behind, mut steps) = (0, 0, 0);
    run_team(&cfg, "greedy", 4, |episode| {
        let radio = episode.radio().unwrap();
        steps += 1;
        for robot in 0..3 {
            assert_eq!(
                radio.evidence_of(robot),
                &one_robot_making(episode, robot),
                "robot {robot} at step {steps}"
            );
            let knows = radio.knows(robot);
            let made: Vec<usize> = (0..3).map(|k| radio.measurements_of(k).len()).collect();
            assert!(knows.iter().zip(&made).all(|(k, m)| k <= m));
            assert_eq!(knows[robot], made[robot], "a robot holds its own");
            merged += (0..3).filter(|&k| k != robot && knows[k] > 0).count();
            behind += (0..3).filter(|&k| knows[k] < made[k]).count();
        }
        // The team's belief is one robot making every measurement.
        let mut all = EvidenceMap::prior(episode.scene().world.lattice().cells());
        for k in 0..3 {
            for m in radio.measurements_of(k) {
                all.add(&cfg.sensor, m);
            }
        }
        assert_eq!(radio.team_evidence(), &all);
    });
    assert!(merged > 0, "the robots never heard each other");
    assert!(
        behind > 0,
        "the robots always knew everything: the channel was not tried"
    );
}

#[test]
fn under_the_ideal_radio_every_robot_knows_what_the_team_knows() {
    let cfg = radio(|_| {});
    run_team(&cfg, "frontier", 1, |episode| {
        let radio = episode.radio().unwrap();
        for robot in 0..3 {
            assert_eq!(radio.evidence_of(robot), radio.team_evidence());
        }
    });
}

#[test]
fn walls_cut_the_link_under_line_of_sight() {
    // Two robots 4 m apart with a wall between them.
    let wall = ConvexPolygon::rectangle(Vec2::zeros(), 0.4, 6.0, 0.0);
    let scene = |cfg: &ExperimentConfig| Scene {
        world: World::new(&cfg.world, vec![wall.clone()]),
        starts: vec![
            RobotState::at_rest(Vec2::new(-2.0, 0.0), 0.0),
            RobotState::at_rest(Vec2::new(2.0, 0.0), 0.0),
        ],
        targets: Vec::new(),
        obstacle_count: 1,
        map_index: 0,
        label: "a wall between two robots".into(),
    };
    for (line_of_sight, hears) in [(false, true), (true, false)] {
        let cfg = radio(|c| {
            c.range_m = 10.0;
            c.line_of_sight = line_of_sight;
        });
        let scene = scene(&cfg);
        let episode = Episode::new(&scene, &cfg, false);
        let radio = episode.radio().unwrap();
        assert_eq!(
            radio.heard(1, 0).is_some(),
            hears,
            "line of sight {line_of_sight}"
        );
        assert_eq!(radio.knows(1)[0], usize::from(hears));
    }
}

#[test]
fn robots_that_cannot_talk_still_keep_their_distance() {
    // Out of range of each other's radio, sent through each other: what
    // keeps them apart is sensing, not messages.
    let cfg = radio(|c| c.range_m = 0.1);
    let (record, heard) = crate::team::drive_through_each_other(&cfg, 6.0);
    assert_eq!(heard, Some(false), "they never talked");
    let clearance = record.min_robot_clearance_m.unwrap();
    assert!(clearance >= 0.049, "robots came within {clearance} m");
    assert_eq!(record.robot_coverage.len(), 2);
}

#[test]
fn robots_sent_at_each_other_on_stale_decisions_stop_short_of_each_other() {
    // The study's worst case (2 m/s each, head-on beside a wall): with a
    // 5 m radio two periods late, Dec-MCTS sends two robots through each
    // other, and controllers that trust each other's last plan swerve the
    // same way. Braking for a sensed teammate within half the gap holds
    // them apart.
    let run = |channel: &str| {
        let planner = format!("dec_mcts@range_m=5:latency_periods=2{channel}");
        crate::cli::team_episode_outcome(&[
            "--planner",
            &planner,
            "--robots",
            "3",
            "--obstacles",
            "3",
            "--map",
            "20",
        ])
    };
    let (failure, clearance) = run(":brake_for_sensed=false");
    assert_eq!(
        failure, "collision",
        "the case no longer sends them at each other"
    );
    assert!(clearance < 0.0);
    let (failure, clearance) = run("");
    assert_ne!(failure, "collision");
    assert!(clearance >= 0.049, "robots came within {clearance} m");
}

#[test]
fn the_perfect_channel_is_the_default_and_written_as_before() {
    let cfg = ExperimentConfig::default();
    assert_eq!(cfg.team.comms.model, CommsModel::Perfect);
    let written = toml::to_string(&cfg).unwrap();
    assert!(!written.contains("comms"), "{written}");
}

#[test]
fn bad_channels_are_refused_naming_the_key() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = |name: &str, comms: &str| {
        crate::team::team_scenario(tmp.path(), name, &format!("[team.comms]\n{comms}"))
    };
    for (file, comms, key) in [
        ("perfect.toml", "range_m = 5.0", "team.comms.range_m"),
        (
            "loss.toml",
            "model = \"radio\"\nloss = 1.5",
            "team.comms.loss",
        ),
        (
            "blind.toml",
            "model = \"radio\"\nsensing_range_m = 1.0",
            "team.comms.sensing_range_m",
        ),
    ] {
        let path = scenario(file, comms);
        let e = err(&[
            "episode",
            "--planner",
            "greedy",
            "--robots",
            "2",
            "--scenario",
            &path,
        ]);
        assert!(e.contains(key) && e.contains(file), "{e}");
    }
    let e = err(&["episode", "--planner", "greedy@rnage_m=5", "--robots", "2"]);
    assert!(e.contains("rnage_m") && e.contains("range_m"), "{e}");
    let e = err(&[
        "episode",
        "--planner",
        "greedy@latency_periods=-1",
        "--robots",
        "2",
    ]);
    assert!(e.contains("latency_periods"), "{e}");
    let fine = ok(&[
        "episode",
        "--planner",
        "greedy@range_m=5:line_of_sight=true",
        "--robots",
        "2",
        "--obstacles",
        "1",
    ]);
    assert!(fine.contains("coverage"), "{fine}");
}

#[test]
fn a_channel_sweep_reports_its_table_and_chart_the_same_on_any_thread_count_and_verifies() {
    let tmp = tempfile::tempdir().unwrap();
    let rows = "greedy,greedy@range_m=5:line_of_sight=true,mcts@range_m=5:line_of_sight=true";
    let sweep = |name: &str, threads: &str| {
        let out = tmp.path().join(name);
        ok(&[
            "table",
            "--robots",
            "3",
            "--maps",
            "1",
            "--obstacles",
            "1,3",
            "--planners",
            rows,
            "--out",
            out.to_str().unwrap(),
            "--threads",
            threads,
        ]);
        out
    };
    let two = sweep("two", "2");
    let table = std::fs::read_to_string(two.join("table.md")).unwrap();
    for wanted in [
        "## The channel",
        "| greedy@range_m=5:line_of_sight=true ×3 |",
        "cost of the channel",
    ] {
        assert!(table.contains(wanted), "no `{wanted}` in\n{table}");
    }
    assert!(two.join("plots/channel.png").is_file());
    assert!(
        !two.join("plots/reward.png").exists(),
        "too many rows for the per-row charts"
    );
    let one = sweep("one", "1");
    let reproducible = |dir: &std::path::Path| -> Vec<Vec<String>> {
        let mut r = csv::Reader::from_path(dir.join("episodes.csv")).unwrap();
        let header = r.headers().unwrap().clone();
        let keep: Vec<usize> = (0..header.len())
            .filter(|&i| !header[i].starts_with("runtime") && &header[i] != "mpc_mean_s")
            .collect();
        let mut rows: Vec<Vec<String>> = r
            .records()
            .map(|row| {
                let row = row.unwrap();
                keep.iter().map(|&i| row[i].to_string()).collect()
            })
            .collect();
        rows.sort();
        rows
    };
    assert_eq!(reproducible(&one), reproducible(&two));
    let verified = ok(&["verify", two.to_str().unwrap(), "--episodes", "6"]);
    assert!(verified.contains("every field matches"), "{verified}");
}
