//! What a trial runs that a user may bring: the policy and the trackers. The configured ones
//! are built from the rig's configuration (`policy.name`, `perception.tracker.kind`); a Rust
//! user passes factories of their own to the batch API instead, without editing the product.

use super::rig::Rig;
use crate::config::{PolicyKind, Source};
use control::Policy;
use control::blocker::Blocker;
use control::estimator::Stamp;
use control::planner::Planner;
use perception::external::{CameraInfo, ExternalTracker};
use perception::{Fault, Tracker, TrackerKind};

/// Builds a fresh policy for a trial on the rig (called once per trial, from any thread).
pub type PolicyFactory = dyn Fn(&Rig) -> Box<dyn Policy> + Sync;

/// Builds a fresh tracker per camera of the rig (two) for a trial with event perception
/// (called once per trial, from any thread). Fails when a tracker cannot be started.
pub type TrackerFactory = dyn Fn(&Rig) -> Result<Vec<Box<dyn Tracker>>, Fault> + Sync;

/// The policy and tracker factories a trial runs with.
#[derive(Clone, Copy)]
pub struct Components<'a> {
    pub policy: &'a PolicyFactory,
    pub trackers: &'a TrackerFactory,
}

impl Components<'static> {
    /// The policy and trackers the rig's configuration names.
    pub fn configured() -> Self {
        Self {
            policy: &configured_policy,
            trackers: &configured_trackers,
        }
    }
}

impl<'a> Components<'a> {
    /// The configured trackers with `policy` in place of the configured policy.
    pub fn with_policy(policy: &'a PolicyFactory) -> Self {
        Self {
            policy,
            trackers: &configured_trackers,
        }
    }
}

/// A fresh policy of the configured kind (`policy.name`).
pub fn configured_policy(rig: &Rig) -> Box<dyn Policy> {
    builtin_policy(rig, rig.cfg.policy.name)
}

/// A fresh built-in policy of kind `kind`, with the rig's `policy` parameters.
pub fn builtin_policy(rig: &Rig, kind: PolicyKind) -> Box<dyn Policy> {
    let p = &rig.cfg.policy;
    let stamp = match kind {
        PolicyKind::Planner => Stamp::Arrival,
        PolicyKind::PlannerKf | PolicyKind::PaperBlocker => Stamp::Capture,
    };
    let planner = Planner::new(
        p.planner.clone(),
        rig.chain.clone(),
        rig.limits.clone(),
        rig.ready_q.clone(),
        stamp,
    );
    match kind {
        PolicyKind::PaperBlocker => Box::new(Blocker::new(
            rig.chain.clone(),
            rig.limits.clone(),
            planner.trajectory_limits().clone(),
            rig.ready_q.clone(),
            p.planner.hit_plane_y,
            p.blocker_pitch_deg,
            p.planner.replan_period_us,
        )),
        PolicyKind::PlannerKf | PolicyKind::Planner => Box::new(planner),
    }
}

/// The configured tracker (`perception.tracker.kind`) for each of the rig's two cameras, built
/// for the rig's sensor; an external tracker is one process serving both (a network loads
/// once), started per trial.
pub fn configured_trackers(rig: &Rig) -> Result<Vec<Box<dyn Tracker>>, Fault> {
    let tc = &rig.cfg.perception.tracker;
    match tc.kind.build(rig.sensor_size(), &tc.centroid()) {
        Some(first) => Ok(vec![
            first,
            tc.kind.build(rig.sensor_size(), &tc.centroid()).expect("in-process"),
        ]),
        None => Ok(spawn_external(rig)
            .map_err(|e| Fault(e.0))?
            .into_iter()
            .map(|t| Box::new(t) as Box<dyn Tracker>)
            .collect()),
    }
}

/// The configured external tracker for the rig's two cameras (one process).
fn spawn_external(rig: &Rig) -> Result<Vec<ExternalTracker>, perception::external::StartError> {
    let p = &rig.cfg.perception;
    let info = |id| CameraInfo {
        id,
        width: rig.cfg.camera.width,
        height: rig.cfg.camera.height,
    };
    ExternalTracker::spawn(
        &p.tracker.external(),
        &[info(0), info(1)],
        (p.window_ms * 1000.0).round() as i64,
    )
}

/// The configured external tracker cannot be started (a configuration error).
#[derive(Debug, thiserror::Error)]
#[error("perception.tracker.command: {0}")]
pub struct TrackerCheckError(pub perception::external::StartError);

/// Starts the configured external tracker once and completes its handshake, so that a
/// command that cannot run is reported as bad configuration before any trial; Ok for the
/// in-process trackers.
pub fn check_tracker(rig: &Rig) -> Result<(), TrackerCheckError> {
    let p = &rig.cfg.perception;
    if p.source != Source::Events || p.tracker.kind != TrackerKind::External {
        return Ok(());
    }
    spawn_external(rig).map(drop).map_err(TrackerCheckError)
}
