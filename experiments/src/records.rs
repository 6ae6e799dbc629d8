//! Per-trial records on disk, so an interrupted batch can resume: `DIR/trials.partial` holds a
//! header line (the batch's fingerprint: configuration, seed, trial count) and one line per
//! finished trial, each number stored exactly (f64 as its bit pattern). A line cut by a kill
//! is simply not there on resume.

use crate::trial::TrialRecord;
use nalgebra::Vector3;
use sim::ball::BallState;
use sim::launcher::Launch;
use sim::outcome::{Contact, ContactKind, Outcome};
use std::io::Write;
use std::path::{Path, PathBuf};

pub fn partial_path(dir: &Path) -> PathBuf {
    dir.join("trials.partial")
}

const OUTCOMES: [Outcome; 5] = [
    Outcome::LegalReturn,
    Outcome::Out,
    Outcome::Net,
    Outcome::DoubleBounce,
    Outcome::Miss,
];
const KINDS: [ContactKind; 7] = [
    ContactKind::Table,
    ContactKind::TableSide,
    ContactKind::Bat,
    ContactKind::Net,
    ContactKind::Floor,
    ContactKind::NetCord,
    ContactKind::NetPost,
];

struct Enc(Vec<u64>);

impl Enc {
    fn f(&mut self, x: f64) {
        self.0.push(x.to_bits());
    }
    fn v(&mut self, v: &Vector3<f64>) {
        v.iter().for_each(|x| self.f(*x));
    }
    fn contact(&mut self, c: Option<&Contact>) {
        match c {
            None => self.0.push(0),
            Some(c) => {
                self.0
                    .push(1 + KINDS.iter().position(|k| *k == c.kind).expect("kind") as u64);
                self.0.push(c.t_us as u64);
                self.v(&c.p);
                self.v(&c.v_in);
                self.v(&c.v_out);
            }
        }
    }
}

struct Dec<'a>(std::slice::Iter<'a, u64>);

impl Dec<'_> {
    fn u(&mut self) -> Option<u64> {
        self.0.next().copied()
    }
    fn f(&mut self) -> Option<f64> {
        self.u().map(f64::from_bits)
    }
    fn v(&mut self) -> Option<Vector3<f64>> {
        Some(Vector3::new(self.f()?, self.f()?, self.f()?))
    }
    fn contact(&mut self) -> Option<Option<Contact>> {
        let tag = self.u()?;
        if tag == 0 {
            return Some(None);
        }
        let kind = *KINDS.get(tag as usize - 1)?;
        Some(Some(Contact {
            kind,
            t_us: self.u()? as i64,
            p: self.v()?,
            v_in: self.v()?,
            v_out: self.v()?,
        }))
    }
}

/// One record as a line of space-separated integers.
pub fn encode(r: &TrialRecord) -> String {
    let mut e = Enc(Vec::new());
    e.0.push(r.trial as u64);
    e.0.push(r.seed);
    e.v(&r.launch.state.p);
    e.v(&r.launch.state.v);
    e.v(&r.launch.state.w);
    e.v(&r.launch.bounce);
    e.f(r.launch.flight_time_s);
    e.0.push(OUTCOMES.iter().position(|o| *o == r.outcome).expect("outcome") as u64);
    e.f(r.duration_s);
    e.contact(r.bounce.as_ref());
    e.contact(r.contact.as_ref());
    e.contact(r.hit.as_ref());
    e.contact(r.landing.as_ref());
    match r.est_error_at_contact_m {
        None => e.0.push(0),
        Some(x) => {
            e.0.push(1);
            e.f(x);
        }
    }
    e.0.push(r.cycles as u64);
    e.0.push(r.estimates as u64);
    e.0.push(r.events);
    e.0.push(r.unreachable_plans as u64);
    e.0.push(r.latencies_ms.len() as u64);
    r.latencies_ms.iter().for_each(|x| e.f(*x));
    e.0.push(r.arm_table_steps as u64);
    match r.arm_table_first_us {
        None => e.0.push(0),
        Some(t) => {
            e.0.push(1);
            e.0.push(t as u64);
        }
    }
    e.0.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(" ")
}

