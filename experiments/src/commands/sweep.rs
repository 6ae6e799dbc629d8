//! `pingpong sweep` and `pingpong merge`: a batch per value of one key (and per policy).

use super::{CliError, RunArgs, bad_input, create_out, failed, interactive, load, open_journal, write, write_png};
use experiments::trial::{Components, Rig, check_tracker};
use experiments::{batch, records, sweep};
use std::path::{Path, PathBuf};

/// Sweep one configuration key over values (optionally for several policies): a batch per
/// point; sweep.csv, sweep.svg and sweep.png with the success rate and its Wilson interval.
#[derive(clap::Args)]
pub struct SweepArgs {
    /// The dotted key to vary, e.g. perception.latency.mean_ms (with --values).
    #[arg(long, required_unless_present = "set_range", conflicts_with = "set_range")]
    pub key: Option<String>,
    /// Comma-separated values (TOML syntax each, e.g. 10,20,40 or "continuous","frames").
    #[arg(long, allow_hyphen_values = true, requires = "key")]
    pub values: Option<String>,
    /// KEY=START:STOP:STEP, e.g. perception.latency.mean_ms=10:100:10 (STOP included).
    #[arg(long, value_name = "KEY=START:STOP:STEP", allow_hyphen_values = true)]
    pub set_range: Option<String>,
    /// Compare these policies at every value (comma-separated), e.g. planner,planner-kf.
    #[arg(long)]
    pub policies: Option<String>,
    /// Trials per point.
    #[arg(long, default_value_t = 60)]
    pub trials: usize,
    #[arg(long, default_value = "out/sweep")]
    pub out: PathBuf,
    /// The success sweep.svg plots: legal returns or hits (sweep.csv has both).
    #[arg(long, value_enum, default_value = "returns")]
    pub success: sweep::Success,
    /// Run only the points with index % N == I (0 <= I < N); combine with `pingpong merge`.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// (--resume keeps the finished points of an interrupted sweep in --out and resumes the
    /// point in progress from its trial journal)
    #[command(flatten)]
    pub run: RunArgs,
}

