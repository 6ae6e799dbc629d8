//! The footprint logic against the full-frame reference.

use super::*;

// ---- The footprint logic against the full-frame reference. ----

/// The DAVIS346 geometry 0.8 m in front of the x-z plane (a 40 mm ball is ~11 px wide).
pub(super) const LOG_EPS_TEST: f64 = pixel::LOG_EPS;

pub(super) fn davis_near() -> Pinhole {
    Pinhole::look_at(W, H, F_PX, Point3::new(0.0, -0.8, 0.0), Point3::origin(), Vector3::z())
}

/// Runs the same camera (same seed) with the footprint logic and as the full-frame
/// reference over `(t0, t1]` in 1 ms calls; returns both event streams and label lists.
#[allow(clippy::type_complexity)]
pub(super) fn fast_and_reference(
    make: &dyn Fn() -> EventCamera,
    scene: &(dyn Fn(f64) -> SceneState + Sync),
    t1_us: i64,
) -> ((Vec<Event>, Vec<bool>), (Vec<Event>, Vec<bool>), CameraStats) {
    let mut runs = Vec::new();
    let mut fast_stats = CameraStats::default();
    for reference in [false, true] {
        let mut cam = if reference {
            make().full_frame_reference()
        } else {
            make()
        };
        let (mut out, mut labels) = (Vec::new(), Vec::new());
        while cam.t_last_us() < t1_us {
            let t = cam.t_last_us() + 1000;
            cam.advance_scene(t, scene, &mut out, Some(&mut labels));
        }
        if !reference {
            fast_stats = cam.stats();
        }
        runs.push((out, labels));
    }
    let reference = runs.pop().unwrap();
    (runs.pop().unwrap(), reference, fast_stats)
}

