//! `pingpong stare` / `pingpong eval`: a tracker over an ESOT500-layout dataset under STARE or
//! the two frame-based modes, official-layout prediction files, and the metrics table.

use perception::dataset::{self, DatasetError, Sequence};
use perception::enhancements::{CasConfig, ContextAwareSampling, PredictiveExtrapolation};
use perception::external::{CameraInfo, ExternalConfig, ExternalTracker};
use perception::metrics::{self, SequenceScores};
use perception::runner;
use perception::{BBox, CentroidConfig, Latency, LatencyModel, SensorSize, Tracker, TrackerKind};
use std::path::{Path, PathBuf};

/// The evaluation mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// STARE: continuous sampling, latency-aware matching.
    Stare,
    /// Frame-based, latency ignored: every frame processed, frame k scored against GT k.
    FramesIgnored,
    /// Frame-based, latency aware: frames arriving while busy are skipped.
    FramesAware,
}

/// `--tracker external` named without the process to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("--tracker external needs --tracker-command")]
pub struct NeedsCommand;

/// An in-process tracker of `kind` with its default parameters for a sensor of `sensor`.
pub fn make_tracker(kind: TrackerKind, sensor: SensorSize) -> Result<Box<dyn Tracker>, NeedsCommand> {
    kind.build(sensor, &CentroidConfig::default()).ok_or(NeedsCommand)
}

/// A `--latency` flag that names no valid latency model.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LatencyFlagError {
    #[error("--latency {0:?}: expected fixed:MS, profile:MEAN_MS,SIGMA_MS or measured:MULTIPLIER")]
    Syntax(String),
    #[error("--latency {0:?}: fixed:MS takes a finite MS >= 0")]
    Fixed(String),
    #[error("--latency {arg:?}: {error}")]
    Model {
        arg: String,
        error: perception::LatencyError,
    },
}

/// Parses `--latency`: `fixed:MS`, `profile:MEAN_MS,SIGMA_MS` (clipped to mean +- 5 sigma,
/// at least 1 us) or `measured:MULTIPLIER`.
pub fn parse_latency(s: &str) -> Result<LatencyModel, LatencyFlagError> {
    let err = || LatencyFlagError::Syntax(s.to_owned());
    let (kind, arg) = s.split_once(':').ok_or_else(err)?;
    let nums: Vec<f64> = arg
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| err())?;
    let model = match (kind, nums.as_slice()) {
        ("fixed", [ms]) if !(*ms >= 0.0 && ms.is_finite()) => {
            return Err(LatencyFlagError::Fixed(s.to_owned()));
        }
        ("fixed", [ms]) => LatencyModel::Fixed {
            latency_us: (ms * 1000.0).round() as i64,
        },
        ("profile", [mean, sigma]) => LatencyModel::Profile {
            mean_us: mean * 1000.0,
            sigma_us: sigma * 1000.0,
            min_us: ((mean - 5.0 * sigma) * 1000.0).round().max(1.0) as i64,
            max_us: ((mean + 5.0 * sigma) * 1000.0).round().max(1.0) as i64,
        },
        ("measured", [m]) => LatencyModel::Measured { multiplier: *m },
        _ => return Err(err()),
    };
    model.validate().map_err(|error| LatencyFlagError::Model {
        arg: s.to_owned(),
        error,
    })?;
    Ok(model)
}

/// The paper's enhancements, as `pingpong stare` flags.
#[derive(Clone, Debug, Default)]
pub struct Enhancements {
    /// Predictive Motion Extrapolation lookahead (us); None = off.
    pub pme_us: Option<f64>,
    /// Context-Aware Sampling with the paper's alpha, beta, gamma.
    pub cas: bool,
    /// Asynchronous tracking: a centroid residual tracker run k times per base cycle, with
    /// its own latency model.
    pub asynchronous: Option<(usize, LatencyModel)>,
}

