//! The three evaluation loops over a recorded (or simulated) event stream: STARE continuous
//! sampling, frame-based latency-ignored and frame-based latency-aware (Methods, eqs. 12-22;
//! Supplementary Note 5, Algo. 1).
//!
//! One loop per mode, one clock (integer microseconds). The tracker is initialised with the
//! first GT box on the template events `[t0, t0 + W]` (under STARE the first cycle starts when
//! the template ends and the init completes, as in the official loop); the first stored output
//! is that box.
//! A tracker returning `None` keeps the last box (the official loop always emits a box). The
//! wall clock is read only when the latency model is `Measured`, and then only around the
//! tracker call itself. A tracker's fault ends the run: the loops return it instead of boxes.

use std::time::{Duration, Instant};

use crate::stare::Sampling;
use crate::tracker::{Fault, Window};
use crate::{BBox, EventStream, Latency, LatencyModel, Tracker};

/// One tracking step: the window ending at `t_us`, timed only for a measured latency model.
fn step(
    stream: &EventStream,
    tracker: &mut dyn Tracker,
    measure: bool,
    t_us: i64,
    window_us: i64,
    last: BBox,
) -> Result<(BBox, Duration), Fault> {
    let events = stream.window(t_us, window_us); // phi_tau, eqs. 3-5
    let start = measure.then(Instant::now);
    let out = tracker.track(Window::new(t_us - window_us, t_us, events), Some(last))?;
    let took = start.map_or(Duration::ZERO, |s| s.elapsed());
    Ok((out.unwrap_or(last), took))
}

fn init(
    stream: &EventStream,
    tracker: &mut dyn Tracker,
    window_us: i64,
    gt_first: BBox,
    t0_us: i64,
) -> Result<(), Fault> {
    tracker.init(
        gt_first,
        Window::new(t0_us, t0_us + window_us, stream.window(t0_us + window_us, window_us)),
    )
}

fn measures(latency: &Latency) -> bool {
    matches!(latency.model(), LatencyModel::Measured { .. })
}

/// STARE (eqs. 20-22), scheduled as the official loop (ispc-lab/STARE,
/// `pytracking/evaluation/tracker.py`): the template is `[t0, t0 + W]` (the official `[0, W]`
/// when `t0` is the stream's start), the init completes at `t0 + W + init_us` and the first
/// cycle starts then; each
/// cycle samples `phi_tau(t, W)` at its start `t`, and its output is stamped `t + latency`;
/// the next cycle starts at that stamp (at least 1 us later, for a zero-latency oracle). Runs
/// while the start time is `<= t_end_us`. The result starts with the init output
/// `(t0 + W + init_us, gt_first)` (the matching counts it at 0 anyway); stamps are strictly
/// increasing when every latency is >= 1 us.
pub fn run_stare(
    stream: &EventStream,
    tracker: &mut dyn Tracker,
    latency: &mut Latency,
    window_us: i64,
    gt_first: BBox,
    t0_us: i64,
    t_end_us: i64,
) -> Result<Vec<(i64, BBox)>, Fault> {
    init(stream, tracker, window_us, gt_first, t0_us)?;
    let measure = measures(latency);
    let mut t = t0_us + window_us + latency.init_us();
    let mut out = vec![(t, gt_first)];
    let mut last = gt_first;
    while t <= t_end_us {
        let (b, took) = step(stream, tracker, measure, t, window_us, last)?;
        let t_out = t + latency.cycle_us(took);
        out.push((t_out, b));
        last = b;
        t = Sampling::Continuous.next_start(t, t_out, 1);
    }
    Ok(out)
}

/// The frame period (us) of `fps`, rounded to the microsecond.
pub fn frame_period_us(fps: f64) -> i64 {
    assert!(fps.is_finite() && fps > 0.0, "fps must be finite and > 0, got {fps}");
    (1e6 / fps).round() as i64
}

