//! A closed-loop trial as model + data, MuJoCo's `mj_step(m, d)` shape: the immutable [`Rig`]
//! (world, arm, cameras, the configuration) and the mutable [`TrialState`] it advances. One
//! virtual clock in integer microseconds; a discrete-event loop over the components, ties at
//! the same microsecond resolved in the order of this table (docs/architecture.md §2):
//!
//! | stage         | when                      | `TrialState` method |
//! |---------------|---------------------------|---------------------|
//! | physics       | every `dt_us` (advances the world from t to t + dt) | `physics` |
//! | event cameras | lazily, up to the instant a perception cycle samples | (inside `sample`) |
//! | perception    | when its cycle completes: publish at t_out, then sample the next | `perception_stage` |
//! | policy        | every 500 us (2 kHz)      | `policy_tick` |
//! | command latch | every 5 ms (200 Hz)       | `latch` |
//!
//! The arm controller runs inside each physics step on the latched command. The policy reads
//! the arm's encoders as of the latest physics instant not after now. Nothing here reads the
//! wall clock except the `measured` latency model. [`TrialState::step_until`] advances a
//! trial to any instant (a caller can run one command period and look at it);
//! [`run_trial`] runs one to its end, as a batch does.

mod calibration;
mod components;
mod history;
mod perception;
mod record;
mod rig;
pub mod scene;
mod seeds;
mod state;

pub use calibration::Calibration;
pub use components::{
    Components, PolicyFactory, TrackerCheckError, TrackerFactory, builtin_policy, check_tracker, configured_policy,
    configured_trackers,
};
pub use history::History;
pub use record::{CycleTrace, Frame, Trace, TrialRecord};
pub use rig::{BUILTIN_ARMS, Rig};
pub use seeds::trial_seed;
pub use state::TrialState;

use ::perception::Fault;

/// The policy's period (2 kHz).
pub const POLICY_PERIOD_US: i64 = 500;
/// The command latch's period (200 Hz).
pub const COMMAND_PERIOD_US: i64 = 5_000;

/// Runs trial `index` with seed `seed` on the rig with its configured policy and trackers.
/// `trace`, if given, records the clock. Panics if the tracker faults, which only an external
/// tracker can: use [`try_run_trial`] for those.
pub fn run_trial(rig: &Rig, index: usize, seed: u64, trace: Option<&mut Trace>) -> TrialRecord {
    try_run_trial(rig, Components::configured(), index, seed, trace)
        .unwrap_or_else(|why| panic!("trial {index}: {why}"))
}

/// [`run_trial`] with the given components, failing with the message of a tracker that could
/// not be started or faulted during the trial.
pub fn try_run_trial(
    rig: &Rig,
    components: Components<'_>,
    index: usize,
    seed: u64,
    trace: Option<&mut Trace>,
) -> Result<TrialRecord, Fault> {
    let mut state = TrialState::new(rig, components, index, seed, trace.is_some())?;
    state.run()?;
    let (record, traced) = state.finish();
    if let (Some(out), Some(t)) = (trace, traced) {
        *out = t;
    }
    Ok(record)
}
