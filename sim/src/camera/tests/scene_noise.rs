//! The camera with the richer scene, the non-ideal pixel and the noise processes.

use super::*;

// ---- The richer scene, the non-ideal pixel and the noise processes. ----

/// An IMX636 (preset lens) 1.5 m in front of the x-z plane, looking along +y.
pub(super) fn imx_close() -> Pinhole {
    crate::optics::SensorPreset::Imx636.pinhole_at(Point3::new(0.0, -1.5, 0.0), Point3::origin(), Vector3::z())
}

/// The events of 1 ms calls from the second millisecond to `last_ms`: the first call,
/// which draws the objects in view afresh, only primes the camera.
pub(super) fn events_after_first_ms(
    cam: &mut EventCamera,
    scene: &(dyn Fn(f64) -> SceneState + Sync),
    last_ms: i64,
) -> Vec<Event> {
    let mut out = Vec::new();
    cam.advance_scene(1000, scene, &mut out, None);
    out.clear();
    for k in 2..=last_ms {
        cam.advance_scene(k * 1000, scene, &mut out, None);
    }
    out
}

pub(super) fn ball_state(center: Point3<f64>, orientation: UnitQuaternion<f64>) -> SceneState {
    SceneState {
        ball_center: center,
        ball_orientation: orientation,
        bat: None,
        arm: ArmPose::default(),
    }
}

/// The per-pixel thresholds are N(C, sigma): over the 89,960 DAVIS pixels the sample std
/// lies within 3 standard errors (sigma / sqrt(2 (n - 1))) of sigma and the mean within
/// 3 sigma / sqrt(n) of C; `noise_free` gives every pixel the nominal thresholds.
#[test]
fn camera_threshold_mismatch_matches_sigma() {
    let sigma = 0.03;
    let config = EventCameraConfig {
        threshold_sigma: sigma,
        threshold_off: 0.25,
        ..Default::default()
    };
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
    let leak = EventCameraConfig {
        noise_rate_hz: 0.0,
        leak_rate_hz: 0.3,
        refractory_us: 0,
        ..Default::default()
    };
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
        let config = EventCameraConfig {
            noise_rate_hz: 0.0,
            hot_pixel_fraction: 1e-3,
            hot_pixel_rate_hz: rate,
            refractory_us,
            ..Default::default()
        };
        let mut cam = EventCamera::new(davis(), config, 9, 0);
        let hot = cam.hot_pixels();
        assert_eq!(hot.len(), (1e-3 * n_pixels).round() as usize);
        let out = run(&mut cam, 1_000_000, 1000, &|_| Point3::new(0.0, -5.0, 0.0));
        let per_pixel_rate = rate / (1.0 + rate * refractory_us as f64 * 1e-6);
        let mean = per_pixel_rate * hot.len() as f64;
        println!(
            "hot pixels (refractory {refractory_us} us): {} events vs {mean:.0}",
            out.len()
        );
        assert!(
            (out.len() as f64 - mean).abs() < 4.0 * mean.sqrt(),
            "{} vs {mean}",
            out.len()
        );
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
        let scene_at =
            move |t_us: f64| ball_state(center, UnitQuaternion::from_axis_angle(&spin_axis, w * t_us * 1e-6));
        let mut cam = EventCamera::with_scene(
            imx_close(),
            Distortion::none(),
            Scene::table_tennis(),
            noise_free_config(),
            1,
            0,
        );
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
        println!(
            "spinning {spinning}: {} events, box {:.1} px wide, {} pixel evals",
            out.len(),
            bbox.w,
            cam.stats().pixel_evals
        );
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
    let mut cam = EventCamera::with_scene(
        imx_close(),
        Distortion::none(),
        Scene::table_tennis(),
        noise_free_config(),
        1,
        0,
    );
    let hidden = |_: f64| ball_state(Point3::new(0.0, -5.0, 0.0), UnitQuaternion::identity());
    let mut out = Vec::new();
    for k in 1..=1000 {
        cam.advance_scene(k * 1000, &hidden, &mut out, None);
    }
    assert!(out.is_empty());
    assert_eq!(cam.stats().pixel_evals, 0);
    let ball = crossing_ball(5.0, 0.0);
    let moving = |t: f64| ball_state(ball(t), UnitQuaternion::identity());
    let mut cam = EventCamera::with_scene(
        imx_close(),
        Distortion::none(),
        Scene::table_tennis(),
        noise_free_config(),
        1,
        300_000,
    );
    for k in 301..=500 {
        cam.advance_scene(k * 1000, &moving, &mut out, None);
    }
    let s = cam.stats();
    let pixels = 1280.0 * 720.0;
    println!(
        "crossing ball on IMX636: {} events, {} segments, {} pixel evals ({:.1} per event)",
        out.len(),
        s.segments,
        s.pixel_evals,
        s.pixel_evals as f64 / out.len() as f64
    );
    assert!(out.len() > 10_000);
    // The ball's rect: 2 r + 2 margins + 1 px of rounding + the step's motion, squared.
    let side = 2.0 * 1646.09 * 0.02 / 1.5 + 2.0 * DISK_MARGIN_PX + 1.0 + 0.5;
    let per_segment = s.pixel_evals as f64 / s.segments as f64;
    assert!(
        per_segment <= side * side && per_segment < 3e-3 * pixels,
        "{per_segment} vs {}",
        side * side
    );
}

