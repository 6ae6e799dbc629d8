//! `pingpong batch`: N trials in parallel; summary.json and trials.csv, resumable.

use super::{
    CliError, ReplayArgs, RunArgs, bad_input, create_out, failed, interactive, load, open_journal, write, write_replay,
};
use experiments::batch;
use experiments::records;
use experiments::trial::{Components, Rig, TrialRecord, check_tracker};
use std::path::PathBuf;
use std::time::Instant;

/// Run a batch of trials and write summary.json and trials.csv.
#[derive(clap::Args)]
pub struct Args {
    /// Number of trials.
    #[arg(long, default_value_t = 20)]
    pub trials: usize,
    /// Output folder (created if missing).
    #[arg(long, default_value = "out/batch")]
    pub out: PathBuf,
    /// The policy (policy.name), or python:MODULE:CLASS for a Python policy (played by the
    /// Python package: `python3 -m pingpong evaluate`, same outputs).
    #[arg(long)]
    pub policy: Option<String>,
    #[command(flatten)]
    pub run: RunArgs,
    #[command(flatten)]
    pub replay: ReplayArgs,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let Args {
        trials,
        out,
        policy,
        run,
        replay,
    } = args;
    let seed = run.seed;
    if trials == 0 {
        return Err(bad_input("--trials must be at least 1"));
    }
    let replayed = replay.trials(trials)?;
    if let Some(spec) = policy.as_deref().and_then(|p| p.strip_prefix("python:")) {
        return python_policy(spec, trials, &out, &run, &replay);
    }
    let extra: Vec<String> = policy.iter().map(|p| format!("policy.name=\"{p}\"")).collect();
    let rig = Rig::new(load(&run.cfg, run.perception.as_deref(), &extra)?).map_err(bad_input)?;
    check_tracker(&rig).map_err(bad_input)?;
    create_out(&out)?;
    let threads = run.threads();
    let wall = Instant::now();
    let partial = records::partial_path(&out);
    let fp = records::fingerprint(
        &serde_json::to_string(&rig.cfg).expect("config serialises"),
        seed,
        trials,
    );
    let (done, journal) = open_journal(&partial, &fp, run.resume)?;
    if !done.is_empty() {
        eprintln!("resuming: {} of {trials} trials already done", done.len());
    }
    // trials.csv and the totals grow as trials finish (in trial order): a long batch
    // keeps no records in memory
    let csv_path = out.join("trials.csv");
    let mut csv = experiments::output::AtomicFile::create(&csv_path)
        .map_err(|e| bad_input(format!("{}: {e}", csv_path.display())))?;
    let mut csv_error = csv.write(format!("{}\n", batch::CSV_HEADER).as_bytes()).err();
    let mut totals = batch::Totals::default();
    let measured = match rig.latency {
        perception::LatencyModel::Measured { multiplier } => Some(multiplier),
        _ => None,
    };
    let mut trace_runs = Vec::new();
    let sink = |r: TrialRecord| {
        totals.add(&r);
        if measured.is_some() {
            trace_runs.push(batch::trace_run(&r));
        }
        if let Err(e) = csv.write(batch::csv_row(&r).as_bytes()) {
            csv_error.get_or_insert(e);
        }
    };
    let stopped = match batch::run_into(
        &rig,
        Components::configured(),
        trials,
        seed,
        threads,
        interactive(),
        done,
        Some(journal),
        sink,
    ) {
        Ok(()) => None,
        Err(batch::Stopped::Io(e)) => return Err(failed(format!("{}: {e}", partial.display()))),
        Err(batch::Stopped::Tracker { trial, message, .. }) => Some((trial, message)),
    };
    let wall_s = wall.elapsed().as_secs_f64();
    let mut summary = totals.summary(&rig, seed);
    summary["complete"] = serde_json::json!(stopped.is_none());
    if let Some((trial, message)) = &stopped {
        // the trials that finished are kept, marked, and still in the journal for --resume
        summary["trials_requested"] = serde_json::json!(trials);
        summary["failed_trial"] = serde_json::json!(trial);
        summary["error"] = serde_json::json!(message);
    }
    let json = serde_json::to_string_pretty(&summary).expect("summary serialises") + "\n";
    write(&out.join("summary.json"), json.as_bytes())?;
    let csv_done = match csv_error {
        Some(e) => Err(e),
        None => csv.commit(),
    };
    csv_done.map_err(|e| failed(format!("writing {}: {e}", csv_path.display())))?;
    // a measured batch's cycles, replayable by perception.latency.model = "trace"
    if let Some(multiplier) = measured {
        let text = batch::latency_trace(&trace_runs, multiplier);
        write(&out.join("latency_trace.csv"), text.as_bytes())?;
    }
    if let Some((trial, message)) = stopped {
        return Err(CliError::TrackerFault(format!(
            "trial {trial}: {message}\nthe batch is incomplete: {} of {trials} trials kept in {} (\"complete\": false) and {}; fix the tracker and run again with --resume",
            summary["trials"],
            out.join("summary.json").display(),
            partial.display()
        )));
    }
    // The outputs are complete: the journal has served its purpose.
    let _ = std::fs::remove_file(&partial);
    print!("{}", batch::table(&summary));
    let sim_s = summary["simulated_s"].as_f64().unwrap_or(0.0);
    eprintln!(
        "wall {wall_s:.2} s on {threads} threads; simulated {sim_s:.2} s ({:.1}x real time overall)",
        sim_s / wall_s.max(1e-9)
    );
    eprintln!(
        "wrote {} and {}",
        out.join("summary.json").display(),
        out.join("trials.csv").display()
    );
    if let Some(path) = replay.rerun {
        let prefix = |k: usize| {
            if replayed.len() == 1 {
                String::new()
            } else {
                format!("trial{k}/")
            }
        };
        write_replay(
            &[(&rig, replayed.iter().map(|&k| (k, prefix(k))).collect())],
            seed,
            &path,
        )?;
    }
    Ok(())
}

