//! rerun replays of trials. Per trial, under its prefix (none for a single trial,
//! `trialK/` for several, `PRESET/trialK/` from `reproduce`), on a `sim_time` timeline:
//!
//! - `world/`: the table, net, its posts and cameras (static); the true ball, the bat (an arrow
//!   along its face normal, and its blade as the cameras draw it) and the arm (base, joint
//!   origins, bat centre, and its links as the cameras draw them: the skeleton's segments as
//!   capsules) every physics step; the published 3D estimates; the policy's predicted ball
//!   path and planned hit point each time its plan changes;
//! - `cameraK/`: the events of every sampling window (blue ON, red OFF), the tracker's box and
//!   the true ball's box, and the events the self-filter dropped since the last cycle (grey);
//! - `timeline/`: the perception latency per cycle, the estimate's error at capture and at
//!   publication, the policy ticks and the age of the estimate held at each, the command latches,
//!   and the outcome as a text log.

use crate::trial::Rig;
use crate::trial::scene::ArmTrack;
use crate::trial::{Trace, TrialRecord};
use control::ballistics;
use nalgebra::{UnitQuaternion, Vector3};
use perception::BBox;
use rerun::{
    Arrows3D, Boxes2D, Boxes3D, Capsules3D, Color, Cylinders3D, LineStrips3D, Points2D, Points3D, Quaternion,
    RecordingStream, RecordingStreamBuilder, Scalars, TextLog,
};
use sim::table;

/// One trial to replay.
pub struct Replay<'a> {
    /// Entity path prefix: "" or ending in `/`.
    pub prefix: String,
    pub rig: &'a Rig,
    pub trace: &'a Trace,
    pub record: &'a TrialRecord,
}

fn secs(t_us: i64) -> f64 {
    t_us as f64 * 1e-6
}

