//! The plan in whole cells: a recursive partition of the building into
//! blocks split by corridors and blocks split into rooms, the walls every
//! pair of neighbouring spaces shares, and the doors chosen among them.

use rand::seq::{IndexedRandom, SliceRandom};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::config::floorplan::{CellRange, Cells};
use crate::geometry::{Aabb, Vec2};

/// A corridor lies in the middle third of the block it splits (1/3 to 2/3
/// of the room left to the blocks), so that blocks stay about balanced.
const CORRIDOR_SPLIT_DIVISOR: usize = 3;

/// A half-open rectangle of grid cells: columns `x0..x1`, rows `y0..y1`
/// (rows from the bottom).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Rect {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl Rect {
    pub fn width(&self) -> usize {
        self.x1 - self.x0
    }

    pub fn height(&self) -> usize {
        self.y1 - self.y0
    }

    /// Extent along `axis`: width along x, height along y.
    fn side(&self, axis: Axis) -> usize {
        match axis {
            Axis::X => self.width(),
            Axis::Y => self.height(),
        }
    }

    /// Whether the two share a cell.
    pub fn overlaps(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// The cells common to both, if any.
    pub fn intersection(&self, o: &Rect) -> Option<Rect> {
        let r = Rect {
            x0: self.x0.max(o.x0),
            y0: self.y0.max(o.y0),
            x1: self.x1.min(o.x1),
            y1: self.y1.min(o.y1),
        };
        (r.x0 < r.x1 && r.y0 < r.y1).then_some(r)
    }

    /// Grown by `dx` columns and `dy` rows each side, clipped at 0 (the
    /// caller clips the far side).
    pub fn grown(&self, dx: usize, dy: usize) -> Rect {
        Rect {
            x0: self.x0.saturating_sub(dx),
            y0: self.y0.saturating_sub(dy),
            x1: self.x1 + dx,
            y1: self.y1 + dy,
        }
    }

    /// Every cell `(i, j)`.
    pub fn cells(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        (self.y0..self.y1).flat_map(move |j| (self.x0..self.x1).map(move |i| (i, j)))
    }

    /// The rectangle in the building's frame, m.
    pub fn aabb(&self, cell_m: f64) -> Aabb {
        Aabb {
            min: Vec2::new(self.x0 as f64 * cell_m, self.y0 as f64 * cell_m),
            max: Vec2::new(self.x1 as f64 * cell_m, self.y1 as f64 * cell_m),
        }
    }
}

/// A grid axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Axis {
    X,
    Y,
}

