//! `pingpong sweep` and `pingpong merge`: one batch per point (a value of one configuration
//! key, for each compared policy), each point's result stored as it completes, so a sweep
//! resumes where it stopped, splits across machines (`--shard I/N`) and merges back.
//!
//! Layout of a sweep folder: `sweep.json` (the manifest: key, values, policies, trials, seed
//! and the fingerprint of everything the results depend on), `points/NNNN.json` (one finished
//! point), `points/NNNN.partial` (the trial journal of a point in progress), and, once every
//! point is there, `sweep.csv`, `sweep.svg` and `sweep.png`.

use crate::batch;
use crate::trial::Rig;
use crate::trial::TrialRecord;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What a sweep varies and how much it runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spec {
    pub key: String,
    /// TOML literals, in order.
    pub values: Vec<String>,
    /// The policies compared at every value; empty: the configured one.
    pub policies: Vec<String>,
    pub trials: usize,
    pub seed: u64,
}

/// One point of the sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub index: usize,
    pub value: String,
    /// `None`: the configured policy.
    pub policy: Option<String>,
}

impl Point {
    /// The `--set`s that make this point's configuration from the sweep's base.
    pub fn sets(&self, key: &str) -> Vec<String> {
        let mut s = vec![format!("{key}={}", self.value)];
        s.extend(self.policy.iter().map(|p| format!("policy.name=\"{p}\"")));
        s
    }
}

impl Spec {
    /// Every point, value-major: for each value, each policy.
    pub fn points(&self) -> Vec<Point> {
        let policies: Vec<Option<String>> = if self.policies.is_empty() {
            vec![None]
        } else {
            self.policies.iter().cloned().map(Some).collect()
        };
        self.values
            .iter()
            .flat_map(|v| policies.iter().map(move |p| (v.clone(), p.clone())))
            .enumerate()
            .map(|(index, (value, policy))| Point { index, value, policy })
            .collect()
    }

    /// Everything the results depend on: the spec and the base configuration.
    pub fn fingerprint(&self, base_config_json: &str) -> String {
        format!(
            "pingpong-sweep v1 {} config={base_config_json}",
            serde_json::to_string(self).expect("spec serialises")
        )
    }
}

/// A sweep's flags or folders that do not make a sweep.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SweepError {
    #[error("--set-range {arg:?}: {why}; expected KEY=START:STOP:STEP, e.g. perception.latency.mean_ms=10:50:10")]
    Range { arg: String, why: String },
    #[error(
        "--shard {arg:?}: expected I/N with 0 <= I < N, e.g. 0/8 (SLURM: $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT)"
    )]
    Shard { arg: String },
    #[error("{}: {error}", path.display())]
    Read { path: PathBuf, error: String },
    #[error("{}: not a sweep manifest: {error}", path.display())]
    NotAManifest { path: PathBuf, error: String },
    #[error("{}: a different sweep (key, values, policies, trials, seed or configuration differ) from {}", path.display(), first.display())]
    OtherSweep { path: PathBuf, first: PathBuf },
    #[error("no sweep folder given")]
    NoFolder,
    #[error("{} of {of} points are in none of the folders: {}", points.len(), points.join(", "))]
    Missing { of: usize, points: Vec<String> },
}

/// `--set-range KEY=START:STOP:STEP`: the key and its values from START to STOP inclusive
/// (within a millionth of a step), printed with as many decimals as START and STEP have.
pub fn parse_range(arg: &str) -> Result<(String, Vec<String>), SweepError> {
    let err = |why: &str| SweepError::Range {
        arg: arg.to_owned(),
        why: why.to_owned(),
    };
    let (key, range) = arg.split_once('=').ok_or_else(|| err("no `=`"))?;
    let parts: Vec<&str> = range.split(':').map(str::trim).collect();
    let [a, b, s] = parts.as_slice() else {
        return Err(err("not three numbers"));
    };
    let num = |t: &str| {
        t.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| err(&format!("{t:?} is not a number")))
    };
    let (start, stop, step) = (num(a)?, num(b)?, num(s)?);
    if step <= 0.0 || stop < start {
        return Err(err("STEP must be > 0 and STOP >= START"));
    }
    // counted in f64 first: a huge count must be refused, not saturate and wrap to 0
    let count = ((stop - start) / step + 1e-6).floor() + 1.0;
    if count > 10_000.0 {
        return Err(err(&format!("{count:.0} values (at most 10000)")));
    }
    let n = count as usize;
    let decimals = |t: &str| t.split_once('.').map_or(0, |(_, f)| f.len());
    let d = decimals(a).max(decimals(s));
    let values = (0..n).map(|k| format!("{:.*}", d, start + k as f64 * step)).collect();
    Ok((key.trim().to_string(), values))
}

