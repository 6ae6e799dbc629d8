use experiments::config::{self, Sources};
use experiments::rig::Rig;
use nalgebra::Vector3;
fn main() {
    let n = Vector3::new(0.0, 0.94, 0.33).normalize();
    let seeds: Vec<String> = std::env::var("SEEDS").map(|s| s.split(';').map(String::from).collect()).unwrap_or_else(|_| ["[0,0.5,1.5,0,-1.0,0]", "[0,0.3,1.0,1.57,1.2,0]", "[0,0.3,1.0,-1.57,1.2,0]", "[0,0.8,1.8,0,-1.5,0]", "[0,-0.2,1.5,0,1.0,1.57]", "[0,0.2,1.4,0,0,0]", "[0,0.1,0.2,0,1.2,0]", "[0,-0.3,1.2,0,0.8,0]", "[0,0.6,0.6,0,0.4,0]", "[0,-0.6,2.0,0,0.2,0]"].iter().map(|s| s.to_string()).collect());
    let mut best = vec![];
    for by in [-1.7, -1.8, -1.9, -2.0, -2.1] {
        for bz in [-0.6, -0.45, -0.3, -0.15, 0.0, 0.15, 0.3, 0.45, 0.6] {
            for yaw in [90.0] {
                for seed in &seeds {
                    let mut sets = vec![format!("arm.base_xyz=[0,{by},{bz}]"), format!("arm.q_seed={seed}"), format!("arm.base_yaw_deg={yaw}")];
                    if let Ok(u) = std::env::var("URDF") { sets.push(format!("arm.urdf=\"{u}\"")); }
                    if let Ok(b) = std::env::var("BX") { sets[0] = format!("arm.base_xyz=[{b},{by},{bz}]"); }
                    let Ok(cfg) = config::load(&Sources { sets: &sets, ..Default::default() }) else { continue };
                    let Ok(rig) = Rig::new(cfg) else { continue };
                    let mut worst = f64::INFINITY;
                    for p in [Vector3::new(0.0, -1.5, 0.25), Vector3::new(0.25, -1.5, 0.15), Vector3::new(-0.25, -1.5, 0.35), Vector3::new(0.25, -1.5, 0.35), Vector3::new(-0.25, -1.5, 0.15)] {
                        let bat_p = p - 0.026 * n;
                        match control::ik::solve_pose(&rig.chain, &rig.limits, &rig.ready_q, &rig.ready_q, &bat_p, &n) {
                            Ok(q) => worst = worst.min(control::ik::max_speed(&rig.chain, &rig.limits, &q, &n)),
                            Err(_) => worst = 0.0,
                        }
                    }
                    best.push((worst, by, bz, seed));
                }
            }
        }
    }
    best.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
    for b in best.iter().take(8) { println!("{b:?}"); }
}
