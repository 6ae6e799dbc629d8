//! `pingpong stare` and `pingpong eval` on a small ESOT500-layout dataset written here: a
//! blob circling at ~94 px/s on a 346x260 sensor, 500 Hz ground truth.

use perception::Event;
use perception::formats::aedat4::write_aedat4;
use std::path::{Path, PathBuf};
use std::process::Command;

fn pingpong() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pingpong"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pingpong-stare-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Centre of the blob at t seconds.
fn centre(t: f64) -> (f64, f64) {
    let w = 2.0 * std::f64::consts::PI * 0.5; // 0.5 turns per second, radius 30 px: ~94 px/s
    (173.0 + 30.0 * (w * t).cos(), 130.0 + 30.0 * (w * t).sin())
}

/// Writes one sequence of `secs` seconds: events on the blob's rim every 100 us (with a little
/// deterministic scatter), and GT boxes 10x10 at 500 Hz.
fn write_sequence(dir: &Path, name: &str, secs: f64, t_offset_us: i64) {
    let mut events = Vec::new();
    let mut k: u64 = 0;
    let mut t_us = 0i64;
    while (t_us as f64) < secs * 1e6 {
        let (cx, cy) = centre(t_us as f64 * 1e-6);
        for j in 0..8 {
            k = k.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let a = j as f64 * std::f64::consts::PI / 4.0 + (k >> 40) as f64 * 1e-7;
            // a 3.5 px rim: 4 std per axis (the centroid tracker's size) = 9.9 px, the GT's 10
            let (x, y) = (cx + 3.5 * a.cos(), cy + 3.5 * a.sin());
            events.push(Event {
                t_us: t_offset_us + t_us,
                x: x as u16,
                y: y as u16,
                on: j % 2 == 0,
            });
        }
        t_us += 100;
    }
    std::fs::create_dir_all(dir.join("aedat4")).unwrap();
    std::fs::create_dir_all(dir.join("anno_t")).unwrap();
    let mut f = std::fs::File::create(dir.join("aedat4").join(format!("{name}.aedat4"))).unwrap();
    write_aedat4(&mut f, 346, 260, &events).unwrap();
    let mut anno = String::new();
    for i in 0..(secs * 500.0) as usize {
        let t = i as f64 / 500.0;
        let (cx, cy) = centre(t);
        anno += &format!(
            "{t:.3} {} {} 10 10\n",
            (cx - 5.0).round() as i64,
            (cy - 5.0).round() as i64
        );
    }
    std::fs::write(dir.join("anno_t").join(format!("{name}.txt")), anno).unwrap();
}

fn dataset(name: &str) -> PathBuf {
    let d = tmp(name);
    write_sequence(&d, "circle_a", 2.0, 1_000_000);
    write_sequence(&d, "circle_b", 1.5, 0);
    std::fs::write(d.join("test.txt"), "circle_a\ncircle_b\n").unwrap();
    d
}

fn overall_auc(out: &Path) -> f64 {
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let last = csv.lines().last().unwrap();
    assert!(last.starts_with("overall,"));
    last.split(',').nth(1).unwrap().parse().unwrap()
}