/// Parses a line written by [`encode`]; None for a cut or foreign line.
pub fn decode(line: &str) -> Option<TrialRecord> {
    let nums: Vec<u64> = line.split(' ').map(|x| x.parse().ok()).collect::<Option<_>>()?;
    let mut d = Dec(nums.iter());
    let trial = d.u()? as usize;
    let seed = d.u()?;
    let state = BallState {
        p: d.v()?,
        v: d.v()?,
        w: d.v()?,
    };
    let launch = Launch {
        state,
        bounce: d.v()?,
        flight_time_s: d.f()?,
    };
    let outcome = *OUTCOMES.get(d.u()? as usize)?;
    let duration_s = d.f()?;
    let (bounce, contact, hit, landing) = (d.contact()?, d.contact()?, d.contact()?, d.contact()?);
    let est_error_at_contact_m = if d.u()? == 1 { Some(d.f()?) } else { None };
    let (cycles, estimates, events, unreachable_plans) = (d.u()? as u32, d.u()? as u32, d.u()?, d.u()? as u32);
    let n = d.u()? as usize;
    let latencies_ms = (0..n).map(|_| d.f()).collect::<Option<Vec<f64>>>()?;
    let arm_table_steps = d.u()? as u32;
    let arm_table_first_us = if d.u()? == 1 { Some(d.u()? as i64) } else { None };
    d.u().is_none().then_some(TrialRecord {
        trial,
        seed,
        launch,
        outcome,
        duration_s,
        bounce,
        contact,
        hit,
        landing,
        est_error_at_contact_m,
        cycles,
        estimates,
        events,
        latencies_ms,
        unreachable_plans,
        arm_table_steps,
        arm_table_first_us,
    })
}

/// The append-only record file of a running batch.
pub struct Journal {
    file: std::fs::File,
}

impl Journal {
    /// Starts a fresh journal with `fingerprint` as its header.
    pub fn create(path: &Path, fingerprint: &str) -> std::io::Result<Self> {
        let mut file = std::fs::File::create(path)?;
        writeln!(file, "{fingerprint}")?;
        file.sync_data()?;
        Ok(Self { file })
    }

    /// Reopens a journal to append after [`read`] validated it, first cutting off a last line
    /// that a kill left unfinished (`valid_len` bytes are kept).
    pub fn append(path: &Path, valid_len: u64) -> std::io::Result<Self> {
        let file = std::fs::OpenOptions::new().append(true).open(path)?;
        file.set_len(valid_len)?;
        Ok(Self { file })
    }

    /// Appends one record as a single write (a kill leaves at most a cut last line).
    pub fn push(&mut self, r: &TrialRecord) -> std::io::Result<()> {
        self.file.write_all(format!("{}\n", encode(r)).as_bytes())
    }
}

/// A journal that cannot be resumed from.
#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    #[error("{}: {error}", path.display())]
    Read {
        path: std::path::PathBuf,
        error: std::io::Error,
    },
    #[error("{}: written by a different batch (configuration, seed or trial count differ); remove it or drop --resume", path.display())]
    OtherBatch { path: std::path::PathBuf },
}

/// Reads a journal: the records of its complete lines and the byte length they span, if its
/// header is `fingerprint`; Err names the mismatch.
pub fn read(path: &Path, fingerprint: &str) -> Result<(Vec<TrialRecord>, u64), JournalError> {
    let bytes = std::fs::read(path).map_err(|error| JournalError::Read {
        path: path.to_path_buf(),
        error,
    })?;
    let text = String::from_utf8_lossy(&bytes);
    let mut lines = text.split_inclusive('\n');
    let header = lines.next().unwrap_or("");
    if header.trim_end() != fingerprint || !header.ends_with('\n') {
        return Err(JournalError::OtherBatch {
            path: path.to_path_buf(),
        });
    }
    let mut len = header.len() as u64;
    let mut records = Vec::new();
    // Only newline-terminated lines that decode are complete; a kill cuts only the last one.
    for l in lines {
        match (l.ends_with('\n'), decode(l.trim_end())) {
            (true, Some(r)) => {
                len += l.len() as u64;
                records.push(r);
            }
            _ => break,
        }
    }
    Ok((records, len))
}

/// The fingerprint of a batch: everything its records depend on.
pub fn fingerprint(cfg_json: &str, seed: u64, trials: usize) -> String {
    // v2: records carry the arm's table contacts
    format!("pingpong-batch v2 seed={seed} trials={trials} config={cfg_json}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{self, Sources};
    use crate::trial::Rig;

    #[test]
    fn records_round_trip_exactly() {
        let rig = Rig::new(config::load(&Sources::default()).unwrap()).unwrap();
        for r in crate::batch::run(&rig, 3, 5, 1, false) {
            let back = decode(&encode(&r)).unwrap();
            assert_eq!(
                crate::batch::csv(std::slice::from_ref(&r)),
                crate::batch::csv(std::slice::from_ref(&back))
            );
            assert_eq!(back.latencies_ms, r.latencies_ms);
            assert_eq!(encode(&back), encode(&r));
        }
        assert!(decode("1 2 3").is_none());
    }
}
