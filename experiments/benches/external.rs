//! `cargo bench -p experiments --bench external`: the round-trip overhead of the external
//! tracker protocol on a 10 ms window of a 1 Mev/s stream (10,000 events), against an
//! in-process tracker doing the same work, in the same run:
//!
//! - Rust: the centroid tracker called directly vs. the same tracker behind
//!   `pingpong tracker-server` (spawned over pipes);
//! - Python: the numpy example tracker's own `track` time (timed inside Python) vs. its round
//!   trip through the protocol (skipped if python3 with numpy is missing).
//!
//! The overhead is the difference of medians over alternating rounds.

use perception::external::{CameraInfo, ExternalConfig, ExternalTracker, encode_window, kind};
use perception::synthetic::{disk, noise};
use perception::{BBox, CentroidConfig, CentroidTracker, Event, SensorSize, Tracker, Window};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

const WINDOW_US: i64 = 10_000;
const CALLS: usize = 400;
const ROUNDS: usize = 7;

/// 10 ms of a 1 Mev/s stream: a ball of 2,000 events in 8,000 of background, time-sorted.
fn window() -> (Vec<Event>, BBox) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut ev = disk(&mut rng, 150.0, 100.0, 5.0, 2_000, 0);
    ev.extend(noise(&mut rng, 8_000, 0));
    for (i, e) in ev.iter_mut().enumerate() {
        e.t_us = (i as i64 * 7_919) % WINDOW_US; // spread over the window
    }
    ev.sort();
    (ev, BBox::from_center(151.0, 99.0, 10.0, 10.0))
}

/// Median us per call of `f` over ROUNDS rounds of CALLS calls.
fn median_us(mut f: impl FnMut()) -> f64 {
    let mut runs: Vec<f64> = (0..ROUNDS)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..CALLS {
                f();
            }
            t.elapsed().as_secs_f64() * 1e6 / CALLS as f64
        })
        .collect();
    runs.sort_by(f64::total_cmp);
    runs[ROUNDS / 2]
}

fn spawn(command: Vec<String>) -> ExternalTracker {
    let cfg = ExternalConfig {
        command,
        startup_timeout_ms: 30_000.0,
        timeout_ms: 10_000.0,
    };
    let cam = CameraInfo {
        id: 0,
        width: 346,
        height: 260,
    };
    ExternalTracker::spawn(&cfg, &[cam], WINDOW_US)
        .expect("tracker starts")
        .pop()
        .expect("one camera")
}

fn report(label: &str, direct: f64, remote: f64) {
    println!(
        "{label:<28} in-process {direct:8.1} us   through the protocol {remote:8.1} us   overhead {:7.1} us  ({:.2}x)",
        remote - direct,
        remote / direct
    );
}

fn main() {
    let (events, last) = window();
    println!(
        "window: {} events over {} ms (1 Mev/s), {} calls x {ROUNDS} rounds",
        events.len(),
        WINDOW_US / 1000,
        CALLS
    );

    // Rust: the same centroid tracker, in process and behind the reference server
    let mut direct = CentroidTracker::new(SensorSize::DAVIS346, CentroidConfig::default());
    let mut remote = spawn(vec![env!("CARGO_BIN_EXE_pingpong").into(), "tracker-server".into()]);
    let w = Window::new(0, WINDOW_US, &events);
    remote.init(last, w).expect("the server answers INIT");
    assert_eq!(
        remote.track(w, Some(last)),
        direct.track(w, Some(last)),
        "the server is the same tracker"
    );
    let d = median_us(|| {
        std::hint::black_box(direct.track(std::hint::black_box(w), Some(last))).ok();
    });
    let r = median_us(|| {
        std::hint::black_box(remote.track(w, Some(last))).ok();
    });
    report("rust centroid", d, r);

    // Python: the numpy example tracker, timed inside Python on the very same request body
    let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("../python/examples/centroid_tracker.py");
    let has_numpy = Command::new("python3")
        .args(["-c", "import numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_numpy {
        println!("{:<28} skipped: python3 with numpy not found", "python numpy centroid");
        return;
    }
    let mut body = Vec::new();
    encode_window(&mut body, kind::TRACK, 0, 0, WINDOW_US, Some(last), &events);
    let request = std::env::temp_dir().join(format!("pingpong-bench-window-{}.bin", std::process::id()));
    std::fs::write(&request, &body[4..]).expect("temp file");
    let timing = format!(
        r#"
import sys, time
sys.path.insert(0, {dir:?})
import pingpong.tracker as pt
from centroid_tracker import Centroid
w = pt.decode_window(open({req:?}, "rb").read())
t = Centroid(); t.hello([pt.Camera(0, 346, 260)], {WINDOW_US}); t.init(w)
runs = []
for _ in range({ROUNDS}):
    s = time.perf_counter()
    for _ in range({CALLS}):
        t.track(w)
    runs.append((time.perf_counter() - s) * 1e6 / {CALLS})
print(sorted(runs)[{ROUNDS} // 2])
"#,
        dir = example.parent().unwrap().display().to_string(),
        req = request.display().to_string(),
    );
    let mut py = Command::new("python3");
    py.arg("-c")
        .arg(&timing)
        .env("PYTHONPATH", example.parent().unwrap().parent().unwrap());
    let out = py.output().expect("python3 runs");
    let _ = std::fs::remove_file(&request);
    let local: f64 = String::from_utf8_lossy(&out.stdout)
        .trim()
        .parse()
        .unwrap_or_else(|_| panic!("python timing failed: {}", String::from_utf8_lossy(&out.stderr)));
    let mut remote = spawn(vec!["python3".into(), example.display().to_string()]);
    remote.init(last, w).expect("the numpy tracker answers INIT");
    let r = median_us(|| {
        std::hint::black_box(remote.track(w, Some(last))).ok();
    });
    report("python numpy centroid", local, r);
}
