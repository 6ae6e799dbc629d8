//! Fig. 5c's findings, through `reproduce::run` on the paper scenario (5 batches of 20 per
//! condition, paired launch seeds).

use experiments::reproduce;

#[test]
fn the_papers_three_findings_hold() {
    let rs = reproduce::run(None, None, &[], 5, 1, 2, false).unwrap();
    let get = |p: &str| rs.iter().find(|r| r.preset == p).unwrap();
    let rate = |p: &str| get(p).returns as f64 / get(p).trials as f64;
    // the simulated perception rates are the conditions' (within 3 %)
    for (p, hz) in [
        ("mixformer-23hz", 23.0),
        ("mixformer-40hz", 40.0),
        ("mixformer-55hz", 55.3),
        ("keeptrack-33hz", 33.2),
    ] {
        assert!((get(p).rate_hz - hz).abs() < 0.03 * hz, "{p}: {} Hz", get(p).rate_hz);
    }
    // 1. success rises with tracker rate (23 Hz vs 55.3 Hz: non-overlapping Wilson intervals)
    assert!(
        get("mixformer-23hz").ci95.1 < get("mixformer-55hz").ci95.0,
        "{}",
        reproduce::table(&rs)
    );
    assert!(
        rate("mixformer-23hz") < rate("mixformer-40hz") && rate("mixformer-40hz") <= rate("mixformer-55hz"),
        "{}",
        reproduce::table(&rs)
    );
    // 2. continuous sampling beats 40 Hz frames at a similar rate
    assert!(
        rate("mixformer-frames-40hz") < rate("mixformer-40hz"),
        "{}",
        reproduce::table(&rs)
    );
    // 3. the slower tracker loses to the fast one
    assert!(
        rate("keeptrack-33hz") < rate("mixformer-55hz"),
        "{}",
        reproduce::table(&rs)
    );
}
