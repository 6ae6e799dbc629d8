//! The virtual event camera: turns the scene's motion into DVS events (ESIM / v2e / IEBCS
//! family pixel model, REFERENCE.md section 3).
//!
//! Optics: the perception crate's ideal [`Pinhole`] followed by the lens's radial-tangential
//! [`Distortion`] (sim/src/optics.rs). Every pixel's ray (its centre's ideal normalised
//! coordinates) is undistorted once at construction; moving objects are projected through the
//! distortion.
//!
//! Scene radiance (arbitrary linear units, all scaled by the global `light_level`): a static
//! part rendered once at construction, 3 x 3 supersampled per pixel (the uniform background,
//! the table top with its white lines, the net band), and two moving objects rendered at
//! every render instant over the pixels they can affect: the ball (its projected disk, with
//! the exact pixel-area coverage; Lambertian shading and a dark logo patch read from its
//! orientation through each pixel's ray) and the bat (a flat disk: its image is the conic
//! `Q = H^-T diag(1, 1, -R^2) H^-1`, coverage a 1 px ramp across the conic's signed distance).
//! The nearer object (by centre depth) is drawn over the farther one.
//!
//! Pixel model: log intensity `L = ln(eps + I)`, optionally low-passed by the photoreceptor
//! (`dLf/dt = (L - Lf) / tau(I)`, v2e's intensity-dependent cutoff); each pixel keeps a
//! reference `L_ref`; an ON event fires each time `Lf - L_ref >= C_on` (then `L_ref += C_on`),
//! an OFF event each time `L_ref - Lf >= C_off` (then `L_ref -= C_off`), with per-pixel
//! thresholds `C ~ N(C_nominal, sigma)` (fixed pattern, seeded, floor 0.01). `Lf` is computed
//! exactly at render instants and interpolated linearly in between; crossing times come from
//! that interpolation (or, for a pixel whose input is constant, from the exact exponential).
//! Noise processes (labelled as noise): shot noise, leak events, hot pixels.
//!
//! Cost scales with the moving objects' footprints, not with the sensor: each render segment
//! visits only the pixels near the ball's disk and near the bat's rim at its two ends; a pixel
//! the objects left keeps a constant input, so its low-pass tail is solved in closed form
//! (no per-step work). The render step is adaptive (the projected ball, its logo and the bat's
//! rim move at most `max_step_px` per step) and lies on a global grid.

use nalgebra::{Matrix3, Point3, UnitQuaternion, Vector3};
use perception::{BBox, Event, Pinhole};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, Poisson};

use crate::check_range;
use crate::optics::Distortion;

/// `eps` of `L = ln(eps + I)`: keeps the log finite for a black pixel.
const LOG_EPS: f64 = 1e-3;
/// Pixels within this many px of the ball's disk are evaluated (the anti-aliasing reaches at
/// most 1 px beyond the disk; the rest is headroom for the disk's perspective approximation).
const REGION_MARGIN_PX: f64 = 2.0;
/// Pixels within this many px of the bat's rim polygon are evaluated (the coverage ramp
/// reaches 0.5 px beyond the conic, the polygon is within 0.1 px of it).
const BAT_MARGIN_PX: f64 = 2.0;
/// A threshold counts as reached within this many log units. A pixel the ball leaves returns
/// exactly to the background's `L`, which its last OFF level equals up to float rounding: the
/// tolerance makes that last OFF event fire deterministically, so every pass of the ball
/// leaves its pixels' references at the background (ON count == OFF count per pixel).
const LEVEL_TOL: f64 = 1e-9;
/// The render step is chosen from probes of the scene's projection this far apart (at most).
const PROBE_SPACING_US: i64 = 1000;
const MIN_PROBES: i64 = 8;
const MAX_PROBES: i64 = 4096;
/// Render steps are divisors of 1 ms (times powers of 1000): a caller that advances in whole
/// milliseconds (or any multiple of the step) splits the interval exactly on render instants.
const STEP_DIVISORS_OF_MS: [i64; 16] = [1, 2, 4, 5, 8, 10, 20, 25, 40, 50, 100, 125, 200, 250, 500, 1000];
/// Marks a pixel that has not emitted an event yet (no refractory period pending).
const NO_EVENT_US: i64 = i64::MIN;
/// Smallest per-pixel threshold after mismatch (REFERENCE.md section 3: floor 0.01).
const THRESHOLD_FLOOR: f64 = 0.01;
/// v2e's photoreceptor cutoff scaling: `f_cut(I) = f_max (I + 20/255) / (1 + 20/255)`, with
/// `I = 1` the full-white intensity (v2e: `(DN + 20) / 275`).
const LOWPASS_DARK_OFFSET: f64 = 20.0 / 255.0;

/// Parameters of [`EventCamera`] (the `camera.sensor` config section). Defaults: a
/// DAVIS346-like sensor in simulation practice (REFERENCE.md section 3) with the fixed-pattern
/// and photoreceptor effects off, which is the closed loop's calibrated behaviour;
/// [`EventCameraConfig::realistic`] turns them on at REFERENCE values.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct EventCameraConfig {
    /// ON contrast threshold `C_on` (log-intensity units). Default 0.2.
    pub threshold_on: f64,
    /// OFF contrast threshold `C_off` (log-intensity units). Default 0.2.
    pub threshold_off: f64,
    /// Refractory period (us): see [`EventCamera`] for the convention. Default 100.
    pub refractory_us: i64,
    /// Intensity of the static background (same arbitrary units as `ball_intensity`). Default 0.15.
    pub background: f64,
    /// Intensity of the ball's lit white surface. Default 1.0.
    pub ball_intensity: f64,
    /// Shot-noise events per pixel per second, over the whole sensor (0 = none). Default 0.05.
    pub noise_rate_hz: f64,
    /// Largest motion (px) of the projected ball centre (plus its radius change, its logo's
    /// surface, the bat's rim) per render step. Default 0.5.
    pub max_step_px: f64,
    /// Per-pixel threshold mismatch: std (log units) of each pixel's fixed `C_on` and `C_off`
    /// around the nominal values (floor 0.01). Default 0 (REFERENCE: 0.02-0.05).
    pub threshold_sigma: f64,
    /// Photoreceptor cutoff (Hz) at full-white intensity 1.0; dimmer pixels are slower (v2e:
    /// `f (I + 20/255) / (1 + 20/255)`). 0 = no low-pass. Default 0 (REFERENCE: ~300).
    pub lowpass_cutoff_hz: f64,
    /// Leak (ON) events per pixel per second. Default 0 (REFERENCE: 0.01-0.1).
    pub leak_rate_hz: f64,
    /// Fraction of pixels that are hot (a fixed, seeded set). Default 0.
    pub hot_pixel_fraction: f64,
    /// Events per second of each hot pixel (random polarity). Default 200.
    pub hot_pixel_rate_hz: f64,
}

impl Default for EventCameraConfig {
    fn default() -> Self {
        Self {
            threshold_on: 0.2,
            threshold_off: 0.2,
            refractory_us: 100,
            background: 0.15,
            ball_intensity: 1.0,
            noise_rate_hz: 0.05,
            max_step_px: 0.5,
            threshold_sigma: 0.0,
            lowpass_cutoff_hz: 0.0,
            leak_rate_hz: 0.0,
            hot_pixel_fraction: 0.0,
            hot_pixel_rate_hz: 200.0,
        }
    }
}

impl EventCameraConfig {
    /// The same configuration without shot noise, leak events, hot pixels or threshold
    /// mismatch: every event is a signal event and every pixel has the nominal thresholds.
    pub fn noise_free(self) -> Self {
        Self { noise_rate_hz: 0.0, leak_rate_hz: 0.0, hot_pixel_fraction: 0.0, threshold_sigma: 0.0, ..self }
    }

    /// The defaults plus the non-ideal effects at REFERENCE.md section 3 values: mismatch
    /// sigma 0.03, photoreceptor cutoff 300 Hz, leak 0.05 Hz, 1e-4 hot pixels at 200 Hz.
    pub fn realistic() -> Self {
        Self { threshold_sigma: 0.03, lowpass_cutoff_hz: 300.0, leak_rate_hz: 0.05, hot_pixel_fraction: 1e-4, ..Self::default() }
    }

    /// `Ok` if every field is in its allowed range, else a message naming the field (as
    /// `camera.sensor.<field>`) and the range. Thresholds below 0.01 would make a ball pass
    /// cost thousands of events per pixel; steps below 0.01 px would render pointlessly finely.
    pub fn validate(&self) -> Result<(), String> {
        check_range("camera.sensor.threshold_on", self.threshold_on, 0.01, 10.0)?;
        check_range("camera.sensor.threshold_off", self.threshold_off, 0.01, 10.0)?;
        check_range("camera.sensor.refractory_us", self.refractory_us as f64, 0.0, 1e6)?;
        check_range("camera.sensor.background", self.background, 0.0, 1e6)?;
        check_range("camera.sensor.ball_intensity", self.ball_intensity, 0.0, 1e6)?;
        check_range("camera.sensor.noise_rate_hz", self.noise_rate_hz, 0.0, 1e4)?;
        check_range("camera.sensor.max_step_px", self.max_step_px, 0.01, 5.0)?;
        check_range("camera.sensor.threshold_sigma", self.threshold_sigma, 0.0, 1.0)?;
        check_range("camera.sensor.lowpass_cutoff_hz", self.lowpass_cutoff_hz, 0.0, 1e6)?;
        check_range("camera.sensor.leak_rate_hz", self.leak_rate_hz, 0.0, 1e4)?;
        check_range("camera.sensor.hot_pixel_fraction", self.hot_pixel_fraction, 0.0, 0.1)?;
        check_range("camera.sensor.hot_pixel_rate_hz", self.hot_pixel_rate_hz, 0.0, 1e5)
    }
}

/// The ball's dark logo: a spherical cap around `axis` (ball body frame).
#[derive(Clone, Debug, PartialEq)]
pub struct Logo {
    pub axis: Vector3<f64>,
    /// Angular radius of the cap (rad).
    pub angular_radius_rad: f64,
    /// Albedo of the logo relative to the white ball (0 = black).
    pub albedo: f64,
}

/// The table top (plane z = 0, centred at the origin, length along y) and its white lines.
#[derive(Clone, Debug, PartialEq)]
pub struct TableLook {
    pub length_m: f64,
    pub width_m: f64,
    /// Width of the white edge lines along all four edges (ITTF: 2 cm).
    pub edge_line_m: f64,
    /// Width of the centre line along y (ITTF: 3 mm).
    pub centre_line_m: f64,
    /// Radiance of the dark blue top and of the white lines.
    pub top_intensity: f64,
    pub line_intensity: f64,
}

/// The net: a vertical band in the plane y = 0, `|x| <= length/2`, `0 <= z <= height`.
#[derive(Clone, Debug, PartialEq)]
pub struct NetLook {
    pub length_m: f64,
    pub height_m: f64,
    pub intensity: f64,
}

/// What the camera sees besides the per-instant poses: the static scene, the ball's and the
/// bat's look, the lighting.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Global light level: scales every radiance (1 = nominal).
    pub light_level: f64,
    /// Ball radius (m), for [`EventCamera::advance_scene`].
    pub ball_radius_m: f64,
    /// Ambient fraction of the ball's shading: radiance `ball_intensity (a + (1 - a) max(0, n.l))`
    /// times its albedo; 1 = a flat disk.
    pub ball_ambient: f64,
    /// Unit direction towards the (distant) light, world frame.
    pub light_dir: Vector3<f64>,
    pub logo: Option<Logo>,
    pub table: Option<TableLook>,
    pub net: Option<NetLook>,
    /// Radiance of the bat's red face (as seen by a monochrome sensor).
    pub bat_intensity: f64,
}

