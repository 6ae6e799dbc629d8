//! Event-synthesis benchmark: a stereo ping-pong scene (the default rig's two eyes) for 1 s of
//! rally, the ball crossing the table at 7 m/s with 50 rev/s of topspin, the bat swinging at
//! ~3 m/s, the static table and net; `EventCameraConfig::realistic()`. Reports, per sensor
//! preset, events per second of wall time on one core and the simulated / wall time ratio,
//! against a baseline in the same process: the same rally seen by the first version's scene
//! (flat ball only, ideal sensor).

use nalgebra::{Point3, UnitQuaternion, Vector3};
use sim::camera::{BatPose, EventCamera, EventCameraConfig, Scene, SceneState};
use sim::optics::SensorPreset;
use std::time::Instant;

const RALLY_US: i64 = 1_000_000;

/// The ball bouncing back and forth along the table at 7 m/s (triangle wave in y), arcs of
/// 0.3 m; spinning 50 rev/s about x; the bat sweeping across at the robot's end.
fn rally(t_us: f64) -> SceneState {
    let t = t_us * 1e-6;
    let half = 2.7 / 7.0; // one crossing (s)
    let phase = (t / half).rem_euclid(2.0);
    let y = if phase < 1.0 { 1.35 - 2.7 * phase } else { -1.35 + 2.7 * (phase - 1.0) };
    let s = (t / (0.5 * half)).rem_euclid(1.0);
    let z = 0.02 + 1.2 * s * (1.0 - s);
    let spin = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 2.0 * std::f64::consts::PI * 50.0 * t);
    let bat_x = 0.3 * (2.0 * std::f64::consts::PI * 1.5 * t).sin();
    SceneState {
        ball_center: Point3::new(0.15 * (3.0 * t).sin(), y, z),
        ball_orientation: spin,
        bat: Some(BatPose { center: Point3::new(bat_x, -1.5, 0.25), normal: Vector3::new(0.0, 1.0, 0.2), radius_m: 0.075 }),
    }
}

struct Run {
    events: usize,
    wall_s: f64,
    evals: u64,
    segments: u64,
}

fn run_pair(preset: SensorPreset, scene: &Scene, config: &EventCameraConfig, full: bool) -> (f64, Run) {
    let eyes = [Point3::new(1.6, -0.4, 0.9), Point3::new(1.6, -1.4, 0.9)];
    let target = Point3::new(0.0, -0.8, 0.15);
    let build = Instant::now();
    let mut cams: Vec<EventCamera> = eyes
        .iter()
        .enumerate()
        .map(|(i, eye)| {
            let pin = preset.pinhole_at(*eye, target, Vector3::z());
            EventCamera::with_scene(pin, preset.lens_distortion(), scene.clone(), config.clone(), 7 + i as u64, 0)
        })
        .collect();
    let build_s = build.elapsed().as_secs_f64();
    let ball_only = |t: f64| rally(t).ball_center;
    let mut out = Vec::with_capacity(1 << 20);
    let mut labels = Vec::with_capacity(1 << 20);
    let mut events = 0;
    let clock = Instant::now();
    for k in 1..=RALLY_US / 1000 {
        for cam in cams.iter_mut() {
            out.clear();
            labels.clear();
            if full {
                cam.advance_scene(k * 1000, &rally, &mut out, Some(&mut labels));
            } else {
                cam.advance(k * 1000, 0.02, &ball_only, &mut out);
            }
            events += out.len();
        }
    }
    let wall_s = clock.elapsed().as_secs_f64();
    let evals = cams.iter().map(|c| c.stats().pixel_evals).sum();
    let segments = cams.iter().map(|c| c.stats().segments).sum();
    (build_s, Run { events, wall_s, evals, segments })
}

fn main() {
    let sim_s = RALLY_US as f64 * 1e-6;
    println!("camera benchmark: stereo pair, {sim_s} s of rally, 1 ms advance calls, one thread");
    for preset in [SensorPreset::Imx636, SensorPreset::Davis346] {
        let (_, base) = run_pair(preset, &Scene::ball_only(0.02), &EventCameraConfig::default().noise_free(), false);
        for (name, config) in [("realistic", EventCameraConfig::realistic()), ("noise-free ideal", EventCameraConfig::default().noise_free())] {
            let (build_s, r) = run_pair(preset, &Scene::table_tennis(), &config, true);
            println!(
                "{preset:?} {name:>16}: {:>9} events, {:.3} s wall ({:.3} s construction): {:.2} Mev/s per core, {:.1}x real time; \
                 {} segments, {:.1} pixel evals per event; baseline (flat ball only, old API): {} events, {:.3} s wall, {:.2} Mev/s, {:.1}x real time; ratio full/baseline wall {:.2}",
                r.events,
                r.wall_s,
                build_s,
                r.events as f64 / r.wall_s * 1e-6,
                sim_s / r.wall_s,
                r.segments,
                r.evals as f64 / r.events.max(1) as f64,
                base.events,
                base.wall_s,
                base.events as f64 / base.wall_s * 1e-6,
                sim_s / base.wall_s,
                r.wall_s / base.wall_s,
            );
        }
    }
}