/// What a run needs besides the dataset.
pub struct RunSpec {
    pub enhancements: Enhancements,
    pub tracker: TrackerKind,
    pub window_us: i64,
    pub mode: Mode,
    pub fps: f64,
    pub latency: LatencyModel,
    pub init_us: i64,
    pub seed: u64,
    /// The process to run for `--tracker external`.
    pub external: Option<ExternalConfig>,
}

/// Why a sequence produced no predictions.
#[derive(Debug)]
pub enum RunError {
    /// The specification does not fit the sequence (exit 2).
    Input(String),
    /// The external tracker could not be started or its handshake failed.
    Start(String),
    /// The external tracker faulted mid-sequence (exit 3).
    Tracker(String),
}

/// The tracker of `spec` for a sequence: in-process, or a fresh external process.
fn tracker_for(seq: &Sequence, spec: &RunSpec) -> Result<Box<dyn Tracker>, RunError> {
    match (&spec.external, spec.tracker) {
        (Some(cfg), TrackerKind::External) => {
            let cam = CameraInfo {
                id: 0,
                width: seq.width,
                height: seq.height,
            };
            let mut t = ExternalTracker::spawn(cfg, &[cam], spec.window_us).map_err(|e| RunError::Start(e.0))?;
            Ok(Box::new(t.pop().expect("one tracker per camera")))
        }
        (_, kind) => make_tracker(kind, sensor_of(seq)).map_err(|e| RunError::Input(e.to_string())),
    }
}

/// The sequence's sensor, as its trackers are built for it.
fn sensor_of(seq: &Sequence) -> SensorSize {
    SensorSize {
        width: seq.width,
        height: seq.height,
    }
}

/// One sequence's run: one predicted box per GT row (row 0 the initialisation box), and the
/// latency (us) of every tracker cycle, in order (the asynchronous mode's base cycles).
pub struct SequenceRun {
    pub boxes: Vec<BBox>,
    pub latencies_us: Vec<i64>,
}

/// Where STARE's template `[t, t + W]` starts: the window W ending at GT row 0 (`t_row0_us`),
/// or the stream's first W if row 0 comes sooner. The official loop always takes the stream's
/// first W (`[0, W]`), which is the same window when row 0 lies at most W after the first event
/// (ESOT500's rows, an export with `--lead-in-ms` <= W); after a longer lead-in its template
/// would show the moments before the ball reaches its first box. (The frame modes' template
/// starts at row 0.)
pub fn template_start(t_row0_us: i64, t_stream_us: i64, window_us: i64) -> i64 {
    (t_row0_us - window_us).max(t_stream_us)
}