fn stare(ds: &Path, out: &Path, args: &[&str]) {
    let o = pingpong()
        .args(["stare", "--dataset"])
        .arg(ds)
        .arg("--out")
        .arg(out)
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn stare_auc_falls_with_latency_and_frames_ignored_hides_it() {
    let ds = dataset("ds_latency");
    let mut aucs = Vec::new();
    for ms in ["5", "50", "200"] {
        let out = tmp(&format!("lat{ms}"));
        stare(&ds, &out, &["--latency", &format!("fixed:{ms}")]);
        aucs.push(overall_auc(&out));
        // one prediction row per GT row, tab-separated integers
        let p = std::fs::read_to_string(out.join("circle_b.txt")).unwrap();
        assert_eq!(p.lines().count(), 750);
        assert!(
            p.lines()
                .all(|l| l.split('\t').count() == 4 && l.split('\t').all(|x| x.parse::<i64>().is_ok()))
        );
        // row 0: the initialisation box, the first GT box
        let gt = std::fs::read_to_string(ds.join("anno_t/circle_b.txt")).unwrap();
        let gt0: Vec<&str> = gt.lines().next().unwrap().split_whitespace().skip(1).collect();
        assert_eq!(p.lines().next().unwrap().split('\t').collect::<Vec<_>>(), gt0);
    }
    assert!(
        aucs[0] > aucs[1] + 10.0 && aucs[1] > aucs[2],
        "STARE AUC at 5/50/200 ms: {aucs:?}"
    );
    let ignored = tmp("ignored");
    stare(&ds, &ignored, &["--mode", "frames-ignored", "--latency", "fixed:50"]);
    let auc_ignored = overall_auc(&ignored);
    assert!(
        auc_ignored > aucs[1] + 10.0,
        "latency-ignored {auc_ignored} vs STARE at 50 ms {}",
        aucs[1]
    );

    // eval re-scores the written files to the same numbers
    let kept = tmp("lat50b");
    stare(&ds, &kept, &["--latency", "fixed:50"]);
    let o = pingpong()
        .args(["eval", "--dataset"])
        .arg(&ds)
        .arg("--results")
        .arg(&kept)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = String::from_utf8_lossy(&o.stdout);
    let overall = table.lines().find(|l| l.starts_with("overall")).unwrap();
    let auc: f64 = overall.split_whitespace().nth(1).unwrap().parse().unwrap();
    assert!((auc - aucs[1]).abs() < 0.005, "eval {auc} vs stare {}", aucs[1]);
}

#[test]
fn malformed_datasets_are_named_and_nothing_is_written() {
    let ds = dataset("ds_bad");
    let anno = ds.join("anno_t").join("circle_b.txt");
    let mut text = std::fs::read_to_string(&anno).unwrap();
    text = text.replacen("\n", "\n0.002 oops 1 10 10\n", 1);
    std::fs::write(&anno, text).unwrap();
    let out = tmp("bad");
    let o = pingpong()
        .args(["stare", "--latency", "fixed:5", "--dataset"])
        .arg(&ds)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("circle_b.txt:2") && err.contains("oops"), "{err}");
    assert!(!out.exists(), "nothing written");
    // a truncated event file: the error names it
    let ev = ds.join("aedat4").join("circle_a.aedat4");
    let bytes = std::fs::read(&ev).unwrap();
    std::fs::write(&ev, &bytes[..bytes.len() / 2]).unwrap();
    let o = pingpong()
        .args(["stare", "--latency", "fixed:5", "--dataset"])
        .arg(&ds)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("circle_a.aedat4"));
    let o = pingpong()
        .args(["stare", "--latency", "soon", "--dataset"])
        .arg(&ds)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("fixed:MS"));
}

#[test]
fn on_exported_ping_pong_sequences_latency_costs_accuracy() {
    // The paper's headline effect on simulated sequences: each tracker on the same events scores
    // lower under STARE as its latency grows, and latency-ignored frame-based evaluation (which
    // pretends the output is instant) hides the loss.
    let ds = tmp("export");
    let o = pingpong()
        .args(["export", "--sequences", "4", "--seed", "3", "--out"])
        .arg(&ds)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(ds.join("test.txt")).unwrap().lines().count(), 4);
    for tracker in ["centroid", "circle-fit", "correlation"] {
        let run = |args: &[&str]| {
            let out = tmp(&format!(
                "export-run-{tracker}-{}",
                args.join("_").replace([':', '-'], "")
            ));
            stare(&ds, &out, &[&["--window-ms", "2", "--tracker", tracker], args].concat());
            overall_auc(&out)
        };
        let (a1, a10, a40) = (
            run(&["--latency", "fixed:1"]),
            run(&["--latency", "fixed:10"]),
            run(&["--latency", "fixed:40"]),
        );
        let ignored = run(&["--mode", "frames-ignored", "--latency", "fixed:40"]);
        assert!(
            a1 > a10 && a10 > a40,
            "{tracker}: STARE AUC at 1/10/40 ms: {a1} {a10} {a40}"
        );
        // (the NCC tracker is weak on a 3-6 px ball: its margin is a few AUC points, the others' tens)
        assert!(
            ignored > a40 + 2.0,
            "{tracker}: latency-ignored {ignored} vs STARE at 40 ms {a40}"
        );
    }
}

