//! The product's joint trajectories (Ruckig: time-optimal, jerk-limited) for Python policies,
//! with the limits the built-in policies plan with.

use control::trajectory::{JointTrajectory, Sample};
use numpy::PyArray1;
use pyo3::prelude::*;

/// A joint-space state as three numpy vectors: (q, qd, qdd).
type JointArrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
);

/// A planned joint trajectory: `at(t)` is its state t seconds after its start (held at the
/// end state after its end).
#[pyclass(frozen, module = "pingpong._core")]
pub struct Motion {
    pub(crate) traj: JointTrajectory,
}

#[pymethods]
impl Motion {
    /// (q, qd, qdd) `t` seconds after the start.
    fn at<'py>(&self, py: Python<'py>, t: f64) -> JointArrays<'py> {
        let Sample { q, qd, qdd } = self.traj.at_seconds(t);
        (
            PyArray1::from_vec(py, q),
            PyArray1::from_vec(py, qd),
            PyArray1::from_vec(py, qdd),
        )
    }

    #[getter]
    fn duration_s(&self) -> f64 {
        self.traj.duration_s()
    }
}
