//! `pingpong batch`: many trials in parallel, deterministic whatever the thread count, and
//! the outputs `summary.json` and `trials.csv` (written atomically).

use crate::rig::Rig;
use crate::scheduler::{TrialRecord, trial_seed, try_run_trial};
use crate::stats::{moments, wilson95};
use serde_json::json;
use sim::outcome::Outcome;
use std::io::Write;
use std::path::Path;
use std::sync::Mutex;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

/// Why a batch ended before all its trials ran.
#[derive(Debug)]
pub enum Stopped {
    /// Appending to the journal failed.
    Io(std::io::Error),
    /// The external tracker of trial `trial` could not start or faulted; `records` are the
    /// trials that completed (in trial order, not necessarily contiguous).
    Tracker { trial: usize, message: String, records: Vec<TrialRecord> },
}

/// Runs `n` trials of `rig` with batch seed `seed` on `threads` threads; records come back
/// in trial order, each a pure function of (rig, seed, index). Panics if a tracker faults,
/// which only an external one can: use [`try_run`] for those.
pub fn run(rig: &Rig, n: usize, seed: u64, threads: usize, progress: bool) -> Vec<TrialRecord> {
    try_run(rig, n, seed, threads, progress).unwrap_or_else(|e| match e {
        Stopped::Tracker { trial, message, .. } => panic!("trial {trial}: {message}"),
        Stopped::Io(e) => panic!("no journal, yet {e}"),
    })
}

/// [`run`], stopping at the first tracker fault with the trials completed so far.
pub fn try_run(rig: &Rig, n: usize, seed: u64, threads: usize, progress: bool) -> Result<Vec<TrialRecord>, Stopped> {
    run_journaled(rig, n, seed, threads, progress, Vec::new(), None)
}

/// [`try_run`], skipping the trials of `done_records` (from a journal) and appending each
/// new record to `journal` as it finishes. After a fault no new trial starts; the ones
/// running finish and are kept.
pub fn run_journaled(
    rig: &Rig,
    n: usize,
    seed: u64,
    threads: usize,
    progress: bool,
    done_records: Vec<TrialRecord>,
    journal: Option<crate::records::Journal>,
) -> Result<Vec<TrialRecord>, Stopped> {
    let mut initial: Vec<Option<TrialRecord>> = vec![None; n];
    for r in done_records {
        if r.trial < n {
            let i = r.trial;
            initial[i] = Some(r);
        }
    }
    let todo: Vec<usize> = (0..n).filter(|i| initial[*i].is_none()).collect();
    let slots: Mutex<Vec<Option<TrialRecord>>> = Mutex::new(initial);
    let journal = Mutex::new(journal);
    let io_error: Mutex<Option<std::io::Error>> = Mutex::new(None);
    let fault: Mutex<Option<(usize, String)>> = Mutex::new(None);
    let stop = AtomicBool::new(false);
    let bar = progress_bar(n, n - todo.len(), progress);
    let run_one = |i: usize| {
        if stop.load(Ordering::Relaxed) {
            return;
        }
        match try_run_trial(rig, i, trial_seed(seed, i as u64), None) {
            Ok(r) => {
                if let Some(j) = journal.lock().expect("no panics while holding").as_mut()
                    && let Err(e) = j.push(&r)
                {
                    io_error.lock().expect("no panics while holding").get_or_insert(e);
                }
                slots.lock().expect("no panics while holding")[i] = Some(r);
                bar.inc(1);
            }
            Err(why) => {
                stop.store(true, Ordering::Relaxed);
                let mut f = fault.lock().expect("no panics while holding");
                if f.as_ref().is_none_or(|(j, _)| i < *j) {
                    *f = Some((i, why)); // the lowest trial's fault, whatever the thread timing
                }
            }
        }
    };
    // one task per trial on a pool of `threads`: each record is a pure function of (rig, seed, i)
    match rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).build() {
        Ok(pool) => pool.install(|| todo.par_iter().with_max_len(1).for_each(|&i| run_one(i))),
        Err(_) => todo.iter().for_each(|&i| run_one(i)),
    }
    bar.finish_and_clear();
    if let Some(e) = io_error.into_inner().expect("threads joined") {
        return Err(Stopped::Io(e));
    }
    let slots = slots.into_inner().expect("threads joined");
    if let Some((trial, message)) = fault.into_inner().expect("threads joined") {
        return Err(Stopped::Tracker { trial, message, records: slots.into_iter().flatten().collect() });
    }
    Ok(slots.into_iter().map(|r| r.expect("every trial ran")).collect())
}

