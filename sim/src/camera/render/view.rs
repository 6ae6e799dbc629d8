//! The moving objects as seen at one instant (the ball's disk, shading and logo, the bat's
//! conic and rim, the links' capsules, drawn far to near), projected through the static
//! image's lens, and each pixel's radiance composed from them.

use nalgebra::{Matrix3, Point3, Vector3};

use super::image::StaticImage;
use crate::camera::geometry::{ChordMemo, Disk, TaperedCapsule, pixel_coverage_memo, polygon_distance};
use crate::camera::pixel::log_intensity;
use crate::camera::scene::{BatPose, Capsule, SceneState};

/// Pixels within this many px of the ball's disk at either end of a segment are evaluated:
/// the coverage is exactly zero beyond the disk, the margin only absorbs rounding.
pub(crate) const DISK_MARGIN_PX: f64 = 1e-3;
/// Pixels whose centres lie within this many px of the bat's rim polygon are evaluated: the
/// coverage ramp, read at the centre, reaches 0.5 px (in ideal coordinates; a few % more
/// through the lens) beyond the conic, the polygon is within 0.1 px of it, and a centre the
/// rim crosses mid-step lies within a quarter of the step's 0.5 px of one end's rim.
pub(crate) const BAT_MARGIN_PX: f64 = 1.0;
/// Pixels whose centres lie within this many px of an arm link's outline (by the exact
/// distance in the image) at either end of a segment are evaluated: the coverage ramp, read at
/// the centre from that distance, is fractional within 0.5 px of the outline and constant
/// beyond; the rest only absorbs rounding.
pub(crate) const LINK_MARGIN_PX: f64 = 0.501;

/// The shortest compressed ramp, as a fraction of its segment.
const MIN_RAMP: f64 = 0.01;

/// The fraction `(lo, hi)` of a segment over which a distance linear from `da` to `db` lies
/// within `[-half, half]`, if it does at all.
fn ramp_window(da: f64, db: f64, half: f64) -> Option<(f64, f64)> {
    overlap(below_window(da, db, half), below_window(-da, -db, half))
}

/// The common part of two fractions of a segment, if any.
fn overlap(a: Option<(f64, f64)>, b: Option<(f64, f64)>) -> Option<(f64, f64)> {
    let ((a0, a1), (b0, b1)) = (a?, b?);
    let (lo, hi) = (a0.max(b0), a1.min(b1));
    (lo <= hi).then_some((lo, hi))
}

/// The fraction `(lo, hi)` of a segment over which a distance linear from `da` to `db` is at
/// most `level`, if it is at all.
fn below_window(da: f64, db: f64, level: f64) -> Option<(f64, f64)> {
    if da == db {
        return (da <= level).then_some((0.0, 1.0));
    }
    let s = (level - da) / (db - da);
    let (lo, hi) = if db < da { (s.max(0.0), 1.0) } else { (0.0, s.min(1.0)) };
    (lo <= hi).then_some((lo, hi))
}

/// A rectangle in pixel coordinates (continuous, unclipped).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct BoxPx {
    pub(crate) x0: f64,
    pub(crate) y0: f64,
    pub(crate) x1: f64,
    pub(crate) y1: f64,
}

impl BoxPx {
    pub(crate) fn around(points: impl Iterator<Item = (f64, f64)>, margin: f64) -> Option<Self> {
        let b = points.fold(None, |acc: Option<BoxPx>, (x, y)| {
            let p = BoxPx {
                x0: x,
                y0: y,
                x1: x,
                y1: y,
            };
            Some(acc.map_or(p, |a| a.union(&p)))
        })?;
        Some(b.grown(margin))
    }

    pub(crate) fn grown(&self, margin: f64) -> BoxPx {
        BoxPx {
            x0: self.x0 - margin,
            y0: self.y0 - margin,
            x1: self.x1 + margin,
            y1: self.y1 + margin,
        }
    }

