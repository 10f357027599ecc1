//! Occupancy maps as worlds: the shipped nav2 maps explored end to end,
//! and bad maps refused by file and key.

use super::cli::{err, ok, wtln};

/// The JSON record of a team of `robots` with `planner` on nav2's depot
/// (draw `draw` of its starts and targets).
fn depot_episode(planner: &str, robots: &str, draw: &str) -> serde_json::Value {
    let out = ok(&[
        "episode",
        "--map",
        "scenarios/maps/ros/depot.yaml",
        "--robots",
        robots,
        "--planner",
        planner,
        "--draw",
        draw,
        "--json",
    ]);
    serde_json::from_str(&out).unwrap()
}

/// The bar for a real map: a team of three with frontier
/// exploration covers at least 99 % of the reachable area of nav2's depot
/// without touching anything (the buildings scenario, built in, is the
/// default for a ROS map).
#[test]
fn three_robots_cover_the_nav2_depot_without_touching_anything() {
    let record = depot_episode("frontier", "3", "0");
    assert_eq!(record["success"], true, "{record}");
    let coverage = record["coverage_curve"]
        .as_str()
        .and_then(|c| c.split(' ').next_back())
        .and_then(|c| c.parse::<f64>().ok())
        .expect("a coverage curve");
    assert!(coverage >= 990.0, "coverage {coverage} ‰");
    assert!(
        record["min_clearance_m"].as_f64().unwrap() > 0.0,
        "{record}"
    );
    assert!(
        record["min_robot_clearance_m"].as_f64().unwrap() > 0.0,
        "{record}"
    );
}

/// The summary says how much free space no robot can see (the depot's
/// pixels outside its outer wall).
#[test]
fn the_summary_gives_the_coverage_and_what_was_left_out() {
    let out = ok(&[
        "episode",
        "--map",
        "scenarios/maps/ros/depot.yaml",
        "--planner",
        "greedy",
    ]);
    let line = out.lines().find(|l| l.contains("coverage:")).expect(&out);
    assert!(
        line.contains("cells to cover") && line.contains("left out"),
        "{line}"
    );
}

#[test]
fn bad_map_files_are_refused_by_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let mut image = b"P5\n4 4\n255\n".to_vec();
    image.extend([254u8; 16]);
    std::fs::write(dir.path().join("m.pgm"), image).unwrap();
    let tail = "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
    let cases = [
        (
            "yaw.yaml",
            "resolution: 0.05\norigin: [0, 0, 0.5]",
            "origin",
        ),
        (
            "resolution.yaml",
            "resolution: 0\norigin: [0, 0, 0]",
            "resolution",
        ),
        // 20 cm of free space: too small for the robot disc.
        (
            "tiny.yaml",
            "resolution: 0.05\norigin: [0, 0, 0]",
            "nothing is reachable",
        ),
    ];
    for (name, lines, what) in cases {
        let yaml = dir.path().join(name);
        std::fs::write(&yaml, format!("image: m.pgm\n{lines}\n{tail}")).unwrap();
        let e = err(&[
            "episode",
            "--map",
            yaml.to_str().unwrap(),
            "--planner",
            "greedy",
        ]);
        assert!(e.contains(name) && e.contains(what), "{name}: {e}");
    }
    let e = err(&[
        "episode",
        "--map",
        "scenarios/maps/ros/README.md",
        "--planner",
        "greedy",
    ]);
    assert!(e.contains("unknown map format"), "{e}");
}

/// Teams of up to eight are deployed at a floor plan's entrance: robot 0
/// on it, every teammate within the depot radius, all apart, on every
/// plan drawn here; and the same plan gives the same starts.
#[test]
fn eight_robots_start_at_the_entrance_of_every_floor_plan() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/floorplans.toml");
    let scenario = wtln::config::Scenario::load(&path).unwrap();
    let team = &scenario.experiment.team;
    for index in 0..12 {
        let scene = wtln::maps::floorplan_scene(&scenario, index, 8, 0).unwrap();
        assert_eq!(scene.robots(), 8);
        let depot = scene.starts[0].position;
        for (k, s) in scene.starts.iter().enumerate() {
            assert!(
                (s.position - depot).norm() <= team.depot_radius_m,
                "plan {index}"
            );
            assert!(
                scene.world.distance_to_obstacles(s.position) > scenario.experiment.robot.radius_m
            );
            for t in &scene.starts[k + 1..] {
                assert!((s.position - t.position).norm() >= team.start_separation_m);
            }
        }
        let again = wtln::maps::floorplan_scene(&scenario, index, 8, 0).unwrap();
        assert_eq!(again.starts, scene.starts);
        assert_eq!(again.content_hash(), scene.content_hash());
    }
}

