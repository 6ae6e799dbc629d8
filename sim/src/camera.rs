//! The virtual event camera: turns the scene's motion into DVS events (ESIM / v2e / IEBCS
//! family pixel model, docs/reference.md §3).
//!
//! Optics: the vocabulary crate's ideal [`Pinhole`] followed by the lens's radial-tangential
//! [`Distortion`] (sim/src/optics.rs). Every pixel's ray (its centre's ideal normalised
//! coordinates) is undistorted once at construction; moving objects are projected through the
//! distortion.
//!
//! Scene radiance (arbitrary linear units, all scaled by the global `light_level`): a static
//! part rendered once at construction, 3 x 3 supersampled per pixel (the uniform background,
//! the table top with its white lines, the net band), and the moving objects rendered at
//! every render instant over the pixels they can affect: the ball (its projected disk, with
//! the exact pixel-area coverage; Lambertian shading and a dark logo patch read from its
//! orientation through each pixel's ray), the bat (a flat disk: its image is the conic
//! `Q = H^-T diag(1, 1, -R^2) H^-1`, coverage a 1 px ramp across the conic's signed distance)
//! and the arm's links (capsules: the image is the hull of the end spheres' disks,
//! sim/src/camera/capsule.rs, coverage a 1 px ramp across its signed distance). Nearer
//! objects (by centre depth) are drawn over farther ones.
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
//! Cost scales with the moving objects' footprints, not with the sensor: each render segment visits
//! only the pixels whose input can change over it (sim/src/camera/footprint.rs), row by row: those
//! the ball's disk covers at either end (a flat ball's interior, covered at both, is skipped) and
//! those near the bat's rim and the links' outlines at either end; one whose input comes out
//! unchanged is not rendered. A pixel the objects left keeps a constant input, so its low-pass tail
//! is solved in closed form and left alone until its next crossing (no per-step work). The render
//! step is adaptive and per object (the projected ball, its logo's surface, and the arm's bat rim
//! and link ends each move at most `max_step_px` per step; objects whose footprints may overlap
//! share the finer step) and lies on a global grid (1 ms / n below 1 ms). Within the shaded ball,
//! only the rim and a band around the logo's edge need that step: the pixels it covers fully away
//! from the logo's edge see a smooth shading that moves with the ball's translation alone, so they
//! are rendered over stretches of `interior_step_px` of it (ESIM's idea of a step bounded by how
//! the input bends, applied per region). Noise is drawn as sensor-wide Poisson processes, not per
//! pixel. Events are packed into `u64` keys in output order and radix-sorted. The pixels live in
//! row tiles (sim/src/camera/render/tile.rs) that render a call's segments independently, so
//! [`EventCamera::with_tiles`] spreads one camera over the cores with the same events.
//! [`EventCamera::full_frame_reference`] evaluates every pixel at every render instant instead: the
//! tests check that both give the same events (with the interior at every step) and that the
//! stretches fire the same events within microseconds.

use nalgebra::{Point3, UnitQuaternion};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use vocabulary::{BBox, Event, Pinhole};

use crate::optics::Distortion;

mod config;
mod geometry;
mod noise;
mod output;
mod pixel;
mod render;
mod round;
mod scene;
#[cfg(test)]
mod tests;

pub use config::{EventCameraConfig, PixelModel, RefractoryModel};
pub use render::StaticImage;
pub use scene::{ArmPose, BatPose, Capsule, Logo, NetLook, Scene, SceneState, TableLook};

use geometry::Disk;
use noise::{add_noise, fixed_pattern, mark_noisy};
use output::{EventKeys, NO_EVENT_US, apply_refractory, decode_into, sort_keys};
use pixel::{NO_HOLD, PixelState, Tail};
use render::{Call, LOGO_MARGIN_PX, Objects, Pass, Probe, Tile, View, render_instants_us, stretch_ends};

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