/// Frame-based latency-ignored (eqs. 12-16): frame k ends at `t_k = t0 + k * period` with
/// `t0 = gt_times_s[0] * 1e6`, holds the events `[t_k - W, t_k]`, and every frame is processed
/// in order, each step receiving the previous frame's box. One box per GT row: box 0 is the
/// init box, box k is frame k's output, scored against GT row k (so `gt_times_s` is the GT at
/// the frame rate, e.g. every 25th 500 Hz row at 20 fps).
pub fn run_frames_latency_ignored(
    stream: &EventStream,
    tracker: &mut dyn Tracker,
    window_us: i64,
    fps: f64,
    gt_first: BBox,
    gt_times_s: &[f64],
) -> Result<Vec<BBox>, Fault> {
    let Some(&t0_s) = gt_times_s.first() else {
        return Ok(Vec::new());
    };
    let t0_us = (t0_s * 1e6).round() as i64;
    let period = frame_period_us(fps);
    init(stream, tracker, window_us, gt_first, t0_us)?;
    let mut out = vec![gt_first];
    let mut last = gt_first;
    for k in 1..gt_times_s.len() as i64 {
        let (b, _) = step(stream, tracker, false, t0_us + k * period, window_us, last)?;
        out.push(b);
        last = b;
    }
    Ok(out)
}