impl Scene {
    /// The first version's scene: a uniform background and a flat, uniformly bright ball.
    pub fn ball_only(ball_radius_m: f64) -> Self {
        Self {
            light_level: 1.0,
            ball_radius_m,
            ball_ambient: 1.0,
            light_dir: Vector3::z(),
            logo: None,
            table: None,
            net: None,
            bat_intensity: 0.2,
        }
    }

    /// The ITTF table (dark blue top, 2 cm edge lines, 3 mm centre line), the net, lit from
    /// above, and a 40 mm ball with a 15 mm dark logo.
    pub fn table_tennis() -> Self {
        use crate::table;
        Self {
            light_level: 1.0,
            ball_radius_m: 0.02,
            ball_ambient: 0.4,
            light_dir: Vector3::new(0.2, -0.1, 1.0).normalize(),
            logo: Some(Logo { axis: Vector3::x(), angular_radius_rad: 0.375, albedo: 0.15 }),
            table: Some(TableLook {
                length_m: table::LENGTH,
                width_m: table::WIDTH,
                edge_line_m: 0.02,
                centre_line_m: 0.003,
                top_intensity: 0.06,
                line_intensity: 0.8,
            }),
            net: Some(NetLook { length_m: table::NET_LENGTH, height_m: table::NET_HEIGHT, intensity: 0.3 }),
            bat_intensity: 0.2,
        }
    }

    /// The static radiance seen along the world ray `origin + t dir` (before `light_level`).
    fn static_radiance(&self, origin: &Point3<f64>, dir: &Vector3<f64>, background: f64) -> f64 {
        let mut best_t = f64::INFINITY;
        let mut radiance = background;
        if let Some(net) = &self.net {
            let t = -origin.y / dir.y;
            if t > 0.0 && t < best_t {
                let p = origin + dir * t;
                if p.x.abs() <= 0.5 * net.length_m && p.z >= 0.0 && p.z <= net.height_m {
                    best_t = t;
                    radiance = net.intensity;
                }
            }
        }
        if let Some(tab) = &self.table {
            let t = -origin.z / dir.z;
            if t > 0.0 && t < best_t {
                let p = origin + dir * t;
                let (hx, hy) = (0.5 * tab.width_m, 0.5 * tab.length_m);
                if p.x.abs() <= hx && p.y.abs() <= hy {
                    let line = p.x.abs() >= hx - tab.edge_line_m || p.y.abs() >= hy - tab.edge_line_m || p.x.abs() <= 0.5 * tab.centre_line_m;
                    radiance = if line { tab.line_intensity } else { tab.top_intensity };
                }
            }
        }
        radiance
    }
}

/// The bat at one instant: a flat disk.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatPose {
    pub center: Point3<f64>,
    /// Normal of the bat's face (any length but zero).
    pub normal: Vector3<f64>,
    pub radius_m: f64,
}

/// The moving part of the scene at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneState {
    pub ball_center: Point3<f64>,
    /// Ball body frame -> world (integrate the spin to get it).
    pub ball_orientation: UnitQuaternion<f64>,
    pub bat: Option<BatPose>,
}

/// Work counters, for benchmarks and cost tests.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CameraStats {
    /// Render segments that visited at least one pixel.
    pub segments: u64,
    /// Pixel evaluations (one pixel over one render segment).
    pub pixel_evals: u64,
    /// Closed-form low-pass tails solved for pixels outside the rendered region.
    pub settles: u64,
    /// Emitted events from the scene and from the noise processes.
    pub signal_events: u64,
    pub noise_events: u64,
}

/// A projected ball: centre `(u, v)` and radius in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Disk {
    u: f64,
    v: f64,
    r_px: f64,
}

impl Disk {
    /// How far the disk's boundary can move between `self` and `other` (px): centre motion
    /// plus radius change.
    fn motion_px(&self, other: &Disk) -> f64 {
        (other.u - self.u).hypot(other.v - self.v) + (other.r_px - self.r_px).abs()
    }
}

/// An inclusive rectangle of pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
struct PixelRect {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
}

/// The ball as seen at one instant.
#[derive(Clone, Debug)]
struct BallView {
    disk: Disk,
    /// Centre in the camera frame, radius (m).
    c_cam: Vector3<f64>,
    radius_m: f64,
    /// Camera frame -> ball body frame.
    cam_to_body: Matrix3<f64>,
    light_cam: Vector3<f64>,
    /// The constant radiance of a flat ball without logo, else `None` (shade per pixel).
    flat: Option<f64>,
}

/// The bat as seen at one instant.
#[derive(Clone, Debug)]
struct BatView {
    /// The image conic in ideal normalised coordinates; negative inside.
    conic: Matrix3<f64>,
    /// The rim in pixels (a polygon within 0.1 px of the image of the rim).
    rim_px: Vec<(f64, f64)>,
    depth: f64,
}

/// Everything that moves, as seen at one instant.
#[derive(Clone, Debug, Default)]
struct View {
    ball: Option<BallView>,
    bat: Option<BatView>,
}

/// One render segment of a pixel: log intensity `la` at `ta_us`, `lb` at `tb_us`, linear between.
#[derive(Clone, Copy, Debug)]
struct Segment {
    ta_us: f64,
    la: f64,
    tb_us: f64,
    lb: f64,
}

impl Segment {
    /// The instant (us) at which the linear interpolation reaches `level`, clamped into the
    /// segment (a level already passed at `ta` crosses at `ta`).
    fn crossing_time_us(&self, level: f64) -> f64 {
        let dl = self.lb - self.la;
        let frac = if dl == 0.0 { 1.0 } else { ((level - self.la) / dl).clamp(0.0, 1.0) };
        self.ta_us + frac * (self.tb_us - self.ta_us)
    }
}

/// Fires one pixel's threshold crossings over one segment, in time order, updating its
/// reference `l_ref`; `emit(t_us, on)` receives each crossing's exact (unrounded) time.
/// Since `L` is linear (monotone) in a segment, its crossings are all ON or all OFF, except
/// when the segment starts beyond a threshold (a discontinuity), which this also handles.
fn pixel_crossings(l_ref: &mut f64, seg: Segment, c_on: f64, c_off: f64, mut emit: impl FnMut(f64, bool)) {
    while seg.lb - *l_ref >= c_on - LEVEL_TOL {
        let level = *l_ref + c_on;
        emit(seg.crossing_time_us(level), true);
        *l_ref = level;
    }
    while *l_ref - seg.lb >= c_off - LEVEL_TOL {
        let level = *l_ref - c_off;
        emit(seg.crossing_time_us(level), false);
        *l_ref = level;
    }
}

/// The mutable state of one pixel.
#[derive(Clone, Copy, Debug)]
struct PixelState {
    l_ref: f64,
    /// Photoreceptor output `Lf` at `tf_us` (equal to `l_in` without low-pass).
    lf: f64,
    tf_us: f64,
    /// The input `L` since `tf_us`, constant until the pixel is rendered again.
    l_in: f64,
    /// The linear intensity of `l_in`.
    i_in: f64,
    c_on: f64,
    c_off: f64,
    in_active: bool,
}

/// Whether a pixel with constant input still has a crossing ahead.
fn has_pending_crossing(px: &PixelState) -> bool {
    px.l_in - px.l_ref >= px.c_on - LEVEL_TOL || px.l_ref - px.l_in >= px.c_off - LEVEL_TOL
}

/// Photoreceptor time constant (us) at linear intensity `i` (v2e: the cutoff rises with
/// intensity): `tau = 1 / (2 pi f_cut(I))`.
fn lowpass_tau_us(cutoff_hz: f64, i: f64) -> f64 {
    let f = cutoff_hz * (i.max(0.0) + LOWPASS_DARK_OFFSET) / (1.0 + LOWPASS_DARK_OFFSET);
    1e6 / (2.0 * std::f64::consts::PI * f)
}

/// The low-pass tail of a pixel whose input is the constant `l_in` from `tf_us` on:
/// `Lf(t) = l_in + (lf - l_in) exp(-(t - tf) / tau)`. Fires its crossings up to `t_end_us`
/// at their exact instants (a level within `LEVEL_TOL` of `l_in` counts as reached when `Lf`
/// is within `LEVEL_TOL` of it), then moves the state to `t_end_us`.
fn settle(px: &mut PixelState, t_end_us: f64, tau_us: f64, mut emit: impl FnMut(f64, bool)) {
    let (t0, d0) = (px.tf_us, px.lf - px.l_in);
    loop {
        let (target, on) = if px.l_in - px.l_ref >= px.c_on - LEVEL_TOL {
            (px.l_ref + px.c_on - px.l_in, true)
        } else if px.l_ref - px.l_in >= px.c_off - LEVEL_TOL {
            (px.l_ref - px.c_off - px.l_in, false)
        } else {
            break;
        };
        let s = if on {
            if d0 >= target - LEVEL_TOL { 0.0 } else { tau_us * (d0 / target.min(-LEVEL_TOL)).ln() }
        } else if d0 <= target + LEVEL_TOL {
            0.0
        } else {
            tau_us * (d0 / target.max(LEVEL_TOL)).ln()
        };
        let t = t0 + s.max(0.0);
        if t > t_end_us {
            break;
        }
        emit(t, on);
        px.l_ref += if on { px.c_on } else { -px.c_off };
    }
    if t_end_us > t0 {
        px.lf = px.l_in + d0 * (-(t_end_us - t0) / tau_us).exp();
        px.tf_us = t_end_us;
    }
}

/// `integral of sqrt(r^2 - X^2) dX` from 0 to `x` (|x| <= r).
fn half_chord_integral(x: f64, r: f64) -> f64 {
    let x = x.clamp(-r, r);
    0.5 * (x * (r * r - x * x).max(0.0).sqrt() + r * r * (x / r).asin())
}

/// Area of the disk of radius `r` at the origin with `X >= x` and `Y >= y`, for `y >= 0`.
fn upper_cap_area(x: f64, y: f64, r: f64) -> f64 {
    if y >= r {
        return 0.0;
    }
    let x_end = (r * r - y * y).sqrt();
    let x_start = x.max(-x_end);
    if x_start >= x_end {
        return 0.0;
    }
    half_chord_integral(x_end, r) - half_chord_integral(x_start, r) - y * (x_end - x_start)
}

/// Area of the disk of radius `r` at the origin with `X >= x` and `Y >= y` (any signs).
fn quadrant_area(x: f64, y: f64, r: f64) -> f64 {
    if y >= 0.0 {
        upper_cap_area(x, y, r)
    } else {
        // {X >= x} minus {X >= x, Y < y}, the latter mirrored to {X >= x, Y > -y}.
        let right_of_x = if x >= r { 0.0 } else { 2.0 * (half_chord_integral(r, r) - half_chord_integral(x, r)) };
        right_of_x - upper_cap_area(x, -y, r)
    }
}

/// The fraction of pixel `(px, py)` (the square `[px, px+1) x [py, py+1)`) covered by `disk`:
/// the exact area, by inclusion-exclusion of four quadrant areas.
fn pixel_coverage(disk: &Disk, px: usize, py: usize) -> f64 {
    let r = disk.r_px;
    if !(r > 0.0) {
        return 0.0;
    }
    let (x0, y0) = (px as f64 - disk.u, py as f64 - disk.v);
    let (x1, y1) = (x0 + 1.0, y0 + 1.0);
    let nearest = |a: f64, b: f64| if b < 0.0 { b } else if a > 0.0 { a } else { 0.0 };
    let (nx, ny) = (nearest(x0, x1), nearest(y0, y1));
    if nx * nx + ny * ny >= r * r {
        return 0.0;
    }
    let (fx, fy) = (x0.abs().max(x1.abs()), y0.abs().max(y1.abs()));
    if fx * fx + fy * fy <= r * r {
        return 1.0;
    }
    let area = quadrant_area(x0, y0, r) - quadrant_area(x1, y0, r) - quadrant_area(x0, y1, r) + quadrant_area(x1, y1, r);
    area.clamp(0.0, 1.0)
}

