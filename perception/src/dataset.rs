//! ESOT500-layout datasets: `aedat4/<seq>.aedat4` (events), `anno_t/<seq>.txt` (500 Hz boxes,
//! rows `t x y w h`, t in seconds after the first event), a split list (`test.txt`, one name a
//! line), and official-layout prediction files (one tab-separated integer row `x y w h` per
//! GT row). Errors name the file (and line) and nothing is half-read.

use crate::formats::aedat4::read_aedat4;
use crate::{BBox, Event, EventStream};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("{path}: {msg}")]
    File { path: String, msg: String },
    #[error("{path}:{line}: {msg}")]
    Line { path: String, line: usize, msg: String },
}

fn file_err(path: &Path, msg: impl std::fmt::Display) -> DatasetError {
    DatasetError::File {
        path: path.display().to_string(),
        msg: msg.to_string(),
    }
}

/// One sequence: events re-based to the first event (t = 0) and its ground truth.
pub struct Sequence {
    pub name: String,
    pub width: u16,
    pub height: u16,
    pub events: EventStream,
    pub gt_times_s: Vec<f64>,
    pub gt: Vec<[i64; 4]>,
}

/// The sequence names of a split file (blank lines and `#` comments skipped).
pub fn read_split(path: &Path) -> Result<Vec<String>, DatasetError> {
    let text = std::fs::read_to_string(path).map_err(|e| file_err(path, e))?;
    let names: Vec<String> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(String::from)
        .collect();
    if names.is_empty() {
        return Err(file_err(path, "the split lists no sequence"));
    }
    Ok(names)
}

/// Parses an `anno_t` file: rows `t x y w h` (space or tab separated), t increasing.
pub fn parse_annotations(path: &Path, text: &str) -> Result<(Vec<f64>, Vec<[i64; 4]>), DatasetError> {
    let (mut times, mut boxes) = (Vec::new(), Vec::new());
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let bad = |msg: String| DatasetError::Line {
            path: path.display().to_string(),
            line: line_no,
            msg,
        };
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .collect();
        if f.len() != 5 {
            return Err(bad(format!("expected 5 fields `t x y w h`, found {}", f.len())));
        }
        let t: f64 = f[0]
            .parse()
            .map_err(|_| bad(format!("time {:?} is not a number", f[0])))?;
        if !t.is_finite() || times.last().is_some_and(|&p| t < p) {
            return Err(bad(format!("time {t} is not finite and non-decreasing")));
        }
        let mut b = [0i64; 4];
        for k in 0..4 {
            let v: f64 = f[k + 1]
                .parse()
                .map_err(|_| bad(format!("field {} ({:?}) is not a number", k + 2, f[k + 1])))?;
            if !v.is_finite() {
                return Err(bad(format!("field {} is not finite", k + 2)));
            }
            b[k] = v as i64; // truncated toward zero, as the official preprocessing writes groundtruth.txt (%d)
        }
        times.push(t);
        boxes.push(b);
    }
    if times.is_empty() {
        return Err(file_err(path, "no annotation rows"));
    }
    Ok((times, boxes))
}

/// Loads `<dir>/aedat4/<name>.aedat4` and `<dir>/anno_t/<name>.txt`.
pub fn load_sequence(dir: &Path, name: &str) -> Result<Sequence, DatasetError> {
    let ev_path: PathBuf = dir.join("aedat4").join(format!("{name}.aedat4"));
    let bytes = std::fs::read(&ev_path).map_err(|e| file_err(&ev_path, e))?;
    let a = read_aedat4(&bytes).map_err(|e| file_err(&ev_path, e))?;
    let t0 = a.events.first().map_or(0, |e| e.t_us);
    let events: Vec<Event> = a
        .events
        .iter()
        .map(|e| Event {
            t_us: e.t_us - t0,
            ..*e
        })
        .collect();
    let events = EventStream::from_sorted(events).map_err(|e| file_err(&ev_path, e))?;
    let gt_path = dir.join("anno_t").join(format!("{name}.txt"));
    let text = std::fs::read_to_string(&gt_path).map_err(|e| file_err(&gt_path, e))?;
    let (gt_times_s, gt) = parse_annotations(&gt_path, &text)?;
    Ok(Sequence {
        name: name.to_string(),
        width: a.width,
        height: a.height,
        events,
        gt_times_s,
        gt,
    })
}

/// An official prediction file: one tab-separated integer row `x y w h` per box (truncated
/// toward zero, as the toolkit reads them).
pub fn format_predictions(boxes: &[BBox]) -> String {
    let mut s = String::with_capacity(boxes.len() * 16);
    for b in boxes {
        s += &format!("{}\t{}\t{}\t{}\n", b.x as i64, b.y as i64, b.w as i64, b.h as i64);
    }
    s
}

/// Reads a prediction file (tab or comma separated floats, 4 per row).
pub fn parse_predictions(path: &Path, text: &str) -> Result<Vec<[f64; 4]>, DatasetError> {
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let bad = |msg: String| DatasetError::Line {
            path: path.display().to_string(),
            line: i + 1,
            msg,
        };
        let f: Vec<&str> = line.split(['\t', ',', ' ']).filter(|s| !s.is_empty()).collect();
        if f.len() != 4 {
            return Err(bad(format!("expected 4 fields `x y w h`, found {}", f.len())));
        }
        let mut r = [0.0; 4];
        for k in 0..4 {
            r[k] = f[k]
                .parse()
                .map_err(|_| bad(format!("field {} ({:?}) is not a number", k + 1, f[k])))?;
        }
        rows.push(r);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn annotation_errors_name_file_and_line() {
        let p = Path::new("anno_t/seq.txt");
        let (t, b) = parse_annotations(p, "0.000 10 20 5 6\n0.002 11 20 5 6\n").unwrap();
        assert_eq!(t, vec![0.0, 0.002]);
        assert_eq!(b[1], [11, 20, 5, 6]);
        let e = parse_annotations(p, "0.000 10 20 5 6\n0.002 11 x 5 6\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("anno_t/seq.txt:2:") && e.contains("\"x\""), "{e}");
        let e = parse_annotations(p, "0.004 10 20 5 6\n0.002 11 20 5 6\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains(":2:") && e.contains("non-decreasing"), "{e}");
        let e = parse_annotations(p, "0.0 1 2 3\n").unwrap_err().to_string();
        assert!(e.contains(":1:") && e.contains("5 fields"), "{e}");
    }

    #[test]
    fn predictions_round_trip_as_truncated_integers() {
        let boxes = [BBox {
            x: 10.9,
            y: -0.5,
            w: 4.2,
            h: 7.999,
        }];
        let text = format_predictions(&boxes);
        assert_eq!(text, "10\t0\t4\t7\n");
        assert_eq!(
            parse_predictions(Path::new("p.txt"), &text).unwrap(),
            vec![[10.0, 0.0, 4.0, 7.0]]
        );
        assert!(
            parse_predictions(Path::new("p.txt"), "1\t2\t3\n")
                .unwrap_err()
                .to_string()
                .contains("p.txt:1")
        );
    }
}
