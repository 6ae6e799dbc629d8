//! Event-synthesis benchmark: a stereo ping-pong scene (the default rig's two eyes) for 1 s of
//! rally, the ball crossing the table at 7 m/s with 50 rev/s of topspin, the bat swinging at
//! ~3 m/s, the static table and net (`Scene::table_tennis`), in 1 ms `advance_scene` calls.
//! Per sensor preset and pixel configuration it reports events per second of wall time on one
//! core and the simulated / wall time ratio, both cameras in turn on one thread, each on its
//! own thread, and both as tasks of the rayon pool with their pixels in row tiles (twice as
//! many as cores, or `CAMERA_BENCH_TILES`), tasks too (same events in all three: cameras are
//! independent, tiles change nothing). Wall times on a shared VM vary with the time the
//! hypervisor steals (`st` in `top`). Baselines measured in the same run: the full-frame
//! reference (every pixel at every render instant, the straightforward evaluation) over a short
//! window of the rally, and the closed loop's path (flat ball only, `advance`, ideal sensor)
//! over the whole rally, the ball's interior rendered at every step
//! (`interior_step_px = max_step_px`) against its stretches, and where the full scene's cost
//! lies: the same rally without the arm and bat, and without the ball. The fast pixel model
//! (`PixelModel::Fast`) runs the realistic and noise-free configurations too, its events per
//! second and count against the exact model's printed from the same run. The one-thread runs
//! of the configurations are repeated `REPS` times, interleaved (a drift of the machine's speed
//! moves them alike), each wall time their median; their ratios are the figures to compare.
//!
//! `CAMERA_BENCH_MS` shortens the rally, `CAMERA_BENCH_PRESET=imx636` or `davis346` runs one
//! preset, `CAMERA_BENCH_PROFILE=1` runs each configuration once on one thread and skips the
//! reference (for a profiler: `valgrind --tool=callgrind --toggle-collect='*advance_inner*'`).

use nalgebra::{Point3, UnitQuaternion, Vector3};
use sim::camera::{ArmPose, BatPose, Capsule, EventCamera, EventCameraConfig, PixelModel, Scene, SceneState};
use sim::optics::SensorPreset;
use std::time::Instant;
use vocabulary::Event;

/// Interleaved repetitions of the one-thread runs (their median wall times are reported).
const REPS: usize = 3;

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// The reference window: the ball near the robot's end, the bat swinging (2 cameras).
const WINDOW_US: (i64, i64) = (370_000, 375_000);

/// The ball bouncing back and forth along the table at 7 m/s (triangle wave in y), arcs of
/// 0.3 m; spinning 50 rev/s about x; the bat sweeping across at the robot's end on its arm.
fn rally(t_us: f64) -> SceneState {
    let t = t_us * 1e-6;
    let half = 2.7 / 7.0; // one crossing (s)
    let phase = (t / half).rem_euclid(2.0);
    let y = if phase < 1.0 {
        1.35 - 2.7 * phase
    } else {
        -1.35 + 2.7 * (phase - 1.0)
    };
    let s = (t / (0.5 * half)).rem_euclid(1.0);
    let z = 0.02 + 1.2 * s * (1.0 - s);
    let spin = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 2.0 * std::f64::consts::PI * 50.0 * t);
    let bat_x = 0.3 * (2.0 * std::f64::consts::PI * 1.5 * t).sin();
    SceneState {
        ball_center: Point3::new(0.15 * (3.0 * t).sin(), y, z),
        ball_orientation: spin,
        bat: Some(BatPose {
            center: Point3::new(bat_x, -1.5, 0.25),
            normal: Vector3::new(0.0, 1.0, 0.2),
            radius_m: 0.075,
        }),
        arm: arm(bat_x),
    }
}

/// The rally without the arm and bat (the camera's cost of the ball and the static scene).
fn rally_without_arm(t_us: f64) -> SceneState {
    SceneState {
        bat: None,
        arm: ArmPose::default(),
        ..rally(t_us)
    }
}

/// The rally with the ball behind both cameras (the camera's cost of the arm and bat).
fn rally_without_ball(t_us: f64) -> SceneState {
    SceneState {
        ball_center: Point3::new(50.0, 0.0, 0.0),
        ..rally(t_us)
    }
}

