//! planner-kf's ball predictor for Python policies: the product's estimator
//! (`control::estimator::BallEstimator`: a least-squares flight fitted per segment, gated
//! against outliers, carried through the bounce) and its flight model (`control::ballistics`:
//! gravity, drag, the table's bounce), the same code the built-in planner predicts with.

use control::ballistics::{self, Ball};
use control::estimator::{BallEstimator, Stamp};
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use vocabulary::Estimate;

/// A ball state as Python sees it: (t seconds, position, velocity).
type BallTuple<'py> = (f64, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

fn ball_tuple<'py>(py: Python<'py>, b: &Ball) -> BallTuple<'py> {
    (
        b.t,
        PyArray1::from_slice(py, b.p.as_slice()),
        PyArray1::from_slice(py, b.v.as_slice()),
    )
}

#[pyclass(module = "pingpong._core")]
pub struct BallPredictor {
    estimator: BallEstimator,
}

#[pymethods]
impl BallPredictor {
    /// `stamp="capture"` places each estimate at its capture time t_in (latency compensated,
    /// planner-kf's default); `"arrival"` at its arrival t_out (the naive ablation).
    #[new]
    #[pyo3(signature = (stamp="capture"))]
    fn new(stamp: &str) -> PyResult<Self> {
        let stamp = match stamp {
            "capture" => Stamp::Capture,
            "arrival" => Stamp::Arrival,
            other => {
                return Err(PyValueError::new_err(format!(
                    "stamp {other:?}: allowed \"capture\", \"arrival\""
                )));
            }
        };
        Ok(Self {
            estimator: BallEstimator::new(stamp),
        })
    }

    /// Forgets every estimate (a new trial).
    fn reset(&mut self) {
        self.estimator.reset();
    }

    /// Adds an estimate captured at `t_in` and published at `t_out` (seconds) at `xyz` (m);
    /// returns whether it changed the fit (False for one already seen, i.e. not newer than the
    /// last, or rejected as an outlier).
    fn update(&mut self, t_in: f64, t_out: f64, xyz: [f64; 3]) -> PyResult<bool> {
        if !(t_in.is_finite() && t_out.is_finite() && t_out >= t_in) {
            return Err(PyValueError::new_err(format!(
                "t_in {t_in}, t_out {t_out}: allowed finite times with t_out >= t_in"
            )));
        }
        if !xyz.iter().all(|v| v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "xyz {xyz:?}: allowed finite coordinates"
            )));
        }
        let e = Estimate {
            t_in_us: (t_in * 1e6).round() as i64,
            t_out_us: (t_out * 1e6).round() as i64,
            xyz,
            boxes: Vec::new(),
        };
        Ok(self.estimator.update(&e))
    }

    /// How many estimates of the current flight segment back the fit.
    #[getter]
    fn measurements(&self) -> usize {
        self.estimator.measurements()
    }

    /// The fitted state at the newest estimate's time, or None before a fit.
    fn fit<'py>(&self, py: Python<'py>) -> Option<BallTuple<'py>> {
        self.estimator.fit().map(|b| ball_tuple(py, &b))
    }

    /// The fitted flight flown on (drag, gravity, the table's bounce) to its first crossing of
    /// the plane y = `y_plane` within `horizon_s`: (t, position, velocity), or None before a fit
    /// or if it does not get there.
    #[pyo3(signature = (y_plane, horizon_s=1.5))]
    fn crossing<'py>(&self, py: Python<'py>, y_plane: f64, horizon_s: f64) -> Option<BallTuple<'py>> {
        let fit = self.estimator.fit()?;
        ballistics::fly_until(&fit, 1e-3, horizon_s, |b| b.p.y - y_plane).map(|b| ball_tuple(py, &b))
    }
}