    pub(crate) fn union(&self, o: &BoxPx) -> BoxPx {
        BoxPx {
            x0: self.x0.min(o.x0),
            y0: self.y0.min(o.y0),
            x1: self.x1.max(o.x1),
            y1: self.y1.max(o.y1),
        }
    }

    pub(crate) fn intersects(&self, o: &BoxPx) -> bool {
        self.x0 <= o.x1 && o.x0 <= self.x1 && self.y0 <= o.y1 && o.y0 <= self.y1
    }
}

/// The ball's logo as seen at one instant: the cap's axis (in the camera frame: a surface
/// normal's cosine to it is one dot product), its angular radius's cosine, and `r_px / sin`
/// of it: px of the ball's surface per unit of `cos` near the edge.
#[derive(Clone, Debug)]
pub(crate) struct LogoView {
    pub(crate) axis_cam: Vector3<f64>,
    pub(crate) cos_r: f64,
    pub(crate) px_per_cos: f64,
    pub(crate) albedo: f64,
}

impl LogoView {
    /// The distance (px on the image, near the edge) from the surface point of normal `n` to
    /// the logo's edge, positive outside the logo.
    #[inline]
    fn edge_distance_px(&self, n: &Vector3<f64>) -> f64 {
        (self.cos_r - n.dot(&self.axis_cam)) * self.px_per_cos
    }
}

/// The ball as seen at one instant.
#[derive(Clone, Debug)]
pub(crate) struct BallView {
    pub(crate) disk: Disk,
    /// Centre in the camera frame (m).
    pub(crate) c_cam: Vector3<f64>,
    /// Camera frame -> ball body frame.
    pub(crate) cam_to_body: Matrix3<f64>,
    pub(crate) light_cam: Vector3<f64>,
    /// The constant radiance of a flat ball without logo, else `None` (shade per pixel).
    pub(crate) flat: Option<f64>,
    pub(crate) logo: Option<LogoView>,
    /// `|c|^2 - R^2` of the ray-sphere intersection, `1 / R`, the white radiance (constant
    /// per view).
    pub(crate) c_sq_minus_r_sq: f64,
    pub(crate) inv_radius: f64,
    pub(crate) white: f64,
    /// The logo's edge, a closed polygon (px) within 0.1 px of its image, for the deferred
    /// interior's band: both halves of the cap's rim (the hidden one projects inside the disk,
    /// which only widens the band). Empty without a logo; `None` when not drawn (no deferral).
    pub(crate) logo_edge: Option<Vec<(f64, f64)>>,
}

/// The bat as seen at one instant.
#[derive(Clone, Debug)]
pub(crate) struct BatView {
    /// The image conic in ideal normalised coordinates; negative inside.
    pub(crate) conic: Matrix3<f64>,
    /// The rim in pixels (a polygon within 0.1 px of the image of the rim).
    pub(crate) rim_px: Vec<(f64, f64)>,
    pub(crate) depth: f64,
}

/// An arm link as seen at one instant.
#[derive(Clone, Debug)]
pub(crate) struct LinkView {
    pub(crate) image: TaperedCapsule,
    /// The pixels its coverage can reach (the ramp's half pixel included).
    pub(crate) bounds: BoxPx,
    pub(crate) depth: f64,
}

/// What a pixel's radiance is composed of, far to near.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Layer {
    Ball,
    Bat,
    Link(usize),
}

/// Everything that moves, as seen at one instant.
#[derive(Clone, Debug, Default)]
pub(crate) struct View {
    pub(crate) ball: Option<BallView>,
    pub(crate) bat: Option<BatView>,
    pub(crate) links: Vec<LinkView>,
    /// The objects in view, farthest first (by centre depth): nearer ones are drawn over.
    pub(crate) layers: Vec<Layer>,
}

impl View {
    /// The pixels the ball can affect over a pass (its disks plus the footprint margin).
    pub(crate) fn ball_bounds(views: &[View]) -> Option<BoxPx> {
        let m = DISK_MARGIN_PX + 1.0;
        views
            .iter()
            .filter_map(|v| v.ball.as_ref())
            .map(|b| b.disk)
            .fold(None, |acc, d| {
                let r = d.r_px + m;
                let b = BoxPx {
                    x0: d.u - r,
                    y0: d.v - r,
                    x1: d.u + r,
                    y1: d.v + r,
                };
                Some(acc.map_or(b, |a: BoxPx| a.union(&b)))
            })
    }