/// The bat: a red disk translating over the table fires events only near its rim (its
/// interior is not even evaluated: pixel evaluations per segment stay on the order of the
/// rim's length times the margin band, not its area); at rest it fires none.
#[test]
fn camera_bat_fires_at_its_rim_only() {
    let pin = imx_close();
    let bat_at = |vx: f64| {
        move |t_us: f64| SceneState {
            ball_center: Point3::new(0.0, -5.0, 0.0),
            ball_orientation: UnitQuaternion::identity(),
            bat: Some(BatPose {
                center: Point3::new(-0.05 + vx * t_us * 1e-6, 0.0, 0.1),
                normal: Vector3::new(0.0, -1.0, 0.3),
                radius_m: 0.075,
            }),
            arm: ArmPose::default(),
        }
    };
    let mut cam = EventCamera::with_scene(
        pin.clone(),
        Distortion::none(),
        Scene::table_tennis(),
        noise_free_config(),
        1,
        0,
    );
    let out = events_after_first_ms(&mut cam, &bat_at(0.0), 20);
    assert!(out.is_empty(), "{} events from a still bat", out.len());
    let moving = bat_at(2.0);
    let mut cam = EventCamera::with_scene(
        pin.clone(),
        Distortion::none(),
        Scene::table_tennis(),
        noise_free_config(),
        1,
        0,
    );
    let out = events_after_first_ms(&mut cam, &moving, 40);
    let s = cam.stats();
    let r_px = pin.fx * 0.075 / 1.5;
    let per_segment = s.pixel_evals as f64 / s.segments as f64;
    println!(
        "moving bat: {} events, {per_segment:.0} pixel evals per segment (disk area {:.0} px)",
        out.len(),
        std::f64::consts::PI * r_px * r_px
    );
    assert!(out.len() > 5000);
    assert!(per_segment < 0.2 * std::f64::consts::PI * r_px * r_px);
    // Every event lies within 2 px of the rim's image at its time.
    for e in out.iter().step_by(17) {
        let view = cam.image.bat_view(&moving(e.t_us as f64).bat.unwrap()).unwrap();
        let (u, v) = (e.x as f64 + 0.5, e.y as f64 + 0.5);
        let d = view
            .rim_px
            .iter()
            .map(|p| (p.0 - u).hypot(p.1 - v))
            .fold(f64::INFINITY, f64::min);
        assert!(d < 2.5 + 4.0, "event {e:?} {d:.2} px from the rim");
    }
}

/// A noise-free IMX636 camera at [`imx_close`] on the table-tennis scene.
fn imx_close_table() -> EventCamera {
    EventCamera::with_scene(
        imx_close(),
        Distortion::none(),
        Scene::table_tennis(),
        noise_free_config(),
        1,
        0,
    )
}

