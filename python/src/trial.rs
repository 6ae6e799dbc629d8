//! One trial stepped from Python: the product's `TrialState` (borrowing its rig, hence the
//! self-referential cell) advanced one decision period per step, with the policy seat the
//! actions go to.

use crate::driven::{Seat, Slot, Source};
use crate::guarded;
use crate::observation::{Observation, row};
use crate::simulator::Simulator;
use control::estimator::Stamp;
use control::hit::{HitRequest, Hitter};
use control::planner::{PlanOffset, Planner};
use experiments::batch::{CSV_HEADER, csv_row};
use experiments::config::PolicyKind;
use experiments::trial::{
    COMMAND_PERIOD_US, Components, POLICY_PERIOD_US, Rig, Trace, TrialRecord, TrialState, builtin_policy,
};
use numpy::PyArrayMethods;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Arc, Mutex};

type State<'a> = TrialState<'a>;

self_cell::self_cell!(
    /// A trial state and the rig it borrows, owned together.
    struct Episode {
        owner: Arc<Rig>,
        #[covariant]
        dependent: State,
    }
);

/// The built-in planner of kind `kind` (planner-kf or planner) with the rig's parameters.
fn planner_of(rig: &Rig, kind: PolicyKind) -> Planner {
    let stamp = if kind == PolicyKind::Planner {
        Stamp::Arrival
    } else {
        Stamp::Capture
    };
    Planner::new(
        rig.cfg.policy.planner.clone(),
        rig.chain.clone(),
        rig.limits.clone(),
        rig.ready_q.clone(),
        stamp,
    )
}

/// How the environment's actions drive the arm.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ActionKind {
    /// Joint position and velocity targets, the servo's command: [q (n), qd (n)].
    Joint,
    /// A correction of the built-in planner's hit plans: [dt_ms, dx, dy, dz (m), tilt (rad),
    /// dspeed (m/s)].
    Residual,
    /// No action: the built-in policy plays (for evaluation and comparison).
    Builtin,
    /// A hit plan [t_hit (s since launch), bat centre x, y, z (m), face normal nx, ny, nz,
    /// bat speed along the normal (m/s)], executed by the product's IK and Ruckig; a t_hit not
    /// after now, or a zero normal, asks for nothing new.
    Hit,
}

/// The hit action's bounds after t_hit: the bat centre's box (m), the normal's components,
/// the speed (m/s).
pub(crate) const HIT_BOUNDS: [(&str, f64, f64); 7] = [
    ("x", -1.0, 1.0),
    ("y", -2.6, -0.9),
    ("z", -0.3, 1.0),
    ("nx", -1.0, 1.0),
    ("ny", -1.0, 1.0),
    ("nz", -1.0, 1.0),
    ("speed", 0.0, 8.0),
];

impl ActionKind {
    pub fn parse(s: &str) -> PyResult<Self> {
        match s {
            "joint" => Ok(Self::Joint),
            "residual" => Ok(Self::Residual),
            "builtin" => Ok(Self::Builtin),
            "hit" => Ok(Self::Hit),
            _ => Err(PyValueError::new_err(format!(
                "action={s:?} is unknown: allowed \"joint\", \"hit\", \"residual\", \"builtin\""
            ))),
        }
    }

    /// The action's length for an arm of `dof` joints.
    pub fn width(self, dof: usize) -> usize {
        match self {
            Self::Joint => 2 * dof,
            Self::Residual => 6,
            Self::Builtin => 0,
            Self::Hit => 8,
        }
    }
}

/// The residual action's elements and bounds: the hit time (ms), the hit point (m), the
/// face's tilt about x (rad), the bat speed (m/s).
pub(crate) const RESIDUAL_BOUNDS: [(&str, f64, f64); 6] = [
    ("dt_ms", -30.0, 30.0),
    ("dx", -0.1, 0.1),
    ("dy", -0.1, 0.1),
    ("dz", -0.1, 0.1),
    ("tilt", -0.5, 0.5),
    ("dspeed", -2.0, 2.0),
];

/// What the ball is observed as.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Observe {
    /// The latest estimate perception published (what the built-in policies see).
    Estimate,
    /// The ground-truth ball at the latest physics instant (the ablation).
    Truth,
}

