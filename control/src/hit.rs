//! A hit plan given from outside (a learning policy's action), executed as the planner
//! executes its own: IK for the bat's pose at the hit, joint velocities for the bat's
//! velocity along its face normal, a Ruckig swing arriving at the hit time, then back to the
//! ready pose. The policy chooses *what* hit; this part makes the arm do it.

use crate::ik::{self, Limits};
use crate::kinematics::Chain;
use crate::policy::{ArmState, JointCommand};
use crate::trajectory::{JointTrajectory, Sample, TrajectoryLimits};
use nalgebra::Vector3;

/// The fractions of the requested bat speed tried, in order, until a swing arrives on time.
const SPEED_SCALES: [f64; 4] = [1.0, 0.6, 0.3, 0.0];
/// A swing ending this much after the hit time still counts as on time (us).
const ON_TIME_SLACK_US: i64 = 2_000;

/// A hit: when, where the bat's centre is, which way its face points, and how fast the bat
/// moves along that normal at the hit.
#[derive(Clone, Debug, PartialEq)]
pub struct HitRequest {
    pub t_hit_us: i64,
    pub bat_xyz: [f64; 3],
    /// The face normal (normalised here; must not be zero).
    pub normal: [f64; 3],
    pub speed: f64,
}

/// Executes hit requests: holds the arm's model, its trajectory limits and the current swing.
pub struct Hitter {
    chain: Chain,
    limits: Limits,
    traj_limits: TrajectoryLimits,
    ready_q: Vec<f64>,
    /// The hit being swung at, and the trajectory the arm follows.
    current: Option<HitRequest>,
    traj: Option<JointTrajectory>,
    /// Whether the swing is over (the arm returning to the ready pose).
    returning: bool,
    unreachable: u32,
}

impl Hitter {
    pub fn new(chain: Chain, limits: Limits, traj_limits: TrajectoryLimits, ready_q: Vec<f64>) -> Self {
        Self {
            chain,
            limits,
            traj_limits,
            ready_q,
            current: None,
            traj: None,
            returning: false,
            unreachable: 0,
        }
    }

    /// Requests whose pose was out of reach (the closest pose was swung to).
    pub fn unreachable(&self) -> u32 {
        self.unreachable
    }

