//! `pingpong reproduce`: the paper's perception-latency vs success experiment (Fig. 5c), five
//! conditions on the paper's scenario, in batches of 20 trials: hits as the paper counts them
//! and legal returns, with Wilson 95 % intervals, each condition's 20-trial prediction
//! interval against the paper's count, and the three findings' significance.

use crate::batch;
use crate::config::{self, ConfigError, Sources};
use crate::stats::{Z_ONE_SIDED_95, binomial_prediction95, mcnemar_z, two_proportion_z, wilson95};
use crate::trial::Rig;
use sim::outcome::Outcome;

/// A condition of Fig. 5c: its perception preset, the paper's result (hits / 20) and the
/// tracker speed the paper measured (its figure's table: mean, std, min, max in Hz).
pub struct Condition {
    pub preset: &'static str,
    pub label: &'static str,
    pub paper_hits: u32,
    pub paper_speed: Speed,
}

/// A measured tracker speed (Hz).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Speed {
    pub mean: f64,
    pub std: f64,
    pub min: f64,
    pub max: f64,
}

const fn speed(mean: f64, min: f64, max: f64, std: f64) -> Speed {
    Speed { mean, std, min, max }
}

/// The five conditions, in the paper's order (docs/reference.md §1).
pub const CONDITIONS: [Condition; 5] = [
    Condition {
        preset: "mixformer-23hz",
        label: "MixFormer 23.0 Hz",
        paper_hits: 0,
        paper_speed: speed(23.0, 12.4, 37.0, 4.7),
    },
    Condition {
        preset: "mixformer-37hz",
        label: "MixFormer 36.9 Hz",
        paper_hits: 5,
        paper_speed: speed(36.9, 17.5, 59.5, 8.8),
    },
    Condition {
        preset: "mixformer-55hz",
        label: "MixFormer 55.3 Hz",
        paper_hits: 7,
        paper_speed: speed(55.3, 10.6, 95.0, 17.2),
    },
    Condition {
        preset: "mixformer-frames-40hz",
        label: "MixFormer* 40 Hz frames",
        paper_hits: 2,
        paper_speed: speed(39.9, 19.0, 83.7, 9.2),
    },
    Condition {
        preset: "keeptrack-33hz",
        label: "KeepTrack 33.2 Hz",
        paper_hits: 1,
        paper_speed: speed(33.2, 20.9, 44.1, 4.3),
    },
];

pub const TRIALS_PER_BATCH: usize = 20;

/// A count over the batches: per batch of 20, in total, and its Wilson 95 % interval.
#[derive(Clone, Debug, PartialEq)]
pub struct Tally {
    pub per_batch: Vec<usize>,
    pub total: usize,
    pub ci95: (f64, f64),
}

impl Tally {
    /// The tally of one success flag per trial, in trial order.
    fn of(flags: &[bool]) -> Self {
        let per_batch: Vec<usize> = flags
            .chunks(TRIALS_PER_BATCH)
            .map(|b| b.iter().filter(|&&f| f).count())
            .collect();
        let total = per_batch.iter().sum();
        Self {
            per_batch,
            total,
            ci95: wilson95(total, flags.len()),
        }
    }
}

/// One condition's result.
pub struct ConditionResult {
    pub preset: &'static str,
    pub label: &'static str,
    pub paper_hits: u32,
    pub trials: usize,
    /// The paper's success: hits (the ball sent back toward the launcher).
    pub hits: Tally,
    /// The stricter field's success: legal returns.
    pub returns: Tally,
    /// Each trial's hit, in trial order (trial i of every condition shares its launch).
    pub hit_per_trial: Vec<bool>,
    /// The tracker's measured output rate, per cycle (1 / latency).
    pub speed: Speed,
    pub latency_ms: f64,
}

impl ConditionResult {
    pub fn hit_rate(&self) -> f64 {
        self.hits.total as f64 / self.trials as f64
    }

    pub fn return_rate(&self) -> f64 {
        self.returns.total as f64 / self.trials as f64
    }