impl Observe {
    pub fn parse(s: &str) -> PyResult<Self> {
        match s {
            "estimate" => Ok(Self::Estimate),
            "truth" => Ok(Self::Truth),
            _ => Err(PyValueError::new_err(format!(
                "observe={s:?} is unknown: allowed \"estimate\", \"truth\""
            ))),
        }
    }
}

/// The settings every trial of an environment shares.
#[derive(Clone, Debug)]
pub(crate) struct Settings {
    pub action: ActionKind,
    pub observe: Observe,
    /// The decision period: 5000 us (200 Hz, one command period) or 500 us (2 kHz, one tick).
    pub period_us: i64,
    /// K, the estimates of the observation's history.
    pub history: usize,
    /// The built-in policy of `Builtin` and `Residual` (default: the configured one).
    pub policy: Option<PolicyKind>,
}

impl Settings {
    pub fn new(action: &str, observe: &str, decision_hz: u32, history: usize, policy: Option<&str>) -> PyResult<Self> {
        let period_us = match decision_hz {
            200 => COMMAND_PERIOD_US,
            2000 => POLICY_PERIOD_US,
            _ => {
                return Err(PyValueError::new_err(format!(
                    "decision_hz={decision_hz} is not allowed: 200 (one command period a step) or 2000 (one policy tick)"
                )));
            }
        };
        if history > 1000 {
            return Err(PyValueError::new_err(format!(
                "history={history} is out of range: allowed 0 ..= 1000"
            )));
        }
        let policy = policy
            .map(|p| {
                p.parse::<PolicyKind>()
                    .map_err(|e| PyValueError::new_err(format!("policy: {e}")))
            })
            .transpose()?;
        Ok(Self {
            action: ActionKind::parse(action)?,
            observe: Observe::parse(observe)?,
            period_us,
            history,
            policy,
        })
    }
}

/// A trial and its policy seat: the state the Python classes wrap.
pub(crate) struct Runner {
    episode: Episode,
    slot: Arc<Mutex<Slot>>,
    settings: Settings,
    index: usize,
    /// The closest bat-to-ball centre distance seen at a decision instant (m).
    closest_m: f64,
    /// Set when a step failed (a tracker fault, an internal error): reset before stepping on.
    failed: bool,
}

impl Runner {
    /// Trial `index` of the batch seeded `seed`, advanced to its first decision (t = 0).
    pub fn new(rig: Arc<Rig>, settings: &Settings, seed: u64, index: usize, tracing: bool) -> PyResult<Self> {
        let slot = Arc::new(Mutex::new(Slot {
            keep: settings.history,
            ..Default::default()
        }));
        let seat_slot = slot.clone();
        let kind = settings.action;
        let builtin = settings.policy;
        let traj_limits = crate::simulator::trajectory_limits(&rig);
        let kind_of = move |rig: &Rig| builtin.unwrap_or(rig.cfg.policy.name);
        if kind == ActionKind::Residual && kind_of(&rig) == PolicyKind::PaperBlocker {
            return Err(PyValueError::new_err(
                "action=\"residual\" corrects the planner's hits: policy must be planner-kf or planner, not paper-blocker",
            ));
        }
        let policy = move |rig: &Rig| -> Box<dyn control::Policy> {
            let source = match kind {
                ActionKind::Joint => Source::Joint,
                ActionKind::Builtin => Source::Builtin(builtin_policy(rig, kind_of(rig))),
                ActionKind::Residual => Source::Residual(Box::new(planner_of(rig, kind_of(rig)))),
                ActionKind::Hit => Source::Hit(Box::new(Hitter::new(
                    rig.chain.clone(),
                    rig.limits.clone(),
                    traj_limits.clone(),
                    rig.ready_q.clone(),
                ))),
            };
            Box::new(Seat {
                slot: seat_slot.clone(),
                source,
            })
        };
        let components = Components::with_policy(&policy);
        let trial_seed = experiments::trial::trial_seed(seed, index as u64);
        let episode = Episode::try_new(rig, |rig| TrialState::new(rig, components, index, trial_seed, tracing))
            .map_err(|e| PyRuntimeError::new_err(format!("trial {index}: {e}")))?;
        let mut r = Self {
            episode,
            slot,
            settings: settings.clone(),
            index,
            closest_m: f64::INFINITY,
            failed: false,
        };
        r.advance(0)?;
        Ok(r)
    }

    fn rig(&self) -> &Rig {
        self.episode.borrow_owner()
    }

