//! Asynchronous Tracking under STARE (Methods, "Asynchronous tracking", eqs. 33-36; Fig. 6a):
//! a slow base model runs STARE continuous sampling while a fast residual model, in parallel,
//! refines the latest published output with the newest events, `k` times per base cycle.
//!
//! The paper's residual updates the base model's features and reuses its head; no public code
//! exists. Here the residual is any [`Tracker`] called with `last = Some(latest output)` on the
//! events that output has not seen, which is the same contract at the level of boxes.

use std::time::{Duration, Instant};

use crate::stare::Sampling;
use crate::tracker::{Fault, Window};
use crate::{BBox, EventStream, Latency, LatencyModel, Tracker};

/// One published output: its stamp, its box and the sampling instant of its input.
#[derive(Clone, Copy, Debug)]
struct Published {
    t_out_us: i64,
    t_in_us: i64,
    b: BBox,
}

/// A tracker call on `phi_tau(t_us, w)`, timed only for a measured latency model; `None`
/// keeps `last`; a tracker's fault ends the run.
fn call(
    tracker: &mut dyn Tracker,
    stream: &EventStream,
    t_us: i64,
    w: i64,
    last: BBox,
    measure: bool,
) -> Result<(BBox, Duration), Fault> {
    let events = stream.window(t_us, w);
    let start = measure.then(Instant::now);
    let out = tracker.track(Window::new(t_us - w, t_us, events), Some(last))?;
    let took = start.map_or(Duration::ZERO, |s| s.elapsed());
    Ok((out.unwrap_or(last), took))
}

/// The output published last at or before `t_us` (the first is published at `t0`).
fn latest(outs: &[Published], t_us: i64) -> Published {
    let n = outs.partition_point(|o| o.t_out_us <= t_us);
    outs[n.saturating_sub(1)]
}

fn measures(latency: &Latency) -> bool {
    matches!(latency.model(), LatencyModel::Measured { .. })
}

