//! The immutable half: a configuration loaded exactly as the CLI loads it, and its rig.

use crate::motion::Motion;
use control::estimator::Stamp;
use control::planner::Planner;
use control::trajectory::{JointTrajectory, Sample, TrajectoryLimits};
use experiments::config::{self, Sources};
use experiments::trial::{Rig, check_tracker};
use numpy::PyArrayMethods;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::sync::Arc;

/// A configured rig (world, arm, cameras, perception, policy parameters), built once and
/// shared by every trial made from it. Configuration errors raise `ValueError` with the
/// message the CLI prints.
#[pyclass(frozen, module = "pingpong._core")]
pub struct Simulator {
    pub(crate) rig: Arc<Rig>,
    config_json: String,
    /// The limits the built-in policies' trajectories keep (torque-limited accelerations).
    traj_limits: TrajectoryLimits,
}

/// The limits the built-in policies' trajectories keep (the planner's: the URDF's, with each
/// joint's acceleration capped by its torque at the ready pose).
pub(crate) fn trajectory_limits(rig: &Rig) -> TrajectoryLimits {
    Planner::new(
        rig.cfg.policy.planner.clone(),
        rig.chain.clone(),
        rig.limits.clone(),
        rig.ready_q.clone(),
        Stamp::Capture,
    )
    .trajectory_limits()
    .clone()
}

/// `name` as a vector of the arm's `n` joints, finite.
fn joints(name: &str, v: &[f64], n: usize) -> PyResult<()> {
    if v.len() != n || !v.iter().all(|x| x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name}: expected {n} finite values, got {v:?}"
        )));
    }
    Ok(())
}

#[pymethods]
impl Simulator {
    /// `config`: a TOML file over the embedded defaults (the CLI's `--config`); `sets`:
    /// overrides `KEY=VALUE` (the CLI's `--set`, applied after the preset); `perception`: a
    /// preset (`events`, `oracle`, the Fig. 5c presets); `robot`: `rm65` or `iiwa14`.
    #[new]
    #[pyo3(signature = (config=None, sets=Vec::new(), perception=None, robot=None))]
    fn new(
        config: Option<std::path::PathBuf>,
        sets: Vec<String>,
        perception: Option<String>,
        robot: Option<String>,
    ) -> PyResult<Self> {
        let file = match &config {
            Some(p) => Some((
                p.display().to_string(),
                std::fs::read_to_string(p)
                    .map_err(|e| PyValueError::new_err(format!("--config {}: {e}", p.display())))?,
            )),
            None => None,
        };
        let src = Sources {
            robot: robot.as_deref(),
            file: file.as_ref().map(|(p, t)| (p.as_str(), t.as_str())),
            perception: perception.as_deref(),
            sets: &sets,
            scenario: None,
        };
        let cfg = config::load(&src).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let config_json = serde_json::to_string(&cfg).expect("the configuration serialises");
        let rig = Rig::new(cfg).map_err(|e| PyValueError::new_err(e.to_string()))?;
        check_tracker(&rig).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let traj_limits = trajectory_limits(&rig);
        Ok(Self {
            rig: Arc::new(rig),
            config_json,
            traj_limits,
        })
    }

    /// The effective configuration, as JSON (what `summary.json` records).
    #[getter]
    fn config_json(&self) -> &str {
        &self.config_json
    }

    /// The arm's joint count.
    #[getter]
    fn dof(&self) -> usize {
        self.rig.ready_q.len()
    }

    /// The URDF's joint limits: (lower, upper, velocity), rad and rad/s.
    #[getter]
    fn joint_limits(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let l = &self.rig.limits;
        (l.lower.clone(), l.upper.clone(), l.velocity.clone())
    }

    /// The ready pose the built-in policies wait in (rad).
    #[getter]
    fn ready_q(&self) -> Vec<f64> {
        self.rig.ready_q.clone()
    }

    /// The trial horizon, `trial.max_duration_s` (s).
    #[getter]
    fn horizon_s(&self) -> f64 {
        self.rig.cfg.trial.max_duration_s
    }

    /// The landing target of returns, `policy.planner.target_xy` (m).
    #[getter]
    fn target_xy(&self) -> (f64, f64) {
        let t = self.rig.cfg.policy.planner.target_xy;
        (t[0], t[1])
    }

