//! `pingpong export`: simulated ping-pong sequences in the ESOT500 layout, so the official
//! STARE toolkit and `pingpong stare` can read them: `aedat4/<seq>.aedat4`,
//! `anno_t/<seq>.txt` (the ball's box at 500 Hz, `t x y w h` with t in seconds after the
//! first event; invisible rows are `0 0 0 0`), the split list `test.txt`, and beyond the
//! layout `labels/<seq>.npy` (per event 1 for signal, 0 for noise, a `uint8` array). A sequence's
//! events start when the ball comes into its camera's view; its GT rows start a lead-in later
//! (row 0, whose box initialises a tracker as in ESOT500, at t = lead-in) and last the export's
//! duration from there, none after the last event.
//!
//! Why the lead-in: the official toolkit's preprocessing (`esot500_preprocess.py`, ispc-lab/STARE)
//! renders each GT row from the `window` ms of events before it and drops the rows whose window
//! starts before the first event, or that lie after the last one; its streaming evaluation keeps
//! the timestamps of every `anno_t` row, so a dropped first row pairs prediction i with GT row
//! i + 1. A lead-in of at least the largest window (the paper's go up to 50 ms) keeps every row.

use crate::trial::Rig;
use crate::trial::scene::{self, ArmTrack};
use crate::trial::{History, Trace, trial_seed, try_run_trial};
use nalgebra::{Point3, UnitQuaternion, Vector3};
use perception::formats::{write_aedat4, write_npy_flags};
use perception::{Event, Pinhole};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim::ball::RADIUS;
use sim::camera::{ArmPose, EventCamera, Scene, SceneState};
use sim::optics::{Distortion, SensorPreset};
use std::path::Path;

/// What an exported sequence shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SceneKind {
    /// The closed loop's scene: a flat ball over a uniform background, ideal lens; the ball
    /// flown alone (table, net, floor).
    Ball,
    /// The full scene (`Scene::table_tennis`): the table with its lines, the net, the
    /// textured ball spinning as simulated, the arm and its bat of a closed-loop trial (oracle
    /// perception, the configured policy and arm), the sensor preset's lens distortion.
    Full,
}

/// The sensor of an exported sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Sensor {
    /// 346 x 260, 18.5 um pixels, 4 mm lens (as the rig's cameras).
    Davis346,
    /// 1280 x 720, 4.86 um pixels, 8 mm lens.
    Imx636,
}

impl Sensor {
    fn preset(self) -> SensorPreset {
        match self {
            Sensor::Davis346 => SensorPreset::Davis346,
            Sensor::Imx636 => SensorPreset::Imx636,
        }
    }

    /// (width, height, focal length in pixels) — f_px = lens focal length / pixel pitch.
    pub fn geometry(self) -> (u16, u16, f64) {
        match self {
            Sensor::Davis346 => (346, 260, 4.0e-3 / 18.5e-6),
            Sensor::Imx636 => (1280, 720, 8.0e-3 / 4.86e-6),
        }
    }
}

/// GT rate of ESOT500 (Hz).
pub const GT_HZ: f64 = 500.0;

/// How long after its launch the ball may take to come into a camera's view (s): the
/// simulation runs this much longer than a sequence lasts.
pub const MAX_WAIT_S: f64 = 5.0;

/// The GT rows' spacing (us).
const ROW_US: i64 = (1e6 / GT_HZ) as i64;

/// The fewest GT rows a sequence holds.
pub const MIN_ROWS: usize = 5;

/// The default lead-in (ms): the longest preprocessing window of the paper's results.
pub const DEFAULT_LEAD_IN_MS: u32 = 50;

/// What each exported sequence is: its sensor, scene and cameras, how long its GT rows last
/// and how long its events run before them.
#[derive(Clone, Copy, Debug)]
pub struct Shot {
    pub sensor: Sensor,
    pub scene: SceneKind,
    pub eyes: Eyes,
    /// Simulated seconds of GT rows, from row 0 (a full-scene trial may end sooner).
    pub duration_s: f64,
    /// Events before GT row 0 (ms): row 0 sits at t = lead-in after the first event.
    pub lead_in_ms: u32,
    /// Row tiles of each camera ([`camera_tiles`]).
    pub tiles: usize,
}