/// Asynchronous STARE. Both models are initialised with `gt_first` on the template events
/// `[t0, t0 + W]` (as [`run_stare`](crate::runner::run_stare)); the
/// first base cycle starts when both inits have completed (`t0 + W + max(init costs)`), the
/// stamp of the result's first output, `gt_first`.
///
/// - Base: exactly [`run_stare`](crate::runner::run_stare): a cycle starting at `t` samples
///   `phi_tau(t, W)`, starts from the latest output, and publishes at `t + L_base`, where the
///   next cycle starts. Base cycles run while `t <= t_end_us`.
/// - Residual: during the cycle `[t, t + L_base]` it starts at `t_j = t + j * L_base / (k + 1)`
///   (j = 1..k, integer us) from the latest output published by `t_j` (the previous base
///   output, then its own refinements), on the events newer than that output's input and no
///   older than `W`: `[max(t_j - W, t_in + 1), t_j]`. Its output is stamped `t_j + L_res` and
///   dropped unless earlier than the base completion (the base output supersedes it). A run
///   whose start is `> t_end_us`, `<= t`, or before the residual's previous run completed (one
///   residual model, busy) is skipped. The base output at `t + L_base` is then the reference
///   for the next cycle's residual runs.
///
/// Every output uses only events up to its start. Stamps are strictly increasing: an output
/// stamped at the same microsecond as the previous one (possible only with zero latencies)
/// replaces it.
#[allow(clippy::too_many_arguments)]
pub fn run_stare_async(
    stream: &EventStream,
    base: &mut dyn Tracker,
    residual: &mut dyn Tracker,
    base_latency: &mut Latency,
    residual_latency: &mut Latency,
    k: usize,
    window_us: i64,
    gt_first: BBox,
    t0_us: i64,
    t_end_us: i64,
) -> Result<Vec<(i64, BBox)>, Fault> {
    let template = Window::new(t0_us, t0_us + window_us, stream.window(t0_us + window_us, window_us));
    base.init(gt_first, template)?;
    residual.init(gt_first, template)?;
    let (measure_base, measure_res) = (measures(base_latency), measures(residual_latency));
    let mut t = t0_us + window_us + base_latency.init_us().max(residual_latency.init_us());
    let mut outs = vec![Published {
        t_out_us: t,
        t_in_us: t0_us + window_us,
        b: gt_first,
    }];
    let publish = |outs: &mut Vec<Published>, o: Published| match outs.last() {
        Some(prev) if prev.t_out_us >= o.t_out_us => {
            debug_assert_eq!(prev.t_out_us, o.t_out_us, "outputs are published in time order");
            *outs.last_mut().unwrap() = o;
        }
        _ => outs.push(o),
    };
    let mut residual_free_us = i64::MIN;
    while t <= t_end_us {
        // eqs. 33-34: the base model on phi_tau(t, W), from the latest output
        let reference = latest(&outs, t).b;
        let (b_base, took) = call(base, stream, t, window_us, reference, measure_base)?;
        let t_base_out = t + base_latency.cycle_us(took);
        let span = t_base_out - t;
        for j in 1..=k as i64 {
            let t_j = t + j * span / (k as i64 + 1);
            if t_j <= t || t_j > t_end_us || t_j < residual_free_us {
                continue;
            }
            // eqs. 35-36: refine the latest output with the residual segment E_res
            let r = latest(&outs, t_j);
            let w_res = window_us.min(t_j - r.t_in_us - 1).max(0);
            let (b_res, took) = call(residual, stream, t_j, w_res, r.b, measure_res)?;
            let t_out = t_j + residual_latency.cycle_us(took);
            residual_free_us = t_out;
            if t_out < t_base_out {
                publish(
                    &mut outs,
                    Published {
                        t_out_us: t_out,
                        t_in_us: t_j,
                        b: b_res,
                    },
                );
            }
        }
        publish(
            &mut outs,
            Published {
                t_out_us: t_base_out,
                t_in_us: t,
                b: b_base,
            },
        );
        t = Sampling::Continuous.next_start(t, t_base_out, 1);
    }
    Ok(outs.into_iter().map(|o| (o.t_out_us, o.b)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::CentroidTracker;
    use crate::metrics::{align, score_sequence, to_row};
    use crate::runner::run_stare;
    use crate::{CentroidConfig, SensorSize};

    use crate::synthetic::{blob_gt_500hz, blob_stream, row_box};

    const DURATION_US: i64 = 2_000_000;
    const WINDOW_US: i64 = 20_000;
    const BASE_US: i64 = 60_000;
    const RES_US: i64 = 2_000;

    fn auc(outs: &[(i64, BBox)]) -> f32 {
        let (times, gt) = blob_gt_500hz(DURATION_US);
        let pred: Vec<[f64; 4]> = align(&times, outs).iter().map(to_row).collect();
        score_sequence(&gt, &pred).unwrap().auc
    }

    fn fixed(latency_us: i64) -> Latency {
        Latency::new(LatencyModel::Fixed { latency_us }, 0, 0)
    }

    use crate::synthetic::WindowRecorder as Spy;

    // The runs below pass t0 = -W: the template is [-W, 0] and, with zero init costs, the
    // first base cycle starts at 0, which the schedules count from.

    #[test]
    fn async_beats_the_base_alone_with_four_times_the_outputs() {
        let stream = blob_stream(1, DURATION_US);
        let (_, gt) = blob_gt_500hz(DURATION_US);
        let first = row_box(gt[0]);

        let mut alone = CentroidTracker::new(SensorSize::DAVIS346, CentroidConfig::default());
        let base_only = run_stare(
            &stream,
            &mut alone,
            &mut fixed(BASE_US),
            WINDOW_US,
            first,
            -WINDOW_US,
            DURATION_US,
        )
        .unwrap();

        let (mut base, mut res) = (Spy::default(), Spy::default());
        let outs = run_stare_async(
            &stream,
            &mut base,
            &mut res,
            &mut fixed(BASE_US),
            &mut fixed(RES_US),
            3,
            WINDOW_US,
            first,
            -WINDOW_US,
            DURATION_US,
        )
        .unwrap();

        // schedule: base cycles start at 0, 60, ..., 1980 ms (34) and publish at +60 ms; the
        // residual starts at +15, +30, +45 ms and publishes 2 ms later, except the last
        // cycle's +30 and +45 (2010, 2025 ms > t_end): 34 + 33 * 3 + 1 = 134 outputs + init
        let mut want = vec![0i64];
        for c in 0..34i64 {
            let t = c * BASE_US;
            want.extend(
                (1..=3)
                    .map(|j| t + j * 15_000)
                    .filter(|&s| s <= DURATION_US)
                    .map(|s| s + RES_US),
            );
            want.push(t + BASE_US);
        }
        let stamps: Vec<i64> = outs.iter().map(|o| o.0).collect();
        assert_eq!(stamps, want);
        assert!(stamps.windows(2).all(|p| p[0] < p[1]), "strictly increasing");
        assert_eq!(base_only.len(), 1 + 34);
        // 4x as frequent: 134 vs 34 outputs over the same 2 s (the last cycle lacks 2 residuals)
        let ratio = (outs.len() - 1) as f64 / (base_only.len() - 1) as f64;
        assert!((ratio - 4.0).abs() <= 2.0 / 34.0 + 1e-12, "ratio {ratio}");

        // the base outputs are exactly those of the base alone under STARE
        let base_outs: Vec<(i64, BBox)> = outs.iter().filter(|o| o.0 % BASE_US == 0).copied().collect();
        assert_eq!(base_outs, base_only);

        // causality: every call saw only events up to its start (stamp - latency), the base
        // within [start - W, start], the residual within [start - W, start] and after the
        // input of the output it refined
        assert_eq!(base.seen.len(), 34);
        for (i, seen) in base.seen.iter().enumerate() {
            let start = i as i64 * BASE_US;
            // the cycle at 0 may see nothing: its window [-20 ms, 0] holds only events at 0
            let Some((lo, hi)) = *seen else {
                assert_eq!(i, 0, "events in every base window after the first");
                continue;
            };
            assert!(
                hi <= start && lo >= start - WINDOW_US,
                "base {i} at {start}: {lo}..={hi}"
            );
        }
        let res_starts: Vec<i64> = stamps
            .iter()
            .filter(|s| *s % BASE_US != 0)
            .map(|s| s - RES_US)
            .collect();
        assert_eq!(res.seen.len(), res_starts.len());
        for (seen, &start) in res.seen.iter().zip(&res_starts) {
            let (lo, hi) = seen.expect("events in every residual window");
            // j = 1 refines the base output of input start - 75 ms: the full 20 ms window;
            // j = 2, 3 refine the residual output of input start - 15 ms: 15 ms of events
            let j = (start % BASE_US) / 15_000;
            let w = if j == 1 { WINDOW_US } else { 15_000 - 1 };
            assert!(hi <= start && lo >= start - w, "residual at {start}: {lo}..={hi}");
        }

        // accuracy: at 100 px/s the base alone is 60 ms stale on arrival and held 60 ms
        // (6-12 px on an 8 px box: little overlap); the residual outputs are 2 ms stale plus
        // half their window, held 15 ms (1-3 px: IoU ~0.5-0.8).
        // Measured over seeds 1-8: base alone 3.46-3.63, async 46.76-48.07 (seed 1: 3.46, 47.56)
        let (a_base, a_async) = (auc(&base_only), auc(&outs));
        eprintln!("AUC base alone {a_base:.2}, async {a_async:.2}");
        assert!(a_base < 10.0 && a_async > 40.0, "async {a_async} vs base {a_base}");
        assert!(a_async > a_base + 30.0, "async {a_async} vs base {a_base}");
    }

    #[test]
    fn busy_and_late_residual_runs_are_skipped_or_dropped() {
        let stream = blob_stream(2, DURATION_US);
        let first = BBox::from_center(233.0, 130.0, 8.0, 8.0);
        let (mut base, mut res) = (Spy::default(), Spy::default());
        // residual 20 ms: the run at +15 publishes at +35; +30 is busy (skipped); +45 would
        // publish at +65, after the base at +60 (run, dropped)
        let outs = run_stare_async(
            &stream,
            &mut base,
            &mut res,
            &mut fixed(60_000),
            &mut fixed(20_000),
            3,
            10_000,
            first,
            -10_000,
            200_000,
        )
        .unwrap();
        let stamps: Vec<i64> = outs.iter().map(|o| o.0).collect();
        // cycles at 0, 60, 120, 180 ms
        assert_eq!(
            stamps,
            vec![0, 35_000, 60_000, 95_000, 120_000, 155_000, 180_000, 215_000, 240_000]
        );
        // residual runs at 15, 45, 75, 105, 135, 165, 195 ms (the run at 225 is past the end)
        assert_eq!(res.seen.len(), 7);
        // k = 0 is the base alone
        let outs0 = run_stare_async(
            &stream,
            &mut Spy::default(),
            &mut Spy::default(),
            &mut fixed(60_000),
            &mut fixed(2_000),
            0,
            10_000,
            first,
            -10_000,
            200_000,
        )
        .unwrap();
        let alone = run_stare(
            &stream,
            &mut CentroidTracker::new(SensorSize::DAVIS346, CentroidConfig::default()),
            &mut fixed(60_000),
            10_000,
            first,
            -10_000,
            200_000,
        )
        .unwrap();
        assert_eq!(outs0, alone);
    }

    #[test]
    fn zero_latency_outputs_stay_strictly_increasing() {
        let stream = blob_stream(3, DURATION_US);
        let first = BBox::from_center(233.0, 130.0, 8.0, 8.0);
        let outs = run_stare_async(
            &stream,
            &mut Spy::default(),
            &mut Spy::default(),
            &mut fixed(0),
            &mut fixed(0),
            3,
            5_000,
            first,
            -5_000,
            20,
        )
        .unwrap();
        // base cycles every 1 us (the minimum period), no residual slot fits in a zero span;
        // the first base output at 0 replaces the init output's slot
        assert!(
            outs.windows(2).all(|p| p[0].0 < p[1].0),
            "{:?}",
            outs.iter().map(|o| o.0).collect::<Vec<_>>()
        );
        assert_eq!(outs.len(), 21);
    }
}