    fn state(&self) -> &TrialState<'_> {
        self.episode.borrow_dependent()
    }

    pub fn index(&self) -> usize {
        self.index
    }

    pub fn dof(&self) -> usize {
        self.rig().ready_q.len()
    }

    /// Checks an action against its space: the right length, finite, within bounds; the
    /// error names the element and what is allowed.
    pub fn check_action(&self, a: &[f64]) -> PyResult<()> {
        let n = self.dof();
        let want = self.settings.action.width(n);
        if a.len() != want {
            return Err(PyValueError::new_err(format!(
                "action has {} values: expected {want} ({})",
                a.len(),
                match self.settings.action {
                    ActionKind::Joint => format!("q[0..{n}] then qd[0..{n}]"),
                    ActionKind::Residual => "dt_ms, dx, dy, dz, tilt, dspeed".into(),
                    ActionKind::Builtin => "none: the built-in policy plays".into(),
                    ActionKind::Hit => "t_hit, x, y, z, nx, ny, nz, speed".into(),
                }
            )));
        }
        let l = &self.rig().limits;
        for (i, &v) in a.iter().enumerate() {
            let (name, lo, hi) = match self.settings.action {
                ActionKind::Joint if i < n => (format!("q[{i}]"), l.lower[i], l.upper[i]),
                ActionKind::Joint => (format!("qd[{}]", i - n), -l.velocity[i - n], l.velocity[i - n]),
                ActionKind::Hit if i == 0 => ("t_hit".into(), 0.0, self.rig().cfg.trial.max_duration_s),
                ActionKind::Hit => {
                    let (name, lo, hi) = HIT_BOUNDS[i - 1];
                    (name.into(), lo, hi)
                }
                _ => {
                    let (name, lo, hi) = RESIDUAL_BOUNDS[i];
                    (name.into(), lo, hi)
                }
            };
            // a trajectory sampled at a limit may pass it by a rounding error: 1e-9 relative
            let slack = |b: f64| 1e-9 * b.abs().max(1.0);
            if !(v >= lo - slack(lo) && v <= hi + slack(hi)) {
                return Err(PyValueError::new_err(format!(
                    "action[{i}] ({name}) = {v}: allowed {lo} ..= {hi}"
                )));
            }
        }
        Ok(())
    }

    /// Hands the (checked) action to the seat for the tick at now.
    pub fn apply(&mut self, a: &[f64]) {
        let n = self.dof();
        let mut slot = self.slot.lock().expect("slot");
        match self.settings.action {
            ActionKind::Joint => slot.command = Some((a[..n].to_vec(), a[n..].to_vec())),
            ActionKind::Residual => {
                slot.offset = PlanOffset {
                    dt_us: (a[0] * 1e3).round() as i64,
                    position_m: [a[1], a[2], a[3]],
                    tilt_rad: a[4],
                    speed_m_s: a[5],
                }
            }
            ActionKind::Builtin => {}
            ActionKind::Hit => {
                let t_hit_us = (a[0] * 1e6).round() as i64;
                let normal_ok = a[4..7].iter().map(|v| v * v).sum::<f64>() > 1e-18;
                if t_hit_us > self.state().now_us() && normal_ok {
                    slot.hit = Some(HitRequest {
                        t_hit_us,
                        bat_xyz: [a[1], a[2], a[3]],
                        normal: [a[4], a[5], a[6]],
                        speed: a[7],
                    });
                }
            }
        }
    }

    /// Advances to the decision at `t_us`: every stage before it and, at it, those before the
    /// policy tick. Fails (and marks the trial failed) on a tracker fault or an internal error.
    pub fn advance(&mut self, t_us: i64) -> PyResult<()> {
        let index = self.index;
        let r = guarded("step", || {
            self.episode
                .with_dependent_mut(|_, s| s.step_to_tick(t_us))
                .map_err(|e| PyRuntimeError::new_err(format!("trial {index}: {e} (the trial is over: call reset)")))
        });
        if r.is_err() {
            self.failed = true;
        }
        let s = self.state();
        let d = if s.referee().bat_contact().is_some() {
            0.0
        } else {
            (s.arm().bat().center.coords - s.ball().p).norm()
        };
        self.closest_m = self.closest_m.min(d);
        r
    }

    /// Runs the trial to its end inside Rust (no action: for `builtin`, and the benchmark's
    /// loop without a Python call per step).
    pub fn run_to_end(&mut self) -> PyResult<()> {
        let horizon = self.state().horizon_us();
        self.advance(horizon)
    }

    /// One step: the action to the seat, then on to the next decision.
    pub fn step(&mut self, a: &[f64]) -> PyResult<()> {
        if self.failed {
            return Err(PyRuntimeError::new_err(
                "the trial failed in an earlier step: call reset before stepping again",
            ));
        }
        if self.is_done() {
            return Err(PyRuntimeError::new_err("the trial is over: call reset"));
        }
        self.check_action(a)?;
        self.apply(a);
        let next = self.now_us() + self.settings.period_us;
        self.advance(next)
    }

    pub fn now_us(&self) -> i64 {
        self.state().now_us()
    }

    pub fn is_done(&self) -> bool {
        self.state().is_done()
    }

    /// Classified by the referee (else, once done, the horizon cut it).
    pub fn terminated(&self) -> bool {
        self.state().referee().outcome().is_some()
    }

    pub fn truncated(&self) -> bool {
        self.is_done() && !self.terminated()
    }

    pub fn outcome(&self) -> Option<&'static str> {
        self.state().referee().outcome().map(|o| o.as_str())
    }

    pub fn legal_return(&self) -> bool {
        self.state().referee().outcome() == Some(sim::outcome::Outcome::LegalReturn)
    }

    pub fn closest_m(&self) -> f64 {
        self.closest_m
    }

    /// Distance from the return's landing point to the landing target (m), once it landed on
    /// the opponent's side (y > 0) of the table or the floor; infinite for a landing on the
    /// robot's own side.
    pub fn landing_error_m(&self) -> Option<f64> {
        let t = self.rig().cfg.policy.planner.target_xy;
        let l = self.state().referee().landing()?;
        Some(if l.p.y > 0.0 {
            ((l.p.x - t[0]).powi(2) + (l.p.y - t[1]).powi(2)).sqrt()
        } else {
            f64::INFINITY
        })
    }

    pub fn failed(&self) -> bool {
        self.failed
    }

    /// The record and the trace (if traced) of the trial, which is over: it cannot step on.
    pub fn take(&mut self) -> (TrialRecord, Option<Trace>) {
        self.failed = true;
        let record = self.state().record();
        let trace = self.episode.with_dependent_mut(|_, s| s.take_trace());
        (record, trace)
    }

    /// The events each camera's tracker was given in the cycle of the latest estimate: per
    /// camera, rows [t_us, x, y, on] (empty before the first estimate and with the oracle).
    pub fn event_windows(&self) -> Vec<Vec<[i64; 4]>> {
        let s = self.state();
        let Some(e) = s.latest_estimate() else {
            return vec![Vec::new(), Vec::new()];
        };
        (0..2)
            .map(|k| {
                s.event_window(k, e.t_in_us)
                    .iter()
                    .map(|v| [v.t_us, v.x as i64, v.y as i64, v.on as i64])
                    .collect()
            })
            .collect()
    }

    /// The true scene now: the ball's centre, the bat's centre and face normal, the arm's
    /// skeleton (base to tip), for pictures.
    pub fn scene(&self) -> ([f64; 3], [f64; 3], [f64; 3], Vec<[f64; 3]>) {
        let s = self.state();
        let bat = s.arm().bat();
        let skeleton = self.rig().chain.skeleton(&s.arm().q());
        (s.ball().p.into(), bat.center.coords.into(), bat.normal.into(), skeleton)
    }

    /// The observation at now (the inputs of the tick at now).
    pub fn observe(&self, out: &mut Observation) {
        let s = self.state();
        let now = s.now_us();
        let (q, qd) = s.encoders();
        out.q.clear();
        out.q.extend_from_slice(q);
        out.qd.clear();
        out.qd.extend_from_slice(qd);
        out.time = now as f64 * 1e-6;
        let k = self.settings.history;
        out.history.clear();
        match self.settings.observe {
            Observe::Estimate => {
                let latest = s.latest_estimate();
                out.set_estimate(now, latest);
                // the estimates earlier ticks saw, and the latest if the tick at now is its first
                let slot = self.slot.lock().expect("slot");
                let key = |e: &vocabulary::Estimate| (e.t_in_us, e.t_out_us);
                let fresh = latest.filter(|l| slot.seen.back().map(key) != Some(key(l)));
                let seen: Vec<&vocabulary::Estimate> = slot.seen.iter().chain(fresh).collect();
                let from = seen.len().saturating_sub(k);
                out.history.resize(k - (seen.len() - from), [0.0; 6]);
                out.history
                    .extend(seen[from..].iter().map(|e| row(now, e.t_in_us, e.t_out_us, e.xyz)));
            }
            Observe::Truth => {
                // the ball at the latest physics instant not after now, and the K before it
                let dt = self.rig().cfg.trial.dt_us;
                let t_phys = now.div_euclid(dt) * dt;
                let at = |t: i64| -> [f64; 3] { s.history().at(t as f64).coords.into() };
                let truth = vocabulary::Estimate {
                    t_in_us: t_phys,
                    t_out_us: t_phys,
                    xyz: at(t_phys),
                    boxes: Vec::new(),
                };
                out.set_estimate(now, Some(&truth));
                for j in (0..k).rev() {
                    let t = t_phys - j as i64 * dt;
                    out.history.push(if t < 0 { [0.0; 6] } else { row(now, t, t, at(t)) });
                }
            }
        }
    }

    /// The trial's record as `trials.csv` has it, as (column, value) pairs (numbers parsed,
    /// empty cells None).
    pub fn record_fields(&self) -> Vec<(&'static str, Option<String>)> {
        let rec = self.state().record();
        let row = csv_row(&rec);
        CSV_HEADER
            .split(',')
            .zip(row.trim_end().split(','))
            .map(|(k, v)| (k, (!v.is_empty()).then(|| v.to_string())))
            .collect()
    }
}