impl Shot {
    fn lead_in_us(&self) -> i64 {
        self.lead_in_ms as i64 * 1000
    }

    /// How long a sequence's simulation may need after its launch (s).
    pub fn horizon_s(&self) -> f64 {
        MAX_WAIT_S + self.lead_in_ms as f64 * 1e-3 + self.duration_s
    }
}

/// One exported sequence: events and the 500 Hz box rows.
pub struct ExportedSequence {
    pub name: String,
    pub width: u16,
    pub height: u16,
    pub events: Vec<Event>,
    /// Per event, whether it is signal (not noise).
    pub labels: Vec<bool>,
    pub anno: String,
    /// The camera it was rendered with (`calibration/<seq>.json`).
    pub camera: crate::body::CameraFile,
    /// A full-scene sequence's robot at its encoder readings (`robot/<seq>.json`).
    pub robot: Option<crate::body::RobotFile>,
}

/// The camera eyes of an export: the rig's left eye, or both.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Eyes {
    Left,
    Stereo,
}

/// Sensors with at least this many pixels take row tiles (an IMX636 has 921,600).
const TILED_PIXELS: usize = 500_000;

/// The row tiles of each camera when `sequences` sequences of `eyes` render at once on the
/// current rayon pool: the cores their cameras leave idle, for a large sensor only (a
/// DAVIS346's 1 ms calls are too small to gain: the camera benchmark).
pub fn camera_tiles(sensor: Sensor, sequences: usize, eyes: Eyes) -> usize {
    let (w, h, _) = sensor.geometry();
    let cameras = sequences * if eyes == Eyes::Stereo { 2 } else { 1 };
    if w as usize * h as usize >= TILED_PIXELS {
        (rayon::current_num_threads() / cameras.max(1)).max(1)
    } else {
        1
    }
}

/// Why a sequence cannot be exported (bad input: nothing is written).
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("sequence {index}: its trial failed: {fault}")]
    TrialFailed { index: usize, fault: perception::Fault },
    #[error("{name}: the ball does not come into the camera's view ({eye}, camera.target) {within}")]
    NeverInView {
        name: String,
        eye: &'static str,
        within: String,
    },
    #[error(
        "{name}: its trial or its events end {in_view_s:.3} s after the ball comes into view, too soon for the {lead_in_ms} ms lead-in and {MIN_ROWS} rows of ground truth"
    )]
    TooShort {
        name: String,
        in_view_s: f64,
        lead_in_ms: u32,
    },
    #[error(
        "{name}: the ball has left the camera's view {lead_in_ms} ms after coming into it, where GT row 0 (the tracker's initial box) must show it; allowed: a shorter --lead-in-ms"
    )]
    GoneAtFirstRow { name: String, lead_in_ms: u32 },
}

/// A dataset file that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("writing {}: {error}", path.display())]
pub struct WriteError {
    pub path: std::path::PathBuf,
    pub error: std::io::Error,
}

