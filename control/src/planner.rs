//! `planner-kf` / `planner`: predict where the ball crosses the hitting plane, choose the bat normal and
//! speed that send it to a landing target, solve IK, and drive the arm there with Ruckig.
//!
//! `planner-kf` fits the estimates at their capture times (latency compensated); `planner`
//! takes each estimate as current when it arrives (the naive baseline).
//!
//! Hit geometry (mirror law, docs/reference.md §4): with bat normal n and bat velocity s n,
//! v_out = v_in + (1 + e) (s - n.v_in) n, so for a desired v_out:
//! n = (v_out - v_in) / |v_out - v_in| and s = |v_out - v_in| / (1 + e) + n.v_in.

use crate::ballistics::{self, Ball};
use crate::estimator::{BallEstimator, Stamp};
use crate::ik::{self, Limits};
use crate::kinematics::Chain;
use crate::policy::{ArmState, Intent, JointCommand, Policy};
use crate::trajectory::{JointTrajectory, Sample, TrajectoryLimits};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use vocabulary::Estimate;

const BALL_RADIUS: f64 = 0.02;
/// Half the thickness of the blade with its rubbers (robots/rm65_bat.urdf).
const BLADE_HALF_THICKNESS: f64 = 0.006;
/// Offsets of the candidate hitting planes from `hit_plane_y`, in the order they are tried (m).
const HIT_PLANE_OFFSETS_M: [f64; 5] = [0.0, -0.1, 0.1, -0.2, -0.3];
/// The blade's radius (robots/rm65_bat.urdf).
const BLADE_RADIUS: f64 = 0.076;

/// Parameters of the planner.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerConfig {
    /// The plane y = hit_plane_y where the bat meets the ball (m, table frame).
    pub hit_plane_y: f64,
    /// Landing target on the opponent's half (x, y).
    pub target_xy: [f64; 2],
    /// Flight time of the return to the target (s).
    pub return_flight_s: f64,
    /// The bat restitution the planner assumes.
    pub bat_restitution: f64,
    /// Where the bat waits (centre), normal toward +y.
    pub ready_xyz: [f64; 3],
    /// Joint acceleration and jerk limits for trajectories (rad/s^2, rad/s^3).
    pub max_acceleration: f64,
    pub max_jerk: f64,
    /// Replan no more often than this (us): the command period.
    pub replan_period_us: i64,
    /// Estimates of the current flight the first swing waits for.
    pub commit_estimates: usize,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            hit_plane_y: -1.50,
            target_xy: [0.0, 0.75],
            return_flight_s: 0.55,
            bat_restitution: 0.85,
            ready_xyz: [0.0, -1.50, 0.25],
            max_acceleration: 25.0,
            max_jerk: 500.0,
            replan_period_us: 5_000,
            commit_estimates: 3,
        }
    }
}

impl PlannerConfig {
    /// Checks every parameter against its allowed range (fields named relative to this struct).
    pub fn validate(&self) -> Result<(), vocabulary::FieldError> {
        let chk = vocabulary::check_range;
        chk("hit_plane_y", self.hit_plane_y, -2.5, -1.0)?;
        chk("target_xy[0]", self.target_xy[0], -0.76, 0.76)?;
        chk("target_xy[1]", self.target_xy[1], 0.05, 1.37)?;
        chk("return_flight_s", self.return_flight_s, 0.2, 2.0)?;
        chk("bat_restitution", self.bat_restitution, 0.3, 1.0)?;
        chk("max_acceleration", self.max_acceleration, 0.1, 1000.0)?;
        chk("max_jerk", self.max_jerk, 1.0, 100000.0)?;
        chk("replan_period_us", self.replan_period_us as f64, 500.0, 100000.0)?;
        chk("commit_estimates", self.commit_estimates as f64, 2.0, 20.0)
    }
}

