//! `pingpong stare`: a tracker over an ESOT500-layout dataset, official-layout predictions.

use super::{CliError, bad_input, create_out, interactive, write};
use experiments::evaluation as ev;
use std::path::PathBuf;

/// Run a tracker over an ESOT500-layout dataset and write official-layout predictions.
#[derive(clap::Args)]
pub struct Args {
    /// The dataset folder (aedat4/, anno_t/, test.txt).
    #[arg(long)]
    pub dataset: PathBuf,
    /// A split file (one sequence name a line); default <dataset>/test.txt.
    #[arg(long)]
    pub split: Option<PathBuf>,
    /// centroid, recency-centroid, circle-fit, correlation, motion-centroid or external
    /// (see --tracker-command).
    #[arg(long, default_value = "centroid")]
    pub tracker: perception::TrackerKind,
    /// The external tracker's command line, split like a shell would (no shell runs),
    /// e.g. "python3 python/examples/centroid_tracker.py".
    #[arg(long, value_name = "CMD")]
    pub tracker_command: Option<String>,
    /// How long the external tracker may take to start and answer the handshake (ms).
    #[arg(long, default_value_t = 30_000.0)]
    pub tracker_startup_timeout_ms: f64,
    /// How long one external tracker reply may take before it counts as hung (ms).
    #[arg(long, default_value_t = 2_000.0)]
    pub tracker_timeout_ms: f64,
    /// Sampling window W (ms).
    #[arg(long, default_value_t = 20.0)]
    pub window_ms: f64,
    #[arg(long, value_enum, default_value = "stare")]
    pub mode: experiments::evaluation::Mode,
    /// Frame rate of the frame-based modes (Hz); 500 matches the GT rate.
    #[arg(long, default_value_t = 500.0)]
    pub fps: f64,
    /// fixed:MS, profile:MEAN_MS,SIGMA_MS or measured:MULTIPLIER (the wall time of each
    /// call; not reproducible run to run).
    #[arg(long, default_value = "measured:1")]
    pub latency: String,
    /// Extra latency of the initialisation (ms).
    #[arg(long, default_value_t = 0.0)]
    pub init_ms: f64,
    /// Seed of the latency profile.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Predictive Motion Extrapolation (eq. 30) with this lookahead (ms).
    #[arg(long)]
    pub pme_ms: Option<f64>,
    /// Context-Aware Sampling (eqs. 37-39; alpha 0.5, beta 0.05, gamma 50 ms).
    #[arg(long)]
    pub cas: bool,
    /// Asynchronous tracking: run a centroid residual tracker K times per base cycle (STARE
    /// mode; K = 0: off).
    #[arg(long, value_name = "K")]
    pub asynchronous: Option<usize>,
    /// The residual tracker's latency (with --asynchronous).
    #[arg(long, default_value = "fixed:1")]
    pub residual_latency: String,
    /// The robot's self-filter before the tracker, margin in px (bare flag: 1.5): the events
    /// the robot's own body explains are dropped, placed by the sequence's robot/<seq>.json
    /// (its model at its encoder readings) through calibration/<seq>.json, which a
    /// full-scene export writes.
    #[arg(long, value_name = "MARGIN_PX", num_args = 0..=1, default_missing_value = "1.5")]
    pub self_filter: Option<f64>,
    /// Output folder for <seq>.txt and metrics.csv.
    #[arg(long, default_value = "out/stare")]
    pub out: PathBuf,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let Args {
        dataset,
        split,
        tracker,
        tracker_command,
        tracker_startup_timeout_ms,
        tracker_timeout_ms,
        window_ms,
        mode,
        fps,
        latency,
        init_ms,
        seed,
        pme_ms,
        cas,
        asynchronous,
        residual_latency,
        self_filter,
        out,
    } = args;
    if let Some(m) = self_filter
        && !(m.is_finite() && (0.0..=100.0).contains(&m))
    {
        return Err(bad_input(format!("--self-filter {m}: allowed 0 ..= 100 (px)")));
    }
    let self_filter = self_filter.map(|margin_px| perception::SelfFilter {
        margin_px,
        ..perception::SelfFilter::default()
    });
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
    let external = external_tracker(
        tracker,
        tracker_command.as_deref(),
        tracker_startup_timeout_ms,
        tracker_timeout_ms,
    )?;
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
    let names = ev::split(&dataset, split.as_deref()).map_err(bad_input)?;
    // Everything is read and run before anything is written; only a faulted external
    // tracker writes early: the sequences it finished, marked incomplete.
    let mut preds = Vec::new();
    let mut traces = Vec::new();
    let mut rows = Vec::new();
    let mut failed = None;
    for (i, name) in names.iter().enumerate() {
        let mut seq = perception::dataset::load_sequence(&dataset, name).map_err(bad_input)?;
        if let Some(filter) = &self_filter {
            let (body, calibration) =
                experiments::body::load(&dataset, name, (seq.width, seq.height)).map_err(bad_input)?;
            let mut events = seq.events.events().to_vec();
            body.mask_events(filter, &calibration, &mut events, None);
            seq.events = perception::EventStream::from_sorted(events).expect("a subsequence stays sorted");
        }
        let ev::SequenceRun { boxes, latencies_us } = match ev::run_sequence(&seq, &spec) {
            Ok(run) => run,
            Err(ev::RunError::Input(m)) => return Err(bad_input(m)),
            // a tracker that never ran is bad configuration; one that ran before, a fault
            Err(ev::RunError::Start(m)) if i == 0 => return Err(bad_input(format!("--tracker-command: {m}"))),
            Err(ev::RunError::Tracker(m) | ev::RunError::Start(m)) => {
                failed = Some((name.clone(), m));
                break;
            }
        };
        let text = perception::dataset::format_predictions(&boxes);
        // scored as written, read back as `eval` reads it
        let (scores, _) = ev::score_text(&seq.gt, &out.join(format!("{name}.txt")), &text).map_err(bad_input)?;
        rows.push((name.clone(), scores));
        preds.push((name.clone(), text));
        traces.push((format!("sequence {name}"), latencies_us));
        if interactive() {
            eprint!("\rsequence {}/{}", i + 1, names.len());
        }
    }
    let t = ev::table(rows);
    create_out(&out)?;
    for (name, text) in &preds {
        write(&out.join(format!("{name}.txt")), text.as_bytes())?;
    }
    write(&out.join("metrics.csv"), t.csv().as_bytes())?;
    // a measured run's cycles, replayable by perception.latency.model = "trace"
    if let perception::LatencyModel::Measured { multiplier } = spec.latency {
        let origin = format!(
            "pingpong stare --tracker {} --latency measured:{multiplier}",
            spec.tracker
        );
        let text = perception::latency::format_trace(&origin, traces.iter().map(|(n, l)| (n.clone(), l.as_slice())));
        write(&out.join("latency_trace.csv"), text.as_bytes())?;
    }
    let done: Vec<&String> = preds.iter().map(|(n, _)| n).collect();
    let status = match &failed {
        None => serde_json::json!({ "complete": true, "sequences": done }),
        Some((seq, why)) => {
            serde_json::json!({ "complete": false, "sequences": done, "failed_sequence": seq, "error": why, "sequences_requested": names.len() })
        }
    };
    write(
        &out.join("status.json"),
        (serde_json::to_string_pretty(&status).expect("json") + "\n").as_bytes(),
    )?;
    print!("{}", t.pretty());
    eprintln!(
        "wrote {} prediction files, {} and {}",
        preds.len(),
        out.join("metrics.csv").display(),
        out.join("status.json").display()
    );
    if let Some((seq, why)) = failed {
        return Err(CliError::TrackerFault(format!(
            "sequence {seq}: {why}\nthe run is incomplete: {} of {} sequences scored (status.json: \"complete\": false)",
            preds.len(),
            names.len()
        )));
    }
    Ok(())
}