/// Renders sequence `index` seen by the rig's left camera (`pingpong_<index>`) or by both
/// (`pingpong_<index>_left`, `_right`), re-built for the shot's sensor, each from the ball's
/// coming into its view for the lead-in and the duration: with [`SceneKind::Ball`] a launch
/// from the rig's launcher flown alone; with [`SceneKind::Full`] a closed-loop trial of `rig`
/// (which should run oracle perception, the sequence not depending on a tracker, and may last
/// [`Shot::horizon_s`]), up to the trial's end at the latest. Both eyes see the same motion and
/// are rendered in parallel, each camera in the shot's row tiles (the events do not depend on
/// them: see [`EventCamera::with_tiles`] and [`camera_tiles`]). An error if the ball does not
/// come into a camera's view within [`MAX_WAIT_S`] of its launch (or before the trial ends),
/// or is out of view at GT row 0.
pub fn sequence(rig: &Rig, shot: &Shot, seed: u64, index: usize) -> Result<Vec<ExportedSequence>, ExportError> {
    let Shot {
        sensor,
        scene,
        eyes,
        duration_s,
        lead_in_ms,
        tiles,
    } = *shot;
    let s = trial_seed(seed, index as u64);
    let (history, arm, horizon_us) = match scene {
        SceneKind::Ball => {
            let mut rng = ChaCha8Rng::seed_from_u64(s);
            let launch = rig.cfg.launcher.sample(&rig.world, &mut rng);
            let horizon_s = shot.horizon_s();
            let rows = crate::rollout::rollout(&rig.world, &launch.state, horizon_s, 1e-3);
            // Interpolated between the 1 ms samples as in the closed loop.
            let history = History::from_samples(rows.iter().map(|(t, b)| ((t * 1e6).round() as i64, *b)).collect());
            (history, None, (horizon_s * 1e6).round() as i64)
        }
        SceneKind::Full => {
            let mut trace = Trace::default();
            let record = try_run_trial(rig, crate::trial::Components::configured(), index, s, Some(&mut trace))
                .map_err(|fault| ExportError::TrialFailed { index, fault })?;
            let mut arm = ArmTrack::new(rig);
            for f in &trace.frames {
                arm.push_pose(f.t_us, Point3::from(f.bat), Vector3::from(f.bat_normal), &f.arm);
            }
            // the robot's own model at its encoders' readings (the bat frame by forward
            // kinematics, not the simulated body's pose), for the offline self-filter
            let body: Vec<crate::body::BodyFrame> = trace
                .frames
                .iter()
                .map(|f| {
                    let pose = scene::EncoderPose::new(&rig.chain, &f.q);
                    crate::body::BodyFrame {
                        t_us: f.t_us,
                        skeleton: pose.skeleton,
                        bat_center: pose.bat_center.into(),
                        bat_normal: pose.bat_normal.into(),
                    }
                })
                .collect();
            (
                History::from_samples(std::mem::take(&mut trace.ball_states)),
                Some((arm, body)),
                (record.duration_s * 1e6).round() as i64,
            )
        }
    };
    let duration_us = (duration_s * 1e6).round() as i64;
    let c = &rig.cfg.camera;
    let views: &[(&str, [f64; 3], u64)] = match eyes {
        Eyes::Left => &[("", c.left_eye, 0)],
        Eyes::Stereo => &[("_left", c.left_eye, 0), ("_right", c.right_eye, 1)],
    };
    use rayon::prelude::*;
    views
        .par_iter()
        .map(|&(suffix, eye, k)| {
            let (w, h, f) = sensor.geometry();
            let pin = Pinhole::look_at(w, h, f, eye.into(), c.target.into(), Vector3::z());
            let cam_seed = s ^ 0x5eed ^ k;
            let lens = match &arm {
                None => Distortion::none(),
                Some(_) => sensor.preset().lens_distortion(),
            };
            let camera = crate::body::CameraFile::new(&pin, &lens);
            let mut cam = match &arm {
                None => EventCamera::new(pin, c.sensor.clone(), cam_seed, 0),
                Some(_) => EventCamera::with_scene(pin, lens, Scene::table_tennis(), c.sensor.clone(), cam_seed, 0),
            }
            .with_tiles(tiles);
            let name = format!("pingpong_{index:04}{suffix}");
            let wait_us = ((MAX_WAIT_S * 1e6) as i64).min(horizon_us);
            let t_view = first_view_us(&cam, &history, wait_us).ok_or_else(|| {
                let eye = if suffix == "_right" {
                    "camera.right_eye"
                } else {
                    "camera.left_eye"
                };
                let within = if wait_us < horizon_us {
                    format!("within {MAX_WAIT_S} s of its launch")
                } else {
                    format!("before its trial ends ({:.3} s)", horizon_us as f64 * 1e-6)
                };
                ExportError::NeverInView {
                    name: name.clone(),
                    eye,
                    within,
                }
            })?;
            let end_us = (t_view + shot.lead_in_us() + duration_us).min(horizon_us);
            if (end_us - t_view - shot.lead_in_us()) < MIN_ROWS as i64 * ROW_US {
                return Err(ExportError::TooShort {
                    name,
                    in_view_s: (end_us - t_view) as f64 * 1e-6,
                    lead_in_ms,
                });
            }
            let (mut events, mut labels) = (Vec::new(), Vec::new());
            match &arm {
                // (`EventCamera::new`'s flat ball is the ball's radius: the closed loop's `advance`)
                None => {
                    let flying = |t: f64| SceneState {
                        ball_center: history.at(t),
                        ball_orientation: UnitQuaternion::identity(),
                        bat: None,
                        arm: ArmPose::default(),
                    };
                    cam.advance_scene(end_us, &flying, &mut events, Some(&mut labels));
                }
                Some((arm, _)) => {
                    // 1 ms calls: each gets the render step its own motion needs.
                    while cam.t_last_us() < end_us {
                        let t = (cam.t_last_us() + 1000).min(end_us);
                        cam.advance_scene(
                            t,
                            &|t_us| scene::state_at(&history, arm, t_us),
                            &mut events,
                            Some(&mut labels),
                        );
                    }
                }
            }
            let Some((events, labels, anno)) =
                annotate(&cam, &history, events, labels, t_view, shot.lead_in_us(), end_us)
            else {
                return Err(ExportError::GoneAtFirstRow { name, lead_in_ms });
            };
            // (rows stop at the last event: a stream whose events end early holds fewer)
            if anno.lines().count() < MIN_ROWS {
                return Err(ExportError::TooShort {
                    name,
                    in_view_s: (events.last().map_or(t_view, |e| e.t_us) - t_view) as f64 * 1e-6,
                    lead_in_ms,
                });
            }
            // (on the clock the evaluation re-bases the events to: 0 at the first event)
            let t_first = events.first().map_or(t_view, |e| e.t_us);
            let robot = arm.as_ref().map(|(track, body)| crate::body::RobotFile {
                link_radius_m: track.link_radius_m(),
                bat_radius_m: track.bat_radius_m(),
                frames: body
                    .iter()
                    .filter(|f| f.t_us >= t_first - ROW_US && f.t_us <= end_us + ROW_US)
                    .map(|f| crate::body::BodyFrame {
                        t_us: f.t_us - t_first,
                        ..f.clone()
                    })
                    .collect(),
            });
            Ok(ExportedSequence {
                name,
                width: w,
                height: h,
                events,
                labels,
                anno,
                camera,
                robot,
            })
        })
        .collect()
}

