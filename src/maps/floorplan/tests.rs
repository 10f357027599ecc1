//! The generator's promises: determinism, sizes in range, doors, the
//! entrance, and one region the robot reaches in full.

use std::collections::VecDeque;

use super::*;
use crate::maps::Occupancy;

/// Slack of metre comparisons (sizes are whole cells of 0.1 m), m.
const EPS_M: f64 = 1e-9;

fn in_range(v: f64, lo: f64, hi: f64) -> bool {
    v >= lo - EPS_M && v <= hi + EPS_M
}

fn sides(b: &Aabb) -> (f64, f64) {
    (b.max.x - b.min.x, b.max.y - b.min.y)
}

/// A plan of about a dozen metres a side, small enough for brute force.
fn small() -> FloorPlanConfig {
    FloorPlanConfig {
        building_width_min_m: 11.0,
        building_width_max_m: 13.0,
        building_height_min_m: 11.0,
        building_height_max_m: 13.0,
        ..FloorPlanConfig::default()
    }
}

#[test]
fn plans_are_pure_functions_of_seed_and_index() {
    let cfg = FloorPlanConfig::default();
    let a = generate(&cfg, 2020, 3).unwrap();
    let b = generate(&cfg, 2020, 3).unwrap();
    assert_eq!(a.grid, b.grid);
    assert_eq!(
        (a.entrance, &a.rooms, &a.doors),
        (b.entrance, &b.rooms, &b.doors)
    );
    for (seed, index) in [(2020, 4), (2021, 3)] {
        let c = generate(&cfg, seed, index).unwrap();
        assert_ne!(a.grid, c.grid, "seed {seed}, index {index}");
    }
}

#[test]
fn sizes_stay_in_their_ranges() {
    let cfg = FloorPlanConfig::default();
    for index in 0..50 {
        let plan = generate(&cfg, 7, index).unwrap();
        let (w, h) = sides(&plan.grid.extent());
        assert!(
            in_range(w, cfg.building_width_min_m, cfg.building_width_max_m),
            "{w}"
        );
        assert!(
            in_range(h, cfg.building_height_min_m, cfg.building_height_max_m),
            "{h}"
        );
        assert_eq!(plan.grid.origin, Vec2::zeros());
        assert!(plan.grid.cells().iter().all(|&c| c != Occupancy::Unknown));
        for room in &plan.rooms {
            let (a, b) = sides(room);
            for s in [a, b] {
                assert!(
                    in_range(s, cfg.room_side_min_m, cfg.room_side_max_m),
                    "room {room:?}"
                );
            }
        }
        for corridor in &plan.corridors {
            let (a, b) = sides(corridor);
            let width = a.min(b);
            assert!(
                in_range(width, cfg.corridor_width_min_m, cfg.corridor_width_max_m),
                "corridor {corridor:?}"
            );
        }
        for piece in &plan.furniture {
            let (a, b) = sides(piece);
            for s in [a, b] {
                assert!(in_range(
                    s,
                    cfg.furniture_side_min_m,
                    cfg.furniture_side_max_m
                ));
            }
        }
        assert!(!plan.rooms.is_empty());
    }
}

#[test]
fn doors_are_in_range_and_every_room_has_one() {
    let cfg = FloorPlanConfig::default();
    for index in 0..50 {
        let plan = generate(&cfg, 11, index).unwrap();
        assert_eq!(plan.doors.iter().filter(|d| d.entrance).count(), 1);
        for door in &plan.doors {
            assert!(
                in_range(door.width_m, cfg.door_width_min_m, cfg.door_width_max_m),
                "{door:?}"
            );
            // The opening is as wide as its width and a wall thick.
            let (a, b) = sides(&door.opening);
            let thick = if door.entrance {
                cfg.outer_wall_thickness_m
            } else {
                cfg.inner_wall_thickness_m
            };
            assert!(
                (a.max(b) - door.width_m).abs() < EPS_M || (a.min(b) - door.width_m).abs() < EPS_M
            );
            assert!((a.min(b) - thick).abs() < EPS_M || (a.max(b) - thick).abs() < EPS_M);
        }
        for room in &plan.rooms {
            let doors = plan
                .doors
                .iter()
                .filter(|d| !d.entrance && d.opening.intersects(room))
                .count();
            assert!(doors >= 1, "plan {index}: room {room:?} has no door");
        }
        // Furniture keeps out of the doorways and a robot radius around them.
        for piece in &plan.furniture {
            for door in &plan.doors {
                let keep = door.opening.grown(cfg.robot_radius_m - EPS_M);
                assert!(
                    !piece.grown(-EPS_M).intersects(&keep),
                    "{piece:?} blocks {door:?}"
                );
            }
        }
    }
}