/// A virtual event camera watching a static scene, the ball and the bat.
///
/// Refractory period (`refractory_model`, docs/reference.md §3). The pixel circuit's rule, the
/// default: after an event the pixel is held for `refractory_us` (its reset switch closed,
/// the reference following the photoreceptor) and the period ends with the reference at the
/// photoreceptor's level then, so the change over the period is not counted. ESIM's rule: an
/// event at a pixel less than `refractory_us` after that pixel's previous *emitted* event is
/// dropped, not delayed, and a dropped signal event still advances the pixel's reference by
/// its threshold (the change is consumed, so the pixel does not fire a catch-up burst when
/// the period ends). Under both, noise events are dropped within a period of the pixel's last
/// event and never move the reference (nor start a hold).
///
/// Timestamps: a crossing at the exact (interpolated) instant `t` gets the timestamp
/// `ceil(t)`, the first tick of the 1 MHz clock at or after it, at least `t_last + 1`. Rounding
/// up (instead of to nearest) keeps every event of a render segment inside the call that
/// renders it, so that splitting an interval on render instants changes nothing.
///
/// Render steps: each moving object gets its own adaptive step (the bat's rim rarely moves
/// as fast as the spinning ball's surface), provided their footprints over the call are
/// apart; when they may overlap, both share the finer step, so that a pixel both affect
/// is rendered at one set of instants.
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
    config: EventCameraConfig,
    /// The pixels' rays and the static scene's radiance, shared with cameras that see the same.
    image: Arc<StaticImage>,
    /// The pixels' states, in row tiles (one unless [`EventCamera::with_tiles`]).
    tiles: Vec<Tile>,
    /// Per pixel, whether the current call has a noise event there (false between calls), and
    /// the call's noise events (keys).
    noisy: Vec<bool>,
    noise: Vec<u64>,
    /// Whether the tiles apply the refractory rule as they render, dropping crossings before
    /// they are keyed and sorted: without the low-pass, where most fall within a period of the
    /// last (67 % of a rally's at IMX636, against 7 % with the realistic low-pass, whose output
    /// rises through few thresholds per period: there the check costs more than it saves).
    refractory_in_render: bool,
    /// The hot pixels (indices), fixed at construction.
    hot: Vec<u32>,
    t_last_us: i64,
    rng: ChaCha8Rng,
    stats: CameraStats,
    /// Scratch: this call's events as keys, the radix sort's buffer.
    raw: Vec<u64>,
    sort_buf: Vec<u64>,
    /// Whether a segment has been rendered: the first one draws the objects in full.
    primed: bool,
    /// The ball's disk at the end of the last call, if it was drawn: a call whose first view
    /// matches it continues the same motion (see `render_segment`'s interior skip).
    last_disk: Option<Disk>,
    /// Evaluate every pixel at every render instant of one common step (the reference).
    full_frame: bool,
    /// What the last call computed at its end, the next call's start.
    boundary: Option<Boundary>,
}

/// A call's end: the scene there, its step probe and its passes' views. The next call starts
/// there and takes them as they are if its scene agrees (the same state at the same instant).
#[derive(Clone)]
struct Boundary {
    ball_radius: f64,
    probe: Probe,
    views: Vec<(Objects, View)>,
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
    pub fn with_scene(
        pinhole: Pinhole,
        distortion: Distortion,
        scene: Scene,
        config: EventCameraConfig,
        seed: u64,
        t0_us: i64,
    ) -> Self {
        let image = StaticImage::render(pinhole, distortion, scene, config.background);
        Self::with_image(image, config, seed, t0_us)
    }

    /// A camera over an already rendered static image (see [`StaticImage`]): what a batch's
    /// trials share. The image must have been rendered for `config.background`.
    pub fn with_image(image: Arc<StaticImage>, config: EventCameraConfig, seed: u64, t0_us: i64) -> Self {
        assert!(
            image.background == config.background,
            "the static image was rendered for background {}, the camera's is {}",
            image.background,
            config.background
        );
        let n_pixels = image.rays.len();
        let (l_static, i_static) = (&image.l_static, &image.i_static);
        let (thresholds, hot) = fixed_pattern(&config, seed, n_pixels);
        let (mut px, mut last_event_us) = image.spare_buffers();
        last_event_us.resize(n_pixels, NO_EVENT_US);
        for ((&l, &i_in), &(c_on, c_off)) in l_static.iter().zip(i_static.iter()).zip(&thresholds) {
            px.push(PixelState {
                l_ref: l,
                lf: l,
                tf_us: t0_us as f64,
                l_in: l,
                i_in,
                c_on,
                c_off,
                in_active: false,
                deferred: false,
                hold_end_us: NO_HOLD,
            });
        }
        Self {
            tiles: Tile::split(px, last_event_us, &[], image.pinhole.width, image.pinhole.height, 1),
            image,
            noisy: vec![false; n_pixels],
            noise: Vec::new(),
            refractory_in_render: config.lowpass_cutoff_hz <= 0.0,
            config,
            hot,
            t_last_us: t0_us,
            rng: ChaCha8Rng::seed_from_u64(seed),
            stats: CameraStats::default(),
            raw: Vec::new(),
            sort_buf: Vec::new(),
            primed: false,
            last_disk: None,
            full_frame: false,
            boundary: None,
        }
    }

