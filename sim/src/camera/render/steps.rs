//! The step planner: each call's render steps (per object, from probes of the scene's
//! projection, on a global grid of the clock), its render instants and the ends of the ball's
//! deferred interior stretches.

use nalgebra::{UnitQuaternion, Vector3};

use super::image::StaticImage;
use crate::camera::config::EventCameraConfig;
use crate::camera::geometry::{Disk, TaperedCapsule};
use crate::camera::scene::{BatPose, SceneState};

/// A ball probe counts as in view if its disk comes within this many px of the image.
const REGION_MARGIN_PX: f64 = 2.0;
/// The render step is chosen from probes of the scene's projection this far apart (at most).
const PROBE_SPACING_US: i64 = 1000;
const MIN_PROBES: i64 = 8;
const MAX_PROBES: i64 = 4096;
/// Render steps of 1 ms and more are divisors of 1 ms times powers of 1000: a caller that
/// advances in whole milliseconds (or any multiple of the step) splits the interval exactly on
/// render instants.
const STEP_DIVISORS_OF_MS: [i64; 16] = [1, 2, 4, 5, 8, 10, 20, 25, 40, 50, 100, 125, 200, 250, 500, 1000];

/// The render step (us) for a largest allowed `h_max_us`: below 1 ms, 1 ms / n with the
/// smallest whole n that fits (at least 1 us), so a step loses at most 1 / n of what the motion
/// allows; from 1 ms on, the ladder.
pub(crate) fn grid_step_us(h_max_us: f64) -> f64 {
    if h_max_us < 1000.0 {
        1000.0 / (1000.0 / h_max_us.max(1.0)).ceil()
    } else {
        ladder_step_us(h_max_us) as f64
    }
}

/// The largest step of the ladder (divisors of 1 ms times powers of 1000) that is at most
/// `h_max_us` (and at least 1 us).
pub(crate) fn ladder_step_us(h_max_us: f64) -> i64 {
    let mut best = 1;
    let mut scale: i64 = 1;
    while (scale as f64) <= h_max_us {
        for d in STEP_DIVISORS_OF_MS {
            let h = d.saturating_mul(scale);
            if (h as f64) <= h_max_us {
                best = best.max(h);
            }
        }
        match scale.checked_mul(1000) {
            Some(s) => scale = s,
            None => break,
        }
    }
    best
}

/// Render instants over `[t0_us, t1_us]`: both ends plus every instant of the global grid of
/// `step_us` in between (multiples of a step of 1 ms or more; `k / n` of every millisecond for
/// a step of 1 ms / n). Aligning steps to the global clock (not to `t0`) makes the instants,
/// and so the events, independent of how the caller splits time, as long as the splits fall
/// on the grid (whole milliseconds always do).
pub(crate) fn render_instants_us(t0_us: i64, t1_us: i64, step_us: f64, instants: &mut Vec<f64>) {
    instants.clear();
    instants.push(t0_us as f64);
    if step_us >= 1000.0 {
        let step = step_us as i64;
        let mut t = (t0_us.div_euclid(step) + 1) * step;
        while t < t1_us {
            instants.push(t as f64);
            t += step;
        }
    } else {
        let n = (1000.0 / step_us).round() as i64;
        // grid instant j is (j div n) ms + (j mod n) / n ms
        let at = |j: i64| (j.div_euclid(n) * 1000) as f64 + (j.rem_euclid(n) * 1000) as f64 / n as f64;
        let mut j = (t0_us * n).div_euclid(1000);
        while at(j) <= t0_us as f64 {
            j += 1;
        }
        while at(j) < t1_us as f64 {
            instants.push(at(j));
            j += 1;
        }
    }
    instants.push(t1_us as f64);
}

/// A call's render steps (us): the ball's and the arm's (each moves at most `max_step_px` per
/// step), and the longest allowed stretch between renders of the ball's smooth interior.
pub(crate) struct Steps {
    pub(crate) ball_us: f64,
    /// The ball's own pass's step: `ball_us`, or coarser under the fast pixel model, and the
    /// motion (px) it was planned for.
    pub(crate) ball_pass_us: f64,
    pub(crate) ball_pass_px: f64,
    pub(crate) arm_us: f64,
    pub(crate) interior_max_us: f64,
}

/// Which of a pass's render `instants` (on the grid of `step_us`) end a stretch of at most
/// `max_us`: every k-th instant of the grid counted from each whole millisecond, k the most
/// steps that fit, and the call's last instant. Whole milliseconds always end one, so a call
/// split there keeps its stretches. All instants when no stretch of two steps fits.
pub(crate) fn stretch_ends(instants: &[f64], step_us: f64, max_us: f64, out: &mut Vec<bool>) {
    out.clear();
    out.resize(instants.len(), true);
    let k = (max_us / step_us * (1.0 + 1e-9)).floor();
    if step_us >= 1000.0 || !(k >= 2.0) || instants.len() < 3 {
        return;
    }
    let (k, n) = (k.min(1e6) as i64, (1000.0 / step_us).round() as i64);
    for (t, end) in instants[1..instants.len() - 1].iter().zip(&mut out[1..]) {
        // the instant's index within its millisecond
        let r = ((t - (t / 1000.0).floor() * 1000.0) * n as f64 / 1000.0).round() as i64;
        *end = r.rem_euclid(n) % k == 0;
    }
}