/// What a run's cameras are shown: the closed loop's flat ball alone through `advance`, or
/// a full scene through `advance_scene`.
#[derive(Clone, Copy)]
enum Shown {
    BallPath,
    Scene(fn(f64) -> SceneState),
}

/// An arm behind the robot's end line reaching the bat: base column, upper arm, forearm,
/// the wrist to the bat's handle (link radii of a 6-DoF cobot's, ~4 cm).
fn arm(bat_x: f64) -> ArmPose {
    let p = [
        Point3::new(0.0, -1.95, -0.1),
        Point3::new(0.0, -1.95, 0.25),
        Point3::new(0.5 * bat_x, -1.8, 0.5),
        Point3::new(0.9 * bat_x, -1.62, 0.32),
        Point3::new(bat_x, -1.53, 0.2),
    ];
    let radii = [0.05, 0.045, 0.038, 0.015];
    ArmPose::new((0..4).map(|k| Capsule {
        a: p[k],
        b: p[k + 1],
        radius_m: radii[k],
    }))
}

/// The two eyes of the default rig, one camera each, starting at `t0_us`.
fn stereo(preset: SensorPreset, scene: &Scene, config: &EventCameraConfig, t0_us: i64) -> Vec<EventCamera> {
    let eyes = [Point3::new(1.6, -0.4, 0.9), Point3::new(1.6, -1.4, 0.9)];
    let target = Point3::new(0.0, -0.8, 0.15);
    eyes.iter()
        .enumerate()
        .map(|(i, eye)| {
            let pin = preset.pinhole_at(*eye, target, Vector3::z());
            EventCamera::with_scene(
                pin,
                preset.lens_distortion(),
                scene.clone(),
                config.clone(),
                7 + i as u64,
                t0_us,
            )
        })
        .collect()
}

/// Advances one camera to `t1_us` in 1 ms calls; returns its events and the wall time.
fn drive(cam: &mut EventCamera, t1_us: i64, shown: Shown) -> (Vec<Event>, f64) {
    let clock = Instant::now();
    let ball_only = |t: f64| rally(t).ball_center;
    let (mut out, mut labels) = (Vec::with_capacity(1 << 20), Vec::with_capacity(1 << 20));
    while cam.t_last_us() < t1_us {
        let t = (cam.t_last_us() + 1000).min(t1_us);
        match shown {
            Shown::Scene(scene) => cam.advance_scene(t, &scene, &mut out, Some(&mut labels)),
            Shown::BallPath => cam.advance(t, 0.02, &ball_only, &mut out),
        }
    }
    (out, clock.elapsed().as_secs_f64())
}

struct Run {
    events: Vec<Vec<Event>>,
    wall_s: f64,
    /// Wall time of each camera's own calls.
    camera_s: Vec<f64>,
    evals: u64,
}

impl Run {
    fn n(&self) -> usize {
        self.events.iter().map(Vec::len).sum()
    }
}

/// How `run` spreads the cameras over the cores.
#[derive(Clone, Copy, PartialEq)]
enum Threads {
    /// In turn on this thread.
    One,
    /// Each on its own thread.
    PerCamera,
    /// Each a task of the rayon pool, its row tiles tasks within it.
    Pool,
}

/// Both cameras over `(t0, t1]`.
fn run(mut cams: Vec<EventCamera>, t1_us: i64, shown: Shown, threads: Threads) -> Run {
    let clock = Instant::now();
    let runs: Vec<(Vec<Event>, f64)> = match threads {
        Threads::One => cams.iter_mut().map(|cam| drive(cam, t1_us, shown)).collect(),
        Threads::PerCamera => std::thread::scope(|s| {
            let handles: Vec<_> = cams
                .iter_mut()
                .map(|cam| s.spawn(move || drive(cam, t1_us, shown)))
                .collect();
            handles.into_iter().map(|h| h.join().expect("camera thread")).collect()
        }),
        Threads::Pool => {
            use rayon::prelude::*;
            cams.par_iter_mut().map(|cam| drive(cam, t1_us, shown)).collect()
        }
    };
    let wall_s = clock.elapsed().as_secs_f64();
    let (events, camera_s) = runs.into_iter().unzip();
    Run {
        events,
        wall_s,
        camera_s,
        evals: cams.iter().map(|c| c.stats().pixel_evals).sum(),
    }
}