#[test]
fn the_entrance_is_free_inside_and_behind_a_shut_outer_door() {
    let cfg = FloorPlanConfig::default();
    for index in 0..50 {
        let plan = generate(&cfg, 5, index).unwrap();
        let g = &plan.grid;
        let e = plan.entrance;
        let (i, j) = (
            (e.x / g.resolution_m) as usize,
            (e.y / g.resolution_m) as usize,
        );
        assert_eq!(g.get(i, j), Occupancy::Free, "plan {index}");
        let inner = g.extent().grown(-cfg.outer_wall_thickness_m);
        assert!(inner.contains(e));
        let in_space = plan
            .rooms
            .iter()
            .chain(&plan.corridors)
            .any(|s| s.contains(e));
        assert!(
            in_space,
            "plan {index}: entrance {e:?} in no room or corridor"
        );
        // The robot's disc at the entrance clears every occupied square.
        let clearance = (0..g.height)
            .flat_map(|j| (0..g.width).map(move |i| (i, j)))
            .filter(|&(i, j)| g.get(i, j) == Occupancy::Occupied)
            .map(|(i, j)| g.cell_box(i, j).distance(e))
            .fold(f64::INFINITY, f64::min);
        assert!(clearance >= cfg.robot_radius_m, "plan {index}: {clearance}");
        // The entrance door stands in the outer wall, shut, near the depot.
        let door = plan.doors.iter().find(|d| d.entrance).unwrap();
        let outer = g.extent();
        let on_edge = door.opening.min.x <= outer.min.x + EPS_M
            || door.opening.min.y <= outer.min.y + EPS_M
            || door.opening.max.x >= outer.max.x - EPS_M
            || door.opening.max.y >= outer.max.y - EPS_M;
        assert!(on_edge, "{door:?}");
        assert!(door.opening.distance(e) < 1.0, "{door:?} {e:?}");
        let centre = (door.opening.min + door.opening.max) / 2.0;
        let (di, dj) = (
            (centre.x / g.resolution_m) as usize,
            (centre.y / g.resolution_m) as usize,
        );
        assert_eq!(g.get(di, dj), Occupancy::Occupied);
    }
}

#[test]
fn some_footprints_have_cut_corners_and_keep_their_full_size() {
    let cfg = FloorPlanConfig::default();
    let cut = (0..50)
        .filter(|&index| {
            let plan = generate(&cfg, 13, index).unwrap();
            let g = &plan.grid;
            // Just inside the outer wall at each corner: free unless cut.
            let k = (cfg.outer_wall_thickness_m / g.resolution_m).round() as usize + 1;
            [
                (k, k),
                (g.width - 1 - k, k),
                (k, g.height - 1 - k),
                (g.width - 1 - k, g.height - 1 - k),
            ]
            .iter()
            .any(|&(i, j)| g.get(i, j) == Occupancy::Occupied)
        })
        .count();
    assert!(cut > 0 && cut < 50, "{cut} of 50 plans have a cut corner");
}

#[test]
fn corridors_form_one_network_entered_from_outside() {
    let c = FloorPlanConfig::default().cells().unwrap();
    for index in 0..50 {
        let mut rng = ChaCha8Rng::seed_from_u64(plan_seed(3, index));
        let layout = layout::draw(&c, &mut rng);
        let is_corridor = |s: usize| layout.spaces[s].kind == Kind::Corridor;
        let corridors: Vec<usize> = (0..layout.spaces.len())
            .filter(|&s| is_corridor(s))
            .collect();
        assert!(!corridors.is_empty(), "plan {index}");
        assert!(is_corridor(layout.entrance.spaces[0]), "plan {index}");
        let mut reached = vec![layout.entrance.spaces[0]];
        while let Some(next) = layout
            .junctions
            .iter()
            .map(|j| (j.spaces[0], j.spaces[1]))
            .find_map(
                |(a, b)| match (reached.contains(&a), reached.contains(&b)) {
                    (true, false) => Some(b),
                    (false, true) => Some(a),
                    _ => None,
                },
            )
        {
            reached.push(next);
        }
        assert_eq!(reached.len(), corridors.len(), "plan {index}");
    }
}

