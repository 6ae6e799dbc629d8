//! An arm link's image: the convex hull of its two end disks (a tapered capsule in pixels),
//! its signed distance for the anti-aliased coverage and its outline for the footprint.
//!
//! In the frame with `c1` at the origin and the axis `s` towards `c2` (at distance `d`), the
//! upper outer tangent has the outward unit normal `m = (b, a)` with `b = (r1 - r2) / d`,
//! `a = sqrt(1 - b^2)` (the line `q . m = r1` lies at `r2` from `c2`); it touches circle 1 at
//! `r1 m` and circle 2 at `c2 + r2 m`, and runs along `u = (a, -b)` for `d a`.

use super::coverage::Disk;

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct TaperedCapsule {
    pub a: Disk,
    pub b: Disk,
    /// The larger disk if it contains the other (the hull is then that disk).
    containing: Option<Disk>,
    /// Unit axis from `a` to `b`, their distance, and the tangent's normal `(b, a)` above.
    axis: (f64, f64),
    d: f64,
    m: (f64, f64),
}

impl TaperedCapsule {
    pub fn new(a: Disk, b: Disk) -> Self {
        let (ex, ey) = (b.u - a.u, b.v - a.v);
        let d = (ex * ex + ey * ey).sqrt();
        let (big, small) = if a.r_px >= b.r_px { (a, b) } else { (b, a) };
        let containing = (d + small.r_px <= big.r_px || d < 1e-9).then_some(big);
        let mb = if containing.is_some() { 0.0 } else { (a.r_px - b.r_px) / d };
        let axis = if containing.is_some() { (1.0, 0.0) } else { (ex / d, ey / d) };
        Self { a, b, containing, axis, d, m: (mb, (1.0 - mb * mb).max(0.0).sqrt()) }
    }

    /// Signed distance (px) from `(x, y)` to the outline: negative inside.
    #[inline]
    pub fn signed_distance(&self, x: f64, y: f64) -> f64 {
        let (px, py) = (x - self.a.u, y - self.a.v);
        if let Some(c) = &self.containing {
            let (dx, dy) = (x - c.u, y - c.v);
            return (dx * dx + dy * dy).sqrt() - c.r_px;
        }
        let (ex, ey) = self.axis;
        let s = px * ex + py * ey;
        let t = (py * ex - px * ey).abs();
        let (b, a) = self.m;
        let k = s * a - t * b;
        if k < 0.0 {
            (s * s + t * t).sqrt() - self.a.r_px
        } else if k > self.d * a {
            ((s - self.d) * (s - self.d) + t * t).sqrt() - self.b.r_px
        } else {
            s * b + t * a - self.a.r_px
        }
    }

    /// A closed polygon on the outline whose edges stay within 0.1 px of it: each arc in chords
    /// of at most that sagitta, each straight side one edge.
    pub fn outline(&self) -> Vec<(f64, f64)> {
        use std::f64::consts::PI;
        // The points `r (cos th, sin th)` of an arc from `from` towards `to` (its end excluded),
        // the angles by rotation: one sincos per arc, not per vertex.
        let arc = |c: &Disk, from: f64, to: f64, out: &mut Vec<(f64, f64)>| {
            // chord sagitta r (1 - cos(step / 2)) <= 0.1 px
            let r = c.r_px.max(1e-9);
            let step = (2.0 * (1.0 - 0.1 / r).max(-1.0).acos()).max(1e-3);
            let n = ((to - from).abs() / step).ceil().max(1.0) as usize;
            let ((sin_d, cos_d), (mut sin_t, mut cos_t)) = (((to - from) / n as f64).sin_cos(), from.sin_cos());
            for _ in 0..n {
                out.push((r * cos_t, r * sin_t));
                (cos_t, sin_t) = (cos_t * cos_d - sin_t * sin_d, sin_t * cos_d + cos_t * sin_d);
            }
        };
        let mut out = Vec::new();
        if let Some(c) = self.containing {
            let mut pts = Vec::new();
            arc(&c, 0.0, 2.0 * PI, &mut pts);
            out.extend(pts.iter().map(|&(s, t)| (c.u + s, c.v + t)));
            return out;
        }
        let (ex, ey) = self.axis;
        let d = self.d;
        let local = |c: &Disk, (s, t): (f64, f64)| (c.u + s * ex - t * ey, c.v + s * ey + t * ex);
        let to_image = |c: &Disk, th: f64, r: f64| local(c, (r * th.cos(), r * th.sin()));
        let th0 = ((self.a.r_px - self.b.r_px) / d).clamp(-1.0, 1.0).acos();
        // circle 2 from the upper tangent (th0) down through its far side to the lower (-th0),
        // the lower straight edge back to circle 1, its far side, the upper straight edge
        let mut pts = Vec::new();
        arc(&self.b, th0, -th0, &mut pts);
        out.extend(pts.iter().map(|&p| local(&self.b, p)));
        out.push(to_image(&self.b, -th0, self.b.r_px));
        pts.clear();
        arc(&self.a, -th0, th0 - 2.0 * PI, &mut pts);
        out.extend(pts.iter().map(|&p| local(&self.a, p)));
        out.push(to_image(&self.a, th0, self.a.r_px));
        out
    }

