//! Latency traces: per-cycle latencies measured once (a GPU tracker, a loaded machine) and
//! replayed deterministically in any number of runs.
//!
//! The file is text: one latency in microseconds per line, or `t_us,latency_us` rows (the
//! cycle's sampling time in its run, then its latency; the time is kept for reading, the
//! replay takes rows in file order). Blank lines and `#` comments are skipped, and a header
//! row naming the columns (`latency_us` or `t_us,latency_us`) is allowed as the first row.

use std::path::{Path, PathBuf};
use std::sync::Arc;

/// How a trace is replayed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TraceOrder {
    /// Cycle k of a run takes row k (wrapping at the end): the run replays the measured
    /// sequence, bursts of slow cycles included.
    Sequence,
    /// Each cycle draws a row uniformly with the run's latency stream: the measured
    /// distribution, its order shuffled per trial.
    Draw,
}

impl TraceOrder {
    pub const ALL: [Self; 2] = [Self::Sequence, Self::Draw];

    pub fn name(self) -> &'static str {
        match self {
            Self::Sequence => "sequence",
            Self::Draw => "draw",
        }
    }
}

/// A parsed trace: at least one latency, every one >= 1 us.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(from = "TraceRepr", into = "TraceRepr")]
pub struct LatencyTrace {
    latencies_us: Arc<[i64]>,
    order: TraceOrder,
}

#[derive(Clone, serde::Serialize, serde::Deserialize)]
struct TraceRepr {
    latencies_us: Vec<i64>,
    order: TraceOrder,
}

impl From<TraceRepr> for LatencyTrace {
    fn from(r: TraceRepr) -> Self {
        Self {
            latencies_us: r.latencies_us.into(),
            order: r.order,
        }
    }
}

impl From<LatencyTrace> for TraceRepr {
    fn from(t: LatencyTrace) -> Self {
        Self {
            latencies_us: t.latencies_us.to_vec(),
            order: t.order,
        }
    }
}

/// Why a trace cannot be used: the file, and the line (1-based) with what is wrong there.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    #[error("latency trace {}: cannot read: {source}", path.display())]
    Read { path: PathBuf, source: std::io::Error },
    #[error("latency trace {}, line {line}: {what}", path.display())]
    Line { path: PathBuf, line: usize, what: String },
    #[error("latency trace {}: no latencies (a row per cycle: LATENCY_US or T_US,LATENCY_US)", path.display())]
    Empty { path: PathBuf },
}

impl LatencyTrace {
    /// A trace from latencies already in memory (each >= 1 us, at least one).
    pub fn new(latencies_us: Vec<i64>, order: TraceOrder) -> Option<Self> {
        (!latencies_us.is_empty() && latencies_us.iter().all(|&l| l >= 1)).then(|| Self {
            latencies_us: latencies_us.into(),
            order,
        })
    }

    /// Reads and checks a trace file.
    pub fn read(path: &Path, order: TraceOrder) -> Result<Self, TraceError> {
        let text = std::fs::read_to_string(path).map_err(|source| TraceError::Read {
            path: path.to_owned(),
            source,
        })?;
        Self::parse_file(path, &text, order)
    }

    /// Checks the text of the trace file `path` (named in errors).
    pub fn parse_file(path: &Path, text: &str, order: TraceOrder) -> Result<Self, TraceError> {
        Self::parse(text, order).map_err(|e| match e {
            ParseError::Line(line, what) => TraceError::Line {
                path: path.to_owned(),
                line,
                what,
            },
            ParseError::Empty => TraceError::Empty { path: path.to_owned() },
        })
    }

    fn parse(text: &str, order: TraceOrder) -> Result<Self, ParseError> {
        let mut out = Vec::new();
        let mut columns = None;
        let mut first = true;
        for (i, raw) in text.lines().enumerate() {
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let header = matches!(fields.as_slice(), ["latency_us"] | ["t_us", "latency_us"]);
            if std::mem::take(&mut first) && header {
                columns = Some(fields.len());
                continue;
            }
            let bad = |what: String| ParseError::Line(i + 1, what);
            if !matches!(fields.len(), 1 | 2) {
                return Err(bad(format!(
                    "expected LATENCY_US or T_US,LATENCY_US, got {} fields",
                    fields.len()
                )));
            }
            match columns {
                Some(c) if c != fields.len() => {
                    return Err(bad(format!(
                        "{} columns where the rows before have {c}: one format per file",
                        fields.len()
                    )));
                }
                _ => columns = Some(fields.len()),
            }
            let number = |s: &str, name: &str| -> Result<f64, ParseError> {
                match s.parse::<f64>() {
                    Ok(x) if x.is_finite() => Ok(x),
                    _ => Err(bad(format!("{name} {s:?} is not a finite number"))),
                }
            };
            if let [t, _] = fields.as_slice() {
                let t = number(t, "t_us")?;
                if t < 0.0 {
                    return Err(bad(format!("t_us {t} is negative")));
                }
            }
            let lat = number(fields[fields.len() - 1], "latency_us")?;
            let us = lat.round();
            if !(1.0..=1e12).contains(&us) {
                return Err(bad(format!("latency_us {lat} is outside 1 ..= 1e12 (microseconds)")));
            }
            out.push(us as i64);
        }
        Self::new(out, order).ok_or(ParseError::Empty)
    }