/// `--tracker external` with its `--tracker-command`; `None` for an in-process tracker.
fn external_tracker(
    tracker: perception::TrackerKind,
    command: Option<&str>,
    startup_ms: f64,
    timeout_ms: f64,
) -> Result<Option<perception::external::ExternalConfig>, CliError> {
    use perception::TrackerKind::External;
    for (flag, v) in [
        ("--tracker-startup-timeout-ms", startup_ms),
        ("--tracker-timeout-ms", timeout_ms),
    ] {
        if !(v.is_finite() && (1.0..=600_000.0).contains(&v)) {
            return Err(bad_input(format!("{flag} {v}: allowed 1 ..= 600000")));
        }
    }
    match (tracker, command) {
        (External, None) => Err(bad_input(
            "--tracker external needs --tracker-command \"PROGRAM ARGS...\"",
        )),
        (External, Some(c)) => {
            let words = shlex::split(c)
                .filter(|w| !w.is_empty())
                .ok_or_else(|| bad_input(format!("--tracker-command {c:?}: unbalanced quotes, or empty")))?;
            Ok(Some(perception::external::ExternalConfig {
                command: words,
                startup_timeout_ms: startup_ms,
                timeout_ms,
            }))
        }
        (other, Some(_)) => Err(bad_input(format!(
            "--tracker-command needs --tracker external (got --tracker {other})"
        ))),
        (_, None) => Ok(None),
    }
}
