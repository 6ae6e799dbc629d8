//! `pingpong batch`: many trials in parallel, deterministic whatever the thread count, and
//! the outputs `summary.json` and `trials.csv` (written atomically).

use crate::stats::{Running, moments, wilson95};
use crate::trial::{Components, Rig, TrialRecord, trial_seed, try_run_trial};
use rayon::prelude::*;
use serde_json::json;
use sim::outcome::Outcome;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

/// Why a batch ended before all its trials ran.
#[derive(Debug)]
pub enum Stopped {
    /// Appending to the journal failed.
    Io(std::io::Error),
    /// The external tracker of trial `trial` could not start or faulted; `records` are the
    /// trials that completed (in trial order, not necessarily contiguous).
    Tracker {
        trial: usize,
        message: String,
        records: Vec<TrialRecord>,
    },
}

/// Runs `n` trials of `rig` with batch seed `seed` on `threads` threads, with the configured
/// policy and trackers; records come back in trial order, each a pure function of (rig,
/// seed, index). Panics if a tracker faults, which only an external one can: use
/// [`try_run`] for those.
pub fn run(rig: &Rig, n: usize, seed: u64, threads: usize, progress: bool) -> Vec<TrialRecord> {
    run_with(rig, Components::configured(), n, seed, threads, progress)
}

/// [`run`] with the given policy and tracker factories (a policy of one's own, say).
pub fn run_with(
    rig: &Rig,
    components: Components<'_>,
    n: usize,
    seed: u64,
    threads: usize,
    progress: bool,
) -> Vec<TrialRecord> {
    try_run(rig, components, n, seed, threads, progress).unwrap_or_else(|e| match e {
        Stopped::Tracker { trial, message, .. } => panic!("trial {trial}: {message}"),
        Stopped::Io(e) => panic!("no journal, yet {e}"),
    })
}

/// [`run_with`], stopping at the first tracker fault with the trials completed so far.
pub fn try_run(
    rig: &Rig,
    components: Components<'_>,
    n: usize,
    seed: u64,
    threads: usize,
    progress: bool,
) -> Result<Vec<TrialRecord>, Stopped> {
    run_journaled(rig, components, n, seed, threads, progress, Vec::new(), None)
}

/// [`try_run`], skipping the trials of `done_records` (from a journal) and appending each
/// new record to `journal` as it finishes. After a fault no new trial starts; the ones
/// running finish and are kept.
#[allow(clippy::too_many_arguments)]
pub fn run_journaled(
    rig: &Rig,
    components: Components<'_>,
    n: usize,
    seed: u64,
    threads: usize,
    progress: bool,
    done_records: Vec<TrialRecord>,
    journal: Option<crate::records::Journal>,
) -> Result<Vec<TrialRecord>, Stopped> {
    let mut records = Vec::with_capacity(n);
    match run_into(
        rig,
        components,
        n,
        seed,
        threads,
        progress,
        done_records,
        journal,
        |r| records.push(r),
    ) {
        Ok(()) => Ok(records),
        Err(Stopped::Tracker { trial, message, .. }) => Err(Stopped::Tracker {
            trial,
            message,
            records,
        }),
        Err(e) => Err(e),
    }
}

/// Records waiting for their turn: `sink` sees them in trial order, so it can add up and
/// write as they come, and the batch holds only the few that finished early.
struct InOrder<F> {
    next: usize,
    waiting: BTreeMap<usize, TrialRecord>,
    sink: F,
}

impl<F: FnMut(TrialRecord)> InOrder<F> {
    fn put(&mut self, r: TrialRecord) {
        self.waiting.insert(r.trial, r);
        while let Some(r) = self.waiting.remove(&self.next) {
            (self.sink)(r);
            self.next += 1;
        }
    }

    /// After a fault: the rest, in order, past the gaps.
    fn drain(&mut self) {
        for (_, r) in std::mem::take(&mut self.waiting) {
            (self.sink)(r);
        }
    }
}