/// The footprint logic (disk rows, the flat ball's skipped interior, the bat's rim band,
/// the links' outline bands, the closed-form tails) reproduces the full-frame evaluation
/// exactly, event for event and label for label: a flat ball with noise and mismatch
/// through `advance`; a spinning textured ball through a distorted lens; the bat alone;
/// the ball passing in front of the bat (their footprints overlap, so they share one step);
/// the same with the arm's links, one of them still. Both objects are in view at the
/// camera's start, so the first segment's drawing is covered too.
#[test]
fn camera_footprint_reproduces_full_frame_reference() {
    let spin_axis = nalgebra::Unit::new_normalize(Vector3::new(0.3, 1.0, 1.0));
    let ball_at = |y: f64| move |t_us: f64| Point3::new(-0.3 + 3.0 * t_us * 1e-6, y, 0.02);
    let spinning = move |y: f64| {
        move |t_us: f64| SceneState {
            ball_center: ball_at(y)(t_us),
            ball_orientation: UnitQuaternion::from_axis_angle(
                &spin_axis,
                2.0 * std::f64::consts::PI * 30.0 * t_us * 1e-6,
            ),
            arm: ArmPose::default(),
            bat: None,
        }
    };
    let bat = |x: f64| {
        move |t_us: f64| BatPose {
            center: Point3::new(x, 0.0, -0.05 + 1.5 * t_us * 1e-6 - 0.12),
            normal: Vector3::new(0.0, -1.0, 0.3),
            radius_m: 0.075,
        }
    };
    // Every pixel at every step (the deferred interior is checked against it below).
    let noisy = EventCameraConfig {
        noise_rate_hz: 2.0,
        threshold_sigma: 0.03,
        hot_pixel_fraction: 1e-3,
        leak_rate_hz: 0.5,
        interior_step_px: 0.5,
        ..Default::default()
    };
    let t0 = 80_000;

    // The flat ball through the ball-only API.
    let flat = ball_at(0.0);
    let make_flat = || EventCamera::new(davis_near(), noisy.clone(), 4, t0);
    let (mut fast, mut reference) = (make_flat(), make_flat().full_frame_reference());
    let (a, b) = (
        run(&mut fast, 120_000, 1000, &flat),
        run(&mut reference, 120_000, 1000, &flat),
    );
    let s = fast.stats();
    println!(
        "flat ball: {} events ({} signal), {} pixel evals vs {}",
        a.len(),
        s.signal_events,
        s.pixel_evals,
        reference.stats().pixel_evals
    );
    assert!(s.signal_events > 3000);
    assert_eq!(a, b);

    let table = Scene::table_tennis();
    let lens = crate::optics::SensorPreset::Davis346.lens_distortion();
    // An arm reaching the bat: a still base column, a swinging upper arm and forearm.
    let arm = move |t_us: f64| {
        let b = bat(0.0)(t_us).center;
        let elbow = Point3::new(0.12, 0.15, -0.1 + 0.8 * t_us * 1e-6);
        let base = [Point3::new(0.2, 0.3, -0.3), Point3::new(0.2, 0.3, -0.15)];
        ArmPose::new([
            Capsule {
                a: base[0],
                b: base[1],
                radius_m: 0.03,
            },
            Capsule {
                a: base[1],
                b: elbow,
                radius_m: 0.025,
            },
            Capsule {
                a: elbow,
                b: b + Vector3::new(0.0, 0.02, -0.06),
                radius_m: 0.02,
            },
        ])
    };
    type SceneAt = Box<dyn Fn(f64) -> SceneState + Sync>;
    let cases: [(&str, SceneAt, Distortion); 4] = [
        ("spinning textured ball", Box::new(spinning(0.0)), lens),
        (
            "bat",
            Box::new(move |t| SceneState {
                ball_center: Point3::new(0.0, -5.0, 0.0),
                ball_orientation: UnitQuaternion::identity(),
                bat: Some(bat(0.0)(t)),
                arm: ArmPose::default(),
            }),
            Distortion::none(),
        ),
        (
            "ball in front of the bat",
            Box::new(move |t| SceneState {
                bat: Some(bat(0.0)(t)),
                ..spinning(-0.2)(t)
            }),
            lens,
        ),
        (
            "ball passing the arm and its bat",
            Box::new(move |t| SceneState {
                bat: Some(bat(0.0)(t)),
                arm: arm(t),
                ..spinning(-0.2)(t)
            }),
            lens,
        ),
    ];
    for (name, scene, dist) in cases {
        let make = || EventCamera::with_scene(davis_near(), dist, table.clone(), noisy.clone(), 5, t0);
        let ((a, la), (b, lb), stats) = fast_and_reference(&make, &scene, 120_000);
        let n_signal = la.iter().filter(|&&s| s).count();
        println!(
            "{name}: {} events ({n_signal} signal), {} pixel evals",
            a.len(),
            stats.pixel_evals
        );
        assert!(n_signal > 1000, "{name}: {n_signal} signal events");
        assert_eq!(a, b, "{name}");
        assert_eq!(la, lb, "{name}");
    }
}