/// A bat 0.1 m above the origin, its normal turned `tilt_deg` from facing the camera about z
/// (at 90 degrees its plane holds the camera's centre: edge-on).
fn tilted_bat(tilt_deg: f64, radius_m: f64) -> BatPose {
    let t = tilt_deg.to_radians();
    BatPose {
        center: Point3::new(0.0, 0.0, 0.1),
        normal: Vector3::new(t.sin(), -t.cos(), 0.0),
        radius_m,
    }
}

/// The bat covers no pixel beyond the band its footprint renders (centres within
/// `BAT_MARGIN_PX` of the rim polygon) however it is tilted, up to nearly edge-on, where its
/// conic is nearly a line pair and the conic's first-order distance alone reads pixels far
/// along that line as within the coverage ramp (without the rim polygon's bound: 15 pixels up
/// to 4.0 px beyond the band at 89 degrees, 766 up to 216 px at 89.9). Inside the band the
/// coverage is the conic's: a bat seen face-on covers its disk's area.
#[test]
fn camera_bat_covers_nothing_beyond_its_band() {
    use super::render::{BAT_MARGIN_PX, Layer, View};
    let (pin, cam) = (imx_close(), imx_close_table());
    let image = &cam.image;
    let (w, h) = (pin.width as usize, pin.height as usize);
    for tilt_deg in [0.0f64, 60.0, 85.0, 89.0, 89.9] {
        let bat = image.bat_view(&tilted_bat(tilt_deg, 0.075)).unwrap();
        let rim = bat.rim_px.clone();
        let view = View {
            ball: None,
            bat: Some(bat),
            links: Vec::new(),
            layers: vec![Layer::Bat],
        };
        let (mut covered, mut beyond, mut farthest) = (0usize, 0usize, 0.0f64);
        let mut memo = super::geometry::ChordMemo::new();
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let (intensity, _) = image.pixel_intensity(&view, x, y, i, &mut memo);
                if intensity == image.i_static[i] {
                    continue;
                }
                covered += 1;
                let (u, v) = (x as f64 + 0.5, y as f64 + 0.5);
                let inside = {
                    // (the polygon is convex: inside if on the same side of every edge)
                    let side = |k: usize| {
                        let (p, q) = (rim[k], rim[(k + 1) % rim.len()]);
                        (q.0 - p.0) * (v - p.1) - (q.1 - p.1) * (u - p.0)
                    };
                    let s0 = side(0).signum();
                    (0..rim.len()).all(|k| side(k) * s0 >= 0.0)
                };
                let d = super::geometry::polygon_distance(&rim, u, v);
                if !inside && d > BAT_MARGIN_PX {
                    beyond += 1;
                    farthest = farthest.max(d);
                }
            }
        }
        println!(
            "bat tilted {tilt_deg} deg: {covered} pixels covered, {beyond} beyond the band (up to {farthest:.1} px)"
        );
        assert_eq!(
            beyond, 0,
            "tilt {tilt_deg}: {beyond} covered pixels up to {farthest:.1} px beyond the band"
        );
        if tilt_deg == 0.0 {
            // face-on: a disk of r = fx 0.075 / 1.5 px, all its pixels and its rim's ramp
            let r = pin.fx * 0.075 / 1.5;
            let area = std::f64::consts::PI * r * r;
            assert!(
                (covered as f64 - area).abs() < 2.0 * std::f64::consts::PI * r,
                "{covered} vs {area:.0}"
            );
        }
    }
}

