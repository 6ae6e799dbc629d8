//! Self-filtering: a robot knows its own joint angles, so it can place its links and bat (its
//! URDF model, by forward kinematics) in each camera's view and drop the events its own body
//! explains before a tracker sees them, as real robots mask their own body out of their
//! sensors. What is left is the ball, the static scene's noise, and whatever the model misses.
//!
//! The test is per event and in 3D: the ray through the event's pixel centre is kept unless it
//! passes within a part's radius (plus `margin_px` at the part's depth) of a link's axis, or
//! through (or within the margin of the rim of) the bat's blade. The margin covers the
//! renderer's and a lens's edge blur: a pixel partly covered by a moving edge changes brightness
//! and fires up to about a pixel beyond the geometric outline.

use crate::Event;
use nalgebra::{Point3, Vector3};
use vocabulary::Pinhole;

/// One part of the robot's body as its model places it at one instant (world frame, m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BodyPart {
    /// A link: the segment `a`-`b` swept by a sphere of `radius_m`.
    Link {
        a: Point3<f64>,
        b: Point3<f64>,
        radius_m: f64,
    },
    /// The bat's blade: a flat disk.
    Blade {
        center: Point3<f64>,
        normal: Vector3<f64>,
        radius_m: f64,
    },
}

/// The self-filter's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SelfFilter {
    /// Pixels around each part's outline that are masked too.
    pub margin_px: f64,
    /// The body is placed once per bucket of this many us (at its middle): the events of one
    /// bucket are tested against one pose. 250 us moves a 5 m/s bat 1.25 mm.
    pub bucket_us: i64,
}

impl Default for SelfFilter {
    fn default() -> Self {
        Self {
            margin_px: 1.5,
            bucket_us: 250,
        }
    }
}

/// A body part in one camera's frame (x right, y down, z forward), ready for ray tests.
#[derive(Clone, Copy, Debug)]
enum CamPart {
    Link {
        a: Vector3<f64>,
        ab: Vector3<f64>,
        ab2: f64,
        radius: f64,
    },
    Blade {
        c: Vector3<f64>,
        n: Vector3<f64>,
        radius: f64,
    },
}

/// The image box `[u0, u1] x [v0, v1]` (px) that contains a part's grown image: the projected
/// corners of its camera-frame bounding box, which lies wholly in front of the camera (else
/// the whole plane).
type ImageBox = [f64; 4];

fn image_box(pinhole: &Pinhole, lo: Vector3<f64>, hi: Vector3<f64>, margin_px: f64) -> ImageBox {
    if lo.z <= 1e-3 {
        return [f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY];
    }
    let mut b = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
    for k in 0..8 {
        let c = Vector3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        let (u, v) = (pinhole.fx * c.x / c.z + pinhole.cx, pinhole.fy * c.y / c.z + pinhole.cy);
        b = [b[0].min(u), b[1].max(u), b[2].min(v), b[3].max(v)];
    }
    // the margin, and a pixel for the ray tests' rounding
    let g = margin_px + 1.0;
    [b[0] - g, b[1] + g, b[2] - g, b[3] + g]
}

/// The body in one camera's frame at one instant.
#[derive(Clone, Debug, Default)]
pub struct Silhouette {
    parts: Vec<(ImageBox, CamPart)>,
    /// The union of the parts' boxes: most events (the ball's) lie outside it.
    bounds: ImageBox,
    /// The margin in m per m of depth (`margin_px / fx`).
    margin_per_m: f64,
}

impl Silhouette {
    /// The `parts` seen by `pinhole`, grown by `margin_px`.
    pub fn new(pinhole: &Pinhole, parts: &[BodyPart], margin_px: f64) -> Self {
        let mut s = Self::default();
        s.set(pinhole, parts, margin_px);
        s
    }