/// Where the footprint logic may differ from the reference, it is statistically the same:
/// (1) the ball and the bat far apart on the image each get their own step (the bat's is
/// coarser): the ball's half of the image is identical, the bat's event count is within
/// 3%; (2) with the photoreceptor low-pass, a pixel outside the footprint settles in
/// closed form where the reference samples its tail at render instants: same count
/// within 1%, per-pixel counts differ on few pixels.
#[test]
fn camera_footprint_statistically_matches_reference() {
    let t0 = 80_000;
    let table = Scene::table_tennis();
    let apart = |t_us: f64| SceneState {
        ball_center: Point3::new(-0.3 + 3.0 * t_us * 1e-6, 0.0, 0.02),
        arm: ArmPose::default(),
        ball_orientation: UnitQuaternion::from_axis_angle(
            &Vector3::x_axis(),
            2.0 * std::f64::consts::PI * 30.0 * t_us * 1e-6,
        ),
        bat: Some(BatPose {
            center: Point3::new(-0.3, 0.0, -0.17 + 1.5 * t_us * 1e-6),
            normal: Vector3::new(0.0, -1.0, 0.3),
            radius_m: 0.075,
        }),
    };
    let fine = EventCameraConfig {
        interior_step_px: 0.5,
        ..noise_free_config()
    };
    let make = || EventCamera::with_scene(davis_near(), Distortion::none(), table.clone(), fine.clone(), 5, t0);
    let ((a, _), (b, _), _) = fast_and_reference(&make, &apart, 120_000);
    let split = |ev: &[Event]| -> (Vec<Event>, usize) {
        (
            ev.iter().filter(|e| e.x >= 135).copied().collect(),
            ev.iter().filter(|e| e.x < 135).count(),
        )
    };
    let ((ball_a, bat_a), (ball_b, bat_b)) = (split(&a), split(&b));
    println!(
        "apart: ball {} vs {} events, bat {bat_a} vs {bat_b}",
        ball_a.len(),
        ball_b.len()
    );
    assert!(ball_a.len() > 1000 && bat_a > 1000);
    assert_eq!(ball_a, ball_b);
    assert_ne!(a, b, "the bat should have had its own, coarser step");
    assert!((bat_a as f64 - bat_b as f64).abs() < 0.03 * bat_b as f64);

    let spin = |t_us: f64| {
        ball_state(
            Point3::new(-0.3 + 3.0 * t_us * 1e-6, 0.0, 0.02),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 2.0 * std::f64::consts::PI * 30.0 * t_us * 1e-6),
        )
    };
    let lowpass = EventCameraConfig {
        lowpass_cutoff_hz: 300.0,
        threshold_sigma: 0.03,
        ..noise_free_config()
    };
    let make = || EventCamera::with_scene(davis_near(), Distortion::none(), table.clone(), lowpass.clone(), 5, t0);
    let ((a, _), (b, _), _) = fast_and_reference(&make, &spin, 120_000);
    let (pa, pb) = (per_pixel(&a), per_pixel(&b));
    let differing = pa
        .keys()
        .chain(pb.keys())
        .collect::<std::collections::HashSet<_>>()
        .into_iter()
        .filter(|k| pa.get(k).map_or(0, Vec::len) != pb.get(k).map_or(0, Vec::len))
        .count();
    println!(
        "low-pass: {} vs {} events, {differing} of {} pixels with a different count",
        a.len(),
        b.len(),
        pb.len()
    );
    assert!(a.len() > 1000);
    assert!((a.len() as f64 - b.len() as f64).abs() < 0.01 * b.len() as f64);
    assert!((differing as f64) < 0.05 * pb.len() as f64);
}

/// An IMX636 camera 1.2 m from the ball's path over the table with `interior_step_px`
/// (the rest of `config` as given), advanced in 1 ms calls to `t1_us`: its events and the
/// camera. No pixel may stay deferred past a call.
pub(super) fn run_interior(
    interior_step_px: f64,
    config: &EventCameraConfig,
    lens: Distortion,
    scene: &(dyn Fn(f64) -> SceneState + Sync),
    t1_us: i64,
) -> (Vec<Event>, EventCamera) {
    let pin = crate::optics::SensorPreset::Imx636.pinhole_at(
        Point3::new(0.0, -1.2, 0.3),
        Point3::new(0.0, 0.0, 0.1),
        Vector3::z(),
    );
    let config = EventCameraConfig {
        interior_step_px,
        ..config.clone()
    };
    let mut cam = EventCamera::with_scene(pin, lens, Scene::table_tennis(), config, 3, 0);
    let mut out = Vec::new();
    while cam.t_last_us() < t1_us {
        cam.advance_scene(cam.t_last_us() + 1000, scene, &mut out, None);
        assert!(cam.tiles.iter().all(|t| t.n_deferred == 0), "at {} us", cam.t_last_us());
    }
    (out, cam)
}