fn main() {
    let rally_us = std::env::var("CAMERA_BENCH_MS")
        .ok()
        .and_then(|s| s.parse::<i64>().ok())
        .unwrap_or(1000)
        * 1000;
    let only = std::env::var("CAMERA_BENCH_PRESET").ok();
    let profile = std::env::var("CAMERA_BENCH_PROFILE").is_ok();
    let tiles: Option<usize> = std::env::var("CAMERA_BENCH_TILES").ok().and_then(|s| s.parse().ok());
    let sim_s = rally_us as f64 * 1e-6;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let reps = if profile { 1 } else { REPS };
    println!(
        "camera benchmark: stereo pair, {sim_s} s of rally, 1 ms advance calls ({cores} cores available; \
         one-thread walls: the median of {reps} interleaved runs)"
    );
    for preset in [SensorPreset::Imx636, SensorPreset::Davis346] {
        if only
            .as_deref()
            .is_some_and(|o| !format!("{preset:?}").eq_ignore_ascii_case(o))
        {
            continue;
        }
        println!("{preset:?} ({} x {} px):", preset.width(), preset.height());
        let ideal = EventCameraConfig::default().noise_free();
        let base = run(
            stereo(preset, &Scene::ball_only(0.02), &ideal, 0),
            rally_us,
            Shown::BallPath,
            Threads::One,
        );
        println!(
            "  baseline, closed-loop path (flat ball only, `advance`, ideal): {:>9} events, {:.3} s wall: {:.2} Mev/s per core, {:.1}x real time",
            base.n(),
            base.wall_s,
            base.n() as f64 / base.wall_s * 1e-6,
            sim_s / base.wall_s
        );
        let every_step = EventCameraConfig {
            interior_step_px: ideal.max_step_px,
            ..ideal.clone()
        };
        let mut walls = Vec::new();
        let fast = |c: EventCameraConfig| EventCameraConfig {
            pixel_model: PixelModel::Fast,
            ..c
        };
        let configs = [
            ("realistic", EventCameraConfig::realistic()),
            ("noise-free ideal", ideal.clone()),
            ("ideal, every step", every_step),
            ("fast, realistic", fast(EventCameraConfig::realistic())),
            ("fast, noise-free", fast(ideal.clone())),
        ];
        // One thread: each configuration once per repetition, in turn (the same events each time).
        let table = Scene::table_tennis();
        let mut ones: Vec<Run> = Vec::new();
        let mut one_walls = vec![Vec::new(); configs.len()];
        for rep in 0..reps {
            for (k, (_, config)) in configs.iter().enumerate() {
                let r = run(
                    stereo(preset, &table, config, 0),
                    rally_us,
                    Shown::Scene(rally),
                    Threads::One,
                );
                one_walls[k].push(r.wall_s);
                if rep == 0 {
                    ones.push(r);
                } else {
                    assert!(r.events == ones[k].events, "a repetition changed the events");
                }
            }
        }
        for (one, w) in ones.iter_mut().zip(one_walls) {
            one.wall_s = median(w);
        }
        for ((name, config), one) in configs.into_iter().zip(ones) {
            let skipped = || Run {
                events: one.events.clone(),
                wall_s: f64::NAN,
                camera_s: vec![f64::NAN; 2],
                evals: one.evals,
            };
            let two = if profile {
                skipped()
            } else {
                run(
                    stereo(preset, &table, &config, 0),
                    rally_us,
                    Shown::Scene(rally),
                    Threads::PerCamera,
                )
            };
            let tiles = tiles.unwrap_or(2 * cores);
            let tiled = if profile {
                skipped()
            } else {
                run(
                    stereo(preset, &table, &config, 0)
                        .into_iter()
                        .map(|c| c.with_tiles(tiles))
                        .collect(),
                    rally_us,
                    Shown::Scene(rally),
                    Threads::Pool,
                )
            };
            assert!(
                one.events == two.events && one.events == tiled.events,
                "threads or tiles changed the events"
            );
            let n = one.n() as f64;
            println!(
                "  full scene, {name:>16}: {:>9} events, {:.1} pixel evals per event; one thread {:.3} s wall: {:.2} Mev/s per core, {:.2}x real time; \
                 one thread per camera {:.3} s wall (cameras {:.3} s, {:.3} s): {:.2}x real time; \
                 with {} tiles each on {cores} cores {:.3} s wall: {:.2}x real time; one thread {:.2}x the baseline's wall",
                one.n(),
                one.evals as f64 / n.max(1.0),
                one.wall_s,
                n / one.wall_s * 1e-6,
                sim_s / one.wall_s,
                two.wall_s,
                two.camera_s[0],
                two.camera_s[1],
                sim_s / two.wall_s,
                tiles,
                tiled.wall_s,
                sim_s / tiled.wall_s,
                one.wall_s / base.wall_s,
            );
            walls.push((name, (one.wall_s, one.evals, one.n())));
        }
        // The fast pixel model against the exact one, same scenes, same run.
        let row = |name: &str| {
            walls
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, w)| *w)
                .expect("a bench row")
        };
        for (name, fast) in [
            ("realistic", "fast, realistic"),
            ("noise-free ideal", "fast, noise-free"),
        ] {
            let ((we, _, ne), (wf, _, nf)) = (row(name), row(fast));
            println!(
                "  fast vs exact pixel model, {name:>16}: {:.2} vs {:.2} Mev/s per core ({:.2}x), {:+.2} % events",
                nf as f64 / wf * 1e-6,
                ne as f64 / we * 1e-6,
                we / wf,
                100.0 * (nf as f64 / ne as f64 - 1.0)
            );
        }
        // Where the full scene's cost lies: the same rally without the arm, without the ball.
        for (name, config, all) in [
            ("exact", ideal.clone(), "noise-free ideal"),
            ("fast", fast(ideal.clone()), "fast, noise-free"),
        ] {
            let split = |shown: Shown| {
                run(
                    stereo(preset, &Scene::table_tennis(), &config, 0),
                    rally_us,
                    shown,
                    Threads::One,
                )
            };
            let (no_arm, no_ball) = (
                split(Shown::Scene(rally_without_arm)),
                split(Shown::Scene(rally_without_ball)),
            );
            println!(
                "  the full scene's cost ({name} pixel model, noise-free ideal, one thread): all {:.3} s wall, without the arm and bat {:.3} s ({} events), without the ball {:.3} s ({} events)",
                row(all).0,
                no_arm.wall_s,
                no_arm.n(),
                no_ball.wall_s,
                no_ball.n()
            );
        }
        let (all, every) = (row("noise-free ideal"), row("ideal, every step"));
        println!(
            "  the ball's interior in stretches of interior_step_px vs at every step (ideal): {:.2}x faster, {:.2}x fewer pixel evals, {:+.3} % events",
            every.0 / all.0,
            every.1 as f64 / all.1 as f64,
            100.0 * (all.2 as f64 / every.2 as f64 - 1.0)
        );
        // The full-frame reference over a short window (it costs width x height per render step).
        let (w0, w1) = WINDOW_US;
        if w1 <= rally_us && !profile {
            for (name, config) in [
                ("realistic", EventCameraConfig::realistic()),
                ("noise-free ideal", ideal.clone()),
            ] {
                let table = Scene::table_tennis();
                let fast = run(
                    stereo(preset, &table, &config, w0),
                    w1,
                    Shown::Scene(rally),
                    Threads::One,
                );
                let reference = run(
                    stereo(preset, &table, &config, w0)
                        .into_iter()
                        .map(EventCamera::full_frame_reference)
                        .collect(),
                    w1,
                    Shown::Scene(rally),
                    Threads::One,
                );
                println!(
                    "  full-frame reference, {name:>16}, {} ms window: {} events in {:.3} s wall ({:.3} Mev/s per core), footprint path {} events in {:.4} s: {:.0}x faster, {:.0}x fewer pixel evals",
                    (w1 - w0) / 1000,
                    reference.n(),
                    reference.wall_s,
                    reference.n() as f64 / reference.wall_s * 1e-6,
                    fast.n(),
                    fast.wall_s,
                    reference.wall_s / fast.wall_s,
                    reference.evals as f64 / fast.evals.max(1) as f64,
                );
            }
        }
    }
}