impl Axis {
    fn other(self) -> Axis {
        match self {
            Axis::X => Axis::Y,
            Axis::Y => Axis::X,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kind {
    Room,
    Corridor,
}

/// A room or corridor: its clear interior, wall face to wall face.
#[derive(Debug, Clone, Copy)]
pub(super) struct Space {
    pub rect: Rect,
    pub kind: Kind,
}

/// An opening through a wall: a door (its width drawn in the door range)
/// or the full-width junction where a corridor meets another.
#[derive(Debug, Clone)]
pub(super) struct Opening {
    /// The wall cells removed (for the entrance, those it marks in the
    /// outer wall, which stays shut).
    pub rect: Rect,
    /// The axis across the wall, the direction of passage.
    pub normal: Axis,
    /// The spaces it joins (one for the entrance).
    pub spaces: Vec<usize>,
}

impl Opening {
    /// Clear width, cells.
    pub fn width(&self) -> usize {
        match self.normal {
            Axis::X => self.rect.height(),
            Axis::Y => self.rect.width(),
        }
    }

    /// The cell in the middle of the opening, where the robot passes.
    pub fn middle(&self) -> (usize, usize) {
        let r = &self.rect;
        (r.x0 + (r.width() - 1) / 2, r.y0 + (r.height() - 1) / 2)
    }
}

/// The drawn plan in cells, before furniture.
#[derive(Debug, Clone)]
pub(super) struct Layout {
    /// Building width and height, cells (the grid's size).
    pub width: usize,
    pub height: usize,
    /// The spaces kept (corner rooms cut away are not among them).
    pub spaces: Vec<Space>,
    pub doors: Vec<Opening>,
    pub junctions: Vec<Opening>,
    /// The entrance door, in the outer wall of `spaces[entrance.spaces[0]]`.
    pub entrance: Opening,
    /// The cell just inside the entrance where the team is deployed.
    pub entrance_cell: (usize, usize),
}

/// Two spaces on either side of one inner wall, and the span they share.
#[derive(Debug, Clone, Copy)]
struct Contact {
    a: usize,
    b: usize,
    normal: Axis,
    /// First cell of the wall band across it.
    wall: usize,
    /// The shared span along the wall, cells `lo..hi`.
    lo: usize,
    hi: usize,
}

impl Contact {
    /// The wall cells of the span `lo..hi`.
    fn cut(&self, lo: usize, hi: usize, thickness: usize) -> Rect {
        match self.normal {
            Axis::X => Rect {
                x0: self.wall,
                x1: self.wall + thickness,
                y0: lo,
                y1: hi,
            },
            Axis::Y => Rect {
                x0: lo,
                x1: hi,
                y0: self.wall,
                y1: self.wall + thickness,
            },
        }
    }
}

/// Draws the layout of one building.
pub(super) fn draw(c: &Cells, rng: &mut ChaCha8Rng) -> Layout {
    let width = draw_in(c.width, rng);
    let height = draw_in(c.height, rng);
    let t = c.outer_wall;
    let inside = Rect {
        x0: t,
        y0: t,
        x1: width - t,
        y1: height - t,
    };
    let mut spaces = Vec::new();
    split_blocks(c, inside, Bounds::default(), rng, &mut spaces);
    let contacts = contacts(&spaces, c.inner_wall);
    let kept = cut_corners(c, &spaces, &contacts, inside, rng);
    let live: Vec<&Contact> = contacts.iter().filter(|k| kept[k.a] && kept[k.b]).collect();
    let (doors, junctions) = open_walls(c, &spaces, &live, rng);
    let (entrance, entrance_cell) = draw_entrance(c, &spaces, &kept, inside, rng);
    // Renumber the kept spaces densely.
    let mut index = vec![usize::MAX; spaces.len()];
    let mut kept_spaces = Vec::new();
    for (s, space) in spaces.iter().enumerate().filter(|(s, _)| kept[*s]) {
        index[s] = kept_spaces.len();
        kept_spaces.push(*space);
    }
    let renumber = |mut o: Opening| {
        o.spaces.iter_mut().for_each(|s| *s = index[*s]);
        o
    };
    Layout {
        width,
        height,
        spaces: kept_spaces,
        doors: doors.into_iter().map(renumber).collect(),
        junctions: junctions.into_iter().map(renumber).collect(),
        entrance: renumber(entrance),
        entrance_cell,
    }
}

/// Whether a door fits in the shared span, with a jamb each side.
fn door_fits(c: &Cells, k: &Contact) -> bool {
    k.hi - k.lo >= c.door.min + 2 * c.inner_wall
}

/// Which spaces are kept: each corner room is cut away with its
/// probability, unless the rest would no longer be joined.
fn cut_corners(
    c: &Cells,
    spaces: &[Space],
    contacts: &[Contact],
    inside: Rect,
    rng: &mut ChaCha8Rng,
) -> Vec<bool> {
    let mut kept = vec![true; spaces.len()];
    for corner in corner_rooms(spaces, inside) {
        if rng.random_bool(c.corner_cut_probability) {
            kept[corner] = false;
            let edges: Vec<(usize, usize)> = contacts
                .iter()
                .filter(|k| kept[k.a] && kept[k.b])
                .filter(|k| is_junction(spaces, k) || door_fits(c, k))
                .map(|k| (k.a, k.b))
                .collect();
            if !all_joined(&kept, &edges) {
                kept[corner] = true;
            }
        }
    }
    kept
}

/// The doors and the corridor junctions of the kept spaces' contacts:
/// corridors meeting corridors open full width; then doors on a random
/// spanning tree, rooms onto corridors first (as in a building; rooms with
/// no corridor beside them are reached through their neighbours), and a
/// door off the tree with `loop_door_probability`.
fn open_walls(
    c: &Cells,
    spaces: &[Space],
    live: &[&Contact],
    rng: &mut ChaCha8Rng,
) -> (Vec<Opening>, Vec<Opening>) {
    let mut sets = UnionFind::new(spaces.len());
    let opening = |k: &Contact, lo: usize, hi: usize| Opening {
        rect: k.cut(lo, hi, c.inner_wall),
        normal: k.normal,
        spaces: vec![k.a, k.b],
    };
    let mut junctions = Vec::new();
    for k in live.iter().filter(|k| is_junction(spaces, k)) {
        sets.union(k.a, k.b);
        junctions.push(opening(k, k.lo, k.hi));
    }
    let is_room = |s: usize| spaces[s].kind == Kind::Room;
    let (mut between_rooms, mut to_corridor): (Vec<&Contact>, Vec<&Contact>) = live
        .iter()
        .filter(|k| !is_junction(spaces, k) && door_fits(c, k))
        .partition(|k| is_room(k.a) && is_room(k.b));
    to_corridor.shuffle(rng);
    between_rooms.shuffle(rng);
    let mut doors = Vec::new();
    for k in to_corridor.into_iter().chain(between_rooms) {
        let tree = sets.union(k.a, k.b);
        if tree || rng.random_bool(c.loop_door_probability) {
            let (lo, hi) = draw_door(c, k.lo, k.hi, rng);
            doors.push(opening(k, lo, hi));
        }
    }
    (doors, junctions)
}

pub(super) fn draw_in(r: CellRange, rng: &mut ChaCha8Rng) -> usize {
    rng.random_range(r.min..=r.max)
}

/// Which sides of a block are walls onto a corridor.
#[derive(Debug, Clone, Copy, Default)]
struct Bounds {
    /// The left or the right side.
    x_side: bool,
    /// The bottom or the top side.
    y_side: bool,
}

impl Bounds {
    /// Whether a corridor cut across `axis` would end on a corridor (or be
    /// the first): a cut across x runs along y and ends on the y sides.
    fn joins(&self, axis: Axis) -> bool {
        let first = !self.x_side && !self.y_side;
        first
            || match axis {
                Axis::X => self.y_side,
                Axis::Y => self.x_side,
            }
    }

    /// The bounds of either part of a block cut across `axis`.
    fn cut(self, axis: Axis) -> Bounds {
        match axis {
            Axis::X => Bounds {
                x_side: true,
                ..self
            },
            Axis::Y => Bounds {
                y_side: true,
                ..self
            },
        }
    }
}

/// Splits `block` by corridors, across it while it is longer than
/// `block_length_max` and along it while it is deeper than
/// `block_depth_max`, then into rooms. Every corridor but the first ends
/// on an earlier one, so that the corridors form one network: where the
/// split wanted would run beside an earlier corridor instead, the block is
/// cut the other way (if it can be), or left to rooms.
fn split_blocks(
    c: &Cells,
    block: Rect,
    bounds: Bounds,
    rng: &mut ChaCha8Rng,
    out: &mut Vec<Space>,
) {
    let t = c.inner_wall;
    let long = longer_axis(&block);
    let short = long.other();
    let wanted = [
        (block.side(long) > c.block_length_max).then_some(long),
        (block.side(short) > c.block_depth_max).then_some(short),
    ];
    let splittable = |axis: Axis| block.side(axis) >= 2 * c.room.min + 2 * t + c.corridor.max;
    let axis = match wanted.iter().flatten().find(|&&a| bounds.joins(a)) {
        Some(&axis) => Some(axis),
        None if wanted.iter().any(Option::is_some) => [long, short]
            .into_iter()
            .find(|&a| bounds.joins(a) && splittable(a)),
        None => None,
    };
    let Some(axis) = axis else {
        split_rooms(c, block, rng, out);
        return;
    };
    let side = block.side(axis);
    let corridor = draw_in(c.corridor, rng);
    // side ≥ 2 · room.min + 2t + corridor.max (wanted: side >
    // block_depth_max, validated to be at least that), so the range below
    // is never empty.
    let rest = side - 2 * t - corridor;
    let lo = c.room.min.max(rest / CORRIDOR_SPLIT_DIVISOR);
    let hi = (rest - c.room.min).min(rest - rest / CORRIDOR_SPLIT_DIVISOR);
    let first = rng.random_range(lo..=hi);
    let (a, rest_block) = cut(block, axis, first, t);
    let (hall, b) = cut(rest_block, axis, corridor, t);
    split_blocks(c, a, bounds.cut(axis), rng, out);
    out.push(Space {
        rect: hall,
        kind: Kind::Corridor,
    });
    split_blocks(c, b, bounds.cut(axis), rng, out);
}

/// Splits `block` by walls across its longer side while a side is longer
/// than a room may be; each part keeps at least `room.min`.
fn split_rooms(c: &Cells, block: Rect, rng: &mut ChaCha8Rng, out: &mut Vec<Space>) {
    if block.width() <= c.room.max && block.height() <= c.room.max {
        out.push(Space {
            rect: block,
            kind: Kind::Room,
        });
        return;
    }
    let axis = longer_axis(&block);
    let t = c.inner_wall;
    // side > room.max ≥ 2 · room.min + t (validated): both parts fit.
    let first = rng.random_range(c.room.min..=block.side(axis) - t - c.room.min);
    let (a, b) = cut(block, axis, first, t);
    split_rooms(c, a, rng, out);
    split_rooms(c, b, rng, out);
}

fn longer_axis(r: &Rect) -> Axis {
    if r.width() >= r.height() {
        Axis::X
    } else {
        Axis::Y
    }
}

/// The first `len` cells of `r` along `axis`, and what is left past a wall
/// of `wall` cells.
fn cut(r: Rect, axis: Axis, len: usize, wall: usize) -> (Rect, Rect) {
    match axis {
        Axis::X => (
            Rect {
                x1: r.x0 + len,
                ..r
            },
            Rect {
                x0: r.x0 + len + wall,
                ..r
            },
        ),
        Axis::Y => (
            Rect {
                y1: r.y0 + len,
                ..r
            },
            Rect {
                y0: r.y0 + len + wall,
                ..r
            },
        ),
    }
}

/// Every pair of spaces facing each other across one inner wall.
fn contacts(spaces: &[Space], wall: usize) -> Vec<Contact> {
    let mut out = Vec::new();
    for (a, sa) in spaces.iter().enumerate() {
        for (b, sb) in spaces.iter().enumerate() {
            let (ra, rb) = (&sa.rect, &sb.rect);
            if ra.x1 + wall == rb.x0 {
                let (lo, hi) = (ra.y0.max(rb.y0), ra.y1.min(rb.y1));
                if lo < hi {
                    out.push(Contact {
                        a,
                        b,
                        normal: Axis::X,
                        wall: ra.x1,
                        lo,
                        hi,
                    });
                }
            }
            if ra.y1 + wall == rb.y0 {
                let (lo, hi) = (ra.x0.max(rb.x0), ra.x1.min(rb.x1));
                if lo < hi {
                    out.push(Contact {
                        a,
                        b,
                        normal: Axis::Y,
                        wall: ra.y1,
                        lo,
                        hi,
                    });
                }
            }
        }
    }
    out
}

fn is_junction(spaces: &[Space], k: &Contact) -> bool {
    spaces[k.a].kind == Kind::Corridor && spaces[k.b].kind == Kind::Corridor
}

/// A door's span within the shared span `lo..hi`: its width drawn in the
/// door range as far as the span allows, a wall-thick jamb kept each side
/// so that it never opens at a corner.
fn draw_door(c: &Cells, lo: usize, hi: usize, rng: &mut ChaCha8Rng) -> (usize, usize) {
    let jamb = c.inner_wall;
    let width = rng.random_range(c.door.min..=c.door.max.min(hi - lo - 2 * jamb));
    let start = rng.random_range(lo + jamb..=hi - jamb - width);
    (start, start + width)
}

/// The rooms in the building's four corners that may be cut away: those
/// spanning less than half of both building sides they lie along, so that
/// the footprint keeps the building's full width and height.
fn corner_rooms(spaces: &[Space], inside: Rect) -> Vec<usize> {
    spaces
        .iter()
        .enumerate()
        .filter(|(_, s)| {
            let r = &s.rect;
            let at_x = r.x0 == inside.x0 || r.x1 == inside.x1;
            let at_y = r.y0 == inside.y0 || r.y1 == inside.y1;
            s.kind == Kind::Room
                && at_x
                && at_y
                && 2 * r.width() < inside.width()
                && 2 * r.height() < inside.height()
        })
        .map(|(i, _)| i)
        .collect()
}

/// Whether `edges` join every kept space.
fn all_joined(kept: &[bool], edges: &[(usize, usize)]) -> bool {
    let mut sets = UnionFind::new(kept.len());
    for &(a, b) in edges {
        sets.union(a, b);
    }
    let mut roots = (0..kept.len()).filter(|&s| kept[s]).map(|s| sets.find(s));
    let first = roots.next();
    roots.all(|r| Some(r) == first)
}

/// The entrance door in the outer wall of a kept space (a corridor's end
/// where there is one, as in most buildings, otherwise a room), and the
/// cell in front of it where the robot's centre is clear of the wall.
fn draw_entrance(
    c: &Cells,
    spaces: &[Space],
    kept: &[bool],
    inside: Rect,
    rng: &mut ChaCha8Rng,
) -> (Opening, (usize, usize)) {
    let jamb = c.inner_wall;
    let fits = |span: usize| span >= c.door.min + 2 * jamb;
    // (space, side): 0 left, 1 right, 2 bottom, 3 top.
    let mut sides: Vec<(usize, u8)> = Vec::new();
    for (s, space) in spaces.iter().enumerate().filter(|(s, _)| kept[*s]) {
        let r = &space.rect;
        for (side, on_wall, span) in [
            (0, r.x0 == inside.x0, r.height()),
            (1, r.x1 == inside.x1, r.height()),
            (2, r.y0 == inside.y0, r.width()),
            (3, r.y1 == inside.y1, r.width()),
        ] {
            if on_wall && fits(span) {
                sides.push((s, side));
            }
        }
    }
    let corridors: Vec<(usize, u8)> = sides
        .iter()
        .copied()
        .filter(|&(s, _)| spaces[s].kind == Kind::Corridor)
        .collect();
    let pool = if corridors.is_empty() {
        &sides
    } else {
        &corridors
    };
    // Every building has a room on its outer wall that fits a door
    // (rooms are at least room.min ≥ door.min + 2 jambs, validated).
    let &(s, side) = pool.choose(rng).expect("a space on the outer wall");
    let r = spaces[s].rect;
    let t = c.outer_wall;
    // Far enough from the wall face for the robot's centre (r + √2/2, see
    // clearance::Reach), and a cell more.
    let depth = (c.robot_radius + std::f64::consts::FRAC_1_SQRT_2).ceil() as usize;
    let (rect, normal, cell) = match side {
        0 | 1 => {
            let (lo, hi) = draw_door(c, r.y0, r.y1, rng);
            let (x0, i) = if side == 0 {
                (0, r.x0 + depth)
            } else {
                (r.x1, r.x1 - 1 - depth)
            };
            (
                Rect {
                    x0,
                    x1: x0 + t,
                    y0: lo,
                    y1: hi,
                },
                Axis::X,
                (i, lo + (hi - lo - 1) / 2),
            )
        }
        _ => {
            let (lo, hi) = draw_door(c, r.x0, r.x1, rng);
            let (y0, j) = if side == 2 {
                (0, r.y0 + depth)
            } else {
                (r.y1, r.y1 - 1 - depth)
            };
            (
                Rect {
                    x0: lo,
                    x1: hi,
                    y0,
                    y1: y0 + t,
                },
                Axis::Y,
                (lo + (hi - lo - 1) / 2, j),
            )
        }
    };
    (
        Opening {
            rect,
            normal,
            spaces: vec![s],
        },
        cell,
    )
}

/// Disjoint sets of spaces, for the spanning tree of doors.
struct UnionFind {
    parent: Vec<usize>,
}

impl UnionFind {
    fn new(n: usize) -> Self {
        Self {
            parent: (0..n).collect(),
        }
    }

    fn find(&mut self, mut x: usize) -> usize {
        while self.parent[x] != x {
            self.parent[x] = self.parent[self.parent[x]];
            x = self.parent[x];
        }
        x
    }

    /// Joins the sets of `a` and `b`; false when they were one already.
    fn union(&mut self, a: usize, b: usize) -> bool {
        let (ra, rb) = (self.find(a), self.find(b));
        self.parent[ra] = rb;
        ra != rb
    }
}
