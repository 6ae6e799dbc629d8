//! The built-in policies as Python objects: a policy that acts on the environment's
//! observation alone, so stepping `TableTennisEnv` with it is the product's own loop (the
//! environment's equivalence test) and a baseline for Python policies.

use crate::simulator::Simulator;
use control::{ArmState, Policy};
use experiments::config::PolicyKind;
use experiments::trial::{Rig, builtin_policy};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Arc, Mutex};
use vocabulary::Estimate;

/// A built-in policy (`planner-kf`, `planner`, `paper-blocker`) reading the observation of a
/// `TableTennisEnv` built with `action="joint"` and `observe="estimate"`; `act` returns the
/// joint action [q, qd]. It ticks once per `act`: with `decision_hz=2000` it runs exactly as
/// in `pingpong batch`.
#[pyclass(module = "pingpong._core")]
pub struct BuiltinPolicy {
    rig: Arc<Rig>,
    kind: PolicyKind,
    policy: Mutex<Box<dyn Policy>>,
}

fn array<'py>(obs: &Bound<'py, PyDict>, key: &str) -> PyResult<Vec<f64>> {
    let v = obs
        .get_item(key)?
        .ok_or_else(|| PyValueError::new_err(format!("observation has no {key:?}")))?;
    let a: PyReadonlyArray1<'py, f64> = v
        .extract()
        .map_err(|_| PyValueError::new_err(format!("observation[{key:?}]: expected a 1-D float64 array")))?;
    Ok(a.as_slice()?.to_vec())
}

fn micros(s: f64) -> i64 {
    (s * 1e6).round() as i64
}

impl BuiltinPolicy {
    fn lock(&self) -> std::sync::MutexGuard<'_, Box<dyn Policy>> {
        self.policy.lock().unwrap_or_else(|e| e.into_inner())
    }
}

#[pymethods]
impl BuiltinPolicy {
    /// The policy `name` (default: the simulator's `policy.name`) with the simulator's
    /// `policy` parameters.
    #[new]
    #[pyo3(signature = (simulator, name=None))]
    fn new(simulator: &Simulator, name: Option<&str>) -> PyResult<Self> {
        let rig = simulator.rig.clone();
        let kind = match name {
            Some(n) => n
                .parse::<PolicyKind>()
                .map_err(|e| PyValueError::new_err(format!("name: {e}")))?,
            None => rig.cfg.policy.name,
        };
        let policy = Mutex::new(builtin_policy(&rig, kind));
        Ok(Self { rig, kind, policy })
    }

    /// A fresh policy for a new trial.
    fn reset(&self) {
        *self.lock() = builtin_policy(&self.rig, self.kind);
    }

    #[getter]
    fn name(&self) -> &'static str {
        self.kind.name()
    }

    /// One tick on the observation: the joint action [q (n), qd (n)].
    fn act<'py>(&self, py: Python<'py>, obs: &Bound<'py, PyDict>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let now_us = micros(array(obs, "time")?[0]);
        let has: i64 = obs
            .get_item("has_estimate")?
            .ok_or_else(|| PyValueError::new_err("observation has no \"has_estimate\""))?
            .extract()?;
        let estimate = if has != 0 {
            let xyz = array(obs, "estimate")?;
            let age = array(obs, "estimate_age")?;
            if xyz.len() != 3 || age.len() != 2 {
                return Err(PyValueError::new_err(
                    "observation: estimate has 3 values, estimate_age 2",
                ));
            }
            Some(Estimate {
                t_in_us: now_us - micros(age[0]),
                t_out_us: now_us - micros(age[1]),
                xyz: [xyz[0], xyz[1], xyz[2]],
                boxes: Vec::new(),
            })
        } else {
            None
        };
        let (q, qd) = (array(obs, "q")?, array(obs, "qd")?);
        let n = self.rig.ready_q.len();
        if q.len() != n || qd.len() != n {
            return Err(PyValueError::new_err(format!("observation: q and qd need {n} values")));
        }
        let cmd = self
            .lock()
            .tick(now_us, estimate.as_ref(), &ArmState { q: &q, qd: &qd });
        let (q, qd) = match cmd {
            Some(c) => (c.q, c.qd),
            None => (self.rig.ready_q.clone(), vec![0.0; n]),
        };
        Ok(PyArray1::from_vec(py, [q, qd].concat()))
    }
}
