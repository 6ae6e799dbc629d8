//! A batch played from Python written as `pingpong batch` writes it: `summary.json`,
//! `trials.csv` and, for traced trials, a rerun replay.

use crate::simulator::Simulator;
use crate::trial::Record;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use std::path::PathBuf;

/// Writes `summary.json` and `trials.csv` of `records` (the batch seeded `seed`, in trial
/// order) into `out`, as `pingpong batch` does, with `policy` as the summary's policy name;
/// with `rerun`, also a replay (.rrd) of the traced records. Returns the summary as JSON.
#[pyfunction]
#[pyo3(signature = (simulator, seed, records, out, policy, rerun=None))]
pub fn write_batch(
    simulator: &Simulator,
    seed: u64,
    records: Vec<Bound<'_, Record>>,
    out: PathBuf,
    policy: &str,
    rerun: Option<PathBuf>,
) -> PyResult<String> {
    let rs: Vec<&Record> = records.iter().map(|r| r.get()).collect();
    for (i, r) in rs.iter().enumerate() {
        if r.record.trial != i {
            return Err(PyValueError::new_err(format!(
                "records[{i}] is trial {}: expected the trials 0 .. {} in order",
                r.record.trial,
                rs.len()
            )));
        }
    }
    let rig = &simulator.rig;
    std::fs::create_dir_all(&out).map_err(|e| PyOSError::new_err(format!("{}: {e}", out.display())))?;
    let plain: Vec<_> = rs.iter().map(|r| r.record.clone()).collect();
    let mut summary = experiments::batch::write_outputs(&out, rig, seed, &plain)
        .map_err(|e| PyOSError::new_err(format!("writing {}: {e}", out.display())))?;
    // the summary names the policy that played, not the configured one
    summary["policy"] = serde_json::json!(policy);
    let text = serde_json::to_string_pretty(&summary).expect("summary serialises") + "\n";
    experiments::output::write_atomic(&out.join("summary.json"), text.as_bytes())
        .map_err(|e| PyOSError::new_err(format!("writing {}: {e}", out.display())))?;
    if let Some(path) = rerun {
        replay(simulator, &rs, &path)?;
    }
    Ok(text)
}

/// Writes a rerun replay (.rrd) of the traced `records` to `path`, as `batch --rerun` does
/// (several trials each under `trialK/`).
#[pyfunction]
pub fn write_replay(simulator: &Simulator, records: Vec<Bound<'_, Record>>, path: PathBuf) -> PyResult<()> {
    let rs: Vec<&Record> = records.iter().map(|r| r.get()).collect();
    replay(simulator, &rs, &path)
}

fn replay(simulator: &Simulator, records: &[&Record], path: &std::path::Path) -> PyResult<()> {
    let traced: Vec<_> = records.iter().filter(|r| r.trace.is_some()).collect();
    if traced.is_empty() {
        return Err(PyValueError::new_err("rerun: no record was traced"));
    }
    let several = traced.len() > 1;
    let replays: Vec<experiments::replay::Replay> = traced
        .iter()
        .map(|r| experiments::replay::Replay {
            prefix: if several {
                format!("trial{}/", r.record.trial)
            } else {
                String::new()
            },
            rig: &simulator.rig,
            trace: r.trace.as_ref().expect("traced"),
            record: &r.record,
        })
        .collect();
    experiments::replay::write(&replays, path)
        .map_err(|e| PyOSError::new_err(format!("writing {}: {e}", path.display())))
}