/// [`run_journaled`] handing every record (the journal's and the new ones) to `sink` in trial
/// order instead of keeping them; after a fault the sink has every completed trial, and the
/// error's `records` is empty.
#[allow(clippy::too_many_arguments)]
pub fn run_into(
    rig: &Rig,
    components: Components<'_>,
    n: usize,
    seed: u64,
    threads: usize,
    progress: bool,
    done_records: Vec<TrialRecord>,
    journal: Option<crate::records::Journal>,
    sink: impl FnMut(TrialRecord) + Send,
) -> Result<(), Stopped> {
    let mut done = vec![false; n];
    let mut order = InOrder {
        next: 0,
        waiting: BTreeMap::new(),
        sink,
    };
    for r in done_records.into_iter().filter(|r| r.trial < n) {
        done[r.trial] = true;
        order.put(r);
    }
    let todo: Vec<usize> = (0..n).filter(|i| !done[*i]).collect();
    let order = Mutex::new(order);
    let journal = Mutex::new(journal);
    let io_error: Mutex<Option<std::io::Error>> = Mutex::new(None);
    let fault: Mutex<Option<(usize, String)>> = Mutex::new(None);
    let stop = AtomicBool::new(false);
    let bar = crate::output::progress_bar(n, n - todo.len(), progress);
    let run_one = |i: usize| {
        if stop.load(Ordering::Relaxed) {
            return;
        }
        match try_run_trial(rig, components, i, trial_seed(seed, i as u64), None) {
            Ok(r) => {
                if let Some(j) = journal.lock().expect("no panics while holding").as_mut()
                    && let Err(e) = j.push(&r)
                {
                    io_error.lock().expect("no panics while holding").get_or_insert(e);
                }
                order.lock().expect("no panics while holding").put(r);
                bar.inc(1);
            }
            Err(why) => {
                stop.store(true, Ordering::Relaxed);
                let mut f = fault.lock().expect("no panics while holding");
                if f.as_ref().is_none_or(|(j, _)| i < *j) {
                    *f = Some((i, why.0)); // the lowest trial's fault, whatever the thread timing
                }
            }
        }
    };
    // one task per trial on a pool of `threads`, each a pure function of (rig, seed, i); taken
    // in trial order (par_bridge pulls from the sequential iterator) so few wait for the sink
    match rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).build() {
        Ok(pool) => pool.install(|| todo.iter().par_bridge().for_each(|&i| run_one(i))),
        Err(_) => todo.iter().for_each(|&i| run_one(i)),
    }
    bar.finish_and_clear();
    if let Some(e) = io_error.into_inner().expect("threads joined") {
        return Err(Stopped::Io(e));
    }
    if let Some((trial, message)) = fault.into_inner().expect("threads joined") {
        order.into_inner().expect("threads joined").drain();
        return Err(Stopped::Tracker {
            trial,
            message,
            records: Vec::new(),
        });
    }
    Ok(())
}

/// Everything summary.json needs, added up trial by trial (in trial order: the sums are
/// then the same bits whatever the thread count), so a long batch keeps no records.
#[derive(Clone, Debug, Default)]
pub struct Totals {
    trials: usize,
    outcomes: [usize; 5],
    hits: usize,
    bat_contacts: usize,
    arm_table_trials: usize,
    latency_ms: Running,
    /// Each cycle's output rate, 1 / latency (Hz): the statistic Fig. 5c reports.
    output_rate_hz: Running,
    cycles: u64,
    estimates: u64,
    simulated_s: f64,
}

const OUTCOMES: [Outcome; 5] = [
    Outcome::LegalReturn,
    Outcome::Out,
    Outcome::Net,
    Outcome::DoubleBounce,
    Outcome::Miss,
];

impl Totals {
    pub fn add(&mut self, r: &TrialRecord) {
        self.trials += 1;
        self.outcomes[OUTCOMES.iter().position(|o| *o == r.outcome).expect("an outcome")] += 1;
        self.hits += usize::from(r.hit.is_some());
        self.bat_contacts += usize::from(r.outcome.touched_bat());
        self.arm_table_trials += usize::from(r.arm_table_steps > 0);
        r.latencies_ms.iter().for_each(|x| self.latency_ms.push(*x));
        // a zero-latency oracle has no rate of its own (the cycle period bounds it)
        r.latencies_ms
            .iter()
            .filter(|&&x| x > 0.0)
            .for_each(|x| self.output_rate_hz.push(1000.0 / x));
        self.cycles += u64::from(r.cycles);
        self.estimates += u64::from(r.estimates);
        self.simulated_s += r.duration_s;
    }

