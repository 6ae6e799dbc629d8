//! How faithful a render is to a converged one: the measures a faster pixel model (or a
//! coarser step) is judged by, and the default step's own bias on the full scene.

use super::*;

/// One event stream against a reference of the same scene: the event count's ratio, the
/// per-pixel count histograms' L1 distance (sum over pixels and polarities of |n - n_ref|, over
/// the reference's total), and the time error of matched events (the k-th event of a pixel and
/// polarity against the reference's k-th: its median and 90th percentile of |dt|, and its mean
/// signed dt, us).
#[derive(Debug)]
pub(super) struct Fidelity {
    pub count_ratio: f64,
    pub histogram_l1: f64,
    pub dt_median_us: f64,
    pub dt_p90_us: f64,
    pub dt_mean_us: f64,
    /// The mean signed dt of each pixel's first event, and of its last OFF event (us).
    pub first_dt_us: f64,
    pub last_off_dt_us: f64,
}

pub(super) fn fidelity(events: &[Event], reference: &[Event]) -> Fidelity {
    let by_pixel = |evs: &[Event]| {
        let mut m: HashMap<(u16, u16, bool), Vec<i64>> = HashMap::new();
        for e in evs {
            m.entry((e.x, e.y, e.on)).or_default().push(e.t_us);
        }
        m
    };
    let (a, r) = (by_pixel(events), by_pixel(reference));
    let mut l1 = 0usize;
    let mut dts: Vec<f64> = Vec::new();
    for (k, tr) in &r {
        let ta = a.get(k).map_or(&[][..], |v| &v[..]);
        l1 += ta.len().abs_diff(tr.len());
        dts.extend(ta.iter().zip(tr).map(|(x, y)| (x - y) as f64));
    }
    l1 += a
        .iter()
        .filter(|(k, _)| !r.contains_key(k))
        .map(|(_, v)| v.len())
        .sum::<usize>();
    // each pixel's first event and last OFF event, where both streams have one
    let first_at = |m: &HashMap<(u16, u16, bool), Vec<i64>>, x: u16, y: u16| {
        [true, false]
            .iter()
            .filter_map(|&on| m.get(&(x, y, on)).map(|v| v[0]))
            .min()
    };
    let pixels: std::collections::BTreeSet<(u16, u16)> = r.keys().map(|&(x, y, _)| (x, y)).collect();
    let first: Vec<f64> = pixels
        .iter()
        .filter_map(|&(x, y)| Some((first_at(&a, x, y)? - first_at(&r, x, y)?) as f64))
        .collect();
    let last_off: Vec<f64> = pixels
        .iter()
        .filter_map(|&(x, y)| {
            let (ta, tr) = (a.get(&(x, y, false))?, r.get(&(x, y, false))?);
            Some((ta[ta.len() - 1] - tr[tr.len() - 1]) as f64)
        })
        .collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let mut abs: Vec<f64> = dts.iter().map(|d| d.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let q = |p: f64| {
        abs.get(((abs.len() as f64 - 1.0) * p).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    Fidelity {
        count_ratio: events.len() as f64 / reference.len() as f64,
        histogram_l1: l1 as f64 / reference.len() as f64,
        dt_median_us: q(0.5),
        dt_p90_us: q(0.9),
        dt_mean_us: mean(&dts),
        first_dt_us: mean(&first),
        last_off_dt_us: mean(&last_off),
    }
}

/// The full scene as the closed loop's cameras see it (the DAVIS346 preset through its lens):
/// the textured ball crossing at 6 m/s with 40 rev/s of topspin, an arm link and the bat
/// sweeping across at ~1.5 m/s.
fn rally(t_us: f64) -> SceneState {
    let t = t_us * 1e-6;
    let x = -0.6 + 6.0 * t;
    let spin = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 2.0 * std::f64::consts::PI * 40.0 * t);
    let bx = 0.3 - 1.5 * t;
    SceneState {
        ball_center: Point3::new(x, 0.0, 0.1 + 0.5 * t),
        ball_orientation: spin,
        bat: Some(BatPose {
            center: Point3::new(bx, 0.3, -0.2),
            normal: Vector3::new(0.3, -1.0, 0.2),
            radius_m: 0.075,
        }),
        arm: ArmPose::new([Capsule {
            a: Point3::new(bx + 0.05, 0.4, -0.55),
            b: Point3::new(bx, 0.35, -0.3),
            radius_m: 0.04,
        }]),
    }
}

/// `ms` of `scene` (after its first millisecond) as a camera of `preset` 2 m from the origin
/// sees it through the preset's lens, and the camera's pixel evaluations.
fn render_rally(
    preset: crate::optics::SensorPreset,
    config: EventCameraConfig,
    scene: fn(f64) -> SceneState,
    ms: i64,
) -> (Vec<Event>, u64) {
    let pin = preset.pinhole_at(Point3::new(0.0, -2.0, 0.0), Point3::origin(), Vector3::z());
    let mut cam = EventCamera::with_scene(pin, preset.lens_distortion(), Scene::table_tennis(), config, 1, 0);
    let events = events_after_first_ms(&mut cam, &scene, ms);
    (events, cam.stats().pixel_evals)
}

/// `rally`'s ball alone (no arm, no bat): what the fast pixel model renders differently.
fn rally_ball(t_us: f64) -> SceneState {
    SceneState {
        bat: None,
        arm: ArmPose::default(),
        ..rally(t_us)
    }
}

/// A ball spinning at 120 rev/s about an axis across its logo, drifting at 1 m/s 0.5 m in
/// front of the camera: the logo's edge moves several pixels per fast step.
fn spinning_ball(t_us: f64) -> SceneState {
    let t = t_us * 1e-6;
    let spin = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 2.0 * std::f64::consts::PI * 120.0 * t);
    SceneState {
        ball_center: Point3::new(-0.15 + 1.0 * t, -1.5, 0.0),
        ball_orientation: spin,
        bat: None,
        arm: ArmPose::default(),
    }
}

/// The default render step against a converged one (0.05 px, the interior at every step) on
/// the full scene through the DAVIS346 lens, 300 ms of 1 ms calls, noise off. Measured
/// (circuit / ESIM): count ratio 1.003 / 1.003, histogram L1 0.016 / 0.011, |dt| median 17 /
/// 13 us and 90th percentile 236 / 152 us, mean dt +49 / +53 us; each pixel's first event
/// +10 / +25 us, its last OFF event +216 / +295 us. The counts agree (the circuit's step bias
/// on the crossing ball's long ramps, +10 %, is small on the full scene's sharp outlines); the
/// times lag: a pixel's input is interpolated between renders half a pixel of motion apart,
/// so the level it settles at (its last OFF event, on the background again) is reached at the
/// first render after the outline has left it, on average half a step late.
#[test]
fn the_default_step_s_fidelity_against_a_converged_render() {
    let render = |config| render_rally(crate::optics::SensorPreset::Davis346, config, rally, 300).0;
    for model in [RefractoryModel::Circuit, RefractoryModel::Esim] {
        let default = EventCameraConfig {
            refractory_model: model,
            ..noise_free_config()
        };
        let converged = EventCameraConfig {
            max_step_px: 0.05,
            interior_step_px: 0.05,
            ..default.clone()
        };
        let (a, r) = (render(default), render(converged));
        let f = fidelity(&a, &r);
        println!("{model:?}: {} events vs {} converged: {f:?}", a.len(), r.len());
        assert!(r.len() > 15_000, "{} events", r.len());
        assert!(
            (f.count_ratio - 1.0).abs() < 0.01 && f.histogram_l1 < 0.03,
            "{model:?}: {f:?}"
        );
        assert!(
            f.dt_median_us < 30.0 && f.dt_p90_us > 100.0 && f.dt_p90_us < 350.0,
            "{model:?}: {f:?}"
        );
        assert!(
            f.dt_mean_us > 25.0 && f.last_off_dt_us > 150.0 && f.last_off_dt_us < 400.0,
            "{model:?}: {f:?}"
        );
        // (a pixel's first event lags by a tenth of its last OFF's)
        assert!(f.first_dt_us.abs() < 60.0, "{model:?}: {f:?}");
    }
}

/// The fast pixel model against the exact one and against the converged render (0.05 px),
/// through each preset's lens (noise off, the circuit rule): the rally's full scene and its ball
/// alone (300 ms; the arm's events are the same in both models, so the ball alone is what the
/// model changes), the ball alone with the photoreceptor's low-pass (300 Hz), and a ball
/// spinning at 120 rev/s before an IMX636 (20 ms: the logo band's growth with the step; without
/// it the fast model fires 10 % more events there). Measured, fast against exact (count, L1),
/// and the 90th percentile of |dt| against the converged render, fast's (exact's):
///
/// | scene | DAVIS346 | IMX636 |
/// |---|---|---|
/// | full scene | +0.1 %, 1.0 %; 241 (236) us | +0.4 %, 3.2 %; 88 (70) us |
/// | ball alone | +0.2 %, 3.0 %; 209 (189) us | +1.5 %, 10.5 %; 247 (85) us |
/// | ball alone, low-pass | -0.2 %, 0.7 %; 109 (98) us | -0.1 %, 0.5 %; 47 (20) us |
/// | spinning ball | | +0.03 %, 0.2 %; 1 (2) us |
///
/// (The DAVIS346's 2 px ball is stepped at 0.74 px, its waist bound; the IMX636's 16 px one
/// at 2 px.)
/// Bounds: the count within 2 % of the exact model's; the histogram distance under twice the
/// exact model's own from the converged render plus 2 %; the fast model's |dt| against the
/// converged render at most 0.1 ms (median) and 0.2 ms (90th percentile) beyond the exact
/// model's: its ramps are placed from distances linear over a 2 px step, not rendered at
/// half a pixel.
#[test]
fn the_fast_model_s_fidelity() {
    use crate::optics::SensorPreset::{Davis346, Imx636};
    let realistic_lowpass = EventCameraConfig {
        lowpass_cutoff_hz: 300.0,
        ..noise_free_config()
    };
    for (name, preset, scene, ms, exact) in [
        (
            "full scene",
            Davis346,
            rally as fn(f64) -> SceneState,
            300,
            noise_free_config(),
        ),
        ("full scene", Imx636, rally, 300, noise_free_config()),
        ("ball alone", Davis346, rally_ball, 300, noise_free_config()),
        ("ball alone", Imx636, rally_ball, 300, noise_free_config()),
        (
            "ball alone, low-pass",
            Davis346,
            rally_ball,
            300,
            realistic_lowpass.clone(),
        ),
        (
            "ball alone, low-pass",
            Imx636,
            rally_ball,
            300,
            realistic_lowpass.clone(),
        ),
        ("spinning ball", Imx636, spinning_ball, 20, noise_free_config()),
    ] {
        let render = |config| render_rally(preset, config, scene, ms);
        let fast = EventCameraConfig {
            pixel_model: PixelModel::Fast,
            ..exact.clone()
        };
        let converged = EventCameraConfig {
            max_step_px: 0.05,
            interior_step_px: 0.05,
            ..exact.clone()
        };
        let ((e, e_evals), (f, f_evals), (c, _)) = (render(exact), render(fast), render(converged));
        let (fe, fc, ec) = (fidelity(&f, &e), fidelity(&f, &c), fidelity(&e, &c));
        println!(
            "{name}, {preset:?}: exact {} events ({e_evals} evals), fast {} ({f_evals}), converged {}\n  fast vs exact {fe:?}\n  fast vs converged {fc:?}\n  exact vs converged {ec:?}",
            e.len(),
            f.len(),
            c.len()
        );
        let case =
            format!("{name}, {preset:?}: fast vs exact {fe:?}, fast vs converged {fc:?}, exact vs converged {ec:?}");
        assert!(
            e.len() > 5_000 && f_evals < e_evals,
            "{case}: evals {f_evals} vs {e_evals}"
        );
        assert!((fe.count_ratio - 1.0).abs() < 0.02, "{case}");
        assert!(fe.histogram_l1 < 2.0 * ec.histogram_l1 + 0.02, "{case}");
        assert!(
            fc.dt_median_us < ec.dt_median_us + 100.0 && fc.dt_p90_us < ec.dt_p90_us + 200.0,
            "{case}"
        );
    }
}
