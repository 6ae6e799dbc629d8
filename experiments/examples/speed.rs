use experiments::config::{self, Sources};
use experiments::rig::Rig;
use nalgebra::Vector3;
fn main() {
    let sets: Vec<String> = std::env::args().skip(1).collect();
    let cfg = config::load(&Sources { sets: &sets, ..Default::default() }).unwrap();
    let rig = match Rig::new(cfg) { Ok(r) => r, Err(e) => { println!("{e}"); return; } };
    let n = Vector3::new(0.0, 0.94, 0.33).normalize();
    for p in [Vector3::new(0.0, -1.5, 0.25), Vector3::new(0.2, -1.5, 0.2), Vector3::new(-0.2, -1.5, 0.3)] {
        let bat_p = p - 0.026 * n;
        let q = control::ik::solve_pose(&rig.chain, &rig.limits, &rig.ready_q, &rig.ready_q, &bat_p, &n).unwrap_or_else(|(q, _)| q);
        let s = control::ik::max_speed(&rig.chain, &rig.limits, &q, &n);
        println!("p={:?} q={:.2?} s_max={:.2}", p.as_slice(), q, s);
    }
}
