//! Writes the seed corpora in `fuzz/corpus/<target>/`: small valid inputs of every reader,
//! made by the product's own writers so they stay valid as the formats evolve. Compressed
//! AEDAT4 seeds matter most: libFuzzer cannot find its way into the (uninstrumented, C)
//! ZSTD decoder from a plain file.
//!
//! ```text
//! cargo run --release --manifest-path fuzz/Cargo.toml --example seeds   # byte-identical output
//! ```

use std::io::Write;
use std::path::Path;

use perception::external::{Answer, encode_answer, encode_window, kind};
use perception::formats::{write_aedat4, write_npy};
use perception::{BBox, Event};

fn events(n: usize) -> Vec<Event> {
    (0..n)
        .map(|i| Event {
            t_us: 1_700_000_000_000_000 + 3 * i as i64,
            x: (i * 37 % 346) as u16,
            y: (i * 11 % 260) as u16,
            on: i % 2 == 0,
        })
        .collect()
}

fn save(target: &str, name: &str, bytes: &[u8]) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus").join(target);
    std::fs::create_dir_all(&dir).expect("corpus dir");
    std::fs::write(dir.join(name), bytes).expect("write seed");
}

fn le_u32(b: &[u8], at: usize) -> usize {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize
}

/// The plain file with every packet and the data table compressed (`code` 1 = LZ4, 3 =
/// ZSTD): the IOHeader's compression field and data table position rewritten in place (the
/// writer's fixed header layout, see aedat4.rs), the table's entries left as they were.
fn recompress(plain: &[u8], code: i32, compress: impl Fn(&[u8]) -> Vec<u8>) -> Vec<u8> {
    let header_end = 18 + le_u32(plain, 14);
    let table_at = i64::from_le_bytes(plain[50..58].try_into().unwrap()) as usize;
    let mut out = plain[..header_end].to_vec();
    out[58..62].copy_from_slice(&code.to_le_bytes());
    let mut pos = header_end;
    while pos < table_at {
        let size = le_u32(plain, pos + 4);
        let payload = compress(&plain[pos + 8..pos + 8 + size]);
        out.extend_from_slice(&plain[pos..pos + 4]);
        out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        out.extend_from_slice(&payload);
        pos += 8 + size;
    }
    let new_table_at = out.len() as i64;
    out[50..58].copy_from_slice(&new_table_at.to_le_bytes());
    out.extend_from_slice(&compress(&plain[table_at..]));
    out
}

fn lz4(raw: &[u8]) -> Vec<u8> {
    let mut enc = lz4_flex::frame::FrameEncoder::new(Vec::new());
    enc.write_all(raw).unwrap();
    enc.finish().unwrap()
}

fn aedat4_seeds() {
    for n in [0, 1, 12] {
        let mut plain = Vec::new();
        write_aedat4(&mut plain, 346, 260, &events(n)).unwrap();
        save("aedat4", &format!("plain-{n}.aedat4"), &plain);
        save("aedat4", &format!("lz4-{n}.aedat4"), &recompress(&plain, 1, lz4));
        save(
            "aedat4",
            &format!("zstd-{n}.aedat4"),
            &recompress(&plain, 3, |raw| zstd::encode_all(raw, 3).unwrap()),
        );
    }
}

fn npy_seeds() {
    for n in [0, 1, 12] {
        let mut v1 = Vec::new();
        write_npy(&mut v1, &events(n)).unwrap();
        save("npy", &format!("v1-{n}.npy"), &v1);
        // version 2.0: the same dict behind a u32 header length
        let mut v2 = b"\x93NUMPY\x02\x00".to_vec();
        v2.extend_from_slice(&(u16::from_le_bytes([v1[8], v1[9]]) as u32).to_le_bytes());
        v2.extend_from_slice(&v1[10..]);
        save("npy", &format!("v2-{n}.npy"), &v2);
    }
}

fn anno_seeds() {
    save(
        "anno",
        "anno_t.txt",
        b"0.000 10 20 5 6\n0.002 11 20 5 6\n0.004\t12\t21\t5\t6\n",
    );
    save(
        "anno",
        "anno_t-comma.txt",
        b"0.0,150.5,80,12,12\n\n1e-3,151,80.9,12,12\n",
    );
    save("anno", "predictions.txt", b"10\t0\t4\t7\n11\t0\t4\t7\n");
    save("anno", "predictions-comma.txt", b"10.5,-2,4,7\n");
}

fn frame(body: &[u8]) -> Vec<u8> {
    let mut f = (body.len() as u32).to_le_bytes().to_vec();
    f.extend_from_slice(body);
    f
}

fn hello(json: &str) -> Vec<u8> {
    let mut b = vec![kind::HELLO];
    b.extend_from_slice(b"PPTR");
    b.extend_from_slice(&[1, 0, 0, 0]);
    b.extend_from_slice(json.as_bytes());
    frame(&b)
}