/// A planned hit: when, and the joint state the arm must be in then.
#[derive(Clone, Debug)]
pub struct HitPlan {
    pub t_hit_us: i64,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    /// The predicted ball at the hit, the outgoing velocity aimed for, and the bat's
    /// normal and velocity that produce it.
    pub ball: Ball,
    pub v_out: Vector3<f64>,
    pub normal: Vector3<f64>,
    pub bat_v: Vector3<f64>,
}

/// The mirror law of the module doc: the ball leaving a bat face with normal `n` moving at
/// speed `s` along it.
fn rebound(v_in: &Vector3<f64>, n: &Vector3<f64>, s: f64, e: f64) -> Vector3<f64> {
    v_in + (1.0 + e) * (s - n.dot(v_in)) * n
}

/// The face normal that lands the ball at `target` when the bat moves at speed `s` along it:
/// v_out = v_in + (1 + e) (s - n.v_in) n, solved by Newton on the normal's two tilts.
fn normal_for_speed(
    p: &Vector3<f64>,
    v_in: &Vector3<f64>,
    s: f64,
    e: f64,
    target: &Vector3<f64>,
    n0: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    let normal = |a: f64, b: f64| Vector3::new(a, 1.0, b).normalize();
    let miss = |a: f64, b: f64| -> Option<(f64, f64)> {
        let n = normal(a, b);
        let v_out = rebound(v_in, &n, s, e);
        let l = ballistics::landing(p, &v_out)?;
        Some((l.x - target.x, l.y - target.y))
    };
    let (mut a, mut b) = (n0.x / n0.y, n0.z / n0.y);
    let h = 1e-4;
    for _ in 0..10 {
        let (fx, fy) = miss(a, b)?;
        if fx.abs() < 0.01 && fy.abs() < 0.01 {
            return Some(normal(a, b));
        }
        let (ax, ay) = miss(a + h, b)?;
        let (bx, by) = miss(a, b + h)?;
        let (j11, j21, j12, j22) = ((ax - fx) / h, (ay - fy) / h, (bx - fx) / h, (by - fy) / h);
        let det = j11 * j22 - j12 * j21;
        if det.abs() < 1e-12 {
            return None;
        }
        a -= ((j22 * fx - j12 * fy) / det).clamp(-0.2, 0.2);
        b -= ((-j21 * fx + j11 * fy) / det).clamp(-0.2, 0.2);
    }
    None
}

pub struct Planner {
    cfg: PlannerConfig,
    chain: Chain,
    limits: Limits,
    traj_limits: TrajectoryLimits,
    ready_q: Vec<f64>,
    estimator: BallEstimator,
    plan: Option<HitPlan>,
    plan_dirty: bool,
    traj: Option<JointTrajectory>,
    last_replan_us: i64,
    swung: bool,
    estimate_pending: bool,
    last_hit_plan_us: i64,
    /// Count of hit plans whose target pose was out of reach.
    pub unreachable: u32,
    /// A correction applied to every hit it plans (zero: none).
    offset: PlanOffset,
}

/// A correction of the planner's hits (a residual policy's action): the hit time shifted,
/// the hit point moved, the face tilted up about the table's x axis, the bat speed changed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlanOffset {
    pub dt_us: i64,
    pub position_m: [f64; 3],
    pub tilt_rad: f64,
    pub speed_m_s: f64,
}

/// The ready pose is out of the arm's reach from the IK seed: by how much.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "ready_xyz = {ready_xyz:?} is out of the arm's reach from the seed q (misses by {position_error_m:.3} m, {normal_error_deg:.1} deg)"
)]
pub struct ReadyPoseError {
    pub ready_xyz: [f64; 3],
    pub position_error_m: f64,
    pub normal_error_deg: f64,
}

