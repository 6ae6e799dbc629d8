//! `paper-blocker`: the policy of the paper's rig — the bat follows the ball's latest
//! estimated position (x, z) in a fixed plane, face toward the opponent, with no prediction
//! and no swing. A baseline: everything the planner adds (prediction through the bounce,
//! latency compensation, aiming, swing speed) is what it lacks.

use crate::ik::{self, Limits};
use crate::kinematics::Chain;
use crate::policy::{ArmState, JointCommand, Policy};
use crate::trajectory::{JointTrajectory, Sample, TrajectoryLimits};
use nalgebra::Vector3;
use vocabulary::Estimate;

pub struct Blocker {
    chain: Chain,
    limits: Limits,
    traj_limits: TrajectoryLimits,
    ready_q: Vec<f64>,
    plane_y: f64,
    normal: Vector3<f64>,
    /// The reachable box of targets (x, z) in the plane.
    x_range: [f64; 2],
    z_range: [f64; 2],
    traj: Option<JointTrajectory>,
    last_t_in: Option<i64>,
    last_plan_us: i64,
    period_us: i64,
    pub unreachable: u32,
}

impl Blocker {
    /// `pitch_deg` tilts the face up from facing +y.
    pub fn new(
        chain: Chain,
        limits: Limits,
        traj_limits: TrajectoryLimits,
        ready_q: Vec<f64>,
        plane_y: f64,
        pitch_deg: f64,
        period_us: i64,
    ) -> Self {
        let p = pitch_deg.to_radians();
        Self {
            chain,
            limits,
            traj_limits,
            ready_q,
            plane_y,
            normal: Vector3::new(0.0, p.cos(), p.sin()),
            x_range: [-0.6, 0.6],
            z_range: [0.05, 0.6],
            traj: None,
            last_t_in: None,
            last_plan_us: i64::MIN / 2,
            period_us,
            unreachable: 0,
        }
    }
}

impl Policy for Blocker {
    fn name(&self) -> &'static str {
        "paper-blocker"
    }

    fn tick(&mut self, now_us: i64, estimate: Option<&Estimate>, arm: &ArmState) -> Option<JointCommand> {
        if let Some(e) = estimate {
            let fresh = self.last_t_in.is_none_or(|t| e.t_in_us > t);
            if fresh && now_us - self.last_plan_us >= self.period_us {
                self.last_t_in = Some(e.t_in_us);
                self.last_plan_us = now_us;
                let target = Vector3::new(
                    e.xyz[0].clamp(self.x_range[0], self.x_range[1]),
                    self.plane_y,
                    e.xyz[2].clamp(self.z_range[0], self.z_range[1]),
                );
                let q = ik::solve_pose(
                    &self.chain,
                    &self.limits,
                    &self.ready_q,
                    &self.ready_q,
                    &target,
                    &self.normal,
                )
                .unwrap_or_else(|(q, _)| {
                    self.unreachable += 1;
                    q
                });
                let from = Sample::from_trajectory_or_rest(self.traj.as_ref(), now_us, arm.q);
                if let Ok(t) = JointTrajectory::plan(now_us, &from, &q, &vec![0.0; q.len()], &self.traj_limits, 0.0) {
                    self.traj = Some(t);
                }
            }
        }
        let (q, qd) = match &self.traj {
            Some(t) => {
                let s = t.at(now_us);
                (s.q, s.qd)
            }
            None => (self.ready_q.clone(), vec![0.0; self.ready_q.len()]),
        };
        Some(JointCommand { t_us: now_us, q, qd })
    }

    fn unreachable_plans(&self) -> u32 {
        self.unreachable
    }
}
