//! n trials stepped together in Rust, in parallel, one Python call per batched step with the
//! GIL released (EnvPool's shape). Environment j plays trials j, j + n, j + 2n, ... of the
//! batch; a finished trial is replaced by its next at the following step (Gymnasium's
//! next-step autoreset). Every trial is independent of the others, so the results do not
//! depend on the thread count.

use crate::guarded;
use crate::observation::{HISTORY_COLUMNS, Observation};
use crate::simulator::Simulator;
use crate::trial::{Runner, Settings, record_dict};
use experiments::trial::Rig;
use numpy::{PyArray1, PyArray3, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;
use std::sync::{Arc, Mutex};

/// One environment of the batch: its trial, whether that trial ended at the last step (so
/// the next step resets it), and its observation scratch.
struct Slot {
    runner: Runner,
    reset_next: bool,
    obs: Observation,
}

/// The native half of `pingpong.VectorEnv`.
#[pyclass(module = "pingpong._core")]
pub struct TrialBatch {
    rig: Arc<Rig>,
    settings: Settings,
    num_envs: usize,
    pool: rayon::ThreadPool,
    // a Python object may be shared between threads: the batch is stepped by one at a time
    state: Mutex<Envs>,
}

/// The environments and the trials they play.
struct Envs {
    seed: u64,
    /// The next trial index each environment starts: env j plays j, j + n, j + 2n, ...
    next_index: Vec<usize>,
    envs: Vec<Slot>,
}

fn fresh(rig: &Arc<Rig>, settings: &Settings, seed: u64, index: usize) -> PyResult<Slot> {
    Ok(Slot {
        runner: guarded("reset", || Runner::new(rig.clone(), settings, seed, index, false))?,
        reset_next: false,
        obs: Observation::default(),
    })
}

impl TrialBatch {
    fn lock(&self) -> std::sync::MutexGuard<'_, Envs> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Every environment on its first trial of the batch seeded `seed`: env j on trial j.
    fn start(&self, st: &mut Envs, seed: u64) -> PyResult<()> {
        let n = self.num_envs;
        let (rig, settings) = (&self.rig, &self.settings);
        let made: Vec<PyResult<Slot>> = self
            .pool
            .install(|| (0..n).into_par_iter().map(|j| fresh(rig, settings, seed, j)).collect());
        st.envs = made.into_iter().collect::<PyResult<_>>()?;
        st.seed = seed;
        st.next_index = (n..2 * n).collect();
        Ok(())
    }

    /// The batch's observations as a dict of (n, ...) arrays.
    fn observations<'py>(&self, py: Python<'py>, st: &mut Envs) -> PyResult<Bound<'py, PyDict>> {
        let n = st.envs.len();
        for e in &mut st.envs {
            e.runner.observe(&mut e.obs);
        }
        let envs = &st.envs;
        let dof = self.rig.ready_q.len();
        let k = self.settings.history;
        let flat = |f: &dyn Fn(&Observation) -> &[f64], w: usize| -> Vec<f64> {
            let mut v = Vec::with_capacity(n * w);
            envs.iter().for_each(|e| v.extend_from_slice(f(&e.obs)));
            v
        };
        let d = PyDict::new(py);
        let arr2 = |v: Vec<f64>, w: usize| PyArray1::from_vec(py, v).reshape([n, w]);
        d.set_item("estimate", arr2(flat(&|o| &o.estimate, 3), 3)?)?;
        d.set_item("estimate_age", arr2(flat(&|o| &o.estimate_age, 2), 2)?)?;
        let has: Vec<i64> = envs.iter().map(|e| e.obs.has_estimate as i64).collect();
        d.set_item("has_estimate", PyArray1::from_vec(py, has))?;
        let mut hist = Vec::with_capacity(n * k * HISTORY_COLUMNS);
        for e in envs {
            e.obs.history.iter().for_each(|r| hist.extend_from_slice(r));
        }
        let hist: Bound<'py, PyArray3<f64>> = PyArray1::from_vec(py, hist).reshape([n, k, HISTORY_COLUMNS])?;
        d.set_item("history", hist)?;
        d.set_item("q", arr2(flat(&|o| &o.q, dof), dof)?)?;
        d.set_item("qd", arr2(flat(&|o| &o.qd, dof), dof)?)?;
        let time: Vec<f64> = envs.iter().map(|e| e.obs.time).collect();
        d.set_item("time", arr2(time, 1)?)?;
        Ok(d)
    }
}