/// The projections of one step probe (see [`StaticImage::render_steps_from`]).
#[derive(Clone)]
pub(crate) struct Probe {
    pub(crate) t_us: f64,
    pub(crate) state: SceneState,
    pub(crate) disk: Option<Disk>,
    pub(crate) rim: Option<[(f64, f64); 8]>,
    pub(crate) links: Vec<Option<TaperedCapsule>>,
}

impl StaticImage {
    /// The projections a step probe compares with the previous probe's.
    pub(crate) fn probe(&self, state: SceneState, t_us: f64, ball_radius: f64) -> Probe {
        let links = state.arm.links().map(|c| self.link_image(c)).collect();
        Probe {
            t_us,
            state,
            disk: self.disk_at(&state.ball_center, ball_radius),
            rim: state.bat.and_then(|b| self.bat_rim_points(&b)),
            links,
        }
    }

    /// The render steps (us) of the ball and of the bat: the largest allowed steps over which
    /// the projected ball's centre and radius and its logo's surface (spin angle times the
    /// projected radius), resp. the bat's rim, move at most `max_step_px`, judged from probes
    /// of the interval, the first (at `t0`) given (`max_step_px` and `interior_step_px` from
    /// `config`); motion outside the image is ignored (it
    /// cannot produce events). Also returns the last probe (at `t1`).
    pub(crate) fn render_steps_from(
        &self,
        config: &EventCameraConfig,
        t0_us: i64,
        t1_us: i64,
        ball_radius: f64,
        scene: &(dyn Fn(f64) -> SceneState + Sync),
        first: Probe,
    ) -> (Steps, Probe) {
        let span_us = t1_us - t0_us;
        let n_probes = (span_us / PROBE_SPACING_US).clamp(MIN_PROBES, MAX_PROBES);
        let (mut ball_rate, mut disk_rate, mut arm_rate): (f64, f64, f64) = (0.0, 0.0, 0.0); // px per us
        let mut r_max: f64 = 0.0;
        let mut previous = first;
        for i in 1..=n_probes {
            let t_us = t0_us as f64 + span_us as f64 * i as f64 / n_probes as f64;
            let next = self.probe(scene(t_us), t_us, ball_radius);
            let (p, q) = (&previous, &next);
            let dt = q.t_us - p.t_us;
            if let (Some(dp), Some(d)) = (p.disk, q.disk)
                && self.disks_in_view(&[dp, d])
            {
                let disk = dp.motion_px(&d);
                let motion = disk
                    + self.logo_motion_px(
                        &p.state.ball_orientation,
                        &q.state.ball_orientation,
                        d.r_px.max(dp.r_px),
                    );
                ball_rate = ball_rate.max(motion / dt);
                disk_rate = disk_rate.max(disk / dt);
                r_max = r_max.max(d.r_px.max(dp.r_px));
            }
            if let (Some(rp), Some(r)) = (&p.rim, &q.rim)
                && let Some(m) = self.bat_rim_motion_px(rp, r)
            {
                arm_rate = arm_rate.max(m / dt);
            }
            for (a, b) in p.links.iter().zip(&q.links) {
                if let (Some(a), Some(b)) = (a, b)
                    && self.disks_in_view(&[a.a, a.b, b.a, b.b])
                {
                    arm_rate = arm_rate.max(a.a.motion_px(&b.a).max(a.b.motion_px(&b.b)) / dt);
                }
            }
            previous = next;
        }
        let h_max = |px: f64, rate: f64| if rate > 0.0 { px / rate } else { f64::INFINITY };
        let step = |rate: f64| grid_step_us(h_max(config.max_step_px, rate).min(span_us as f64));
        (
            Steps {
                ball_us: step(ball_rate),
                ball_pass_us: grid_step_us(h_max(config.ball_pass_step_for_px(r_max), ball_rate).min(span_us as f64)),
                ball_pass_px: config.ball_pass_step_for_px(r_max),
                arm_us: step(arm_rate),
                interior_max_us: h_max(config.interior_stretch_px(), disk_rate),
            },
            previous,
        )
    }

    /// How far (px) the logo's edge can move on the image between two orientations of a ball of
    /// `r_px`: only the logo changes with the spin (the shading does not turn with the ball).
    /// A rotation by `theta` about the body axis `k` moves a surface point at angle `psi` from
    /// `k` by `theta sin(psi)` radii; the edge (with its 1 px anti-aliasing ramp) lies within
    /// `rho + 0.5 / r_px` of the logo's axis `a`, so `psi` is at most `angle(k, a) + rho + ...`
    /// (a logo centred on the spin axis barely moves).
    fn logo_motion_px(&self, qa: &UnitQuaternion<f64>, qb: &UnitQuaternion<f64>, r_px: f64) -> f64 {
        let Some(logo) = &self.scene.logo else { return 0.0 };
        let Some((k, theta)) = (qa.inverse() * qb).axis_angle() else {
            return 0.0;
        };
        let Some(a) = logo.axis.try_normalize(1e-12) else {
            return theta * r_px;
        };
        let off_axis = k.angle(&a);
        let psi = off_axis.min(std::f64::consts::PI - off_axis) + logo.angular_radius_rad + 0.5 / r_px.max(1e-9);
        theta * r_px * psi.min(std::f64::consts::FRAC_PI_2).sin()
    }