/// `--shard I/N` (0 <= I < N): this machine runs the points with index % N == I.
pub fn parse_shard(arg: &str) -> Result<(usize, usize), SweepError> {
    let err = || SweepError::Shard { arg: arg.to_owned() };
    let (i, n) = arg.split_once('/').ok_or_else(err)?;
    let (i, n) = (
        i.trim().parse::<usize>().map_err(|_| err())?,
        n.trim().parse::<usize>().map_err(|_| err())?,
    );
    if n == 0 || i >= n {
        return Err(err());
    }
    Ok((i, n))
}

/// One finished point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointResult {
    pub index: usize,
    pub value: String,
    /// The policy that ran.
    pub policy: String,
    pub trials: usize,
    pub returns: usize,
    pub success_rate: f64,
    pub ci95: [f64; 2],
    pub rate_hz: f64,
    pub latency_mean_ms: f64,
    /// Hits as the paper counts them (the ball sent back toward the launcher), with their
    /// Wilson interval (absent from points stored before hits were counted).
    #[serde(default)]
    pub hits: usize,
    #[serde(default)]
    pub hits_ci95: [f64; 2],
}

/// Which success a sweep's figure plots.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Success {
    /// Legal returns (the field's rule).
    #[default]
    Returns,
    /// Hits as the paper counts them (the ball sent back toward the launcher).
    Hits,
}

impl Success {
    fn title(self) -> &'static str {
        match self {
            Success::Returns => "Legal returns",
            Success::Hits => "Hits",
        }
    }
}

impl PointResult {
    /// The point's rate of `success` and its Wilson 95 % interval.
    pub fn rate(&self, success: Success) -> (f64, [f64; 2]) {
        match success {
            Success::Returns => (self.success_rate, self.ci95),
            Success::Hits => (self.hits as f64 / self.trials.max(1) as f64, self.hits_ci95),
        }
    }

    pub fn new(point: &Point, rig: &Rig, records: &[TrialRecord], seed: u64) -> Self {
        let s = batch::summary(rig, records, seed);
        let f = |v: &serde_json::Value| v.as_f64().unwrap_or(0.0);
        PointResult {
            index: point.index,
            value: point.value.clone(),
            policy: rig.cfg.policy.name.to_string(),
            trials: records.len(),
            returns: s["returns"].as_u64().unwrap_or(0) as usize,
            success_rate: f(&s["success_rate"]),
            ci95: [f(&s["ci95"][0]), f(&s["ci95"][1])],
            rate_hz: f(&s["perception"]["rate_hz"]),
            latency_mean_ms: f(&s["perception"]["latency_ms"]["mean"]),
            hits: s["hits"].as_u64().unwrap_or(0) as usize,
            hits_ci95: {
                let (lo, hi) = crate::stats::wilson95(s["hits"].as_u64().unwrap_or(0) as usize, records.len());
                [lo, hi]
            },
        }
    }
}

#[derive(Serialize, Deserialize)]
struct Manifest {
    spec: Spec,
    fingerprint: String,
}

#[derive(Serialize, Deserialize)]
struct StoredPoint {
    fingerprint: String,
    result: PointResult,
}

/// A sweep folder.
pub struct Store {
    pub dir: PathBuf,
    fingerprint: String,
}