/// The record's integer columns.
const INT_COLUMNS: &[&str] = &[
    "trial",
    "seed",
    "cycles",
    "estimates",
    "events",
    "unreachable_plans",
    "arm_table_steps",
];

/// A record's fields as a dict: numbers as floats (trial and seed as ints), text as str.
pub(crate) fn record_dict<'py>(
    py: Python<'py>,
    fields: Vec<(&'static str, Option<String>)>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in fields {
        match v {
            None => d.set_item(k, py.None())?,
            Some(v) if INT_COLUMNS.contains(&k) => d.set_item(
                k,
                v.parse::<u64>()
                    .map_err(|e| PyRuntimeError::new_err(format!("{k}: {e}")))?,
            )?,
            Some(v) => match v.parse::<f64>() {
                Ok(x) => d.set_item(k, x)?,
                Err(_) => d.set_item(k, v)?,
            },
        }
    }
    Ok(d)
}

/// A finished trial's record and, if it was traced, its trace (for `write_batch`).
#[pyclass(frozen, module = "pingpong._core")]
pub struct Record {
    pub(crate) record: TrialRecord,
    pub(crate) trace: Option<Trace>,
}

#[pymethods]
impl Record {
    #[getter]
    fn trial(&self) -> usize {
        self.record.trial
    }
    #[getter]
    fn outcome(&self) -> &'static str {
        self.record.outcome.as_str()
    }
    #[getter]
    fn traced(&self) -> bool {
        self.trace.is_some()
    }
}