pub fn run(args: SweepArgs) -> Result<(), CliError> {
    let SweepArgs {
        key,
        values,
        set_range,
        policies,
        trials,
        out,
        success,
        shard,
        run,
    } = args;
    let (seed, resume) = (run.seed, run.resume);
    if trials == 0 {
        return Err(bad_input("--trials must be at least 1"));
    }
    let (key, values) = match (key, values, set_range) {
        (_, _, Some(r)) => sweep::parse_range(&r).map_err(bad_input)?,
        (Some(k), Some(v), None) => (
            k,
            v.split(',')
                .map(|v| v.trim().to_string())
                .filter(|v| !v.is_empty())
                .collect(),
        ),
        _ => {
            return Err(bad_input(
                "give --key KEY --values V1,V2,... or --set-range KEY=START:STOP:STEP",
            ));
        }
    };
    if values.is_empty() {
        return Err(bad_input("--values lists no value"));
    }
    let policies: Vec<String> = policies
        .iter()
        .flat_map(|p| p.split(','))
        .map(|p| p.trim().to_string())
        .filter(|p| !p.is_empty())
        .collect();
    let (shard_i, shard_n) = shard
        .as_deref()
        .map(sweep::parse_shard)
        .transpose()
        .map_err(bad_input)?
        .unwrap_or((0, 1));
    let spec = sweep::Spec {
        key: key.clone(),
        values,
        policies,
        trials,
        seed,
    };
    let base = load(&run.cfg, run.perception.as_deref(), &[])?;
    let fingerprint = spec.fingerprint(&serde_json::to_string(&base).expect("config serialises"));
    // Every point's configuration is checked before any trial runs.
    let points = spec.points();
    let rigs: Vec<Rig> = points
        .iter()
        .map(|p| load(&run.cfg, run.perception.as_deref(), &p.sets(&key)).and_then(|c| Rig::new(c).map_err(bad_input)))
        .collect::<Result<_, _>>()?;
    for rig in &rigs {
        check_tracker(rig).map_err(bad_input)?;
    }
    let threads = run.threads();
    let store = sweep::Store::create(&out, &spec, fingerprint)
        .map_err(|e| bad_input(format!("--out {}: {e}", out.display())))?;
    let io = |path: &Path, e: std::io::Error| failed(format!("{}: {e}", path.display()));
    let progress = interactive();
    let mine: Vec<usize> = (0..points.len()).filter(|k| k % shard_n == shard_i).collect();
    println!(
        "{:>16} {:>12} {:>7} {:>8} {:>14} {:>6} {:>14} {:>9}",
        key.rsplit('.').next().unwrap_or(&key),
        "policy",
        "trials",
        "returns",
        "Wilson 95 %",
        "hits",
        "Wilson 95 %",
        "rate Hz"
    );
    let mut results = Vec::new();
    for &k in &mine {
        let (p, rig) = (&points[k], &rigs[k]);
        let r = match store.finished(k).filter(|_| resume) {
            Some(r) => r,
            None => {
                let partial = store.partial_path(k);
                let fp = records::fingerprint(
                    &serde_json::to_string(&rig.cfg).expect("config serialises"),
                    seed,
                    trials,
                );
                let (done, journal) = open_journal(&partial, &fp, resume)?;
                if progress {
                    eprintln!(
                        "point {}/{}: {key}={}{}",
                        k + 1,
                        points.len(),
                        p.value,
                        p.policy.as_ref().map_or(String::new(), |p| format!(", {p}"))
                    );
                }
                let recs = match batch::run_journaled(
                    rig,
                    Components::configured(),
                    trials,
                    seed,
                    threads,
                    progress,
                    done,
                    Some(journal),
                ) {
                    Ok(recs) => recs,
                    Err(batch::Stopped::Io(e)) => return Err(io(&partial, e)),
                    Err(batch::Stopped::Tracker { trial, message, .. }) => {
                        return Err(CliError::TrackerFault(format!(
                            "{key}={}, trial {trial}: {message}\nthe sweep is incomplete: the finished points are kept in {}; fix the tracker and run again with --resume",
                            p.value,
                            out.display()
                        )));
                    }
                };
                let r = sweep::PointResult::new(p, rig, &recs, seed);
                store.finish(&r).map_err(|e| io(&out, e))?;
                r
            }
        };
        println!(
            "{:>16} {:>12} {:>7} {:>8} {:>6.0}-{:<5.0}% {:>6} {:>6.0}-{:<5.0}% {:>9.1}",
            r.value,
            r.policy,
            r.trials,
            r.returns,
            100.0 * r.ci95[0],
            100.0 * r.ci95[1],
            r.hits,
            100.0 * r.hits_ci95[0],
            100.0 * r.hits_ci95[1],
            r.rate_hz
        );
        results.push(r);
    }
    if shard_n > 1 {
        eprintln!(
            "shard {shard_i}/{shard_n}: {} of {} points in {}; combine the shards with `pingpong merge --out DIR SHARD_DIRS...`",
            mine.len(),
            points.len(),
            out.display()
        );
    } else {
        write_sweep(&out, &key, &results, success)?;
    }
    Ok(())
}

/// Merge the folders of a sharded sweep into one sweep.csv, sweep.svg and sweep.png.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// The sweep folders (each shard's --out).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    #[arg(long, default_value = "out/sweep")]
    pub out: PathBuf,
    /// The success sweep.svg plots: legal returns or hits.
    #[arg(long, value_enum, default_value = "returns")]
    pub success: sweep::Success,
}

pub fn merge(args: MergeArgs) -> Result<(), CliError> {
    let MergeArgs { dirs, out, success } = args;
    let (spec, results) = sweep::merge(&dirs).map_err(bad_input)?;
    create_out(&out)?;
    write_sweep(&out, &spec.key, &results, success)
}

/// sweep.csv, sweep.svg and sweep.png of a complete sweep.
fn write_sweep(out: &Path, key: &str, results: &[sweep::PointResult], success: sweep::Success) -> Result<(), CliError> {
    write(&out.join("sweep.csv"), sweep::csv(key, results).as_bytes())?;
    let svg = sweep::svg(key, results, success);
    write(&out.join("sweep.svg"), svg.as_bytes())?;
    write_png(out, "sweep.png", &svg)?;
    eprintln!("wrote sweep.csv, sweep.svg and sweep.png in {}", out.display());
    Ok(())
}