    /// The command at `now_us`. A `request` different from the current one (and still in the
    /// future) replans the swing from where the arm's trajectory is now; after the hit time the
    /// arm returns to the ready pose; with no request yet it holds the ready pose.
    pub fn tick(&mut self, now_us: i64, request: Option<&HitRequest>, arm: &ArmState) -> JointCommand {
        let from = |traj: &Option<JointTrajectory>| Sample::from_trajectory_or_rest(traj.as_ref(), now_us, arm.q);
        if let Some(r) = request
            && r.t_hit_us > now_us
            && self.current.as_ref() != Some(r)
        {
            let n = Vector3::from(r.normal).normalize();
            let p = Vector3::from(r.bat_xyz);
            let q = ik::solve_pose_qp(&self.chain, &self.limits, &self.ready_q, &self.ready_q, &p, &n).unwrap_or_else(
                |(q, _)| {
                    self.unreachable += 1;
                    q
                },
            );
            let qd =
                ik::solve_velocity(&self.chain, &self.limits, &q, &(r.speed * n)).unwrap_or_else(|| vec![0.0; q.len()]);
            let min_s = (r.t_hit_us - now_us) as f64 * 1e-6;
            // A swing to the full speed may need a wind-up longer than the time left: then
            // arrive on time with less speed (the pose matters more than the speed), and if
            // not even a standing bat makes it, as soon as it can.
            let start = from(&self.traj);
            let mut best = None;
            for scale in SPEED_SCALES {
                let qd_s: Vec<f64> = qd.iter().map(|v| v * scale).collect();
                if let Ok(t) = JointTrajectory::plan(now_us, &start, &q, &qd_s, &self.traj_limits, min_s) {
                    let on_time = t.end_us() <= r.t_hit_us + ON_TIME_SLACK_US;
                    best = Some(t);
                    if on_time {
                        break;
                    }
                }
            }
            if let Some(t) = best {
                self.traj = Some(t);
                self.returning = false;
            }
            self.current = Some(r.clone());
        }
        if let Some(r) = &self.current
            && now_us >= r.t_hit_us
            && !self.returning
        {
            let back = JointTrajectory::plan(
                now_us,
                &from(&self.traj),
                &self.ready_q,
                &vec![0.0; self.ready_q.len()],
                &self.traj_limits,
                0.0,
            );
            self.traj = back.ok();
            self.returning = true;
        }
        let (q, qd) = match &self.traj {
            Some(t) => {
                let s = t.at(now_us);
                (s.q, s.qd)
            }
            None => (self.ready_q.clone(), vec![0.0; self.ready_q.len()]),
        };
        JointCommand { t_us: now_us, q, qd }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::Stamp;
    use crate::planner::{Planner, PlannerConfig};
    use nalgebra::Isometry3;

    /// The RM65-class arm of the planner's tests, and the hitter with the planner's limits.
    fn hitter() -> (Hitter, Chain) {
        let robot = urdf_rs::read_from_string(include_str!("../../robots/rm65_bat.urdf")).unwrap();
        let base = nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(0.0, -1.90, 0.30),
            nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 90f64.to_radians()),
        );
        let chain = Chain::from_urdf(&robot, "bat", base).unwrap();
        let limits = ik::limits_of(&robot);
        let cfg = PlannerConfig::default();
        let ready = Planner::ready_pose(&cfg, &chain, &limits, &[0.0, 0.5, 1.5, 0.0, -1.0, 0.0]).unwrap();
        let planner = Planner::new(cfg, chain.clone(), limits.clone(), ready.clone(), Stamp::Capture);
        let h = Hitter::new(chain.clone(), limits, planner.trajectory_limits().clone(), ready);
        (h, chain)
    }

    /// What the bat does 0.5 ms before the hit when the arm follows the hitter's commands
    /// exactly from the ready pose until `t_end_us`: (bat pose, bat velocity), and the joint
    /// positions at the end.
    fn follow(
        h: &mut Hitter,
        chain: &Chain,
        req: &HitRequest,
        t_end_us: i64,
    ) -> (Isometry3<f64>, Vector3<f64>, Vec<f64>) {
        let mut q = h.ready_q.clone();
        let mut qd = vec![0.0; q.len()];
        let mut at_hit = None;
        for t in (0..=t_end_us).step_by(500) {
            let c = h.tick(t, Some(req), &ArmState { q: &q, qd: &qd });
            (q, qd) = (c.q, c.qd);
            if t == req.t_hit_us - 500 {
                let (tip, j) = chain.jacobian(&q);
                at_hit = Some((tip, j.fixed_rows::<3>(0) * nalgebra::DVector::from_column_slice(&qd)));
            }
        }
        let (tip, v) = at_hit.expect("the run passes the hit time");
        (tip, v, q)
    }

    /// Following its own commands, the arm reaches the requested bat pose at the hit time,
    /// with the bat moving at the requested speed along the requested normal.
    #[test]
    fn the_bat_is_where_and_as_fast_as_requested_at_the_hit_time() {
        let (mut h, chain) = hitter();
        let req = HitRequest {
            t_hit_us: 500_000,
            bat_xyz: [0.1, -1.5, 0.3],
            normal: [0.0, 1.0, 0.2],
            speed: 1.5,
        };
        let (tip, v, q) = follow(&mut h, &chain, &req, 1_500_000);
        let n = Vector3::from(req.normal).normalize();
        // 0.5 ms before the hit, the bat is within 1.5 mm of its pose (1.5 m/s x 0.5 ms = 0.75 mm)
        let miss = (tip.translation.vector - Vector3::from(req.bat_xyz)).norm();
        assert!(miss < 1.5e-3, "{miss} m off, unreachable {}", h.unreachable());
        assert!((tip.rotation * crate::ik::TIP_NORMAL).dot(&n) > (1.0f64).to_radians().cos());
        assert!((v - 1.5 * n).norm() < 0.05, "bat velocity {v:?}");
        // and after the swing, back at the ready pose
        assert!(q.iter().zip(&h.ready_q).all(|(a, b)| (a - b).abs() < 1e-6));
        assert_eq!(h.unreachable(), 0);
    }

    /// A request too close in time for a swing at full speed (it needs a wind-up): the bat
    /// still arrives at the pose on time, with less speed, rather than late at full speed.
    #[test]
    fn a_late_request_arrives_on_time_with_less_speed() {
        let (mut h, chain) = hitter();
        let req = HitRequest {
            t_hit_us: 150_000,
            bat_xyz: [0.03, -1.5, 0.25],
            normal: [0.0, 1.0, 0.0],
            speed: 2.0,
        };
        let (tip, v, _) = follow(&mut h, &chain, &req, 150_000);
        let miss = (tip.translation.vector - Vector3::from(req.bat_xyz)).norm();
        // on time: at the pose to within what 0.5 ms at the reduced speed moves it, and slower
        assert!(miss < 2e-3, "{miss} m off the pose at the hit time");
        assert!(v.y < 0.9 * req.speed, "bat speed {} m/s", v.y);
    }
}