    /// The same camera applying the refractory rule as its tiles render (`on`), or over each
    /// call's sorted events alone: the straightforward rule, which the tiles' must reproduce.
    #[cfg(test)]
    fn with_refractory_in_render(mut self, on: bool) -> Self {
        self.refractory_in_render = on;
        self
    }

    /// The same camera evaluating every pixel at every render instant, with one step for all
    /// objects: the straightforward, slow evaluation that the footprint logic must reproduce
    /// (for tests and the benchmark's reference).
    pub fn full_frame_reference(mut self) -> Self {
        self.full_frame = true;
        self
    }

    pub fn pinhole(&self) -> &Pinhole {
        &self.image.pinhole
    }

    pub fn distortion(&self) -> &Distortion {
        &self.image.distortion
    }

    pub fn scene(&self) -> &Scene {
        &self.image.scene
    }

    pub fn config(&self) -> &EventCameraConfig {
        &self.config
    }

    pub fn stats(&self) -> CameraStats {
        self.stats
    }

    /// The same camera with its pixels in `n` tiles of interleaved rows (at most one per row),
    /// each call rendering the tiles in parallel on the rayon pool it runs in: the events are
    /// the same for every `n` (the tests check it), the wall time falls with the cores that
    /// are free. Best set at construction; between calls it deals the pixels out afresh.
    pub fn with_tiles(mut self, n: usize) -> Self {
        let (w, h) = (self.image.pinhole.width, self.image.pinhole.height);
        let n = n.clamp(1, (h as usize).max(1));
        let px: Vec<PixelState> = self.pixel_states().copied().collect();
        let last: Vec<i64> = self.rows().flat_map(|(_, last)| last.iter().copied()).collect();
        let active: Vec<Tail> = self
            .tiles
            .iter()
            .flat_map(|t| {
                t.active.iter().map(move |tail| Tail {
                    i: t.image_index(tail.i as usize) as u32,
                    ..*tail
                })
            })
            .collect();
        self.tiles = Tile::split(px, last, &active, w, h, n);
        self
    }

