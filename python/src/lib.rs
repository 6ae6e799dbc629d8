//! `pingpong._core`: the product's closed loop, stepped from Python. A thin binding: the
//! configuration is loaded as the CLI loads it, the rig built once ([`Simulator`]), and each
//! trial is the product's own `TrialState` ([`Trial`]) advanced one decision period at a time.
//! The Gymnasium environments (`pingpong.TableTennisEnv`, `pingpong.VectorEnv`) are Python
//! classes over these.

mod builtin;
mod driven;
mod motion;
mod observation;
mod outputs;
mod predictor;
mod simulator;
mod trial;
mod vector;

use pyo3::prelude::*;

pub use builtin::BuiltinPolicy;
pub use simulator::Simulator;
pub use trial::Trial;
pub use vector::TrialBatch;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Simulator>()?;
    m.add_class::<Trial>()?;
    m.add_class::<TrialBatch>()?;
    m.add_class::<BuiltinPolicy>()?;
    m.add_class::<motion::Motion>()?;
    m.add_class::<trial::Record>()?;
    m.add_class::<predictor::BallPredictor>()?;
    m.add_function(wrap_pyfunction!(outputs::write_batch, m)?)?;
    m.add_function(wrap_pyfunction!(outputs::write_replay, m)?)?;
    m.add_function(wrap_pyfunction!(simulator::trial_seed, m)?)?;
    m.add_function(wrap_pyfunction!(trial::check_settings, m)?)?;
    m.add_function(wrap_pyfunction!(simulator::perception_presets, m)?)?;
    m.add_function(wrap_pyfunction!(simulator::robots, m)?)?;
    m.add("POLICY_PERIOD_US", experiments::trial::POLICY_PERIOD_US)?;
    m.add("COMMAND_PERIOD_US", experiments::trial::COMMAND_PERIOD_US)?;
    Ok(())
}

/// Runs `f`, turning a Rust panic into a Python `RuntimeError` (never an abort of the
/// interpreter): the caller marks its state unusable until the next reset.
fn guarded<T>(what: &str, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let why = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            Err(pyo3::exceptions::PyRuntimeError::new_err(format!(
                "{what}: internal error: {why} (the trial is over: call reset)"
            )))
        }
    }
}