/// One closed-loop trial stepped a decision period at a time (the native half of
/// `pingpong.TableTennisEnv`).
#[pyclass(module = "pingpong._core")]
pub struct Trial {
    // a Python object may be shared between threads: the trial is stepped by one at a time
    inner: Mutex<(Runner, Observation)>,
}

impl Trial {
    fn with<T>(&self, f: impl FnOnce(&mut Runner, &mut Observation) -> T) -> T {
        let mut g = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        let (r, o) = &mut *g;
        f(r, o)
    }
}

#[pymethods]
impl Trial {
    /// Trial `index` of the batch seeded `seed` (the launch, camera noise and latency draws
    /// of `pingpong batch --seed SEED` trial INDEX), at its first decision.
    /// `trace` records the trial's clock for a rerun replay (`take_record`).
    #[new]
    #[pyo3(signature = (simulator, seed, index, action="joint", observe="estimate", decision_hz=200, history=8, policy=None, trace=false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        simulator: &Simulator,
        seed: u64,
        index: usize,
        action: &str,
        observe: &str,
        decision_hz: u32,
        history: usize,
        policy: Option<&str>,
        trace: bool,
    ) -> PyResult<Self> {
        let settings = Settings::new(action, observe, decision_hz, history, policy)?;
        let rig = simulator.rig.clone();
        let runner = py.detach(|| guarded("reset", || Runner::new(rig, &settings, seed, index, trace)))?;
        Ok(Self {
            inner: Mutex::new((runner, Observation::default())),
        })
    }

    /// Applies `action` at the current decision and advances to the next (the GIL released).
    /// Raises ValueError for an action outside its space, RuntimeError for a tracker fault.
    #[pyo3(signature = (action=None))]
    fn step(&self, py: Python<'_>, action: Option<numpy::PyReadonlyArray1<'_, f64>>) -> PyResult<()> {
        let a: Vec<f64> = match &action {
            Some(a) => a.as_slice()?.to_vec(),
            None => Vec::new(),
        };
        py.detach(|| self.with(|r, _| r.step(&a)))
    }

    /// Runs the trial to its end in one call (the GIL released): the built-in policy's loop
    /// with no Python per step (`action="builtin"`; with other actions the last one holds).
    fn run_to_end(&self, py: Python<'_>) -> PyResult<()> {
        py.detach(|| self.with(|r, _| r.run_to_end()))
    }

    /// The observation at the current decision, a dict of numpy arrays.
    fn observation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.with(|r, o| {
            r.observe(o);
            o.to_dict(py)
        })
    }

    /// The trial's record as `trials.csv` has it (the outcome: what an end now would give).
    fn record<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        record_dict(py, self.with(|r, _| r.record_fields()))
    }

    /// Ends the trial: its record (and trace) for `write_batch`. The trial cannot step on.
    fn take_record(&self) -> Record {
        let (record, trace) = self.with(|r, _| r.take());
        Record { record, trace }
    }

    #[getter]
    fn index(&self) -> usize {
        self.with(|r, _| r.index())
    }
    /// Simulated time (s).
    #[getter]
    fn time_s(&self) -> f64 {
        self.with(|r, _| r.now_us() as f64 * 1e-6)
    }
    #[getter]
    fn done(&self) -> bool {
        self.with(|r, _| r.is_done())
    }
    #[getter]
    fn terminated(&self) -> bool {
        self.with(|r, _| r.terminated())
    }
    #[getter]
    fn truncated(&self) -> bool {
        self.with(|r, _| r.truncated())
    }
    /// The referee's verdict (`legal_return`, `out`, `net`, `double_bounce`, `miss`), or None.
    #[getter]
    fn outcome(&self) -> Option<&'static str> {
        self.with(|r, _| r.outcome())
    }
    #[getter]
    fn legal_return(&self) -> bool {
        self.with(|r, _| r.legal_return())
    }
    /// The closest bat-ball centre distance at a decision so far (0 once hit), m.
    #[getter]
    fn closest_m(&self) -> f64 {
        self.with(|r, _| r.closest_m())
    }
    /// The landing point's distance to the target, once the return landed (m).
    #[getter]
    fn landing_error_m(&self) -> Option<f64> {
        self.with(|r, _| r.landing_error_m())
    }
    #[getter]
    fn failed(&self) -> bool {
        self.with(|r, _| r.failed())
    }

    /// The events each camera's tracker was given in the cycle of the latest estimate: two
    /// (N, 4) int64 arrays of rows [t_us, x, y, on] (empty before the first estimate and with
    /// the oracle).
    fn event_windows<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, numpy::PyArray2<i64>>>> {
        self.with(|r, _| r.event_windows())
            .into_iter()
            .map(|rows| {
                let n = rows.len();
                let flat: Vec<i64> = rows.into_iter().flatten().collect();
                numpy::PyArray1::from_vec(py, flat).reshape([n, 4])
            })
            .collect()
    }

    /// The true scene now, for pictures: (ball centre, bat centre, bat normal, arm skeleton
    /// points base to tip), metres in the table frame.
    fn scene(&self) -> ([f64; 3], [f64; 3], [f64; 3], Vec<[f64; 3]>) {
        self.with(|r, _| r.scene())
    }
}

/// Checks environment settings without making a trial (ValueError naming the bad one).
#[pyfunction]
#[pyo3(signature = (action="joint", observe="estimate", decision_hz=200, history=8, policy=None))]
pub fn check_settings(
    action: &str,
    observe: &str,
    decision_hz: u32,
    history: usize,
    policy: Option<&str>,
) -> PyResult<()> {
    Settings::new(action, observe, decision_hz, history, policy).map(drop)
}