impl Planner {
    /// The joint positions of the ready pose (bat centre at `ready_xyz`, normal +y), by IK
    /// from `q_seed`; the error says by how much it is out of reach.
    pub fn ready_pose(
        cfg: &PlannerConfig,
        chain: &Chain,
        limits: &Limits,
        q_seed: &[f64],
    ) -> Result<Vec<f64>, ReadyPoseError> {
        let r = Vector3::from(cfg.ready_xyz);
        ik::solve_pose(chain, limits, q_seed, q_seed, &r, &Vector3::y()).map_err(|(_, e)| ReadyPoseError {
            ready_xyz: cfg.ready_xyz,
            position_error_m: e.position_error_m,
            normal_error_deg: e.normal_error_rad.to_degrees(),
        })
    }

    /// A planner waiting at `ready_q` (see [`Planner::ready_pose`]); `stamp` chooses the
    /// latency-compensating estimator (`planner-kf`) or the naive one (`planner`).
    pub fn new(cfg: PlannerConfig, chain: Chain, limits: Limits, ready_q: Vec<f64>, stamp: Stamp) -> Self {
        let n = chain.dof();
        // per joint, the configured acceleration capped by what its rated torque gives at
        // the ready pose (gravity held)
        let torque_limited = chain.torque_limited_acceleration(&ready_q, &limits.effort);
        let traj_limits = TrajectoryLimits {
            lower: limits.lower.clone(),
            upper: limits.upper.clone(),
            velocity: limits.velocity.clone(),
            acceleration: torque_limited.iter().map(|a| a.min(cfg.max_acceleration)).collect(),
            jerk: vec![cfg.max_jerk; n],
        };
        Self {
            cfg,
            chain,
            limits,
            traj_limits,
            ready_q,
            estimator: BallEstimator::new(stamp),
            plan: None,
            plan_dirty: false,
            traj: None,
            last_replan_us: i64::MIN / 2,
            swung: false,
            estimate_pending: false,
            last_hit_plan_us: i64::MIN / 2,
            unreachable: 0,
            offset: PlanOffset::default(),
        }
    }

    /// The correction every later hit plan gets (the plans made so far keep theirs).
    pub fn set_offset(&mut self, offset: PlanOffset) {
        self.offset = offset;
    }

    pub fn ready_q(&self) -> &[f64] {
        &self.ready_q
    }
    pub fn trajectory_limits(&self) -> &TrajectoryLimits {
        &self.traj_limits
    }
    pub fn plan(&self) -> Option<&HitPlan> {
        self.plan.as_ref()
    }

    /// Predicts where the ball crosses the hitting plane (or a candidate plane near it, if the
    /// arm cannot reach it there) and solves the hit.
    fn plan_hit(&mut self) -> Option<HitPlan> {
        // The first swing waits for a least-squares fit: a velocity from the first two
        // estimates can be wrong by decimetres at the hitting plane, and an arm already moving
        // is slow to turn.
        if self.traj.is_none() && self.estimator.measurements() < self.cfg.commit_estimates {
            return None;
        }
        let fit = self.estimator.fit()?;
        if fit.v.y >= -0.5 || fit.p.y <= self.cfg.hit_plane_y + HIT_PLANE_OFFSETS_M.iter().copied().fold(0.0, f64::min)
        {
            return None; // not coming toward the robot, or past every candidate plane
        }
        // Candidate hits: the crossing of the hitting plane, then of planes farther from the
        // table and nearer it (never over it): the first reachable one is planned.
        let mut closest = None;
        for dy in HIT_PLANE_OFFSETS_M {
            let y_hit = self.cfg.hit_plane_y + dy;
            if y_hit > -ballistics::HALF_L - 0.03 {
                continue;
            }
            let Some(at) = ballistics::fly_until(&fit, 1e-3, 1.5, |b| b.p.y - y_hit) else {
                continue;
            };
            match self.solve_hit(at) {
                Some(Ok(plan)) => return Some(plan),
                Some(Err(plan)) => {
                    closest.get_or_insert(plan);
                }
                None => {}
            }
        }
        // none in reach: the nominal plane's closest pose still swings (the record counts it)
        self.unreachable += 1;
        closest
    }