    /// The 95 % prediction interval of a 20-trial batch at our hit rate.
    pub fn prediction95(&self) -> (usize, usize) {
        binomial_prediction95(TRIALS_PER_BATCH, self.hit_rate())
    }

    /// Whether the paper's 20-trial count is inside [`Self::prediction95`].
    pub fn paper_inside(&self) -> bool {
        let (lo, hi) = self.prediction95();
        (lo..=hi).contains(&(self.paper_hits as usize))
    }
}

/// The rig of every condition: the paper scenario named `scenario` (see
/// [`config::SCENARIOS`]), the user's robot, file and `--set`s, the preset.
pub fn rigs(
    scenario: &str,
    robot: Option<&str>,
    file: Option<(&str, &str)>,
    sets: &[String],
) -> Result<Vec<(&'static Condition, Rig)>, ConfigError> {
    let text = config::SCENARIOS
        .iter()
        .find(|(n, _)| *n == scenario)
        .map(|(_, t)| *t)
        .ok_or_else(|| {
            let names: Vec<&str> = config::SCENARIOS.iter().map(|(n, _)| *n).collect();
            ConfigError(format!(
                "--scenario {scenario:?} is unknown: allowed {}",
                names.join(", ")
            ))
        })?;
    CONDITIONS
        .iter()
        .map(|c| {
            let cfg = config::load(&Sources {
                scenario: Some(("paper scenario", text)),
                robot,
                file,
                perception: Some(c.preset),
                sets,
            })?;
            Ok((c, Rig::new(cfg)?))
        })
        .collect()
}

/// Runs every condition: `batches` x 20 trials, batch b of every condition on the same launch
/// seeds (paired conditions), on the paper scenario `scenario` plus the user's file and `--set`s.
#[allow(clippy::too_many_arguments)]
pub fn run(
    scenario: &str,
    robot: Option<&str>,
    file: Option<(&str, &str)>,
    sets: &[String],
    batches: usize,
    seed: u64,
    threads: usize,
    progress: bool,
) -> Result<Vec<ConditionResult>, ConfigError> {
    let mut out = Vec::new();
    for (c, rig) in rigs(scenario, robot, file, sets)? {
        if progress {
            eprintln!("{} ...", c.label);
        }
        let recs = batch::run(&rig, batches * TRIALS_PER_BATCH, seed, threads, progress);
        let s = batch::summary(&rig, &recs, seed);
        let p = &s["perception"];
        let r = |k: &str| p["output_rate_hz"][k].as_f64().unwrap_or(0.0);
        let hit_per_trial: Vec<bool> = recs.iter().map(|r| r.hit.is_some()).collect();
        out.push(ConditionResult {
            preset: c.preset,
            label: c.label,
            paper_hits: c.paper_hits,
            trials: recs.len(),
            hits: Tally::of(&hit_per_trial),
            returns: Tally::of(
                &recs
                    .iter()
                    .map(|r| r.outcome == Outcome::LegalReturn)
                    .collect::<Vec<_>>(),
            ),
            hit_per_trial,
            speed: speed(r("mean"), r("min"), r("max"), r("std")),
            latency_ms: p["latency_ms"]["mean"].as_f64().unwrap_or(0.0),
        });
    }
    Ok(out)
}

/// A finding of Fig. 5c as an order between two conditions' hit rates, `low` below `high`.
pub struct Finding {
    pub what: &'static str,
    pub low: &'static str,
    pub high: &'static str,
}

/// The paper's three findings (docs/reference.md §1).
pub const FINDINGS: [Finding; 3] = [
    Finding {
        what: "success rises with tracker rate",
        low: "mixformer-23hz",
        high: "mixformer-55hz",
    },
    Finding {
        what: "continuous sampling beats 40 Hz frames at a similar rate",
        low: "mixformer-frames-40hz",
        high: "mixformer-37hz",
    },
    Finding {
        what: "the slower, more accurate tracker loses",
        low: "keeptrack-33hz",
        high: "mixformer-55hz",
    },
];