/// Breadth-first search over 4-neighbours: the reference flood fill.
fn reference_flood(w: usize, h: usize, start: usize, open: &[bool]) -> Vec<bool> {
    let mut seen = vec![false; w * h];
    let mut queue = VecDeque::from([start]);
    seen[start] = true;
    while let Some(k) = queue.pop_front() {
        let (i, j) = (k % w, k / w);
        let mut next = Vec::new();
        if i > 0 {
            next.push(k - 1);
        }
        if i + 1 < w {
            next.push(k + 1);
        }
        if j > 0 {
            next.push(k - w);
        }
        if j + 1 < h {
            next.push(k + w);
        }
        for n in next {
            if open[n] && !seen[n] {
                seen[n] = true;
                queue.push_back(n);
            }
        }
    }
    seen
}

#[test]
fn every_free_cell_is_reached_from_one_region_by_brute_force() {
    let cfg = small();
    for index in 0..3 {
        let plan = generate(&cfg, 17, index).unwrap();
        let g = &plan.grid;
        let (w, h) = (g.width, g.height);
        let r = cfg.robot_radius_m / g.resolution_m;
        let free: Vec<bool> = g.cells().iter().map(|&c| c == Occupancy::Free).collect();
        let occupied: Vec<(f64, f64)> = (0..w * h)
            .filter(|&k| !free[k])
            .map(|k| ((k % w) as f64, (k / w) as f64))
            .collect();
        let at = |k: usize| ((k % w) as f64, (k / w) as f64);
        // The robot's centre fits where every occupied centre is r + √2/2 away.
        let allowed: Vec<bool> = (0..w * h)
            .map(|k| {
                let (x, y) = at(k);
                free[k]
                    && occupied.iter().all(|&(ox, oy)| {
                        (ox - x).hypot(oy - y) >= r + std::f64::consts::FRAC_1_SQRT_2
                    })
            })
            .collect();
        let all = layout::Rect {
            x0: 0,
            y0: 0,
            x1: w,
            y1: h,
        };
        let window = Window::of_grid(g, all, None);
        assert_eq!(window.allowed(Reach::new(r)), allowed, "plan {index}");
        let start = allowed.iter().position(|&a| a).unwrap();
        let seen = reference_flood(w, h, start, &allowed);
        assert!(
            (0..w * h).all(|k| !allowed[k] || seen[k]),
            "plan {index}: split"
        );
        let centres: Vec<(f64, f64)> = (0..w * h).filter(|&k| allowed[k]).map(at).collect();
        for k in (0..w * h).filter(|&k| free[k]) {
            let (x, y) = at(k);
            let near = centres
                .iter()
                .any(|&(cx, cy)| (cx - x).hypot(cy - y) <= std::f64::consts::SQRT_2 * r + 1.0);
            assert!(near, "plan {index}: cell {k} out of reach");
        }
        // And the true geometry: a disc at an allowed centre clears every
        // occupied square.
        for &(cx, cy) in &centres {
            let p = Vec2::new((cx + 0.5) * g.resolution_m, (cy + 0.5) * g.resolution_m);
            let (i, j) = (cx as usize, cy as usize);
            let near = (i.saturating_sub(4)..(i + 5).min(w))
                .flat_map(|a| (j.saturating_sub(4)..(j + 5).min(h)).map(move |b| (a, b)));
            for (a, b) in near.filter(|&(a, b)| !free[b * w + a]) {
                assert!(g.cell_box(a, b).distance(p) >= cfg.robot_radius_m - EPS_M);
            }
        }
    }
}

#[test]
fn the_final_check_refuses_a_shut_door() {
    let cfg = small();
    let c = cfg.cells().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(plan_seed(1, 0));
    let layout = layout::draw(&c, &mut rng);
    let reach = Reach::new(c.robot_radius);
    let mut grid = raster(&layout, c.cell_m);
    assert_eq!(check_whole(&grid, &layout, reach), Ok(()));
    furnish::paint(&mut grid, &layout.doors[0].rect, Occupancy::Occupied);
    assert!(check_whole(&grid, &layout, reach).is_err());
}

#[test]
fn the_papers_robot_fits_with_wider_doors_and_rooms() {
    // docs/floorplans.md: the settings for a robot of radius 0.5 m.
    let cfg = FloorPlanConfig {
        robot_radius_m: 0.5,
        door_width_min_m: 1.2,
        door_width_max_m: 1.6,
        room_side_min_m: 3.4,
        ..FloorPlanConfig::default()
    };
    for index in 0..5 {
        let plan = generate(&cfg, 2022, index).unwrap();
        assert!(plan.doors.iter().all(|d| d.width_m >= 1.2 - EPS_M));
    }
}