    /// The hit of the ball `at` (its predicted state where it is to be hit): the outgoing
    /// velocity aimed at the target, the face normal and swing speed, the pose and the joint
    /// velocities. Err if the pose is out of reach (holding the closest pose), None if no
    /// return reaches the target.
    fn solve_hit(&self, at: Ball) -> Option<Result<HitPlan, HitPlan>> {
        let target = Vector3::new(self.cfg.target_xy[0], self.cfg.target_xy[1], 0.02);
        // Warm starts from the previous plan: consecutive plans differ by little.
        let prev = self.plan.as_ref();
        let v_out = ballistics::aim(&at.p, &target, self.cfg.return_flight_s, prev.map(|p| p.v_out))?;
        let e = self.cfg.bat_restitution;
        let dv = v_out - at.v;
        let mut n = dv.normalize();
        let mut s = dv.norm() / (1.0 + e) + n.dot(&at.v);
        // a residual's correction (none by default: then these lines change nothing)
        let off = self.offset;
        if off.tilt_rad != 0.0 {
            n = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), off.tilt_rad) * n;
        }
        s += off.speed_m_s;
        let p_hit = at.p + Vector3::from(off.position_m);
        // IK from the ready pose each time: a warm start from an earlier, noisier plan can
        // leave the solver on a worse branch.
        let mut pose = self.hit_pose(&self.ready_q, &p_hit, &n);
        // The arm's joint speeds cap the bat's: if the swing needs more than the arm can give
        // at the hit pose (with 20 % to spare for timing), re-aim the face for the speed it has.
        // (the LP only where the swing may need more: a closed-form lower bound on the top
        // speed clears most hits, with room for the LP's tolerance)
        let s_max = {
            let q_hit = pose.as_ref().unwrap_or_else(|q| q);
            let clear = s <= 0.8 * 0.999 * ik::max_speed_lower_bound(&self.chain, &self.limits, q_hit, &n);
            (!clear).then(|| 0.8 * ik::max_speed(&self.chain, &self.limits, q_hit, &n))
        };
        if let Some(s_max) = s_max
            && s > s_max
        {
            s = s_max;
            if let Some(n2) = normal_for_speed(&at.p, &at.v, s, e, &target, &prev.map_or(n, |p| p.normal)) {
                n = n2;
                pose = self.hit_pose(pose.as_ref().unwrap_or_else(|q| q), &p_hit, &n);
            }
        }
        let reachable = pose.is_ok();
        let q = pose.unwrap_or_else(|q| q);
        let qd = ik::solve_velocity(&self.chain, &self.limits, &q, &(s * n)).unwrap_or_else(|| vec![0.0; q.len()]);
        let plan = HitPlan {
            t_hit_us: (at.t * 1e6).round() as i64 + off.dt_us,
            q,
            qd,
            ball: at,
            v_out,
            normal: n,
            bat_v: s * n,
        };
        Some(if reachable { Ok(plan) } else { Err(plan) })
    }

    /// The joint positions putting the blade against the ball at `p` with normal `n`: its
    /// centre sits one ball radius plus half the blade behind the ball's centre. Err holds the
    /// closest pose when out of reach.
    fn hit_pose(&self, start: &[f64], p: &Vector3<f64>, n: &Vector3<f64>) -> Result<Vec<f64>, Vec<f64>> {
        let bat_p = p - (BALL_RADIUS + BLADE_HALF_THICKNESS) * n;
        ik::solve_pose_qp(&self.chain, &self.limits, start, &self.ready_q, &bat_p, n).map_err(|(q, _)| q)
    }

    /// The trajectory to follow toward `plan`, or None to keep the current one. A new swing
    /// that arrives on time (2 ms slack) always replaces it; a late one only if it promises
    /// the better return (see [`Planner::return_miss`]): an early, wrong plan must not hold
    /// the arm once better estimates arrive, but a swing that still meets the ball beats a
    /// late one caught mid-acceleration.
    fn swing(&self, now_us: i64, from: &Sample, plan: &HitPlan) -> Option<JointTrajectory> {
        let min_s = (plan.t_hit_us - now_us) as f64 * 1e-6;
        let new = JointTrajectory::plan(now_us, from, &plan.q, &plan.qd, &self.traj_limits, min_s).ok()?;
        if new.end_us() <= plan.t_hit_us + 2_000 {
            return Some(new);
        }
        match self.traj.as_ref().filter(|t| t.end_us() > now_us) {
            Some(old) if self.return_miss(old, plan) <= self.return_miss(&new, plan) => None,
            _ => Some(new),
        }
    }

    /// How far from the landing target the ball of `plan` returns if the arm follows `traj`:
    /// the bat's pose and velocity at the planned hit time, the mirror law of the module doc
    /// with the bat's velocity along its normal, and the flight with drag. Off the blade, or
    /// landing off the opponent's half, counts as 10 m plus the distance.
    fn return_miss(&self, traj: &JointTrajectory, plan: &HitPlan) -> f64 {
        let s = traj.at(plan.t_hit_us);
        let (tip, j) = self.chain.jacobian(&s.q);
        let n = tip.rotation * ik::TIP_NORMAL;
        let bat_v = j.fixed_rows::<3>(0) * nalgebra::DVector::from_column_slice(&s.qd);
        let off = plan.ball.p - tip.translation.vector;
        let off_face = (off - off.dot(&n) * n).norm();
        let v_in = plan.ball.v;
        let v_out = rebound(&v_in, &n, bat_v.dot(&n), self.cfg.bat_restitution);
        let target = Vector3::new(self.cfg.target_xy[0], self.cfg.target_xy[1], 0.0);
        let Some(l) = ballistics::landing(&plan.ball.p, &v_out) else {
            return f64::INFINITY;
        };
        let miss = ((l - target).xy()).norm();
        let on_half = l.x.abs() <= ballistics::HALF_W && l.y > 0.0 && l.y <= ballistics::HALF_L;
        if off_face > BLADE_RADIUS || !on_half {
            10.0 + miss
        } else {
            miss
        }
    }

    fn current_sample(&self, now_us: i64, arm: &ArmState) -> Sample {
        Sample::from_trajectory_or_rest(self.traj.as_ref(), now_us, arm.q)
    }
}