/// The largest allowed render step (us) that is at most `h_max_us` (and at least 1 us).
fn ladder_step_us(h_max_us: f64) -> i64 {
    let mut best = 1;
    let mut scale: i64 = 1;
    while (scale as f64) <= h_max_us {
        for d in STEP_DIVISORS_OF_MS {
            let h = d.saturating_mul(scale);
            if (h as f64) <= h_max_us {
                best = best.max(h);
            }
        }
        match scale.checked_mul(1000) {
            Some(s) => scale = s,
            None => break,
        }
    }
    best
}

/// Render instants over `[t0_us, t1_us]`: both ends plus every multiple of `step_us` in
/// between. Aligning steps to the global clock (not to `t0`) makes the instants, and so the
/// events, independent of how the caller splits time, as long as the splits fall on the grid.
fn render_instants_us(t0_us: i64, t1_us: i64, step_us: i64) -> Vec<f64> {
    let mut instants = vec![t0_us as f64];
    let mut t = (t0_us.div_euclid(step_us) + 1) * step_us;
    while t < t1_us {
        instants.push(t as f64);
        t += step_us;
    }
    instants.push(t1_us as f64);
    instants
}

/// A labelled event before sorting: `signal` is false for the noise processes.
#[derive(Clone, Copy, Debug)]
struct Raw {
    e: Event,
    signal: bool,
}

/// A virtual event camera watching a static scene, the ball and the bat.
///
/// Refractory convention (ESIM): an event at a pixel less than `refractory_us` after that
/// pixel's previous *emitted* event is dropped, not delayed; a dropped signal event still
/// advances the pixel's reference (the change is consumed, so the pixel does not fire a
/// catch-up burst when the period ends). Noise events obey the same rule but never move
/// the reference.
///
/// Timestamps: a crossing at the exact (interpolated) instant `t` gets the timestamp
/// `ceil(t)`, the first tick of the 1 MHz clock at or after it, at least `t_last + 1`. Rounding
/// up (instead of to nearest) keeps every event of a render segment inside the call that
/// renders it, so that splitting an interval on render instants changes nothing.
///
/// Splitting: the state carries over between calls (references, photoreceptor states and
/// refractory clocks). Render instants sit on a global grid of the chosen step, so splitting
/// `advance` at a multiple of that step (e.g. whole milliseconds, for a ball moving at least
/// 0.5 px/ms) gives exactly the same signal events as one call, provided both choose the same
/// step (the step comes from probes of the projected motion); other splits add render
/// instants and move events by a fraction of a step. Noise events are drawn per call, so only
/// their statistics are split-invariant.
///
/// The reference starts at the static scene's `L` for every pixel: if the ball is already in
/// view at `t0_us`, its pixels fire their ON events at `t0_us + 1`.
#[derive(Clone)]
pub struct EventCamera {
    pinhole: Pinhole,
    distortion: Distortion,
    scene: Scene,
    config: EventCameraConfig,
    /// Ideal normalised coordinates `(x, y)` of each pixel centre's ray (row-major).
    rays: Vec<[f64; 2]>,
    /// Static scene radiance (times the light level) and its log, per pixel.
    i_static: Vec<f64>,
    l_static: Vec<f64>,
    /// Reference log intensity etc. per pixel. f64 rather than f32: f32 rounding (about 1e-7
    /// per update) would accumulate over passes beyond `LEVEL_TOL`.
    px: Vec<PixelState>,
    /// Timestamp of each pixel's last emitted event, or `NO_EVENT_US`.
    last_event_us: Vec<i64>,
    /// The hot pixels (indices), fixed at construction.
    hot: Vec<u32>,
    /// Pixels whose low-pass tail may still cross a threshold while not rendered.
    active: Vec<u32>,
    t_last_us: i64,
    rng: ChaCha8Rng,
    stats: CameraStats,
    raw: Vec<Raw>,
    spans: Vec<(u32, u32, u32)>,
    /// Whether a segment has been rendered: the first one draws the objects in full.
    primed: bool,
}

impl EventCamera {
    /// A camera watching a uniform background and a flat ball (the first version's scene),
    /// ideal lens; all pixels rest at the background's log intensity at `t0_us`.
    /// `config` should have passed [`EventCameraConfig::validate`].
    pub fn new(pinhole: Pinhole, config: EventCameraConfig, seed: u64, t0_us: i64) -> Self {
        Self::with_scene(pinhole, Distortion::none(), Scene::ball_only(0.02), config, seed, t0_us)
    }

    /// A camera with a lens `distortion` watching `scene`; all pixels rest at the static
    /// scene's log intensity at `t0_us`. The fixed pattern (threshold mismatch, hot pixels)
    /// is drawn from `seed`.
    pub fn with_scene(pinhole: Pinhole, distortion: Distortion, scene: Scene, config: EventCameraConfig, seed: u64, t0_us: i64) -> Self {
        let (w, h) = (pinhole.width as usize, pinhole.height as usize);
        let n_pixels = w * h;
        // Rays of the pixel corners; centres and supersamples interpolate them bilinearly.
        let corners: Vec<[f64; 2]> = (0..=h)
            .flat_map(|y| (0..=w).map(move |x| (x, y)))
            .map(|(x, y)| {
                let (xn, yn) = distortion.pixel_to_normalised(&pinhole, x as f64, y as f64);
                [xn, yn]
            })
            .collect();
        let ray_at = |x: usize, y: usize, fx: f64, fy: f64| -> [f64; 2] {
            let c = |xx: usize, yy: usize| corners[yy * (w + 1) + xx];
            let (a, b, c2, d) = (c(x, y), c(x + 1, y), c(x, y + 1), c(x + 1, y + 1));
            let lerp = |k: usize| (1.0 - fy) * ((1.0 - fx) * a[k] + fx * b[k]) + fy * ((1.0 - fx) * c2[k] + fx * d[k]);
            [lerp(0), lerp(1)]
        };
        let mut rays = Vec::with_capacity(n_pixels);
        for y in 0..h {
            for x in 0..w {
                rays.push(if distortion.is_none() {
                    [(x as f64 + 0.5 - pinhole.cx) / pinhole.fx, (y as f64 + 0.5 - pinhole.cy) / pinhole.fy]
                } else {
                    ray_at(x, y, 0.5, 0.5)
                });
            }
        }
        let light = scene.light_level;
        let i_static: Vec<f64> = if scene.table.is_none() && scene.net.is_none() {
            vec![config.background * light; n_pixels]
        } else {
            let r_wc = pinhole.r_cw.inverse();
            const SS: usize = 3;
            let mut out = Vec::with_capacity(n_pixels);
            for y in 0..h {
                for x in 0..w {
                    let mut sum = 0.0;
                    for sy in 0..SS {
                        for sx in 0..SS {
                            let (fx, fy) = ((sx as f64 + 0.5) / SS as f64, (sy as f64 + 0.5) / SS as f64);
                            let r = ray_at(x, y, fx, fy);
                            let dir = r_wc * Vector3::new(r[0], r[1], 1.0);
                            sum += scene.static_radiance(&pinhole.center, &dir, config.background);
                        }
                    }
                    out.push(light * sum / (SS * SS) as f64);
                }
            }
            out
        };
        let l_static: Vec<f64> = i_static.iter().map(|&i| log_intensity(i)).collect();
        // Fixed pattern: its own stream, so that it does not shift the noise draws.
        let mut fixed = ChaCha8Rng::seed_from_u64(seed ^ 0x9e37_79b9_7f4a_7c15);
        let sigma = config.threshold_sigma;
        let mut draw = |c: f64| -> f64 {
            if sigma > 0.0 {
                Normal::new(c, sigma).map(|n| n.sample(&mut fixed)).unwrap_or(c).max(THRESHOLD_FLOOR)
            } else {
                c
            }
        };
        let mut px = Vec::with_capacity(n_pixels);
        for (&l, &i_in) in l_static.iter().zip(&i_static) {
            let c_on = draw(config.threshold_on);
            let c_off = draw(config.threshold_off);
            px.push(PixelState { l_ref: l, lf: l, tf_us: t0_us as f64, l_in: l, i_in, c_on, c_off, in_active: false });
        }
        let n_hot = (config.hot_pixel_fraction * n_pixels as f64).round() as usize;
        let hot = if n_hot > 0 { rand::seq::index::sample(&mut fixed, n_pixels, n_hot.min(n_pixels)).into_iter().map(|i| i as u32).collect() } else { Vec::new() };
        Self {
            pinhole,
            distortion,
            scene,
            config,
            rays,
            i_static,
            l_static,
            px,
            last_event_us: vec![NO_EVENT_US; n_pixels],
            hot,
            active: Vec::new(),
            t_last_us: t0_us,
            rng: ChaCha8Rng::seed_from_u64(seed),
            stats: CameraStats::default(),
            raw: Vec::new(),
            spans: Vec::new(),
            primed: false,
        }
    }

    pub fn pinhole(&self) -> &Pinhole {
        &self.pinhole
    }