/// The ball's box in `cam` at `t_us` if it is in view: at least a pixel wide and high.
fn box_in_view(cam: &EventCamera, history: &History, t_us: f64) -> Option<perception::BBox> {
    cam.ball_box(&history.at(t_us), RADIUS)
        .filter(|b| b.w >= 1.0 && b.h >= 1.0)
}

/// The first 500 Hz instant before `until_us` at which the ball is in view.
fn first_view_us(cam: &EventCamera, history: &History, until_us: i64) -> Option<i64> {
    (0..until_us / ROW_US)
        .map(|k| k * ROW_US)
        .find(|&t| box_in_view(cam, history, t as f64).is_some())
}

/// The sequence's events from `t_view` (the moment the ball is first in view) and the ball's
/// box at 500 Hz from `lead_in_us` after the first event on (row 0, which initialises the
/// tracker as in ESOT500), none after the last event or `end_us`; `None` if the ball is out
/// of view at row 0.
fn annotate(
    cam: &EventCamera,
    history: &History,
    events: Vec<Event>,
    labels: Vec<bool>,
    t_view: i64,
    lead_in_us: i64,
    end_us: i64,
) -> Option<(Vec<Event>, Vec<bool>, String)> {
    let (events, labels): (Vec<Event>, Vec<bool>) =
        events.into_iter().zip(labels).filter(|(e, _)| e.t_us >= t_view).unzip();
    let t_first = events.first().map_or(t_view, |e| e.t_us);
    let t_last = events.last().map_or(t_view, |e| e.t_us);
    let t_row0 = t_first + lead_in_us;
    // (as many as fit from the view plus the lead-in on, none after the end: the first event
    // comes a few us after the view; none after the last event, which the official
    // preprocessing would drop)
    let n_rows = ((end_us - t_view - lead_in_us) / ROW_US)
        .min((end_us.min(t_last) - t_row0).div_euclid(ROW_US) + 1)
        .max(0) as usize;
    box_in_view(cam, history, t_row0 as f64)?;
    let mut anno = String::new();
    for k in 0..n_rows {
        let t_rel = (lead_in_us + k as i64 * ROW_US) as f64 * 1e-6;
        let b = box_in_view(cam, history, (t_row0 + k as i64 * ROW_US) as f64);
        let (x, y, bw, bh) = b.map_or((0, 0, 0, 0), |b| {
            (
                b.x.round() as i64,
                b.y.round() as i64,
                b.w.round().max(1.0) as i64,
                b.h.round().max(1.0) as i64,
            )
        });
        anno += &format!("{t_rel:.3} {x} {y} {bw} {bh}\n");
    }
    Some((events, labels, anno))
}