    /// [`Silhouette::new`] in place (its buffer reused).
    pub fn set(&mut self, pinhole: &Pinhole, parts: &[BodyPart], margin_px: f64) {
        self.margin_per_m = margin_px / pinhole.fx;
        self.parts.clear();
        self.parts.extend(parts.iter().map(|p| match *p {
            BodyPart::Link { a, b, radius_m } => {
                let (a, b) = (pinhole.to_camera(&a), pinhole.to_camera(&b));
                let r = Vector3::repeat(radius_m);
                let ab = b - a;
                let part = CamPart::Link {
                    a,
                    ab,
                    ab2: ab.norm_squared(),
                    radius: radius_m,
                };
                (image_box(pinhole, a.inf(&b) - r, a.sup(&b) + r, margin_px), part)
            }
            BodyPart::Blade {
                center,
                normal,
                radius_m,
            } => {
                let c = pinhole.to_camera(&center);
                let r = Vector3::repeat(radius_m);
                let part = CamPart::Blade {
                    c,
                    n: (pinhole.r_cw * normal).normalize(),
                    radius: radius_m,
                };
                (image_box(pinhole, c - r, c + r, margin_px), part)
            }
        }));
        self.bounds = self.parts.iter().fold(
            [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY],
            |u, (b, _)| [u[0].min(b[0]), u[1].max(b[1]), u[2].min(b[2]), u[3].max(b[3])],
        );
    }

    /// Whether the ray along `d` (camera frame, unit length, from the camera's centre) meets
    /// `part` grown by the margin.
    fn part_covers(&self, part: &CamPart, d: &Vector3<f64>) -> bool {
        match *part {
            CamPart::Link { a, ab, ab2, radius } => {
                // the closest points of the ray t d (t >= 0) and the segment a + s ab
                let (dd_ab, d_a, ab_a) = (d.dot(&ab), d.dot(&a), ab.dot(&a));
                let denom = ab2 - dd_ab * dd_ab;
                let mut s = if ab2 == 0.0 {
                    0.0
                } else if denom > 1e-12 * ab2 {
                    ((dd_ab * d_a - ab_a) / denom).clamp(0.0, 1.0)
                } else {
                    0.0 // parallel: any point of the segment, the ray's closest point follows
                };
                let mut t = d_a + s * dd_ab;
                if t < 0.0 {
                    t = 0.0;
                    s = if ab2 > 0.0 { (-ab_a / ab2).clamp(0.0, 1.0) } else { 0.0 };
                }
                let q = a + ab * s;
                let gap = (d * t - q).norm();
                gap <= radius + self.margin_per_m * q.z.max(0.0)
            }
            CamPart::Blade { c, n, radius } => {
                let dn = d.dot(&n);
                if dn.abs() > 1e-9 {
                    let t = c.dot(&n) / dn;
                    if t > 0.0 {
                        let p = d * t;
                        if (p - c).norm() <= radius + self.margin_per_m * p.z {
                            return true;
                        }
                    }
                }
                // else (seen edge-on, or just past the rim) the disk's point nearest the ray's
                // point abreast of the centre, within the margin of the ray
                let q = d * d.dot(&c).max(0.0);
                let mut p = q - n * n.dot(&(q - c));
                let r = (p - c).norm();
                if r > radius {
                    p = c + (p - c) * (radius / r);
                }
                let gap = (d * d.dot(&p).max(0.0) - p).norm();
                gap <= self.margin_per_m * p.z.max(0.0)
            }
        }
    }

    /// Whether pixel `(x, y)` of an ideal-lens `pinhole` (its centre's ray) sees the body.
    pub fn covers(&self, pinhole: &Pinhole, x: u16, y: u16) -> bool {
        let ray = (
            (x as f64 + 0.5 - pinhole.cx) / pinhole.fx,
            (y as f64 + 0.5 - pinhole.cy) / pinhole.fy,
        );
        self.covers_ray(pinhole, ray)
    }

    /// Whether the ray `(xn, yn, 1)` (ideal normalised coordinates of `pinhole`: a pixel's
    /// centre undistorted) sees the body.
    pub fn covers_ray(&self, pinhole: &Pinhole, (xn, yn): (f64, f64)) -> bool {
        let (u, v) = (pinhole.fx * xn + pinhole.cx, pinhole.fy * yn + pinhole.cy);
        let inside = |b: &ImageBox| !(u < b[0] || u > b[1] || v < b[2] || v > b[3]);
        if !inside(&self.bounds) {
            return false;
        }
        let mut ray = None;
        self.parts.iter().any(|(b, part)| {
            if !inside(b) {
                return false;
            }
            let d = ray.get_or_insert_with(|| Vector3::new(xn, yn, 1.0).normalize());
            self.part_covers(part, d)
        })
    }
}