#[pymethods]
impl TrialBatch {
    #[new]
    #[pyo3(signature = (simulator, num_envs, seed, threads=1, action="joint", observe="estimate", decision_hz=200, history=8, policy=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        simulator: &Simulator,
        num_envs: usize,
        seed: u64,
        threads: usize,
        action: &str,
        observe: &str,
        decision_hz: u32,
        history: usize,
        policy: Option<&str>,
    ) -> PyResult<Self> {
        if num_envs == 0 || threads == 0 {
            return Err(PyValueError::new_err(format!(
                "num_envs={num_envs}, threads={threads}: both must be at least 1"
            )));
        }
        let settings = Settings::new(action, observe, decision_hz, history, policy)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| PyRuntimeError::new_err(format!("threads={threads}: {e}")))?;
        let b = Self {
            rig: simulator.rig.clone(),
            settings,
            num_envs,
            pool,
            state: Mutex::new(Envs {
                seed,
                next_index: Vec::new(),
                envs: Vec::new(),
            }),
        };
        py.detach(|| b.start(&mut b.lock(), seed))?;
        Ok(b)
    }

    /// Restarts every environment on the batch seeded `seed`: env j on trial j.
    fn reset<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyDict>> {
        let mut guard = self.lock();
        let st: &mut Envs = &mut guard;
        py.detach(|| self.start(st, seed))?;
        self.observations(py, st)
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// The trial index each environment is playing.
    #[getter]
    fn trials(&self) -> Vec<usize> {
        self.lock().envs.iter().map(|e| e.runner.index()).collect()
    }

    /// One batched step: `actions` is (num_envs, width). An environment whose trial ended at
    /// the previous step starts its next trial instead (its action ignored). Returns
    /// (observations, status): status holds per-environment arrays `terminated`,
    /// `truncated`, `legal_return`, `closest_m`, `landing_error_m` (NaN before a landing),
    /// `reset` (this step was a reset) and `trial`.
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        let mut guard = self.lock();
        let st = &mut *guard;
        let n = st.envs.len();
        let width = self.settings.action.width(self.rig.ready_q.len());
        let shape = actions.shape();
        if shape != [n, width] {
            return Err(PyValueError::new_err(format!(
                "actions has shape {shape:?}: expected ({n}, {width})"
            )));
        }
        let a = actions.as_array();
        let rows: Vec<Vec<f64>> = a.rows().into_iter().map(|r| r.to_vec()).collect();
        // check every action before any environment moves: a bad one leaves all as they were
        for (j, (e, r)) in st.envs.iter().zip(&rows).enumerate() {
            if !e.reset_next {
                e.runner
                    .check_action(r)
                    .map_err(|err| PyValueError::new_err(format!("env {j}: {}", err.value(py))))?;
            }
        }
        // the trials to start, in environment order (deterministic whatever the threads)
        let mut starts = vec![None; n];
        for (j, e) in st.envs.iter().enumerate() {
            if e.reset_next {
                starts[j] = Some(st.next_index[j]);
                st.next_index[j] += n;
            }
        }
        let (rig, settings, seed) = (&self.rig, &self.settings, st.seed);
        let envs = &mut st.envs;
        let results: Vec<PyResult<bool>> = py.detach(|| {
            self.pool.install(|| {
                envs.par_iter_mut()
                    .zip(rows.par_iter())
                    .zip(starts.par_iter())
                    .map(|((e, r), start)| match start {
                        Some(i) => {
                            *e = fresh(rig, settings, seed, *i)?;
                            Ok(true)
                        }
                        None => {
                            e.runner.step(r)?;
                            e.reset_next = e.runner.is_done();
                            Ok(false)
                        }
                    })
                    .collect()
            })
        });
        let mut was_reset = Vec::with_capacity(n);
        for (j, r) in results.into_iter().enumerate() {
            was_reset.push(r.map_err(|err| PyRuntimeError::new_err(format!("env {j}: {}", err.value(py))))?);
        }
        let status = PyDict::new(py);
        let envs = &st.envs;
        let flags = |f: &dyn Fn(&Runner) -> bool| -> Vec<bool> { envs.iter().map(|e| f(&e.runner)).collect() };
        status.set_item(
            "terminated",
            PyArray1::from_vec(py, flags(&|r| r.is_done() && r.terminated())),
        )?;
        status.set_item("truncated", PyArray1::from_vec(py, flags(&|r| r.truncated())))?;
        status.set_item("legal_return", PyArray1::from_vec(py, flags(&|r| r.legal_return())))?;
        let closest: Vec<f64> = envs.iter().map(|e| e.runner.closest_m()).collect();
        status.set_item("closest_m", PyArray1::from_vec(py, closest))?;
        let landing: Vec<f64> = envs
            .iter()
            .map(|e| e.runner.landing_error_m().unwrap_or(f64::NAN))
            .collect();
        status.set_item("landing_error_m", PyArray1::from_vec(py, landing))?;
        status.set_item("reset", PyArray1::from_vec(py, was_reset))?;
        let trials: Vec<u64> = envs.iter().map(|e| e.runner.index() as u64).collect();
        status.set_item("trial", PyArray1::from_vec(py, trials))?;
        Ok((self.observations(py, st)?, status))
    }

    /// The records of the environments' current trials (as `trials.csv` has them).
    fn records<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for e in &self.lock().envs {
            l.append(record_dict(py, e.runner.record_fields())?)?;
        }
        Ok(l)
    }
}