    /// The pixels the arm (bat and links) can affect over a pass (whole shapes, bands included).
    pub(crate) fn arm_bounds(views: &[View]) -> Option<BoxPx> {
        let bats = views
            .iter()
            .filter_map(|v| v.bat.as_ref())
            .filter_map(|b| BoxPx::around(b.rim_px.iter().copied(), BAT_MARGIN_PX + 1.0));
        let links = views
            .iter()
            .flat_map(|v| &v.links)
            .map(|l| l.bounds.grown(LINK_MARGIN_PX + 1.0));
        bats.chain(links).reduce(|a, b| a.union(&b))
    }
}

/// Which moving objects a render pass draws: the ball, the arm (its bat and links), or all.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Objects {
    Ball,
    Arm,
    Both,
}

impl StaticImage {
    /// Projects a world point through the lens to pixel `(u, v)`; `None` behind the camera.
    pub(crate) fn project(&self, p: &Point3<f64>) -> Option<(f64, f64)> {
        if self.distortion.is_none() {
            self.pinhole.project(p)
        } else {
            self.distortion.project(&self.pinhole, p)
        }
    }

    /// The ball's projected disk, `None` behind the camera. Under distortion the radius is
    /// scaled by the lens's local magnification.
    pub(crate) fn disk_at(&self, center: &Point3<f64>, ball_radius: f64) -> Option<Disk> {
        let (u, v) = self.project(center)?;
        let mut r_px = self.pinhole.projected_radius(center, ball_radius).max(0.0);
        if !self.distortion.is_none() {
            let c = self.pinhole.to_camera(center);
            r_px *= self.distortion.magnification(c.x / c.z, c.y / c.z);
        }
        (u.is_finite() && v.is_finite() && r_px.is_finite()).then_some(Disk { u, v, r_px })
    }

    /// The moving objects (those of `objects`) as seen at one instant, the ball of
    /// `ball_intensity`; `defers_interior`: whether the camera defers the ball's smooth interior
    /// (its logo's edge is then drawn).
    pub(crate) fn view_at(
        &self,
        s: &SceneState,
        ball_radius: f64,
        objects: Objects,
        ball_intensity: f64,
        defers_interior: bool,
    ) -> View {
        let r_cw = self.pinhole.r_cw;
        let ball = self
            .disk_at(&s.ball_center, ball_radius)
            .filter(|_| objects != Objects::Arm)
            .map(|disk| {
                let sc = &self.scene;
                let white = ball_intensity * sc.light_level;
                let flat = (sc.ball_ambient >= 1.0 && sc.logo.is_none()).then_some(white);
                let cam_to_body = (s.ball_orientation.inverse().to_rotation_matrix() * r_cw.inverse()).into_inner();
                let logo = sc.logo.as_ref().map(|l| LogoView {
                    axis_cam: cam_to_body.transpose() * l.axis,
                    cos_r: l.angular_radius_rad.cos(),
                    px_per_cos: disk.r_px / l.angular_radius_rad.sin().max(1e-6),
                    albedo: l.albedo,
                });
                let c_cam = self.pinhole.to_camera(&s.ball_center);
                let logo_edge = if objects == Objects::Ball && defers_interior {
                    match (&logo, &sc.logo) {
                        (Some(view), Some(l)) => {
                            self.logo_edge_px(&c_cam, ball_radius, &view.axis_cam, l.angular_radius_rad, disk.r_px)
                        }
                        _ => Some(Vec::new()),
                    }
                } else {
                    None
                };
                BallView {
                    disk,
                    c_cam,
                    cam_to_body,
                    light_cam: r_cw * sc.light_dir.normalize(),
                    flat,
                    logo,
                    c_sq_minus_r_sq: c_cam.norm_squared() - ball_radius * ball_radius,
                    inv_radius: 1.0 / ball_radius,
                    white,
                    logo_edge,
                }
            });
        let (bat, links) = if objects == Objects::Ball {
            (None, Vec::new())
        } else {
            (
                s.bat.and_then(|b| self.bat_view(&b)),
                s.arm.links().filter_map(|c| self.link_view(c)).collect(),
            )
        };
        let mut layers: Vec<(f64, Layer)> = Vec::with_capacity(2 + links.len());
        layers.extend(ball.as_ref().map(|b: &BallView| (b.c_cam.z, Layer::Ball)));
        layers.extend(bat.as_ref().map(|b: &BatView| (b.depth, Layer::Bat)));
        layers.extend(
            links
                .iter()
                .enumerate()
                .map(|(k, l): (usize, &LinkView)| (l.depth, Layer::Link(k))),
        );
        layers.sort_by(|a, b| b.0.total_cmp(&a.0));
        View {
            ball,
            bat,
            links,
            layers: layers.into_iter().map(|(_, l)| l).collect(),
        }
    }