/// A floor-plan family sweeps its plans: random boxes make no sense there.
#[test]
fn a_floor_plan_family_refuses_obstacle_counts_and_a_map_file() {
    for extra in [
        &["--obstacles", "1"][..],
        &["--map", "scenarios/maps/ros/depot.yaml"],
    ] {
        let mut args = vec![
            "table",
            "--scenario",
            "scenarios/floorplans.toml",
            "--maps",
            "1",
        ];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--out", "/nonexistent/never"]);
        let e = err(&args);
        assert!(
            e.contains("no random boxes") || e.contains("is a floor-plan family"),
            "{e}"
        );
    }
}

/// `table --map FILE` sweeps seeded draws of a map file: one row per
/// planner, team and draw, the family's report with censored coverage
/// times, every row rerun by `verify`, and a second call runs nothing.
#[test]
fn a_map_file_is_swept_reported_verified_and_resumed() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sandbox");
    let out_s = out.to_str().unwrap();
    let args = [
        "table",
        "--map",
        "scenarios/maps/ros/tb3_sandbox.yaml",
        "--maps",
        "2",
        "--robots",
        "1,3",
        "--planners",
        "frontier,greedy",
        "--drawings",
        "none",
        "--out",
        out_s,
    ];
    let table = ok(&args);
    assert!(
        table.contains("# Exploring tb3_sandbox: 2 maps, teams of [1, 3]"),
        "{table}"
    );
    for row in ["frontier ×1", "frontier ×3", "greedy ×1", "greedy ×3"] {
        assert!(table.contains(&format!("| {row} | 2 |")), "{row}: {table}");
    }
    assert!(table.contains("Kaplan–Meier"), "{table}");
    let rows = wtln::sweep::read_episodes(&out).unwrap();
    assert_eq!(rows.len(), 8);
    assert!(rows.iter().all(|r| r.obstacles == 0 && r.map < 2));
    // The team's distance at a level is recorded exactly when its time is.
    for r in &rows {
        for level in 0..2 {
            assert_eq!(
                r.coverage_times_s[level].is_some(),
                r.coverage_paths_m[level].is_some()
            );
            if let Some(d) = r.coverage_paths_m[level] {
                assert!(d <= r.path_length_m + 1e-9);
            }
        }
    }
    assert!(out.join("plots/coverage.png").exists());
    let verified = ok(&["verify", out_s, "--episodes", "8"]);
    assert!(verified.contains("every field matches"), "{verified}");
    let again = wtln(&args);
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert!(
        again.status.success() && stderr.contains("nothing to run"),
        "{stderr}"
    );
}

/// An edited map file is not mixed into the rows made on the old one.
#[test]
fn a_sweep_refuses_to_resume_on_a_changed_map_file() {
    let dir = tempfile::tempdir().unwrap();
    let maps = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/maps/ros");
    for f in ["tb3_sandbox.yaml", "tb3_sandbox.pgm"] {
        std::fs::copy(maps.join(f), dir.path().join(f)).unwrap();
    }
    let yaml = dir.path().join("tb3_sandbox.yaml");
    let out = dir.path().join("out");
    let args = [
        "table",
        "--map",
        yaml.to_str().unwrap(),
        "--maps",
        "1",
        "--planners",
        "greedy",
        "--drawings",
        "none",
        "--out",
        out.to_str().unwrap(),
    ];
    ok(&args);
    let pgm = dir.path().join("tb3_sandbox.pgm");
    let mut bytes = std::fs::read(&pgm).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 0xff;
    std::fs::write(&pgm, bytes).unwrap();
    let e = err(&args);
    assert!(
        e.contains("tb3_sandbox.yaml changed since the sweep was made"),
        "{e}"
    );
}

