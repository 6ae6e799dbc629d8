//! `pingpong trajectory`: one Ruckig plan (the planner's `control::trajectory`) from a JSON
//! request whose fields are named as Ruckig's `InputParameter`, so that the same request can
//! be given to the official Ruckig (tests/ruckig_crosscheck.py does).

use control::trajectory::{JointTrajectory, Sample, TrajectoryLimits};
use serde::Deserialize;

/// The request: the current state, the target state, the limits, an optional minimum
/// duration and position limits, and the times (s from the start) to sample the plan at.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Request {
    pub current_position: Vec<f64>,
    pub current_velocity: Vec<f64>,
    pub current_acceleration: Vec<f64>,
    pub target_position: Vec<f64>,
    pub target_velocity: Vec<f64>,
    pub max_velocity: Vec<f64>,
    pub max_acceleration: Vec<f64>,
    pub max_jerk: Vec<f64>,
    #[serde(default)]
    pub min_position: Option<Vec<f64>>,
    #[serde(default)]
    pub max_position: Option<Vec<f64>>,
    #[serde(default)]
    pub minimum_duration: Option<f64>,
    #[serde(default)]
    pub times: Vec<f64>,
}

/// The plan's duration and its (position, velocity, acceleration) at each requested time.
pub fn plan(file: &str, text: &str) -> Result<serde_json::Value, String> {
    let r: Request = serde_json::from_str(text).map_err(|e| format!("{file}: {e}"))?;
    let dof = r.current_position.len();
    let fields = [
        ("current_velocity", &r.current_velocity),
        ("current_acceleration", &r.current_acceleration),
        ("target_position", &r.target_position),
        ("target_velocity", &r.target_velocity),
        ("max_velocity", &r.max_velocity),
        ("max_acceleration", &r.max_acceleration),
        ("max_jerk", &r.max_jerk),
    ];
    for (name, v) in fields.iter().copied().chain(r.min_position.iter().map(|v| ("min_position", v))).chain(r.max_position.iter().map(|v| ("max_position", v))) {
        if v.len() != dof {
            return Err(format!("{file}: {name} has {} values, current_position {dof}: all must have one per joint", v.len()));
        }
    }
    for (name, v) in [("max_velocity", &r.max_velocity), ("max_acceleration", &r.max_acceleration), ("max_jerk", &r.max_jerk)] {
        if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
            return Err(format!("{file}: {name} holds {x}: limits must be positive and finite"));
        }
    }
    let limits = TrajectoryLimits {
        lower: r.min_position.clone().unwrap_or_else(|| vec![f64::NEG_INFINITY; dof]),
        upper: r.max_position.clone().unwrap_or_else(|| vec![f64::INFINITY; dof]),
        velocity: r.max_velocity.clone(),
        acceleration: r.max_acceleration.clone(),
        jerk: r.max_jerk.clone(),
    };
    let from = Sample { q: r.current_position.clone(), qd: r.current_velocity.clone(), qdd: r.current_acceleration.clone() };
    let t = JointTrajectory::plan(0, &from, &r.target_position, &r.target_velocity, &limits, r.minimum_duration.unwrap_or(0.0)).map_err(|e| format!("{file}: {e}"))?;
    let samples: Vec<serde_json::Value> = r
        .times
        .iter()
        .map(|&s| {
            let x = t.at_seconds(s);
            serde_json::json!({ "t": s, "position": x.q, "velocity": x.qd, "acceleration": x.qdd })
        })
        .collect();
    Ok(serde_json::json!({ "duration": t.duration_s(), "samples": samples }))
}