fn protocol_seeds() {
    // The product's side of a session, as the tracker server reads it.
    let first = BBox {
        x: 100.0,
        y: 80.0,
        w: 10.0,
        h: 10.0,
    };
    let ball: Vec<Event> = (0..8)
        .map(|i| Event {
            t_us: i * 100,
            x: 104 + (i % 3) as u16,
            y: 84 + (i % 4) as u16,
            on: true,
        })
        .collect();
    let mut requests = hello(
        r#"{"product":"pingpong","cameras":[{"id":0,"width":346,"height":260},{"id":1,"width":346,"height":260}],"window_us":2000}"#,
    );
    encode_window(&mut requests, kind::INIT, 0, 0, 800, Some(first), &ball);
    encode_window(&mut requests, kind::TRACK, 0, 800, 1600, Some(first), &ball);
    encode_window(&mut requests, kind::TRACK, 1, 800, 1600, None, &[]);
    requests.extend_from_slice(&frame(&[kind::BYE]));
    save("protocol", "requests.bin", &requests);
    // The tracker's side, as the product reads it.
    let mut replies = hello(r#"{"name":"centroid"}"#);
    replies.extend_from_slice(&frame(&[kind::INIT]));
    encode_answer(
        &mut replies,
        &Answer {
            bbox: Some(first),
            velocity_px_s: Some([120.0, -40.0]),
        },
    );
    encode_answer(
        &mut replies,
        &Answer {
            bbox: None,
            velocity_px_s: None,
        },
    );
    replies.extend_from_slice(&frame(b"\x7fno ball"));
    save("protocol", "replies.bin", &replies);
}

fn copy_seeds() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    for (target, dir, ext) in [
        ("config", "experiments/configs", "toml"),
        ("config", "experiments/configs/perception", "toml"),
        ("urdf", "robots", "urdf"),
    ] {
        for entry in std::fs::read_dir(root.join(dir)).expect("seed source dir") {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == ext) {
                save(
                    target,
                    &path.file_name().unwrap().to_string_lossy(),
                    &std::fs::read(&path).unwrap(),
                );
            }
        }
    }
    save(
        "config",
        "sets.toml",
        b"[perception.latency]\nmean_ms = 20\n[policy]\nname = \"planner\"\ntarget_xy = [0.1, 0.9]\n",
    );
    // The smallest arm the rig takes: one revolute joint and the bat.
    save("urdf", "one-joint.urdf", br#"<robot name="one">
  <link name="base_link"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <link name="bat"><inertial><mass value="0.17"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <collision><geometry><cylinder radius="0.076" length="0.012"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="bat"/><origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="3" effort="10"/></joint>
</robot>
"#);
}

/// The `inputs` target: a selector byte, then the input (see fuzz_targets/inputs.rs).
fn inputs_seeds() {
    use experiments::config::{Sources, load};
    use experiments::trial::Rig;
    use experiments::trial::{run_trial, trial_seed};
    let with = |which: u8, text: &[u8]| [&[which][..], text].concat();
    let states = br#"[{"id": 1, "pos_x": 0.1, "pos_y": 1.2, "pos_z": 0.3, "vel_x": -0.2, "vel_y": -5.0, "vel_z": 1.0, "w_vel_x": 10.0, "w_vel_y": 0.0, "w_vel_z": -3.0}]"#;
    save("inputs", "ball-states.json", &with(0, states));
    save(
        "inputs",
        "ball-state.txt",
        &with(0, b"0.1,1.2,0.3,-0.2,-5.0,1.0,10,0,-3"),
    );
    save(
        "inputs",
        "sets.txt",
        &with(
            1,
            b"perception.latency.mean_ms=40\npolicy.name=\"planner\"\nlauncher.source=\"rallies\"\n",
        ),
    );
    // one real journal line: a trial of the default rig, oracle perception
    let cfg = load(&Sources {
        perception: Some("oracle"),
        ..Default::default()
    })
    .expect("config");
    let rig = Rig::new(cfg).expect("rig");
    let line = experiments::records::encode(&run_trial(&rig, 0, trial_seed(1, 0), None));
    save("inputs", "journal.txt", &with(2, line.as_bytes()));
    save("inputs", "range.txt", &with(3, b"perception.latency.mean_ms=10:50:20"));
    save("inputs", "shard.txt", &with(3, b"1/3"));
    let spec = experiments::sweep::Spec {
        key: "perception.latency.mean_ms".into(),
        values: vec!["10".into(), "30".into()],
        policies: vec!["planner".into()],
        trials: 4,
        seed: 1,
    };
    let dir = std::env::temp_dir().join("pingpong-seeds-sweep");
    experiments::sweep::Store::create(&dir, &spec, spec.fingerprint("{}")).expect("manifest");
    save(
        "inputs",
        "sweep.json",
        &with(4, &std::fs::read(dir.join("sweep.json")).expect("manifest")),
    );
    let request = br#"{"current_position": [0.0, 0.5], "current_velocity": [0.2, 0.0], "current_acceleration": [0.0, 1.0], "target_position": [0.4, -0.2], "target_velocity": [1.0, 0.0], "max_velocity": [3, 3], "max_acceleration": [20, 20], "max_jerk": [400, 400], "minimum_duration": 0.6, "times": [0, 0.3]}"#;
    save("inputs", "trajectory.json", &with(5, request));
}

/// Latency traces: both formats, comments, a header, and what `format_trace` writes.
fn trace_seeds() {
    save("trace", "plain.csv", b"18000\n20500\n\n# a slow one\n94000\n");
    save("trace", "rows.csv", b"# from stare\nt_us,latency_us\n0,18000\n18000,21000.4\n");
    let runs: [(String, &[i64]); 2] = [("trial 0".into(), &[17_000, 25_000]), ("trial 1".into(), &[9])];
    save("trace", "written.csv", perception::latency::format_trace("seeds", runs).as_bytes());
}

fn main() {
    trace_seeds();
    aedat4_seeds();
    npy_seeds();
    anno_seeds();
    protocol_seeds();
    copy_seeds();
    inputs_seeds();
}
