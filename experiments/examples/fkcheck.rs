use experiments::config::{self, Sources};
use experiments::rig::Rig;
fn main() {
    let cfg = config::load(&Sources::default()).unwrap();
    let rig = Rig::new(cfg).unwrap();
    for q in [[0.3, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.3, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.3, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.3, 0.5, 0.0], [0.0, 0.7, 1.97, 0.0, -1.09, 0.0]] {
        let arm = sim::arm::Arm::new(&rig.arm, &q, sim::arm::ServoGains::default(), 1e-3);
        let fk = rig.chain.fk(&q);
        println!("{q:?}: rapier {:.4?} chain {:.4?}", arm.bat().center.coords.as_slice(), fk.translation.vector.as_slice());
    }
}