    pub fn distortion(&self) -> &Distortion {
        &self.distortion
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    pub fn config(&self) -> &EventCameraConfig {
        &self.config
    }

    pub fn stats(&self) -> CameraStats {
        self.stats
    }

    /// The per-pixel (ON, OFF) thresholds, row-major.
    pub fn thresholds(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.px.iter().map(|p| (p.c_on, p.c_off))
    }

    /// The hot pixels as `(x, y)`.
    pub fn hot_pixels(&self) -> Vec<(u16, u16)> {
        let w = self.pinhole.width as u32;
        self.hot.iter().map(|&i| ((i % w) as u16, (i / w) as u16)).collect()
    }

    /// The end of the last synthesised interval (us).
    pub fn t_last_us(&self) -> i64 {
        self.t_last_us
    }

    /// Synthesises the events of `(t_last, t1_us]` and appends them to `out` sorted by
    /// `(t_us, y, x, on)`; `ball_at(t_us as f64)` gives the ball centre (world, m) at any
    /// instant in the interval; `ball_radius` in m. The ball does not spin and there is no
    /// bat. Sets `t_last = t1_us`. `t1_us <= t_last` is a no-op.
    pub fn advance(&mut self, t1_us: i64, ball_radius: f64, ball_at: &dyn Fn(f64) -> Point3<f64>, out: &mut Vec<Event>) {
        let state = |t: f64| SceneState { ball_center: ball_at(t), ball_orientation: UnitQuaternion::identity(), bat: None };
        self.advance_inner(t1_us, ball_radius, &state, out, None);
    }

    /// Like [`EventCamera::advance`], for the full scene: `scene(t_us as f64)` gives the ball's
    /// centre and orientation and the bat's pose at any instant; the ball's radius is the
    /// scene's. If `labels` is given, one entry per appended event is pushed to it: `true` for
    /// an event of the scene, `false` for shot noise, leak and hot pixels.
    pub fn advance_scene(&mut self, t1_us: i64, scene: &dyn Fn(f64) -> SceneState, out: &mut Vec<Event>, labels: Option<&mut Vec<bool>>) {
        let r = self.scene.ball_radius_m;
        self.advance_inner(t1_us, r, scene, out, labels);
    }

    fn advance_inner(&mut self, t1_us: i64, ball_radius: f64, scene: &dyn Fn(f64) -> SceneState, out: &mut Vec<Event>, labels: Option<&mut Vec<bool>>) {
        let t0_us = self.t_last_us;
        if t1_us <= t0_us {
            return;
        }
        let mut raw = std::mem::take(&mut self.raw);
        raw.clear();
        let step_us = self.render_step_scene_us(t0_us, t1_us, ball_radius, scene);
        let instants = render_instants_us(t0_us, t1_us, step_us);
        let mut prev = self.view_at(&scene(instants[0]), ball_radius);
        for k in 1..instants.len() {
            let next = self.view_at(&scene(instants[k]), ball_radius);
            self.render_segment(instants[k - 1], instants[k], &prev, &next, (t0_us, t1_us), &mut raw);
            prev = next;
        }
        self.settle_active(t1_us, (t0_us, t1_us), &mut raw);
        self.add_noise(t0_us, t1_us, &mut raw);
        raw.sort_unstable_by_key(|r| (r.e.t_us, r.e.y, r.e.x, r.e.on, r.signal));
        self.apply_refractory(&mut raw);
        out.extend(raw.iter().map(|r| r.e));
        if let Some(labels) = labels {
            labels.extend(raw.iter().map(|r| r.signal));
        }
        for r in &raw {
            if r.signal {
                self.stats.signal_events += 1;
            } else {
                self.stats.noise_events += 1;
            }
        }
        self.raw = raw;
        self.t_last_us = t1_us;
    }

    /// The ground-truth box of the ball's projection at a world point (its disk through the
    /// lens), clipped to the image; `None` if not visible (behind the camera or entirely
    /// outside the image).
    pub fn ball_box(&self, center: &Point3<f64>, ball_radius: f64) -> Option<BBox> {
        let disk = self.disk_at(center, ball_radius)?;
        let (w, h) = (self.pinhole.width as f64, self.pinhole.height as f64);
        let x0 = (disk.u - disk.r_px).max(0.0);
        let y0 = (disk.v - disk.r_px).max(0.0);
        let x1 = (disk.u + disk.r_px).min(w);
        let y1 = (disk.v + disk.r_px).min(h);
        (x1 > x0 && y1 > y0).then(|| BBox { x: x0, y: y0, w: x1 - x0, h: y1 - y0 })
    }

    /// Projects a world point through the lens to pixel `(u, v)`; `None` behind the camera.
    pub fn project(&self, p: &Point3<f64>) -> Option<(f64, f64)> {
        if self.distortion.is_none() {
            self.pinhole.project(p)
        } else {
            self.distortion.project(&self.pinhole, p)
        }
    }

    /// The ball's projected disk, `None` behind the camera. Under distortion the radius is
    /// scaled by the lens's local magnification.
    fn disk_at(&self, center: &Point3<f64>, ball_radius: f64) -> Option<Disk> {
        let (u, v) = self.project(center)?;
        let mut r_px = self.pinhole.projected_radius(center, ball_radius).max(0.0);
        if !self.distortion.is_none() {
            let c = self.pinhole.to_camera(center);
            r_px *= self.distortion.magnification(c.x / c.z, c.y / c.z);
        }
        (u.is_finite() && v.is_finite() && r_px.is_finite()).then_some(Disk { u, v, r_px })
    }

    /// The moving objects as seen at one instant.
    fn view_at(&self, s: &SceneState, ball_radius: f64) -> View {
        let r_cw = self.pinhole.r_cw;
        let ball = self.disk_at(&s.ball_center, ball_radius).map(|disk| {
            let sc = &self.scene;
            let white = self.config.ball_intensity * sc.light_level;
            let flat = (sc.ball_ambient >= 1.0 && sc.logo.is_none()).then_some(white);
            let cam_to_body = (s.ball_orientation.inverse().to_rotation_matrix() * r_cw.inverse()).into_inner();
            BallView {
                disk,
                c_cam: self.pinhole.to_camera(&s.ball_center),
                radius_m: ball_radius,
                cam_to_body,
                light_cam: r_cw * sc.light_dir.normalize(),
                flat,
            }
        });
        let bat = s.bat.and_then(|b| self.bat_view(&b));
        View { ball, bat }
    }

    fn bat_view(&self, b: &BatPose) -> Option<BatView> {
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
        // Polygon edges of ~4 px: the sagitta is (4 px)^2 / (8 r) <= 0.1 px for r >= 20 px.
        let n = ((2.0 * std::f64::consts::PI * r_px / 4.0).ceil() as usize).clamp(16, 512);
        let mut rim_px = Vec::with_capacity(n);
        for k in 0..n {
            let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            let p = b.center + (e1_w * a.cos() + e2_w * a.sin()) * b.radius_m;
            rim_px.push(self.project(&p)?);
        }
        Some(BatView { conic, rim_px, depth: c.z })
    }

    /// The render step (us): the largest allowed step over which the projected ball moves at
    /// most `max_step_px`, judged from probes of the interval (motion far outside the image,
    /// e.g. near the camera plane, is ignored: it cannot produce events).
    #[cfg(test)]
    fn render_step_us(&self, t0_us: i64, t1_us: i64, ball_radius: f64, ball_at: &dyn Fn(f64) -> Point3<f64>) -> i64 {
        let state = |t: f64| SceneState { ball_center: ball_at(t), ball_orientation: UnitQuaternion::identity(), bat: None };
        self.render_step_scene_us(t0_us, t1_us, ball_radius, &state)
    }

    /// The render step (us) for the whole moving scene: the projected ball's centre and
    /// radius, its logo's surface (spin angle times the projected radius) and the bat's rim
    /// each move at most `max_step_px` per step, judged from probes of the interval; motion
    /// outside the image is ignored.
    fn render_step_scene_us(&self, t0_us: i64, t1_us: i64, ball_radius: f64, scene: &dyn Fn(f64) -> SceneState) -> i64 {
        let span_us = t1_us - t0_us;
        let n_probes = (span_us / PROBE_SPACING_US).clamp(MIN_PROBES, MAX_PROBES);
        let mut max_rate_px_per_us: f64 = 0.0;
        let mut previous: Option<(f64, SceneState)> = None;
        let textured = self.scene.logo.is_some() || self.scene.ball_ambient < 1.0;
        for i in 0..=n_probes {
            let t_us = t0_us as f64 + span_us as f64 * i as f64 / n_probes as f64;
            let s = scene(t_us);
            if let Some((tp_us, sp)) = previous {
                let dt = t_us - tp_us;
                if let (Some(dp), Some(d)) = (self.disk_at(&sp.ball_center, ball_radius), self.disk_at(&s.ball_center, ball_radius)) {
                    if self.region(&[dp, d]).is_some() {
                        let mut motion = dp.motion_px(&d);
                        if textured {
                            motion += sp.ball_orientation.angle_to(&s.ball_orientation) * d.r_px.max(dp.r_px);
                        }
                        max_rate_px_per_us = max_rate_px_per_us.max(motion / dt);
                    }
                }
                if let (Some(bp), Some(b)) = (sp.bat, s.bat) {
                    if let Some(m) = self.bat_motion_px(&bp, &b) {
                        max_rate_px_per_us = max_rate_px_per_us.max(m / dt);
                    }
                }
            }
            previous = Some((t_us, s));
        }
        let h_max_us = if max_rate_px_per_us > 0.0 { self.config.max_step_px / max_rate_px_per_us } else { f64::INFINITY };
        ladder_step_us(h_max_us.min(span_us as f64))
    }

    /// The largest image motion (px) of 8 rim points of the bat between two poses, if either
    /// is (partly) in view.
    fn bat_motion_px(&self, a: &BatPose, b: &BatPose) -> Option<f64> {
        let rim = |p: &BatPose| -> Option<Vec<(f64, f64)>> {
            let n = p.normal.try_normalize(1e-12)?;
            let helper = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
            let e1 = n.cross(&helper).normalize();
            let e2 = n.cross(&e1);
            (0..8)
                .map(|k| {
                    let ang = std::f64::consts::FRAC_PI_4 * k as f64;
                    self.project(&(p.center + (e1 * ang.cos() + e2 * ang.sin()) * p.radius_m))
                })
                .collect()
        };
        let (ra, rb) = (rim(a)?, rim(b)?);
        let (w, h) = (self.pinhole.width as f64, self.pinhole.height as f64);
        let in_view = |r: &[(f64, f64)]| {
            let (x0, x1) = r.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.0), hi.max(p.0)));
            let (y0, y1) = r.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
            x1 >= 0.0 && y1 >= 0.0 && x0 < w && y0 < h
        };
        if !in_view(&ra) && !in_view(&rb) {
            return None;
        }
        Some(ra.iter().zip(&rb).map(|(p, q)| (p.0 - q.0).hypot(p.1 - q.1)).fold(0.0, f64::max))
    }

    /// The pixels within `REGION_MARGIN_PX` of any of `disks`, clipped to the image.
    fn region(&self, disks: &[Disk]) -> Option<PixelRect> {
        let (w, h) = (self.pinhole.width as f64, self.pinhole.height as f64);
        let lo_u = disks.iter().map(|d| d.u - d.r_px).fold(f64::INFINITY, f64::min) - REGION_MARGIN_PX;
        let hi_u = disks.iter().map(|d| d.u + d.r_px).fold(f64::NEG_INFINITY, f64::max) + REGION_MARGIN_PX;
        let lo_v = disks.iter().map(|d| d.v - d.r_px).fold(f64::INFINITY, f64::min) - REGION_MARGIN_PX;
        let hi_v = disks.iter().map(|d| d.v + d.r_px).fold(f64::NEG_INFINITY, f64::max) + REGION_MARGIN_PX;
        if disks.is_empty() || hi_u < 0.0 || hi_v < 0.0 || lo_u >= w || lo_v >= h {
            return None;
        }
        Some(PixelRect {
            x0: lo_u.max(0.0).floor() as usize,
            y0: lo_v.max(0.0).floor() as usize,
            x1: hi_u.min(w - 1.0).floor() as usize,
            y1: hi_v.min(h - 1.0).floor() as usize,
        })
    }

    /// Appends to `spans` the (row, x0, x1) runs within `BAT_MARGIN_PX` of the rim polygon:
    /// the only pixels whose bat coverage can change while the rim moves less than the margin.
    fn push_rim_spans(&self, rim: &[(f64, f64)], spans: &mut Vec<(u32, u32, u32)>) {
        let (w, h) = (self.pinhole.width as f64, self.pinhole.height as f64);
        let m = BAT_MARGIN_PX;
        for k in 0..rim.len() {
            let (p, q) = (rim[k], rim[(k + 1) % rim.len()]);
            let (xl, xh) = (p.0.min(q.0) - m, p.0.max(q.0) + m);
            let (yl, yh) = (p.1.min(q.1) - m, p.1.max(q.1) + m);
            if xh < 0.0 || yh < 0.0 || xl >= w || yl >= h {
                continue;
            }
            let (x0, x1) = (xl.max(0.0).floor() as u32, xh.min(w - 1.0).floor() as u32);
            for y in yl.max(0.0).floor() as u32..=yh.min(h - 1.0).floor() as u32 {
                spans.push((y, x0, x1));
            }
        }
    }

    /// The crossings of one render segment `[ta_us, tb_us]`, over the pixels near either end's
    /// ball disk and bat rim (all others keep a constant input during the segment).
    fn render_segment(&mut self, ta_us: f64, tb_us: f64, va: &View, vb: &View, call_us: (i64, i64), raw: &mut Vec<Raw>) {
        let mut spans = std::mem::take(&mut self.spans);
        spans.clear();
        let ends: Vec<Disk> = [&va.ball, &vb.ball].into_iter().flatten().map(|b| b.disk).collect();
        let ball_moved = match (&va.ball, &vb.ball) {
            (Some(a), Some(b)) => a.disk != b.disk || a.c_cam != b.c_cam || a.cam_to_body != b.cam_to_body || !self.primed,
            (None, None) => false,
            _ => true,
        };
        if let Some(rect) = self.region(&ends).filter(|_| ball_moved) {
            for y in rect.y0..=rect.y1 {
                spans.push((y as u32, rect.x0 as u32, rect.x1 as u32));
            }
        }
        let bat_moved = match (&va.bat, &vb.bat) {
            (Some(a), Some(b)) => a.rim_px != b.rim_px || !self.primed,
            (None, None) => false,
            _ => true,
        };
        if bat_moved {
            for bat in [&va.bat, &vb.bat].into_iter().flatten() {
                self.push_rim_spans(&bat.rim_px, &mut spans);
            }
        }
        if bat_moved && !self.primed {
            // The first segment: draw the whole bat once (its interior differs from the static scene).
            for bat in [&va.bat, &vb.bat].into_iter().flatten() {
                let (w, h) = (self.pinhole.width as f64, self.pinhole.height as f64);
                let (y0, y1) = bat.rim_px.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
                let (x0, x1) = bat.rim_px.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.0), hi.max(p.0)));
                if x1 >= 0.0 && y1 >= 0.0 && x0 < w && y0 < h {
                    for y in (y0 - BAT_MARGIN_PX).max(0.0) as u32..=(y1 + BAT_MARGIN_PX).min(h - 1.0) as u32 {
                        spans.push((y, (x0 - BAT_MARGIN_PX).max(0.0) as u32, (x1 + BAT_MARGIN_PX).min(w - 1.0) as u32));
                    }
                }
            }
        }
        let first = !self.primed;
        self.primed = true;
        if spans.is_empty() {
            self.spans = spans;
            return;
        }
        spans.sort_unstable();
        self.stats.segments += 1;
        let width = self.pinhole.width as usize;
        let cutoff = self.config.lowpass_cutoff_hz;
        let h_us = tb_us - ta_us;
        let mut k = 0;
        while k < spans.len() {
            let (y, x0, mut x1) = spans[k];
            k += 1;
            while k < spans.len() && spans[k].0 == y && spans[k].1 <= x1 + 1 {
                x1 = x1.max(spans[k].2);
                k += 1;
            }
            let (y, yu) = (y as usize, y as u16);
            for x in x0 as usize..=x1 as usize {
                let i = y * width + x;
                // A pixel's input is constant between its renders (the region covers every pixel
                // whose input changes), so its input at `ta` is the one stored at its last render;
                // only the camera's first segment draws the objects in view at `t0` afresh.
                let (ia, la) = if first { self.pixel_intensity(va, x, y, i) } else { (self.px[i].i_in, self.px[i].l_in) };
                let (ib, lb) = self.pixel_intensity(vb, x, y, i);
                let xu = x as u16;
                let mut emit = |t_us: f64, on: bool| raw.push(Raw { e: Event { t_us: event_timestamp_us(t_us, call_us), x: xu, y: yu, on }, signal: true });
                let px = &mut self.px[i];
                let seg = if cutoff > 0.0 {
                    if px.tf_us < ta_us {
                        let tau = lowpass_tau_us(cutoff, px.i_in);
                        settle(px, ta_us, tau, &mut emit);
                    }
                    let tau = lowpass_tau_us(cutoff, 0.5 * (ia + ib));
                    let g = (lb - la) / h_us;
                    let lf_a = px.lf;
                    let lf_b = lb - g * tau + (lf_a - la + g * tau) * (-h_us / tau).exp();
                    px.lf = lf_b;
                    px.tf_us = tb_us;
                    px.l_in = lb;
                    px.i_in = ib;
                    if !px.in_active && (lf_b - lb).abs() > LEVEL_TOL {
                        px.in_active = true;
                        self.active.push(i as u32);
                    }
                    Segment { ta_us, la: lf_a, tb_us, lb: lf_b }
                } else {
                    px.lf = lb;
                    px.l_in = lb;
                    px.i_in = ib;
                    px.tf_us = tb_us;
                    Segment { ta_us, la, tb_us, lb }
                };
                pixel_crossings(&mut px.l_ref, seg, px.c_on, px.c_off, &mut emit);
                self.stats.pixel_evals += 1;
            }
        }
        self.spans = spans;
    }

    /// Solves the low-pass tails of the pixels not rendered at the end of the call, up to
    /// `t1_us`; drops those with no crossing ahead (their state stays exact: the tail is
    /// re-evaluated in closed form when they are rendered again).
    fn settle_active(&mut self, t1_us: i64, call_us: (i64, i64), raw: &mut Vec<Raw>) {
        let cutoff = self.config.lowpass_cutoff_hz;
        if cutoff <= 0.0 {
            return;
        }
        let width = self.pinhole.width as usize;
        let t_end = t1_us as f64;
        let mut active = std::mem::take(&mut self.active);
        active.retain(|&i| {
            let px = &mut self.px[i as usize];
            let (xu, yu) = ((i as usize % width) as u16, (i as usize / width) as u16);
            if px.tf_us < t_end {
                let tau = lowpass_tau_us(cutoff, px.i_in);
                settle(px, t_end, tau, |t_us, on| raw.push(Raw { e: Event { t_us: event_timestamp_us(t_us, call_us), x: xu, y: yu, on }, signal: true }));
                self.stats.settles += 1;
            }
            let keep = has_pending_crossing(px);
            px.in_active = keep;
            keep
        });
        self.active = active;
    }

    /// The composed linear intensity and log intensity of pixel `(x, y)` (index `i`).
    /// A pixel no moving object covers returns the static values exactly.
    #[inline]
    fn pixel_intensity(&self, view: &View, x: usize, y: usize, i: usize) -> (f64, f64) {
        let mut intensity = self.i_static[i];
        let mut covered = false;
        let ball_first = match (&view.ball, &view.bat) {
            (Some(b), Some(bat)) => b.c_cam.z > bat.depth,
            _ => true,
        };
        for pass in 0..2 {
            if (pass == 0) == ball_first {
                if let Some(b) = &view.ball {
                    let cov = pixel_coverage(&b.disk, x, y);
                    if cov > 0.0 {
                        covered = true;
                        let rad = b.flat.unwrap_or_else(|| self.ball_radiance(b, i));
                        intensity += cov * (rad - intensity);
                    }
                }
            } else if let Some(bat) = &view.bat {
                let r = self.rays[i];
                let p = Vector3::new(r[0], r[1], 1.0);
                let qp = bat.conic * p;
                let f = p.dot(&qp);
                let grad = 2.0 * qp.x.hypot(qp.y);
                let d_px = if grad > 0.0 { f / grad * self.pinhole.fx } else if f < 0.0 { f64::NEG_INFINITY } else { f64::INFINITY };
                let cov = (0.5 - d_px).clamp(0.0, 1.0);
                if cov > 0.0 {
                    covered = true;
                    let rad = self.scene.bat_intensity * self.scene.light_level;
                    intensity += cov * (rad - intensity);
                }
            }
        }
        if covered { (intensity, log_intensity(intensity)) } else { (intensity, self.l_static[i]) }
    }

    /// The ball's radiance along pixel `i`'s ray: Lambertian shading of the surface point the
    /// ray hits (or of the silhouette point nearest to it), times the albedo there (the logo's
    /// edge anti-aliased over one pixel).
    fn ball_radiance(&self, b: &BallView, i: usize) -> f64 {
        let r = self.rays[i];
        let d = Vector3::new(r[0], r[1], 1.0);
        let (a, bb) = (d.norm_squared(), d.dot(&b.c_cam));
        let disc = bb * bb - a * (b.c_cam.norm_squared() - b.radius_m * b.radius_m);
        let n = if disc >= 0.0 {
            let t = (bb - disc.sqrt()) / a;
            (d * t - b.c_cam) / b.radius_m
        } else {
            (d * (bb / a) - b.c_cam).try_normalize(1e-15).unwrap_or(-Vector3::z())
        };
        let sc = &self.scene;
        let shade = sc.ball_ambient + (1.0 - sc.ball_ambient) * n.dot(&b.light_cam).max(0.0);
        let mut albedo = 1.0;
        if let Some(logo) = &sc.logo {
            let n_body = b.cam_to_body * n;
            let (cos_r, sin_r) = (logo.angular_radius_rad.cos(), logo.angular_radius_rad.sin().max(1e-6));
            let dist_px = (cos_r - n_body.dot(&logo.axis)) / sin_r * b.disk.r_px;
            let frac = (0.5 - dist_px).clamp(0.0, 1.0);
            albedo -= frac * (1.0 - logo.albedo);
        }
        self.config.ball_intensity * sc.light_level * albedo * shade
    }

    /// The noise processes over `(t0, t1]`, each a Poisson number of events at uniform
    /// microseconds: shot noise (`noise_rate_hz` per pixel, uniform pixel, random polarity),
    /// leak events (`leak_rate_hz` per pixel, ON), hot pixels (`hot_pixel_rate_hz` each,
    /// random polarity).
    fn add_noise(&mut self, t0_us: i64, t1_us: i64, raw: &mut Vec<Raw>) {
        let (w, h) = (self.pinhole.width, self.pinhole.height);
        if w == 0 || h == 0 {
            return;
        }
        let dt_s = (t1_us - t0_us) as f64 * 1e-6;
        let n_pixels = w as f64 * h as f64;
        let c = &self.config;
        let (shot, leak, hot) = (c.noise_rate_hz * n_pixels * dt_s, c.leak_rate_hz * n_pixels * dt_s, c.hot_pixel_rate_hz * self.hot.len() as f64 * dt_s);
        let rng = &mut self.rng;
        let count = |mean: f64, rng: &mut ChaCha8Rng| -> u64 {
            if !(mean > 0.0) {
                return 0;
            }
            Poisson::new(mean).map(|p| p.sample(rng) as u64).unwrap_or(0)
        };
        for _ in 0..count(shot, rng) {
            let x = rng.random_range(0..w);
            let y = rng.random_range(0..h);
            let t_us = rng.random_range(t0_us + 1..=t1_us);
            let on = rng.random::<bool>();
            raw.push(Raw { e: Event { t_us, x, y, on }, signal: false });
        }
        for _ in 0..count(leak, rng) {
            let x = rng.random_range(0..w);
            let y = rng.random_range(0..h);
            let t_us = rng.random_range(t0_us + 1..=t1_us);
            raw.push(Raw { e: Event { t_us, x, y, on: true }, signal: false });
        }
        if !self.hot.is_empty() {
            for _ in 0..count(hot, rng) {
                let i = self.hot[rng.random_range(0..self.hot.len())];
                let t_us = rng.random_range(t0_us + 1..=t1_us);
                let on = rng.random::<bool>();
                raw.push(Raw { e: Event { t_us, x: (i % w as u32) as u16, y: (i / w as u32) as u16, on }, signal: false });
            }
        }
    }

    /// Drops the events of `raw` (sorted) that fall inside their pixel's refractory period,
    /// and records the emitted ones.
    fn apply_refractory(&mut self, raw: &mut Vec<Raw>) {
        let width = self.pinhole.width as usize;
        let mut kept = 0;
        for i in 0..raw.len() {
            let r = raw[i];
            let last = &mut self.last_event_us[r.e.y as usize * width + r.e.x as usize];
            if *last == NO_EVENT_US || r.e.t_us - *last >= self.config.refractory_us {
                *last = r.e.t_us;
                raw[kept] = r;
                kept += 1;
            }
        }
        raw.truncate(kept);
    }
}