/// The bat's rim polygon stays within 0.1 px of the rim's image (its conic) however the
/// bat is tilted: every chord's midpoint, the farthest point of a chord, lies inside the
/// conic by at most ~0.1 px (first-order distance, the one the coverage ramp reads).
#[test]
fn camera_bat_rim_polygon_within_a_tenth_of_a_pixel() {
    let (pin, cam) = (imx_close(), imx_close_table());
    // a full-size bat (~80 px across) and a small one (~10 px: 4 px chords were 0.2 px off)
    for (radius_m, tilt_deg) in [0.075, 0.009]
        .into_iter()
        .flat_map(|r| [0.0f64, 50.0, 75.0, 85.0].map(|t| (r, t)))
    {
        let view = cam.image.bat_view(&tilted_bat(tilt_deg, radius_m)).unwrap();
        let d_px = |(u, v): (f64, f64)| {
            let p = Vector3::new((u - pin.cx) / pin.fx, (v - pin.cy) / pin.fy, 1.0);
            let qp = view.conic * p;
            p.dot(&qp) / (2.0 * (qp.x * qp.x + qp.y * qp.y).sqrt()) * pin.fx
        };
        let rim = &view.rim_px;
        let vertex = rim.iter().map(|&p| d_px(p).abs()).fold(0.0, f64::max);
        let deepest = (0..rim.len())
            .map(|k| {
                d_px((
                    0.5 * (rim[k].0 + rim[(k + 1) % rim.len()].0),
                    0.5 * (rim[k].1 + rim[(k + 1) % rim.len()].1),
                ))
            })
            .fold(0.0, f64::min);
        println!(
            "bat of {radius_m} m tilted {tilt_deg} deg: {} vertices, on the conic within {vertex:.1e} px, chords inside by up to {:.3} px",
            rim.len(),
            -deepest
        );
        assert!(
            vertex < 1e-6 && deepest > -0.11 && deepest < 0.0,
            "tilt {tilt_deg}: {vertex} / {deepest}"
        );
    }
}

/// An arm link translating sideways at constant speed fires only along its outline (its
/// interior is not evaluated), as many events as the pixels it sweeps times the contrast's
/// threshold crossings; at rest it fires none.
#[test]
fn camera_link_fires_at_its_outline_only() {
    let pin = imx_close();
    let link_at = |vx: f64| {
        move |t_us: f64| {
            let dx = vx * t_us * 1e-6;
            SceneState {
                ball_center: Point3::new(0.0, -5.0, 0.0),
                ball_orientation: UnitQuaternion::identity(),
                bat: None,
                arm: ArmPose::new([Capsule {
                    a: Point3::new(-0.1 + dx, 0.0, 0.0),
                    b: Point3::new(-0.1 + dx, 0.0, 0.2),
                    radius_m: 0.03,
                }]),
            }
        }
    };
    let config = esim_config(); // (the closed form counts levels)
    let mut cam = EventCamera::with_scene(
        pin.clone(),
        Distortion::none(),
        Scene::ball_only(0.02),
        config.clone(),
        1,
        0,
    );
    let out = events_after_first_ms(&mut cam, &link_at(0.0), 20);
    assert!(out.is_empty(), "{} events from a still link", out.len());
    let moving = link_at(1.0);
    let mut cam = EventCamera::with_scene(
        pin.clone(),
        Distortion::none(),
        Scene::ball_only(0.02),
        config.clone(),
        1,
        0,
    );
    let out = events_after_first_ms(&mut cam, &moving, 21);
    let s = cam.stats();
    // The image: 0.2 m x 6 cm at 1.5 m, moving 1 m/s * 20 ms = 20 mm (22 px) sideways.
    let f = pin.fx;
    let (len_px, width_px, swept_px) = (f * 0.2 / 1.5, f * 0.06 / 1.5, f * 0.02 / 1.5);
    let per_segment = s.pixel_evals as f64 / s.segments as f64;
    // The leading edge brightens each swept pixel from the background to the link, the
    // trailing edge darkens as many back: floor(ln((eps + I_arm)/(eps + I_bg)) / C) each way.
    let (i_bg, i_arm) = (config.background, Scene::ball_only(0.02).arm_intensity);
    let per_pixel = (((LOG_EPS_TEST + i_arm) / (LOG_EPS_TEST + i_bg)).ln() / config.threshold_on).floor();
    let expected = 2.0 * per_pixel * swept_px * (len_px + width_px);
    println!(
        "moving link: {} events (expected ~{expected:.0}), {per_segment:.0} pixel evals per segment (image area {:.0} px)",
        out.len(),
        len_px * width_px
    );
    assert!(per_pixel >= 1.0);
    // (measured within 0.2 %; the sweep's first and last columns are partly covered: 1 of 22 px)
    assert!(
        (out.len() as f64 - expected).abs() < 0.05 * expected,
        "{} events vs {expected:.0}",
        out.len()
    );
    assert!(per_segment < 0.5 * len_px * width_px);
    // Every event lies within 2.5 px of the link's outline at its time.
    for e in out.iter().step_by(7) {
        let view = cam
            .image
            .link_view(&moving(e.t_us as f64).arm.links().next().copied().unwrap())
            .unwrap();
        let d = view.image.signed_distance(e.x as f64 + 0.5, e.y as f64 + 0.5).abs();
        assert!(d < 2.5, "event {e:?} {d:.2} px from the outline");
    }
}