/// Row tiles change nothing: a realistic IMX636 (mismatch, low-pass, noise, hot pixels)
/// watching a spinning ball cross in front of the table (its interior deferred), stand
/// still for 12 ms and go on, while the bat swings on its arm: 1, 2, 3 and 7 tiles (run on
/// the test's rayon pool), and 1 tile dealt out to 4 mid-run with low-pass tails pending,
/// give the same events, labels, pixel evaluations, settled tails and segments.
#[test]
fn camera_row_tiles_give_the_same_events() {
    let ball = |t_us: f64| {
        // moving until 30 ms, still (and not spinning) until 42 ms, then on
        let t = (t_us.min(30_000.0) + (t_us - 42_000.0).max(0.0)) * 1e-6;
        let spin = UnitQuaternion::from_axis_angle(
            &nalgebra::Unit::new_normalize(Vector3::new(0.3, 1.0, 0.2)),
            2.0 * std::f64::consts::PI * 50.0 * t,
        );
        (Point3::new(-0.25 + 4.0 * t, 0.0, 0.12 + 0.3 * t), spin)
    };
    let scene = move |t_us: f64| {
        let (c, q) = ball(t_us);
        let t = t_us * 1e-6;
        let bat = BatPose {
            center: Point3::new(0.22, 0.1, 0.05 + 2.0 * t),
            normal: Vector3::new(-0.2, -1.0, 0.3),
            radius_m: 0.075,
        };
        let elbow = Point3::new(0.35, 0.2, 0.0 + t);
        let arm = ArmPose::new([
            Capsule {
                a: Point3::new(0.4, 0.3, -0.2),
                b: elbow,
                radius_m: 0.03,
            },
            Capsule {
                a: elbow,
                b: bat.center + Vector3::new(0.05, 0.02, -0.08),
                radius_m: 0.02,
            },
        ]);
        SceneState {
            ball_center: c,
            ball_orientation: q,
            bat: Some(bat),
            arm,
        }
    };
    let pin = crate::optics::SensorPreset::Imx636.pinhole_at(
        Point3::new(0.0, -1.2, 0.3),
        Point3::new(0.0, 0.0, 0.1),
        Vector3::z(),
    );
    let config = EventCameraConfig {
        hot_pixel_fraction: 1e-3,
        ..EventCameraConfig::realistic()
    };
    let make = || {
        EventCamera::with_scene(
            pin.clone(),
            crate::optics::SensorPreset::Imx636.lens_distortion(),
            Scene::table_tennis(),
            config.clone(),
            11,
            0,
        )
    };
    let run = |tiles: usize, retile_at_us: Option<(i64, usize)>| {
        let mut cam = make().with_tiles(tiles);
        let (mut out, mut labels) = (Vec::new(), Vec::new());
        while cam.t_last_us() < 70_000 {
            if retile_at_us.is_some_and(|(t, _)| t == cam.t_last_us()) {
                assert!(
                    cam.tiles.iter().any(|t| !t.active.is_empty()),
                    "no tail pending at the retile"
                );
                cam = cam.with_tiles(retile_at_us.unwrap().1);
            }
            cam.advance_scene(cam.t_last_us() + 1000, &scene, &mut out, Some(&mut labels));
        }
        let s = cam.stats();
        (out, labels, (s.pixel_evals, s.settles, s.segments))
    };
    let one = run(1, None);
    let n_signal = one.1.iter().filter(|&&l| l).count();
    println!(
        "tiles: {} events ({n_signal} signal), evals/settles/segments {:?}",
        one.0.len(),
        one.2
    );
    assert!(
        n_signal > 20_000 && one.2.1 > 1000,
        "{n_signal} signal events, {} settles",
        one.2.1
    );
    for (tiles, retile) in [(2, None), (3, None), (7, None), (1, Some((35_000, 4)))] {
        let other = run(tiles, retile);
        assert!(
            other.0 == one.0,
            "{tiles} tiles (retiled {retile:?}): events differ ({} vs {})",
            other.0.len(),
            one.0.len()
        );
        assert_eq!(
            (&other.1, other.2),
            (&one.1, one.2),
            "{tiles} tiles (retiled {retile:?})"
        );
    }
}