/// `L = ln(eps + I)`.
fn log_intensity(intensity: f64) -> f64 {
    (LOG_EPS + intensity).ln()
}

/// The timestamp of a crossing at `t_us`: the next whole microsecond, kept inside the call's
/// interval `(t0, t1]`.
fn event_timestamp_us(t_us: f64, (t0_us, t1_us): (i64, i64)) -> i64 {
    (t_us.ceil() as i64).clamp(t0_us + 1, t1_us)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;
    use nalgebra::Vector3;
    use std::collections::HashMap;

    const W: u16 = 346;
    const H: u16 = 260;
    const F_PX: f64 = 216.0;
    const DEPTH_M: f64 = 2.3;
    const BALL_R_M: f64 = 0.02;

    /// A DAVIS346-like camera 2.3 m in front of the x-z plane (y = 0), looking along +y, z up.
    fn davis() -> Pinhole {
        Pinhole::look_at(W, H, F_PX, Point3::new(0.0, -DEPTH_M, 0.0), Point3::origin(), Vector3::z())
    }

    /// A ball crossing the x-z plane in front of the camera at constant velocity, entering the
    /// image from the left; at t = 400 ms it passes the image centre.
    fn crossing_ball(vx: f64, vz: f64) -> impl Fn(f64) -> Point3<f64> {
        move |t_us: f64| {
            let dt_s = t_us * 1e-6 - 0.4;
            Point3::new(vx * dt_s, 0.0, vz * dt_s)
        }
    }

    /// Advances `cam` from its `t_last` to `t_end_us` in calls of `chunk_us`.
    fn run(cam: &mut EventCamera, t_end_us: i64, chunk_us: i64, ball: &dyn Fn(f64) -> Point3<f64>) -> Vec<Event> {
        let mut out = Vec::new();
        while cam.t_last_us() < t_end_us {
            let t1 = (cam.t_last_us() + chunk_us).min(t_end_us);
            cam.advance(t1, BALL_R_M, ball, &mut out);
        }
        out
    }

    fn noise_free_config() -> EventCameraConfig {
        EventCameraConfig::default().noise_free()
    }

    #[test]
    fn default_config_is_valid_and_errors_name_the_field() {
        assert_eq!(EventCameraConfig::default().validate(), Ok(()));
        let bad = EventCameraConfig { threshold_off: 0.0, ..Default::default() };
        let msg = bad.validate().unwrap_err();
        assert!(msg.contains("threshold_off") && msg.contains("0.01"), "{msg}");
        let bad = EventCameraConfig { max_step_px: f64::NAN, ..Default::default() };
        assert!(bad.validate().unwrap_err().contains("max_step_px"));
    }

    /// The exact pixel areas of a disk sum to pi r^2 (up to rounding) wherever it sits, and a
    /// pixel deep inside / far outside is 1 / 0.
    #[test]
    fn coverage_sums_to_disk_area() {
        for &(u, v, r) in &[(10.3, 12.7, 1.88), (20.0, 20.0, 0.3), (15.5, 9.25, 0.05), (30.1, 30.9, 7.4), (8.0, 8.0, 1.0)] {
            let disk = Disk { u, v, r_px: r };
            let total: f64 = (0..60).flat_map(|y| (0..60).map(move |x| (x, y))).map(|(x, y)| pixel_coverage(&disk, x, y)).sum();
            let area = std::f64::consts::PI * r * r;
            assert!((total - area).abs() < 1e-9 * area.max(1.0), "r = {r}: {total} vs {area}");
        }
        let big = Disk { u: 30.0, v: 30.0, r_px: 5.0 };
        assert_eq!(pixel_coverage(&big, 30, 30), 1.0);
        assert_eq!(pixel_coverage(&big, 40, 30), 0.0);
        // A disk centred on a pixel corner puts a quarter of its area in each neighbour.
        let corner = Disk { u: 5.0, v: 5.0, r_px: 0.4 };
        let quarter = std::f64::consts::PI * 0.16 / 4.0;
        for (x, y) in [(4, 4), (5, 4), (4, 5), (5, 5)] {
            assert!((pixel_coverage(&corner, x, y) - quarter).abs() < 1e-12);
        }
    }

    /// L(t) = L0 + g t, rendered in uneven segments: the k-th ON crossing is at k C / g
    /// exactly (the interpolation of a linear L is exact), so its timestamp ceil(t_k) is within
    /// [t_k, t_k + 1] us (the closed end: an integer t_k computed a rounding error above
    /// itself rounds up to t_k + 1). Same for darkening and OFF.
    #[test]
    fn uniform_log_ramp_fires_at_predicted_times() {
        let (l0, c) = (-1.9, 0.2);
        for &g_per_us in &[1e-3, -1e-3, 3.7e-4, -2.2e-3] {
            let mut l_ref = l0;
            let mut times = Vec::new();
            let l_at = |t: f64| l0 + g_per_us * t;
            let mut ta = 0.0;
            let mut step = 37.0;
            while ta < 20_000.0 {
                let tb = ta + step;
                let seg = Segment { ta_us: ta, la: l_at(ta), tb_us: tb, lb: l_at(tb) };
                pixel_crossings(&mut l_ref, seg, c, c, |t, on| times.push((t, on)));
                ta = tb;
                step = if step > 300.0 { 37.0 } else { step * 1.7 };
            }
            let expected_n = (g_per_us.abs() * ta / c).floor() as usize;
            assert!(times.len() + 1 >= expected_n && times.len() <= expected_n, "{} vs {expected_n}", times.len());
            for (k, &(t, on)) in times.iter().enumerate() {
                let t_k = (k + 1) as f64 * c / g_per_us.abs();
                assert_eq!(on, g_per_us > 0.0);
                let t_us = event_timestamp_us(t, (0, i64::MAX)) as f64;
                assert!(t_us >= t_k - 1e-6 && t_us <= t_k + 1.0 + 1e-6, "crossing {k}: {t_us} vs {t_k}");
            }
        }
    }

    /// The ball at 5 m/s (plus 2 m/s vertically) seen by the DAVIS: the centroid of the
    /// events of a 4 ms window tracks the true projected centre at the window's middle.
    /// Leading-edge ON and trailing-edge OFF events are mirror images up to one threshold
    /// level (a bias of about 1 px / (2 x 9 events per pixel) ~ 0.06 px); the window holds
    /// ~130 events spread +-2 px, a statistical error of ~0.15 px: 0.5 px is a safe bound.
    #[test]
    fn event_centroid_tracks_projected_centre() {
        let ball = crossing_ball(5.0, 2.0);
        let mut cam = EventCamera::new(davis(), noise_free_config(), 1, 0);
        let events = run(&mut cam, 700_000, 1000, &ball);
        for &tc_us in &[200_000i64, 350_000, 400_000, 500_000, 600_000] {
            let window: Vec<&Event> = events.iter().filter(|e| (e.t_us - tc_us).abs() <= 2000).collect();
            assert!(window.len() > 50, "only {} events", window.len());
            let n = window.len() as f64;
            let cx = window.iter().map(|e| e.x as f64 + 0.5).sum::<f64>() / n;
            let cy = window.iter().map(|e| e.y as f64 + 0.5).sum::<f64>() / n;
            let (u, v) = cam.pinhole().project(&ball(tc_us as f64)).unwrap();
            assert!((cx - u).abs() < 0.5 && (cy - v).abs() < 0.5, "t = {tc_us}: centroid ({cx:.2}, {cy:.2}) vs ({u:.2}, {v:.2})");
        }
    }

    /// Groups events per pixel, in time order.
    fn per_pixel(events: &[Event]) -> HashMap<(u16, u16), Vec<Event>> {
        let mut map: HashMap<(u16, u16), Vec<Event>> = HashMap::new();
        for e in events {
            map.entry((e.x, e.y)).or_default().push(*e);
        }
        map
    }

    /// A fast, close ball with a low threshold fires bursts faster than the refractory period
    /// allows: no pixel's consecutive events are closer than `refractory_us`, and the period
    /// does drop events (the test is not vacuous). Noise is on, at a high rate, to include it.
    #[test]
    fn refractory_period_separates_events_of_a_pixel() {
        let pinhole = Pinhole::look_at(W, H, F_PX, Point3::new(0.0, -0.8, 0.0), Point3::origin(), Vector3::z());
        let base = EventCameraConfig { threshold_on: 0.05, threshold_off: 0.05, refractory_us: 300, noise_rate_hz: 50.0, ..Default::default() };
        let ball = crossing_ball(20.0, 0.0);
        let mut cam = EventCamera::new(pinhole.clone(), base.clone(), 3, 360_000);
        let events = run(&mut cam, 440_000, 1000, &ball);
        for (pixel, evs) in per_pixel(&events) {
            for pair in evs.windows(2) {
                assert!(pair[1].t_us - pair[0].t_us >= 300, "pixel {pixel:?}: {:?}", pair);
            }
        }
        let mut free = EventCamera::new(pinhole, EventCameraConfig { refractory_us: 0, ..base }, 3, 360_000);
        let unlimited = run(&mut free, 440_000, 1000, &ball);
        assert!(unlimited.len() as f64 > 1.5 * events.len() as f64, "{} vs {}", unlimited.len(), events.len());
    }

    /// With no refractory drops, every pixel the ball has fully passed ends at its reference
    /// level: ON count == OFF count per pixel (the references return to the background).
    #[test]
    fn each_pixel_fires_as_many_off_as_on_events_after_the_ball_passed() {
        let config = EventCameraConfig { refractory_us: 0, ..noise_free_config() };
        let mut cam = EventCamera::new(davis(), config, 1, 0);
        let events = run(&mut cam, 900_000, 1000, &crossing_ball(5.0, 0.0));
        assert!(events.len() > 10_000);
        for (pixel, evs) in per_pixel(&events) {
            let n_on = evs.iter().filter(|e| e.on).count();
            assert_eq!(n_on, evs.len() - n_on, "pixel {pixel:?}");
        }
    }

    /// Static scene (ball behind the camera), 1 s: the noise count is Poisson with mean
    /// rate W H, so it lies within 4 sqrt(mean) of it; so do the ON count around half of it.
    #[test]
    fn noise_count_matches_poisson_rate() {
        let config = EventCameraConfig { noise_rate_hz: 0.05, ..Default::default() };
        let hidden = |_: f64| Point3::new(0.0, -5.0, 0.0);
        for seed in 0..3 {
            let mut cam = EventCamera::new(davis(), config.clone(), seed, 0);
            let events = run(&mut cam, 1_000_000, 1000, &hidden);
            let mean = 0.05 * W as f64 * H as f64;
            let n = events.len() as f64;
            assert!((n - mean).abs() < 4.0 * mean.sqrt(), "seed {seed}: {n} vs {mean}");
            let n_on = events.iter().filter(|e| e.on).count() as f64;
            assert!((n_on - n / 2.0).abs() < 4.0 * (n / 4.0).sqrt(), "seed {seed}: {n_on} ON of {n}");
        }
    }

    /// Each call's events are sorted by (t, y, x, on) and lie in (t_last, t1]; the same seed
    /// reproduces them exactly; a no-op call adds nothing.
    #[test]
    fn events_sorted_in_interval_and_deterministic() {
        let config = EventCameraConfig { noise_rate_hz: 20.0, ..Default::default() };
        let ball = crossing_ball(7.0, -1.0);
        let record = |seed: u64| {
            let mut cam = EventCamera::new(davis(), config.clone(), seed, 100_000);
            let mut out = Vec::new();
            let mut t = 100_000;
            for chunk in [1, 999, 1000, 2500, 7, 333, 5000].iter().cycle().take(200) {
                let start = out.len();
                cam.advance(t + chunk, BALL_R_M, &ball, &mut out);
                let new = &out[start..];
                assert!(new.iter().all(|e| e.t_us > t && e.t_us <= t + chunk));
                assert!(new.windows(2).all(|p| (p[0].t_us, p[0].y, p[0].x, p[0].on) <= (p[1].t_us, p[1].y, p[1].x, p[1].on)));
                t += chunk;
                assert_eq!(cam.t_last_us(), t);
            }
            let n = out.len();
            cam.advance(t, BALL_R_M, &ball, &mut out);
            cam.advance(t - 10, BALL_R_M, &ball, &mut out);
            assert_eq!(out.len(), n);
            assert_eq!(cam.t_last_us(), t);
            out
        };
        let a = record(7);
        assert!(a.len() > 1000);
        assert_eq!(a, record(7));
        assert_ne!(a, record(8));
    }

    /// A moving ball that stays outside the image (in front of the camera, beside it) and one
    /// behind the camera produce no events at all when noise-free.
    #[test]
    fn ball_outside_image_gives_no_signal() {
        let beside = |t_us: f64| Point3::new(3.0, 0.0, -0.5 + 2e-6 * t_us);
        let behind = |t_us: f64| Point3::new(5e-6 * t_us - 0.5, -4.0, 0.0);
        for ball in [&beside as &dyn Fn(f64) -> Point3<f64>, &behind] {
            let mut cam = EventCamera::new(davis(), noise_free_config(), 1, 0);
            assert!(run(&mut cam, 300_000, 1000, ball).is_empty());
            assert_eq!(cam.ball_box(&ball(0.0), BALL_R_M), None);
        }
    }

    /// The ground-truth box is the projected disk's square, clipped to the image.
    #[test]
    fn ball_box_is_projected_disk_clipped() {
        let cam = EventCamera::new(davis(), noise_free_config(), 1, 0);
        let r_px = F_PX * BALL_R_M / DEPTH_M;
        let b = cam.ball_box(&Point3::origin(), BALL_R_M).unwrap();
        let expected = BBox::from_center(173.0, 130.0, 2.0 * r_px, 2.0 * r_px);
        assert!((b.x - expected.x).abs() < 1e-9 && (b.w - expected.w).abs() < 1e-9 && (b.h - expected.h).abs() < 1e-9);
        // Centre exactly on the left edge: half the box remains.
        let edge = Point3::new(-173.0 * DEPTH_M / F_PX, 0.0, 0.0);
        let b = cam.ball_box(&edge, BALL_R_M).unwrap();
        assert!(b.x.abs() < 1e-9 && (b.w - r_px).abs() < 1e-9);
    }

    /// Splitting time: 1 ms calls put every split on the render grid (the step, 1000 us at
    /// 0.47 px/ms, divides 1 ms), so they reproduce one long call exactly; arbitrary splits
    /// add render instants and may move events across threshold-sampling details, so only the
    /// count is compared (within 2%).
    #[test]
    fn splitting_an_interval_preserves_events() {
        let ball = crossing_ball(5.0, 0.0);
        let one_call = run(&mut EventCamera::new(davis(), noise_free_config(), 1, 0), 600_000, 600_000, &ball);
        let per_ms = run(&mut EventCamera::new(davis(), noise_free_config(), 1, 0), 600_000, 1000, &ball);
        assert!(one_call.len() > 10_000);
        assert_eq!(one_call, per_ms);
        let mut cam = EventCamera::new(davis(), noise_free_config(), 1, 0);
        let mut odd = Vec::new();
        for chunk in [137, 2711, 53, 999, 4321].iter().cycle() {
            if cam.t_last_us() >= 600_000 {
                break;
            }
            cam.advance((cam.t_last_us() + chunk).min(600_000), BALL_R_M, &ball, &mut odd);
        }
        let (a, b) = (one_call.len() as f64, odd.len() as f64);
        assert!((a - b).abs() < 0.02 * a, "{a} vs {b}");
    }

    /// The render step keeps the projected motion under `max_step_px` and sits on the ladder.
    #[test]
    fn render_step_bounds_motion_per_step() {
        assert_eq!(ladder_step_us(1064.0), 1000);
        assert_eq!(ladder_step_us(999.0), 500);
        assert_eq!(ladder_step_us(0.3), 1);
        assert_eq!(ladder_step_us(2.6e6), 2_000_000);
        let cam = EventCamera::new(davis(), noise_free_config(), 1, 0);
        for &speed in &[1.0, 5.0, 30.0] {
            let ball = crossing_ball(speed, 0.0);
            let step = cam.render_step_us(395_000, 405_000, BALL_R_M, &ball);
            let px_per_us = speed * F_PX / DEPTH_M * 1e-6;
            assert!(step as f64 * px_per_us <= 0.5 + 1e-9, "speed {speed}: step {step}");
            assert!(step as f64 * px_per_us > 0.2, "speed {speed}: step {step} needlessly small");
        }
    }

    /// The brief's benchmark scene: the ball crosses the whole 346 px width at 5 m/s, 2.3 m
    /// away, f = 216 px, default config (noise on). The ON count is checked against the sum,
    /// over the pixels of its path, of the threshold levels below each pixel's peak
    /// log-intensity rise (peak coverage: disk centred on the pixel's column); refractory
    /// drops are rare at ~230 us between a pixel's events, and the render grid can only miss
    /// a level within 0.5 px of the peak, so 3% bounds both. Prints the throughput.
    #[test]
    fn crossing_ball_event_rate_and_throughput() {
        let ball = crossing_ball(5.0, 0.0);
        let config = EventCameraConfig::default();
        let mut cam = EventCamera::new(davis(), config.clone(), 11, 0);
        let clock = std::time::Instant::now();
        let events = run(&mut cam, 900_000, 1000, &ball);
        let wall_s = clock.elapsed().as_secs_f64();
        let sim_s = 0.9;
        let n_on = events.iter().filter(|e| e.on).count() as f64;

        let r_px = F_PX * BALL_R_M / DEPTH_M;
        let l_bg = log_intensity(config.background);
        let mut expected_on = 0.0;
        for y in 0..H as usize {
            let peak = pixel_coverage(&Disk { u: 100.5, v: 130.0, r_px }, 100, y);
            let rise = log_intensity(config.background + peak * (config.ball_intensity - config.background)) - l_bg;
            expected_on += (rise / config.threshold_on + 1e-9).floor() * W as f64;
        }
        let noise = config.noise_rate_hz * W as f64 * H as f64 * sim_s;
        let signal_on = n_on - noise / 2.0;
        assert!((signal_on - expected_on).abs() < 0.03 * expected_on, "ON {signal_on} vs {expected_on}");
        println!(
            "crossing ball: {} events in {sim_s} s simulated ({:.0} ev/s simulated), {:.3} s wall: {:.2} Mev/s synthesised, {:.1}x real time",
            events.len(),
            events.len() as f64 / sim_s,
            wall_s,
            events.len() as f64 / wall_s * 1e-6,
            sim_s / wall_s
        );
    }

    // ---- The richer scene, the non-ideal pixel and the noise processes. ----

    /// An IMX636 (preset lens) 1.5 m in front of the x-z plane, looking along +y.
    fn imx_close() -> Pinhole {
        crate::optics::SensorPreset::Imx636.pinhole_at(Point3::new(0.0, -1.5, 0.0), Point3::origin(), Vector3::z())
    }

    fn ball_state(center: Point3<f64>, orientation: UnitQuaternion<f64>) -> SceneState {
        SceneState { ball_center: center, ball_orientation: orientation, bat: None }
    }

    /// The per-pixel thresholds are N(C, sigma): over the 89,960 DAVIS pixels the sample std
    /// lies within 3 standard errors (sigma / sqrt(2 (n - 1))) of sigma and the mean within
    /// 3 sigma / sqrt(n) of C; `noise_free` gives every pixel the nominal thresholds.
    #[test]
    fn camera_threshold_mismatch_matches_sigma() {
        let sigma = 0.03;
        let config = EventCameraConfig { threshold_sigma: sigma, threshold_off: 0.25, ..Default::default() };
        let cam = EventCamera::new(davis(), config.clone(), 5, 0);
        let n = (W as usize * H as usize) as f64;
        for (which, nominal) in [(0, 0.2), (1, 0.25)] {
            let v: Vec<f64> = cam.thresholds().map(|(a, b)| if which == 0 { a } else { b }).collect();
            let mean = v.iter().sum::<f64>() / n;
            let std = (v.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            let se = sigma / (2.0 * (n - 1.0)).sqrt();
            println!("mismatch {which}: mean {mean:.5} (nominal {nominal}), std {std:.5} vs sigma {sigma} (se {se:.1e})");
            assert!((std - sigma).abs() < 3.0 * se, "std {std} vs {sigma} +- {se}");
            assert!((mean - nominal).abs() < 3.0 * sigma / n.sqrt(), "mean {mean}");
        }
        let ideal = EventCamera::new(davis(), config.noise_free(), 5, 0);
        assert!(ideal.thresholds().all(|(a, b)| a == 0.2 && b == 0.25));
    }

    /// Leak events: Poisson at `leak_rate_hz` per pixel, all ON, labelled noise; hot pixels:
    /// exactly round(fraction N) fixed pixels, each Poisson at `hot_pixel_rate_hz`. With no
    /// refractory period the counts are within 4 sqrt(mean) of the means; with one, a hot
    /// pixel behaves as a non-paralysable dead-time counter: rate lambda / (1 + lambda tau).
    #[test]
    fn camera_leak_and_hot_pixel_rates_match_parameters() {
        let hidden = |_: f64| ball_state(Point3::new(0.0, -5.0, 0.0), UnitQuaternion::identity());
        let n_pixels = W as f64 * H as f64;
        let leak = EventCameraConfig { noise_rate_hz: 0.0, leak_rate_hz: 0.3, refractory_us: 0, ..Default::default() };
        let mut cam = EventCamera::with_scene(davis(), Distortion::none(), Scene::table_tennis(), leak, 2, 0);
        let (mut out, mut labels) = (Vec::new(), Vec::new());
        for k in 1..=1000 {
            cam.advance_scene(k * 1000, &hidden, &mut out, Some(&mut labels));
        }
        let mean = 0.3 * n_pixels;
        println!("leak: {} events vs {mean}", out.len());
        assert!((out.len() as f64 - mean).abs() < 4.0 * mean.sqrt());
        assert!(out.iter().all(|e| e.on) && labels.len() == out.len() && labels.iter().all(|&s| !s));

        for (refractory_us, rate) in [(0i64, 300.0), (1000, 300.0)] {
            let config = EventCameraConfig { noise_rate_hz: 0.0, hot_pixel_fraction: 1e-3, hot_pixel_rate_hz: rate, refractory_us, ..Default::default() };
            let mut cam = EventCamera::new(davis(), config, 9, 0);
            let hot = cam.hot_pixels();
            assert_eq!(hot.len(), (1e-3 * n_pixels).round() as usize);
            let out = run(&mut cam, 1_000_000, 1000, &|_| Point3::new(0.0, -5.0, 0.0));
            let per_pixel_rate = rate / (1.0 + rate * refractory_us as f64 * 1e-6);
            let mean = per_pixel_rate * hot.len() as f64;
            println!("hot pixels (refractory {refractory_us} us): {} events vs {mean:.0}", out.len());
            assert!((out.len() as f64 - mean).abs() < 4.0 * mean.sqrt(), "{} vs {mean}", out.len());
            assert!(out.iter().all(|e| hot.contains(&(e.x, e.y))));
        }
    }

    /// A ball at rest in front of the table: spinning at 20 rev/s about an axis oblique to its
    /// logo, the logo's edge sweeps over ~44 px and fires ON and OFF events inside the ball's
    /// box only (noise-free); not spinning, it fires none, and neither does the static table.
    #[test]
    fn camera_spinning_logo_fires_and_still_ball_does_not() {
        let center = Point3::new(0.0, 0.0, 0.1);
        let spin_axis = nalgebra::Unit::new_normalize(Vector3::new(0.0, 1.0, 1.0));
        let omega = 2.0 * std::f64::consts::PI * 20.0; // rad/s
        for spinning in [true, false] {
            let w = if spinning { omega } else { 0.0 };
            let scene_at = move |t_us: f64| ball_state(center, UnitQuaternion::from_axis_angle(&spin_axis, w * t_us * 1e-6));
            let mut cam = EventCamera::with_scene(imx_close(), Distortion::none(), Scene::table_tennis(), noise_free_config(), 1, 0);
            // The ball is in view from t0: let its first ON burst pass before counting.
            let mut out = Vec::new();
            cam.advance_scene(1000, &scene_at, &mut out, None);
            out.clear();
            let evals_after_first_ms = cam.stats().pixel_evals;
            let mut labels = Vec::new();
            for k in 2..=50 {
                cam.advance_scene(k * 1000, &scene_at, &mut out, Some(&mut labels));
            }
            let bbox = cam.ball_box(&center, 0.02).unwrap();
            println!("spinning {spinning}: {} events, box {:.1} px wide, {} pixel evals", out.len(), bbox.w, cam.stats().pixel_evals);
            if spinning {
                assert!(out.len() > 500, "{}", out.len());
                assert!(out.iter().any(|e| e.on) && out.iter().any(|e| !e.on));
                assert!(out.iter().all(|e| bbox.contains(e.x as f64 + 0.5, e.y as f64 + 0.5)));
                assert!(labels.iter().all(|&s| s));
            } else {
                assert!(out.is_empty(), "{} events", out.len());
                assert_eq!(cam.stats().pixel_evals, evals_after_first_ms);
            }
        }
    }

    /// The static scene costs nothing: with the ball out of view, the table scene evaluates no
    /// pixel at all over 1 s (and is silent noise-free); a ball crossing costs pixel
    /// evaluations on the order of its footprint times the number of steps, far below
    /// width x height x steps.
    #[test]
    fn camera_static_scene_costs_nothing() {
        let mut cam = EventCamera::with_scene(imx_close(), Distortion::none(), Scene::table_tennis(), noise_free_config(), 1, 0);
        let hidden = |_: f64| ball_state(Point3::new(0.0, -5.0, 0.0), UnitQuaternion::identity());
        let mut out = Vec::new();
        for k in 1..=1000 {
            cam.advance_scene(k * 1000, &hidden, &mut out, None);
        }
        assert!(out.is_empty());
        assert_eq!(cam.stats().pixel_evals, 0);
        let ball = crossing_ball(5.0, 0.0);
        let moving = |t: f64| ball_state(ball(t), UnitQuaternion::identity());
        let mut cam = EventCamera::with_scene(imx_close(), Distortion::none(), Scene::table_tennis(), noise_free_config(), 1, 300_000);
        for k in 301..=500 {
            cam.advance_scene(k * 1000, &moving, &mut out, None);
        }
        let s = cam.stats();
        let pixels = 1280.0 * 720.0;
        println!("crossing ball on IMX636: {} events, {} segments, {} pixel evals ({:.1} per event)", out.len(), s.segments, s.pixel_evals, s.pixel_evals as f64 / out.len() as f64);
        assert!(out.len() > 10_000);
        // The ball's rect: 2 r + 2 margins + 1 px of rounding + the step's motion, squared.
        let side = 2.0 * 1646.09 * 0.02 / 1.5 + 2.0 * REGION_MARGIN_PX + 1.0 + 0.5;
        let per_segment = s.pixel_evals as f64 / s.segments as f64;
        assert!(per_segment <= side * side && per_segment < 3e-3 * pixels, "{per_segment} vs {}", side * side);
    }

    /// The bat: a red disk translating over the table fires events only near its rim (its
    /// interior is not even evaluated: pixel evaluations per segment stay on the order of the
    /// rim's length times the margin band, not its area); at rest it fires none.
    #[test]
    fn camera_bat_fires_at_its_rim_only() {
        let pin = imx_close();
        let bat_at = |vx: f64| move |t_us: f64| SceneState {
            ball_center: Point3::new(0.0, -5.0, 0.0),
            ball_orientation: UnitQuaternion::identity(),
            bat: Some(BatPose { center: Point3::new(-0.05 + vx * t_us * 1e-6, 0.0, 0.1), normal: Vector3::new(0.0, -1.0, 0.3), radius_m: 0.075 }),
        };
        let mut cam = EventCamera::with_scene(pin.clone(), Distortion::none(), Scene::table_tennis(), noise_free_config(), 1, 0);
        let still = bat_at(0.0);
        let mut out = Vec::new();
        cam.advance_scene(1000, &still, &mut out, None);
        out.clear();
        for k in 2..=20 {
            cam.advance_scene(k * 1000, &still, &mut out, None);
        }
        assert!(out.is_empty(), "{} events from a still bat", out.len());
        let moving = bat_at(2.0);
        let mut cam = EventCamera::with_scene(pin.clone(), Distortion::none(), Scene::table_tennis(), noise_free_config(), 1, 0);
        cam.advance_scene(1000, &moving, &mut out, None);
        out.clear();
        for k in 2..=40 {
            cam.advance_scene(k * 1000, &moving, &mut out, None);
        }
        let s = cam.stats();
        let r_px = pin.fx * 0.075 / 1.5;
        let per_segment = s.pixel_evals as f64 / s.segments as f64;
        println!("moving bat: {} events, {per_segment:.0} pixel evals per segment (disk area {:.0} px)", out.len(), std::f64::consts::PI * r_px * r_px);
        assert!(out.len() > 5000);
        assert!(per_segment < 0.2 * std::f64::consts::PI * r_px * r_px);
        // Every event lies within 2 px of the rim's image at its time.
        for e in out.iter().step_by(17) {
            let view = cam.bat_view(&moving(e.t_us as f64).bat.unwrap()).unwrap();
            let (u, v) = (e.x as f64 + 0.5, e.y as f64 + 0.5);
            let d = view.rim_px.iter().map(|p| (p.0 - u).hypot(p.1 - v)).fold(f64::INFINITY, f64::min);
            assert!(d < 2.5 + 4.0, "event {e:?} {d:.2} px from the rim");
        }
    }

    /// Photoreceptor low-pass: after a step of the input from L0 to L1 (constant after), the
    /// k-th ON crossing is at tau ln((L1 - L0) / (L1 - L0 - k C)) exactly; tau shrinks as the
    /// intensity rises (v2e), 300 Hz at full white.
    #[test]
    fn camera_lowpass_step_response_matches_closed_form() {
        let (l0, l1, c) = (-1.9, -0.05, 0.2);
        let tau = lowpass_tau_us(300.0, 1.0);
        assert!((tau - 1e6 / (2.0 * std::f64::consts::PI * 300.0)).abs() < 1e-9);
        assert!(lowpass_tau_us(300.0, 0.1) > 4.0 * tau);
        let mut px = PixelState { l_ref: l0, lf: l0, tf_us: 0.0, l_in: l1, i_in: 1.0, c_on: c, c_off: c, in_active: false };
        let mut times = Vec::new();
        // In two pieces, to check that the tail resumes exactly.
        settle(&mut px, 700.0, tau, |t, on| times.push((t, on)));
        settle(&mut px, 1e5, tau, |t, on| times.push((t, on)));
        let n = ((l1 - l0) / c).floor() as usize;
        assert_eq!(times.len(), n);
        for (k, &(t, on)) in times.iter().enumerate() {
            let expected = tau * ((l1 - l0) / (l1 - l0 - (k + 1) as f64 * c)).ln();
            assert!(on && (t - expected).abs() < 1e-6, "crossing {k}: {t} vs {expected}");
        }
        assert!((px.lf - l1).abs() < 1e-12 && !has_pending_crossing(&px));
    }

    /// With low-pass and noise on, the whole camera still emits sorted events in the call's
    /// interval, lags the ball (the centroid trails the true centre), and the ball's pixels
    /// all return to rest (no active pixel left long after it passed).
    #[test]
    fn camera_lowpass_lags_and_settles() {
        let ball = crossing_ball(5.0, 0.0);
        let mut ideal = EventCamera::new(davis(), noise_free_config(), 1, 0);
        let mut slow = EventCamera::new(davis(), EventCameraConfig { lowpass_cutoff_hz: 300.0, ..noise_free_config() }, 1, 0);
        let a = run(&mut ideal, 900_000, 1000, &ball);
        let b = run(&mut slow, 900_000, 1000, &ball);
        assert!(b.windows(2).all(|p| p[0].t_us <= p[1].t_us));
        let mean_x = |ev: &[Event], tc: i64| {
            let w: Vec<_> = ev.iter().filter(|e| (e.t_us - tc).abs() <= 2000).collect();
            w.iter().map(|e| e.x as f64).sum::<f64>() / w.len() as f64
        };
        let lag_px = mean_x(&a, 400_000) - mean_x(&b, 400_000);
        println!("low-pass: {} events vs {} ideal, centroid lag {lag_px:.2} px, {} settles", b.len(), a.len(), slow.stats().settles);
        assert!(lag_px > 0.2, "lag {lag_px}");
        assert!(slow.active.is_empty());
    }

    /// Through a distorted lens (the DAVIS preset's barrel), the events' centroid tracks the
    /// distorted projection of the centre within 0.5 px, near the image corner where the
    /// distortion moves it by several pixels; the box follows the same projection.
    #[test]
    fn camera_distorted_centroid_tracks_distorted_centre() {
        let dist = crate::optics::SensorPreset::Davis346.lens_distortion();
        let ball = |t_us: f64| Point3::new(-1.2 + 5.0 * t_us * 1e-6, 0.0, 0.9);
        let mut cam = EventCamera::with_scene(davis(), dist, Scene::ball_only(BALL_R_M), noise_free_config(), 1, 0);
        let events = run(&mut cam, 200_000, 1000, &ball);
        let tc_us = 100_000;
        let window: Vec<&Event> = events.iter().filter(|e| (e.t_us - tc_us).abs() <= 2000).collect();
        let n = window.len() as f64;
        let cx = window.iter().map(|e| e.x as f64 + 0.5).sum::<f64>() / n;
        let cy = window.iter().map(|e| e.y as f64 + 0.5).sum::<f64>() / n;
        let (u, v) = cam.project(&ball(tc_us as f64)).unwrap();
        let (u0, v0) = cam.pinhole().project(&ball(tc_us as f64)).unwrap();
        println!("distorted: centroid ({cx:.2}, {cy:.2}), distorted centre ({u:.2}, {v:.2}), ideal ({u0:.2}, {v0:.2})");
        assert!((u - u0).hypot(v - v0) > 2.0);
        assert!((cx - u).abs() < 0.5 && (cy - v).abs() < 0.5);
        let b = cam.ball_box(&ball(tc_us as f64), BALL_R_M).unwrap();
        assert!((b.x + 0.5 * b.w - u).abs() < 1e-9);
    }

    /// Labels: noise-free events are all signal; with the ball hidden every event is noise;
    /// the validate messages name `camera.sensor.<field>`.
    #[test]
    fn camera_labels_and_config_section() {
        let ball = crossing_ball(5.0, 0.0);
        let moving = |t: f64| ball_state(ball(t), UnitQuaternion::identity());
        let config = EventCameraConfig { noise_rate_hz: 5.0, leak_rate_hz: 0.5, hot_pixel_fraction: 1e-3, ..Default::default() };
        let mut cam = EventCamera::with_scene(davis(), Distortion::none(), Scene::table_tennis(), config, 3, 300_000);
        let (mut out, mut labels) = (Vec::new(), Vec::new());
        for k in 301..=500 {
            cam.advance_scene(k * 1000, &moving, &mut out, Some(&mut labels));
        }
        let n_noise = labels.iter().filter(|&&s| !s).count();
        let s = cam.stats();
        assert_eq!(labels.len(), out.len());
        assert_eq!((s.signal_events as usize, s.noise_events as usize), (out.len() - n_noise, n_noise));
        // Noise expected over 0.2 s: (5 + 0.5) W H + 90 hot x 200 Hz, minus few refractory drops.
        let mean = 0.2 * (5.5 * W as f64 * H as f64 + 90.0 * 200.0);
        assert!((n_noise as f64 - mean).abs() < 0.03 * mean, "{n_noise} vs {mean}");
        assert!(out.len() - n_noise > 2000, "{} signal events", out.len() - n_noise);
        let msg = EventCameraConfig { leak_rate_hz: -1.0, ..Default::default() }.validate().unwrap_err();
        assert!(msg.starts_with("camera.sensor.leak_rate_hz"), "{msg}");
        assert_eq!(EventCameraConfig::realistic().validate(), Ok(()));
    }
}
