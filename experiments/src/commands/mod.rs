//! The subcommands of `pingpong`, a file each: every one parses its own [`clap::Args`] and
//! runs as `run(args) -> Result<(), CliError>`; the error owns the exit code. What several
//! commands share (the configuration flags, the trial journal, replays) lives here.

pub mod ball;
pub mod batch;
pub mod convert;
pub mod eval;
pub mod export;
pub mod fk;
pub mod reproduce;
pub mod stare;
pub mod sweep;
pub mod tracker_server;
pub mod trajectory;

use clap::Args;
use experiments::config::{self, Config, Sources};
use experiments::records::{self, Journal};
use experiments::trial::{Rig, TrialRecord};
use std::fmt::Display;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Why a command stopped; each kind has its exit code.
#[derive(Debug)]
pub enum CliError {
    /// Bad input (a flag, key, value or file): nothing was written.
    BadInput(String),
    /// An output could not be written or rendered, or the command's own I/O failed.
    Failed(String),
    /// An external tracker crashed, hung or broke the protocol mid-run; the work finished so
    /// far was kept and marked incomplete.
    TrackerFault(String),
}

impl CliError {
    pub const FAILED: u8 = 1;
    pub const BAD_INPUT: u8 = 2;
    pub const TRACKER_FAULT: u8 = 3;

    pub fn exit_code(&self) -> ExitCode {
        ExitCode::from(match self {
            Self::Failed(_) => Self::FAILED,
            Self::BadInput(_) => Self::BAD_INPUT,
            Self::TrackerFault(_) => Self::TRACKER_FAULT,
        })
    }

    pub fn message(&self) -> &str {
        match self {
            Self::BadInput(m) | Self::Failed(m) | Self::TrackerFault(m) => m,
        }
    }
}

/// Bad input, naming what is wrong and what is allowed.
pub fn bad_input(msg: impl Display) -> CliError {
    CliError::BadInput(msg.to_string())
}

/// A failed output or I/O step.
pub fn failed(msg: impl Display) -> CliError {
    CliError::Failed(msg.to_string())
}