/// Frame-based latency-aware (eqs. 17-19, Fig. 9): frames at `t0 + k * period`; the first frame
/// taken is the first one at or after the init completes (and after `t0`), each output is
/// stamped with its completion time `t_k + latency`, frames that arrive while the model is busy
/// are skipped, and the next frame taken is the first at or after completion. Runs while the
/// frame time is `<= t_end_us`; the result starts with `(t0_us, gt_first)`.
#[allow(clippy::too_many_arguments)]
pub fn run_frames_latency_aware(
    stream: &EventStream,
    tracker: &mut dyn Tracker,
    latency: &mut Latency,
    window_us: i64,
    fps: f64,
    gt_first: BBox,
    t0_us: i64,
    t_end_us: i64,
) -> Result<Vec<(i64, BBox)>, Fault> {
    let frames = Sampling::Frames {
        period_us: frame_period_us(fps),
    };
    init(stream, tracker, window_us, gt_first, t0_us)?;
    let measure = measures(latency);
    let mut out = vec![(t0_us, gt_first)];
    let mut last = gt_first;
    // frame instants relative to t0
    let mut t = t0_us + frames.next_start(0, latency.init_us(), 1);
    while t <= t_end_us {
        let (b, took) = step(stream, tracker, measure, t, window_us, last)?;
        let t_out = t + latency.cycle_us(took);
        out.push((t_out, b));
        last = b;
        t = t0_us + frames.next_start(t - t0_us, t_out - t0_us, 1);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::CentroidTracker;
    use crate::metrics::{align, score_sequence, to_row};
    use crate::{CentroidConfig, SensorSize};

    use crate::synthetic::{blob_gt_500hz, blob_stream, row_box};

    const DURATION_US: i64 = 2_000_000;

    fn stare_auc(stream: &EventStream, latency_us: i64) -> f32 {
        let (times, gt) = blob_gt_500hz(DURATION_US);
        let mut lat = Latency::new(LatencyModel::Fixed { latency_us }, 0, 0);
        let mut tr = CentroidTracker::new(SensorSize::DAVIS346, CentroidConfig::default());
        let outs = run_stare(stream, &mut tr, &mut lat, 20_000, row_box(gt[0]), 0, DURATION_US).unwrap();
        let pred: Vec<[f64; 4]> = align(&times, &outs).iter().map(to_row).collect();
        score_sequence(&gt, &pred).unwrap().auc
    }

    #[test]
    fn stare_auc_falls_as_latency_grows_and_frames_hide_it() {
        let stream = blob_stream(1, DURATION_US);
        let aucs: Vec<f32> = [5_000, 50_000, 200_000]
            .iter()
            .map(|&l| stare_auc(&stream, l))
            .collect();
        // at 100 px/s a stale output is off by 0.1 px per ms of latency: 0.5-1 px at 5 ms
        // (IoU ~0.8 on 8 px boxes), 5-10 px at 50 ms (little overlap), at 200 ms the blob is
        // 20 px away when the next cycle starts: beyond the 8 px search margin, lost.
        // Measured over seeds 1-6: [60.1-61.8, 5.9-6.4, 1.60]
        assert!(aucs[0] > 55.0, "{aucs:?}");
        assert!(aucs[0] > aucs[1] + 40.0 && aucs[1] > aucs[2], "{aucs:?}");

        // latency-ignored at 20 fps with the 50 ms tracker: each frame is scored against its
        // own GT row, as if the output were instantaneous; every frame moves the blob 5 px,
        // within the search margin
        let (times, gt) = blob_gt_500hz(DURATION_US);
        let (t20, g20): (Vec<f64>, Vec<[i64; 4]>) = times.iter().zip(&gt).step_by(25).map(|(t, g)| (*t, *g)).unzip();
        let mut tr = CentroidTracker::new(SensorSize::DAVIS346, CentroidConfig::default());
        let boxes = run_frames_latency_ignored(&stream, &mut tr, 20_000, 20.0, row_box(gt[0]), &t20).unwrap();
        assert_eq!(boxes.len(), t20.len());
        let pred: Vec<[f64; 4]> = boxes.iter().map(to_row).collect();
        let ignored = score_sequence(&g20, &pred).unwrap().auc;
        // measured over seeds 1-6: 69.3-73.1
        assert!(
            ignored > aucs[1] + 40.0,
            "latency-ignored {ignored} vs STARE at 50 ms {}",
            aucs[1]
        );

        // latency-aware frames at 20 fps with 50 ms latency: every other frame, outputs 50 ms
        // stale on arrival -> no better than STARE at the same latency
        let mut lat = Latency::new(LatencyModel::Fixed { latency_us: 50_000 }, 0, 0);
        let mut tr = CentroidTracker::new(SensorSize::DAVIS346, CentroidConfig::default());
        let outs =
            run_frames_latency_aware(&stream, &mut tr, &mut lat, 20_000, 20.0, row_box(gt[0]), 0, DURATION_US).unwrap();
        let pred: Vec<[f64; 4]> = align(&times, &outs).iter().map(to_row).collect();
        let aware = score_sequence(&gt, &pred).unwrap().auc;
        assert!(
            aware <= aucs[1] + 1.0 && aware < ignored,
            "aware {aware}, stare {}, ignored {ignored}",
            aucs[1]
        );
    }

    use crate::synthetic::WindowRecorder as Spy;

    #[test]
    fn stare_schedule_is_continuous_and_causal() {
        let stream = blob_stream(2, DURATION_US);
        let (w, init_us, lat_us) = (8_000, 26_000, 15_000);
        let mut lat = Latency::new(LatencyModel::Fixed { latency_us: lat_us }, init_us, 0);
        let mut spy = Spy::default();
        let first = BBox::from_center(233.0, 130.0, 8.0, 8.0);
        let outs = run_stare(&stream, &mut spy, &mut lat, w, first, 0, 500_000).unwrap();
        // template [0, 8 ms], init done at 8 + 26 = 34 ms (the init output's stamp), where the
        // first cycle starts -> 49 ms, then every 15 ms: 64, 79, ...
        assert_eq!(outs[0], (34_000, first));
        assert_eq!(outs[1].0, 49_000);
        assert_eq!(outs[2].0, 64_000);
        // starts 34, 49, ..., <= 500 ms: (500 - 34) / 15 + 1 = 32 cycles
        assert_eq!(outs.len(), 1 + 32);
        assert!(outs.windows(2).all(|p| p[0].0 < p[1].0), "strictly increasing");
        assert_eq!(spy.seen.len(), 32);
        for (i, seen) in spy.seen.iter().enumerate() {
            // each cycle starts at the stamp of the output before its own (the first at the
            // init output's)
            let end = outs[i].0;
            let (lo, hi) = seen.expect("events in every window");
            assert!(
                hi <= end && lo >= end - w,
                "window {i} ending {end}: events {lo}..={hi}"
            );
        }
    }

    #[test]
    fn frames_latency_aware_skips_frames_while_busy() {
        let stream = blob_stream(3, DURATION_US);
        let mut lat = Latency::new(LatencyModel::Fixed { latency_us: 30_000 }, 0, 0);
        let mut spy = Spy::default();
        let first = BBox::from_center(233.0, 130.0, 8.0, 8.0);
        let outs = run_frames_latency_aware(&stream, &mut spy, &mut lat, 10_000, 40.0, first, 0, 200_000).unwrap();
        // 25 ms frames, 30 ms per step: frame 25 -> out 55; 50 is skipped, frame 75 -> 105,
        // 125 -> 155, 175 -> 205; the frame at 225 is past the end
        let stamps: Vec<i64> = outs.iter().map(|o| o.0).collect();
        assert_eq!(stamps, vec![0, 55_000, 105_000, 155_000, 205_000]);
        for (i, seen) in spy.seen.iter().enumerate() {
            let frame = 25_000 + 50_000 * i as i64;
            let (lo, hi) = seen.expect("events");
            assert!(hi <= frame && lo >= frame - 10_000, "frame {frame}: {lo}..={hi}");
        }
        // a fast model (10 ms) takes every frame after the first
        let mut fast = Latency::new(LatencyModel::Fixed { latency_us: 10_000 }, 0, 0);
        let outs = run_frames_latency_aware(
            &stream,
            &mut CentroidTracker::new(SensorSize::DAVIS346, CentroidConfig::default()),
            &mut fast,
            10_000,
            40.0,
            first,
            0,
            100_000,
        )
        .unwrap();
        assert_eq!(
            outs.iter().map(|o| o.0).collect::<Vec<_>>(),
            vec![0, 35_000, 60_000, 85_000, 110_000]
        );
    }

    #[test]
    fn frames_latency_ignored_runs_every_frame_on_its_window() {
        let stream = blob_stream(4, DURATION_US);
        let mut spy = Spy::default();
        let times: Vec<f64> = (0..10).map(|k| k as f64 * 0.05).collect();
        let boxes = run_frames_latency_ignored(
            &stream,
            &mut spy,
            20_000,
            20.0,
            BBox::from_center(233.0, 130.0, 8.0, 8.0),
            &times,
        )
        .unwrap();
        assert_eq!(boxes.len(), 10);
        assert_eq!(spy.seen.len(), 9);
        for (k, seen) in spy.seen.iter().enumerate() {
            let t = 50_000 * (k as i64 + 1);
            let (lo, hi) = seen.expect("events");
            assert!(hi <= t && lo >= t - 20_000, "frame {t}: {lo}..={hi}");
        }
    }

    #[test]
    fn none_keeps_the_last_box() {
        struct Never;
        impl Tracker for Never {
            fn name(&self) -> &'static str {
                "never"
            }
            fn init(&mut self, _: BBox, _: Window<'_>) -> Result<(), Fault> {
                Ok(())
            }
            fn track(&mut self, _: Window<'_>, _: Option<BBox>) -> Result<Option<BBox>, Fault> {
                Ok(None)
            }
        }
        let stream = blob_stream(5, DURATION_US);
        let first = BBox {
            x: 1.0,
            y: 2.0,
            w: 3.0,
            h: 4.0,
        };
        let mut lat = Latency::new(LatencyModel::Fixed { latency_us: 10_000 }, 0, 0);
        let outs = run_stare(&stream, &mut Never, &mut lat, 5_000, first, 0, 100_000).unwrap();
        // the init output and cycles starting at 5, 15, ..., 95 ms
        assert!(outs.len() == 11 && outs.iter().all(|o| o.1 == first), "{}", outs.len());
        // a measured model times the call: a do-nothing tracker costs >= the 1 us floor
        let mut m = Latency::new(LatencyModel::Measured { multiplier: 1.0 }, 0, 0);
        let outs = run_stare(&stream, &mut Never, &mut m, 5_000, first, 0, 6_000).unwrap();
        assert!(outs.len() > 2 && outs.windows(2).all(|p| p[0].0 < p[1].0));
    }
}
