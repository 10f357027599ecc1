//! Furniture: axis-aligned rectangles in rooms, each kept only if the room
//! stays one region the robot reaches in full, with its doors clear.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::clearance::{Reach, Window};
use super::layout::{draw_in, Axis, Kind, Layout, Opening, Rect};
use crate::config::floorplan::Cells;
use crate::maps::{Occupancy, OccupancyGrid};

/// Positions tried for one piece before it is skipped (the rules of
/// [`Room::draw_piece`] and the doors' boxes refuse about two in three).
const FURNITURE_TRIES: usize = 24;

/// Places each room's furniture in `grid` (rooms in layout order, from the
/// shared `rng`) and returns the pieces kept.
pub(super) fn furnish(
    grid: &mut OccupancyGrid,
    layout: &Layout,
    c: &Cells,
    reach: Reach,
    rng: &mut ChaCha8Rng,
) -> Vec<Rect> {
    let mut by_space: Vec<Vec<&Opening>> = vec![Vec::new(); layout.spaces.len()];
    for door in &layout.doors {
        for &s in &door.spaces {
            by_space[s].push(door);
        }
    }
    let entrance_space = layout.entrance.spaces[0];
    let mut kept = Vec::new();
    for (s, space) in layout.spaces.iter().enumerate() {
        if space.kind != Kind::Room {
            continue;
        }
        let room = Room {
            rect: space.rect,
            doors: &by_space[s],
            entrance: (s == entrance_space).then_some((&layout.entrance, layout.entrance_cell)),
        };
        let pieces = rng.random_range(c.furniture_per_room.clone());
        let mut placed: Vec<Rect> = Vec::new();
        for _ in 0..pieces {
            if let Some(piece) = room.place_one(&placed, c, rng) {
                paint(grid, &piece, Occupancy::Occupied);
                placed.push(piece);
            }
        }
        // The rules make the room pass; the check makes sure, taking the
        // last pieces back while it fails (the bare room passes).
        while !placed.is_empty() && !room.still_open(grid, c, reach) {
            let last = placed.pop().expect("not empty");
            paint(grid, &last, Occupancy::Free);
        }
        kept.extend(placed);
    }
    kept
}

/// A room and what its furniture must leave clear.
struct Room<'a> {
    rect: Rect,
    /// Its doors to other spaces.
    doors: &'a [&'a Opening],
    /// The entrance door and the team's deployment cell, if they are here.
    entrance: Option<(&'a Opening, (usize, usize))>,
}

impl Room<'_> {
    /// Tries positions for one piece; the first that keeps out of the doors'
    /// boxes and a robot's passage from the other pieces.
    fn place_one(&self, placed: &[Rect], c: &Cells, rng: &mut ChaCha8Rng) -> Option<Rect> {
        let side = c.robot_radius.ceil() as usize;
        let zones: Vec<Rect> = self
            .doors
            .iter()
            .copied()
            .chain(self.entrance.map(|(door, _)| door))
            .filter_map(|d| {
                let grown = match d.normal {
                    Axis::X => d.rect.grown(c.door_clearance, side),
                    Axis::Y => d.rect.grown(side, c.door_clearance),
                };
                grown.intersection(&self.rect)
            })
            .collect();
        (0..FURNITURE_TRIES).find_map(|_| {
            let piece = self.draw_piece(c, rng);
            let clear_of_doors = zones.iter().all(|z| !z.overlaps(&piece));
            let apart = placed.iter().all(|p| apart(p, &piece, c.passage));
            (clear_of_doors && apart).then_some(piece)
        })
    }

    /// A piece flush with a wall or clear of it by a robot's passage, along
    /// each axis: a narrower gap would be a pocket the robot cannot enter.
    fn draw_piece(&self, c: &Cells, rng: &mut ChaCha8Rng) -> Rect {
        let (w, h) = (
            draw_in(c.furniture_side, rng),
            draw_in(c.furniture_side, rng),
        );
        let x0 = place(self.rect.x0, self.rect.x1, w, c.passage, rng);
        let y0 = place(self.rect.y0, self.rect.y1, h, c.passage, rng);
        Rect {
            x0,
            y0,
            x1: x0 + w,
            y1: y0 + h,
        }
    }

    /// Whether the robot still reaches every free cell of the room from one
    /// connected region through each door's middle (and the entrance cell).
    fn still_open(&self, grid: &OccupancyGrid, c: &Cells, reach: Reach) -> bool {
        // Far enough past the room's walls that every obstacle and centre
        // that matters to the room's cells and door cells lies within.
        let margin = c.inner_wall.max(c.outer_wall) + c.robot_radius.ceil() as usize + 2;
        let area = self.rect.grown(margin, margin);
        // The entrance door stays shut: only the inner doors' cells join
        // the room.
        let parts: Vec<Rect> = std::iter::once(self.rect)
            .chain(self.doors.iter().map(|d| d.rect))
            .collect();
        let window = Window::of_grid(grid, area, Some(&parts));
        let (ox, oy) = (area.x0, area.y0);
        let anchors: Vec<usize> = self
            .doors
            .iter()
            .map(|d| d.middle())
            .chain(self.entrance.map(|(_, cell)| cell))
            .map(|(i, j)| (j - oy) * window.width + (i - ox))
            .collect();
        window.check(&anchors, reach).is_ok()
    }
}

/// Start of a piece `len` long in `lo..hi`: flush with the low or high
/// wall, or (where it fits) anywhere leaving a robot's passage each side.
fn place(lo: usize, hi: usize, len: usize, passage: usize, rng: &mut ChaCha8Rng) -> usize {
    let floating = hi - lo >= len + 2 * passage;
    match rng.random_range(0..if floating { 3 } else { 2 }) {
        0 => lo,
        1 => hi - len,
        _ => rng.random_range(lo + passage..=hi - passage - len),
    }
}

/// Whether `gap` cells at least part the two along some axis.
fn apart(p: &Rect, q: &Rect, gap: usize) -> bool {
    p.x1 + gap <= q.x0 || q.x1 + gap <= p.x0 || p.y1 + gap <= q.y0 || q.y1 + gap <= p.y0
}

pub(super) fn paint(grid: &mut OccupancyGrid, r: &Rect, value: Occupancy) {
    for (i, j) in r.cells() {
        grid.set(i, j, value);
    }
}