impl Finding {
    /// The two conditions of the finding in `rs` (None if one is absent).
    fn pair<'a>(&self, rs: &'a [ConditionResult]) -> Option<(&'a ConditionResult, &'a ConditionResult)> {
        let get = |p: &str| rs.iter().find(|r| r.preset == p);
        Some((get(self.low)?, get(self.high)?))
    }

    /// McNemar's one-sided z of the order in `rs` on hits: the conditions run the same
    /// launches, so the test compares them trial by trial.
    pub fn z(&self, rs: &[ConditionResult]) -> Option<f64> {
        let (a, b) = self.pair(rs)?;
        let pairs = a.hit_per_trial.iter().zip(&b.hit_per_trial);
        let only_low = pairs.clone().filter(|(x, y)| **x && !**y).count();
        let only_high = pairs.filter(|(x, y)| !**x && **y).count();
        Some(mcnemar_z(only_low, only_high))
    }

    /// The unpaired two-proportion z of the same order on legal returns.
    pub fn z_returns(&self, rs: &[ConditionResult]) -> Option<f64> {
        let (a, b) = self.pair(rs)?;
        Some(two_proportion_z(a.returns.total, a.trials, b.returns.total, b.trials))
    }
}

fn per20(k: usize, n: usize) -> f64 {
    TRIALS_PER_BATCH as f64 * k as f64 / n as f64
}

pub fn table(rs: &[ConditionResult]) -> String {
    let mut s = format!(
        "{:<24} {:>16} {:>6} {:>8} {:>10} {:>9} {:>7} {:>8} {:>10}\n",
        "condition", "speed Hz", "paper", "hits/20", "Wilson", "PI95/20", "inside", "ret/20", "Wilson"
    );
    for r in rs {
        let (lo, hi) = r.prediction95();
        s += &format!(
            "{:<24} {:>9.1} +-{:>4.1} {:>6} {:>8.1} {:>4.0}-{:<3.0}% {:>5}-{:<3} {:>7} {:>8.1} {:>4.0}-{:<3.0}%\n",
            r.label,
            r.speed.mean,
            r.speed.std,
            r.paper_hits,
            per20(r.hits.total, r.trials),
            100.0 * r.hits.ci95.0,
            100.0 * r.hits.ci95.1,
            lo,
            hi,
            if r.paper_inside() { "yes" } else { "NO" },
            per20(r.returns.total, r.trials),
            100.0 * r.returns.ci95.0,
            100.0 * r.returns.ci95.1,
        );
    }
    let batches = rs.first().map_or(0, |r| r.hits.per_batch.len());
    s += &format!(
        "(speed: the tracker's measured output rate per cycle, mean +- std; paper and hits: hits / 20, ours the mean of {batches} batch{}; PI95: a 20-trial batch at our hit rate; ret: legal returns)\n",
        if batches == 1 { "" } else { "es" }
    );
    let verdict = |z: f64| {
        if z > Z_ONE_SIDED_95 {
            "significant"
        } else {
            "not significant"
        }
    };
    for f in &FINDINGS {
        if let (Some(z), Some(zr)) = (f.z(rs), f.z_returns(rs)) {
            s += &format!(
                "{}: {} < {}: hits z = {z:.2} ({}, paired McNemar), legal returns z = {zr:.2} ({})\n",
                f.what,
                f.low,
                f.high,
                verdict(z),
                verdict(zr)
            );
        }
    }
    s += "(one-sided at 5 %: z > 1.645)\n";
    s
}

