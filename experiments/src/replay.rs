//! rerun replays of a trial: the 3D scene (table, net, the ball's true path, the bat, the
//! published estimates) and each camera's sampled events with the tracker's box, on a
//! `sim_time` timeline.

use crate::rig::Rig;
use crate::scheduler::Trace;
use rerun::{Arrows3D, Boxes2D, Boxes3D, Color, LineStrips3D, Points2D, Points3D, RecordingStream, RecordingStreamBuilder};
use sim::table;

fn secs(t_us: i64) -> f64 {
    t_us as f64 * 1e-6
}

fn f32s(p: &[f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

fn static_scene(rec: &RecordingStream, rig: &Rig) -> rerun::RecordingStreamResult<()> {
    let (hl, hw) = (0.5 * table::LENGTH as f32, 0.5 * table::WIDTH as f32);
    rec.log_static(
        "world/table",
        &Boxes3D::from_centers_and_half_sizes([[0.0, 0.0, -0.015]], [[hw, hl, 0.015]]).with_colors([Color::from_rgb(20, 60, 140)]),
    )?;
    let (nx, nh) = (0.5 * table::NET_LENGTH as f32, table::NET_HEIGHT as f32);
    rec.log_static("world/net", &LineStrips3D::new([[[-nx, 0.0, 0.0], [-nx, 0.0, nh], [nx, 0.0, nh], [nx, 0.0, 0.0]]]).with_colors([Color::from_rgb(230, 230, 230)]))?;
    let eyes: Vec<[f32; 3]> = [rig.cfg.camera.left_eye, rig.cfg.camera.right_eye].iter().map(f32s).collect();
    rec.log_static("world/cameras", &Points3D::new(eyes).with_radii([0.03]).with_colors([Color::from_rgb(200, 50, 200)]))?;
    Ok(())
}

/// Writes the trial's trace to `path` as an .rrd recording (atomically: a temporary file in
/// the same folder, renamed when complete).
pub fn write(rig: &Rig, trace: &Trace, path: &std::path::Path) -> Result<(), Box<dyn std::error::Error>> {
    let tmp = path.with_extension(format!("rrd.tmp{}", std::process::id()));
    record(rig, trace, &tmp)?;
    std::fs::rename(&tmp, path)?;
    Ok(())
}

fn record(rig: &Rig, trace: &Trace, path: &std::path::Path) -> Result<(), Box<dyn std::error::Error>> {
    let rec = RecordingStreamBuilder::new("pingpong").save(path)?;
    static_scene(&rec, rig)?;
    for f in &trace.frames {
        rec.set_duration_secs("sim_time", secs(f.t_us));
        rec.log("world/ball", &Points3D::new([f32s(&f.ball)]).with_radii([0.02]).with_colors([Color::from_rgb(255, 140, 0)]))?;
        let n = f.bat_normal.map(|x| 0.15 * x);
        rec.log("world/bat", &Arrows3D::from_vectors([f32s(&n)]).with_origins([f32s(&f.bat)]).with_colors([Color::from_rgb(200, 30, 30)]))?;
    }
    for (t_out, xyz) in &trace.estimates {
        rec.set_duration_secs("sim_time", secs(*t_out));
        rec.log("world/estimate", &Points3D::new([f32s(xyz)]).with_radii([0.015]).with_colors([Color::from_rgb(40, 200, 80)]))?;
    }
    for c in &trace.cycles {
        rec.set_duration_secs("sim_time", secs(c.t_in_us));
        for (k, events) in c.events.iter().enumerate() {
            let pos: Vec<[f32; 2]> = events.iter().map(|e| [e.x as f32 + 0.5, e.y as f32 + 0.5]).collect();
            let col: Vec<Color> = events.iter().map(|e| if e.on { Color::from_rgb(60, 120, 255) } else { Color::from_rgb(255, 60, 60) }).collect();
            rec.log(format!("camera{k}/events"), &Points2D::new(pos).with_colors(col).with_radii([0.5]))?;
            if let Some(Some(b)) = c.boxes.get(k) {
                rec.log(format!("camera{k}/box"), &Boxes2D::from_mins_and_sizes([[b.x as f32, b.y as f32]], [[b.w as f32, b.h as f32]]))?;
            }
        }
    }
    rec.flush_blocking()?;
    drop(rec);
    Ok(())
}
