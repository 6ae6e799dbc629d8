//! What a policy may see at a tick: the latest published estimate with the ages of its
//! capture (t_in) and publication (t_out), the last K estimates, the encoders, the time; or,
//! for the ablation, the ground-truth ball in the estimate's place.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use vocabulary::Estimate;

/// The observation's keys and their widths (the Python side builds its `spaces.Dict` from
/// these): `history` rows are [valid, x, y, z, age_in, age_out].
pub(crate) const HISTORY_COLUMNS: usize = 6;

/// One observation, as plain numbers (the single environment turns it into a dict of arrays,
/// the vector one writes it into its preallocated buffers).
#[derive(Clone, Debug, Default)]
pub(crate) struct Observation {
    pub estimate: [f64; 3],
    /// [now - t_in, now - t_out] (s).
    pub estimate_age: [f64; 2],
    pub has_estimate: bool,
    /// K rows, oldest first, the newest last; rows before the first estimate are zeros.
    pub history: Vec<[f64; HISTORY_COLUMNS]>,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    /// Time since launch (s).
    pub time: f64,
}

/// A history row for the estimate `e` at `now_us`.
pub(crate) fn row(now_us: i64, t_in_us: i64, t_out_us: i64, xyz: [f64; 3]) -> [f64; HISTORY_COLUMNS] {
    [
        1.0,
        xyz[0],
        xyz[1],
        xyz[2],
        (now_us - t_in_us) as f64 * 1e-6,
        (now_us - t_out_us) as f64 * 1e-6,
    ]
}

impl Observation {
    /// The latest estimate's fields, at `now_us`.
    pub fn set_estimate(&mut self, now_us: i64, e: Option<&Estimate>) {
        match e {
            Some(e) => {
                self.estimate = e.xyz;
                self.estimate_age = [(now_us - e.t_in_us) as f64 * 1e-6, (now_us - e.t_out_us) as f64 * 1e-6];
                self.has_estimate = true;
            }
            None => {
                self.estimate = [0.0; 3];
                self.estimate_age = [0.0; 2];
                self.has_estimate = false;
            }
        }
    }

    pub fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("estimate", PyArray1::from_slice(py, &self.estimate))?;
        d.set_item("estimate_age", PyArray1::from_slice(py, &self.estimate_age))?;
        d.set_item("has_estimate", self.has_estimate as i64)?;
        let rows: Vec<Vec<f64>> = self.history.iter().map(|r| r.to_vec()).collect();
        let history = if rows.is_empty() {
            PyArray2::zeros(py, [0, HISTORY_COLUMNS], false)
        } else {
            PyArray2::from_vec2(py, &rows).expect("rows of one width")
        };
        d.set_item("history", history)?;
        d.set_item("q", PyArray1::from_slice(py, &self.q))?;
        d.set_item("qd", PyArray1::from_slice(py, &self.qd))?;
        d.set_item("time", PyArray1::from_slice(py, &[self.time]))?;
        Ok(d)
    }
}