impl SelfFilter {
    /// Drops from `events` (in time order) those the body explains at their instant:
    /// `body_at(t_us, parts)` places the body (the robot's model at its encoders' readings)
    /// into `parts` (cleared); `ray(x, y)` is pixel `(x, y)`'s centre in `pinhole`'s ideal
    /// normalised coordinates (its calibrated lens undone). Returns how many were dropped, and
    /// appends them to `dropped` if given.
    pub fn retain(
        &self,
        pinhole: &Pinhole,
        ray: impl Fn(u16, u16) -> (f64, f64),
        events: &mut Vec<Event>,
        mut body_at: impl FnMut(f64, &mut Vec<BodyPart>),
        mut dropped: Option<&mut Vec<Event>>,
    ) -> usize {
        let n = events.len();
        let mut bucket = i64::MIN;
        let (mut parts, mut silhouette) = (Vec::new(), Silhouette::default());
        events.retain(|e| {
            let b = e.t_us.div_euclid(self.bucket_us);
            if b != bucket {
                bucket = b;
                let mid = (b * self.bucket_us) as f64 + 0.5 * self.bucket_us as f64;
                parts.clear();
                body_at(mid, &mut parts);
                silhouette.set(pinhole, &parts, self.margin_px);
            }
            let covered = silhouette.covers_ray(pinhole, ray(e.x, e.y));
            if covered && let Some(d) = dropped.as_mut() {
                d.push(*e);
            }
            !covered
        });
        n - events.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 346 x 260 camera at the origin looking along +y (image right = +x, down = -z).
    fn camera() -> Pinhole {
        Pinhole::look_at(
            346,
            260,
            216.0,
            Point3::origin(),
            Point3::new(0.0, 1.0, 0.0),
            Vector3::z(),
        )
    }

    /// The covered pixels of row `y`, as `(first, last)`.
    fn row_extent(s: &Silhouette, cam: &Pinhole, y: u16) -> Option<(u16, u16)> {
        let xs: Vec<u16> = (0..cam.width).filter(|&x| s.covers(cam, x, y)).collect();
        Some((*xs.first()?, *xs.last()?))
    }

    /// A vertical link 2 m ahead, 4 cm in radius: at f = 216 px its image is 2 f r / z = 8.64 px
    /// wide, centred on the principal point (u = 173); with a 1.5 px margin the covered pixel
    /// centres are those within 4.32 + 1.5 = 5.82 px of u = 173: x + 0.5 in [167.18, 178.82],
    /// x = 167..=178. Off the segment's ends only the margin's and radius's round caps remain.
    #[test]
    fn a_link_masks_its_projected_width_plus_the_margin() {
        let cam = camera();
        let link = BodyPart::Link {
            a: Point3::new(0.0, 2.0, -0.3),
            b: Point3::new(0.0, 2.0, 0.3),
            radius_m: 0.04,
        };
        let s = Silhouette::new(&cam, &[link], 1.5);
        assert_eq!(row_extent(&s, &cam, 130), Some((167, 178)));
        // the ends: z = +-0.3 m at 2 m is v = 130 -+ 32.4; the caps reach 5.82 px beyond
        assert!(s.covers(&cam, 173, 130 - 32 - 5));
        assert!(!s.covers(&cam, 173, 130 - 32 - 7));
        assert!(s.covers(&cam, 173, 130 + 32 + 4));
        assert!(!s.covers(&cam, 173, 130 + 32 + 7));
        // without a margin: within 4.32 px, x + 0.5 in [168.68, 177.32], x = 169..=176
        let bare = Silhouette::new(&cam, &[link], 0.0);
        assert_eq!(row_extent(&bare, &cam, 130), Some((169, 176)));
    }

    /// A link pointing at the camera (its axis along the ray) covers the disk of its nearer end's
    /// sphere, not just a point: r = 0.04 m at 1.5 m is 5.76 px.
    #[test]
    fn a_link_seen_end_on_masks_its_end_disk() {
        let cam = camera();
        let link = BodyPart::Link {
            a: Point3::new(0.0, 1.5, 0.0),
            b: Point3::new(0.0, 2.5, 0.0),
            radius_m: 0.04,
        };
        let s = Silhouette::new(&cam, &[link], 0.0);
        // pixel centres within 5.76 px of (173, 130): x + 0.5 in [167.24, 178.76]
        assert_eq!(row_extent(&s, &cam, 130), Some((167, 178)));
    }

    /// The blade face-on is a disk of f R / z px (R = 7.6 cm at 2 m: 8.21 px); edge-on (its
    /// normal across the view) it is a line as thin as the margin, as long as its diameter.
    #[test]
    fn the_blade_masks_a_disk_face_on_and_a_line_edge_on() {
        let cam = camera();
        let face_on = BodyPart::Blade {
            center: Point3::new(0.0, 2.0, 0.0),
            normal: Vector3::y(),
            radius_m: 0.076,
        };
        let s = Silhouette::new(&cam, &[face_on], 0.0);
        // x + 0.5 in [164.79, 181.21]: x = 165..=180
        assert_eq!(row_extent(&s, &cam, 130), Some((165, 180)));
        let edge_on = BodyPart::Blade {
            center: Point3::new(0.0, 2.0, 0.0),
            normal: Vector3::z(),
            radius_m: 0.076,
        };
        let s = Silhouette::new(&cam, &[edge_on], 1.0);
        // the plane's image is the row v = 130, between rows 129 and 130 (centres 0.5 px off):
        // their rays pass 0.5 px from the blade's diameter, inside the 1 px margin, over the
        // disk's 8.21 px half-width plus sqrt(1 - 0.5^2) = 0.87 px: x + 0.5 in [163.93, 182.07]
        assert_eq!(row_extent(&s, &cam, 129), Some((164, 181)));
        assert_eq!(row_extent(&s, &cam, 130), Some((164, 181)));
        // 1.5 px off the plane, beyond the margin, nothing is masked
        assert_eq!(row_extent(&s, &cam, 128), None);
        assert_eq!(row_extent(&s, &cam, 131), None);
    }

    /// Events are dropped where the body is at their own instant: a link moving across the
    /// view masks a pixel's events only while it covers that pixel.
    #[test]
    fn retain_drops_events_where_the_moving_body_is_at_their_instant() {
        let cam = camera();
        let filter = SelfFilter {
            margin_px: 0.0,
            bucket_us: 100,
        };
        // a vertical link 1 cm in radius sweeping +x at 10 m/s, 2 m ahead
        let body_at = |t_us: f64, parts: &mut Vec<BodyPart>| {
            let x = 10.0 * t_us * 1e-6 - 0.1; // -0.1 m at t = 0, +0.1 m at 20 ms
            parts.push(BodyPart::Link {
                a: Point3::new(x, 2.0, -0.3),
                b: Point3::new(x, 2.0, 0.3),
                radius_m: 0.01,
            });
        };
        // pixel x = 173 (u = 173.5: x = 0.5 * 2 / 216 = 0.00463 m at 2 m) is covered while
        // |x - 0.00463| <= 0.01, t in [9.463, 11.463] ms; each 100 us bucket is placed at its
        // middle, where these events lie: the first masked is at 9,550 us, the last at 11,450
        let mut events: Vec<Event> = (0..200)
            .map(|k| Event {
                t_us: k * 100 + 50,
                x: 173,
                y: 130,
                on: true,
            })
            .collect();
        let ray = |x: u16, y: u16| ((x as f64 + 0.5 - cam.cx) / cam.fx, (y as f64 + 0.5 - cam.cy) / cam.fy);
        let mut kept_out = Vec::new();
        let dropped = filter.retain(&cam, ray, &mut events, body_at, Some(&mut kept_out));
        assert_eq!(kept_out.len(), dropped);
        assert!(
            kept_out
                .iter()
                .all(|e| e.x == 173 && (9_550..=11_450).contains(&e.t_us))
        );
        let gap: Vec<i64> = (0..200)
            .map(|k| k * 100 + 50)
            .filter(|t| !events.iter().any(|e| e.t_us == *t))
            .collect();
        assert_eq!(dropped, gap.len());
        assert_eq!(gap.len(), 20);
        assert_eq!((gap[0], *gap.last().unwrap()), (9550, 11450));
    }
}
