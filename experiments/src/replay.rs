//! rerun replays of trials. Per trial, under its prefix (none for a single trial,
//! `trialK/` for several, `PRESET/trialK/` from `reproduce`), on a `sim_time` timeline:
//!
//! - `world/`: the table, net, its posts and cameras (static); the true ball, the bat (an arrow
//!   along its face normal, and its blade as the cameras draw it) and the arm (base, joint
//!   origins, bat centre, and its links as the cameras draw them: the skeleton's segments as
//!   capsules) every physics step; the published 3D estimates; the policy's predicted ball
//!   path and planned hit point each time its plan changes;
//! - `cameraK/`: the events of every sampling window (blue ON, red OFF), the tracker's box and
//!   the true ball's box, the events the self-filter dropped since the last cycle (grey), and
//!   its mask at the sampling instant (the outlines of the robot's model as the calibration
//!   sees it: each link's two end disks grown by the margin and their outer tangents, the
//!   blade's rim);
//! - `timeline/`: the perception latency per cycle, the estimate's error at capture and at
//!   publication, the policy ticks and the age of the estimate held at each, the command latches,
//!   and the outcome as a text log.

use crate::trial::scene::ArmTrack;
use crate::trial::{Calibration, Rig};
use crate::trial::{Trace, TrialRecord};
use control::ballistics;
use nalgebra::{UnitQuaternion, Vector3};
use perception::BBox;
use perception::BodyPart;
use rerun::{
    Arrows3D, Boxes2D, Boxes3D, Capsules3D, Color, Cylinders3D, LineStrips2D, LineStrips3D, Points2D, Points3D,
    Quaternion, RecordingStream, RecordingStreamBuilder, Scalars, TextLog,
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

/// The self-filter's mask of `parts` in a camera, as outlines (px, through the calibrated
/// lens): per link the hull of its end disks (radius at each end's depth, grown by
/// `margin_px`), per blade its rim grown by `margin_px`.
fn mask_outlines(cal: &Calibration, parts: &[BodyPart], margin_px: f64) -> Vec<Vec<[f32; 2]>> {
    let pin = &cal.pinhole;
    // a camera-frame point (in front) to pixels through the lens
    let px = |c: Vector3<f64>| -> Option<[f32; 2]> {
        (c.z > 1e-3).then(|| {
            let (xd, yd) = cal.distortion.distort(c.x / c.z, c.y / c.z);
            [(pin.fx * xd + pin.cx) as f32, (pin.fy * yd + pin.cy) as f32]
        })
    };
    let n = 24;
    let mut out = Vec::new();
    for part in parts {
        match *part {
            BodyPart::Link { a, b, radius_m } => {
                let (ca, cb) = (pin.to_camera(&a), pin.to_camera(&b));
                if ca.z <= 1e-3 || cb.z <= 1e-3 {
                    continue;
                }
                // each end disk in the image plane through that end (margin at its depth), and
                // the hull of the two: the disks' points on the far side of the axis's normal
                let axis = Vector3::new(cb.x / cb.z - ca.x / ca.z, cb.y / cb.z - ca.y / ca.z, 0.0);
                let along = if axis.norm() > 1e-12 {
                    axis.normalize()
                } else {
                    Vector3::x()
                };
                let across = Vector3::new(-along.y, along.x, 0.0);
                let half = |c: Vector3<f64>, from: f64| -> Vec<Vector3<f64>> {
                    let r = radius_m + margin_px * c.z / pin.fx;
                    (0..=n / 2)
                        .map(|k| {
                            let phi = from + std::f64::consts::PI * k as f64 / (n / 2) as f64;
                            c + (across * phi.cos() + along * phi.sin()) * r
                        })
                        .collect()
                };
                // b's half turns from +across through +along to -across, a's back
                let ring: Vec<[f32; 2]> = half(cb, 0.0)
                    .into_iter()
                    .chain(half(ca, std::f64::consts::PI))
                    .filter_map(px)
                    .collect();
                if let Some(&first) = ring.first() {
                    out.push(ring.into_iter().chain([first]).collect());
                }
            }
            BodyPart::Blade {
                center,
                normal,
                radius_m,
            } => {
                let n_hat = normal.normalize();
                let u = n_hat.cross(&Vector3::z()).try_normalize(1e-9).unwrap_or(Vector3::x());
                let v = n_hat.cross(&u);
                let rim: Vec<[f32; 2]> = (0..n)
                    .map(|k| {
                        let phi = std::f64::consts::TAU * k as f64 / n as f64;
                        pin.to_camera(&(center + (u * phi.cos() + v * phi.sin()) * radius_m))
                    })
                    .filter_map(px)
                    .collect();
                if rim.len() < n {
                    continue; // partly behind the camera
                }
                // grown by the margin in the image: each vertex out along its normal
                let m = rim.len();
                let (cx, cy) = rim
                    .iter()
                    .fold((0.0, 0.0), |(x, y), p| (x + p[0] / m as f32, y + p[1] / m as f32));
                let grown: Vec<[f32; 2]> = (0..m)
                    .map(|i| {
                        let (prev, next) = (rim[(i + m - 1) % m], rim[(i + 1) % m]);
                        let (mut nx, mut ny) = (next[1] - prev[1], prev[0] - next[0]);
                        let len = (nx * nx + ny * ny).sqrt().max(1e-6);
                        (nx, ny) = (nx / len, ny / len);
                        if nx * (rim[i][0] - cx) + ny * (rim[i][1] - cy) < 0.0 {
                            (nx, ny) = (-nx, -ny);
                        }
                        let g = margin_px as f32;
                        [rim[i][0] + g * nx, rim[i][1] + g * ny]
                    })
                    .collect();
                out.push(grown.iter().chain(grown.first()).copied().collect());
            }
        }
    }
    out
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
    // what the cameras drew, and the robot's own model at its encoders' readings (the mask's)
    let (mut track, mut body) = (ArmTrack::new(r.rig), ArmTrack::new(r.rig));
    for f in &trace.frames {
        track.push_pose(f.t_us, f.bat.into(), f.bat_normal.into(), &f.arm);
        body.push_encoders(f.t_us, &r.rig.chain, &f.q);
    }
    let filter = r.rig.cfg.perception.self_filter.filter();
    let mut parts = Vec::new();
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
        if let Some(f) = &filter {
            parts.clear();
            body.body_at(c.t_in_us as f64, &mut parts);
            for (k, cal) in r.rig.calibrations.iter().enumerate().take(c.events.len()) {
                rec.log(
                    format!("{p}camera{k}/self_filter_mask"),
                    &LineStrips2D::new(mask_outlines(cal, &parts, f.margin_px))
                        .with_colors([Color::from_rgb(200, 200, 60)]),
                )?;
            }
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;
    use perception::Silhouette;
    use sim::optics::Distortion;
    use vocabulary::Pinhole;

    fn inside(poly: &[[f32; 2]], x: f64, y: f64) -> bool {
        let mut c = false;
        for (p, q) in poly.iter().zip(poly.iter().skip(1)) {
            let (px, py, qx, qy) = (p[0] as f64, p[1] as f64, q[0] as f64, q[1] as f64);
            if (py > y) != (qy > y) && x < px + (y - py) * (qx - px) / (qy - py) {
                c = !c;
            }
        }
        c
    }

    /// The replay's mask outlines are the self-filter's mask: over a slanted link and a blade
    /// seen obliquely, the pixels inside an outline are the pixels the filter masks, except
    /// along the outline (the outline is sampled at 24 points and the link's end disks are
    /// drawn in the image plane: measured 5 of 1,188 masked pixels disagree).
    #[test]
    fn the_mask_outlines_enclose_the_masked_pixels() {
        let pin = Pinhole::look_at(
            346,
            260,
            216.0,
            Point3::origin(),
            Point3::new(0.0, 1.0, 0.0),
            Vector3::z(),
        );
        let cal = Calibration::exact(&pin, &Distortion::none());
        let parts = [
            BodyPart::Link {
                a: Point3::new(-0.3, 1.8, -0.2),
                b: Point3::new(0.2, 2.4, 0.25),
                radius_m: 0.04,
            },
            BodyPart::Blade {
                center: Point3::new(0.35, 2.0, -0.1),
                normal: Vector3::new(0.5, 1.0, 0.3),
                radius_m: 0.076,
            },
        ];
        let margin = 1.5;
        let outlines = mask_outlines(&cal, &parts, margin);
        assert_eq!(outlines.len(), 2);
        let s = Silhouette::new(&pin, &parts, margin);
        let (mut masked, mut differ) = (0, 0);
        for y in 0..pin.height {
            for x in 0..pin.width {
                let (u, v) = (x as f64 + 0.5, y as f64 + 0.5);
                let drawn = outlines.iter().any(|o| inside(o, u, v));
                let covered = s.covers(&pin, x, y);
                masked += covered as usize;
                differ += (drawn != covered) as usize;
            }
        }
        assert!(masked > 1000, "{masked}");
        assert!((differ as f64) < 0.01 * masked as f64, "{differ} of {masked}");
    }
}