/// Where the configuration comes from (shared by the subcommands).
#[derive(Args)]
pub struct ConfigArgs {
    /// A TOML file overriding the embedded defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The robot: rm65 (default) or iiwa14, applied before --config.
    #[arg(long)]
    pub robot: Option<String>,
    /// Override one key, e.g. --set perception.latency.mean_ms=40 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

impl ConfigArgs {
    /// The `--config` file as (path for messages, contents).
    pub fn file(&self) -> Result<Option<(String, String)>, CliError> {
        match &self.config {
            Some(p) => Ok(Some((
                p.display().to_string(),
                std::fs::read_to_string(p).map_err(|e| bad_input(format!("--config {}: {e}", p.display())))?,
            ))),
            None => Ok(None),
        }
    }
}

/// The configuration: defaults, the `--config` file, the perception preset, the `--set`s
/// and `extra` overrides, in that order.
pub fn load(cfg: &ConfigArgs, perception: Option<&str>, extra: &[String]) -> Result<Config, CliError> {
    let file_text = cfg.file()?;
    let sets: Vec<String> = cfg.sets.iter().chain(extra).cloned().collect();
    if let Some((alias, name, why)) = config::PRESET_ALIASES.iter().find(|a| Some(a.0) == perception) {
        eprintln!("note: --perception {alias} is an alias of {name} ({why})");
    }
    let src = Sources {
        robot: cfg.robot.as_deref(),
        file: file_text.as_ref().map(|(p, t)| (p.as_str(), t.as_str())),
        perception,
        sets: &sets,
        scenario: None,
    };
    config::load(&src).map_err(bad_input)
}

/// What a batch of trials is run with (batch and sweep).
#[derive(Args)]
pub struct RunArgs {
    /// Batch seed: trial i uses a seed derived from (seed, i).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub cfg: ConfigArgs,
    /// A perception preset: events (default), oracle, or one of the Fig. 5c presets.
    #[arg(long)]
    pub perception: Option<String>,
    /// Worker threads (results do not depend on it); default: all cores.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Continue an interrupted run from its trial journal (same configuration, seed and
    /// trial count), running only the trials it lacks.
    #[arg(long)]
    pub resume: bool,
}

impl RunArgs {
    /// `--threads`, defaulting to all cores.
    pub fn threads(&self) -> usize {
        worker_threads(self.threads)
    }
}

/// `--threads`, defaulting to all cores.
pub fn worker_threads(threads: Option<usize>) -> usize {
    threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// A rerun replay of some trials (batch and reproduce).
#[derive(Args)]
pub struct ReplayArgs {
    /// Also write a rerun replay (.rrd) of the trials of --rerun-trials.
    #[arg(long, value_name = "FILE.rrd")]
    pub rerun: Option<PathBuf>,
    /// The trials the replay shows, e.g. 0 or 0,3,5-7 (several: each under trialK/).
    #[arg(long, alias = "rerun-trial", default_value = "0", value_name = "LIST")]
    pub rerun_trials: String,
}

impl ReplayArgs {
    /// `--rerun-trials LIST` ("0", "0,3,5-7"), each below `trials`; empty without `--rerun`.
    pub fn trials(&self, trials: usize) -> Result<Vec<usize>, CliError> {
        let list = &self.rerun_trials;
        if self.rerun.is_none() {
            return Ok(Vec::new());
        }
        if !cfg!(feature = "rerun") {
            return Err(bad_input(
                "--rerun: this build has no rerun support (built with --no-default-features)",
            ));
        }
        let err = || {
            bad_input(format!(
                "--rerun-trials {list:?}: expected trial numbers or ranges like 0,3,5-7, each in 0 ..= {}",
                trials - 1
            ))
        };
        let mut out = Vec::new();
        for part in list.split(',').map(str::trim) {
            let (a, b) = part.split_once('-').unwrap_or((part, part));
            let (a, b) = (
                a.trim().parse::<usize>().map_err(|_| err())?,
                b.trim().parse::<usize>().map_err(|_| err())?,
            );
            if a > b || b >= trials {
                return Err(err());
            }
            out.extend((a..=b).filter(|k| !out.contains(k)).collect::<Vec<_>>());
        }
        Ok(out)
    }
}

/// Runs the listed trials of each rig again with a trace (each is a pure function of (rig,
/// seed, index), so it is the trial of the batch) and writes them into one replay.
pub fn write_replay(sets: &[(&Rig, Vec<(usize, String)>)], seed: u64, path: &Path) -> Result<(), CliError> {
    #[cfg(feature = "rerun")]
    {
        use experiments::trial::{Components, Trace, trial_seed, try_run_trial};
        let mut runs = Vec::new();
        for (rig, trials) in sets {
            for (k, prefix) in trials {
                let mut trace = Trace::default();
                let record = try_run_trial(
                    rig,
                    Components::configured(),
                    *k,
                    trial_seed(seed, *k as u64),
                    Some(&mut trace),
                )
                .map_err(|why| CliError::TrackerFault(format!("the replay of trial {k}: {why}")))?;
                runs.push((*rig, prefix.clone(), trace, record));
            }
        }
        let replays: Vec<experiments::replay::Replay> = runs
            .iter()
            .map(|(rig, prefix, trace, record)| experiments::replay::Replay {
                prefix: prefix.clone(),
                rig,
                trace,
                record,
            })
            .collect();
        experiments::replay::write(&replays, path).map_err(|e| failed(format!("writing {}: {e}", path.display())))?;
        eprintln!(
            "wrote {} ({} trials; open it with `rerun {}`)",
            path.display(),
            replays.len(),
            path.display()
        );
    }
    #[cfg(not(feature = "rerun"))]
    let _ = (sets, seed, path);
    Ok(())
}

/// The trial journal at `partial` for a run fingerprinted `fp`: with `resume` and a journal
/// there, its records and the journal reopened for appending; else a fresh journal.
pub fn open_journal(partial: &Path, fp: &str, resume: bool) -> Result<(Vec<TrialRecord>, Journal), CliError> {
    let io = |e: std::io::Error| failed(format!("{}: {e}", partial.display()));
    if resume && partial.exists() {
        let (done, len) = records::read(partial, fp).map_err(bad_input)?;
        Ok((done, Journal::append(partial, len).map_err(io)?))
    } else {
        Ok((Vec::new(), Journal::create(partial, fp).map_err(io)?))
    }
}

/// Writes `bytes` to `path` atomically.
pub fn write(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    experiments::output::write_atomic(path, bytes).map_err(|e| failed(format!("writing {}: {e}", path.display())))
}

/// Rasterises `svg` to `name` (a PNG) in `out`.
pub fn write_png(out: &Path, name: &str, svg: &str) -> Result<(), CliError> {
    let png = experiments::output::png_from_svg(svg).map_err(|e| failed(format!("rendering {name}: {e}")))?;
    write(&out.join(name), &png)
}

/// Creates `dir` (the value of `--out`) if missing.
pub fn create_out(dir: &Path) -> Result<(), CliError> {
    std::fs::create_dir_all(dir).map_err(|e| bad_input(format!("--out {}: {e}", dir.display())))
}

/// Whether stderr is a terminal (progress is drawn only there).
pub fn interactive() -> bool {
    std::io::IsTerminal::is_terminal(&std::io::stderr())
}