impl Store {
    /// Opens (creating) `dir` for the sweep with this fingerprint and writes its manifest.
    pub fn create(dir: &Path, spec: &Spec, fingerprint: String) -> std::io::Result<Store> {
        std::fs::create_dir_all(dir.join("points"))?;
        let m = Manifest {
            spec: spec.clone(),
            fingerprint: fingerprint.clone(),
        };
        crate::output::write_atomic(
            &dir.join("sweep.json"),
            (serde_json::to_string_pretty(&m).expect("manifest") + "\n").as_bytes(),
        )?;
        Ok(Store {
            dir: dir.to_path_buf(),
            fingerprint,
        })
    }

    fn point_path(&self, index: usize) -> PathBuf {
        self.dir.join("points").join(format!("{index:04}.json"))
    }

    /// The journal of a point in progress.
    pub fn partial_path(&self, index: usize) -> PathBuf {
        self.dir.join("points").join(format!("{index:04}.partial"))
    }

    /// A finished point of this very sweep, if stored.
    pub fn finished(&self, index: usize) -> Option<PointResult> {
        let text = std::fs::read_to_string(self.point_path(index)).ok()?;
        let p: StoredPoint = serde_json::from_str(&text).ok()?;
        (p.fingerprint == self.fingerprint && p.result.index == index).then_some(p.result)
    }

    /// Stores a finished point (atomically) and drops its journal.
    pub fn finish(&self, r: &PointResult) -> std::io::Result<()> {
        let p = StoredPoint {
            fingerprint: self.fingerprint.clone(),
            result: r.clone(),
        };
        crate::output::write_atomic(
            &self.point_path(r.index),
            (serde_json::to_string(&p).expect("point") + "\n").as_bytes(),
        )?;
        let _ = std::fs::remove_file(self.partial_path(r.index));
        Ok(())
    }
}

/// Merges sweep folders (the shards of one sweep): the spec and every point, in order. The
/// error names the folder whose sweep differs, or the points no folder has.
pub fn merge(dirs: &[PathBuf]) -> Result<(Spec, Vec<PointResult>), SweepError> {
    let mut first: Option<Manifest> = None;
    let mut stores = Vec::new();
    for d in dirs {
        let path = d.join("sweep.json");
        let text = std::fs::read_to_string(&path).map_err(|e| SweepError::Read {
            path: path.clone(),
            error: e.to_string(),
        })?;
        let m: Manifest = serde_json::from_str(&text).map_err(|e| SweepError::NotAManifest {
            path: path.clone(),
            error: e.to_string(),
        })?;
        if let Some(f) = &first
            && f.fingerprint != m.fingerprint
        {
            return Err(SweepError::OtherSweep {
                path,
                first: dirs[0].join("sweep.json"),
            });
        }
        stores.push(Store {
            dir: d.clone(),
            fingerprint: m.fingerprint.clone(),
        });
        first.get_or_insert(m);
    }
    let m = first.ok_or(SweepError::NoFolder)?;
    let points = m.spec.points();
    let found: Vec<Option<PointResult>> = points
        .iter()
        .map(|p| stores.iter().find_map(|s| s.finished(p.index)))
        .collect();
    let missing: Vec<String> = points
        .iter()
        .zip(&found)
        .filter(|(_, r)| r.is_none())
        .map(|(p, _)| format!("{} ({}={})", p.index, m.spec.key, p.value))
        .collect();
    if !missing.is_empty() {
        return Err(SweepError::Missing {
            of: points.len(),
            points: missing,
        });
    }
    Ok((m.spec, found.into_iter().map(|r| r.expect("checked")).collect()))
}

pub fn csv(key: &str, rs: &[PointResult]) -> String {
    let mut s = format!(
        "{key},policy,trials,returns,success_rate,ci95_low,ci95_high,rate_hz,latency_mean_ms,hits,hits_ci95_low,hits_ci95_high\n"
    );
    for r in rs {
        s += &format!(
            "{},{},{},{},{:.6},{:.6},{:.6},{:.3},{:.3},{},{:.6},{:.6}\n",
            r.value,
            r.policy,
            r.trials,
            r.returns,
            r.success_rate,
            r.ci95[0],
            r.ci95[1],
            r.rate_hz,
            r.latency_mean_ms,
            r.hits,
            r.hits_ci95[0],
            r.hits_ci95[1]
        );
    }
    s
}