/// The tiles' refractory rule at render (the call's noise pixels left to the rule over the
/// sorted events) gives the events of that rule alone: a spinning ball, the bat and arm
/// before a DAVIS346, the realistic sensor (low-pass tails) with a 1 ms refractory period,
/// 50 Hz of shot noise per pixel and hot pixels, so that noise and signal meet at a pixel
/// within a period; again without the low-pass (crossings at one microsecond), and with a
/// zero period; in 1 tile, and in 3 dealt out again into 2 halfway. With the noise pixels'
/// crossings dropped at render, or those at one microsecond all kept, the events differ.
#[test]
fn camera_refractory_at_render_gives_the_rule_over_sorted_events() {
    let scene = |t_us: f64| {
        let t = t_us * 1e-6;
        let spin = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 2.0 * std::f64::consts::PI * 40.0 * t);
        let bat = BatPose {
            center: Point3::new(0.12 - 1.5 * t, 0.1, 0.02),
            normal: Vector3::new(-0.2, -1.0, 0.3),
            radius_m: 0.075,
        };
        let arm = ArmPose::new([Capsule {
            a: Point3::new(0.3, 0.3, -0.2),
            b: bat.center + Vector3::new(0.05, 0.02, -0.08),
            radius_m: 0.02,
        }]);
        SceneState {
            ball_center: Point3::new(-0.15 + 5.0 * t, 0.0, 0.05),
            ball_orientation: spin,
            bat: Some(bat),
            arm,
        }
    };
    let noisy = EventCameraConfig {
        refractory_us: 1000,
        noise_rate_hz: 50.0,
        hot_pixel_fraction: 1e-3,
        hot_pixel_rate_hz: 3000.0,
        ..EventCameraConfig::realistic()
    };
    // (without the low-pass, the objects drawn at the first instant fire several crossings
    // per pixel in its microsecond)
    let sharp = EventCameraConfig {
        lowpass_cutoff_hz: 0.0,
        ..noisy.clone()
    };
    for config in [
        noisy,
        sharp.clone(),
        EventCameraConfig {
            refractory_us: 0,
            ..sharp
        },
    ] {
        let make = || {
            EventCamera::with_scene(
                davis_near(),
                Distortion::default(),
                Scene::table_tennis(),
                config.clone(),
                5,
                0,
            )
        };
        let run = |mut cam: EventCamera, retile: Option<usize>| {
            let (mut out, mut labels) = (Vec::new(), Vec::new());
            while cam.t_last_us() < 50_000 {
                if let Some(n) = retile.filter(|_| cam.t_last_us() == 25_000) {
                    cam = cam.with_tiles(n);
                }
                cam.advance_scene(cam.t_last_us() + 1000, &scene, &mut out, Some(&mut labels));
            }
            (out, labels)
        };
        let sorted = run(make().with_refractory_in_render(false), None);
        // The meetings: noise events at a pixel that fires signal events within 2 periods.
        let mut signal_at: HashMap<(u16, u16), Vec<i64>> = HashMap::new();
        for (e, _) in sorted.0.iter().zip(&sorted.1).filter(|(_, l)| **l) {
            signal_at.entry((e.x, e.y)).or_default().push(e.t_us);
        }
        let meetings = sorted
            .0
            .iter()
            .zip(&sorted.1)
            .filter(|(e, l)| {
                !**l && signal_at
                    .get(&(e.x, e.y))
                    .is_some_and(|ts| ts.iter().any(|t| (t - e.t_us).abs() < 2000))
            })
            .count();
        let n_signal = sorted.1.iter().filter(|&&l| l).count();
        println!(
            "refractory at render: {} events, {n_signal} signal, {meetings} noise events near signal ones",
            sorted.0.len()
        );
        assert!(
            n_signal > 5_000 && meetings > 100,
            "{n_signal} signal events, {meetings} meetings"
        );
        for (tiles, retile) in [(1, None), (3, Some(2))] {
            let at_render = run(make().with_refractory_in_render(true).with_tiles(tiles), retile);
            assert!(
                at_render.0 == sorted.0,
                "{tiles} tiles: events differ ({} vs {})",
                at_render.0.len(),
                sorted.0.len()
            );
            assert_eq!(at_render.1, sorted.1, "{tiles} tiles: labels differ");
        }
    }
}

