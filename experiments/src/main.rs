//! `pingpong`: the closed-loop robotic table-tennis simulator with event-camera perception.

use clap::{Args, Parser, Subcommand};
use experiments::config::{self, Config, Sources};
use experiments::rig::Rig;
use experiments::{batch, rollout};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(name = "pingpong", version, about = "Closed-loop robotic table tennis with event-camera perception under STARE")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Where the configuration comes from (shared by the subcommands).
#[derive(Args)]
struct ConfigArgs {
    /// A TOML file overriding the embedded defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override one key, e.g. --set perception.latency.mean_ms=40 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a batch of trials and write summary.json and trials.csv.
    Batch {
        /// Number of trials.
        #[arg(long, default_value_t = 20)]
        trials: usize,
        /// Batch seed: trial i uses a seed derived from (seed, i).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output folder (created if missing).
        #[arg(long, default_value = "out/batch")]
        out: PathBuf,
        #[command(flatten)]
        cfg: ConfigArgs,
        /// A perception preset: events (default) or oracle.
        #[arg(long)]
        perception: Option<String>,
        /// The policy (policy.name).
        #[arg(long)]
        policy: Option<String>,
        /// Worker threads (results do not depend on it); default: all cores.
        #[arg(long)]
        threads: Option<usize>,
        /// Also write a rerun replay (.rrd) of the trials of --rerun-trials.
        #[arg(long, value_name = "FILE.rrd")]
        rerun: Option<PathBuf>,
        /// The trials the replay shows, e.g. 0 or 0,3,5-7 (several: each under trialK/).
        #[arg(long, alias = "rerun-trial", default_value = "0", value_name = "LIST")]
        rerun_trials: String,
        /// Continue an interrupted batch from DIR/trials.partial (same configuration, seed
        /// and trial count), running only the trials it lacks.
        #[arg(long)]
        resume: bool,
    },
    /// Reproduce Fig. 5c: the paper's five perception conditions on its scenario, in batches
    /// of 20 trials; writes fig5c.csv, fig5c.svg and fig5c.png.
    Reproduce {
        /// Batches of 20 trials per condition.
        #[arg(long, default_value_t = 1)]
        batches: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value = "out/reproduce")]
        out: PathBuf,
        #[command(flatten)]
        cfg: ConfigArgs,
        #[arg(long)]
        threads: Option<usize>,
        /// Also write a rerun replay (.rrd) of trials of every condition (under PRESET/trialK/).
        #[arg(long, value_name = "FILE.rrd")]
        rerun: Option<PathBuf>,
        /// The trials the replay shows, e.g. 0 or 0,3,5-7.
        #[arg(long, default_value = "0", value_name = "LIST")]
        rerun_trials: String,
    },
    /// Sweep one configuration key over values (optionally for several policies): a batch per
    /// point; sweep.csv, sweep.svg and sweep.png with the success rate and its Wilson interval.
    Sweep {
        /// The dotted key to vary, e.g. perception.latency.mean_ms (with --values).
        #[arg(long, required_unless_present = "set_range", conflicts_with = "set_range")]
        key: Option<String>,
        /// Comma-separated values (TOML syntax each, e.g. 10,20,40 or "continuous","frames").
        #[arg(long, allow_hyphen_values = true, requires = "key")]
        values: Option<String>,
        /// KEY=START:STOP:STEP, e.g. perception.latency.mean_ms=10:100:10 (STOP included).
        #[arg(long, value_name = "KEY=START:STOP:STEP", allow_hyphen_values = true)]
        set_range: Option<String>,
        /// Compare these policies at every value (comma-separated), e.g. planner,planner-kf.
        #[arg(long)]
        policies: Option<String>,
        #[arg(long, default_value_t = 60)]
        trials: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value = "out/sweep")]
        out: PathBuf,
        #[command(flatten)]
        cfg: ConfigArgs,
        #[arg(long)]
        perception: Option<String>,
        #[arg(long)]
        threads: Option<usize>,
        /// Run only the points with index % N == I (0 <= I < N); combine with `pingpong merge`.
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Keep the finished points of an interrupted sweep in --out and resume the point in
        /// progress from its trial journal.
        #[arg(long)]
        resume: bool,
    },
    /// Merge the folders of a sharded sweep into one sweep.csv, sweep.svg and sweep.png.
    Merge {
        /// The sweep folders (each shard's --out).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        #[arg(long, default_value = "out/sweep")]
        out: PathBuf,
    },
    /// Roll a ball out alone (flight and table, net, floor contacts) and write it as CSV.
    Ball {
        /// The initial state "x,y,z,vx,vy,vz,wx,wy,wz" (m, m/s, rad/s; table frame).
        #[arg(long, conflicts_with = "state_file", required_unless_present = "state_file", allow_hyphen_values = true)]
        state: Option<String>,
        /// A JSON list of states like the shipped ball states (each is rolled out; the CSV
        /// then starts with an `id` column).
        #[arg(long)]
        state_file: Option<PathBuf>,
        /// Simulated seconds.
        #[arg(long, default_value_t = 1.0)]
        duration: f64,
        /// Integration step (s).
        #[arg(long, default_value_t = 1e-3)]
        dt: f64,
        /// The CSV file to write.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        cfg: ConfigArgs,
    },
    /// Run a tracker over an ESOT500-layout dataset and write official-layout predictions.
    Stare {
        /// The dataset folder (aedat4/, anno_t/, test.txt).
        #[arg(long)]
        dataset: PathBuf,
        /// A split file (one sequence name a line); default <dataset>/test.txt.
        #[arg(long)]
        split: Option<PathBuf>,
        /// centroid, recency-centroid, circle-fit, correlation, motion-centroid or external
        /// (see --tracker-command).
        #[arg(long, default_value = "centroid")]
        tracker: String,
        /// The external tracker's command line, split like a shell would (no shell runs),
        /// e.g. "python3 experiments/python/examples/centroid_tracker.py".
        #[arg(long, value_name = "CMD")]
        tracker_command: Option<String>,
        /// How long the external tracker may take to start and answer the handshake (ms).
        #[arg(long, default_value_t = 30_000.0)]
        tracker_startup_timeout_ms: f64,
        /// How long one external tracker reply may take before it counts as hung (ms).
        #[arg(long, default_value_t = 2_000.0)]
        tracker_timeout_ms: f64,
        /// Sampling window W (ms).
        #[arg(long, default_value_t = 20.0)]
        window_ms: f64,
        #[arg(long, value_enum, default_value = "stare")]
        mode: experiments::evaluation::Mode,
        /// Frame rate of the frame-based modes (Hz); 500 matches the GT rate.
        #[arg(long, default_value_t = 500.0)]
        fps: f64,
        /// fixed:MS, profile:MEAN_MS,SIGMA_MS or measured:MULTIPLIER (the wall time of each
        /// call; not reproducible run to run).
        #[arg(long, default_value = "measured:1")]
        latency: String,
        /// Extra latency of the initialisation (ms).
        #[arg(long, default_value_t = 0.0)]
        init_ms: f64,
        /// Seed of the latency profile.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Predictive Motion Extrapolation (eq. 30) with this lookahead (ms).
        #[arg(long)]
        pme_ms: Option<f64>,
        /// Context-Aware Sampling (eqs. 37-39; alpha 0.5, beta 0.05, gamma 50 ms).
        #[arg(long)]
        cas: bool,
        /// Asynchronous tracking: run a centroid residual tracker K times per base cycle (STARE
        /// mode; K = 0: off).
        #[arg(long, value_name = "K")]
        asynchronous: Option<usize>,
        /// The residual tracker's latency (with --asynchronous).
        #[arg(long, default_value = "fixed:1")]
        residual_latency: String,
        /// Output folder for <seq>.txt and metrics.csv.
        #[arg(long, default_value = "out/stare")]
        out: PathBuf,
    },
    /// Write simulated ping-pong sequences in the ESOT500 layout (aedat4/, anno_t/, test.txt)
    /// with the events' signal/noise labels (labels/).
    Export {
        /// The dataset folder to write (new or empty).
        #[arg(long)]
        out: PathBuf,
        /// Number of sequences.
        #[arg(long, default_value_t = 8, allow_negative_numbers = true)]
        sequences: usize,
        #[arg(long, value_enum, default_value = "davis346")]
        camera: experiments::export::Sensor,
        #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
        seed: u64,
        /// Simulated seconds per sequence, from the ball's coming into view (a full-scene
        /// trial may end sooner).
        #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
        duration: f64,
        /// `ball`: the closed loop's flat ball alone; `full`: table, net, spinning textured ball
        /// and the bat of a closed-loop trial, through the sensor preset's lens.
        #[arg(long, value_enum, default_value = "ball")]
        scene: experiments::export::SceneKind,
        /// Both cameras of the rig: sequences `<name>_left` and `<name>_right` of the same motion.
        #[arg(long)]
        stereo: bool,
        #[command(flatten)]
        cfg: ConfigArgs,
    },
    /// Score existing official-layout prediction files against a dataset's ground truth.
    Eval {
        #[arg(long)]
        dataset: PathBuf,
        /// The folder with <seq>.txt prediction files.
        #[arg(long)]
        results: PathBuf,
        #[arg(long)]
        split: Option<PathBuf>,
    },
    /// Serve a built-in tracker over the external-tracker protocol on stdin/stdout (the
    /// protocol's reference implementation; run it as `--tracker-command` or
    /// `perception.tracker.command`). Exits at BYE or end of input.
    TrackerServer {
        /// centroid, recency-centroid, circle-fit, correlation or motion-centroid.
        #[arg(long, default_value = "centroid")]
        tracker: String,
    },
    /// Convert an event file between AEDAT4 and NumPy .npy (by extension). A .npy holds no
    /// sensor size: writing AEDAT4 from one takes --width and --height.
    Convert {
        /// The event file to read (.aedat4 or .npy).
        input: PathBuf,
        /// The event file to write (.aedat4 or .npy; a new file).
        output: PathBuf,
        /// The sensor width (px) for an AEDAT4 written from a .npy.
        #[arg(long)]
        width: Option<u16>,
        /// The sensor height (px) for an AEDAT4 written from a .npy.
        #[arg(long)]
        height: Option<u16>,
    },
    /// One jerk-limited joint trajectory (Ruckig, as the planner plans its swings) from a JSON
    /// request with Ruckig's InputParameter field names; prints its duration and samples.
    Trajectory {
        /// The request (JSON); "-" reads stdin.
        #[arg(long)]
        input: PathBuf,
    },
    /// Forward kinematics of the configured arm: the bat frame at joint positions, as JSON.
    Fk {
        /// Joint positions "q1,q2,..." (rad).
        #[arg(long, allow_hyphen_values = true)]
        q: String,
        #[command(flatten)]
        cfg: ConfigArgs,
    },
}