const COLOURS: [&str; 6] = ["#4a78c2", "#e07b24", "#3a9d5d", "#c23b4a", "#8e5bb5", "#777777"];

/// Success rate against the swept value, one line per policy, Wilson 95 % intervals as bars.
/// The x axis is numeric when every value is a number, else one slot per value.
pub fn svg(key: &str, rs: &[PointResult], success: Success) -> String {
    let (w, h, left, right, top, bottom) = (860.0, 440.0, 70.0, 180.0, 40.0, 60.0);
    let values: Vec<&String> = {
        let mut v: Vec<&String> = Vec::new();
        for r in rs {
            if !v.contains(&&r.value) {
                v.push(&r.value);
            }
        }
        v
    };
    let nums: Option<Vec<f64>> = values.iter().map(|v| v.parse::<f64>().ok()).collect();
    let slot = |value: &String| values.iter().position(|v| *v == value).expect("a value") as f64;
    let (lo, hi) = match &nums {
        Some(n) if n.len() > 1 => (
            n.iter().copied().fold(f64::INFINITY, f64::min),
            n.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ),
        _ => (-0.5, values.len() as f64 - 0.5),
    };
    let span = if hi > lo { hi - lo } else { 1.0 };
    let xpos = |value: &String| {
        let u = match &nums {
            Some(_) if values.len() > 1 => value.parse::<f64>().expect("numeric"),
            _ => slot(value),
        };
        left + 20.0 + (w - left - right - 40.0) * (u - lo) / span
    };
    let y = |rate: f64| top + (h - top - bottom) * (1.0 - rate);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    s += &format!(
        "<text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">{} vs {key}</text>\n",
        (w - right) / 2.0 + left / 2.0,
        success.title()
    );
    for k in 0..=5 {
        let r = k as f64 / 5.0;
        s += &format!(
            "<line x1=\"{left}\" x2=\"{}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"#ddd\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{:.0} %</text>\n",
            w - right,
            y(r),
            y(r),
            left - 6.0,
            y(r) + 4.0,
            100.0 * r
        );
    }
    for v in &values {
        s += &format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{v}</text>\n",
            xpos(v),
            h - bottom + 18.0
        );
    }
    s += &format!(
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" fill=\"#555\">{key}</text>\n",
        (w - right) / 2.0 + left / 2.0,
        h - 16.0
    );
    let mut policies: Vec<&String> = Vec::new();
    for r in rs {
        if !policies.contains(&&r.policy) {
            policies.push(&r.policy);
        }
    }
    for (k, p) in policies.iter().enumerate() {
        let c = COLOURS[k % COLOURS.len()];
        let pts: Vec<&PointResult> = rs.iter().filter(|r| &r.policy == *p).collect();
        // policies side by side at each value, so their intervals do not hide each other
        let dodge = 6.0 * (k as f64 - (policies.len() as f64 - 1.0) / 2.0);
        let line: Vec<String> = pts
            .iter()
            .map(|r| format!("{:.1},{:.1}", xpos(&r.value) + dodge, y(r.rate(success).0)))
            .collect();
        s += &format!(
            "<polyline points=\"{}\" fill=\"none\" stroke=\"{c}\" stroke-width=\"2\"/>\n",
            line.join(" ")
        );
        for r in pts {
            let x = xpos(&r.value) + dodge;
            let (rate, ci) = r.rate(success);
            s += &format!(
                "<line x1=\"{x:.1}\" x2=\"{x:.1}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"{c}\"/>\n",
                y(ci[0]),
                y(ci[1])
            );
            s += &format!("<circle cx=\"{x:.1}\" cy=\"{:.1}\" r=\"4\" fill=\"{c}\"/>\n", y(rate));
        }
        let ly = top + 20.0 * k as f64 + 10.0;
        s += &format!(
            "<rect x=\"{}\" y=\"{:.1}\" width=\"12\" height=\"12\" fill=\"{c}\"/><text x=\"{}\" y=\"{:.1}\">{p}</text>\n",
            w - right + 16.0,
            ly,
            w - right + 34.0,
            ly + 10.0
        );
    }
    let n = rs.first().map_or(0, |r| r.trials);
    s += &format!(
        "<text x=\"{}\" y=\"{:.1}\" fill=\"#555\">n = {n} a point,</text><text x=\"{}\" y=\"{:.1}\" fill=\"#555\">Wilson 95 %</text>\n",
        w - right + 16.0,
        top + 20.0 * policies.len() as f64 + 30.0,
        w - right + 16.0,
        top + 20.0 * policies.len() as f64 + 46.0
    );
    s += "</svg>\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_include_the_stop_and_print_like_their_input() {
        assert_eq!(
            parse_range("a.b=10:50:10").unwrap(),
            (
                "a.b".into(),
                vec!["10", "20", "30", "40", "50"]
                    .into_iter()
                    .map(String::from)
                    .collect()
            )
        );
        // 0.1 steps accumulate no binary noise in the printed values, and 0.7 is reached
        let (_, v) = parse_range("k=0.1:0.7:0.1").unwrap();
        assert_eq!(v, ["0.1", "0.2", "0.3", "0.4", "0.5", "0.6", "0.7"]);
        // STOP between two steps is not passed
        assert_eq!(parse_range("k=2:9:3").unwrap().1, ["2", "5", "8"]);
        for bad in ["k=1:2", "k=3:1:1", "k=1:2:0", "k", "k=a:2:1", "k=0:1e9:1"] {
            assert!(parse_range(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_range_of_more_values_than_a_usize_holds_is_refused() {
        // fuzz/regressions/inputs/range-count-overflow: the count saturated to usize::MAX and
        // the + 1 overflowed (wrapping to an empty sweep in a release build)
        let input = include_bytes!("../../fuzz/regressions/inputs/range-count-overflow");
        let arg = std::str::from_utf8(&input[1..]).unwrap();
        let e = parse_range(arg).unwrap_err().to_string();
        assert!(e.contains("values (at most 10000)"), "{e}");
        assert!(
            parse_range("k=0:1e300:1e-300")
                .unwrap_err()
                .to_string()
                .contains("(at most 10000)")
        );
    }

    #[test]
    fn shards_partition_the_points() {
        assert_eq!(parse_shard("2/8").unwrap(), (2, 8));
        for bad in ["8/8", "1", "a/2", "0/0"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
        let spec = Spec {
            key: "k".into(),
            values: vec!["1".into(), "2".into(), "3".into()],
            policies: vec!["planner".into(), "planner-kf".into()],
            trials: 4,
            seed: 1,
        };
        let pts = spec.points();
        assert_eq!(pts.len(), 6);
        assert_eq!(
            (pts[3].value.as_str(), pts[3].policy.as_deref()),
            ("2", Some("planner-kf"))
        );
        assert_eq!(pts[3].sets("k"), ["k=2", "policy.name=\"planner-kf\""]);
        let mut seen: Vec<usize> = (0..3)
            .flat_map(|i| pts.iter().filter(move |p| p.index % 3 == i).map(|p| p.index))
            .collect();
        seen.sort();
        assert_eq!(seen, (0..6).collect::<Vec<_>>());
    }

    #[test]
    fn the_plot_rasterises() {
        let r = |value: &str, policy: &str, rate: f64| PointResult {
            index: 0,
            value: value.into(),
            policy: policy.into(),
            trials: 20,
            returns: (20.0 * rate) as usize,
            success_rate: rate,
            ci95: [rate * 0.8, (rate * 1.2).min(1.0)],
            rate_hz: 50.0,
            latency_mean_ms: 20.0,
            hits: 0,
            hits_ci95: [0.0, 0.2],
        };
        let rs = [
            r("10", "planner", 0.9),
            r("10", "planner-kf", 0.95),
            r("40", "planner", 0.3),
            r("40", "planner-kf", 0.8),
        ];
        let svg = svg("perception.latency.mean_ms", &rs, Success::Returns);
        assert!(svg.contains("Legal returns vs perception.latency.mean_ms"));
        assert!(super::svg("k", &rs, Success::Hits).contains("Hits vs k"));
        assert_eq!(svg.matches("<polyline").count(), 2);
        let png = crate::output::png_from_svg(&svg).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    }
}