    /// 8 points of the bat's rim on the image (`None` if one does not project).
    fn bat_rim_points(&self, p: &BatPose) -> Option<[(f64, f64); 8]> {
        let n = p.normal.try_normalize(1e-12)?;
        let helper = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let e1 = n.cross(&helper).normalize();
        let e2 = n.cross(&e1);
        let mut rim = [(0.0, 0.0); 8];
        for (k, r) in rim.iter_mut().enumerate() {
            let ang = std::f64::consts::FRAC_PI_4 * k as f64;
            *r = self.project(&(p.center + (e1 * ang.cos() + e2 * ang.sin()) * p.radius_m))?;
        }
        Some(rim)
    }

    /// The largest image motion (px) of the bat's rim points between two poses, if either is
    /// (partly) in view.
    fn bat_rim_motion_px(&self, ra: &[(f64, f64); 8], rb: &[(f64, f64); 8]) -> Option<f64> {
        let (w, h) = (self.pinhole.width as f64, self.pinhole.height as f64);
        let in_view = |r: &[(f64, f64)]| {
            let (x0, x1) = r.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.0), hi.max(p.0))
            });
            let (y0, y1) = r.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.1), hi.max(p.1))
            });
            x1 >= 0.0 && y1 >= 0.0 && x0 < w && y0 < h
        };
        if !in_view(ra) && !in_view(rb) {
            return None;
        }
        Some(
            ra.iter()
                .zip(rb)
                .map(|(p, q)| (p.0 - q.0).hypot(p.1 - q.1))
                .fold(0.0, f64::max),
        )
    }

    /// Whether any pixel lies within `REGION_MARGIN_PX` of any of `disks`' bounding squares.
    fn disks_in_view(&self, disks: &[Disk]) -> bool {
        let (w, h) = (self.pinhole.width as f64, self.pinhole.height as f64);
        let lo_u = disks.iter().map(|d| d.u - d.r_px).fold(f64::INFINITY, f64::min) - REGION_MARGIN_PX;
        let hi_u = disks.iter().map(|d| d.u + d.r_px).fold(f64::NEG_INFINITY, f64::max) + REGION_MARGIN_PX;
        let lo_v = disks.iter().map(|d| d.v - d.r_px).fold(f64::INFINITY, f64::min) - REGION_MARGIN_PX;
        let hi_v = disks.iter().map(|d| d.v + d.r_px).fold(f64::NEG_INFINITY, f64::max) + REGION_MARGIN_PX;
        !(disks.is_empty() || hi_u < 0.0 || hi_v < 0.0 || lo_u >= w || lo_v >= h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ball's stretches end on every k-th instant of the grid from each whole millisecond:
    /// on 1 ms / 12 with stretches of at most 300 us, every third (250 us) and a call split at
    /// a whole ms keeps them; on 1 ms / 7 with at most 400 us, every second, the millisecond
    /// ending a shorter one and the call's last instant (off the grid) one more; none below
    /// two steps.
    #[test]
    fn stretch_ends_fall_on_a_global_grid() {
        let ends_at = |instants: &[f64], ends: &[bool]| -> Vec<f64> {
            instants
                .iter()
                .zip(ends)
                .skip(1)
                .filter(|&(_, &e)| e)
                .map(|(&t, _)| t)
                .collect()
        };
        let step = 1000.0 / 12.0;
        let (mut instants, mut ends) = (Vec::new(), Vec::new());
        render_instants_us(1000, 3000, step, &mut instants);
        stretch_ends(&instants, step, 300.0, &mut ends);
        let at = ends_at(&instants, &ends);
        assert_eq!(at.len(), 8);
        for (t, want) in at
            .iter()
            .zip([1250.0, 1500.0, 1750.0, 2000.0, 2250.0, 2500.0, 2750.0, 3000.0])
        {
            assert!((t - want).abs() < 1e-9, "{t} vs {want}");
        }
        let (mut b, mut eb) = (Vec::new(), Vec::new());
        render_instants_us(2000, 3000, step, &mut b);
        stretch_ends(&b, step, 300.0, &mut eb);
        assert_eq!(eb[1..], ends[13..]);
        let step = 1000.0 / 7.0;
        render_instants_us(0, 1100, step, &mut instants);
        stretch_ends(&instants, step, 400.0, &mut ends);
        let at = ends_at(&instants, &ends);
        assert_eq!(at.len(), 5);
        for (t, want) in at.iter().zip([2.0 * step, 4.0 * step, 6.0 * step, 1000.0, 1100.0]) {
            assert!((t - want).abs() < 1e-9, "{t} vs {want}");
        }
        stretch_ends(&instants, step, 1.9 * step, &mut ends);
        assert!(ends.iter().all(|&e| e));
    }
}
