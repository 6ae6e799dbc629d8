//! Tests of the whole camera: events against the scene and the pixel model's predictions, the
//! footprint logic against the full-frame reference, tiles, splitting and noise statistics.

use super::config::RefractoryModel;
use super::*;
use nalgebra::UnitQuaternion;
use nalgebra::Vector3;
use std::collections::HashMap;

use super::geometry::pixel_coverage;
use super::pixel::log_intensity;
use super::render::{DISK_MARGIN_PX, Steps, grid_step_us, ladder_step_us};

const W: u16 = 346;
const H: u16 = 260;
const F_PX: f64 = 216.0;
const DEPTH_M: f64 = 2.3;
const BALL_R_M: f64 = 0.02;

/// A DAVIS346-like camera 2.3 m in front of the x-z plane (y = 0), looking along +y, z up.
fn davis() -> Pinhole {
    Pinhole::look_at(
        W,
        H,
        F_PX,
        Point3::new(0.0, -DEPTH_M, 0.0),
        Point3::origin(),
        Vector3::z(),
    )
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
fn run(cam: &mut EventCamera, t_end_us: i64, chunk_us: i64, ball: &(dyn Fn(f64) -> Point3<f64> + Sync)) -> Vec<Event> {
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

/// [`noise_free_config`] under ESIM's refractory rule: each threshold level a pixel's input
/// passes fires (or is dropped by the period) and moves the reference by one threshold, so
/// event counts follow from the levels alone, and a pixel the ball has left returns to its
/// reference. The closed forms of the rendering tests count levels.
fn esim_config() -> EventCameraConfig {
    EventCameraConfig {
        refractory_model: RefractoryModel::Esim,
        ..noise_free_config()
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
        assert!(
            (cx - u).abs() < 0.5 && (cy - v).abs() < 0.5,
            "t = {tc_us}: centroid ({cx:.2}, {cy:.2}) vs ({u:.2}, {v:.2})"
        );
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
    let base = EventCameraConfig {
        threshold_on: 0.05,
        threshold_off: 0.05,
        refractory_us: 300,
        noise_rate_hz: 50.0,
        ..Default::default()
    };
    let ball = crossing_ball(20.0, 0.0);
    let mut cam = EventCamera::new(pinhole.clone(), base.clone(), 3, 360_000);
    let events = run(&mut cam, 440_000, 1000, &ball);
    for (pixel, evs) in per_pixel(&events) {
        for pair in evs.windows(2) {
            assert!(pair[1].t_us - pair[0].t_us >= 300, "pixel {pixel:?}: {:?}", pair);
        }
    }
    let mut free = EventCamera::new(
        pinhole,
        EventCameraConfig {
            refractory_us: 0,
            ..base
        },
        3,
        360_000,
    );
    let unlimited = run(&mut free, 440_000, 1000, &ball);
    assert!(
        unlimited.len() as f64 > 1.5 * events.len() as f64,
        "{} vs {}",
        unlimited.len(),
        events.len()
    );
}

/// With no refractory drops, every pixel the ball has fully passed ends at its reference
/// level: ON count == OFF count per pixel (the references return to the background).
#[test]
fn each_pixel_fires_as_many_off_as_on_events_after_the_ball_passed() {
    let config = EventCameraConfig {
        refractory_us: 0,
        ..noise_free_config()
    };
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
    let config = EventCameraConfig {
        noise_rate_hz: 0.05,
        ..Default::default()
    };
    let hidden = |_: f64| Point3::new(0.0, -5.0, 0.0);
    for seed in 0..3 {
        let mut cam = EventCamera::new(davis(), config.clone(), seed, 0);
        let events = run(&mut cam, 1_000_000, 1000, &hidden);
        let mean = 0.05 * W as f64 * H as f64;
        let n = events.len() as f64;
        assert!((n - mean).abs() < 4.0 * mean.sqrt(), "seed {seed}: {n} vs {mean}");
        let n_on = events.iter().filter(|e| e.on).count() as f64;
        assert!(
            (n_on - n / 2.0).abs() < 4.0 * (n / 4.0).sqrt(),
            "seed {seed}: {n_on} ON of {n}"
        );
    }
}

/// Each call's events are sorted by (t, y, x, on) and lie in (t_last, t1]; the same seed
/// reproduces them exactly; a no-op call adds nothing.
#[test]
fn events_sorted_in_interval_and_deterministic() {
    let config = EventCameraConfig {
        noise_rate_hz: 20.0,
        ..Default::default()
    };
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
            assert!(
                new.windows(2)
                    .all(|p| (p[0].t_us, p[0].y, p[0].x, p[0].on) <= (p[1].t_us, p[1].y, p[1].x, p[1].on))
            );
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
    for ball in [&beside as &(dyn Fn(f64) -> Point3<f64> + Sync), &behind] {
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

/// A call starts from the last call's end (its probe and views) only where the scene
/// agrees there: a ball with its bat and arm whose scene jumps at every third call boundary
/// (a relaunched ball, say) gives the same events as a camera that computes every call's
/// start afresh, and so does the continuous scene.
#[test]
fn a_call_reuses_the_last_calls_end_only_where_the_scene_agrees() {
    let spin = nalgebra::Unit::new_normalize(Vector3::new(0.3, 1.0, 1.0));
    let scene = |t_us: f64, jump: f64| {
        let bat = BatPose {
            center: Point3::new(0.0, 0.0, -0.17 + 1.5 * t_us * 1e-6),
            normal: Vector3::new(0.0, -1.0, 0.3),
            radius_m: 0.075,
        };
        let wrist = bat.center + Vector3::new(0.0, 0.02, -0.06);
        SceneState {
            ball_center: Point3::new(-0.3 + 3.0 * t_us * 1e-6 + jump, -0.2, 0.02),
            ball_orientation: UnitQuaternion::from_axis_angle(&spin, 2.0 * std::f64::consts::PI * 30.0 * t_us * 1e-6),
            bat: Some(bat),
            arm: ArmPose::new([Capsule {
                a: Point3::new(0.2, 0.3, -0.3),
                b: wrist,
                radius_m: 0.025,
            }]),
        }
    };
    let config = EventCameraConfig {
        threshold_sigma: 0.03,
        lowpass_cutoff_hz: 300.0,
        ..Default::default()
    };
    let make = || {
        EventCamera::with_scene(
            davis_near(),
            crate::optics::SensorPreset::Davis346.lens_distortion(),
            Scene::table_tennis(),
            config.clone(),
            5,
            80_000,
        )
    };
    for jumps in [false, true] {
        let mut runs = Vec::new();
        for afresh in [false, true] {
            let mut cam = make();
            let mut out = Vec::new();
            for k in 0..40 {
                let jump = if jumps { 0.004 * (k / 3) as f64 } else { 0.0 };
                if afresh {
                    cam.boundary = None;
                }
                cam.advance_scene(cam.t_last_us() + 1000, &|t| scene(t, jump), &mut out, None);
            }
            runs.push(out);
        }
        println!("jumps {jumps}: {} events", runs[0].len());
        assert!(runs[0].len() > 2000, "{}", runs[0].len());
        assert_eq!(runs[0], runs[1], "jumps {jumps}");
    }
}

/// Splitting time: 1 ms calls put every split on the render grid (the step, 1000 us at
/// 0.47 px/ms, divides 1 ms), so they reproduce one long call exactly; arbitrary splits
/// add render instants and may move events across threshold-sampling details, so only the
/// count is compared (within 2%).
#[test]
fn splitting_an_interval_preserves_events() {
    let ball = crossing_ball(5.0, 0.0);
    let one_call = run(
        &mut EventCamera::new(davis(), noise_free_config(), 1, 0),
        600_000,
        600_000,
        &ball,
    );
    let per_ms = run(
        &mut EventCamera::new(davis(), noise_free_config(), 1, 0),
        600_000,
        1000,
        &ball,
    );
    assert!(one_call.len() > 10_000);
    assert_eq!(one_call, per_ms);
    // Odd splits add render instants: under ESIM's rule the counts follow from the levels
    // passed and stay (measured: equal); the circuit's hold resets the reference to the
    // input's level read off a segment's chord, and the count moves with the instants
    // (measured 2.4 %; see the_circuit_s_hold_fires_fewer_events_and_needs_a_finer_step)
    for (config, tolerance) in [(noise_free_config(), 0.03), (esim_config(), 1e-9)] {
        let whole = run(
            &mut EventCamera::new(davis(), config.clone(), 1, 0),
            600_000,
            1000,
            &ball,
        );
        let mut cam = EventCamera::new(davis(), config.clone(), 1, 0);
        let mut odd = Vec::new();
        for chunk in [137, 2711, 53, 999, 4321].iter().cycle() {
            if cam.t_last_us() >= 600_000 {
                break;
            }
            cam.advance((cam.t_last_us() + chunk).min(600_000), BALL_R_M, &ball, &mut odd);
        }
        let (a, b) = (whole.len() as f64, odd.len() as f64);
        assert!(
            (a - b).abs() <= tolerance * a,
            "{:?}: {a} vs {b}",
            config.refractory_model
        );
    }
}

/// The render step keeps the projected motion under `max_step_px` and sits on the ladder.
#[test]
fn render_step_bounds_motion_per_step() {
    assert_eq!(ladder_step_us(1064.0), 1000);
    assert_eq!(ladder_step_us(999.0), 500);
    assert_eq!(ladder_step_us(0.3), 1);
    assert_eq!(ladder_step_us(2.6e6), 2_000_000);
    assert_eq!(grid_step_us(999.0), 500.0);
    assert_eq!(grid_step_us(90.0), 1000.0 / 12.0);
    assert_eq!(grid_step_us(0.3), 1.0);
    assert_eq!(grid_step_us(2.6e6), 2e6);
    // 1 ms / 12 on the global grid: split at 1.5 ms, the instants are the unsplit ones
    let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
    render_instants_us(1000, 3000, 1000.0 / 12.0, &mut a);
    render_instants_us(1000, 2000, 1000.0 / 12.0, &mut b);
    render_instants_us(2000, 3000, 1000.0 / 12.0, &mut c);
    assert_eq!(a.len(), 25);
    assert_eq!(a[..13], b[..]);
    assert_eq!(a[12..], c[..]);
    assert!(a.windows(2).all(|w| (w[1] - w[0] - 1000.0 / 12.0).abs() < 1e-9));
    let cam = EventCamera::new(davis(), noise_free_config(), 1, 0);
    for &speed in &[1.0, 5.0, 30.0] {
        let ball = crossing_ball(speed, 0.0);
        let step = cam.render_step_us(395_000, 405_000, BALL_R_M, &ball);
        let px_per_us = speed * F_PX / DEPTH_M * 1e-6;
        assert!(step * px_per_us <= 0.5 + 1e-9, "speed {speed}: step {step}");
        assert!(step * px_per_us > 0.2, "speed {speed}: step {step} needlessly small");
    }
}

/// The brief's benchmark scene: the ball crosses the whole 346 px width at 5 m/s, 2.3 m
/// away, f = 216 px, default config (noise on). The ON count is checked against the sum,
/// over the pixels of its path, of the threshold levels below each pixel's peak
/// log-intensity rise (peak coverage: disk centred on the pixel's column); refractory
/// drops are rare at ~230 us between a pixel's events, and the render grid can only miss
/// a level within 0.5 px of the peak, so 3% bounds both (ESIM's refractory rule: the
/// circuit's hold leaves a period's change uncounted, see
/// `the_circuit_s_hold_fires_fewer_events_and_needs_a_finer_step`). Prints the throughput.
#[test]
fn crossing_ball_event_rate_and_throughput() {
    let ball = crossing_ball(5.0, 0.0);
    let config = EventCameraConfig {
        refractory_model: RefractoryModel::Esim,
        ..EventCameraConfig::default()
    };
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
        let peak = pixel_coverage(
            &Disk {
                u: 100.5,
                v: 130.0,
                r_px,
            },
            100,
            y,
        );
        let rise = log_intensity(config.background + peak * (config.ball_intensity - config.background)) - l_bg;
        expected_on += (rise / config.threshold_on + 1e-9).floor() * W as f64;
    }
    let noise = config.noise_rate_hz * W as f64 * H as f64 * sim_s;
    let signal_on = n_on - noise / 2.0;
    assert!(
        (signal_on - expected_on).abs() < 0.03 * expected_on,
        "ON {signal_on} vs {expected_on}"
    );
    println!(
        "crossing ball: {} events in {sim_s} s simulated ({:.0} ev/s simulated), {:.3} s wall: {:.2} Mev/s synthesised, {:.1}x real time",
        events.len(),
        events.len() as f64 / sim_s,
        wall_s,
        events.len() as f64 / wall_s * 1e-6,
        sim_s / wall_s
    );
}

mod fidelity;
mod footprint;
mod scene_noise;

use footprint::*;
use scene_noise::*;

/// The pixel circuit's hold against ESIM's rule on the crossing ball (noise off, 0.2
/// thresholds, 100 us): ESIM's count follows from the levels each pixel passes and does not
/// move with the render step; the hold leaves each period's change uncounted, so fewer events
/// fire (the ball's edge takes ~2 ms over a pixel, ~9 levels: ~220 us apart, a 100 us hold
/// takes a third to a half of the levels), and the count converges only at finer steps, the
/// reset level being read off a segment's chord. Measured: ESIM 18,148 at every step;
/// circuit 14,112 / 13,008 / 12,810 / 12,810 at 0.5 / 0.25 / 0.1 / 0.05 px.
#[test]
fn the_circuit_s_hold_fires_fewer_events_and_needs_a_finer_step() {
    let ball = crossing_ball(5.0, 0.0);
    let count = |model: RefractoryModel, step: f64| {
        let config = EventCameraConfig {
            max_step_px: step,
            interior_step_px: step,
            refractory_model: model,
            ..noise_free_config()
        };
        run(&mut EventCamera::new(davis(), config, 1, 0), 600_000, 1000, &ball).len() as f64
    };
    let esim = count(RefractoryModel::Esim, 0.5);
    assert_eq!(esim, count(RefractoryModel::Esim, 0.1));
    let (coarse, half, fine, finer) = (
        count(RefractoryModel::Circuit, 0.5),
        count(RefractoryModel::Circuit, 0.25),
        count(RefractoryModel::Circuit, 0.1),
        count(RefractoryModel::Circuit, 0.05),
    );
    assert!(fine < 0.75 * esim, "circuit {fine} vs ESIM {esim}");
    // converged at 0.1 px; the default 0.5 px step fires 10.2 % more, 0.25 px 1.5 % more
    assert!((fine - finer).abs() <= 1e-3 * finer);
    assert!(coarse > fine && coarse < 1.12 * fine, "{coarse} vs {fine}");
    assert!(half > fine && half < 1.02 * fine, "{half} vs {fine}");
}
