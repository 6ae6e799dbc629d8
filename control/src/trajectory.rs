//! Joint trajectories by Ruckig (time-optimal, jerk-limited), through the pure-Rust port
//! `rsruckig`: from the current joint state to a target position and velocity, no sooner
//! than a requested duration, so the bat arrives at the hit point at the planned time.

use rsruckig::prelude::*;

/// Kinematic limits per joint.
#[derive(Clone, Debug)]
pub struct TrajectoryLimits {
    /// Joint position range, kept by the whole trajectory.
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub velocity: Vec<f64>,
    pub acceleration: Vec<f64>,
    pub jerk: Vec<f64>,
}

/// A planned joint trajectory starting at `t0_us`.
pub struct JointTrajectory {
    pub t0_us: i64,
    traj: Trajectory<0>,
    dof: usize,
}

/// A joint-space sample: positions, velocities, accelerations.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub qdd: Vec<f64>,
}

impl Sample {
    /// Where the arm's trajectory is at `now_us` or, with none yet, the measured pose `q` at
    /// rest: the start of the next plan.
    pub fn from_trajectory_or_rest(traj: Option<&JointTrajectory>, now_us: i64, q: &[f64]) -> Self {
        match traj {
            Some(t) => t.at(now_us),
            None => Sample {
                q: q.to_vec(),
                qd: vec![0.0; q.len()],
                qdd: vec![0.0; q.len()],
            },
        }
    }
}

/// Ruckig found no trajectory for the input (its error, as it reports it).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("ruckig: {0}")]
pub struct RuckigError(pub String);

impl JointTrajectory {
    /// Plans from `from` to (`q`, `qd`) starting at `t0_us`, lasting at least `min_duration_s`.
    pub fn plan(
        t0_us: i64,
        from: &Sample,
        q: &[f64],
        qd: &[f64],
        limits: &TrajectoryLimits,
        min_duration_s: f64,
    ) -> Result<Self, RuckigError> {
        let dof = q.len();
        let mut otg = Ruckig::<0, ThrowErrorHandler>::new(Some(dof), 0.001);
        let mut input = InputParameter::new(Some(dof));
        for i in 0..dof {
            input.current_position[i] = from.q[i];
            input.current_velocity[i] = from.qd[i].clamp(-limits.velocity[i], limits.velocity[i]);
            input.current_acceleration[i] = from.qdd[i].clamp(-limits.acceleration[i], limits.acceleration[i]);
            input.target_position[i] = q[i];
            input.target_velocity[i] = qd[i];
            input.target_acceleration[i] = 0.0;
            input.max_velocity[i] = limits.velocity[i];
            input.max_acceleration[i] = limits.acceleration[i];
            input.max_jerk[i] = limits.jerk[i];
        }
        // infinite position limits mean none (the official Ruckig's free version has none)
        if limits.lower.iter().chain(&limits.upper).all(|x| x.is_finite()) {
            input.min_position = Some(DataArrayOrVec::Heap(limits.lower.clone()));
            input.max_position = Some(DataArrayOrVec::Heap(limits.upper.clone()));
        }
        if min_duration_s > 0.0 {
            input.minimum_duration = Some(min_duration_s);
        }
        let mut traj = Trajectory::new(Some(dof));
        otg.calculate(&input, &mut traj)
            .map_err(|e| RuckigError(format!("{e:?}")))?;
        Ok(Self { t0_us, traj, dof })
    }

    pub fn duration_s(&self) -> f64 {
        self.traj.get_duration()
    }

    pub fn end_us(&self) -> i64 {
        self.t0_us + (self.duration_s() * 1e6).round() as i64
    }

    /// The state at absolute time `t_us` (held at the end state after the end).
    pub fn at(&self, t_us: i64) -> Sample {
        self.at_seconds((t_us - self.t0_us) as f64 * 1e-6)
    }

    /// The state `t` seconds after the start (clamped to the trajectory).
    pub fn at_seconds(&self, t: f64) -> Sample {
        let t = t.clamp(0.0, self.duration_s());
        let mut p = DataArrayOrVec::<f64, 0>::new(Some(self.dof), 0.0);
        let mut v = DataArrayOrVec::<f64, 0>::new(Some(self.dof), 0.0);
        let mut a = DataArrayOrVec::<f64, 0>::new(Some(self.dof), 0.0);
        self.traj.at_time(
            t,
            &mut Some(&mut p),
            &mut Some(&mut v),
            &mut Some(&mut a),
            &mut None,
            &mut None,
        );
        Sample {
            q: p.iter().copied().collect(),
            qd: v.iter().copied().collect(),
            qdd: a.iter().copied().collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reaches_the_target_state_at_the_requested_time_within_limits() {
        let lim = TrajectoryLimits {
            lower: vec![-3.0; 2],
            upper: vec![3.0; 2],
            velocity: vec![3.0; 2],
            acceleration: vec![20.0; 2],
            jerk: vec![400.0; 2],
        };
        let from = Sample {
            q: vec![0.0, 0.5],
            qd: vec![0.0; 2],
            qdd: vec![0.0; 2],
        };
        let t = JointTrajectory::plan(1_000, &from, &[0.4, -0.2], &[1.0, 0.0], &lim, 0.6).unwrap();
        assert!((t.duration_s() - 0.6).abs() < 1e-9, "{}", t.duration_s());
        let end = t.at(t.end_us());
        assert!((end.q[0] - 0.4).abs() < 1e-6 && (end.q[1] + 0.2).abs() < 1e-6);
        assert!((end.qd[0] - 1.0).abs() < 1e-6 && end.qd[1].abs() < 1e-6);
        for k in 0..=600 {
            let s = t.at(1_000 + k * 1_000);
            for i in 0..2 {
                assert!(s.qd[i].abs() <= 3.0 + 1e-9 && s.qdd[i].abs() <= 20.0 + 1e-9);
            }
        }
    }
}