    /// The bounding box `(x0, y0, x1, y1)` of the hull.
    pub fn bounds(&self) -> (f64, f64, f64, f64) {
        let (a, b) = (&self.a, &self.b);
        ((a.u - a.r_px).min(b.u - b.r_px), (a.v - a.r_px).min(b.v - b.r_px), (a.u + a.r_px).max(b.u + b.r_px), (a.v + a.r_px).max(b.v + b.r_px))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn capsule() -> TaperedCapsule {
        TaperedCapsule::new(Disk { u: 10.0, v: 20.0, r_px: 6.0 }, Disk { u: 50.0, v: 50.0, r_px: 3.0 })
    }

    #[test]
    fn distance_is_zero_on_the_outline_and_matches_the_circles_and_tangents() {
        let c = capsule();
        // The outline's vertices lie on it, and every edge within 0.1 px of it (its midpoint,
        // the farthest point of a chord, inside by at most that); the two sides are one edge each.
        let poly = c.outline();
        for (k, p) in poly.iter().enumerate() {
            assert!(c.signed_distance(p.0, p.1).abs() < 1e-9, "vertex {k} {p:?}: {}", c.signed_distance(p.0, p.1));
            let q = poly[(k + 1) % poly.len()];
            let mid = c.signed_distance(0.5 * (p.0 + q.0), 0.5 * (p.1 + q.1));
            assert!((-0.1..=1e-9).contains(&mid), "edge {k}: midpoint {mid} px from the outline");
        }
        let long = (0..poly.len()).filter(|&k| (poly[(k + 1) % poly.len()].0 - poly[k].0).hypot(poly[(k + 1) % poly.len()].1 - poly[k].1) > 30.0).count();
        assert_eq!(long, 2);
        // Behind circle 1 (away from circle 2): distance to that circle.
        assert!((c.signed_distance(10.0 - 8.0 * 0.8, 20.0 - 8.0 * 0.6) - 2.0).abs() < 1e-12);
        // Beyond circle 2, on the axis.
        assert!((c.signed_distance(50.0 + 5.0 * 0.8, 50.0 + 5.0 * 0.6) - 2.0).abs() < 1e-12);
        // The centres are inside by their radii.
        assert!((c.signed_distance(10.0, 20.0) + 6.0).abs() < 1e-12);
        assert!((c.signed_distance(50.0, 50.0) + 3.0).abs() < 1e-12);
        // Equal radii: a stadium; beside its middle the distance is the offset minus r.
        let s = TaperedCapsule::new(Disk { u: 0.0, v: 0.0, r_px: 4.0 }, Disk { u: 30.0, v: 0.0, r_px: 4.0 });
        assert!((s.signed_distance(15.0, 7.0) - 3.0).abs() < 1e-12);
        assert!((s.signed_distance(15.0, -1.0) + 3.0).abs() < 1e-12);
    }

    #[test]
    fn a_contained_disk_leaves_the_larger_circle() {
        let c = TaperedCapsule::new(Disk { u: 0.0, v: 0.0, r_px: 10.0 }, Disk { u: 3.0, v: 0.0, r_px: 2.0 });
        assert!((c.signed_distance(0.0, 12.0) - 2.0).abs() < 1e-12);
        assert!(c.outline().iter().all(|p| (p.0.hypot(p.1) - 10.0).abs() < 1e-9));
    }

    /// The polygon's area (shoelace) approaches the hull's: two half disks' worth of the end
    /// circles plus the trapezoid between the tangent points, within the chords' sagitta.
    #[test]
    fn outline_area_matches_the_hull() {
        let s = TaperedCapsule::new(Disk { u: 0.0, v: 0.0, r_px: 5.0 }, Disk { u: 40.0, v: 0.0, r_px: 5.0 });
        let poly = s.outline();
        let area: f64 = (0..poly.len()).map(|k| {
            let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
            p.0 * q.1 - q.0 * p.1
        }).sum::<f64>().abs() * 0.5;
        let exact = std::f64::consts::PI * 25.0 + 40.0 * 10.0;
        // the chords lose at most 0.1 px of depth along the 31 px of arc length
        assert!(area < exact && exact - area < 0.1 * 2.0 * std::f64::consts::PI * 5.0, "{area} vs {exact}");
    }
}