    /// Joint positions putting the bat's centre at `position` with its face normal along
    /// `normal` (the rig's IK from the ready pose, as the built-in blocker solves it):
    /// (q, reachable); out of reach, q is the closest pose found.
    fn solve_pose(&self, position: [f64; 3], normal: [f64; 3]) -> PyResult<(Vec<f64>, bool)> {
        let n = nalgebra::Vector3::from(normal);
        if !position.iter().chain(&normal).all(|v| v.is_finite()) || n.norm() < 1e-9 {
            return Err(PyValueError::new_err(format!(
                "solve_pose: position {position:?} and normal {normal:?} must be finite, the normal non-zero"
            )));
        }
        let r = &self.rig;
        Ok(
            match control::ik::solve_pose(&r.chain, &r.limits, &r.ready_q, &r.ready_q, &position.into(), &n) {
                Ok(q) => (q, true),
                Err((q, _)) => (q, false),
            },
        )
    }

    /// A joint trajectory from (q, qd, qdd) to (target_q, target_qd) lasting at least
    /// `min_duration_s`, by the product's Ruckig with the built-in policies' limits (the
    /// URDF's position and velocity limits, `policy.max_acceleration` capped by each joint's
    /// torque, `policy.max_jerk`). Raises ValueError for bad input or when Ruckig finds none.
    #[pyo3(signature = (q, qd, qdd, target_q, target_qd=None, min_duration_s=0.0))]
    fn plan_motion(
        &self,
        q: Vec<f64>,
        qd: Vec<f64>,
        qdd: Vec<f64>,
        target_q: Vec<f64>,
        target_qd: Option<Vec<f64>>,
        min_duration_s: f64,
    ) -> PyResult<Motion> {
        let n = self.rig.ready_q.len();
        let target_qd = target_qd.unwrap_or_else(|| vec![0.0; n]);
        for (name, v) in [
            ("q", &q),
            ("qd", &qd),
            ("qdd", &qdd),
            ("target_q", &target_q),
            ("target_qd", &target_qd),
        ] {
            joints(name, v, n)?;
        }
        if !(0.0..=60.0).contains(&min_duration_s) {
            return Err(PyValueError::new_err(format!(
                "min_duration_s = {min_duration_s}: allowed 0 ..= 60"
            )));
        }
        let from = Sample { q, qd, qdd };
        JointTrajectory::plan(0, &from, &target_q, &target_qd, &self.traj_limits, min_duration_s)
            .map(|traj| Motion { traj })
            .map_err(|e| PyValueError::new_err(format!("plan_motion: {e}")))
    }

    /// The ball alone over the table (no arm), from `state` [x, y, z, vx, vy, vz, wx, wy, wz]
    /// for `duration_s` at step `dt_s`: what `pingpong ball` writes, as an (n + 1, 10) array
    /// of [t, state] rows, computed in-process with the GIL released.
    #[pyo3(signature = (state, duration_s, dt_s=0.001))]
    fn ball_rollout<'py>(
        &self,
        py: Python<'py>,
        state: [f64; 9],
        duration_s: f64,
        dt_s: f64,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        if !state.iter().all(|v| v.is_finite()) {
            return Err(PyValueError::new_err(format!("state {state:?}: must be finite")));
        }
        if !(1e-6..=0.01).contains(&dt_s) || !(0.0..=600.0).contains(&duration_s) {
            return Err(PyValueError::new_err(format!(
                "dt_s = {dt_s}, duration_s = {duration_s}: allowed 1e-6 ..= 0.01 and 0 ..= 600"
            )));
        }
        let s0 = sim::ball::BallState {
            p: nalgebra::Vector3::new(state[0], state[1], state[2]),
            v: nalgebra::Vector3::new(state[3], state[4], state[5]),
            w: nalgebra::Vector3::new(state[6], state[7], state[8]),
        };
        let world = &self.rig.world;
        let rows = py.detach(|| experiments::rollout::rollout(world, &s0, duration_s, dt_s));
        let flat: Vec<f64> = rows
            .iter()
            .flat_map(|(t, b)| std::iter::once(*t).chain(b.p.iter().chain(b.v.iter()).chain(b.w.iter()).copied()))
            .collect();
        numpy::PyArray1::from_vec(py, flat).reshape([rows.len(), 10])
    }

    /// Whether perception runs on events (else the oracle).
    #[getter]
    fn events(&self) -> bool {
        self.rig.cfg.perception.source == experiments::config::Source::Events
    }
}

/// The seed of trial `index` of the batch seeded `seed`, as `pingpong batch --seed` derives it.
#[pyfunction]
pub fn trial_seed(seed: u64, index: u64) -> u64 {
    experiments::trial::trial_seed(seed, index)
}

/// The perception preset names (`perception=`).
#[pyfunction]
pub fn perception_presets() -> Vec<&'static str> {
    config::perception_presets().keys().copied().collect()
}

/// The robot names (`robot=`).
#[pyfunction]
pub fn robots() -> Vec<&'static str> {
    config::ROBOTS.iter().map(|(n, _)| *n).collect()
}