/// `--threads`, defaulting to all cores.
fn worker_threads(threads: Option<usize>) -> usize {
    threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// `--rerun-trials LIST` ("0", "0,3,5-7"), each below `trials`; empty without `--rerun`.
fn rerun_list(rerun: Option<&Path>, list: &str, trials: usize) -> Result<Vec<usize>, ExitCode> {
    if rerun.is_none() {
        return Ok(Vec::new());
    }
    if !cfg!(feature = "rerun") {
        return Err(bad_input("--rerun: this build has no rerun support (built with --no-default-features)"));
    }
    let err = || bad_input(format!("--rerun-trials {list:?}: expected trial numbers or ranges like 0,3,5-7, each in 0 ..= {}", trials - 1));
    let mut out = Vec::new();
    for part in list.split(',').map(str::trim) {
        let (a, b) = part.split_once('-').unwrap_or((part, part));
        let (a, b) = (a.trim().parse::<usize>().map_err(|_| err())?, b.trim().parse::<usize>().map_err(|_| err())?);
        if a > b || b >= trials {
            return Err(err());
        }
        out.extend((a..=b).filter(|k| !out.contains(k)).collect::<Vec<_>>());
    }
    Ok(out)
}

/// Runs the listed trials of each rig again with a trace (each is a pure function of (rig,
/// seed, index), so it is the trial of the batch) and writes them into one replay.
fn write_replay(sets: &[(&Rig, Vec<(usize, String)>)], seed: u64, path: &Path) -> Result<(), ExitCode> {
    #[cfg(feature = "rerun")]
    {
        use experiments::scheduler::{Trace, trial_seed, try_run_trial};
        let mut runs = Vec::new();
        for (rig, trials) in sets {
            for (k, prefix) in trials {
                let mut trace = Trace::default();
                let record = try_run_trial(rig, *k, trial_seed(seed, *k as u64), Some(&mut trace)).map_err(|why| {
                    eprintln!("error: the replay of trial {k}: {why}");
                    ExitCode::from(3)
                })?;
                runs.push((*rig, prefix.clone(), trace, record));
            }
        }
        let replays: Vec<experiments::replay::Replay> = runs.iter().map(|(rig, prefix, trace, record)| experiments::replay::Replay { prefix: prefix.clone(), rig, trace, record }).collect();
        experiments::replay::write(&replays, path).map_err(|e| {
            eprintln!("error: writing {}: {e}", path.display());
            ExitCode::from(1)
        })?;
        eprintln!("wrote {} ({} trials; open it with `rerun {}`)", path.display(), replays.len(), path.display());
    }
    #[cfg(not(feature = "rerun"))]
    let _ = (sets, seed, path);
    Ok(())
}

/// sweep.csv, sweep.svg and sweep.png of a complete sweep.
fn write_sweep(out: &Path, key: &str, results: &[experiments::sweep::PointResult]) -> Result<(), ExitCode> {
    use experiments::sweep;
    write(&out.join("sweep.csv"), sweep::csv(key, results).as_bytes())?;
    let svg = sweep::svg(key, results);
    write(&out.join("sweep.svg"), svg.as_bytes())?;
    let png = experiments::reproduce::png_from_svg(&svg).map_err(|e| {
        eprintln!("error: rendering sweep.png: {e}");
        ExitCode::from(1)
    })?;
    write(&out.join("sweep.png"), &png)?;
    eprintln!("wrote sweep.csv, sweep.svg and sweep.png in {}", out.display());
    Ok(())
}

/// `--tracker external` with its `--tracker-command`; `None` for an in-process tracker.
fn external_tracker(tracker: &str, command: Option<&str>, startup_ms: f64, timeout_ms: f64) -> Result<Option<perception::external::ExternalConfig>, ExitCode> {
    for (flag, v) in [("--tracker-startup-timeout-ms", startup_ms), ("--tracker-timeout-ms", timeout_ms)] {
        if !(v.is_finite() && (1.0..=600_000.0).contains(&v)) {
            return Err(bad_input(format!("{flag} {v}: allowed 1 ..= 600000")));
        }
    }
    match (tracker, command) {
        ("external", None) => Err(bad_input("--tracker external needs --tracker-command \"PROGRAM ARGS...\"")),
        ("external", Some(c)) => {
            let words = shlex::split(c).filter(|w| !w.is_empty()).ok_or_else(|| bad_input(format!("--tracker-command {c:?}: unbalanced quotes, or empty")))?;
            Ok(Some(perception::external::ExternalConfig { command: words, startup_timeout_ms: startup_ms, timeout_ms }))
        }
        (other, Some(_)) => Err(bad_input(format!("--tracker-command needs --tracker external (got --tracker {other})"))),
        (_, None) => Ok(None),
    }
}

/// Bad input: message on stderr, exit code 2.
fn bad_input(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {msg}");
    ExitCode::from(2)
}

/// An event file's format, by its extension.
#[derive(Clone, Copy, PartialEq)]
enum EventFormat {
    Aedat4,
    Npy,
}

fn event_format(path: &Path) -> Result<EventFormat, ExitCode> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("aedat4") => Ok(EventFormat::Aedat4),
        Some("npy") => Ok(EventFormat::Npy),
        _ => Err(bad_input(format!("{}: unknown event file type; allowed: .aedat4 or .npy", path.display()))),
    }
}

