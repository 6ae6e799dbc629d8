//! External trackers through the real binary: `pingpong tracker-server` (the protocol's Rust
//! reference) must reproduce the in-process tracker byte for byte in `batch` and `stare`, and
//! a tracker that crashes, hangs or breaks the protocol must end the run with a clear error,
//! the finished trials or sequences kept and marked. Faults come from a stdlib-only Python
//! proxy (tests/fixtures/faulty_tracker.py) in front of the tracker server.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_pingpong");

fn pingpong(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("pingpong runs")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pingpong-external-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&read(p)).expect("json")
}

/// `--set perception.tracker.command=[...]` for a command line.
fn command_set(words: &[&str]) -> String {
    let quoted: Vec<String> = words.iter().map(|w| format!("{w:?}")).collect();
    format!("perception.tracker.command=[{}]", quoted.join(","))
}

/// The fault proxy in front of the tracker server, counting calls in a state file.
fn faulty(dir: &Path, mode: &str, after: u64) -> (PathBuf, Vec<String>) {
    std::fs::create_dir_all(dir).unwrap();
    let state = dir.join("faults.json");
    std::fs::write(&state, format!(r#"{{"mode": "{mode}", "after": {after}, "calls": 0}}"#)).unwrap();
    let proxy = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/faulty_tracker.py");
    let cmd = vec![
        "python3".into(),
        proxy.display().to_string(),
        state.display().to_string(),
        BIN.into(),
        "tracker-server".into(),
    ];
    (state, cmd)
}

fn batch(out: &Path, trials: &str, extra: &[String]) -> Output {
    let mut args: Vec<String> = ["batch", "--trials", trials, "--seed", "3", "--threads", "1", "--out"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    args.push(out.display().to_string());
    for e in extra {
        args.push("--set".into());
        args.push(e.clone());
    }
    Command::new(BIN).args(&args).output().expect("pingpong runs")
}

fn external(command: &[String]) -> Vec<String> {
    let words: Vec<&str> = command.iter().map(String::as_str).collect();
    vec![
        "perception.tracker.kind=\"external\"".into(),
        command_set(&words),
        "perception.tracker.timeout_ms=500".into(),
    ]
}

#[test]
fn batch_through_the_protocol_matches_the_in_process_tracker() {
    let (a, b) = (tmp("batch-direct"), tmp("batch-server"));
    assert!(batch(&a, "4", &[]).status.success());
    let o = batch(&b, "4", &external(&[BIN.into(), "tracker-server".into()]));
    assert!(o.status.success(), "{}", stderr(&o));
    // same boxes, same estimates, same swings: the protocol is transparent
    assert_eq!(read(&a.join("trials.csv")), read(&b.join("trials.csv")));
    let s = json(&b.join("summary.json"));
    assert_eq!(s["complete"], true);
    assert_eq!(s["config"]["perception"]["tracker"]["kind"], "external");
}

#[test]
fn a_crash_mid_batch_keeps_the_finished_trials_and_resume_completes_them() {
    let (direct, out) = (tmp("crash-direct"), tmp("crash"));
    assert!(batch(&direct, "3", &[]).status.success());
    let rows: Vec<String> = read(&direct.join("trials.csv")).lines().map(String::from).collect();
    // one process per trial; calls are counted across them: crash in the last trial
    let calls_per_trial = 150; // ~1.3 s at ~55 Hz, two cameras: about 140 INIT/TRACK calls
    let (state, cmd) = faulty(&out, "crash", 2 * calls_per_trial);
    let o = batch(&out, "3", &external(&cmd));
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("exited (exit status: 5) before answering"), "{err}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["complete"], false);
    let kept = s["trials"].as_u64().unwrap() as usize;
    assert_eq!(s["trials_requested"], 3);
    assert_eq!(s["failed_trial"].as_u64().unwrap() as usize, kept);
    assert!((1..3).contains(&kept), "kept {kept}");
    // the kept trials are exactly the in-process ones
    let partial: Vec<String> = read(&out.join("trials.csv")).lines().map(String::from).collect();
    assert_eq!(partial, rows[..=kept]);
    assert!(out.join("trials.partial").exists());
    // "fix" the tracker (same command), resume: the batch completes as if never interrupted
    std::fs::write(&state, r#"{"mode": "ok", "after": 0, "calls": 0}"#).unwrap();
    let o = Command::new(BIN)
        .args([
            "batch",
            "--trials",
            "3",
            "--seed",
            "3",
            "--threads",
            "1",
            "--resume",
            "--out",
        ])
        .arg(&out)
        .args(external(&cmd).iter().flat_map(|e| ["--set".to_string(), e.clone()]))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read(&out.join("trials.csv")), read(&direct.join("trials.csv")));
    assert_eq!(json(&out.join("summary.json"))["complete"], true);
}

#[test]
fn a_tracker_that_cannot_start_or_speaks_another_version_is_bad_input() {
    let out = tmp("nostart");
    let o = batch(&out, "2", &external(&["/nonexistent/tracker".into()]));
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("perception.tracker.command: cannot start the external tracker `/nonexistent/tracker`"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists(), "nothing is written for bad input");
    let (_, cmd) = faulty(&tmp("version"), "version", 0);
    let o = batch(&out, "2", &external(&cmd));
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("speaks protocol version 2; this pingpong speaks version 1"),
        "{}",
        stderr(&o)
    );
    let o = batch(&out, "2", &["perception.tracker.kind=\"external\"".into()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("needs perception.tracker.command"),
        "{}",
        stderr(&o)
    );
}

/// A two-sequence dataset exported by the product itself.
fn dataset(name: &str) -> PathBuf {
    let d = tmp(name);
    let o = pingpong(&[
        "export",
        "--out",
        d.to_str().unwrap(),
        "--sequences",
        "2",
        "--duration",
        "0.4",
        "--seed",
        "5",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    d
}

fn stare(data: &Path, out: &Path, tracker: &[&str]) -> Output {
    let mut args = vec![
        "stare",
        "--dataset",
        data.to_str().unwrap(),
        "--latency",
        "fixed:4",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(tracker);
    pingpong(&args)
}

#[test]
fn stare_through_the_protocol_matches_the_in_process_tracker() {
    let data = dataset("stare-data");
    let (a, b) = (tmp("stare-direct"), tmp("stare-server"));
    assert!(stare(&data, &a, &[]).status.success());
    let cmd = format!("{BIN} tracker-server");
    let o = stare(&data, &b, &["--tracker", "external", "--tracker-command", &cmd]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["pingpong_0000.txt", "pingpong_0001.txt", "metrics.csv"] {
        assert_eq!(read(&a.join(f)), read(&b.join(f)), "{f}");
    }
    assert_eq!(json(&b.join("status.json"))["complete"], true);
}

#[test]
fn hung_chatty_failing_and_nan_trackers_end_stare_with_the_reason() {
    let data = dataset("fault-data");
    // the INIT, then a cycle each 4 ms from GT row 0 (where the template ends) to the last GT
    // row: fault a few calls into the second sequence
    let calls = |name: &str| {
        let anno = read(&data.join("anno_t").join(format!("{name}.txt")));
        let t_us = |line: &str| (line.split(' ').next().unwrap().parse::<f64>().unwrap() * 1e6).round() as u64;
        let (first, last) = (t_us(anno.lines().next().unwrap()), t_us(anno.lines().last().unwrap()));
        1 + (last - first) / 4_000 + 1
    };
    let first = calls("pingpong_0000");
    assert!(
        calls("pingpong_0001") > 10,
        "the second sequence is long enough to fail in"
    );
    // a tracker that never starts is bad input: exit 2, nothing written
    let out = tmp("fault-nostart");
    let o = stare(
        &data,
        &out,
        &[
            "--tracker",
            "external",
            "--tracker-command",
            "/nonexistent/tracker --flag",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--tracker-command: cannot start the external tracker `/nonexistent/tracker --flag`"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    for (mode, says) in [
        ("hang", "within 500 ms (perception.tracker.timeout_ms): hung, killed"),
        ("garbage", "a tracker must print to stderr, never stdout"),
        ("error", "reported an error at TRACK (call"),
        ("nan", "is not finite with w, h > 0"),
    ] {
        let out = tmp(&format!("fault-{mode}"));
        let (_, cmd) = faulty(&out, mode, first + 5);
        let line = cmd.iter().map(|w| format!("'{w}'")).collect::<Vec<_>>().join(" ");
        let o = stare(
            &data,
            &out,
            &[
                "--tracker",
                "external",
                "--tracker-command",
                &line,
                "--tracker-timeout-ms",
                "500",
            ],
        );
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(3), "{mode}: {err}");
        assert!(err.contains(says), "{mode}: {err}");
        assert!(err.contains("sequence pingpong_0001"), "{mode}: {err}");
        let status = json(&out.join("status.json"));
        assert_eq!(status["complete"], false, "{mode}");
        assert_eq!(status["failed_sequence"], "pingpong_0001");
        assert_eq!(status["sequences"], serde_json::json!(["pingpong_0000"]));
        assert!(out.join("pingpong_0000.txt").exists() && !out.join("pingpong_0001.txt").exists());
        if mode == "error" {
            assert!(
                err.contains("CUDA out of memory"),
                "the tracker's own message is passed on: {err}"
            );
        }
    }
}

#[test]
fn stare_refuses_inconsistent_tracker_flags() {
    let data = tmp("flags"); // never read: the flags are checked first
    for (args, says) in [
        (
            vec!["--tracker", "external"],
            "--tracker external needs --tracker-command",
        ),
        (
            vec!["--tracker-command", "python3 t.py"],
            "--tracker-command needs --tracker external",
        ),
        (
            vec!["--tracker", "external", "--tracker-command", "python3 'unbalanced"],
            "unbalanced quotes",
        ),
        (
            vec![
                "--tracker",
                "external",
                "--tracker-command",
                "x",
                "--tracker-timeout-ms",
                "0",
            ],
            "--tracker-timeout-ms 0: allowed",
        ),
    ] {
        let o = stare(&data, &tmp("flags-out"), &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
    }
}
