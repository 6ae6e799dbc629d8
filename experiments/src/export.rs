//! `pingpong export`: simulated ping-pong sequences in the ESOT500 layout, so the official
//! STARE toolkit and `pingpong stare` can read them: `aedat4/<seq>.aedat4`,
//! `anno_t/<seq>.txt` (the ball's box at 500 Hz, `t x y w h` with t in seconds after the
//! first event; invisible rows are `0 0 0 0`), and the split list `test.txt`.

use crate::rig::Rig;
use crate::scheduler::{History, trial_seed};
use perception::formats::aedat4::write_aedat4;
use perception::{Event, Pinhole};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim::ball::RADIUS;
use sim::camera::EventCamera;
use std::path::Path;

/// The sensor of an exported sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Sensor {
    /// 346 x 260, 18.5 um pixels, 4 mm lens (as the rig's cameras).
    Davis346,
    /// 1280 x 720, 4.86 um pixels, 8 mm lens.
    Imx636,
}

impl Sensor {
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

/// One exported sequence: events and the 500 Hz box rows.
pub struct ExportedSequence {
    pub name: String,
    pub width: u16,
    pub height: u16,
    pub events: Vec<Event>,
    pub anno: String,
}

/// Renders sequence `index`: a launch from the rig's launcher, flown alone (table, net,
/// floor) for `duration_s`, seen by the rig's left camera re-built for `sensor`.
pub fn sequence(rig: &Rig, sensor: Sensor, seed: u64, index: usize, duration_s: f64) -> ExportedSequence {
    let s = trial_seed(seed, index as u64);
    let mut rng = ChaCha8Rng::seed_from_u64(s);
    let launch = rig.cfg.launcher.sample(&rig.world, &mut rng);
    let rows = crate::rollout::rollout(&rig.world, &launch.state, duration_s, 1e-3);
    let (w, h, f) = sensor.geometry();
    let c = &rig.cfg.camera;
    let pin = Pinhole::look_at(w, h, f, c.left_eye.into(), c.target.into(), nalgebra::Vector3::z());
    let mut cam = EventCamera::new(pin, c.sensor.clone(), s ^ 0x5eed, 0);
    // Interpolated between the 1 ms samples as in the closed loop.
    let history = History::from_samples(rows.iter().map(|(t, b)| ((t * 1e6).round() as i64, *b)).collect());
    let at = |t_us: f64| history.at(t_us);
    let end_us = (duration_s * 1e6).round() as i64;
    let mut events = Vec::new();
    cam.advance(end_us, RADIUS, &at, &mut events);
    // A sequence starts where the ball is first in view (its first GT box initialises the
    // tracker, as in ESOT500); events before are dropped.
    let visible = |t_us: f64| cam.ball_box(&at(t_us), RADIUS).is_some_and(|b| b.w >= 1.0 && b.h >= 1.0);
    let t_view = (0..end_us / 2000).map(|k| k * 2000).find(|&t| visible(t as f64)).unwrap_or(0);
    events.retain(|e| e.t_us >= t_view);
    let t_first = events.first().map_or(t_view, |e| e.t_us);
    let mut anno = String::new();
    let n_rows = ((end_us - t_first) as f64 * 1e-6 * GT_HZ).floor() as usize;
    for k in 0..n_rows {
        let t_rel = k as f64 / GT_HZ;
        let p = at(t_first as f64 + t_rel * 1e6);
        let b = cam.ball_box(&p, RADIUS).filter(|b| b.w >= 1.0 && b.h >= 1.0);
        let (x, y, bw, bh) = b.map_or((0, 0, 0, 0), |b| (b.x.round() as i64, b.y.round() as i64, b.w.round().max(1.0) as i64, b.h.round().max(1.0) as i64));
        anno += &format!("{t_rel:.3} {x} {y} {bw} {bh}\n");
    }
    ExportedSequence { name: format!("pingpong_{index:04}"), width: w, height: h, events, anno }
}

/// Writes sequences to `dir` in the ESOT500 layout; returns their names.
pub fn write_dataset(dir: &Path, seqs: &[ExportedSequence]) -> std::io::Result<Vec<String>> {
    std::fs::create_dir_all(dir.join("aedat4"))?;
    std::fs::create_dir_all(dir.join("anno_t"))?;
    let mut names = Vec::new();
    for s in seqs {
        let mut bytes = Vec::new();
        write_aedat4(&mut bytes, s.width, s.height, &s.events)?;
        crate::batch::write_atomic(&dir.join("aedat4").join(format!("{}.aedat4", s.name)), &bytes)?;
        crate::batch::write_atomic(&dir.join("anno_t").join(format!("{}.txt", s.name)), s.anno.as_bytes())?;
        names.push(s.name.clone());
    }
    let list: String = names.iter().map(|n| format!("{n}\n")).collect();
    crate::batch::write_atomic(&dir.join("test.txt"), list.as_bytes())?;
    Ok(names)
}