/// `pingpong convert`: reads `input` whole (an error names its byte offset), writes `output`
/// atomically, never over an existing file.
fn convert(input: &Path, output: &Path, width: Option<u16>, height: Option<u16>) -> Result<(), ExitCode> {
    use perception::formats::{read_aedat4, read_npy, write_aedat4, write_npy};
    let (from, to) = (event_format(input)?, event_format(output)?);
    if output.exists() {
        return Err(bad_input(format!("{}: exists; allowed: a new file", output.display())));
    }
    if to == EventFormat::Npy && (width.is_some() || height.is_some()) {
        return Err(bad_input("--width and --height: only for an AEDAT4 output (a .npy holds no sensor size)"));
    }
    let bytes = std::fs::read(input).map_err(|e| bad_input(format!("{}: {e}", input.display())))?;
    let unreadable = |e: perception::formats::FormatError| bad_input(format!("{}: {e}", input.display()));
    let (events, size) = match from {
        EventFormat::Aedat4 => read_aedat4(&bytes).map(|a| (a.events, Some((a.width, a.height)))).map_err(unreadable)?,
        EventFormat::Npy => (read_npy(&bytes).map_err(unreadable)?, None),
    };
    let mut out = Vec::new();
    let size = match (to, size, width.zip(height)) {
        (EventFormat::Npy, _, _) => {
            write_npy(&mut out, &events).map_err(|e| bad_input(format!("{}: {e}", output.display())))?;
            size
        }
        (EventFormat::Aedat4, Some(file), Some(flags)) if file != flags => {
            return Err(bad_input(format!("--width {} --height {}: {} says its sensor is {} x {}", flags.0, flags.1, input.display(), file.0, file.1)));
        }
        (EventFormat::Aedat4, None, None) => return Err(bad_input(format!("{}: a .npy holds no sensor size: give --width and --height", input.display()))),
        (EventFormat::Aedat4, file, flags) => {
            let (w, h) = file.or(flags).expect("one of them");
            write_aedat4(&mut out, w, h, &events).map_err(|e| bad_input(format!("{}: {e}", output.display())))?;
            Some((w, h))
        }
    };
    write(output, &out)?;
    let sensor = size.map_or(String::new(), |(w, h)| format!(" ({w} x {h} sensor)"));
    eprintln!("converted {} events{sensor} from {} to {}", events.len(), input.display(), output.display());
    Ok(())
}

