//! The virtual event camera: turns the ball's motion into DVS events (ESIM-family pixel model,
//! REFERENCE.md section 3).
//!
//! Scene (first version): a static uniform background of intensity `background` and the ball,
//! a uniformly bright sphere drawn as its projected disk (centre from [`Pinhole::project`],
//! radius from [`Pinhole::projected_radius`]), anti-aliased by the exact area of each pixel
//! that the disk covers, so that sub-pixel motion changes intensities continuously.
//!
//! Pixel model: log intensity `L = ln(eps + I)`; each pixel keeps a reference `L_ref`; an ON
//! event fires each time `L - L_ref >= C_on` (then `L_ref += C_on`), an OFF event each time
//! `L_ref - L >= C_off` (then `L_ref -= C_off`). `L` is rendered at discrete instants and
//! interpolated linearly in between; crossing times come from that interpolation, never from
//! the render instants themselves.
//!
//! Cost scales with the ball's path, not with the sensor: each render segment only visits the
//! pixels within 2 px of the two disks at its ends, and the render step is adaptive (the
//! projected centre moves at most `max_step_px` per step).

use nalgebra::Point3;
use perception::{BBox, Event, Pinhole};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Poisson};

use crate::check_range;

/// `eps` of `L = ln(eps + I)`: keeps the log finite for a black pixel.
const LOG_EPS: f64 = 1e-3;
/// Pixels within this many px of the ball's disk are evaluated (the anti-aliasing reaches at
/// most 1 px beyond the disk; the rest is headroom for the disk's perspective approximation).
const REGION_MARGIN_PX: f64 = 2.0;
/// A threshold counts as reached within this many log units. A pixel the ball leaves returns
/// exactly to the background's `L`, which its last OFF level equals up to float rounding: the
/// tolerance makes that last OFF event fire deterministically, so every pass of the ball
/// leaves its pixels' references at the background (ON count == OFF count per pixel).
const LEVEL_TOL: f64 = 1e-9;
/// The render step is chosen from probes of the ball's projection this far apart (at most).
const PROBE_SPACING_US: i64 = 1000;
const MIN_PROBES: i64 = 8;
const MAX_PROBES: i64 = 4096;
/// Render steps are divisors of 1 ms (times powers of 1000): a caller that advances in whole
/// milliseconds (or any multiple of the step) splits the interval exactly on render instants.
const STEP_DIVISORS_OF_MS: [i64; 16] = [1, 2, 4, 5, 8, 10, 20, 25, 40, 50, 100, 125, 200, 250, 500, 1000];
/// Marks a pixel that has not emitted an event yet (no refractory period pending).
const NO_EVENT_US: i64 = i64::MIN;

/// Parameters of [`EventCamera`]. Defaults: a DAVIS346-like sensor in simulation practice
/// (REFERENCE.md section 3).
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct EventCameraConfig {
    /// ON contrast threshold `C_on` (log-intensity units).
    pub threshold_on: f64,
    /// OFF contrast threshold `C_off` (log-intensity units).
    pub threshold_off: f64,
    /// Refractory period (us): see [`EventCamera`] for the convention.
    pub refractory_us: i64,
    /// Intensity of the static background (same arbitrary units as `ball_intensity`).
    pub background: f64,
    /// Intensity of the ball.
    pub ball_intensity: f64,
    /// Shot-noise events per pixel per second, over the whole sensor (0 = noise-free).
    pub noise_rate_hz: f64,
    /// Largest motion (px) of the projected ball centre (plus its radius change) per render step.
    pub max_step_px: f64,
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
        }
    }
}

impl EventCameraConfig {
    /// The same configuration without shot noise: every event is a signal event.
    pub fn noise_free(self) -> Self {
        Self { noise_rate_hz: 0.0, ..self }
    }

