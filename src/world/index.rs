//! A spatial index of the world's shapes: which of them may reach into a
//! box. A building read from an occupancy map has thousands of rectangles,
//! and every sensor ray, MPC constraint and clearance query would otherwise
//! test them all.
//!
//! Shapes are bucketed on a uniform grid of square buckets by their
//! bounding boxes. With few shapes (the paper's boxes and four walls) every
//! query returns all of them instead: as cheap as a bucket lookup, and the
//! paper's world runs exactly as it did before the index.

use std::ops::Range;

use crate::geometry::{Aabb, ConvexPolygon, Vec2};

/// At most this many shapes are scanned without buckets.
const LINEAR_SCAN_MAX_SHAPES: usize = 16;

/// Side of a bucket, m: about half the sensor's range, so that a sensor
/// query touches some 16 buckets and a bucket holds a room's walls.
const BUCKET_M: f64 = 2.0;

/// The shapes' buckets (compressed rows: the shapes of bucket `b` are
/// `ids[starts[b]..starts[b + 1]]`, ascending).
#[derive(Debug, Clone)]
pub struct ShapeIndex {
    shapes: usize,
    buckets: Option<Buckets>,
}

#[derive(Debug, Clone)]
struct Buckets {
    /// Lower-left corner of bucket (0, 0), m.
    origin: Vec2,
    cols: usize,
    rows: usize,
    starts: Vec<u32>,
    ids: Vec<u32>,
}

/// The shapes a query may meet, in ascending index order.
pub enum Candidates {
    All(Range<usize>),
    Listed(std::vec::IntoIter<usize>),
}

impl Iterator for Candidates {
    type Item = usize;

    fn next(&mut self) -> Option<usize> {
        match self {
            Candidates::All(r) => r.next(),
            Candidates::Listed(l) => l.next(),
        }
    }
}

impl Buckets {
    /// Bucket columns and rows that `area` touches (clamped to the grid).
    fn span(&self, area: &Aabb) -> (Range<usize>, Range<usize>) {
        let index = |v: f64, origin: f64, n: usize| {
            (((v - origin) / BUCKET_M).floor().max(0.0) as usize).min(n - 1)
        };
        let (o, c, r) = (self.origin, self.cols, self.rows);
        (
            index(area.min.x, o.x, c)..index(area.max.x, o.x, c) + 1,
            index(area.min.y, o.y, r)..index(area.max.y, o.y, r) + 1,
        )
    }
}

impl ShapeIndex {
    /// Indexes `shapes` over `extent`, the world's rectangle (shapes that
    /// reach beyond it, the walls, are clamped into its border buckets).
    pub fn new(extent: &Aabb, shapes: &[ConvexPolygon]) -> Self {
        if shapes.len() <= LINEAR_SCAN_MAX_SHAPES {
            return Self {
                shapes: shapes.len(),
                buckets: None,
            };
        }
        let size = extent.max - extent.min;
        let count = |v: f64| ((v / BUCKET_M).ceil() as usize).max(1);
        let mut b = Buckets {
            origin: extent.min,
            cols: count(size.x),
            rows: count(size.y),
            starts: Vec::new(),
            ids: Vec::new(),
        };
        let mut lists = vec![Vec::new(); b.cols * b.rows];
        for (k, s) in shapes.iter().enumerate() {
            let (cols, rows) = b.span(s.aabb());
            for j in rows {
                for i in cols.clone() {
                    lists[j * b.cols + i].push(k as u32);
                }
            }
        }
        b.starts.push(0);
        for list in &lists {
            b.ids.extend_from_slice(list);
            b.starts.push(b.ids.len() as u32);
        }
        Self {
            shapes: shapes.len(),
            buckets: Some(b),
        }
    }

    /// Every shape whose bounding box may meet `area`, each once, in
    /// ascending order; a superset of those that do.
    pub fn near(&self, area: &Aabb) -> Candidates {
        let Some(b) = &self.buckets else {
            return Candidates::All(0..self.shapes);
        };
        let (cols, rows) = b.span(area);
        let mut found = Vec::new();
        for j in rows {
            for i in cols.clone() {
                let k = j * b.cols + i;
                let ids = &b.ids[b.starts[k] as usize..b.starts[k + 1] as usize];
                found.extend(ids.iter().map(|&id| id as usize));
            }
        }
        found.sort_unstable();
        found.dedup();
        Candidates::Listed(found.into_iter())
    }

    /// Whether [`near`](Self::near) returns every shape whatever the area.
    pub fn scans_all(&self) -> bool {
        self.buckets.is_none()
    }

    /// The radius, m, beyond which a search around any point of the
    /// extent has seen every bucket: the extent's diagonal.
    pub fn covering_radius(&self) -> f64 {
        self.buckets.as_ref().map_or(0.0, |b| {
            BUCKET_M * ((b.cols * b.cols + b.rows * b.rows) as f64).sqrt()
        })
    }

    /// A first search radius for nearest-shape queries, m.
    pub fn bucket_m(&self) -> f64 {
        BUCKET_M
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn near_returns_every_shape_whose_box_meets_the_area() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let extent = Aabb {
            min: Vec2::new(-3.0, 5.0),
            max: Vec2::new(37.0, 26.0),
        };
        let shapes: Vec<ConvexPolygon> = (0..300)
            .map(|_| {
                ConvexPolygon::rectangle(
                    Vec2::new(rng.random_range(-5.0..40.0), rng.random_range(3.0..28.0)),
                    rng.random_range(0.1..6.0),
                    rng.random_range(0.1..3.0),
                    rng.random_range(-1.6..1.6),
                )
            })
            .collect();
        let index = ShapeIndex::new(&extent, &shapes);
        assert!(!index.scans_all());
        for _ in 0..200 {
            let c = Vec2::new(rng.random_range(-6.0..40.0), rng.random_range(2.0..29.0));
            let area = Aabb {
                min: c,
                max: c + Vec2::new(rng.random_range(0.0..8.0), rng.random_range(0.0..8.0)),
            };
            let found: Vec<usize> = index.near(&area).collect();
            assert!(
                found.windows(2).all(|w| w[0] < w[1]),
                "ascending, once each"
            );
            for (k, s) in shapes.iter().enumerate() {
                if s.aabb().intersects(&area) {
                    assert!(found.contains(&k), "shape {k} missed for {area:?}");
                }
            }
        }
        let few = ShapeIndex::new(&extent, &shapes[..5]);
        assert!(few.scans_all());
        assert_eq!(few.near(&extent).collect::<Vec<_>>(), vec![0, 1, 2, 3, 4]);
    }
}
