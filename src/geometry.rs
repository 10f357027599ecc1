//! Planar geometry in the world frame (metres, x right, y up, angles in
//! radians counter-clockwise from +x).
//!
//! Obstacles are convex polygons kept as half-planes: the same
//! representation answers containment, closest points, segment crossing
//! (line of sight) and the MPC's separating half-planes exactly, which is
//! why it is written here in `f64` rather than borrowed from a general
//! collision library.

use serde::Serialize;

/// A point or vector in the world frame, m.
pub type Vec2 = nalgebra::Vector2<f64>;

/// An axis-aligned box, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Aabb {
    pub min: Vec2,
    pub max: Vec2,
}

impl Aabb {
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    /// The box grown by `margin` on every side.
    pub fn grown(&self, margin: f64) -> Aabb {
        let m = Vec2::new(margin, margin);
        Aabb {
            min: self.min - m,
            max: self.max + m,
        }
    }

    pub fn intersects(&self, other: &Aabb) -> bool {
        self.min.x <= other.max.x
            && other.min.x <= self.max.x
            && self.min.y <= other.max.y
            && other.min.y <= self.max.y
    }

    /// Distance from `p` to the box (0 inside), m.
    pub fn distance(&self, p: Vec2) -> f64 {
        let dx = (self.min.x - p.x).max(p.x - self.max.x).max(0.0);
        let dy = (self.min.y - p.y).max(p.y - self.max.y).max(0.0);
        dx.hypot(dy)
    }
}

/// Why a polygon could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolygonError {
    #[error("a polygon needs at least 3 vertices, got {0}")]
    TooFewVertices(usize),
    #[error("the polygon is not convex or has repeated or collinear vertices")]
    NotConvex,
    #[error("a vertex is not a finite number")]
    NotFinite,
}

/// A closed convex polygon, vertices counter-clockwise.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConvexPolygon {
    vertices: Vec<Vec2>,
    /// Outward unit normal of edge i (from vertex i to i + 1).
    #[serde(skip)]
    normals: Vec<Vec2>,
    /// Offset of edge i: the polygon is { p : normals[i]·p ≤ offsets[i] ∀i }.
    #[serde(skip)]
    offsets: Vec<f64>,
    #[serde(skip)]
    aabb: Aabb,
}

/// A half-plane { q : normal·(q − point) ≥ 0 } that excludes an obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeparatingHalfPlane {
    /// Unit normal pointing away from the obstacle.
    pub normal: Vec2,
    /// A point on the boundary line (the obstacle's closest point), m.
    pub point: Vec2,
}

impl ConvexPolygon {
    /// Builds a polygon from its vertices in either winding.
    pub fn new(mut vertices: Vec<Vec2>) -> Result<Self, PolygonError> {
        if vertices.len() < 3 {
            return Err(PolygonError::TooFewVertices(vertices.len()));
        }
        if vertices
            .iter()
            .any(|v| !v.x.is_finite() || !v.y.is_finite())
        {
            return Err(PolygonError::NotFinite);
        }
        let n = vertices.len();
        let cross = |a: Vec2, b: Vec2, c: Vec2| (b - a).perp(&(c - b));
        let turns: Vec<f64> = (0..n)
            .map(|i| cross(vertices[i], vertices[(i + 1) % n], vertices[(i + 2) % n]))
            .collect();
        if turns.iter().all(|&t| t < 0.0) {
            vertices.reverse();
        } else if !turns.iter().all(|&t| t > 0.0) {
            return Err(PolygonError::NotConvex);
        }
        // Every edge turns left; a star-shaped loop would turn more than once around.
        let winding: f64 = (0..n)
            .map(|i| {
                let a = vertices[(i + 1) % n] - vertices[i];
                let b = vertices[(i + 2) % n] - vertices[(i + 1) % n];
                a.perp(&b).atan2(a.dot(&b))
            })
            .sum();
        if (winding - std::f64::consts::TAU).abs() > 1e-6 {
            return Err(PolygonError::NotConvex);
        }
        let mut normals = Vec::with_capacity(n);
        let mut offsets = Vec::with_capacity(n);
        for i in 0..n {
            let e = vertices[(i + 1) % n] - vertices[i];
            let normal = Vec2::new(e.y, -e.x).normalize();
            offsets.push(normal.dot(&vertices[i]));
            normals.push(normal);
        }
        let mut aabb = Aabb {
            min: vertices[0],
            max: vertices[0],
        };
        for v in &vertices {
            aabb.min = aabb.min.inf(v);
            aabb.max = aabb.max.sup(v);
        }
        Ok(Self {
            vertices,
            normals,
            offsets,
            aabb,
        })
    }