/// A trial counter with elapsed time and ETA on stderr (drawn only on a terminal).
pub fn progress_bar(n: usize, done: usize, show: bool) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(n as u64).with_position(done as u64);
    let style = indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} trials  {elapsed} elapsed, ETA {eta}").expect("a valid template");
    bar.set_style(style);
    bar
}

/// The batch summary (no wall-clock values: same seed and config, same bytes).
pub fn summary(rig: &Rig, records: &[TrialRecord], seed: u64) -> serde_json::Value {
    let n = records.len();
    let count = |o: Outcome| records.iter().filter(|r| r.outcome == o).count();
    let returns = count(Outcome::LegalReturn);
    let hits = records.iter().filter(|r| r.outcome.is_hit()).count();
    let (lo, hi) = wilson95(returns, n);
    let latencies: Vec<f64> = records.iter().flat_map(|r| r.latencies_ms.iter().copied()).collect();
    let cycles: u64 = records.iter().map(|r| r.cycles as u64).sum();
    let estimates: u64 = records.iter().map(|r| r.estimates as u64).sum();
    let sim_s: f64 = records.iter().map(|r| r.duration_s).sum();
    let lat = moments(&latencies).map(|(mean, min, max, std)| json!({"mean": mean, "min": min, "max": max, "std": std}));
    let outcomes: serde_json::Map<String, serde_json::Value> = [Outcome::LegalReturn, Outcome::Out, Outcome::Net, Outcome::DoubleBounce, Outcome::Miss]
        .iter()
        .map(|o| (o.as_str().to_string(), json!(count(*o))))
        .collect();
    json!({
        "trials": n,
        "seed": seed,
        "hits": hits,
        "returns": returns,
        "success_rate": if n > 0 { returns as f64 / n as f64 } else { 0.0 },
        "ci95": [lo, hi],
        "outcomes": outcomes,
        "simulated_s": sim_s,
        "perception": {
            "source": rig.cfg.perception.source,
            "sampling": rig.cfg.perception.sampling,
            "cycles": cycles,
            "estimates": estimates,
            "rate_hz": if sim_s > 0.0 { cycles as f64 / sim_s } else { 0.0 },
            "latency_ms": lat,
        },
        "policy": rig.cfg.policy.name,
        "config": rig.cfg,
    })
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x:.6}"))
}

pub const CSV_HEADER: &str = "trial,seed,launch_x,launch_y,launch_z,launch_vx,launch_vy,launch_vz,launch_wx,launch_wy,launch_wz,outcome,duration_s,bounce_t_s,bounce_x,bounce_y,contact_t_s,contact_x,contact_y,contact_z,landing_x,landing_y,est_error_at_contact_m,cycles,estimates,events,latency_mean_ms,unreachable_plans";

/// One CSV row per trial, fixed decimals.
pub fn csv(records: &[TrialRecord]) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    for r in records {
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
        ];
        out.push_str(&row.join(","));
        out.push('\n');
    }
    out
}

/// Writes `contents` to `path` atomically: a temporary file in the same folder, then rename.
pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// A short table for the terminal.
pub fn table(summary: &serde_json::Value) -> String {
    let g = |k: &str| summary[k].clone();
    let ci = &summary["ci95"];
    let p = &summary["perception"];
    let lat = &p["latency_ms"];
    let mut s = String::new();
    s += &format!("trials        {}\n", g("trials"));
    s += &format!("legal returns {} ({:.1} %, Wilson 95 % CI {:.1}-{:.1} %)\n", g("returns"), 100.0 * g("success_rate").as_f64().unwrap_or(0.0), 100.0 * ci[0].as_f64().unwrap_or(0.0), 100.0 * ci[1].as_f64().unwrap_or(0.0));
    s += &format!("hits          {}\n", g("hits"));
    let outs = summary["outcomes"].as_object().map(|o| o.iter().map(|(k, v)| format!("{k} {v}")).collect::<Vec<_>>().join(", ")).unwrap_or_default();
    s += &format!("outcomes      {outs}\n");
    s += &format!("perception    {} / {}: {:.1} Hz", p["source"].as_str().unwrap_or(""), p["sampling"].as_str().unwrap_or(""), p["rate_hz"].as_f64().unwrap_or(0.0));
    if lat.is_object() {
        s += &format!(", latency {:.2} ms (min {:.2}, max {:.2}, std {:.2})", lat["mean"].as_f64().unwrap_or(0.0), lat["min"].as_f64().unwrap_or(0.0), lat["max"].as_f64().unwrap_or(0.0), lat["std"].as_f64().unwrap_or(0.0));
    }
    s.push('\n');
    s
}