pub fn csv(rs: &[ConditionResult]) -> String {
    let mut s = String::from(
        "preset,condition,paper_hits_per_20,trials,hits,hit_rate,hits_ci95_low,hits_ci95_high,hits_per_20,pi95_low_per_20,pi95_high_per_20,paper_inside_pi95,returns,return_rate,returns_ci95_low,returns_ci95_high,speed_mean_hz,speed_std_hz,speed_min_hz,speed_max_hz,latency_mean_ms,per_batch_hits,per_batch_returns\n",
    );
    let join = |v: &[usize]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(" ");
    for r in rs {
        let (lo, hi) = r.prediction95();
        s += &format!(
            "{},{},{},{},{},{:.6},{:.6},{:.6},{:.3},{},{},{},{},{:.6},{:.6},{:.6},{:.3},{:.3},{:.3},{:.3},{:.3},{},{}\n",
            r.preset,
            r.label,
            r.paper_hits,
            r.trials,
            r.hits.total,
            r.hit_rate(),
            r.hits.ci95.0,
            r.hits.ci95.1,
            per20(r.hits.total, r.trials),
            lo,
            hi,
            r.paper_inside(),
            r.returns.total,
            r.return_rate(),
            r.returns.ci95.0,
            r.returns.ci95.1,
            r.speed.mean,
            r.speed.std,
            r.speed.min,
            r.speed.max,
            r.latency_ms,
            join(&r.hits.per_batch),
            join(&r.returns.per_batch),
        );
    }
    s
}