/// A floor-plan family is swept plan by plan, robot 0 at each entrance.
#[test]
fn a_floor_plan_family_is_swept_plan_by_plan() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plans");
    let table = ok(&[
        "table",
        "--scenario",
        "scenarios/floorplans.toml",
        "--maps",
        "1",
        "--robots",
        "8",
        "--planners",
        "frontier",
        "--drawings",
        "none",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(table.contains("floor plans of `floorplans`"), "{table}");
    let rows = wtln::sweep::read_episodes(&out).unwrap();
    assert_eq!(rows.len(), 1);
    assert!(rows[0].outcome.succeeded(), "{:?}", rows[0]);
    assert!(rows[0].min_clearance_m > 0.0 && rows[0].min_robot_clearance_m.unwrap() > 0.0);
}

/// Near obstacles the buildings' MPC keeps a speed it can stop from
/// (`mpc.braking_deceleration_mps2`): a learned policy that points it at
/// the depot's cluttered shelves at top speed drove into one without it.
#[cfg(feature = "learned")]
#[test]
fn the_braking_bound_keeps_a_learned_team_off_the_depots_shelves() {
    for draw in ["0", "1"] {
        let record = depot_episode("learned_paper", "3", draw);
        assert_ne!(record["failure"], "collision", "draw {draw}: {record}");
        assert!(
            record["min_clearance_m"].as_f64().unwrap() > 0.0,
            "{record}"
        );
    }
}

/// Closing in on a teammate, the buildings' MPC keeps a speed it can stop
/// from in half the gap (`mpc.teammate_braking_deceleration_mps2`): on the
/// first floor plan, two of a learned team of three drove into each other
/// without it.
#[cfg(feature = "learned")]
#[test]
fn braking_for_teammates_keeps_a_learned_team_apart_in_a_floor_plan() {
    let dir = tempfile::tempdir().unwrap();
    let shipped =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/floorplans.toml");
    let text = std::fs::read_to_string(shipped).unwrap();
    let without: String = text
        .lines()
        .filter(|l| !l.starts_with("teammate_braking_deceleration_mps2"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(without, text, "the scenario brakes for teammates");
    let variant = dir.path().join("no-teammate-braking.toml");
    std::fs::write(&variant, without).unwrap();
    let run = |scenario: &str| {
        super::cli::team_episode_outcome(&[
            "--scenario",
            scenario,
            "--map",
            "0",
            "--planner",
            "learned",
            "--robots",
            "3",
        ])
    };
    let (failure, apart) = run(variant.to_str().unwrap());
    assert_eq!(
        failure, "collision",
        "the case no longer drives them together"
    );
    assert!(apart < 0.0);
    let (failure, apart) = run("scenarios/floorplans.toml");
    assert_ne!(failure, "collision");
    assert!(apart > 0.0, "robots came within {apart} m");
}

/// A floor plan written as a ROS map and read back is the same building:
/// the same obstacle grid and the same cells to cover.
#[test]
fn a_floor_plan_written_as_a_ros_map_is_the_same_world() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/floorplans.toml");
    let scenario = wtln::config::Scenario::load(&path).unwrap();
    let plan =
        wtln::maps::floorplan::generate(scenario.floorplan.as_ref().unwrap(), scenario.seed, 2)
            .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let yaml = dir.path().join("plan.yaml");
    wtln::maps::ros::write(&yaml, &plan.grid).unwrap();
    let read = wtln::maps::ros::read(&yaml).unwrap();
    assert_eq!(read.grid, plan.grid);
    let config = &scenario.experiment;
    let direct = wtln::maps::scene::world_of(config, &plan.grid, "floorplan").unwrap();
    let via_ros = wtln::maps::scene::world_of(config, &read.grid, "image").unwrap();
    assert_eq!(direct.grid().occupancy(), via_ros.grid().occupancy());
    assert_eq!(direct.free_cells(), via_ros.free_cells());
    assert_eq!(direct.extent(), via_ros.extent());
}