    /// A `width` × `height` rectangle centred at `center`, its width along
    /// the direction `angle_rad`.
    pub fn rectangle(center: Vec2, width: f64, height: f64, angle_rad: f64) -> Self {
        let (s, c) = angle_rad.sin_cos();
        let u = Vec2::new(c, s) * (width / 2.0);
        let v = Vec2::new(-s, c) * (height / 2.0);
        Self::new(vec![
            center - u - v,
            center + u - v,
            center + u + v,
            center - u + v,
        ])
        .expect("a rectangle with positive sides is convex")
    }

    /// An axis-aligned rectangle from its corners.
    pub fn from_aabb(aabb: Aabb) -> Self {
        Self::rectangle(
            (aabb.min + aabb.max) / 2.0,
            aabb.max.x - aabb.min.x,
            aabb.max.y - aabb.min.y,
            0.0,
        )
    }

    pub fn vertices(&self) -> &[Vec2] {
        &self.vertices
    }

    pub fn aabb(&self) -> &Aabb {
        &self.aabb
    }

    /// Whether `p` lies in the closed polygon.
    pub fn contains(&self, p: Vec2) -> bool {
        self.normals
            .iter()
            .zip(&self.offsets)
            .all(|(n, &d)| n.dot(&p) <= d)
    }

    /// Whether the polygon and the box share more than a boundary: their
    /// overlap along every separating axis (the box's axes and the
    /// polygon's edge normals) is longer than `tolerance_m`. A box that
    /// only touches an edge or a corner does not overlap.
    pub fn overlaps_aabb(&self, b: &Aabb, tolerance_m: f64) -> bool {
        let a = &self.aabb;
        let on_box_axes = a.min.x + tolerance_m < b.max.x
            && b.min.x + tolerance_m < a.max.x
            && a.min.y + tolerance_m < b.max.y
            && b.min.y + tolerance_m < a.max.y;
        on_box_axes
            && self.normals.iter().zip(&self.offsets).all(|(n, &d)| {
                // The box corner deepest along −n: the box reaches inside the
                // edge's half-plane by d − n·corner.
                let corner = Vec2::new(
                    if n.x > 0.0 { b.min.x } else { b.max.x },
                    if n.y > 0.0 { b.min.y } else { b.max.y },
                );
                n.dot(&corner) + tolerance_m < d
            })
    }

    /// The point of the polygon closest to `p` (`p` itself when inside).
    pub fn closest_point(&self, p: Vec2) -> Vec2 {
        if self.contains(p) {
            return p;
        }
        let n = self.vertices.len();
        let mut best = self.vertices[0];
        let mut best_d2 = f64::INFINITY;
        for i in 0..n {
            let q = closest_on_segment(self.vertices[i], self.vertices[(i + 1) % n], p);
            let d2 = (q - p).norm_squared();
            if d2 < best_d2 {
                best_d2 = d2;
                best = q;
            }
        }
        best
    }

    /// Euclidean distance from `p` to the polygon, 0 inside, m.
    pub fn distance(&self, p: Vec2) -> f64 {
        (self.closest_point(p) - p).norm()
    }

    /// The half-plane through the closest point that keeps `p` and excludes
    /// the polygon. For a point inside, the face of least penetration is used.
    pub fn separating_half_plane(&self, p: Vec2) -> SeparatingHalfPlane {
        let q = self.closest_point(p);
        let d = p - q;
        let dist = d.norm();
        if dist > 1e-9 {
            return SeparatingHalfPlane {
                normal: d / dist,
                point: q,
            };
        }
        let (i, depth) = self
            .normals
            .iter()
            .zip(&self.offsets)
            .map(|(n, &o)| n.dot(&p) - o)
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |best, (i, s)| {
                if s > best.1 {
                    (i, s)
                } else {
                    best
                }
            });
        let normal = self.normals[i];
        SeparatingHalfPlane {
            normal,
            point: p - depth * normal,
        }
    }

    /// Whether the closed segment from `a` to `b` touches the polygon
    /// (Cyrus–Beck clipping against the half-planes).
    pub fn intersects_segment(&self, a: Vec2, b: Vec2) -> bool {
        let d = b - a;
        let (mut t_in, mut t_out) = (0.0f64, 1.0f64);
        for (n, &o) in self.normals.iter().zip(&self.offsets) {
            let num = o - n.dot(&a);
            let den = n.dot(&d);
            if den == 0.0 {
                if num < 0.0 {
                    return false;
                }
            } else {
                let t = num / den;
                if den < 0.0 {
                    t_in = t_in.max(t);
                } else {
                    t_out = t_out.min(t);
                }
                if t_in > t_out {
                    return false;
                }
            }
        }
        true
    }
}

