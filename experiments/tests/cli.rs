//! The `pingpong` binary as a user runs it: outputs, determinism, bad input.

use std::path::PathBuf;
use std::process::Command;

fn pingpong() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pingpong"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pingpong-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn batch_twice_gives_identical_files() {
    let (a, b) = (tmp("a"), tmp("b"));
    for d in [&a, &b] {
        let out = pingpong()
            .args(["batch", "--trials", "6", "--seed", "1", "--out"])
            .arg(d)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let table = String::from_utf8_lossy(&out.stdout);
        assert!(table.contains("legal returns"), "{table}");
    }
    for f in ["summary.json", "trials.csv"] {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        assert_eq!(x, y, "{f} differs");
    }
    let csv = std::fs::read_to_string(a.join("trials.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert!(header.contains(&"duration_s") && header.contains(&"outcome"));
    // the arm's table contacts close the row
    assert_eq!(header[header.len() - 2..], ["arm_table_t_s", "arm_table_steps"]);
    assert_eq!(csv.lines().count(), 7);
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(a.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["trials"], 6);
    let text = std::fs::read_to_string(a.join("summary.json")).unwrap();
    assert!(!text.contains("wall"), "summary.json holds no wall-clock values");
}

#[test]
fn bad_input_exits_2_naming_the_key_and_writes_nothing() {
    let d = tmp("bad");
    let speed = ["--set", "perception.latency.model=\"speed\""];
    let cases: [&[&str]; 8] = [
        &["--set", "perception.latncy.mean_ms=3"],
        &["--set", "trial.dt_us=5000"],
        &["--perception", "sonar"],
        &["--policy", "dancer"],
        &["--trials", "0"],
        // a std no single-peaked speed density on [10.6, 95] Hz with mean 55.3 Hz reaches
        // (its bound, both Beta shapes >= 1, is 23.83 Hz), and a mean outside the range
        &[speed[0], speed[1], "--set", "perception.latency.speed_std_hz=40"],
        &[speed[0], speed[1], "--set", "perception.latency.speed_mean_hz=99"],
        &["--set", "launcher.aim=\"sideways\""],
    ];
    let expect = [
        "perception.latncy",
        "trial.dt_us",
        "sonar",
        "policy.name",
        "--trials",
        "perception.latency.speed_std_hz must be in [0, 23.8264]",
        "perception.latency.speed_mean_hz",
        "sideways",
    ];
    for (args, key) in cases.iter().zip(expect) {
        let out = pingpong()
            .args(["batch", "--out"])
            .arg(&d)
            .args(*args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(key), "{args:?}: {err}");
        assert!(!d.join("summary.json").exists());
    }
    let cfg = d.with_extension("toml");
    std::fs::write(&cfg, "[launcher]\norigin_q = [0.0, 1.0]\n").unwrap();
    let out = pingpong()
        .args(["batch", "--out"])
        .arg(&d)
        .arg("--config")
        .arg(&cfg)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("launcher.origin_q") && err.contains(cfg.to_str().unwrap()),
        "{err}"
    );
    // reproduce names the scenarios it knows
    let out = pingpong()
        .args(["reproduce", "--scenario", "pong", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("\"pong\" is unknown: allowed paper, paper-table"), "{err}");
    assert!(!d.exists());
}

#[cfg(feature = "rerun")]
#[test]
fn batch_writes_a_rerun_replay_of_the_chosen_trial() {
    let d = tmp("rrd");
    let rrd = d.join("trial.rrd");
    let out = pingpong()
        .args(["batch", "--trials", "2", "--rerun-trial", "1", "--out"])
        .arg(&d)
        .arg("--rerun")
        .arg(&rrd)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(&rrd).unwrap();
    assert_eq!(&bytes[..4], b"RRF2", "rerun's file magic");
    // one frame per physics step of a trial of about a second, at least
    assert!(bytes.len() > 50_000, "{} bytes", bytes.len());
    let bad = pingpong()
        .args(["batch", "--trials", "2", "--rerun-trial", "2", "--out"])
        .arg(&d)
        .arg("--rerun")
        .arg(&rrd)
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn sweep_writes_one_row_per_value_and_checks_every_value_first() {
    let d = tmp("sweep");
    let out = pingpong()
        .args([
            "sweep",
            "--key",
            "perception.latency.mean_ms",
            "--values",
            "15,30",
            "--set",
            "perception.latency.max_ms=60",
            "--trials",
            "4",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(d.join("sweep.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 3);
    assert!(
        rows[1].starts_with("15,planner-kf,4,") && rows[2].starts_with("30,planner-kf,4,"),
        "{csv}"
    );
    // the simulated rate follows the latency: ~1/15 ms and ~1/30 ms
    let hz: Vec<f64> = rows[1..]
        .iter()
        .map(|r| r.split(',').nth(7).unwrap().parse().unwrap())
        .collect();
    assert!((hz[0] - 66.7).abs() < 3.0 && (hz[1] - 33.3).abs() < 2.0, "{hz:?}");
    let bad = tmp("sweep-bad");
    let out = pingpong()
        .args([
            "sweep",
            "--key",
            "trial.dt_us",
            "--values",
            "1000,9999",
            "--trials",
            "2",
            "--out",
        ])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("trial.dt_us"));
    assert!(!bad.exists(), "nothing ran, nothing written");
}

#[test]
fn a_sharded_sweep_merges_into_the_unsharded_one_and_resumes_after_a_kill() {
    let args = |d: &PathBuf, extra: &[&str]| {
        let mut c = pingpong();
        c.args([
            "sweep",
            "--set-range",
            "perception.latency.mean_ms=10:40:15",
            "--policies",
            "planner,planner-kf",
            "--trials",
            "6",
            "--seed",
            "4",
            "--out",
        ])
        .arg(d)
        .args(extra);
        c
    };
    let whole = tmp("sweep-whole");
    let o = args(&whole, &[]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(whole.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 * 2, "{csv}");
    assert!(
        csv.contains("\n25,planner,6,") && csv.contains("\n40,planner-kf,6,"),
        "{csv}"
    );
    assert_eq!(&std::fs::read(whole.join("sweep.png")).unwrap()[..4], b"\x89PNG");
    // three shards, then merge: the same bytes
    let shards: Vec<PathBuf> = (0..3).map(|i| tmp(&format!("sweep-shard{i}"))).collect();
    for (i, d) in shards.iter().enumerate() {
        let o = args(d, &["--shard", &format!("{i}/3")]).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(!d.join("sweep.csv").exists(), "a shard alone is not the sweep");
    }
    let merged = tmp("sweep-merged");
    let mut m = pingpong();
    m.arg("merge").args(&shards).arg("--out").arg(&merged);
    assert!(m.output().unwrap().status.success());
    assert_eq!(std::fs::read_to_string(merged.join("sweep.csv")).unwrap(), csv);
    // two shards are not the whole sweep: the missing points are named
    let o = pingpong()
        .arg("merge")
        .args(&shards[..2])
        .arg("--out")
        .arg(tmp("sweep-half"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("2 of 6 points are in none of the folders: 2 (perception.latency.mean_ms=25)"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // a shard of another sweep is refused
    let other = tmp("sweep-other");
    let mut c = pingpong();
    c.args([
        "sweep",
        "--key",
        "perception.latency.mean_ms",
        "--values",
        "10",
        "--trials",
        "2",
        "--out",
    ])
    .arg(&other);
    assert!(c.output().unwrap().status.success());
    let o = pingpong()
        .arg("merge")
        .arg(&shards[0])
        .arg(&other)
        .arg("--out")
        .arg(tmp("sweep-mixed"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("a different sweep"));
    // kill a sweep mid-way, resume: the same bytes, and finished points are not rerun
    let cut = tmp("sweep-cut");
    let mut child = args(&cut, &["--threads", "1"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while std::fs::read_dir(cut.join("points")).map_or(0, |d| {
        d.filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "json"))
            .count()
    }) < 2
    {
        assert!(t0.elapsed().as_secs() < 120, "the sweep makes progress");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let first = cut.join("points/0000.json");
    let stamp = std::fs::metadata(&first).unwrap().modified().unwrap();
    let o = args(&cut, &["--resume"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(cut.join("sweep.csv")).unwrap(), csv);
    assert_eq!(
        std::fs::metadata(&first).unwrap().modified().unwrap(),
        stamp,
        "a finished point is kept, not rerun"
    );
}

#[test]
fn a_batch_killed_and_resumed_ends_byte_identical() {
    let (full, cut) = (tmp("full"), tmp("cut"));
    let args = |d: &PathBuf| {
        let mut c = pingpong();
        c.args(["batch", "--trials", "40", "--seed", "9", "--threads", "2", "--out"])
            .arg(d);
        c
    };
    assert!(args(&full).output().unwrap().status.success());
    // Kill it with SIGKILL three times at different points (once 5, 15 and 25 trials are in
    // the journal: progress, not wall time, so a loaded machine kills at the same points),
    // resuming each time.
    let journaled = |d: &PathBuf| {
        std::fs::read_to_string(d.join("trials.partial")).map_or(0, |t| t.lines().count().saturating_sub(1))
    };
    let mut kills = 0;
    for at in [5, 15, 25] {
        let mut c = args(&cut);
        if kills > 0 {
            c.arg("--resume");
        }
        let mut child = c
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        while child.try_wait().unwrap().is_none() && journaled(&cut) < at {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
    }
    assert!(kills >= 2, "the batch finished before it could be killed");
    let done_before = std::fs::read_to_string(cut.join("trials.partial"))
        .map(|t| t.lines().count().saturating_sub(1))
        .unwrap_or(40);
    let out = args(&cut).arg("--resume").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        done_before > 0 && done_before < 40,
        "the kills left {done_before} of 40 trials done"
    );
    for f in ["summary.json", "trials.csv"] {
        assert_eq!(
            std::fs::read(full.join(f)).unwrap(),
            std::fs::read(cut.join(f)).unwrap(),
            "{f}"
        );
    }
    assert!(!cut.join("trials.partial").exists());
    // a journal of another batch is refused
    std::fs::write(
        cut.join("trials.partial"),
        "pingpong-batch v1 seed=1 trials=3 config={}\n",
    )
    .unwrap();
    let out = args(&cut).arg("--resume").output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("trials.partial"));
}