    /// The image of the rim of the logo's cap (axis `axis_cam` in the camera frame, angular
    /// radius `rho`) on the ball at `c_cam`: a polygon through the lens with chords short
    /// enough for a 0.1 px sagitta (and at most 4 px); `None` if a point is behind the camera.
    fn logo_edge_px(
        &self,
        c_cam: &Vector3<f64>,
        radius_m: f64,
        axis_cam: &Vector3<f64>,
        rho: f64,
        r_px: f64,
    ) -> Option<Vec<(f64, f64)>> {
        let a = axis_cam.try_normalize(1e-12)?;
        let helper = if a.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let e1 = a.cross(&helper).normalize();
        let e2 = a.cross(&e1);
        let (sin_r, cos_r) = rho.sin_cos();
        // sagitta L^2 / (8 rho_px) <= 0.1 px for chords L <= sqrt(0.8 rho_px)
        let rho_px = (r_px * sin_r).max(1e-3);
        let n = ((2.0 * std::f64::consts::PI * rho_px / (0.8 * rho_px).sqrt().min(4.0)).ceil() as usize).clamp(8, 1024);
        let (sin_d, cos_d) = (2.0 * std::f64::consts::PI / n as f64).sin_cos();
        let (mut cos_t, mut sin_t) = (1.0f64, 0.0f64);
        let (p, d) = (&self.pinhole, &self.distortion);
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            let q = c_cam + (a * cos_r + (e1 * cos_t + e2 * sin_t) * sin_r) * radius_m;
            if !(q.z > 1e-6) {
                return None;
            }
            let (x, y) = if d.is_none() {
                (q.x / q.z, q.y / q.z)
            } else {
                d.distort(q.x / q.z, q.y / q.z)
            };
            out.push((p.fx * x + p.cx, p.fy * y + p.cy));
            (cos_t, sin_t) = (cos_t * cos_d - sin_t * sin_d, sin_t * cos_d + cos_t * sin_d);
        }
        Some(out)
    }

    /// A link's image: the hull of its end spheres' disks (straight in the image: the lens's
    /// bending of its edges is neglected); `None` unless both ends are in front of the camera.
    pub(crate) fn link_view(&self, c: &Capsule) -> Option<LinkView> {
        let image = self.link_image(c)?;
        let (x0, y0, x1, y1) = image.bounds();
        let depth = 0.5 * (self.pinhole.to_camera(&c.a).z + self.pinhole.to_camera(&c.b).z);
        let bounds = BoxPx { x0, y0, x1, y1 }.grown(0.5);
        Some(LinkView { image, bounds, depth })
    }

    /// A link's end disks, if both ends are in front of the camera.
    pub(crate) fn link_image(&self, c: &Capsule) -> Option<TaperedCapsule> {
        let near = |p: &Point3<f64>| self.pinhole.to_camera(p).z > c.radius_m + 1e-3;
        if !(c.radius_m > 0.0) || !near(&c.a) || !near(&c.b) {
            return None;
        }
        Some(TaperedCapsule::new(
            self.disk_at(&c.a, c.radius_m)?,
            self.disk_at(&c.b, c.radius_m)?,
        ))
    }

    pub(crate) fn bat_view(&self, b: &BatPose) -> Option<BatView> {
        let n_w = b.normal.try_normalize(1e-12)?;
        if !(b.radius_m > 0.0) {
            return None;
        }
        let helper = if n_w.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let e1_w = n_w.cross(&helper).normalize();
        let e2_w = n_w.cross(&e1_w);
        let r_cw = self.pinhole.r_cw;
        let (c, e1, e2) = (self.pinhole.to_camera(&b.center), r_cw * e1_w, r_cw * e2_w);
        let n_c = r_cw * n_w;
        // Entirely in front of the camera (else its image is not a bounded ellipse).
        if c.z - b.radius_m * (1.0 - n_c.z * n_c.z).max(0.0).sqrt() < 1e-3 {
            return None;
        }
        let hmat = Matrix3::from_columns(&[e1, e2, c]);
        let h_inv = hmat.try_inverse()?;
        let c0 = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -b.radius_m * b.radius_m));
        let conic = h_inv.transpose() * c0 * h_inv;
        let r_px = self.pinhole.fx * b.radius_m / c.z;
        // Equal steps of the rim's own angle: the image ellipse's chords then have a sagitta of
        // at most a (1 - cos(step / 2)), a ~ r_px its major radius, <= 0.1 px.
        let step = 2.0 * (1.0 - 0.1 / r_px.max(0.1)).max(-1.0).acos();
        let n = ((2.0 * std::f64::consts::PI / step.max(1e-3)).ceil() as usize).clamp(16, 1024);
        // The rim's angles by rotation (one sincos per polygon, not per vertex).
        let (sin_d, cos_d) = (2.0 * std::f64::consts::PI / n as f64).sin_cos();
        let (mut cos_a, mut sin_a) = (1.0f64, 0.0f64);
        let mut rim_px = Vec::with_capacity(n);
        for _ in 0..n {
            let p = b.center + (e1_w * cos_a + e2_w * sin_a) * b.radius_m;
            rim_px.push(self.project(&p)?);
            (cos_a, sin_a) = (cos_a * cos_d - sin_a * sin_d, sin_a * cos_d + cos_a * sin_d);
        }
        Some(BatView {
            conic,
            rim_px,
            depth: c.z,
        })
    }

    /// The composed linear intensity and log intensity of pixel `(x, y)` (index `i`): the
    /// static scene, then each object over it, farthest first, by its coverage. A pixel no
    /// moving object covers returns the static values exactly.
    #[inline]
    pub(crate) fn pixel_intensity(
        &self,
        view: &View,
        x: usize,
        y: usize,
        i: usize,
        memo: &mut ChordMemo,
    ) -> (f64, f64) {
        let (intensity, covered) = self.pixel_linear(view, x, y, i, memo);
        (intensity, self.log_of(intensity, covered, i))
    }

    /// The log intensity of pixel `i` of linear `intensity` (from [`Self::pixel_linear`]): the
    /// static value where nothing covers it. Always `log_intensity(intensity)` exactly, so two
    /// inputs with equal intensities have equal logs.
    #[inline]
    pub(crate) fn log_of(&self, intensity: f64, covered: bool, i: usize) -> f64 {
        if covered {
            log_intensity(intensity)
        } else {
            self.l_static[i]
        }
    }

    /// [`Self::pixel_intensity`]'s linear intensity alone, and whether a moving object covers
    /// the pixel (else it is the static scene's exactly).
    #[inline]
    pub(crate) fn pixel_linear(&self, view: &View, x: usize, y: usize, i: usize, memo: &mut ChordMemo) -> (f64, bool) {
        let mut intensity = self.i_static[i];
        // The ball alone (the ball's own pass): its coverage over the static scene.
        if let ([Layer::Ball], Some(b)) = (&view.layers[..], &view.ball) {
            let cov = pixel_coverage_memo(&b.disk, x, y, memo);
            if cov <= 0.0 {
                return (intensity, false);
            }
            intensity += cov * (b.flat.unwrap_or_else(|| self.ball_radiance(b, i)) - intensity);
            return (intensity, true);
        }
        let mut covered = false;
        for layer in &view.layers {
            let (cov, rad) = match *layer {
                Layer::Ball => {
                    let Some(b) = &view.ball else { continue };
                    let cov = pixel_coverage_memo(&b.disk, x, y, memo);
                    if cov <= 0.0 {
                        continue;
                    }
                    (cov, b.flat.unwrap_or_else(|| self.ball_radiance(b, i)))
                }
                Layer::Bat => {
                    let Some(bat) = &view.bat else { continue };
                    let r = self.rays[i];
                    let p = Vector3::new(r[0], r[1], 1.0);
                    let qp = bat.conic * p;
                    let f = p.dot(&qp);
                    let g2 = qp.x * qp.x + qp.y * qp.y;
                    // Most pixels evaluated lie in the links' bands, far outside the bat: there
                    // d_px = f fx / (2 sqrt(g2)) >= 0.5, i.e. (f fx)^2 >= g2, and the coverage is
                    // zero; decided without the root and the division, with room for their
                    // rounding (the pixels that pass are evaluated as before).
                    let ffx = f * self.pinhole.fx;
                    if f > 0.0 && ffx * ffx > g2 * (1.0 + 1e-9) {
                        continue;
                    }
                    let grad = 2.0 * g2.sqrt();
                    let mut d_px = if grad > 0.0 {
                        f / grad * self.pinhole.fx
                    } else if f < 0.0 {
                        f64::NEG_INFINITY
                    } else {
                        f64::INFINITY
                    };
                    // Outside the conic its first-order distance can fall far short of the true
                    // one (a nearly edge-on bat's conic is nearly a line pair); the rim polygon
                    // lies within 0.1 px of the rim, so its distance less 0.1 px bounds the true
                    // distance from below, as the footprint's band around it assumes.
                    if f > 0.0 && d_px < 0.5 {
                        d_px = d_px.max(polygon_distance(&bat.rim_px, x as f64 + 0.5, y as f64 + 0.5) - 0.1);
                    }
                    (
                        (0.5 - d_px).clamp(0.0, 1.0),
                        self.scene.bat_intensity * self.scene.light_level,
                    )
                }
                Layer::Link(k) => {
                    let l = &view.links[k];
                    let (cx, cy) = (x as f64 + 0.5, y as f64 + 0.5);
                    if cx < l.bounds.x0 || cx > l.bounds.x1 || cy < l.bounds.y0 || cy > l.bounds.y1 {
                        continue;
                    }
                    (
                        (0.5 - l.image.signed_distance(cx, cy)).clamp(0.0, 1.0),
                        self.scene.arm_intensity * self.scene.light_level,
                    )
                }
            };
            if cov > 0.0 {
                covered = true;
                intensity += cov * (rad - intensity);
            }
        }
        (intensity, covered)
    }

    /// The ball's radiance along pixel `i`'s ray: Lambertian shading of the surface point the
    /// ray hits (or of the silhouette point nearest to it), times the albedo there (the logo's
    /// edge anti-aliased over one pixel).
    #[inline]
    fn ball_radiance(&self, b: &BallView, i: usize) -> f64 {
        let n = self.ball_normal(b, i);
        let sc = &self.scene;
        let shade = sc.ball_ambient + (1.0 - sc.ball_ambient) * n.dot(&b.light_cam).max(0.0);
        let mut albedo = 1.0;
        if let Some(logo) = &b.logo {
            let frac = (0.5 - logo.edge_distance_px(&n)).clamp(0.0, 1.0);
            albedo -= frac * (1.0 - logo.albedo);
        }
        b.white * albedo * shade
    }

    /// The ball's surface normal (camera frame) where pixel `i`'s ray hits it, or at the
    /// silhouette point nearest to the ray.
    #[inline]
    fn ball_normal(&self, b: &BallView, i: usize) -> Vector3<f64> {
        let r = self.rays[i];
        let d = Vector3::new(r[0], r[1], 1.0);
        let (a, bb) = (d.norm_squared(), d.dot(&b.c_cam));
        let disc = bb * bb - a * b.c_sq_minus_r_sq;
        if disc >= 0.0 {
            let t = (bb - disc.sqrt()) / a;
            (d * t - b.c_cam) * b.inv_radius
        } else {
            (d * (bb / a) - b.c_cam).try_normalize(1e-15).unwrap_or(-Vector3::z())
        }
    }

    /// The part `(t0, t1)` of a segment `[ta, tb]` (us) of the ball's own pass over which
    /// pixel `(x, y)` (index `i`) changes, for the fast pixel model: where the distance from
    /// its centre to the ball's rim, or along the surface to its logo's edge, each linear
    /// between the segment's ends, lies within its coverage ramp (a straight edge's across the
    /// pixel square for the rim's exact area, half a pixel for the logo's anti-aliasing); the
    /// union of both.
    /// The whole segment where neither crosses the pixel (only the shading drifts).
    pub(crate) fn ball_change_window(
        &self,
        (va, vb): (&View, &View),
        x: usize,
        y: usize,
        i: usize,
        (ta, tb): (f64, f64),
    ) -> (f64, f64) {
        let (Some(a), Some(b)) = (&va.ball, &vb.ball) else {
            return (ta, tb);
        };
        let (cx, cy) = (x as f64 + 0.5, y as f64 + 0.5);
        // The pixel square is partly covered while its nearest point lies inside the disk and
        // its farthest corner outside: those two distances less the radius, each linear over
        // the segment, bound the rim's ramp (the square's own extent, the disk's curvature).
        let rim = |d: &Disk| {
            let (dx, dy) = ((cx - d.u).abs(), (cy - d.v).abs());
            let (nx, ny) = ((dx - 0.5).max(0.0), (dy - 0.5).max(0.0));
            let (fx, fy) = (dx + 0.5, dy + 0.5);
            ((nx * nx + ny * ny).sqrt() - d.r_px, (fx * fx + fy * fy).sqrt() - d.r_px)
        };
        let ((near_a, far_a), (near_b, far_b)) = (rim(&a.disk), rim(&b.disk));
        // (where the square reaches into the disk, and where it does not lie wholly inside it)
        let touches = below_window(near_a, near_b, 0.0);
        let sticks_out = below_window(-far_a, -far_b, 0.0);
        let mut window = overlap(touches, sticks_out);
        // The logo's edge while the pixel sees the ball: not before the rim reaches it, nor
        // after it has left (off the disk the logo's distance is a silhouette point's).
        if let (Some(la), Some(lb)) = (&a.logo, &b.logo)
            && touches.is_some()
        {
            let logo_a = la.edge_distance_px(&self.ball_normal(a, i));
            let logo_b = lb.edge_distance_px(&self.ball_normal(b, i));
            if let Some((lo, hi)) = overlap(ramp_window(logo_a, logo_b, 0.5), touches) {
                window = Some(window.map_or((lo, hi), |(l, h)| (l.min(lo), h.max(hi))));
            }
        }
        let (lo, hi) = window.unwrap_or((0.0, 1.0));
        let h = tb - ta;
        // (a ramp takes some time: one touching the window's end gets at least MIN_RAMP)
        let (mut t0, mut t1) = (ta + lo * h, ta + hi * h);
        if t1 - t0 < MIN_RAMP * h {
            let mid = 0.5 * (t0 + t1);
            t0 = (mid - 0.5 * MIN_RAMP * h).max(ta);
            t1 = (t0 + MIN_RAMP * h).min(tb);
            t0 = (t1 - MIN_RAMP * h).max(ta);
        }
        (t0, t1)
    }
}