fn f32s(p: &[f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

fn static_scene(rec: &RecordingStream, p: &str, rig: &Rig) -> rerun::RecordingStreamResult<()> {
    let (hl, hw) = (0.5 * table::LENGTH as f32, 0.5 * table::WIDTH as f32);
    rec.log_static(
        format!("{p}world/table"),
        &Boxes3D::from_centers_and_half_sizes([[0.0, 0.0, -0.015]], [[hw, hl, 0.015]])
            .with_colors([Color::from_rgb(20, 60, 140)]),
    )?;
    let (nx, nh) = (0.5 * table::NET_LENGTH as f32, table::NET_HEIGHT as f32);
    rec.log_static(
        format!("{p}world/net"),
        &LineStrips3D::new([[[-nx, 0.0, 0.0], [-nx, 0.0, nh], [nx, 0.0, nh], [nx, 0.0, 0.0]]])
            .with_colors([Color::from_rgb(230, 230, 230)]),
    )?;
    // the posts: the outer 2 cm of the net's length, which the cameras draw as the net
    let (px, ph) = (nx - 0.5 * table::NET_POST_SIZE as f32, 0.5 * nh);
    let half = 0.5 * table::NET_POST_SIZE as f32;
    rec.log_static(
        format!("{p}world/net_posts"),
        &Boxes3D::from_centers_and_half_sizes([[-px, 0.0, ph], [px, 0.0, ph]], [[half, half, ph]; 2])
            .with_colors([Color::from_rgb(40, 40, 40)]),
    )?;
    let eyes: Vec<[f32; 3]> = [rig.cfg.camera.left_eye, rig.cfg.camera.right_eye]
        .iter()
        .map(f32s)
        .collect();
    rec.log_static(
        format!("{p}world/cameras"),
        &Points3D::new(eyes)
            .with_radii([0.03])
            .with_colors([Color::from_rgb(200, 50, 200)]),
    )?;
    Ok(())
}

fn box2d(b: &BBox) -> Boxes2D {
    Boxes2D::from_mins_and_sizes([[b.x as f32, b.y as f32]], [[b.w as f32, b.h as f32]])
}

/// The predicted path from the intent's fit to its hit time, every 10 ms (and the hit).
fn predicted_path(i: &control::Intent) -> Vec<[f32; 3]> {
    let t_hit = secs(i.t_hit_us);
    let mut b = i.from;
    let mut pts = vec![f32s(&b.p.into())];
    while b.t < t_hit - 1e-9 {
        b = ballistics::fly_to(&b, (b.t + 0.01).min(t_hit), 1e-3).0;
        pts.push(f32s(&b.p.into()));
    }
    pts
}

/// The rotation taking +z onto `d` (rerun's capsules and cylinders lie along +z).
fn z_onto(d: &Vector3<f64>) -> Quaternion {
    let q = UnitQuaternion::rotation_between(&Vector3::z(), d)
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
    let c = q.coords; // (i, j, k, w)
    Quaternion::from_xyzw([c.x as f32, c.y as f32, c.z as f32, c.w as f32])
}

/// The arm's links and blade at one recorded frame, as the cameras draw them.
fn arm_shapes(track: &ArmTrack, t_us: i64) -> Option<(Capsules3D, Cylinders3D)> {
    let (bat, arm) = track.at(t_us as f64);
    let bat = bat?;
    let links: Vec<_> = arm.links().collect();
    let capsules = Capsules3D::from_lengths_and_radii(
        links.iter().map(|c| (c.b - c.a).norm() as f32),
        links.iter().map(|c| c.radius_m as f32),
    )
    .with_translations(links.iter().map(|c| f32s(&c.a.coords.into())))
    .with_quaternions(links.iter().map(|c| z_onto(&(c.b - c.a))))
    .with_colors([Color::from_rgb(160, 160, 170)]);
    // the blade: a 6 mm disk across its face normal
    let blade = Cylinders3D::from_lengths_and_radii([0.006], [bat.radius_m as f32])
        .with_centers([f32s(&bat.center.coords.into())])
        .with_quaternions([z_onto(&bat.normal)])
        .with_colors([Color::from_rgb(200, 30, 30)]);
    Some((capsules, blade))
}

/// Writes the trials to `path` as one .rrd recording (atomically: a temporary file in the
/// same folder, renamed when complete).
pub fn write(trials: &[Replay], path: &std::path::Path) -> Result<(), Box<dyn std::error::Error>> {
    let tmp = path.with_extension(format!("rrd.tmp{}", std::process::id()));
    let rec = RecordingStreamBuilder::new("pingpong").save(&tmp)?;
    for t in trials {
        record(&rec, t)?;
    }
    rec.flush_blocking()?;
    drop(rec);
    std::fs::rename(&tmp, path)?;
    Ok(())
}

fn record(rec: &RecordingStream, r: &Replay) -> Result<(), Box<dyn std::error::Error>> {
    let (p, trace) = (r.prefix.as_str(), r.trace);
    static_scene(rec, p, r.rig)?;
    let mut track = ArmTrack::new(r.rig);
    for f in &trace.frames {
        track.push_pose(f.t_us, f.bat.into(), f.bat_normal.into(), &f.arm);
    }
    for f in &trace.frames {
        rec.set_duration_secs("sim_time", secs(f.t_us));
        rec.log(
            format!("{p}world/ball"),
            &Points3D::new([f32s(&f.ball)])
                .with_radii([0.02])
                .with_colors([Color::from_rgb(255, 140, 0)]),
        )?;
        let n = f.bat_normal.map(|x| 0.15 * x);
        rec.log(
            format!("{p}world/bat"),
            &Arrows3D::from_vectors([f32s(&n)])
                .with_origins([f32s(&f.bat)])
                .with_colors([Color::from_rgb(200, 30, 30)]),
        )?;
        let arm: Vec<[f32; 3]> = f.arm.iter().map(f32s).collect();
        rec.log(
            format!("{p}world/arm"),
            &LineStrips3D::new([arm])
                .with_colors([Color::from_rgb(90, 90, 100)])
                .with_radii([0.005]),
        )?;
        if let Some((links, blade)) = arm_shapes(&track, f.t_us) {
            rec.log(format!("{p}world/arm_links"), &links)?;
            rec.log(format!("{p}world/bat_blade"), &blade)?;
        }
    }
    for (t_out, xyz) in &trace.estimates {
        rec.set_duration_secs("sim_time", secs(*t_out));
        rec.log(
            format!("{p}world/estimate"),
            &Points3D::new([f32s(xyz)])
                .with_radii([0.015])
                .with_colors([Color::from_rgb(40, 200, 80)]),
        )?;
    }
    for (t, i) in &trace.intents {
        rec.set_duration_secs("sim_time", secs(*t));
        rec.log(
            format!("{p}world/predicted"),
            &LineStrips3D::new([predicted_path(i)]).with_colors([Color::from_rgb(40, 200, 80)]),
        )?;
        rec.log(
            format!("{p}world/hit_point"),
            &Points3D::new([f32s(&i.hit_point)])
                .with_radii([0.025])
                .with_colors([Color::from_rgb(255, 230, 0)]),
        )?;
    }
    for c in &trace.cycles {
        rec.set_duration_secs("sim_time", secs(c.t_in_us));
        for (k, events) in c.events.iter().enumerate() {
            let pos: Vec<[f32; 2]> = events.iter().map(|e| [e.x as f32 + 0.5, e.y as f32 + 0.5]).collect();
            let col: Vec<Color> = events
                .iter()
                .map(|e| {
                    if e.on {
                        Color::from_rgb(60, 120, 255)
                    } else {
                        Color::from_rgb(255, 60, 60)
                    }
                })
                .collect();
            rec.log(
                format!("{p}camera{k}/events"),
                &Points2D::new(pos).with_colors(col).with_radii([0.5]),
            )?;
            if let Some(Some(b)) = c.boxes.get(k) {
                rec.log(
                    format!("{p}camera{k}/box"),
                    &box2d(b).with_colors([Color::from_rgb(40, 200, 80)]),
                )?;
            }
            if let Some(dropped) = c.self_filtered.get(k) {
                let pos: Vec<[f32; 2]> = dropped.iter().map(|e| [e.x as f32 + 0.5, e.y as f32 + 0.5]).collect();
                rec.log(
                    format!("{p}camera{k}/self_filtered"),
                    &Points2D::new(pos)
                        .with_colors([Color::from_rgb(140, 140, 140)])
                        .with_radii([0.5]),
                )?;
            }
            if let Some(Some(b)) = c.true_boxes.get(k) {
                rec.log(
                    format!("{p}camera{k}/true_box"),
                    &box2d(b).with_colors([Color::from_rgb(255, 140, 0)]),
                )?;
            }
        }
        rec.set_duration_secs("sim_time", secs(c.t_out_us));
        rec.log(
            format!("{p}timeline/latency_ms"),
            &Scalars::single((c.t_out_us - c.t_in_us) as f64 * 1e-3),
        )?;
    }
    for (t_out, at_capture, at_publish) in &trace.estimate_errors {
        rec.set_duration_secs("sim_time", secs(*t_out));
        rec.log(
            format!("{p}timeline/estimate_error_m/capture"),
            &Scalars::single(*at_capture),
        )?;
        rec.log(
            format!("{p}timeline/estimate_error_m/published"),
            &Scalars::single(*at_publish),
        )?;
    }
    for (t, held) in &trace.policy_ticks {
        rec.set_duration_secs("sim_time", secs(*t));
        rec.log(format!("{p}timeline/policy_tick"), &Scalars::single(1.0))?;
        // the age of the estimate the policy acted on (ms since its capture): latency made visible
        if let Some((t_in, _)) = held {
            rec.log(
                format!("{p}timeline/estimate_age_ms"),
                &Scalars::single((t - t_in) as f64 * 1e-3),
            )?;
        }
    }
    for t in &trace.latches {
        rec.set_duration_secs("sim_time", secs(*t));
        rec.log(format!("{p}timeline/command_latch"), &Scalars::single(1.0))?;
    }
    let end = trace.frames.last().map_or(0, |f| f.t_us);
    rec.set_duration_secs("sim_time", secs(end));
    let o = r.record;
    let text = format!(
        "trial {}: {} after {:.3} s{}",
        o.trial,
        o.outcome.as_str(),
        o.duration_s,
        o.est_error_at_contact_m.map_or(String::new(), |e| format!(
            ", estimate {:.1} mm off at contact",
            1e3 * e
        ))
    );
    rec.log(format!("{p}timeline/outcome"), &TextLog::new(text))?;
    Ok(())
}
