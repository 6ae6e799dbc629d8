//! Fig. 5c through `reproduce::run` as `pingpong reproduce` runs it: the paper scenario (the
//! rig of Fig. 5a), 10 batches of 20 per condition on paired launch seeds.

use experiments::reproduce::{self, CONDITIONS, FINDINGS};
use experiments::stats::Z_ONE_SIDED_95;

#[test]
fn fig5c_at_ten_batches() {
    let rs = reproduce::run("paper", None, None, &[], 10, 1, 2, false).unwrap();
    let table = reproduce::table(&rs);
    // the tracker's measured output rate, per cycle as summary.json reports it, is the
    // figure's: over ~8,000 cycles a condition the mean's SE is < 0.2 Hz (0.4 %) and the
    // std's < 2 %, so the preset tolerances (mean 2 %, std 10 %) test the loop, not the luck
    for (c, r) in CONDITIONS.iter().zip(&rs) {
        let (p, s) = (c.paper_speed, r.speed);
        assert!((s.mean - p.mean).abs() < 0.02 * p.mean, "{}: {s:?}\n{table}", c.preset);
        assert!((s.std - p.std).abs() < 0.10 * p.std, "{}: {s:?}\n{table}", c.preset);
        assert!(s.min >= p.min - 0.01 && s.max <= p.max + 0.01, "{}: {s:?}", c.preset);
        assert_eq!((r.trials, r.hits.per_batch.len()), (200, 10));
        assert!(r.hits.total >= r.returns.total, "a legal return is a hit");
        // the goal: every paper count inside the 95 % prediction interval of a
        // 20-trial batch at our rate, with the 55.3 Hz aim height the only tuning
        assert!(
            r.paper_inside(),
            "{}: paper {} outside\n{table}",
            c.preset,
            c.paper_hits
        );
    }
    // the paper's three findings, each significant at 5 % one-sided on hits (McNemar on the
    // paired trials)
    for f in &FINDINGS {
        let z = f.z(&rs).unwrap();
        assert!(z > Z_ONE_SIDED_95, "{}: z = {z:.2}\n{table}", f.what);
    }
}
