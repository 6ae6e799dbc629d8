//! Fig. 5c through `reproduce::run` on the paper scenario at the default 10 batches of 20 per
//! condition (paired launch seeds): the measured tracker speeds are the paper's, and the
//! findings' orders as they stand in this scenario.

use experiments::reproduce::{self, CONDITIONS, FINDINGS};
use experiments::stats::Z_ONE_SIDED_95;

#[test]
fn fig5c_at_ten_batches() {
    let rs = reproduce::run(None, None, &[], 10, 1, 2, false).unwrap();
    let table = reproduce::table(&rs);
    // the tracker's measured output rate, per cycle as summary.json reports it, is the
    // figure's: over ~8,000 cycles a condition the mean's SE is < 0.2 Hz (0.4 %) and the
    // std's < 2 %, so the preset tolerances (mean 2 %, std 10 %) test the loop, not the luck
    for (c, r) in CONDITIONS.iter().zip(&rs) {
        let (p, s) = (c.paper_speed, r.speed);
        assert!((s.mean - p.mean).abs() < 0.02 * p.mean, "{}: {s:?}\n{table}", c.preset);
        assert!((s.std - p.std).abs() < 0.10 * p.std, "{}: {s:?}\n{table}", c.preset);
        assert!(s.min >= p.min - 0.01 && s.max <= p.max + 0.01, "{}: {s:?}", c.preset);
        assert_eq!(r.trials, 200);
        assert_eq!(r.hits.per_batch.len(), 10);
        assert!(r.hits.total >= r.returns.total, "a legal return is a hit");
    }
    // the three findings' orders hold for legal returns, each significant at 5 % one-sided
    // (two-proportion z; paired seeds make this conservative)
    let get = |p: &str| rs.iter().find(|r| r.preset == p).unwrap();
    for f in &FINDINGS {
        let (a, b) = (get(f.low), get(f.high));
        let z = experiments::stats::two_proportion_z(a.returns.total, a.trials, b.returns.total, b.trials);
        assert!(z > Z_ONE_SIDED_95, "{}: legal returns z = {z:.2}\n{table}", f.what);
    }
    // hits as the paper counts them rise with the rate, significantly from 23.0 to 55.3 Hz;
    // the other two findings do not separate on hits in this scenario (docs/reproduction.md)
    let rate = FINDINGS[0].z(&rs).unwrap();
    assert!(rate > Z_ONE_SIDED_95, "hits 23.0 < 55.3 Hz: z = {rate:.2}\n{table}");
    // the calibrated condition: the paper's 7/20 lies inside the 20-trial prediction
    // interval at our 55.3 Hz hit rate
    assert!(get("mixformer-55hz").paper_inside(), "{table}");
}