    /// `Ok` if every field is in its allowed range, else a message naming the field and the
    /// range. Thresholds below 0.01 would make a ball pass cost thousands of events per pixel;
    /// steps below 0.01 px would render pointlessly finely.
    pub fn validate(&self) -> Result<(), String> {
        check_range("camera.threshold_on", self.threshold_on, 0.01, 10.0)?;
        check_range("camera.threshold_off", self.threshold_off, 0.01, 10.0)?;
        check_range("camera.refractory_us", self.refractory_us as f64, 0.0, 1e6)?;
        check_range("camera.background", self.background, 0.0, 1e6)?;
        check_range("camera.ball_intensity", self.ball_intensity, 0.0, 1e6)?;
        check_range("camera.noise_rate_hz", self.noise_rate_hz, 0.0, 1e4)?;
        check_range("camera.max_step_px", self.max_step_px, 0.01, 5.0)
    }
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

/// A virtual event camera watching a uniform background and the ball.
///
/// Refractory convention (ESIM): an event at a pixel less than `refractory_us` after that
/// pixel's previous *emitted* event is dropped, not delayed; a dropped signal event still
/// advances the pixel's reference (the change is consumed, so the pixel does not fire a
/// catch-up burst when the period ends). Shot-noise events obey the same rule but never move
/// the reference.
///
/// Timestamps: a crossing at the exact (interpolated) instant `t` gets the timestamp
/// `ceil(t)`, the first tick of the 1 MHz clock at or after it, at least `t_last + 1`. Rounding
/// up (instead of to nearest) keeps every event of a render segment inside the call that
/// renders it, so that splitting an interval on render instants changes nothing.
///
/// Splitting: the state carries over between calls (references and refractory clocks). Render
/// instants sit on a global grid of the chosen step, so splitting `advance` at a multiple of
/// that step (e.g. whole milliseconds, for a ball moving at least 0.5 px/ms) gives exactly
/// the same signal events as one call, provided both choose the same step (the step comes
/// from probes of the ball's projected speed); other splits add render instants and move
/// events by a fraction of a step. Noise events are drawn per call, so only their statistics
/// are split-invariant.
///
/// The reference starts at the background's `L` for every pixel: if the ball is already in
/// view at `t0_us`, its pixels fire their ON events at `t0_us + 1`.
#[derive(Clone)]
pub struct EventCamera {
    pinhole: Pinhole,
    config: EventCameraConfig,
    /// Reference log intensity per pixel (row-major, `width * height`). f64 rather than f32:
    /// f32 rounding (about 1e-7 per update) would accumulate over passes beyond `LEVEL_TOL`.
    l_ref: Vec<f64>,
    /// Timestamp of each pixel's last emitted event, or `NO_EVENT_US`.
    last_event_us: Vec<i64>,
    t_last_us: i64,
    rng: ChaCha8Rng,
}

impl EventCamera {
    /// A camera whose pixels all rest at the background's log intensity at `t0_us`.
    /// `config` should have passed [`EventCameraConfig::validate`].
    pub fn new(pinhole: Pinhole, config: EventCameraConfig, seed: u64, t0_us: i64) -> Self {
        let n_pixels = pinhole.width as usize * pinhole.height as usize;
        let l_background = log_intensity(config.background);
        Self {
            pinhole,
            config,
            l_ref: vec![l_background; n_pixels],
            last_event_us: vec![NO_EVENT_US; n_pixels],
            t_last_us: t0_us,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    pub fn pinhole(&self) -> &Pinhole {
        &self.pinhole
    }

    pub fn config(&self) -> &EventCameraConfig {
        &self.config
    }

    /// The end of the last synthesised interval (us).
    pub fn t_last_us(&self) -> i64 {
        self.t_last_us
    }

    /// Synthesises the events of `(t_last, t1_us]` and appends them to `out` sorted by
    /// `(t_us, y, x, on)`; `ball_at(t_us as f64)` gives the ball centre (world, m) at any
    /// instant in the interval; `ball_radius` in m. Sets `t_last = t1_us`. `t1_us <= t_last`
    /// is a no-op.
    pub fn advance(&mut self, t1_us: i64, ball_radius: f64, ball_at: &dyn Fn(f64) -> Point3<f64>, out: &mut Vec<Event>) {
        let t0_us = self.t_last_us;
        if t1_us <= t0_us {
            return;
        }
        let start = out.len();
        let step_us = self.render_step_us(t0_us, t1_us, ball_radius, ball_at);
        let instants = render_instants_us(t0_us, t1_us, step_us);
        let disks: Vec<Option<Disk>> = instants.iter().map(|&t| self.disk_at(&ball_at(t), ball_radius)).collect();
        for k in 1..instants.len() {
            self.render_segment(instants[k - 1], instants[k], disks[k - 1], disks[k], (t0_us, t1_us), out);
        }
        self.add_noise(t0_us, t1_us, out);
        out[start..].sort_unstable_by_key(|e| (e.t_us, e.y, e.x, e.on));
        self.apply_refractory(out, start);
        self.t_last_us = t1_us;
    }

    /// The ground-truth box of the ball's projection at a world point, clipped to the image;
    /// `None` if not visible (behind the camera or entirely outside the image).
    pub fn ball_box(&self, center: &Point3<f64>, ball_radius: f64) -> Option<BBox> {
        let disk = self.disk_at(center, ball_radius)?;
        let (w, h) = (self.pinhole.width as f64, self.pinhole.height as f64);
        let x0 = (disk.u - disk.r_px).max(0.0);
        let y0 = (disk.v - disk.r_px).max(0.0);
        let x1 = (disk.u + disk.r_px).min(w);
        let y1 = (disk.v + disk.r_px).min(h);
        (x1 > x0 && y1 > y0).then(|| BBox { x: x0, y: y0, w: x1 - x0, h: y1 - y0 })
    }

    /// The ball's projected disk, `None` behind the camera.
    fn disk_at(&self, center: &Point3<f64>, ball_radius: f64) -> Option<Disk> {
        let (u, v) = self.pinhole.project(center)?;
        let r_px = self.pinhole.projected_radius(center, ball_radius).max(0.0);
        (u.is_finite() && v.is_finite() && r_px.is_finite()).then_some(Disk { u, v, r_px })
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

    /// The render step (us): the largest allowed step over which the projected ball moves at
    /// most `max_step_px`, judged from probes of the interval (motion far outside the image,
    /// e.g. near the camera plane, is ignored: it cannot produce events).
    fn render_step_us(&self, t0_us: i64, t1_us: i64, ball_radius: f64, ball_at: &dyn Fn(f64) -> Point3<f64>) -> i64 {
        let span_us = t1_us - t0_us;
        let n_probes = (span_us / PROBE_SPACING_US).clamp(MIN_PROBES, MAX_PROBES);
        let mut max_rate_px_per_us: f64 = 0.0;
        let mut previous: Option<(f64, Disk)> = None;
        for i in 0..=n_probes {
            let t_us = t0_us as f64 + span_us as f64 * i as f64 / n_probes as f64;
            let disk = self.disk_at(&ball_at(t_us), ball_radius);
            if let (Some((tp_us, dp)), Some(d)) = (previous, disk) {
                if self.region(&[dp, d]).is_some() {
                    max_rate_px_per_us = max_rate_px_per_us.max(dp.motion_px(&d) / (t_us - tp_us));
                }
            }
            previous = disk.map(|d| (t_us, d));
        }
        let h_max_us = if max_rate_px_per_us > 0.0 { self.config.max_step_px / max_rate_px_per_us } else { f64::INFINITY };
        ladder_step_us(h_max_us.min(span_us as f64))
    }

    /// The crossings of one render segment `[ta_us, tb_us]`, over the pixels near either end's
    /// disk (all others stay at the background during the segment, hence at their reference).
    fn render_segment(&mut self, ta_us: f64, tb_us: f64, da: Option<Disk>, db: Option<Disk>, call_us: (i64, i64), out: &mut Vec<Event>) {
        let ends: Vec<Disk> = [da, db].into_iter().flatten().collect();
        let Some(rect) = self.region(&ends) else { return };
        let (c_on, c_off) = (self.config.threshold_on, self.config.threshold_off);
        let width = self.pinhole.width as usize;
        for y in rect.y0..=rect.y1 {
            for x in rect.x0..=rect.x1 {
                let seg = Segment { ta_us, la: self.pixel_log_intensity(da, x, y), tb_us, lb: self.pixel_log_intensity(db, x, y) };
                let (xu, yu) = (x as u16, y as u16);
                pixel_crossings(&mut self.l_ref[y * width + x], seg, c_on, c_off, |t_us, on| {
                    out.push(Event { t_us: event_timestamp_us(t_us, call_us), x: xu, y: yu, on });
                });
            }
        }
    }

    fn pixel_log_intensity(&self, disk: Option<Disk>, x: usize, y: usize) -> f64 {
        let coverage = disk.map_or(0.0, |d| pixel_coverage(&d, x, y));
        let c = &self.config;
        log_intensity(c.background + coverage * (c.ball_intensity - c.background))
    }

    /// Shot noise: a Poisson number of events at `noise_rate_hz` per pixel over the interval,
    /// each at a uniform pixel, uniform microsecond of `(t0, t1]` and random polarity.
    fn add_noise(&mut self, t0_us: i64, t1_us: i64, out: &mut Vec<Event>) {
        let (w, h) = (self.pinhole.width, self.pinhole.height);
        let expected = self.config.noise_rate_hz * w as f64 * h as f64 * (t1_us - t0_us) as f64 * 1e-6;
        if !(expected > 0.0) || w == 0 || h == 0 {
            return;
        }
        let Ok(poisson) = Poisson::new(expected) else { return };
        let n = poisson.sample(&mut self.rng) as u64;
        for _ in 0..n {
            let x = self.rng.random_range(0..w);
            let y = self.rng.random_range(0..h);
            let t_us = self.rng.random_range(t0_us + 1..=t1_us);
            let on = self.rng.random::<bool>();
            out.push(Event { t_us, x, y, on });
        }
    }

    /// Drops the events of `out[start..]` (sorted) that fall inside their pixel's refractory
    /// period, and records the emitted ones.
    fn apply_refractory(&mut self, out: &mut Vec<Event>, start: usize) {
        let width = self.pinhole.width as usize;
        let mut kept = start;
        for i in start..out.len() {
            let e = out[i];
            let last = &mut self.last_event_us[e.y as usize * width + e.x as usize];
            if *last == NO_EVENT_US || e.t_us - *last >= self.config.refractory_us {
                *last = e.t_us;
                out[kept] = e;
                kept += 1;
            }
        }
        out.truncate(kept);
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
}