/// The ball's smooth interior rendered over stretches of `interior_step_px` (default 2 px)
/// fires the events of rendering it at every 0.5 px step: a 40 mm ball 1.2 m from an
/// IMX636, spinning at 50 rev/s with its logo, crossing at 4 m/s in front of the table, lens
/// distorted, with and without the photoreceptor low-pass (whose bending output is solved
/// at step-long pieces of a stretch). Measured (ESIM's refractory rule): counts within 0.02 %,
/// 20 and 62 of ~37,000 pixels with another count, a pixel's k-th events 4 us apart at the
/// 95th percentile, 4.6x fewer pixel evaluations. The pixel circuit's hold (the default)
/// resets the reference to the input's level at the hold's end, read off the stretch's
/// chord: 6 and 5 us at the 95th percentile, 19 and 18 pixels with another count. Asserted: counts within
/// 0.2 %, >= 99.5 % of the pixels with the same count, p95 <= 8 us, at most a third of the
/// evaluations.
#[test]
fn camera_deferred_interior_matches_every_step() {
    let scene = |t_us: f64| {
        let t = t_us * 1e-6;
        ball_state(
            Point3::new(-0.25 + 4.0 * t, 0.0, 0.12 + 0.3 * t),
            UnitQuaternion::from_axis_angle(
                &nalgebra::Unit::new_normalize(Vector3::new(0.3, 1.0, 0.2)),
                2.0 * std::f64::consts::PI * 50.0 * t,
            ),
        )
    };
    for cutoff in [0.0, 300.0] {
        let config = EventCameraConfig {
            lowpass_cutoff_hz: cutoff,
            ..noise_free_config()
        };
        let lens = crate::optics::SensorPreset::Imx636.lens_distortion();
        let ((a, cam_a), (b, cam_b)) = (
            run_interior(2.0, &config, lens, &scene, 120_000),
            run_interior(0.5, &config, lens, &scene, 120_000),
        );
        let (sa, sb) = (cam_a.stats(), cam_b.stats());
        let (pa, pb) = (per_pixel(&a), per_pixel(&b));
        let pixels: std::collections::HashSet<_> = pa.keys().chain(pb.keys()).copied().collect();
        let differing = pixels
            .iter()
            .filter(|k| pa.get(k).map_or(0, Vec::len) != pb.get(k).map_or(0, Vec::len))
            .count();
        let mut dt: Vec<i64> = pixels
            .iter()
            .filter_map(|k| Some(pa.get(k)?.iter().zip(pb.get(k)?).map(|(x, y)| (x.t_us - y.t_us).abs())))
            .flatten()
            .collect();
        dt.sort_unstable();
        let p95 = dt[dt.len() * 95 / 100];
        println!(
            "cutoff {cutoff}: deferred {} events, {} evals; every step {} events, {} evals; {differing} of {} pixels differ; |dt| median {} us, p95 {p95} us",
            a.len(),
            sa.pixel_evals,
            b.len(),
            sb.pixel_evals,
            pixels.len(),
            dt[dt.len() / 2]
        );
        assert!(b.len() > 20_000);
        assert!((a.len() as f64 - b.len() as f64).abs() < 0.002 * b.len() as f64);
        assert!((differing as f64) < 0.005 * pixels.len() as f64);
        assert!(p95 <= 8, "p95 {p95} us");
        assert!(3 * sa.pixel_evals <= sb.pixel_evals);
    }
}

/// A shaded ball that vanishes mid-call (it jumps behind the camera at 50.5 ms) leaves no
/// pixel deferred: the stretches it had started are rendered up to the segment where it
/// went, and its pixels fire the OFF events of every step's render (counts within 0.2 %),
/// so that their references return to the static scene's `L`.
#[test]
fn camera_deferred_interior_ends_when_the_ball_leaves() {
    let scene = |t_us: f64| {
        let t = t_us * 1e-6;
        let c = if t_us < 50_500.0 {
            Point3::new(-0.1 + 2.0 * t, 0.0, 0.12)
        } else {
            Point3::new(0.0, -3.0, 0.3)
        };
        ball_state(
            c,
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 2.0 * std::f64::consts::PI * 40.0 * t),
        )
    };
    let run_with = |interior_step_px: f64| {
        let (out, cam) = run_interior(interior_step_px, &esim_config(), Distortion::none(), &scene, 60_000);
        let settled = cam
            .pixel_states()
            .zip(&cam.image.l_static)
            .filter(|&(p, &l)| (p.l_ref - l).abs() < p.c_off.max(p.c_on))
            .count();
        (out, settled, cam.image.l_static.len(), cam.stats().pixel_evals)
    };
    let ((a, settled_a, n, evals_a), (b, settled_b, _, evals_b)) = (run_with(2.0), run_with(0.5));
    let off_after = |ev: &[Event]| ev.iter().filter(|e| e.t_us > 50_000 && !e.on).count();
    println!(
        "vanishing ball: {} vs {} events, OFF after 50 ms {} vs {}, evals {evals_a} vs {evals_b}",
        a.len(),
        b.len(),
        off_after(&a),
        off_after(&b)
    );
    assert!(evals_a < evals_b && b.len() > 10_000);
    assert!((a.len() as f64 - b.len() as f64).abs() < 0.002 * b.len() as f64);
    assert!((off_after(&a) as f64 - off_after(&b) as f64).abs() < 0.002 * off_after(&b) as f64);
    assert_eq!((settled_a, settled_b), (n, n));
}