    /// The batch summary (no wall-clock values: same seed and config, same bytes).
    pub fn summary(&self, rig: &Rig, seed: u64) -> serde_json::Value {
        let n = self.trials;
        let returns = self.outcomes[0];
        let (lo, hi) = wilson95(returns, n);
        let sim_s = self.simulated_s;
        let stats = |r: &Running| {
            r.moments()
                .map(|(mean, min, max, std)| json!({"mean": mean, "min": min, "max": max, "std": std}))
        };
        let lat = stats(&self.latency_ms);
        let outcomes: serde_json::Map<String, serde_json::Value> = OUTCOMES
            .iter()
            .zip(self.outcomes)
            .map(|(o, k)| (o.as_str().to_string(), json!(k)))
            .collect();
        json!({
            "trials": n,
            "seed": seed,
            "hits": self.hits,
            "bat_contacts": self.bat_contacts,
            "returns": returns,
            "success_rate": if n > 0 { returns as f64 / n as f64 } else { 0.0 },
            "ci95": [lo, hi],
            "outcomes": outcomes,
            "arm_table_trials": self.arm_table_trials,
            "simulated_s": sim_s,
            "perception": {
                "source": rig.cfg.perception.source,
                "sampling": rig.cfg.perception.sampling,
                "cycles": self.cycles,
                "estimates": self.estimates,
                "rate_hz": if sim_s > 0.0 { self.cycles as f64 / sim_s } else { 0.0 },
                "latency_ms": lat,
                "output_rate_hz": stats(&self.output_rate_hz),
            },
            "policy": rig.cfg.policy.name,
            "config": rig.cfg,
        })
    }
}

/// The summary of `records` (see [`Totals::summary`]).
pub fn summary(rig: &Rig, records: &[TrialRecord], seed: u64) -> serde_json::Value {
    let mut t = Totals::default();
    records.iter().for_each(|r| t.add(r));
    t.summary(rig, seed)
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x:.6}"))
}

pub const CSV_HEADER: &str = "trial,seed,launch_x,launch_y,launch_z,launch_vx,launch_vy,launch_vz,launch_wx,launch_wy,launch_wz,outcome,hit,duration_s,bounce_t_s,bounce_x,bounce_y,contact_t_s,contact_x,contact_y,contact_z,landing_x,landing_y,est_error_at_contact_m,cycles,estimates,events,latency_mean_ms,unreachable_plans,arm_table_t_s,arm_table_steps";

/// The header and one row per trial.
pub fn csv(records: &[TrialRecord]) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    records.iter().for_each(|r| out.push_str(&csv_row(r)));
    out
}

/// One trial's CSV row (with its newline), fixed decimals.
pub fn csv_row(r: &TrialRecord) -> String {
    let s = &r.launch.state;
    let t = |c: &Option<sim::outcome::Contact>| opt(c.map(|c| c.t_us as f64 * 1e-6));
    let lat = moments(&r.latencies_ms).map(|m| m.0);
    let row = [
        r.trial.to_string(),
        r.seed.to_string(),
        format!("{:.6},{:.6},{:.6}", s.p.x, s.p.y, s.p.z),
        format!("{:.6},{:.6},{:.6}", s.v.x, s.v.y, s.v.z),
        format!("{:.6},{:.6},{:.6}", s.w.x, s.w.y, s.w.z),
        r.outcome.as_str().to_string(),
        u8::from(r.hit.is_some()).to_string(),
        format!("{:.6}", r.duration_s),
        t(&r.bounce),
        opt(r.bounce.map(|c| c.p.x)),
        opt(r.bounce.map(|c| c.p.y)),
        t(&r.contact),
        opt(r.contact.map(|c| c.p.x)),
        opt(r.contact.map(|c| c.p.y)),
        opt(r.contact.map(|c| c.p.z)),
        opt(r.landing.map(|c| c.p.x)),
        opt(r.landing.map(|c| c.p.y)),
        opt(r.est_error_at_contact_m),
        r.cycles.to_string(),
        r.estimates.to_string(),
        r.events.to_string(),
        opt(lat),
        r.unreachable_plans.to_string(),
        opt(r.arm_table_first_us.map(|t| t as f64 * 1e-6)),
        r.arm_table_steps.to_string(),
    ];
    row.join(",") + "\n"
}

