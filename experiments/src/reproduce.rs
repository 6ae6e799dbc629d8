//! `pingpong reproduce`: the paper's perception-latency vs success experiment (Fig. 5c), five
//! conditions on the paper's scenario, in batches of 20 trials, with Wilson 95 % intervals.

use crate::batch;
use crate::config::{self, ConfigError, Sources};
use crate::stats::wilson95;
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

/// One condition's result.
pub struct ConditionResult {
    pub preset: &'static str,
    pub label: &'static str,
    pub paper_hits: u32,
    /// Legal returns in each batch of 20.
    pub per_batch: Vec<usize>,
    pub returns: usize,
    pub trials: usize,
    pub ci95: (f64, f64),
    pub rate_hz: f64,
    pub latency_ms: f64,
}

/// The rig of every condition: the paper scenario, the user's robot, file and `--set`s, the preset.
pub fn rigs(
    robot: Option<&str>,
    file: Option<(&str, &str)>,
    sets: &[String],
) -> Result<Vec<(&'static Condition, Rig)>, ConfigError> {
    CONDITIONS
        .iter()
        .map(|c| {
            let cfg = config::load(&Sources {
                scenario: Some(("paper scenario", config::PAPER_TOML)),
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
/// seeds (paired conditions), on the paper scenario plus the user's file and `--set`s.
pub fn run(
    robot: Option<&str>,
    file: Option<(&str, &str)>,
    sets: &[String],
    batches: usize,
    seed: u64,
    threads: usize,
    progress: bool,
) -> Result<Vec<ConditionResult>, ConfigError> {
    let mut out = Vec::new();
    for (c, rig) in rigs(robot, file, sets)? {
        if progress {
            eprintln!("{} ...", c.label);
        }
        let recs = batch::run(&rig, batches * TRIALS_PER_BATCH, seed, threads, progress);
        let per_batch: Vec<usize> = recs
            .chunks(TRIALS_PER_BATCH)
            .map(|b| b.iter().filter(|r| r.outcome == Outcome::LegalReturn).count())
            .collect();
        let returns: usize = per_batch.iter().sum();
        let s = batch::summary(&rig, &recs, seed);
        out.push(ConditionResult {
            preset: c.preset,
            label: c.label,
            paper_hits: c.paper_hits,
            per_batch,
            returns,
            trials: recs.len(),
            ci95: wilson95(returns, recs.len()),
            rate_hz: s["perception"]["rate_hz"].as_f64().unwrap_or(0.0),
            latency_ms: s["perception"]["latency_ms"]["mean"].as_f64().unwrap_or(0.0),
        });
    }
    Ok(out)
}

pub fn table(rs: &[ConditionResult]) -> String {
    let mut s = format!(
        "{:<26} {:>8} {:>9} {:>10} {:>14} {:>17}\n",
        "condition", "rate Hz", "lat ms", "paper /20", "ours /20", "Wilson 95 %"
    );
    for r in rs {
        let per20 = 20.0 * r.returns as f64 / r.trials as f64;
        s += &format!(
            "{:<26} {:>8.1} {:>9.2} {:>10} {:>14.1} {:>8.0}-{:.0} %\n",
            r.label,
            r.rate_hz,
            r.latency_ms,
            r.paper_hits,
            per20,
            100.0 * r.ci95.0,
            100.0 * r.ci95.1
        );
    }
    s
}

pub fn csv(rs: &[ConditionResult]) -> String {
    let mut s = String::from(
        "preset,condition,paper_hits_per_20,trials,returns,success_rate,ci95_low,ci95_high,rate_hz,latency_mean_ms,per_batch\n",
    );
    for r in rs {
        let pb: Vec<String> = r.per_batch.iter().map(|x| x.to_string()).collect();
        s += &format!(
            "{},{},{},{},{},{:.6},{:.6},{:.6},{:.3},{:.3},{}\n",
            r.preset,
            r.label,
            r.paper_hits,
            r.trials,
            r.returns,
            r.returns as f64 / r.trials as f64,
            r.ci95.0,
            r.ci95.1,
            r.rate_hz,
            r.latency_ms,
            pb.join(" ")
        );
    }
    s
}

/// Fig. 5c as an SVG bar chart: our success rate per condition with its Wilson interval, and
/// the paper's hits/20 as markers.
pub fn svg(rs: &[ConditionResult]) -> String {
    let (w, h, left, bottom, top) = (920.0, 420.0, 70.0, 110.0, 40.0);
    let plot_h = h - bottom - top;
    let y = |rate: f64| top + plot_h * (1.0 - rate);
    let bw = (w - left - 30.0) / rs.len() as f64;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    s += &format!(
        "<text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">Robotic ping-pong: success rate vs perception (Fig. 5c)</text>\n",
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
        let rate = r.returns as f64 / r.trials as f64;
        s += &format!(
            "<rect x=\"{x0:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"#4a78c2\"/>\n",
            y(rate),
            0.6 * bw,
            y(0.0) - y(rate)
        );
        let xc = x0 + 0.3 * bw;
        s += &format!(
            "<line x1=\"{xc:.1}\" x2=\"{xc:.1}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"black\" stroke-width=\"1.5\"/>\n",
            y(r.ci95.0),
            y(r.ci95.1)
        );
        let paper = r.paper_hits as f64 / 20.0;
        s += &format!(
            "<circle cx=\"{xc:.1}\" cy=\"{:.1}\" r=\"5\" fill=\"#e07b24\"/>\n",
            y(paper)
        );
        s += &format!(
            "<text x=\"{xc:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>\n",
            y(0.0) + 18.0,
            r.label
        );
        s += &format!(
            "<text x=\"{xc:.1}\" y=\"{:.1}\" text-anchor=\"middle\" fill=\"#555\">{:.1} Hz, n = {}</text>\n",
            y(0.0) + 34.0,
            r.rate_hz,
            r.trials
        );
    }
    s += &format!(
        "<rect x=\"{left}\" y=\"{}\" width=\"12\" height=\"12\" fill=\"#4a78c2\"/><text x=\"{}\" y=\"{}\">simulated (Wilson 95 % interval)</text>\n",
        h - 40.0,
        left + 18.0,
        h - 30.0
    );
    s += &format!(
        "<circle cx=\"{}\" cy=\"{}\" r=\"5\" fill=\"#e07b24\"/><text x=\"{}\" y=\"{}\">paper, hits / 20</text>\n",
        left + 286.0,
        h - 34.0,
        left + 296.0,
        h - 30.0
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
            assert!(min < p.min + 0.12 * span && max > p.max - 0.12 * span, "{}: {min}-{max}", c.preset);
        }
    }

    #[test]
    fn the_figure_rasterises_to_a_png_of_its_size() {
        let r = ConditionResult {
            preset: "p",
            label: "L",
            paper_hits: 5,
            per_batch: vec![4],
            returns: 4,
            trials: 20,
            ci95: wilson95(4, 20),
            rate_hz: 40.0,
            latency_ms: 25.0,
        };
        let png = crate::output::png_from_svg(&svg(&[r])).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        // IHDR: width and height, big-endian, at bytes 16..24
        let (w, h) = (
            u32::from_be_bytes(png[16..20].try_into().unwrap()),
            u32::from_be_bytes(png[20..24].try_into().unwrap()),
        );
        assert_eq!((w, h), (920, 420));
    }
}