/// `--policy python:MODULE:CLASS`: the batch played by the Python package, which writes the
/// same outputs (the interpreter: `PINGPONG_PYTHON`, else `python3`).
fn python_policy(
    spec: &str,
    trials: usize,
    out: &std::path::Path,
    run: &RunArgs,
    replay: &ReplayArgs,
) -> Result<(), CliError> {
    if run.resume {
        return Err(bad_input(
            "--resume: not available with a Python policy (--policy python:...)",
        ));
    }
    let python = std::env::var("PINGPONG_PYTHON").unwrap_or_else(|_| "python3".into());
    let mut cmd = std::process::Command::new(&python);
    cmd.args(["-m", "pingpong", "evaluate", spec])
        .arg("--trials")
        .arg(trials.to_string())
        .arg("--seed")
        .arg(run.seed.to_string())
        .arg("--out")
        .arg(out);
    if let Some(c) = &run.cfg.config {
        cmd.arg("--config").arg(c);
    }
    if let Some(r) = &run.cfg.robot {
        cmd.arg("--robot").arg(r);
    }
    for s in &run.cfg.sets {
        cmd.arg("--set").arg(s);
    }
    if let Some(p) = &run.perception {
        cmd.arg("--perception").arg(p);
    }
    if let Some(r) = &replay.rerun {
        cmd.arg("--rerun")
            .arg(r)
            .arg("--rerun-trials")
            .arg(&replay.rerun_trials);
    }
    let status = cmd.status().map_err(|e| {
        bad_input(format!(
            "--policy python:{spec}: cannot run {python} (install the Python package: pip install ./python): {e}"
        ))
    })?;
    match status.code() {
        Some(0) => Ok(()),
        Some(2) => Err(CliError::BadInput(format!(
            "--policy python:{spec}: see the message above"
        ))),
        _ => Err(failed(format!(
            "--policy python:{spec}: {python} -m pingpong evaluate failed ({status})"
        ))),
    }
}
