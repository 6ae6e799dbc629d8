//! What a trial leaves behind: its record (one row of trials.csv) and, when asked for, the
//! trace of its clock (every policy tick, latch, perception cycle and physics frame).

use sim::ball::BallState;
use sim::launcher::Launch;
use sim::outcome::{Contact, Outcome};
use vocabulary::{BBox, Event};

/// What a test can observe of the clock: every policy tick, latch and perception cycle.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    /// (tick time, (t_in, t_out) of the estimate the policy was given).
    pub policy_ticks: Vec<(i64, Option<(i64, i64)>)>,
    pub latches: Vec<i64>,
    pub cycles: Vec<CycleTrace>,
    /// The world at the end of every physics step.
    pub frames: Vec<Frame>,
    /// Every published estimate: (t_out, position).
    pub estimates: Vec<(i64, [f64; 3])>,
    /// Per published estimate, its distance to the true ball at capture (t_in) and at
    /// publication (t_out, what the policy sees): (t_out, at t_in, at t_out) in m.
    pub estimate_errors: Vec<(i64, f64, f64)>,
    /// The policy's plan each time it changed: (tick time, intent).
    pub intents: Vec<(i64, control::Intent)>,
    /// The ball's true states as the trial's [`History`](super::History) samples them (step ends and both
    /// sides of every contact), spin included.
    pub ball_states: Vec<(i64, BallState)>,
}

/// The true world at one instant (for replays).
#[derive(Clone, Debug)]
pub struct Frame {
    pub t_us: i64,
    pub ball: [f64; 3],
    pub bat: [f64; 3],
    pub bat_normal: [f64; 3],
    /// The arm's base, joint origins and bat centre (from the encoders' q).
    pub arm: Vec<[f64; 3]>,
    /// The encoders' joint angles (rad).
    pub q: Vec<f64>,
}

#[derive(Clone, Debug)]
pub struct CycleTrace {
    pub t_in_us: i64,
    pub t_out_us: i64,
    /// The newest event any tracker of this cycle was given.
    pub newest_event_us: Option<i64>,
    pub published: bool,
    /// Per camera: the tracker's box, and the events of the sampling window it was given.
    pub boxes: Vec<Option<BBox>>,
    pub events: Vec<Vec<Event>>,
    /// Per camera: the true ball's box at t_in.
    pub true_boxes: Vec<Option<BBox>>,
    /// Per camera: the events of the stretch up to t_in that the self-filter dropped (empty
    /// without it).
    pub self_filtered: Vec<Vec<Event>>,
}

/// The result of one trial, one row of trials.csv.
#[derive(Clone, Debug)]
pub struct TrialRecord {
    pub trial: usize,
    pub seed: u64,
    pub launch: Launch,
    pub outcome: Outcome,
    pub duration_s: f64,
    pub bounce: Option<Contact>,
    /// The first bat contact.
    pub contact: Option<Contact>,
    /// The paper's hit: the first bat contact after which the ball left toward the launcher.
    pub hit: Option<Contact>,
    pub landing: Option<Contact>,
    /// Distance from the latest published estimate to the true ball at the bat contact.
    pub est_error_at_contact_m: Option<f64>,
    pub cycles: u32,
    pub estimates: u32,
    pub events: u64,
    /// Latencies of the completed cycles (ms).
    pub latencies_ms: Vec<f64>,
    pub unreachable_plans: u32,
    /// Physics steps in which the table top pushed on the arm or the bat, and the end of the
    /// first of them (us): a policy that drives the arm into the table shows here.
    pub arm_table_steps: u32,
    pub arm_table_first_us: Option<i64>,
}