/// Writes sequences to `dir` in the ESOT500 layout; returns their names, or the path that
/// could not be written and why.
pub fn write_dataset(dir: &Path, seqs: &[ExportedSequence]) -> Result<Vec<String>, WriteError> {
    let written = |path: &Path, r: std::io::Result<()>| {
        r.map_err(|error| WriteError {
            path: path.to_path_buf(),
            error,
        })
    };
    let robots = seqs.iter().any(|s| s.robot.is_some());
    for sub in ["aedat4", "anno_t", "labels", "calibration"]
        .into_iter()
        .chain(robots.then_some("robot"))
    {
        written(&dir.join(sub), std::fs::create_dir_all(dir.join(sub)))?;
    }

    let mut names = Vec::new();
    for s in seqs {
        let mut bytes = Vec::new();
        let aedat = dir.join("aedat4").join(format!("{}.aedat4", s.name));
        written(&aedat, write_aedat4(&mut bytes, s.width, s.height, &s.events))?;
        written(&aedat, crate::output::write_atomic(&aedat, &bytes))?;
        let anno = dir.join("anno_t").join(format!("{}.txt", s.name));
        written(&anno, crate::output::write_atomic(&anno, s.anno.as_bytes()))?;
        let (labels, mut bytes) = (dir.join("labels").join(format!("{}.npy", s.name)), Vec::new());
        written(&labels, write_npy_flags(&mut bytes, &s.labels))?;
        written(&labels, crate::output::write_atomic(&labels, &bytes))?;
        let cal = dir.join("calibration").join(format!("{}.json", s.name));
        let text = serde_json::to_string_pretty(&s.camera).expect("plain data") + "\n";
        written(&cal, crate::output::write_atomic(&cal, text.as_bytes()))?;
        if let Some(robot) = &s.robot {
            let path = dir.join("robot").join(format!("{}.json", s.name));
            let text = serde_json::to_string(robot).expect("plain data") + "\n";
            written(&path, crate::output::write_atomic(&path, text.as_bytes()))?;
        }
        names.push(s.name.clone());
    }
    let list: String = names.iter().map(|n| format!("{n}\n")).collect();
    let split = dir.join("test.txt");
    written(&split, crate::output::write_atomic(&split, list.as_bytes()))?;
    Ok(names)
}