    pub fn latencies_us(&self) -> &[i64] {
        &self.latencies_us
    }

    pub fn order(&self) -> TraceOrder {
        self.order
    }

    pub fn mean_us(&self) -> f64 {
        self.latencies_us.iter().map(|&l| l as f64).sum::<f64>() / self.latencies_us.len() as f64
    }
}

enum ParseError {
    Line(usize, String),
    Empty,
}

/// A trace file's text: runs of per-cycle latencies (us), one per line, each run under a
/// comment naming it, after a first comment saying where they were measured; readable by
/// [`LatencyTrace::read`], which replays the runs' cycles in file order.
pub fn format_trace<'a>(origin: &str, runs: impl IntoIterator<Item = (String, &'a [i64])>) -> String {
    let mut s = format!("# latency trace (us per cycle): {origin}\n");
    for (name, cycles) in runs {
        s += &format!("# {name}\n");
        for l in cycles {
            s += &format!("{l}\n");
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Vec<i64>, String> {
        LatencyTrace::parse(text, TraceOrder::Sequence)
            .map(|t| t.latencies_us().to_vec())
            .map_err(|e| match e {
                ParseError::Line(l, w) => format!("{l}: {w}"),
                ParseError::Empty => "empty".into(),
            })
    }

    #[test]
    fn both_formats_comments_and_headers_parse() {
        assert_eq!(
            parse("18000\n  20500 \n\n# slow one\n94000\n"),
            Ok(vec![18_000, 20_500, 94_000])
        );
        assert_eq!(
            parse("# from stare\nt_us,latency_us\n0,18000\n18000,21000.4\n"),
            Ok(vec![18_000, 21_000])
        );
        assert_eq!(parse("latency_us\n5\n"), Ok(vec![5]));
        let runs: [(String, &[i64]); 2] = [("run 0".into(), &[17_000, 25_000]), ("run 1".into(), &[9])];
        let text = format_trace("a test", runs);
        assert_eq!(
            parse(&text),
            Ok(vec![17_000, 25_000, 9]),
            "what format_trace writes reads back"
        );
    }

    #[test]
    fn bad_rows_name_their_line() {
        for (text, line, what) in [
            ("", "empty", ""),
            ("# only a comment\n\n", "empty", ""),
            ("18000\n-5\n", "2", "outside"),
            ("18000\nfast\n", "2", "not a finite number"),
            ("18000\nNaN\n", "2", "not a finite number"),
            ("18000\ninf\n", "2", "not a finite number"),
            ("0,18000\n18000\n", "2", "one format per file"),
            ("1,2,3\n", "1", "3 fields"),
            ("-1,18000\n", "1", "t_us -1 is negative"),
            ("0.3\n", "1", "outside"),
            ("latency_us\nlatency_us\n", "2", "not a finite number"),
        ] {
            let e = parse(text).unwrap_err();
            assert!(e.starts_with(line) && e.contains(what), "{text:?}: {e}");
        }
    }

    #[test]
    fn the_file_error_names_the_path_and_line() {
        let dir = std::env::temp_dir().join(format!("pingpong-trace-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("bad.csv");
        std::fs::write(&p, "10000\n\n1e400\n").unwrap();
        let e = LatencyTrace::read(&p, TraceOrder::Draw).unwrap_err().to_string();
        assert!(e.contains("bad.csv, line 3: latency_us \"1e400\""), "{e}");
        let e = LatencyTrace::read(&dir.join("absent.csv"), TraceOrder::Draw)
            .unwrap_err()
            .to_string();
        assert!(e.contains("absent.csv: cannot read"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