/// Fig. 5c as an SVG bar chart: our hit rate per condition with its Wilson interval and each
/// batch's hits / 20 as dots, the paper's hits / 20 and our legal-return rate as markers.
pub fn svg(rs: &[ConditionResult]) -> String {
    let (w, h, left, bottom, top) = (920.0, 440.0, 70.0, 130.0, 40.0);
    let plot_h = h - bottom - top;
    let y = |rate: f64| top + plot_h * (1.0 - rate);
    let bw = (w - left - 30.0) / rs.len() as f64;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    s += &format!(
        "<text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">Robotic ping-pong: hits vs perception (Fig. 5c)</text>\n",
        w / 2.0
    );
    for k in 0..=5 {
        let r = k as f64 / 5.0;
        s += &format!(
            "<line x1=\"{left}\" x2=\"{}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"#ddd\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{:.0} %</text>\n",
            w - 30.0,
            y(r),
            y(r),
            left - 6.0,
            y(r) + 4.0,
            100.0 * r
        );
    }
    for (i, r) in rs.iter().enumerate() {
        let x0 = left + i as f64 * bw + 0.2 * bw;
        let rate = r.hit_rate();
        s += &format!(
            "<rect x=\"{x0:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"#4a78c2\"/>\n",
            y(rate),
            0.6 * bw,
            y(0.0) - y(rate)
        );
        // each batch's hits / 20, spread across the bar's width so equal counts stay visible
        let n = r.hits.per_batch.len();
        for (j, &k) in r.hits.per_batch.iter().enumerate() {
            let xj = x0 + 0.6 * bw * (j as f64 + 0.5) / n as f64;
            s += &format!(
                "<circle cx=\"{xj:.1}\" cy=\"{:.1}\" r=\"2.5\" fill=\"#9db7e3\" stroke=\"#27477a\" stroke-width=\"0.6\"/>\n",
                y(k as f64 / TRIALS_PER_BATCH as f64)
            );
        }
        let xc = x0 + 0.3 * bw;
        s += &format!(
            "<line x1=\"{xc:.1}\" x2=\"{xc:.1}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"black\" stroke-width=\"1.5\"/>\n",
            y(r.hits.ci95.0),
            y(r.hits.ci95.1)
        );
        let paper = r.paper_hits as f64 / 20.0;
        s += &format!(
            "<circle cx=\"{xc:.1}\" cy=\"{:.1}\" r=\"5\" fill=\"#e07b24\"/>\n",
            y(paper)
        );
        let (xr, yr) = (x0 + 0.6 * bw + 10.0, y(r.return_rate()));
        s += &format!(
            "<path d=\"M{xr:.1},{:.1} l5,5 l-5,5 l-5,-5 z\" fill=\"#2e8b57\"/>\n",
            yr - 5.0
        );
        s += &format!(
            "<text x=\"{xc:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>\n",
            y(0.0) + 18.0,
            r.label
        );
        s += &format!(
            "<text x=\"{xc:.1}\" y=\"{:.1}\" text-anchor=\"middle\" fill=\"#555\">{:.1} +- {:.1} Hz, n = {}</text>\n",
            y(0.0) + 34.0,
            r.speed.mean,
            r.speed.std,
            r.trials
        );
    }
    let ly = h - 50.0;
    s += &format!(
        "<rect x=\"{left}\" y=\"{}\" width=\"12\" height=\"12\" fill=\"#4a78c2\"/><text x=\"{}\" y=\"{}\">simulated hits (Wilson 95 %; dots: each batch of 20)</text>\n",
        ly - 10.0,
        left + 18.0,
        ly
    );
    s += &format!(
        "<circle cx=\"{}\" cy=\"{}\" r=\"5\" fill=\"#e07b24\"/><text x=\"{}\" y=\"{}\">paper, hits / 20</text>\n",
        left + 376.0,
        ly - 4.0,
        left + 386.0,
        ly
    );
    s += &format!(
        "<path d=\"M{},{} l5,5 l-5,5 l-5,-5 z\" fill=\"#2e8b57\"/><text x=\"{}\" y=\"{}\">simulated legal returns</text>\n",
        left + 526.0,
        ly - 9.0,
        left + 536.0,
        ly
    );
    s += "</svg>\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_preset_draws_the_speeds_the_paper_measured() {
        // 100,000 cycles of each condition's preset, through the configuration as a run
        // builds it, against Fig. 5c's table: the tolerances (mean 2 %, std 10 %)
        // are 20-60 standard errors wide at this n, so they test the fit, not the luck
        for c in &CONDITIONS {
            let cfg = config::load(&Sources {
                scenario: Some(("paper scenario", config::PAPER_TOML)),
                perception: Some(c.preset),
                ..Sources::default()
            })
            .unwrap();
            let mut lat = perception::Latency::new(cfg.perception.latency.model().unwrap(), 0, 11);
            let hz: Vec<f64> = (0..100_000)
                .map(|_| 1e6 / lat.cycle_us(std::time::Duration::ZERO) as f64)
                .collect();
            let (mean, min, max, std) = crate::stats::moments(&hz).unwrap();
            let p = c.paper_speed;
            assert!((mean - p.mean).abs() < 0.02 * p.mean, "{}: mean {mean}", c.preset);
            assert!((std - p.std).abs() < 0.10 * p.std, "{}: std {std}", c.preset);
            // inside the measured range (whole-us latencies move a rate by < 0.01 Hz), and
            // reaching near both ends: within 12 % of the span, since the frames condition's
            // fastest measured cycle (83.7 Hz, 4.8 std above its mean) lies in a tail a
            // single-peaked density reaches rarely (100,000 draws: 76.7 Hz)
            let span = p.max - p.min;
            assert!(min >= p.min - 0.01 && max <= p.max + 0.01, "{}: {min}-{max}", c.preset);
            assert!(
                min < p.min + 0.12 * span && max > p.max - 0.12 * span,
                "{}: {min}-{max}",
                c.preset
            );
        }
    }

    #[test]
    fn the_figure_rasterises_to_a_png_of_its_size() {
        let tally = |k| Tally {
            per_batch: vec![k],
            total: k,
            ci95: wilson95(k, 20),
        };
        let r = ConditionResult {
            preset: "p",
            label: "L",
            paper_hits: 5,
            trials: 20,
            hits: tally(6),
            returns: tally(4),
            hit_per_trial: vec![false; 20],
            speed: speed(40.0, 20.0, 60.0, 9.0),
            latency_ms: 25.0,
        };
        let png = crate::output::png_from_svg(&svg(&[r])).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        // IHDR: width and height, big-endian, at bytes 16..24
        let (w, h) = (
            u32::from_be_bytes(png[16..20].try_into().unwrap()),
            u32::from_be_bytes(png[20..24].try_into().unwrap()),
        );
        assert_eq!((w, h), (920, 440));
    }
}
