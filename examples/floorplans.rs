//! PNG previews of a floor-plan family's first plans, and the plans as ROS
//! `map_server` files that other tools read (docs/floorplans.md).
//!
//! ```sh
//! cargo run --release --example floorplans -- scenarios/floorplans.toml out/ 6
//! ```
//!
//! writes `out/floorplan_000.png` … one pixel per grid cell, north up:
//! walls black, furniture brown, free space white, doors green, the
//! (shut) entrance door red and the team's depot a red square;
//! `out/floorplan_000.yaml` with its `.pgm` (the same building, for nav2,
//! `wtln episode --map` or any other tool); and prints each plan's size
//! and generation time.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use image::{Rgb, RgbImage};
use wtln::config::Scenario;
use wtln::geometry::Aabb;
use wtln::maps::floorplan::{self, FloorPlan};
use wtln::maps::{ros, Occupancy};

const WALL: Rgb<u8> = Rgb([25, 25, 25]);
const FREE: Rgb<u8> = Rgb([255, 255, 255]);
const FURNITURE: Rgb<u8> = Rgb([150, 105, 60]);
const DOOR: Rgb<u8> = Rgb([40, 170, 70]);
const ENTRANCE: Rgb<u8> = Rgb([220, 30, 30]);
/// Half the side of the depot's mark, pixels.
const DEPOT_MARK_HALF_PX: i64 = 3;

fn main() -> anyhow::Result<()> {
    let usage = "usage: floorplans SCENARIO.toml OUT_DIR COUNT";
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scenario, out, count] = args.as_slice() else {
        anyhow::bail!(usage);
    };
    let count: usize = count.parse().context(usage)?;
    let family = Scenario::load(scenario.as_ref())?;
    let Some(plans) = &family.floorplan else {
        anyhow::bail!("{scenario} has no [floorplan] table: not a floor-plan family");
    };
    let out = PathBuf::from(out);
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    for index in 0..count {
        let started = Instant::now();
        let plan = floorplan::generate(plans, family.seed, index)?;
        let took = started.elapsed();
        let path = out.join(format!("floorplan_{index:03}.png"));
        draw(&plan)
            .save(&path)
            .with_context(|| format!("writing {}", path.display()))?;
        ros::write(&path.with_extension("yaml"), &plan.grid)?;
        let e = plan.grid.extent();
        println!(
            "{}: {:.1} m × {:.1} m, {} rooms, {} corridors, {} doors, {} pieces of furniture, generated in {:.1} ms",
            path.display(),
            e.max.x - e.min.x,
            e.max.y - e.min.y,
            plan.rooms.len(),
            plan.corridors.len(),
            plan.doors.len(),
            plan.furniture.len(),
            took.as_secs_f64() * 1e3
        );
    }
    Ok(())
}

/// One pixel per cell, the grid's top row first.
fn draw(plan: &FloorPlan) -> RgbImage {
    let g = &plan.grid;
    let mut img = RgbImage::from_fn(g.width as u32, g.height as u32, |x, y| {
        match g.get(x as usize, g.height - 1 - y as usize) {
            Occupancy::Free => FREE,
            Occupancy::Occupied | Occupancy::Unknown => WALL,
        }
    });
    let mut fill = |b: &Aabb, colour: Rgb<u8>| {
        for (i, j) in cells_of(plan, b) {
            img.put_pixel(i as u32, (g.height - 1 - j) as u32, colour);
        }
    };
    for piece in &plan.furniture {
        fill(piece, FURNITURE);
    }
    for door in &plan.doors {
        fill(&door.opening, if door.entrance { ENTRANCE } else { DOOR });
    }
    let (ci, cj) = cell_at(plan, plan.entrance.x, plan.entrance.y);
    for dj in -DEPOT_MARK_HALF_PX..=DEPOT_MARK_HALF_PX {
        for di in -DEPOT_MARK_HALF_PX..=DEPOT_MARK_HALF_PX {
            let (i, j) = (ci as i64 + di, cj as i64 + dj);
            if (0..g.width as i64).contains(&i) && (0..g.height as i64).contains(&j) {
                img.put_pixel(i as u32, (g.height as i64 - 1 - j) as u32, ENTRANCE);
            }
        }
    }
    img
}

/// The cell holding the point (x, y), m.
fn cell_at(plan: &FloorPlan, x: f64, y: f64) -> (usize, usize) {
    let r = plan.grid.resolution_m;
    ((x / r).floor() as usize, (y / r).floor() as usize)
}

/// The cells whose centres lie in `b`.
fn cells_of(plan: &FloorPlan, b: &Aabb) -> Vec<(usize, usize)> {
    let r = plan.grid.resolution_m;
    let (i0, j0) = (
        (b.min.x / r).round() as usize,
        (b.min.y / r).round() as usize,
    );
    let (i1, j1) = (
        (b.max.x / r).round() as usize,
        (b.max.y / r).round() as usize,
    );
    (j0..j1)
        .flat_map(|j| (i0..i1).map(move |i| (i, j)))
        .collect()
}