/// Checks that `dir` (the value of `flag`) is a new or empty directory, so that writing a
/// dataset there replaces nothing.
fn fresh_dir(flag: &str, dir: &Path) -> Result<(), ExitCode> {
    let allowed = "allowed: a new or empty directory";
    if dir.exists() && !dir.is_dir() {
        return Err(bad_input(format!("{flag} {}: a file, not a directory; {allowed}", dir.display())));
    }
    match std::fs::read_dir(dir).map(|mut entries| entries.next().is_none()) {
        Ok(true) => Ok(()),
        Ok(false) => Err(bad_input(format!("{flag} {}: the directory is not empty; {allowed}", dir.display()))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(bad_input(format!("{flag} {}: {e}; {allowed}", dir.display()))),
    }
}

fn load(cfg: &ConfigArgs, perception: Option<&str>, extra: &[String]) -> Result<Config, ExitCode> {
    let file_text = match &cfg.config {
        Some(p) => Some((p.display().to_string(), std::fs::read_to_string(p).map_err(|e| bad_input(format!("--config {}: {e}", p.display())))?)),
        None => None,
    };
    let sets: Vec<String> = cfg.sets.iter().chain(extra).cloned().collect();
    let src = Sources { file: file_text.as_ref().map(|(p, t)| (p.as_str(), t.as_str())), perception, sets: &sets, scenario: None };
    config::load(&src).map_err(bad_input)
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), ExitCode> {
    batch::write_atomic(path, bytes).map_err(|e| {
        eprintln!("error: writing {}: {e}", path.display());
        ExitCode::from(1)
    })
}

fn main() -> ExitCode {
    match run(Cli::parse().command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(code) => code,
    }
}

fn run(command: Command) -> Result<(), ExitCode> {
    match command {
        Command::Batch { trials, seed, out, cfg, perception, policy, threads, rerun, rerun_trials, resume } => {
            if trials == 0 {
                return Err(bad_input("--trials must be at least 1"));
            }
            let replayed = rerun_list(rerun.as_deref(), &rerun_trials, trials)?;
            let extra: Vec<String> = policy.iter().map(|p| format!("policy.name=\"{p}\"")).collect();
            let rig = Rig::new(load(&cfg, perception.as_deref(), &extra)?).map_err(bad_input)?;
            experiments::scheduler::check_tracker(&rig).map_err(bad_input)?;
            std::fs::create_dir_all(&out).map_err(|e| bad_input(format!("--out {}: {e}", out.display())))?;
            let threads = worker_threads(threads);
            let wall = Instant::now();
            let partial = experiments::records::partial_path(&out);
            let fp = experiments::records::fingerprint(&serde_json::to_string(&rig.cfg).expect("config serialises"), seed, trials);
            let io = |e: std::io::Error| {
                eprintln!("error: {}: {e}", partial.display());
                ExitCode::from(1)
            };
            let (done, journal) = if resume && partial.exists() {
                let (done, len) = experiments::records::read(&partial, &fp).map_err(bad_input)?;
                eprintln!("resuming: {} of {trials} trials already done", done.len());
                (done, experiments::records::Journal::append(&partial, len).map_err(io)?)
            } else {
                (Vec::new(), experiments::records::Journal::create(&partial, &fp).map_err(io)?)
            };
            let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
            // trials.csv and the totals grow as trials finish (in trial order): a long batch
            // keeps no records in memory
            let csv_path = out.join("trials.csv");
            let mut csv = batch::AtomicFile::create(&csv_path).map_err(|e| bad_input(format!("{}: {e}", csv_path.display())))?;
            let mut csv_error = csv.write(format!("{}\n", batch::CSV_HEADER).as_bytes()).err();
            let mut totals = batch::Totals::default();
            let sink = |r: experiments::scheduler::TrialRecord| {
                totals.add(&r);
                if let Err(e) = csv.write(batch::csv_row(&r).as_bytes()) {
                    csv_error.get_or_insert(e);
                }
            };
            let stopped = match batch::run_into(&rig, trials, seed, threads, progress, done, Some(journal), sink) {
                Ok(()) => None,
                Err(batch::Stopped::Io(e)) => return Err(io(e)),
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
            csv_done.map_err(|e| {
                eprintln!("error: writing {}: {e}", csv_path.display());
                ExitCode::from(1)
            })?;
            if let Some((trial, message)) = stopped {
                eprintln!("error: trial {trial}: {message}");
                eprintln!(
                    "the batch is incomplete: {} of {trials} trials kept in {} (\"complete\": false) and {}; fix the tracker and run again with --resume",
                    summary["trials"],
                    out.join("summary.json").display(),
                    partial.display()
                );
                return Err(ExitCode::from(3));
            }
            // The outputs are complete: the journal has served its purpose.
            let _ = std::fs::remove_file(&partial);
            print!("{}", batch::table(&summary));
            let sim_s = summary["simulated_s"].as_f64().unwrap_or(0.0);
            eprintln!("wall {wall_s:.2} s on {threads} threads; simulated {sim_s:.2} s ({:.1}x real time overall)", sim_s / wall_s.max(1e-9));
            eprintln!("wrote {} and {}", out.join("summary.json").display(), out.join("trials.csv").display());
            if let Some(path) = rerun {
                let prefix = |k: usize| if replayed.len() == 1 { String::new() } else { format!("trial{k}/") };
                write_replay(&[(&rig, replayed.iter().map(|&k| (k, prefix(k))).collect())], seed, &path)?;
            }
        }
        Command::Reproduce { batches, seed, out, cfg, threads, rerun, rerun_trials } => {
            if batches == 0 || batches > 1000 {
                return Err(bad_input(format!("--batches {batches}: allowed 1 ..= 1000")));
            }
            let replayed = rerun_list(rerun.as_deref(), &rerun_trials, batches * experiments::reproduce::TRIALS_PER_BATCH)?;
            let file_text = match &cfg.config {
                Some(p) => Some((p.display().to_string(), std::fs::read_to_string(p).map_err(|e| bad_input(format!("--config {}: {e}", p.display())))?)),
                None => None,
            };
            let threads = worker_threads(threads);
            let wall = Instant::now();
            let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
            let rs = experiments::reproduce::run(file_text.as_ref().map(|(p, t)| (p.as_str(), t.as_str())), &cfg.sets, batches, seed, threads, progress).map_err(bad_input)?;
            std::fs::create_dir_all(&out).map_err(|e| bad_input(format!("--out {}: {e}", out.display())))?;
            write(&out.join("fig5c.csv"), experiments::reproduce::csv(&rs).as_bytes())?;
            let svg = experiments::reproduce::svg(&rs);
            write(&out.join("fig5c.svg"), svg.as_bytes())?;
            let png = experiments::reproduce::png_from_svg(&svg).map_err(|e| {
                eprintln!("error: rendering fig5c.png: {e}");
                ExitCode::from(1)
            })?;
            write(&out.join("fig5c.png"), &png)?;
            print!("{}", experiments::reproduce::table(&rs));
            eprintln!("wall {:.1} s; wrote fig5c.csv, fig5c.svg and fig5c.png in {}", wall.elapsed().as_secs_f64(), out.display());
            if let Some(path) = rerun {
                let rigs = experiments::reproduce::rigs(file_text.as_ref().map(|(p, t)| (p.as_str(), t.as_str())), &cfg.sets).map_err(bad_input)?;
                let sets: Vec<(&Rig, Vec<(usize, String)>)> = rigs.iter().map(|(c, rig)| (rig, replayed.iter().map(|&k| (k, format!("{}/trial{k}/", c.preset))).collect())).collect();
                write_replay(&sets, seed, &path)?;
            }
        }
        Command::Sweep { key, values, set_range, policies, trials, seed, out, cfg, perception, threads, shard, resume } => {
            use experiments::sweep;
            if trials == 0 {
                return Err(bad_input("--trials must be at least 1"));
            }
            let (key, values) = match (key, values, set_range) {
                (_, _, Some(r)) => sweep::parse_range(&r).map_err(bad_input)?,
                (Some(k), Some(v), None) => (k, v.split(',').map(|v| v.trim().to_string()).filter(|v| !v.is_empty()).collect()),
                _ => return Err(bad_input("give --key KEY --values V1,V2,... or --set-range KEY=START:STOP:STEP")),
            };
            if values.is_empty() {
                return Err(bad_input("--values lists no value"));
            }
            let policies: Vec<String> = policies.iter().flat_map(|p| p.split(',')).map(|p| p.trim().to_string()).filter(|p| !p.is_empty()).collect();
            let (shard_i, shard_n) = shard.as_deref().map(sweep::parse_shard).transpose().map_err(bad_input)?.unwrap_or((0, 1));
            let spec = sweep::Spec { key: key.clone(), values, policies, trials, seed };
            let base = load(&cfg, perception.as_deref(), &[])?;
            let fingerprint = spec.fingerprint(&serde_json::to_string(&base).expect("config serialises"));
            // Every point's configuration is checked before any trial runs.
            let points = spec.points();
            let rigs: Vec<Rig> = points
                .iter()
                .map(|p| load(&cfg, perception.as_deref(), &p.sets(&key)).and_then(|c| Rig::new(c).map_err(bad_input)))
                .collect::<Result<_, _>>()?;
            for rig in &rigs {
                experiments::scheduler::check_tracker(rig).map_err(bad_input)?;
            }
            let threads = worker_threads(threads);
            let store = sweep::Store::create(&out, &spec, fingerprint).map_err(|e| bad_input(format!("--out {}: {e}", out.display())))?;
            let io = |path: &Path, e: std::io::Error| {
                eprintln!("error: {}: {e}", path.display());
                ExitCode::from(1)
            };
            let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
            let mine: Vec<usize> = (0..points.len()).filter(|k| k % shard_n == shard_i).collect();
            println!("{:>16} {:>12} {:>7} {:>8} {:>14} {:>9}", key.rsplit('.').next().unwrap_or(&key), "policy", "trials", "returns", "Wilson 95 %", "rate Hz");
            let mut results = Vec::new();
            for &k in &mine {
                let (p, rig) = (&points[k], &rigs[k]);
                let r = match store.finished(k).filter(|_| resume) {
                    Some(r) => r,
                    None => {
                        let partial = store.partial_path(k);
                        let fp = experiments::records::fingerprint(&serde_json::to_string(&rig.cfg).expect("config serialises"), seed, trials);
                        let (done, journal) = if resume && partial.exists() {
                            let (done, len) = experiments::records::read(&partial, &fp).map_err(bad_input)?;
                            (done, experiments::records::Journal::append(&partial, len).map_err(|e| io(&partial, e))?)
                        } else {
                            (Vec::new(), experiments::records::Journal::create(&partial, &fp).map_err(|e| io(&partial, e))?)
                        };
                        if progress {
                            eprintln!("point {}/{}: {key}={}{}", k + 1, points.len(), p.value, p.policy.as_ref().map_or(String::new(), |p| format!(", {p}")));
                        }
                        let recs = match batch::run_journaled(rig, trials, seed, threads, progress, done, Some(journal)) {
                            Ok(recs) => recs,
                            Err(batch::Stopped::Io(e)) => return Err(io(&partial, e)),
                            Err(batch::Stopped::Tracker { trial, message, .. }) => {
                                eprintln!("error: {key}={}, trial {trial}: {message}", p.value);
                                eprintln!("the sweep is incomplete: the finished points are kept in {}; fix the tracker and run again with --resume", out.display());
                                return Err(ExitCode::from(3));
                            }
                        };
                        let r = sweep::PointResult::new(p, rig, &recs, seed);
                        store.finish(&r).map_err(|e| io(&out, e))?;
                        r
                    }
                };
                println!("{:>16} {:>12} {:>7} {:>8} {:>6.0}-{:<5.0}% {:>9.1}", r.value, r.policy, r.trials, r.returns, 100.0 * r.ci95[0], 100.0 * r.ci95[1], r.rate_hz);
                results.push(r);
            }
            if shard_n > 1 {
                eprintln!("shard {shard_i}/{shard_n}: {} of {} points in {}; combine the shards with `pingpong merge --out DIR SHARD_DIRS...`", mine.len(), points.len(), out.display());
            } else {
                write_sweep(&out, &key, &results)?;
            }
        }
        Command::Merge { dirs, out } => {
            let (spec, results) = experiments::sweep::merge(&dirs).map_err(bad_input)?;
            std::fs::create_dir_all(&out).map_err(|e| bad_input(format!("--out {}: {e}", out.display())))?;
            write_sweep(&out, &spec.key, &results)?;
        }
        Command::Ball { state, state_file, duration, dt, out, cfg } => {
            if !(duration > 0.0 && duration <= 60.0) {
                return Err(bad_input(format!("--duration {duration}: allowed 0 < duration <= 60 s")));
            }
            if !(dt > 0.0 && dt <= 0.01) {
                return Err(bad_input(format!("--dt {dt}: allowed 0 < dt <= 0.01 s")));
            }
            let config = load(&cfg, None, &[])?;
            let model = sim::world::WorldModel { ball: config.ball, surfaces: config.surfaces };
            let mut text = rollout::header(&model, dt);
            match (state, state_file) {
                (Some(s), _) => {
                    let s0 = rollout::parse_state(&s).map_err(bad_input)?;
                    text += &rollout::csv_rows(&rollout::rollout(&model, &s0, duration, dt));
                }
                (None, Some(path)) => {
                    let p = path.display().to_string();
                    let body = std::fs::read_to_string(&path).map_err(|e| bad_input(format!("--state-file {p}: {e}")))?;
                    let states = rollout::read_states(&p, &body).map_err(bad_input)?;
                    text = text.replacen("t,x,y,z", "id,t,x,y,z", 1);
                    for st in &states {
                        for line in rollout::csv_rows(&rollout::rollout(&model, &st.state(), duration, dt)).lines() {
                            text += &format!("{},{line}\n", st.id);
                        }
                    }
                }
                (None, None) => unreachable!("clap requires one of them"),
            }
            write(&out, text.as_bytes())?;
            eprintln!("wrote {}", out.display());
        }
        Command::Stare { dataset, split, tracker, tracker_command, tracker_startup_timeout_ms, tracker_timeout_ms, window_ms, mode, fps, latency, init_ms, seed, pme_ms, cas, asynchronous, residual_latency, out } => {
            use experiments::evaluation as ev;
            if !(window_ms > 0.0 && window_ms <= 1000.0) {
                return Err(bad_input(format!("--window-ms {window_ms}: allowed 0 < W <= 1000")));
            }
            if !(fps > 0.0 && fps <= 10_000.0) {
                return Err(bad_input(format!("--fps {fps}: allowed 0 < fps <= 10000")));
            }
            if let Some(ms) = pme_ms
                && !(ms.is_finite() && (0.0..=1000.0).contains(&ms))
            {
                return Err(bad_input(format!("--pme-ms {ms}: allowed 0 ..= 1000")));
            }
            if asynchronous.is_some() && mode != ev::Mode::Stare {
                return Err(bad_input("--asynchronous runs under --mode stare only"));
            }
            let enhancements = ev::Enhancements {
                pme_us: pme_ms.map(|ms| ms * 1000.0),
                cas,
                asynchronous: match asynchronous {
                    Some(0) | None => None,
                    Some(k) => Some((k, ev::parse_latency(&residual_latency).map_err(bad_input)?)),
                },
            };
            let external = external_tracker(&tracker, tracker_command.as_deref(), tracker_startup_timeout_ms, tracker_timeout_ms)?;
            let spec = ev::RunSpec {
                enhancements,
                tracker,
                window_us: (window_ms * 1000.0).round() as i64,
                mode,
                fps,
                latency: ev::parse_latency(&latency).map_err(bad_input)?,
                init_us: (init_ms * 1000.0).round() as i64,
                seed,
                external,
            };
            if spec.external.is_none() {
                ev::make_tracker(&spec.tracker, 1, 1).map_err(bad_input)?;
            }
            let names = ev::split(&dataset, split.as_deref()).map_err(bad_input)?;
            // Everything is read and run before anything is written; only a faulted external
            // tracker writes early: the sequences it finished, marked incomplete.
            let mut preds = Vec::new();
            let mut rows = Vec::new();
            let mut failed = None;
            for (i, name) in names.iter().enumerate() {
                let seq = perception::dataset::load_sequence(&dataset, name).map_err(bad_input)?;
                let boxes = match ev::run_sequence(&seq, &spec) {
                    Ok(b) => b,
                    Err(ev::RunError::Input(m)) => return Err(bad_input(m)),
                    // a tracker that never ran is bad configuration; one that ran before, a fault
                    Err(ev::RunError::Start(m)) if i == 0 => return Err(bad_input(format!("--tracker-command: {m}"))),
                    Err(ev::RunError::Tracker(m) | ev::RunError::Start(m)) => {
                        failed = Some((name.clone(), m));
                        break;
                    }
                };
                let text = perception::dataset::format_predictions(&boxes);
                let rows_f: Vec<[f64; 4]> = boxes.iter().map(perception::metrics::to_row).collect();
                let scores = ev::score(&seq.gt, &rows_f, &out.join(format!("{name}.txt"))).map_err(bad_input)?;
                rows.push((name.clone(), scores));
                preds.push((name.clone(), text));
                if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
                    eprint!("\rsequence {}/{}", i + 1, names.len());
                }
            }
            let t = ev::table(rows);
            std::fs::create_dir_all(&out).map_err(|e| bad_input(format!("--out {}: {e}", out.display())))?;
            for (name, text) in &preds {
                write(&out.join(format!("{name}.txt")), text.as_bytes())?;
            }
            write(&out.join("metrics.csv"), t.csv().as_bytes())?;
            let done: Vec<&String> = preds.iter().map(|(n, _)| n).collect();
            let status = match &failed {
                None => serde_json::json!({ "complete": true, "sequences": done }),
                Some((seq, why)) => serde_json::json!({ "complete": false, "sequences": done, "failed_sequence": seq, "error": why, "sequences_requested": names.len() }),
            };
            write(&out.join("status.json"), (serde_json::to_string_pretty(&status).expect("json") + "\n").as_bytes())?;
            print!("{}", t.pretty());
            eprintln!("wrote {} prediction files, {} and {}", preds.len(), out.join("metrics.csv").display(), out.join("status.json").display());
            if let Some((seq, why)) = failed {
                eprintln!("error: sequence {seq}: {why}");
                eprintln!("the run is incomplete: {} of {} sequences scored (status.json: \"complete\": false)", preds.len(), names.len());
                return Err(ExitCode::from(3));
            }
        }
        Command::Export { out, sequences, camera, seed, duration, scene, stereo, cfg } => {
            use experiments::export::{GT_HZ, MAX_WAIT_S, MIN_ROWS};
            if sequences == 0 || sequences > 10_000 {
                return Err(bad_input(format!("--sequences {sequences}: allowed 1 ..= 10000")));
            }
            // (at least a few rows of the 500 Hz ground truth)
            let min_s = MIN_ROWS as f64 / GT_HZ;
            if !(duration >= min_s && duration <= 60.0) {
                return Err(bad_input(format!("--duration {duration}: allowed {min_s} ..= 60 s")));
            }
            // The geometry and the scene come from the flags: a --set of them would be ignored.
            for set in &cfg.sets {
                let key = set.split('=').next().unwrap_or_default().trim();
                let flag = match key {
                    "camera.width" | "camera.height" | "camera.focal_px" => "--camera (davis346: 346 x 260 px, 4 mm lens; imx636: 1280 x 720 px, 8 mm lens)",
                    "camera.scene" => "--scene (ball or full)",
                    _ => continue,
                };
                return Err(bad_input(format!("--set {key}: export takes it from {flag}")));
            }
            fresh_dir("--out", &out)?;
            // The full scene's trial plays with oracle perception: the sequence shows the world, not a tracker's effect on it.
            // Its trial runs until the ball has been in view for --duration at the latest, unless its outcome ends it sooner.
            let full = scene == experiments::export::SceneKind::Full;
            let extra: Vec<String> = if full { vec![format!("trial.max_duration_s={}", (duration + MAX_WAIT_S).min(30.0))] } else { Vec::new() };
            let rig = Rig::new(load(&cfg, full.then_some("oracle"), &extra)?).map_err(bad_input)?;
            // Sequences are independent: rendered in parallel, written in order.
            use rayon::prelude::*;
            let bar = batch::progress_bar(sequences, 0, std::io::IsTerminal::is_terminal(&std::io::stderr()));
            let eyes = if stereo { experiments::export::Eyes::Stereo } else { experiments::export::Eyes::Left };
            let tiles = experiments::export::camera_tiles(camera, sequences, eyes);
            let seqs: Result<Vec<Vec<_>>, _> = (0..sequences)
                .into_par_iter()
                .map(|i| {
                    let s = experiments::export::sequence(&rig, camera, scene, eyes, seed, i, duration, tiles);
                    bar.inc(1);
                    s
                })
                .collect::<Result<_, _>>();
            bar.finish_and_clear();
            let seqs: Vec<_> = seqs.map_err(bad_input)?.into_iter().flatten().collect();
            let names = experiments::export::write_dataset(&out, &seqs).map_err(|e| {
                eprintln!("error: {e}");
                ExitCode::from(1)
            })?;
            let events: usize = seqs.iter().map(|s| s.events.len()).sum();
            eprintln!("wrote {} sequences ({events} events) to {}", names.len(), out.display());
        }
        Command::Eval { dataset, results, split } => {
            use experiments::evaluation as ev;
            let names = ev::split(&dataset, split.as_deref()).map_err(bad_input)?;
            let mut rows = Vec::new();
            for name in &names {
                let gt_path = dataset.join("anno_t").join(format!("{name}.txt"));
                let gt_text = std::fs::read_to_string(&gt_path).map_err(|e| bad_input(format!("{}: {e}", gt_path.display())))?;
                let (_, gt) = perception::dataset::parse_annotations(&gt_path, &gt_text).map_err(bad_input)?;
                let p = results.join(format!("{name}.txt"));
                let text = std::fs::read_to_string(&p).map_err(|e| bad_input(format!("{}: {e}", p.display())))?;
                let pred = perception::dataset::parse_predictions(&p, &text).map_err(bad_input)?;
                if pred.len() != gt.len() {
                    let fix = if pred.len() > gt.len() { "its extra rows ignored" } else { "its missing rows scored as empty boxes" };
                    eprintln!("warning: {} has {} rows for {} GT rows: {fix}, as the official evaluator does", p.display(), pred.len(), gt.len());
                }
                rows.push((name.clone(), ev::score(&gt, &pred, &p).map_err(bad_input)?));
            }
            print!("{}", ev::table(rows).pretty());
        }
        Command::TrackerServer { tracker } => {
            experiments::evaluation::make_tracker(&tracker, 1, 1).map_err(bad_input)?;
            let make = |c: &perception::external::CameraInfo| experiments::evaluation::make_tracker(&tracker, c.width, c.height).expect("checked above");
            let mut input = std::io::stdin().lock();
            let mut output = std::io::BufWriter::new(std::io::stdout().lock());
            perception::external::serve(&tracker, make, &mut input, &mut output).map_err(|e| {
                eprintln!("error: tracker-server: {e}");
                ExitCode::from(1)
            })?;
        }
        Command::Convert { input, output, width, height } => convert(&input, &output, width, height)?,
        Command::Trajectory { input } => {
            let name = input.display().to_string();
            let text = if name == "-" { std::io::read_to_string(std::io::stdin()) } else { std::fs::read_to_string(&input) };
            let text = text.map_err(|e| bad_input(format!("{name}: {e}")))?;
            let out = experiments::trajectory::plan(&name, &text).map_err(bad_input)?;
            println!("{}", serde_json::to_string_pretty(&out).expect("json"));
        }
        Command::Fk { q, cfg } => {
            let rig = Rig::new(load(&cfg, None, &[])?).map_err(bad_input)?;
            let q: Vec<f64> = q.split(',').map(|x| x.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| bad_input(format!("--q {q:?}: expected comma-separated numbers")))?;
            if q.len() != rig.chain.dof() {
                return Err(bad_input(format!("--q has {} values: the arm has {} joints", q.len(), rig.chain.dof())));
            }
            let tip = rig.chain.fk(&q);
            let t = tip.translation.vector;
            let r = tip.rotation.to_rotation_matrix();
            let json = serde_json::json!({
                "q": q,
                "bat_link": rig.cfg.arm.bat_link,
                "position": [t.x, t.y, t.z],
                "rotation": (0..3).map(|i| (0..3).map(|j| r[(i, j)]).collect::<Vec<f64>>()).collect::<Vec<_>>(),
                "base_xyz": rig.cfg.arm.base_xyz,
                "base_yaw_deg": rig.cfg.arm.base_yaw_deg,
            });
            println!("{}", serde_json::to_string_pretty(&json).expect("json"));
        }
    }
    Ok(())
}
