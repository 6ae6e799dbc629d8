use experiments::config::{self, Sources};
use experiments::rig::Rig;
use nalgebra::Vector3;
use rand::SeedableRng;
fn main() {
    let sets: Vec<String> = std::env::args().skip(1).collect();
    let cfg = config::load(&Sources { sets: &sets, ..Default::default() }).unwrap();
    let rig = match Rig::new(cfg) { Ok(r) => r, Err(e) => { println!("{e}"); return; } };
    println!("ready_q {:?}", rig.ready_q);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let (mut ok, mut n) = (0, 0);
    let y_hit = rig.cfg.policy.planner.hit_plane_y;
    for _ in 0..200 {
        let l = rig.cfg.launcher.sample(&rig.world, &mut rng);
        let mut s = l.state; let mut c = vec![]; let mut t = 0i64;
        loop { let n2 = rig.world.advance_ball(&s, 1e-3, t, None, &mut c); if n2.p.y <= y_hit || t > 2_000_000 { s = n2; break; } s = n2; t += 1000; }
        let target = Vector3::new(0.0, 0.75, 0.02);
        let v_out = control::ballistics::aim(&s.p, &target, 0.55, None).unwrap();
        let nrm = (v_out - s.v).normalize();
        n += 1;
        match control::ik::solve_pose(&rig.chain, &rig.limits, &rig.ready_q, &rig.ready_q, &s.p, &nrm) {
            Ok(_) => ok += 1,
            Err((_, e)) => if n < 10 { println!("miss p={:.2?} n={:.2?} err={:.3} {:.2}", s.p.as_slice(), nrm.as_slice(), e.position_error_m, e.normal_error_rad) },
        }
    }
    println!("reachable {ok}/{n}");
}