/// One trial's run of a latency trace: its name and its cycles' latencies (us).
pub fn trace_run(r: &TrialRecord) -> (String, Vec<i64>) {
    // the record keeps whole-us latencies in ms: x 1000 and rounding is exact
    let us = r.latencies_ms.iter().map(|ms| (ms * 1000.0).round() as i64).collect();
    (format!("trial {} (seed {})", r.trial, r.seed), us)
}

/// A measured batch's per-cycle latencies, trial by trial, as a trace file that
/// `perception.latency.model = "trace"` replays.
pub fn latency_trace(runs: &[(String, Vec<i64>)], multiplier: f64) -> String {
    perception::latency::format_trace(
        &format!("pingpong batch, perception.latency.model = \"measured\", multiplier {multiplier}"),
        runs.iter().map(|(n, l)| (n.clone(), l.as_slice())),
    )
}

/// Writes a complete batch's `summary.json` and `trials.csv` into `out` (atomically), as
/// `pingpong batch` does, and with a measured latency model `latency_trace.csv`; returns the
/// summary.
pub fn write_outputs(out: &Path, rig: &Rig, seed: u64, records: &[TrialRecord]) -> std::io::Result<serde_json::Value> {
    let mut s = summary(rig, records, seed);
    s["complete"] = json!(true);
    crate::output::write_atomic(
        &out.join("summary.json"),
        (serde_json::to_string_pretty(&s).expect("summary serialises") + "\n").as_bytes(),
    )?;
    crate::output::write_atomic(&out.join("trials.csv"), csv(records).as_bytes())?;
    if let perception::LatencyModel::Measured { multiplier } = rig.latency {
        let runs: Vec<_> = records.iter().map(trace_run).collect();
        crate::output::write_atomic(
            &out.join("latency_trace.csv"),
            latency_trace(&runs, multiplier).as_bytes(),
        )?;
    }
    Ok(s)
}

/// A short table for the terminal.
pub fn table(summary: &serde_json::Value) -> String {
    let g = |k: &str| summary[k].clone();
    let ci = &summary["ci95"];
    let p = &summary["perception"];
    let lat = &p["latency_ms"];
    let mut s = String::new();
    s += &format!("trials        {}\n", g("trials"));
    s += &format!(
        "legal returns {} ({:.1} %, Wilson 95 % CI {:.1}-{:.1} %)\n",
        g("returns"),
        100.0 * g("success_rate").as_f64().unwrap_or(0.0),
        100.0 * ci[0].as_f64().unwrap_or(0.0),
        100.0 * ci[1].as_f64().unwrap_or(0.0)
    );
    s += &format!("hits          {} (bat contacts {})\n", g("hits"), g("bat_contacts"));
    let outs = summary["outcomes"]
        .as_object()
        .map(|o| o.iter().map(|(k, v)| format!("{k} {v}")).collect::<Vec<_>>().join(", "))
        .unwrap_or_default();
    s += &format!("outcomes      {outs}\n");
    s += &format!("arm on table  {} trials\n", g("arm_table_trials"));
    s += &format!(
        "perception    {} / {}: {:.1} Hz",
        p["source"].as_str().unwrap_or(""),
        p["sampling"].as_str().unwrap_or(""),
        p["rate_hz"].as_f64().unwrap_or(0.0)
    );
    if lat.is_object() {
        s += &format!(
            ", latency {:.2} ms (min {:.2}, max {:.2}, std {:.2})",
            lat["mean"].as_f64().unwrap_or(0.0),
            lat["min"].as_f64().unwrap_or(0.0),
            lat["max"].as_f64().unwrap_or(0.0),
            lat["std"].as_f64().unwrap_or(0.0)
        );
    }
    s.push('\n');
    s
}