#[test]
fn a_130_by_100_m_building_generates() {
    let cfg = scenario_table(include_str!("../../../scenarios/building_130x100.toml"));
    let started = std::time::Instant::now();
    let plan = generate(&cfg, 2020, 0).unwrap();
    println!("130 m × 100 m in {:?}", started.elapsed());
    assert_eq!((plan.grid.width, plan.grid.height), (1300, 1000));
    assert!(plan.rooms.len() > 100 && plan.corridors.len() > 5);
}

/// The `[floorplan]` table of a scenario family file.
fn scenario_table(text: &str) -> FloorPlanConfig {
    let scenario =
        crate::config::Scenario::parse(text, std::path::Path::new("scenario.toml")).unwrap();
    scenario.floorplan.expect("a floor-plan family")
}

#[test]
fn the_scenario_files_write_out_the_defaults() {
    let family = scenario_table(include_str!("../../../scenarios/floorplans.toml"));
    assert_eq!(family, FloorPlanConfig::default());
    let building = scenario_table(include_str!("../../../scenarios/building_130x100.toml"));
    let expected = FloorPlanConfig {
        building_width_min_m: 130.0,
        building_width_max_m: 130.0,
        building_height_min_m: 100.0,
        building_height_max_m: 100.0,
        ..FloorPlanConfig::default()
    };
    assert_eq!(building, expected);
    assert_eq!(FloorPlanConfig::default().validate(), Ok(()));
}

#[test]
fn validate_refuses_each_bad_key() {
    type Edit = fn(&mut FloorPlanConfig);
    let cases: &[(&str, Edit)] = &[
        ("grid_cell_m", |c| c.grid_cell_m = 0.0),
        ("grid_cell_m", |c| c.grid_cell_m = f64::NAN),
        ("grid_cell_m", |c| c.grid_cell_m = 0.001),
        // 130 m at 5 cm is 2600 cells a side.
        ("grid_cell_m", |c| {
            c.building_width_max_m = 130.0;
            c.grid_cell_m = 0.05;
        }),
        ("building_width_max_m", |c| c.building_width_min_m = 70.0),
        ("building_width_max_m", |c| {
            c.building_width_max_m = f64::INFINITY
        }),
        ("building_height_max_m", |c| c.building_height_max_m = 250.0),
        ("building_width_min_m", |c| c.building_width_min_m = 3.0),
        ("building_height_min_m", |c| c.building_height_min_m = -20.0),
        ("outer_wall_thickness_m", |c| {
            c.outer_wall_thickness_m = 0.04
        }),
        ("inner_wall_thickness_m", |c| c.inner_wall_thickness_m = 0.0),
        ("room_side_min_m", |c| c.room_side_min_m = 2.0),
        ("room_side_max_m", |c| c.room_side_max_m = 5.0),
        ("room_side_max_m", |c| c.room_side_min_m = 9.0),
        ("block_depth_max_m", |c| c.block_depth_max_m = 8.0),
        ("block_length_max_m", |c| c.block_length_max_m = 12.0),
        ("corridor_width_min_m", |c| c.corridor_width_min_m = 0.5),
        ("corridor_width_max_m", |c| c.corridor_width_max_m = 1.0),
        ("door_width_min_m", |c| c.door_width_min_m = 0.5),
        // The paper's robot (radius 0.5 m) does not pass a 0.9 m door.
        ("door_width_min_m", |c| c.robot_radius_m = 0.5),
        ("door_width_max_m", |c| {
            c.door_width_min_m = 0.91;
            c.door_width_max_m = 0.95;
        }),
        ("loop_door_probability", |c| c.loop_door_probability = 1.5),
        ("corner_cut_probability", |c| {
            c.corner_cut_probability = f64::NAN
        }),
        ("furniture_per_room_max", |c| {
            c.furniture_per_room_max = 1000
        }),
        ("furniture_per_room_max", |c| c.furniture_per_room_min = 4),
        ("furniture_side_min_m", |c| c.furniture_side_min_m = 0.0),
        ("furniture_side_max_m", |c| c.furniture_side_max_m = 2.8),
        ("door_clearance_m", |c| c.door_clearance_m = -0.1),
        ("door_clearance_m", |c| c.door_clearance_m = 5.0),
        ("robot_radius_m", |c| c.robot_radius_m = 0.0),
    ];
    for (key, edit) in cases {
        let mut cfg = FloorPlanConfig::default();
        edit(&mut cfg);
        let Err(e) = cfg.validate() else {
            panic!("{key}: accepted");
        };
        assert_eq!(e.key, format!("floorplan.{key}"), "{}", e.reason);
        match generate(&cfg, 1, 0) {
            Err(FloorPlanError::Invalid(g)) => assert_eq!(g, e),
            other => panic!("{key}: generate gave {other:?}"),
        }
    }
}
