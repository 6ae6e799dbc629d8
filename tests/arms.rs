//! The shipped arms: rapier's multibody (built by rapier3d-urdf) and the controller's own URDF
//! chain must place the bat identically, and both arms must load and play.

use experiments::config::{self, Sources};
use experiments::trial::Rig;
use nalgebra::Vector3;
use sim::arm::{Arm, ServoGains};

fn rig(sets: &[&str], file: Option<(&str, &str)>) -> Rig {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Rig::new(
        config::load(&Sources {
            sets: &sets,
            file,
            ..Default::default()
        })
        .unwrap(),
    )
    .unwrap()
}

fn iiwa() -> Rig {
    rig(
        &[],
        Some(("iiwa14.toml", include_str!("../experiments/configs/iiwa14.toml"))),
    )
}

#[test]
fn rapier_and_the_urdf_chain_agree_on_the_bat_pose() {
    for rig in [rig(&[], None), iiwa()] {
        let n = rig.chain.dof();
        for k in 0..8 {
            // deterministic joint vectors spread over 60 % of each range
            let q: Vec<f64> = (0..n)
                .map(|i| {
                    let (lo, hi) = (rig.limits.lower[i], rig.limits.upper[i]);
                    let u = ((k * 7 + i * 3) % 11) as f64 / 10.0;
                    0.5 * (lo + hi) + 0.6 * (u - 0.5) * (hi - lo)
                })
                .collect();
            let arm = Arm::new(&rig.arm, &q, ServoGains::default(), 1e-3);
            let fk = rig.chain.fk(&q);
            let bat = arm.bat();
            // rapier holds poses in f32: ~1e-7 relative over ~2 m
            assert!((bat.center.coords - fk.translation.vector).norm() < 2e-6, "{q:?}");
            assert!((bat.normal - fk.rotation * Vector3::z()).norm() < 2e-6, "{q:?}");
        }
    }
}

#[test]
fn rapier_and_the_urdf_chain_agree_on_gravity_torques() {
    // the chain's link bodies (placed by its own kinematics) against the simulator's (placed
    // by rapier's multibody), the same URDF inertials, f32 on rapier's side
    for rig in [rig(&[], None), iiwa()] {
        let n = rig.chain.dof();
        let effort: Vec<f64> = rig.arm.joints.iter().map(|j| j.effort).collect();
        for k in 0..8 {
            let q: Vec<f64> = (0..n)
                .map(|i| 0.5 * (rig.limits.lower[i] + rig.limits.upper[i]) + 0.3 * ((k * 5 + i) as f64).sin())
                .collect();
            let arm = Arm::new(&rig.arm, &q, ServoGains::default(), 1e-3);
            let (_, tau) = rig.chain.mass_properties(&q);
            for (i, (a, b)) in tau.iter().zip(arm.gravity_torques()).enumerate() {
                assert!(
                    (a + b).abs() < 1e-4 * (1.0 + b.abs()),
                    "joint {i} at {q:?}: chain {a}, rapier holding torque {b}"
                );
            }
        }
        let acc = rig.chain.torque_limited_acceleration(&rig.ready_q, &effort);
        println!(
            "{}: torque-limited accelerations at the ready pose {acc:.1?} rad/s^2",
            rig.arm.file
        );
    }
}

#[test]
fn the_7_dof_arm_plays() {
    let rig = iiwa();
    assert_eq!(rig.chain.dof(), 7);
    let recs = experiments::batch::run(&rig, 8, 5, 2, false);
    assert!(
        recs.iter().filter(|r| r.outcome.touched_bat()).count() >= 4,
        "{:?}",
        recs.iter().map(|r| r.outcome).collect::<Vec<_>>()
    );
}

#[test]
fn unknown_builtin_arms_are_named() {
    let sets = vec!["arm.urdf=ur5".to_string()];
    let e = match Rig::new(
        config::load(&Sources {
            sets: &sets,
            ..Default::default()
        })
        .unwrap(),
    ) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("accepted an unknown arm"),
    };
    assert!(e.contains("ur5") && e.contains("rm65") && e.contains("iiwa14"), "{e}");
}