/// Runs the tracker on one sequence.
pub fn run_sequence(seq: &Sequence, spec: &RunSpec) -> Result<SequenceRun, RunError> {
    let mut tracker = tracker_for(seq, spec)?;
    let e = &spec.enhancements;
    if e.cas {
        tracker = Box::new(ContextAwareSampling::new(tracker, CasConfig::default()));
    }
    if let Some(dt) = e.pme_us {
        tracker = Box::new(PredictiveExtrapolation::new(tracker, dt));
    }
    let g = seq.gt[0];
    let first = BBox {
        x: g[0] as f64,
        y: g[1] as f64,
        w: g[2] as f64,
        h: g[3] as f64,
    };
    let t0 = (seq.gt_times_s[0] * 1e6).round() as i64;
    let t_end = (seq.gt_times_s.last().copied().unwrap_or(0.0) * 1e6).round() as i64;
    let t_template = template_start(t0, seq.events.events().first().map_or(0, |e| e.t_us), spec.window_us);
    let mut latency =
        Latency::try_new(spec.latency.clone(), spec.init_us, spec.seed).map_err(|e| RunError::Input(e.to_string()))?;
    latency.keep_log();
    let boxes = match spec.mode {
        Mode::Stare => {
            let out = match &e.asynchronous {
                Some((k, residual_model)) => {
                    let mut residual = make_tracker(TrackerKind::Centroid, sensor_of(seq))
                        .map_err(|e| RunError::Input(e.to_string()))?;
                    let mut residual_latency = Latency::try_new(residual_model.clone(), 0, spec.seed ^ 0xa5)
                        .map_err(|e| RunError::Input(e.to_string()))?;
                    perception::asynchronous::run_stare_async(
                        &seq.events,
                        tracker.as_mut(),
                        residual.as_mut(),
                        &mut latency,
                        &mut residual_latency,
                        *k,
                        spec.window_us,
                        first,
                        t_template,
                        t_end,
                    )
                }
                None => runner::run_stare(
                    &seq.events,
                    tracker.as_mut(),
                    &mut latency,
                    spec.window_us,
                    first,
                    t_template,
                    t_end,
                ),
            };
            metrics::align(&seq.gt_times_s, &out.map_err(fault)?)
        }
        Mode::FramesAware => {
            let out = runner::run_frames_latency_aware(
                &seq.events,
                tracker.as_mut(),
                &mut latency,
                spec.window_us,
                spec.fps,
                first,
                t0,
                t_end,
            );
            metrics::align(&seq.gt_times_s, &out.map_err(fault)?)
        }
        Mode::FramesIgnored => {
            // One frame per GT row at the GT's own rate: frame k is scored against GT k.
            runner::run_frames_latency_ignored(
                &seq.events,
                tracker.as_mut(),
                spec.window_us,
                spec.fps,
                first,
                &seq.gt_times_s,
            )
            .map_err(fault)?
        }
    };
    // Row 0 is the initialisation box, as a pytracking tracker writes it (the scorer replaces
    // it by the GT anyway, as the official evaluator does; the alignment's numpy indexing
    // would put the last output there).
    let mut boxes = boxes;
    if let Some(row0) = boxes.first_mut() {
        *row0 = first;
    }
    Ok(SequenceRun {
        boxes,
        latencies_us: latency.take_log(),
    })
}

/// A tracker's fault mid-sequence.
fn fault(f: perception::Fault) -> RunError {
    RunError::Tracker(f.0)
}

/// The sequence names: `--split FILE`, else `<dataset>/test.txt`.
pub fn split(dataset: &Path, split: Option<&Path>) -> Result<Vec<String>, DatasetError> {
    let path: PathBuf = split.map_or_else(|| dataset.join("test.txt"), Path::to_path_buf);
    dataset::read_split(&path)
}

/// Per-sequence scores and the mean (official aggregation).
pub struct Table {
    pub rows: Vec<(String, SequenceScores)>,
    pub overall: SequenceScores,
}

pub fn table(rows: Vec<(String, SequenceScores)>) -> Table {
    let overall = metrics::aggregate(&rows.iter().map(|(_, s)| *s).collect::<Vec<_>>());
    Table { rows, overall }
}

impl Table {
    pub fn csv(&self) -> String {
        let mut s = String::from("sequence,auc,op50,op75,precision20,norm_precision20\n");
        let line = |name: &str, m: &SequenceScores| {
            format!(
                "{name},{:.2},{:.2},{:.2},{:.2},{:.2}\n",
                m.auc, m.op50, m.op75, m.precision20, m.norm_precision20
            )
        };
        for (n, m) in &self.rows {
            s += &line(n, m);
        }
        s += &line("overall", &self.overall);
        s
    }

    pub fn pretty(&self) -> String {
        let mut s = format!(
            "{:<24} {:>7} {:>7} {:>7} {:>7} {:>7}\n",
            "sequence", "AUC", "OP50", "OP75", "P@20", "NP@.2"
        );
        let line = |name: &str, m: &SequenceScores| {
            format!(
                "{name:<24} {:>7.2} {:>7.2} {:>7.2} {:>7.2} {:>7.2}\n",
                m.auc, m.op50, m.op75, m.precision20, m.norm_precision20
            )
        };
        for (n, m) in &self.rows {
            s += &line(n, m);
        }
        s += &line("overall", &self.overall);
        s
    }
}

