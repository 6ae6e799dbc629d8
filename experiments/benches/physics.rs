//! `cargo bench -p experiments --bench physics`: simulation speed on one core, as multiples of
//! real time, with the ball-only rollout as the in-run baseline the others are compared to.
//!
//! Each figure is the median of 5 repetitions. The closed loop's scenes and pixel models
//! (`closed loop, cameras draw ...`) run interleaved, repetition by repetition, so that a drift
//! of the machine's speed moves them alike and their ratios hold.

use experiments::config::{self, Sources};
use experiments::trial::Rig;
use experiments::trial::{run_trial, trial_seed};
use nalgebra::Vector3;
use sim::arm::{Arm, ServoGains};
use sim::ball::BallState;
use std::time::Instant;

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// Simulated seconds per wall second of `f`, which simulates `sim_s` seconds.
fn speed(sim_s: f64, mut f: impl FnMut()) -> f64 {
    median(
        (0..5)
            .map(|_| {
                let t = Instant::now();
                f();
                sim_s / t.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

fn rig(preset: Option<&str>, sets: &[String]) -> Rig {
    Rig::new(
        config::load(&Sources {
            perception: preset,
            sets,
            ..Default::default()
        })
        .unwrap(),
    )
    .unwrap()
}

/// Trials 0..n of batch seed 1 on `rig`: their simulated seconds.
fn trials(rig: &Rig, n: usize) -> f64 {
    (0..n)
        .map(|i| std::hint::black_box(run_trial(rig, i, trial_seed(1, i as u64), None)).duration_s)
        .sum()
}

fn main() {
    let rig_o = rig(Some("oracle"), &[]);
    let dt = 1e-3;
    let steps = 5_000;
    let launch = BallState {
        p: Vector3::new(0.0, 1.4, 0.3),
        v: Vector3::new(0.0, -5.0, 1.0),
        w: Vector3::new(30.0, 0.0, 0.0),
    };

    let ball = speed(steps as f64 * dt, || {
        let mut s = launch;
        let mut c = Vec::new();
        for k in 0..steps {
            s = rig_o.world.advance_ball(&s, dt, k * 1000, None, &mut c);
            if s.p.z < -0.5 {
                s = launch;
            }
        }
        std::hint::black_box(s);
    });
    let physics = speed(steps as f64 * dt, || {
        let mut arm = Arm::new(&rig_o.arm, &rig_o.ready_q, ServoGains::default(), dt);
        let mut s = launch;
        let mut c = Vec::new();
        for k in 0..steps {
            let mut q = rig_o.ready_q.clone();
            q[0] += 0.2 * (k as f64 * dt * 6.0).sin();
            arm.set_targets(&q, &vec![0.0; q.len()]);
            s = rig_o.world.advance_ball(&s, dt, k * 1000, Some(&arm), &mut c);
            arm.step();
            if s.p.z < -0.5 {
                s = launch;
            }
        }
        std::hint::black_box(s);
    });
    let trial = |rig: &Rig| {
        let sim_s = trials(rig, 4);
        speed(sim_s, || {
            trials(rig, 4);
        })
    };
    let loop_oracle = trial(&rig_o);
    // The loop with event cameras on each scene and pixel model, 8 trials a repetition.
    let cases: Vec<(&str, Rig)> = [
        ("full scene, exact (default)", &[][..]),
        ("full scene, fast", &["camera.sensor.pixel_model=\"fast\""][..]),
        ("ball alone, exact", &["camera.scene=\"ball\""][..]),
        (
            "ball alone, fast",
            &["camera.scene=\"ball\"", "camera.sensor.pixel_model=\"fast\""][..],
        ),
    ]
    .into_iter()
    .map(|(name, sets)| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        (name, rig(None, &sets))
    })
    .collect();
    let sim_s: Vec<f64> = cases.iter().map(|(_, r)| trials(r, 8)).collect();
    let mut runs = vec![Vec::new(); cases.len()];
    for _ in 0..5 {
        for ((case, run), s) in cases.iter().zip(&mut runs).zip(&sim_s) {
            let t = Instant::now();
            trials(&case.1, 8);
            run.push(s / t.elapsed().as_secs_f64());
        }
    }
    let speeds: Vec<f64> = runs.into_iter().map(median).collect();
    println!("one core, multiples of real time (median of 5):");
    println!("  ball + table (baseline)              {ball:>10.0}x");
    println!(
        "  ball + table + arm physics           {physics:>10.0}x   ({:.4} of the baseline)",
        physics / ball
    );
    println!(
        "  closed loop, oracle perception       {loop_oracle:>10.1}x   ({:.5} of the baseline)",
        loop_oracle / ball
    );
    println!("closed loop with event cameras, trials 0-7 of batch seed 1, interleaved:");
    for ((name, _), v) in cases.iter().zip(&speeds) {
        println!(
            "  cameras draw the {name:<28} {v:>6.1}x   ({:.5} of the baseline, {:.2}x the default's)",
            v / ball,
            v / speeds[0]
        );
    }
}