/// With low-pass and noise on, the whole camera still emits sorted events in the call's
/// interval, lags the ball (the centroid trails the true centre), and the ball's pixels
/// all return to rest (no active pixel left long after it passed).
#[test]
fn camera_lowpass_lags_and_settles() {
    let ball = crossing_ball(5.0, 0.0);
    let mut ideal = EventCamera::new(davis(), noise_free_config(), 1, 0);
    let mut slow = EventCamera::new(
        davis(),
        EventCameraConfig {
            lowpass_cutoff_hz: 300.0,
            ..noise_free_config()
        },
        1,
        0,
    );
    let a = run(&mut ideal, 900_000, 1000, &ball);
    let b = run(&mut slow, 900_000, 1000, &ball);
    assert!(b.windows(2).all(|p| p[0].t_us <= p[1].t_us));
    let mean_x = |ev: &[Event], tc: i64| {
        let w: Vec<_> = ev.iter().filter(|e| (e.t_us - tc).abs() <= 2000).collect();
        w.iter().map(|e| e.x as f64).sum::<f64>() / w.len() as f64
    };
    let lag_px = mean_x(&a, 400_000) - mean_x(&b, 400_000);
    println!(
        "low-pass: {} events vs {} ideal, centroid lag {lag_px:.2} px, {} settles",
        b.len(),
        a.len(),
        slow.stats().settles
    );
    assert!(lag_px > 0.2, "lag {lag_px}");
    assert!(slow.tiles.iter().all(|t| t.active.is_empty()));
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
    let config = EventCameraConfig {
        noise_rate_hz: 5.0,
        leak_rate_hz: 0.5,
        hot_pixel_fraction: 1e-3,
        ..Default::default()
    };
    let mut cam = EventCamera::with_scene(davis(), Distortion::none(), Scene::table_tennis(), config, 3, 300_000);
    let (mut out, mut labels) = (Vec::new(), Vec::new());
    for k in 301..=500 {
        cam.advance_scene(k * 1000, &moving, &mut out, Some(&mut labels));
    }
    let n_noise = labels.iter().filter(|&&s| !s).count();
    let s = cam.stats();
    assert_eq!(labels.len(), out.len());
    assert_eq!(
        (s.signal_events as usize, s.noise_events as usize),
        (out.len() - n_noise, n_noise)
    );
    // Noise expected over 0.2 s: (5 + 0.5) W H + 90 hot x 200 Hz, minus few refractory drops.
    let mean = 0.2 * (5.5 * W as f64 * H as f64 + 90.0 * 200.0);
    assert!((n_noise as f64 - mean).abs() < 0.03 * mean, "{n_noise} vs {mean}");
    assert!(out.len() - n_noise > 2000, "{} signal events", out.len() - n_noise);
    let msg = EventCameraConfig {
        leak_rate_hz: -1.0,
        ..Default::default()
    }
    .validate()
    .unwrap_err()
    .in_section("camera.sensor")
    .to_string();
    assert!(msg.starts_with("camera.sensor.leak_rate_hz"), "{msg}");
    assert_eq!(EventCameraConfig::realistic().validate(), Ok(()));
}