/// A prediction file's text scored against its sequence's ground truth: the one scoring path
/// of `eval` (the file as read) and `stare` (the file it writes, so that it scores exactly what
/// it writes: a sub-pixel box written as a zero-size integer row is then scored as the official
/// code and `eval` score that row). Returns the scores and the file's row count.
pub fn score_text(gt: &[[i64; 4]], path: &Path, text: &str) -> Result<(SequenceScores, usize), ScoreTextError> {
    let pred = dataset::parse_predictions(path, text)?;
    Ok((score(gt, &pred, path)?, pred.len()))
}

/// Why a prediction file could not be scored: unreadable rows, or rows the conventions refuse.
#[derive(Debug, thiserror::Error)]
pub enum ScoreTextError {
    #[error(transparent)]
    Parse(#[from] DatasetError),
    #[error(transparent)]
    Score(#[from] ScoreError),
}

/// Scores predictions against a sequence's GT; errors name the prediction file.
pub fn score(seq_gt: &[[i64; 4]], pred: &[[f64; 4]], pred_path: &Path) -> Result<SequenceScores, ScoreError> {
    metrics::score_sequence(seq_gt, pred).map_err(|error| ScoreError {
        path: pred_path.to_path_buf(),
        error,
    })
}

/// Predictions the official conventions cannot score, with their file.
#[derive(Debug, thiserror::Error)]
#[error("{}: {error}", path.display())]
pub struct ScoreError {
    pub path: PathBuf,
    pub error: metrics::MetricsError,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_template_ends_at_gt_row_0_or_is_the_streams_first_window() {
        // a 50 ms lead-in, 20 ms window: [30, 50] ms, the moments just before row 0
        assert_eq!(template_start(50_000, 0, 20_000), 30_000);
        // a lead-in of exactly W: the official [0, W]
        assert_eq!(template_start(20_000, 0, 20_000), 0);
        // row 0 at the first event (ESOT500-style, or --lead-in-ms 0): the official [0, W]
        assert_eq!(template_start(0, 0, 20_000), 0);
        assert_eq!(template_start(1_000, 0, 20_000), 0);
    }

    #[test]
    fn stare_scores_the_rows_it_writes() {
        // GT: a 4 x 4 box at (10, 10), three rows. After the init box the tracker reports
        // sub-pixel boxes (0.6 x 0.6) at the same corner, which the prediction file holds as
        // the integer rows "10 10 0 0". The official cleaning (and `eval`) replaces a
        // zero-size row by the previous row, here the GT box: IoU 1 on every row, success at
        // the 20 thresholds below 1 (strict IoU > 1.0 fails), AUC 100 x 20 / 21 = 95.24.
        let gt = [[10, 10, 4, 4]; 3];
        let sub = BBox {
            x: 10.2,
            y: 10.2,
            w: 0.6,
            h: 0.6,
        };
        let boxes = [
            BBox {
                x: 10.0,
                y: 10.0,
                w: 4.0,
                h: 4.0,
            },
            sub,
            sub,
        ];
        let path = Path::new("seq.txt");
        let text = dataset::format_predictions(&boxes);
        assert_eq!(text.lines().nth(1), Some("10\t10\t0\t0"));
        let (written, n) = score_text(&gt, path, &text).unwrap();
        assert_eq!(n, 3);
        assert!((written.auc - 100.0 * 20.0 / 21.0).abs() < 1e-4, "{}", written.auc);
        // the boxes unwritten, as floats, are another file: the 0.6 px boxes are not
        // zero-size and overlap the GT by 0.6 x 0.6 px, IoU 0.36 / 16 = 0.0225, a success at
        // threshold 0 only (AUC 100 (1 + 19 / 3) / 21 = 34.92). Before `stare` scored its own
        // file it scored these, then truncated late (31.75): 63 points from what it wrote
        let floats: Vec<[f64; 4]> = boxes.iter().map(|b| [b.x, b.y, b.w, b.h]).collect();
        let unwritten = score(&gt, &floats, path).unwrap();
        assert!(
            (unwritten.auc - 100.0 * (1.0 + 19.0 / 3.0) / 21.0).abs() < 1e-4,
            "{}",
            unwritten.auc
        );
        // a file `eval` reads gives what `stare` scored
        assert_eq!(score_text(&gt, path, &text).unwrap().0, written);
    }
}