/// The point of segment [a, b] closest to p.
pub fn closest_on_segment(a: Vec2, b: Vec2, p: Vec2) -> Vec2 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    if len2 == 0.0 {
        return a;
    }
    let t = ((p - a).dot(&ab) / len2).clamp(0.0, 1.0);
    a + ab * t
}

/// The axis-aligned box of a segment.
pub fn segment_aabb(a: Vec2, b: Vec2) -> Aabb {
    Aabb {
        min: a.inf(&b),
        max: a.sup(&b),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn segments_cross(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
        let o = |p: Vec2, q: Vec2, r: Vec2| (q - p).perp(&(r - p));
        let (d1, d2, d3, d4) = (o(c, d, a), o(c, d, b), o(a, b, c), o(a, b, d));
        (d1 * d2 <= 0.0) && (d3 * d4 <= 0.0)
    }

    #[test]
    fn rectangle_queries() {
        let r = ConvexPolygon::rectangle(Vec2::new(1.0, 2.0), 4.0, 2.0, 0.0);
        assert!(r.contains(Vec2::new(2.9, 2.9)));
        assert!(!r.contains(Vec2::new(3.1, 2.0)));
        assert!((r.distance(Vec2::new(5.0, 2.0)) - 2.0).abs() < 1e-12);
        assert!((r.distance(Vec2::new(6.0, 7.0)) - 5.0).abs() < 1e-12);
        let h = r.separating_half_plane(Vec2::new(5.0, 2.5));
        assert!((h.normal - Vec2::new(1.0, 0.0)).norm() < 1e-12);
        let inside = r.separating_half_plane(Vec2::new(2.8, 2.0));
        assert!((inside.normal - Vec2::new(1.0, 0.0)).norm() < 1e-12);
        assert!((inside.point - Vec2::new(3.0, 2.0)).norm() < 1e-12);
    }

    #[test]
    fn rotated_rectangle_turns_its_width() {
        let r = ConvexPolygon::rectangle(Vec2::zeros(), 6.0, 2.0, std::f64::consts::FRAC_PI_2);
        assert!((r.aabb().max - Vec2::new(1.0, 3.0)).norm() < 1e-12);
    }

    #[test]
    fn non_convex_is_refused() {
        let v = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(2.0, 0.0),
            Vec2::new(1.0, 0.5),
            Vec2::new(2.0, 2.0),
            Vec2::new(0.0, 2.0),
        ];
        assert_eq!(ConvexPolygon::new(v), Err(PolygonError::NotConvex));
        let cw = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 0.0),
        ];
        assert!(ConvexPolygon::new(cw)
            .unwrap()
            .contains(Vec2::new(0.2, 0.2)));
    }

    #[test]
    fn segment_test_matches_edge_crossing_reference() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..200 {
            let c = Vec2::new(rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0));
            let poly = ConvexPolygon::rectangle(
                c,
                rng.random_range(0.5..4.0),
                rng.random_range(0.5..4.0),
                rng.random_range(-3.2..3.2),
            );
            for _ in 0..50 {
                let a = Vec2::new(rng.random_range(-6.0..6.0), rng.random_range(-6.0..6.0));
                let b = Vec2::new(rng.random_range(-6.0..6.0), rng.random_range(-6.0..6.0));
                let v = poly.vertices();
                let reference = poly.contains(a)
                    || poly.contains(b)
                    || (0..v.len()).any(|i| segments_cross(a, b, v[i], v[(i + 1) % v.len()]));
                assert_eq!(poly.intersects_segment(a, b), reference, "{a:?} {b:?}");
            }
        }
    }
}
