use experiments::config::{self, Sources};
use experiments::rig::Rig;
use std::time::Instant;
fn main() {
    let cfg = config::load(&Sources::default()).unwrap();
    let rig = Rig::new(cfg).unwrap();
    let mut arm = sim::arm::Arm::new(&rig.arm, &rig.ready_q, sim::arm::ServoGains::default(), 1e-3);
    let n = 5000;
    let t0 = Instant::now();
    for k in 0..n {
        let mut q = rig.ready_q.clone();
        q[0] += 0.2 * (k as f64 * 1e-3).sin();
        arm.set_targets(&q, &[0.0; 6]);
        arm.step();
    }
    let dt = t0.elapsed().as_secs_f64();
    println!("arm step: {:.1} us/step, {:.1}x real time", dt / n as f64 * 1e6, n as f64 * 1e-3 / dt);
    let mut ball = sim::ball::BallState { p: nalgebra::Vector3::new(0.0, 1.4, 0.3), v: nalgebra::Vector3::new(0.0, -5.0, 1.0), w: nalgebra::Vector3::zeros() };
    let mut c = vec![];
    let t0 = Instant::now();
    for k in 0..n { ball = rig.world.advance_ball(&ball, 1e-3, k * 1000, Some(&arm), &mut c); if ball.p.z < -0.5 { ball.p = nalgebra::Vector3::new(0.0, 1.4, 0.3); ball.v = nalgebra::Vector3::new(0.0, -5.0, 1.0);} }
    let dt = t0.elapsed().as_secs_f64();
    println!("ball step with bat cast: {:.2} us/step", dt / n as f64 * 1e6);
}