/// The spin bounds the render step through the logo's edge only: a logo 0.2 rad off the
/// spin axis moves about half as fast as one 90 degrees off it, and gets a coarser step
/// (noise-free shading alone gets no spin term at all); the coarser step loses nothing:
/// the event count matches a 5x finer render within 2% (no refractory period, so counts
/// measure the crossings themselves).
#[test]
fn camera_logo_edge_bounds_the_spin_step() {
    let center = Point3::new(0.0, 0.0, 0.1);
    let omega = 2.0 * std::f64::consts::PI * 50.0;
    let spinning = |axis: Vector3<f64>| {
        let k = nalgebra::Unit::new_normalize(axis);
        move |t_us: f64| ball_state(center, UnitQuaternion::from_axis_angle(&k, omega * t_us * 1e-6))
    };
    let (near_axis, oblique) = (
        spinning(Vector3::new(0.2f64.cos(), 0.2f64.sin(), 0.0)),
        spinning(Vector3::new(0.0, 1.0, 1.0)),
    );
    let config = EventCameraConfig {
        refractory_us: 0,
        ..noise_free_config()
    };
    let cam = EventCamera::with_scene(
        imx_close(),
        Distortion::none(),
        Scene::table_tennis(),
        config.clone(),
        1,
        0,
    );
    let (h_near, h_oblique) = (
        cam.render_steps_us(0, 1000, BALL_R_M, &near_axis).ball_us,
        cam.render_steps_us(0, 1000, BALL_R_M, &oblique).ball_us,
    );
    println!("spin step: {h_near} us near the logo's axis, {h_oblique} us oblique");
    assert!(h_near >= 1.5 * h_oblique);
    let shaded = Scene {
        logo: None,
        ..Scene::table_tennis()
    };
    let plain = EventCamera::with_scene(imx_close(), Distortion::none(), shaded, config.clone(), 1, 0);
    assert_eq!(plain.render_steps_us(0, 1000, BALL_R_M, &oblique).ball_us, 1000.0);
    let count = |max_step_px: f64| {
        let mut cam = EventCamera::with_scene(
            imx_close(),
            Distortion::none(),
            Scene::table_tennis(),
            EventCameraConfig {
                max_step_px,
                ..config.clone()
            },
            1,
            0,
        );
        events_after_first_ms(&mut cam, &near_axis, 61).len()
    };
    let (coarse, fine) = (count(0.5), count(0.1));
    println!("logo near the spin axis: {coarse} events at 0.5 px per step, {fine} at 0.1 px");
    assert!(coarse > 500);
    assert!(
        (coarse as f64 - fine as f64).abs() < 0.02 * fine as f64,
        "{coarse} vs {fine}"
    );
}

impl EventCamera {
    /// The render step (us) of the ball alone.
    pub(super) fn render_step_us(
        &self,
        t0_us: i64,
        t1_us: i64,
        ball_radius: f64,
        ball_at: &(dyn Fn(f64) -> Point3<f64> + Sync),
    ) -> f64 {
        let state = |t: f64| SceneState {
            ball_center: ball_at(t),
            ball_orientation: UnitQuaternion::identity(),
            bat: None,
            arm: ArmPose::default(),
        };
        self.render_steps_us(t0_us, t1_us, ball_radius, &state).ball_us
    }

    /// [`StaticImage::render_steps_from`] a fresh probe at `t0`.
    fn render_steps_us(
        &self,
        t0_us: i64,
        t1_us: i64,
        ball_radius: f64,
        scene: &(dyn Fn(f64) -> SceneState + Sync),
    ) -> Steps {
        self.image
            .render_steps_from(
                &self.config,
                t0_us,
                t1_us,
                ball_radius,
                scene,
                self.image.probe(scene(t0_us as f64), t0_us as f64, ball_radius),
            )
            .0
    }
}
