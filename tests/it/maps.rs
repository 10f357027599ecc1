//! Occupancy maps as worlds: the shipped nav2 maps explored end to end,
//! and bad maps refused by file and key.

use super::cli::{err, ok};

/// The bar for a real map: a team of three with frontier
/// exploration covers at least 99 % of the reachable area of nav2's depot
/// without touching anything (the buildings scenario, built in, is the
/// default for a ROS map).
#[test]
fn three_robots_cover_the_nav2_depot_without_touching_anything() {
    let out = ok(&[
        "episode",
        "--map",
        "scenarios/maps/ros/depot.yaml",
        "--robots",
        "3",
        "--planner",
        "frontier",
        "--json",
    ]);
    let record: serde_json::Value = serde_json::from_str(&out).unwrap();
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

#[test]
fn a_floor_plan_family_is_not_swept_as_random_maps() {
    let e = err(&[
        "table",
        "--scenario",
        "scenarios/floorplans.toml",
        "--obstacles",
        "1",
        "--maps",
        "1",
        "--out",
        "/nonexistent/never",
    ]);
    assert!(
        e.contains("floor-plan family") && e.contains("wtln episode"),
        "{e}"
    );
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