    /// The image's rows of pixel states and refractory clocks, in order.
    fn rows(&self) -> impl Iterator<Item = (&[PixelState], &[i64])> + '_ {
        let n = self.tiles.len() as u32;
        (0..self.image.pinhole.height as u32).map(move |y| self.tiles[(y % n) as usize].row(y))
    }

    /// The pixels' states, row-major.
    fn pixel_states(&self) -> impl Iterator<Item = &PixelState> + '_ {
        self.rows().flat_map(|(px, _)| px.iter())
    }

    /// The per-pixel (ON, OFF) thresholds, row-major.
    pub fn thresholds(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.pixel_states().map(|p| (p.c_on, p.c_off))
    }

    /// The hot pixels as `(x, y)`.
    pub fn hot_pixels(&self) -> Vec<(u16, u16)> {
        let w = self.image.pinhole.width as u32;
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
    pub fn advance(
        &mut self,
        t1_us: i64,
        ball_radius: f64,
        ball_at: &(dyn Fn(f64) -> Point3<f64> + Sync),
        out: &mut Vec<Event>,
    ) {
        let state = |t: f64| SceneState {
            ball_center: ball_at(t),
            ball_orientation: UnitQuaternion::identity(),
            bat: None,
            arm: ArmPose::default(),
        };
        self.advance_inner(t1_us, ball_radius, &state, out, None);
    }

    /// Like [`EventCamera::advance`], for the full scene: `scene(t_us as f64)` gives the ball's
    /// centre and orientation and the bat's pose at any instant; the ball's radius is the
    /// scene's. If `labels` is given, one entry per appended event is pushed to it: `true` for
    /// an event of the scene, `false` for shot noise, leak and hot pixels. With several row
    /// tiles the instants' views are computed in parallel too (hence `Sync`).
    pub fn advance_scene(
        &mut self,
        t1_us: i64,
        scene: &(dyn Fn(f64) -> SceneState + Sync),
        out: &mut Vec<Event>,
        labels: Option<&mut Vec<bool>>,
    ) {
        let r = self.image.scene.ball_radius_m;
        self.advance_inner(t1_us, r, scene, out, labels);
    }

    fn advance_inner(
        &mut self,
        t1_us: i64,
        ball_radius: f64,
        scene: &(dyn Fn(f64) -> SceneState + Sync),
        out: &mut Vec<Event>,
        labels: Option<&mut Vec<bool>>,
    ) {
        let t0_us = self.t_last_us;
        if t1_us <= t0_us {
            return;
        }
        let keys = EventKeys::new(t0_us, t1_us, self.image.pinhole.width, self.image.pinhole.height);
        let mut raw = std::mem::take(&mut self.raw);
        raw.clear();
        // The last call's end is this one's start, if the scene agrees there.
        let start = scene(t0_us as f64);
        let mut boundary = self
            .boundary
            .take()
            .filter(|b| b.probe.t_us == t0_us as f64 && b.ball_radius == ball_radius && b.probe.state == start);
        let (steps, end_probe) = self.image.render_steps_from(
            &self.config,
            t0_us,
            t1_us,
            ball_radius,
            scene,
            boundary.as_ref().map_or_else(
                || self.image.probe(start, t0_us as f64, ball_radius),
                |b| b.probe.clone(),
            ),
        );
        // One pass per object, each at its own step, while their footprints over the call are
        // apart (no pixel sees both); else one pass drawing both at the finer step.
        let mut pass = |objects: Objects, h: f64| {
            let mut instants = Vec::new();
            render_instants_us(t0_us, t1_us, h, &mut instants);
            let first = boundary.as_mut().and_then(|b| {
                b.views
                    .iter()
                    .position(|v| v.0 == objects)
                    .map(|k| b.views.swap_remove(k).1)
            });
            let first = first.unwrap_or_else(|| self.view_at(&start, ball_radius, objects));
            let view = |&t: &f64| self.view_at(&scene(t), ball_radius, objects);
            let rest = &instants[1..];
            let views: Vec<View> = if self.tiles.len() > 1 {
                use rayon::prelude::*;
                std::iter::once(first)
                    .chain(rest.par_iter().map(view).collect::<Vec<_>>())
                    .collect()
            } else {
                std::iter::once(first).chain(rest.iter().map(view)).collect()
            };
            (objects, h, instants, views)
        };
        let mut passes = Vec::with_capacity(2);
        if !self.full_frame {
            passes.push(pass(Objects::Ball, steps.ball_pass_us));
            passes.push(pass(Objects::Arm, steps.arm_us));
            let (ball, arm) = (View::ball_bounds(&passes[0].3), View::arm_bounds(&passes[1].3));
            if ball.zip(arm).is_some_and(|(a, b)| a.intersects(&b)) {
                passes.clear();
            }
        }
        if passes.is_empty() {
            passes.push(pass(Objects::Both, steps.ball_us.min(steps.arm_us)));
        }
        // (the logo's edge moves up to a step between renders: under the fast model its band
        // is grown by half the step beyond the exact model's)
        let logo_margin_px = LOGO_MARGIN_PX + 0.5 * (steps.ball_pass_px - self.config.max_step_px).max(0.0);
        // The passes' plans, then every tile renders them (in parallel when there are several).
        let plans: Vec<Pass> = passes
            .into_iter()
            .map(|(objects, h, instants, views)| {
                // The flat ball's interior may be skipped from the first segment on only if
                // this call continues the last one's motion; the shaded ball's smooth interior
                // is deferred in its own pass only.
                let continues = views[0].ball.as_ref().map(|b| b.disk) == self.last_disk;
                let defers = objects == Objects::Ball && self.defers_interior();
                let compresses = objects == Objects::Ball && self.config.pixel_model == PixelModel::Fast;
                let mut flushes = Vec::new();
                stretch_ends(
                    &instants,
                    h,
                    if defers { steps.interior_max_us } else { 0.0 },
                    &mut flushes,
                );
                Pass {
                    objects,
                    instants,
                    views,
                    flushes,
                    defers,
                    compresses,
                    logo_margin_px,
                    lowpass_piece_us: compresses.then_some(steps.ball_us),
                    continues,
                }
            })
            .collect();
        // The noise first: the tiles leave its pixels' refractory rule to the sorted events.
        let mut noise = std::mem::take(&mut self.noise);
        noise.clear();
        add_noise(
            &self.config,
            &self.hot,
            &mut self.rng,
            (self.image.pinhole.width, self.image.pinhole.height),
            &keys,
            &mut noise,
        );
        if self.refractory_in_render {
            mark_noisy(&mut self.noisy, self.image.pinhole.width as usize, &keys, &noise, true);
        }
        let call = Call {
            image: &self.image,
            cutoff: self.config.lowpass_cutoff_hz,
            full_frame: self.full_frame,
            keys,
            first_call: !self.primed,
            passes: &plans,
            t1_us,
            refractory_us: self.refractory_in_render.then_some(self.config.refractory_us),
            noisy: &self.noisy,
            hold_us: self.config.hold_us(),
        };
        if self.tiles.len() > 1 {
            use rayon::prelude::*;
            self.tiles.par_iter_mut().for_each(|tile| tile.render_call(&call));
        } else {
            self.tiles[0].render_call(&call);
        }
        let mut visited = vec![false; self.tiles[0].visited.len()];
        if let [tile] = &mut self.tiles[..] {
            // (one tile: take its keys rather than copy them)
            std::mem::swap(&mut raw, &mut tile.raw);
        }
        for tile in &self.tiles {
            raw.extend_from_slice(&tile.raw);
            visited.iter_mut().zip(&tile.visited).for_each(|(v, &t)| *v |= t);
            self.stats.pixel_evals += tile.evals;
            self.stats.settles += tile.settles;
        }
        self.stats.segments += visited.iter().filter(|&&v| v).count() as u64;
        self.last_disk = plans
            .iter()
            .rev()
            .find_map(|p| p.views.last()?.ball.as_ref().map(|b| b.disk));
        self.primed = true;
        let views = plans
            .into_iter()
            .filter_map(|mut p| Some((p.objects, p.views.pop()?)))
            .collect();
        self.boundary = Some(Boundary {
            ball_radius,
            probe: end_probe,
            views,
        });
        raw.extend_from_slice(&noise);
        sort_keys(&mut raw, &mut self.sort_buf);
        apply_refractory(
            &keys,
            &mut raw,
            self.config.refractory_us,
            self.refractory_in_render,
            &self.noisy,
            self.image.pinhole.width as usize,
            &mut self.tiles[..],
        );
        if self.refractory_in_render {
            mark_noisy(&mut self.noisy, self.image.pinhole.width as usize, &keys, &noise, false);
        }
        self.noise = noise;
        let n_signal = decode_into(&keys, &raw, out, labels);
        self.stats.signal_events += n_signal;
        self.stats.noise_events += raw.len() as u64 - n_signal;
        self.raw = raw;
        self.t_last_us = t1_us;
    }

    /// The ground-truth box of the ball's projection at a world point (its disk through the
    /// lens), clipped to the image; `None` if not visible (behind the camera or entirely
    /// outside the image).
    pub fn ball_box(&self, center: &Point3<f64>, ball_radius: f64) -> Option<BBox> {
        let disk = self.image.disk_at(center, ball_radius)?;
        let (w, h) = (self.image.pinhole.width as f64, self.image.pinhole.height as f64);
        let x0 = (disk.u - disk.r_px).max(0.0);
        let y0 = (disk.v - disk.r_px).max(0.0);
        let x1 = (disk.u + disk.r_px).min(w);
        let y1 = (disk.v + disk.r_px).min(h);
        (x1 > x0 && y1 > y0).then_some(BBox {
            x: x0,
            y: y0,
            w: x1 - x0,
            h: y1 - y0,
        })
    }

    /// Projects a world point through the lens to pixel `(u, v)`; `None` behind the camera.
    pub fn project(&self, p: &Point3<f64>) -> Option<(f64, f64)> {
        self.image.project(p)
    }

    /// The moving objects (those of `objects`) as seen at one instant.
    fn view_at(&self, s: &SceneState, ball_radius: f64, objects: Objects) -> View {
        self.image.view_at(
            s,
            ball_radius,
            objects,
            self.config.ball_intensity,
            self.defers_interior(),
        )
    }

    /// Whether the ball's smooth interior is rendered over stretches of `interior_step_px` (4x it
    /// under the fast pixel model), longer than the ball pass's steps (footprint path, a shaded
    /// or logo-bearing ball: a flat one's interior is skipped outright).
    fn defers_interior(&self) -> bool {
        let sc = &self.image.scene;
        !self.full_frame
            && self.config.interior_stretch_px() > self.config.ball_pass_step_px()
            && !(sc.ball_ambient >= 1.0 && sc.logo.is_none())
    }
}

impl Drop for EventCamera {
    /// An untiled camera's per-pixel buffers go back to its static image for the next camera.
    fn drop(&mut self) {
        if let [tile] = &mut self.tiles[..] {
            self.image
                .give_back((std::mem::take(&mut tile.px), std::mem::take(&mut tile.last_event_us)));
        }
    }
}