#[test]
fn predictive_extrapolation_and_asynchronous_tracking_recover_what_latency_costs() {
    // On exported sequences at 10 ms latency: extrapolating the box by its velocity (eq. 30)
    // and refining it with a fast residual tracker between base cycles both beat plain STARE.
    let ds = tmp("export-enh");
    let o = pingpong()
        .args(["export", "--sequences", "4", "--seed", "1", "--out"])
        .arg(&ds)
        .output()
        .unwrap();
    assert!(o.status.success());
    let run = |name: &str, extra: &[&str]| {
        let out = tmp(name);
        stare(
            &ds,
            &out,
            &[&["--window-ms", "2", "--latency", "fixed:10"], extra].concat(),
        );
        overall_auc(&out)
    };
    let plain = run("enh-plain", &[]);
    let pme = run("enh-pme", &["--pme-ms", "10"]);
    let asy = run("enh-async", &["--asynchronous", "3", "--residual-latency", "fixed:1"]);
    assert!(
        pme > plain + 10.0 && asy > plain + 10.0,
        "plain {plain}, PME {pme}, async {asy}"
    );
    let o = pingpong()
        .args(["stare", "--dataset"])
        .arg(&ds)
        .args(["--mode", "frames-aware", "--asynchronous", "3"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn the_keeptrack_stand_in_is_more_accurate_offline() {
    // Fig. 5c's KeepTrack is more accurate offline than MixFormer (AUC 62.87 vs 61.56), slower
    // online. Its preset's tracker, the recency-weighted centroid, against the MixFormer
    // presets' plain centroid on the same exported sequences at near-zero latency (0.5 ms, a
    // 2 kHz tracker, 4x the ground truth's rate; at exactly zero STARE calls the tracker every
    // microsecond, ~300x slower for the same order), 10 ms window: higher AUC (measured 38.0
    // vs 35.2 on these 4 sequences), and the motion-compensated centroid higher still (43.0),
    // the edge kept small on purpose.
    let ds = tmp("export-offline");
    let o = pingpong()
        .args(["export", "--sequences", "4", "--seed", "1", "--out"])
        .arg(&ds)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let auc = |tracker: &str| {
        let out = tmp(&format!("offline-{tracker}"));
        stare(
            &ds,
            &out,
            &["--window-ms", "10", "--latency", "fixed:0.5", "--tracker", tracker],
        );
        overall_auc(&out)
    };
    let (centroid, recency, motion) = (auc("centroid"), auc("recency-centroid"), auc("motion-centroid"));
    assert!(
        recency > centroid + 1.0 && motion > recency + 1.0,
        "AUC centroid {centroid}, recency-centroid {recency}, motion-centroid {motion}"
    );
}

/// Events of an exported sequence against its ground truth: (near the ball's box, far from
/// it, per-row median offset of the near events' centroid from the box centre in px).
fn events_against_boxes(ds: &Path, name: &str) -> (usize, usize, f64) {
    let bytes = std::fs::read(ds.join("aedat4").join(format!("{name}.aedat4"))).unwrap();
    let events = perception::formats::aedat4::read_aedat4(&bytes).unwrap().events;
    let path = ds.join("anno_t").join(format!("{name}.txt"));
    let (times, boxes) =
        perception::dataset::parse_annotations(&path, &std::fs::read_to_string(&path).unwrap()).unwrap();
    let t_first = events[0].t_us;
    let (mut near, mut far) = (0, 0);
    let mut rows: Vec<(f64, f64, usize)> = vec![(0.0, 0.0, 0); boxes.len()];
    // (row k's box for the events of [t_k, t_k + 2 ms); the events of the lead-in before row 0
    // have none)
    for e in &events {
        let since_row0 = (e.t_us - t_first) as f64 * 1e-6 - times[0];
        if since_row0 < 0.0 {
            continue;
        }
        let k = (since_row0 * 500.0) as usize;
        let Some(&[x, y, w, h]) = boxes.get(k) else { continue };
        if w == 0 {
            continue;
        }
        let (ex, ey) = (e.x as f64 + 0.5, e.y as f64 + 0.5);
        // distance from the box (0 inside)
        let dx = (x as f64 - ex).max(ex - (x + w) as f64).max(0.0);
        let dy = (y as f64 - ey).max(ey - (y + h) as f64).max(0.0);
        let d = dx.hypot(dy);
        if d <= 3.0 {
            near += 1;
            let r = &mut rows[k];
            *r = (
                r.0 + ex - (x as f64 + 0.5 * w as f64),
                r.1 + ey - (y as f64 + 0.5 * h as f64),
                r.2 + 1,
            );
        } else if d > 20.0 {
            far += 1;
        }
    }
    let mut offsets: Vec<f64> = rows
        .iter()
        .filter(|r| r.2 >= 10)
        .map(|r| (r.0 / r.2 as f64).hypot(r.1 / r.2 as f64))
        .collect();
    offsets.sort_by(f64::total_cmp);
    (near, far, offsets.get(offsets.len() / 2).copied().unwrap_or(f64::NAN))
}

#[test]
fn a_full_scene_export_shows_the_arm_and_keeps_the_ball_on_its_ground_truth() {
    // Noise-free sensor: with the ball alone every event lies within 20 px of its box; the
    // full scene adds the moving arm's and bat's (measured 7187 and 5163 far events in the
    // left camera, seed 2). The events near the box stay centred on it through the lens
    // (median offset 0.6-0.7 px in both scenes; the DAVIS lens's k1 = -0.12 moves a point ~3 px
    // at the image's edge), in both cameras of a stereo export.
    let (ball, full, ball_stereo) = (
        tmp("export-scene-ball"),
        tmp("export-scene-full"),
        tmp("export-scene-ball-stereo"),
    );
    for (ds, scene, stereo) in [
        (&ball, "ball", false),
        (&full, "full", true),
        (&ball_stereo, "ball", true),
    ] {
        let mut cmd = pingpong();
        cmd.args([
            "export",
            "--sequences",
            "2",
            "--seed",
            "2",
            "--set",
            "camera.sensor.noise_rate_hz=0",
            "--scene",
            scene,
            "--out",
        ])
        .arg(ds);
        if stereo {
            cmd.arg("--stereo");
        }
        let o = cmd.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let split = std::fs::read_to_string(full.join("test.txt")).unwrap();
    assert_eq!(
        split,
        "pingpong_0000_left\npingpong_0000_right\npingpong_0001_left\npingpong_0001_right\n"
    );
    for k in ["0000", "0001"] {
        let (b_near, b_far, b_off) = events_against_boxes(&ball, &format!("pingpong_{k}"));
        assert!(
            b_near > 20_000 && b_far == 0 && b_off < 1.0,
            "pingpong_{k}, ball scene: near {b_near} far {b_far} offset {b_off:.2} px"
        );
        for eye in ["left", "right"] {
            let name = format!("pingpong_{k}_{eye}");
            let (f_near, f_far, f_off) = events_against_boxes(&full, &name);
            assert!(
                f_near > 20_000 && f_far > 1000 && f_off < 1.0,
                "{name}, full scene: near {f_near} far {f_far} offset {f_off:.2} px"
            );
        }
        // The stereo export's left camera is the single-camera export, byte for byte.
        for (dir, ext) in [("aedat4", "aedat4"), ("anno_t", "txt")] {
            let a = std::fs::read(ball.join(dir).join(format!("pingpong_{k}.{ext}"))).unwrap();
            let b = std::fs::read(ball_stereo.join(dir).join(format!("pingpong_{k}_left.{ext}"))).unwrap();
            assert!(a == b, "pingpong_{k}: {dir} differs");
        }
    }
}

#[test]
fn an_imx636_export_is_the_same_whatever_its_cameras_row_tiles() {
    // One sequence on 1 thread renders its camera in 1 row tile, on 4 threads in 4: the
    // dataset is the same, byte for byte (full scene, with the photoreceptor low-pass and noise).
    let dirs = [tmp("export-tiles-1"), tmp("export-tiles-4")];
    for (ds, threads) in dirs.iter().zip(["1", "4"]) {
        let o = pingpong()
            .env("RAYON_NUM_THREADS", threads)
            .args([
                "export",
                "--sequences",
                "1",
                "--seed",
                "4",
                "--camera",
                "imx636",
                "--scene",
                "full",
                "--duration",
                "0.3",
                "--set",
                "camera.sensor.lowpass_cutoff_hz=300",
                "--out",
            ])
            .arg(ds)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    // (0.3 s of an IMX636: over a megabyte of events; up to 150 boxes)
    for (dir, ext, min_bytes) in [("aedat4", "aedat4", 100_000), ("anno_t", "txt", 1000)] {
        let [a, b] = dirs
            .each_ref()
            .map(|d| std::fs::read(d.join(dir).join(format!("pingpong_0000.{ext}"))).unwrap());
        assert!(a.len() > min_bytes, "{dir}: only {} bytes", a.len());
        assert!(a == b, "{dir} differs between 1 and 4 tiles");
    }
}

#[test]
fn an_export_lasts_its_duration_from_the_ball_coming_into_view() {
    // An IMX636's 8 mm lens sees the ball only ~0.3 s after its launch: a 0.3 s export still
    // holds the 50 ms lead-in and 0.3 s of it, its first box (a tracker's initialisation) in
    // view at t = 0.050 s and 150 rows at 500 Hz.
    let ds = tmp("export-in-view");
    let o = pingpong()
        .args([
            "export",
            "--sequences",
            "1",
            "--seed",
            "1",
            "--camera",
            "imx636",
            "--duration",
            "0.3",
            "--out",
        ])
        .arg(&ds)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let path = ds.join("anno_t/pingpong_0000.txt");
    let (times, boxes) =
        perception::dataset::parse_annotations(&path, &std::fs::read_to_string(&path).unwrap()).unwrap();
    let in_view = boxes.iter().filter(|b| b[2] > 0 && b[3] > 0).count();
    assert_eq!(times[0], 0.050);
    assert!(
        boxes.len() == 150 && boxes[0][2] > 0 && boxes[0][3] > 0 && in_view > 140,
        "{} rows, first {:?}, {in_view} in view",
        boxes.len(),
        boxes[0]
    );
    let bytes = std::fs::read(ds.join("aedat4/pingpong_0000.aedat4")).unwrap();
    let events = perception::formats::aedat4::read_aedat4(&bytes).unwrap().events;
    let span_s = (events.last().unwrap().t_us - events[0].t_us) as f64 * 1e-6;
    assert!(
        events[0].t_us > 200_000 && (0.34..=0.35).contains(&span_s),
        "first event at {} us, {span_s} s of events",
        events[0].t_us
    );
}

#[test]
fn export_refuses_what_it_would_overwrite_or_ignore() {
    // Exit code 2, the flag or key named, nothing written or changed.
    let root = tmp("export-refuses");
    std::fs::create_dir_all(root.join("full")).unwrap();
    std::fs::write(root.join("full/notes.txt"), "mine").unwrap();
    std::fs::write(root.join("a-file"), "mine").unwrap();
    let cases: [(&[&str], &str); 6] = [
        (&["--out", "full"], "--out full: the directory is not empty"),
        (&["--out", "a-file"], "--out a-file: a file, not a directory"),
        (
            &["--out", "new", "--set", "camera.width=640"],
            "--set camera.width: export takes it from --camera",
        ),
        (
            &["--out", "new", "--set", "camera.scene=\"full\""],
            "--set camera.scene: export takes it from --scene",
        ),
        (
            &["--out", "new", "--duration", "0.001"],
            "--duration 0.001: allowed 0.01 ..= 60 s",
        ),
        (
            &[
                "--out",
                "new",
                "--set",
                "camera.left_eye=[0.0, 9.0, 0.3]",
                "--set",
                "camera.target=[0.0, 20.0, 0.3]",
            ],
            "pingpong_0000: the ball does not come into the camera's view (camera.left_eye, camera.target)",
        ),
    ];
    for (args, message) in cases {
        let o = pingpong()
            .current_dir(&root)
            .args(["export", "--sequences", "1"])
            .args(args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
    }
    assert_eq!(std::fs::read_to_string(root.join("full/notes.txt")).unwrap(), "mine");
    assert_eq!(std::fs::read_dir(root.join("full")).unwrap().count(), 1);
    assert_eq!(std::fs::read_to_string(root.join("a-file")).unwrap(), "mine");
    assert!(!root.join("new").exists());
}

#[test]
fn an_exports_labels_tell_the_balls_events_from_the_noise() {
    // labels/<seq>.npy holds one uint8 per event (1 signal, 0 noise). With 0.5 Hz of shot
    // noise per pixel, the noise events are the Poisson count over the 346 x 260 pixels and the
    // sequence's 1.05 s (the 50 ms lead-in and 1 s of rows: 47,229, sd 217; the refractory
    // rule drops a few), and the signal events
    // lie on the ball's box where the noise does not.
    let ds = tmp("export-labels");
    let o = pingpong()
        .args([
            "export",
            "--sequences",
            "1",
            "--seed",
            "2",
            "--set",
            "camera.sensor.noise_rate_hz=0.5",
            "--out",
        ])
        .arg(&ds)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let events =
        perception::formats::aedat4::read_aedat4(&std::fs::read(ds.join("aedat4/pingpong_0000.aedat4")).unwrap())
            .unwrap()
            .events;
    let npy = std::fs::read(ds.join("labels/pingpong_0000.npy")).unwrap();
    let data = 10 + u16::from_le_bytes([npy[8], npy[9]]) as usize;
    assert!(
        npy[10..data].starts_with(b"{'descr': '|u1', 'fortran_order': False, 'shape': ("),
        "{}",
        String::from_utf8_lossy(&npy[..data])
    );
    let labels = &npy[data..];
    assert_eq!(labels.len(), events.len());
    assert!(labels.iter().all(|&l| l <= 1));
    let noise = labels.iter().filter(|&&l| l == 0).count() as f64;
    let expected = 0.5 * 346.0 * 260.0 * 1.05;
    assert!(
        (noise / expected - 1.0).abs() < 0.03,
        "{noise} noise events, expected ~{expected}"
    );
    let path = ds.join("anno_t/pingpong_0000.txt");
    let (times, boxes) =
        perception::dataset::parse_annotations(&path, &std::fs::read_to_string(&path).unwrap()).unwrap();
    let row0_us = events[0].t_us + (times[0] * 1e6).round() as i64;
    // the share of each kind within 3 px of the ball's box of its 2 ms row (from row 0 on)
    let near = |kind: u8| {
        let (mut n, mut of) = (0, 0);
        for (e, _) in events
            .iter()
            .zip(labels)
            .filter(|(e, l)| **l == kind && e.t_us >= row0_us)
        {
            let Some(&[x, y, w, h]) = boxes.get(((e.t_us - row0_us) / 2000) as usize) else {
                continue;
            };
            let (ex, ey) = (e.x as f64 + 0.5, e.y as f64 + 0.5);
            let d = (x as f64 - ex)
                .max(ex - (x + w) as f64)
                .max(0.0)
                .hypot((y as f64 - ey).max(ey - (y + h) as f64).max(0.0));
            (n, of) = (n + (w > 0 && d <= 3.0) as usize, of + 1);
        }
        n as f64 / of as f64
    };
    let (signal, noisy) = (near(1), near(0));
    assert!(
        signal > 0.9 && noisy < 0.01,
        "near the box: {signal} of the signal events, {noisy} of the noise"
    );
}

#[test]
fn every_tracker_searches_the_whole_imx636_sensor() {
    // Two exported IMX636 sequences (1280 x 720): the ball's boxes reach far past column 346,
    // where a tracker built for a DAVIS346 stopped looking (circle-fit scored AUC 0.27 here
    // against the centroid's 17.49 at zero latency). Built for the dataset's sensor, it scores
    // 16.80 against 17.41 at 0.5 ms (16.82 / 17.49 at zero latency, 300x slower to run).
    let ds = tmp("imx636");
    let o = pingpong()
        .args([
            "export",
            "--sequences",
            "2",
            "--camera",
            "imx636",
            "--seed",
            "2",
            "--out",
        ])
        .arg(&ds)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let path = ds.join("anno_t/pingpong_0001.txt");
    let (_, boxes) = perception::dataset::parse_annotations(&path, &std::fs::read_to_string(&path).unwrap()).unwrap();
    assert!(
        boxes.iter().any(|b| b[0] + b[2] > 1000),
        "the ball crosses the sensor's right part"
    );
    let auc = |tracker: &str| {
        let out = tmp(&format!("imx636-{tracker}"));
        stare(
            &ds,
            &out,
            &["--tracker", tracker, "--window-ms", "2", "--latency", "fixed:0.5"],
        );
        overall_auc(&out)
    };
    // the circle fit is about as accurate as the centroid on these filled balls (16.8 vs 17.5);
    // one clipped to 346 columns sees no ball for most of each sequence
    let (fit, centroid) = (auc("circle-fit"), auc("centroid"));
    assert!(
        centroid > 10.0 && fit > 0.8 * centroid,
        "circle-fit {fit} against the centroid's {centroid}"
    );
}

#[test]
fn a_measured_stare_writes_a_trace_that_batches_replay_deterministically() {
    let ds = dataset("trace");
    let out = tmp("trace-out");
    // the centroid's wall time x 2000: microseconds become a slow tracker's milliseconds
    stare(&ds, &out, &["--tracker", "centroid", "--latency", "measured:2000"]);
    let trace = out.join("latency_trace.csv");
    let text = std::fs::read_to_string(&trace).unwrap();
    let rows: Vec<i64> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.parse().unwrap())
        .collect();
    assert!(
        text.contains("# sequence circle_a") && text.contains("# sequence circle_b"),
        "{text:.200}"
    );
    // every cycle of 3.5 s of sequences, each at least a microsecond
    assert!(rows.len() > 20 && rows.iter().all(|&l| l >= 1), "{} rows", rows.len());
    let batch = |order: &str, threads: &str, name: &str| {
        let dir = tmp(name);
        let o = pingpong()
            .args(["batch", "--trials", "6", "--seed", "4", "--threads", threads, "--out"])
            .arg(&dir)
            .args(["--set", "perception.latency.model=\"trace\"", "--set"])
            .arg(format!("perception.latency.trace={:?}", trace.display().to_string()))
            .args(["--set", &format!("perception.latency.trace_order=\"{order}\"")])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let read = |f: &str| std::fs::read(dir.join(f)).unwrap();
        let s: serde_json::Value = serde_json::from_slice(&read("summary.json")).unwrap();
        (read("summary.json"), read("trials.csv"), s)
    };
    let (lo, hi) = (*rows.iter().min().unwrap() as f64, *rows.iter().max().unwrap() as f64);
    for order in ["sequence", "draw"] {
        let a = batch(order, "1", &format!("trace-{order}-1"));
        let b = batch(order, "2", &format!("trace-{order}-2"));
        let c = batch(order, "2", &format!("trace-{order}-2b"));
        assert!(
            a.0 == b.0 && a.1 == b.1 && b.0 == c.0 && b.1 == c.1,
            "{order}: outputs differ"
        );
        // the replayed latencies are the trace's
        let l = &a.2["perception"]["latency_ms"];
        let (min, max) = (l["min"].as_f64().unwrap() * 1e3, l["max"].as_f64().unwrap() * 1e3);
        assert!(
            min >= lo - 0.5 && max <= hi + 0.5,
            "{order}: {min}-{max} outside {lo}-{hi}"
        );
    }
    // in sequence, every trial replays the trace from its first row: trial 0's cycles are
    // rows 0.. (its latency mean is the mean of its first `cycles` rows)
    let (_, csv, _) = batch("sequence", "2", "trace-seq-rows");
    let csv = String::from_utf8(csv).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let col = |k: &str| row[header.iter().position(|h| *h == k).unwrap()];
    let cycles: usize = col("cycles").parse().unwrap();
    let mean_ms: f64 = col("latency_mean_ms").parse().unwrap();
    let want = rows.iter().cycle().take(cycles).sum::<i64>() as f64 / cycles as f64 / 1e3;
    assert!((mean_ms - want).abs() < 1e-5, "{mean_ms} vs {want}");
    // a measured batch writes its own trace: a row per cycle of every trial
    let dir = tmp("trace-measured-batch");
    let o = pingpong()
        .args(["batch", "--trials", "3", "--out"])
        .arg(&dir)
        .args(["--set", "perception.latency.model=\"measured\""])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    let text = std::fs::read_to_string(dir.join("latency_trace.csv")).unwrap();
    let n = text.lines().filter(|l| !l.starts_with('#')).count();
    assert_eq!(n as u64, s["perception"]["cycles"].as_u64().unwrap());
    assert_eq!(text.matches("# trial ").count(), 3);
}

#[test]
fn a_bad_trace_is_named_by_file_and_line() {
    let dir = tmp("bad-trace");
    std::fs::create_dir_all(&dir).unwrap();
    for (text, what) in [
        ("", "no latencies"),
        ("18000\n-3\n", "line 2: latency_us -3"),
        ("18000\n\nslow\n", "line 3: latency_us \"slow\""),
        ("NaN\n", "line 1: latency_us \"NaN\""),
    ] {
        let f = dir.join("trace.csv");
        std::fs::write(&f, text).unwrap();
        let out = dir.join("out");
        let o = pingpong()
            .args(["batch", "--trials", "1", "--out"])
            .arg(&out)
            .args(["--set", "perception.latency.model=\"trace\"", "--set"])
            .arg(format!("perception.latency.trace={:?}", f.display().to_string()))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text:?}: {err}");
        assert!(err.contains("trace.csv") && err.contains(what), "{text:?}: {err}");
        assert!(!out.exists(), "nothing written");
    }
    let o = pingpong()
        .args(["batch", "--trials", "1", "--out"])
        .arg(dir.join("out"))
        .args(["--set", "perception.latency.model=\"trace\""])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("perception.latency.trace"));
}

/// Offline, the self-filter gives back what the arm and bat cost the trackers: on 4 full-scene
/// DAVIS346 exports (seed 1, `--window-ms 10 --latency fixed:0`) the centroid's AUC rises from
/// 23.8 to 30.6 with `--self-filter` and the motion-centroid's from 32.8 to 43.7 (on the ball
/// alone 36.0 and 41.8): the robot's model at its recorded encoder readings, through the
/// recorded calibration, masks its own events. Asserted at a 1 ms latency (a zero-latency run
/// samples every microsecond and takes ~45 s), measured 19.9 -> 24.5 and 30.8 -> 40.6. A sequence without a robot file (a ball-scene
/// export) or a bad margin exits 2 and writes nothing.
#[test]
fn the_self_filter_gives_back_offline_what_the_arm_costs() {
    let full = tmp("self-filter-full");
    let o = pingpong()
        .args(["export", "--sequences", "4", "--seed", "1", "--scene", "full", "--out"])
        .arg(&full)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(full.join("robot/pingpong_0003.json").exists() && full.join("calibration/pingpong_0003.json").exists());
    let auc = |tracker: &str, filtered: bool| {
        let out = tmp(&format!("self-filter-{tracker}-{filtered}"));
        let mut args = vec!["--tracker", tracker, "--window-ms", "10", "--latency", "fixed:1"];
        if filtered {
            args.push("--self-filter");
        }
        stare(&full, &out, &args);
        overall_auc(&out)
    };
    let (c, cf) = (auc("centroid", false), auc("centroid", true));
    let (m, mf) = (auc("motion-centroid", false), auc("motion-centroid", true));
    assert!(cf > c + 3.0, "centroid {c} -> {cf}");
    assert!(mf > m + 7.0, "motion-centroid {m} -> {mf}");
    // no robot file: a ball-scene export
    let ball = tmp("self-filter-ball");
    let o = pingpong()
        .args(["export", "--sequences", "1", "--out"])
        .arg(&ball)
        .output()
        .unwrap();
    assert!(o.status.success());
    for (ds, flag, needle) in [
        (&ball, "--self-filter", "robot/pingpong_0000.json"),
        (&full, "--self-filter=-1", "--self-filter -1: allowed 0 ..= 100"),
    ] {
        let out = tmp("self-filter-refused");
        let o = pingpong()
            .args(["stare", "--dataset"])
            .arg(ds)
            .arg("--out")
            .arg(&out)
            .args(["--latency", "fixed:0", flag])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(needle), "{err}");
        assert!(!out.exists(), "nothing written");
    }
}

#[test]
fn the_fast_pixel_model_s_exports_score_as_the_exact_one_s() {
    // The same 6 full-scene sequences of each preset rendered by the exact and the fast pixel
    // model, each tracker self-filtered at 1 ms latency (10 ms windows): the overall AUC within
    // one point, the event count within 2 %. Measured (exact vs fast): DAVIS346 298,354 vs
    // 295,151 events, centroid 24.81 vs 24.86, motion-centroid 40.77 vs 40.47; IMX636 6,059,860
    // vs 6,020,653 events, centroid 19.26 vs 19.19, motion-centroid 37.02 vs 36.82.
    for camera in ["davis346", "imx636"] {
        let mut runs = Vec::new();
        for model in ["exact", "fast"] {
            let ds = tmp(&format!("export-model-{camera}-{model}"));
            let o = pingpong()
                .args([
                    "export",
                    "--sequences",
                    "6",
                    "--scene",
                    "full",
                    "--camera",
                    camera,
                    "--set",
                ])
                .arg(format!("camera.sensor.pixel_model=\"{model}\""))
                .arg("--out")
                .arg(&ds)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            // "wrote 6 sequences (N events) to ..." (on stderr, with the progress)
            let said = String::from_utf8_lossy(&o.stderr);
            let events: f64 = said
                .split(" events")
                .next()
                .and_then(|s| s.rsplit('(').next())
                .and_then(|n| n.parse().ok())
                .unwrap_or_else(|| panic!("no event count in {said:?}"));
            let mut auc = Vec::new();
            for tracker in ["centroid", "motion-centroid"] {
                let out = tmp(&format!("export-model-{camera}-{model}-{tracker}"));
                stare(
                    &ds,
                    &out,
                    &[
                        "--tracker",
                        tracker,
                        "--window-ms",
                        "10",
                        "--latency",
                        "fixed:1",
                        "--self-filter",
                    ],
                );
                auc.push(overall_auc(&out));
            }
            runs.push((events, auc));
        }
        println!("{camera}: exact {:?}, fast {:?}", runs[0], runs[1]);
        let ((e_exact, auc_exact), (e_fast, auc_fast)) = (&runs[0], &runs[1]);
        assert!(
            (e_fast / e_exact - 1.0).abs() < 0.02,
            "{camera}: events {e_exact} vs {e_fast}"
        );
        for (k, tracker) in ["centroid", "motion-centroid"].iter().enumerate() {
            let (exact, fast) = (auc_exact[k], auc_fast[k]);
            assert!(exact > 15.0, "{camera} {tracker}: exact {exact}");
            assert!(
                (fast - exact).abs() < 1.0,
                "{camera} {tracker}: exact {exact}, fast {fast}"
            );
        }
    }
}