impl Policy for Planner {
    fn name(&self) -> &'static str {
        match self.estimator.stamp {
            Stamp::Capture => "planner-kf",
            Stamp::Arrival => "planner",
        }
    }

    fn unreachable_plans(&self) -> u32 {
        self.unreachable
    }

    fn intent(&self) -> Option<Intent> {
        let plan = self.plan.as_ref()?;
        Some(Intent {
            from: self.estimator.fit()?,
            t_hit_us: plan.t_hit_us,
            hit_point: plan.ball.p.into(),
        })
    }

    fn tick(&mut self, now_us: i64, estimate: Option<&Estimate>, arm: &ArmState) -> Option<JointCommand> {
        if let Some(e) = estimate {
            let fresh = !self.swung && self.estimator.update(e);
            if fresh {
                self.estimate_pending = true;
            }
        }
        // Replan the hit at most once per command period, on the newest estimates.
        if self.estimate_pending && now_us - self.last_hit_plan_us >= self.cfg.replan_period_us {
            self.estimate_pending = false;
            self.last_hit_plan_us = now_us;
            {
                let plan = self.plan_hit();
                if plan.is_some() {
                    self.plan = plan;
                    self.plan_dirty = true;
                }
            }
        }
        let due = now_us - self.last_replan_us >= self.cfg.replan_period_us;
        if let Some(plan) = self.plan.clone() {
            if now_us >= plan.t_hit_us {
                // Swing done: return to the ready pose.
                let from = self.current_sample(now_us, arm);
                let back = JointTrajectory::plan(
                    now_us,
                    &from,
                    &self.ready_q,
                    &vec![0.0; self.ready_q.len()],
                    &self.traj_limits,
                    0.0,
                );
                self.traj = back.ok();
                self.plan = None;
                self.swung = true;
                self.last_replan_us = now_us;
            } else if self.plan_dirty && due {
                let from = self.current_sample(now_us, arm);
                if let Some(t) = self.swing(now_us, &from, &plan) {
                    self.traj = Some(t);
                }
                self.plan_dirty = false;
                self.last_replan_us = now_us;
            }
        }
        let s = self.current_sample(now_us, arm);
        let (q, qd) = if self.traj.is_some() {
            (s.q, s.qd)
        } else {
            (self.ready_q.clone(), vec![0.0; self.ready_q.len()])
        };
        Some(JointCommand { t_us: now_us, q, qd })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    /// The RM65-class arm as experiments/configs/default.toml places it.
    fn planner() -> Planner {
        planner_of(include_str!("../../robots/rm65_bat.urdf"))
    }

    fn planner_of(urdf: &str) -> Planner {
        let robot = urdf_rs::read_from_string(urdf).unwrap();
        let base = Isometry3::from_parts(
            Translation3::new(0.0, -1.90, 0.30),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 90f64.to_radians()),
        );
        let chain = Chain::from_urdf(&robot, "bat", base).unwrap();
        let limits = ik::limits_of(&robot);
        let cfg = PlannerConfig::default();
        let ready = Planner::ready_pose(&cfg, &chain, &limits, &[0.0, 0.5, 1.5, 0.0, -1.0, 0.0]).unwrap();
        Planner::new(cfg, chain, limits, ready, Stamp::Capture)
    }

    /// Runs the planner on a flight measured every 18 ms (capture to arrival 18 ms), its
    /// first `wrong` estimates drifting sideways at `drift` m/s, the arm following the
    /// commands exactly. Returns how far from the blade's centre, in the face's plane, the
    /// final plan's ball meets the swing at the planned hit time.
    fn off_centre(wrong: usize, drift: f64) -> f64 {
        let mut p = planner();
        let mut truth = Ball {
            t: 0.2,
            p: Vector3::new(0.08, 0.3, 0.3),
            v: Vector3::new(0.0, -5.5, -1.0),
        };
        let mut q = p.ready_q().to_vec();
        let (mut latest, mut k, mut last) = (None, 0, None);
        for tick in 0..1600 {
            let now = tick * 500;
            let t_in = 200_000 + k * 18_000;
            if now >= t_in + 18_000 {
                truth = ballistics::fly_to(&truth, t_in as f64 * 1e-6, 1e-4).0;
                let side = if (k as usize) < wrong {
                    drift * (t_in - 200_000) as f64 * 1e-6
                } else {
                    0.0
                };
                latest = Some(Estimate {
                    t_in_us: t_in,
                    t_out_us: t_in + 18_000,
                    xyz: (truth.p + Vector3::new(side, 0.0, 0.0)).into(),
                    boxes: vec![],
                });
                k += 1;
            }
            if let (Some(plan), Some(t)) = (p.plan(), p.traj.as_ref()) {
                last = Some((plan.ball.p, t.at(plan.t_hit_us).q));
            }
            let qd = vec![0.0; q.len()];
            q = p.tick(now, latest.as_ref(), &ArmState { q: &q, qd: &qd }).unwrap().q;
            if p.swung {
                break;
            }
        }
        let (ball, q_hit) = last.expect("a swing toward a planned hit");
        let bat = p.chain.fk(&q_hit);
        let n = bat.rotation * ik::TIP_NORMAL;
        let off = ball - bat.translation.vector;
        (off - off.dot(&n) * n).norm()
    }

    #[test]
    fn an_early_wrong_plan_does_not_hold_the_arm() {
        // Truthful estimates: the ball meets the blade near its centre.
        let d = off_centre(0, 0.0);
        assert!(d < 0.02, "{d}");
        // The first four estimates drift sideways at 1 m/s (a tracker overshooting while the
        // ball enters its view): the first swing heads ~0.3 m wide; the arm, too slow to turn
        // back and still arrive on time, must switch to a late swing that meets the ball on
        // the blade, wholly (its radius less the ball's: measured 3 mm off centre; the rule
        // that kept the first swing passed 0.28 m wide, measured with the earlier IK).
        let d = off_centre(4, 1.0);
        assert!(
            d < BLADE_RADIUS - BALL_RADIUS,
            "the ball meets the swing {d:.3} m off the blade's centre"
        );
    }

    #[test]
    fn a_ball_out_of_reach_at_the_hitting_plane_is_hit_at_another_plane() {
        // A ball 0.6 m to the side: out of the arm's reach where it crosses y = -1.50, within
        // it 0.1-0.2 m farther back (the arm leans out toward its base). A centred ball is
        // hit at the hitting plane itself.
        let planned = |x0: f64| {
            let mut p = planner();
            let truth = Ball {
                t: 0.2,
                p: Vector3::new(x0, 0.3, 0.3),
                v: Vector3::new(0.0, -5.5, -1.0),
            };
            let q = p.ready_q().to_vec();
            let qd = vec![0.0; q.len()];
            for k in 0..6 {
                let t_in = 200_000 + k * 18_000;
                let b = ballistics::fly_to(&truth, t_in as f64 * 1e-6, 1e-4).0;
                let e = Estimate {
                    t_in_us: t_in,
                    t_out_us: t_in + 18_000,
                    xyz: b.p.into(),
                    boxes: vec![],
                };
                p.tick(t_in + 18_000, Some(&e), &ArmState { q: &q, qd: &qd });
            }
            let plan = p.plan().expect("planned").clone();
            (plan, p.unreachable)
        };
        let (plan, unreachable) = planned(0.0);
        assert!(
            (plan.ball.p.y + 1.50).abs() < 1e-9 && unreachable == 0,
            "{:?}",
            plan.ball.p
        );
        let (plan, unreachable) = planned(0.6);
        assert!(
            (plan.ball.p.y + 1.60).abs() < 1e-9 && unreachable == 0,
            "{:?} {unreachable}",
            plan.ball.p
        );
        // the pose puts the blade against the ball there
        let tip = planner().chain.fk(&plan.q).translation.vector;
        let blade = plan.ball.p - (BALL_RADIUS + BLADE_HALF_THICKNESS) * plan.normal;
        assert!((tip - blade).norm() < 1e-3, "{}", (tip - blade).norm());
    }

    #[test]
    fn a_weak_joint_gets_the_acceleration_its_torque_gives() {
        // the RM65's joints all give more than the configured 25 rad/s^2 (76-14,800 at the
        // ready pose): the configuration binds. Joint 2 rated at 20 N m instead of 60 (gravity
        // takes 15.1 of it at the ready pose, 0.59 kg m^2 beyond it) is capped by its torque:
        // 8.3 rad/s^2.
        let p = planner();
        assert_eq!(p.trajectory_limits().acceleration, vec![25.0; 6]);
        let weak = include_str!("../../robots/rm65_bat.urdf").replace(
            r#"<limit lower="-2.268928" upper="2.268928" velocity="3.141593" effort="60"/>"#,
            r#"<limit lower="-2.268928" upper="2.268928" velocity="3.141593" effort="20"/>"#,
        );
        let p = planner_of(&weak);
        let a = &p.trajectory_limits().acceleration;
        let (m, g) = p.chain.mass_properties(p.ready_q());
        assert!(
            (a[1] - (20.0 - g[1].abs()) / m[1]).abs() < 1e-9 && (a[1] - 8.3).abs() < 0.05,
            "{a:?} {g:?} {m:?}"
        );
        assert_eq!(a[0], 25.0);
    }
}
