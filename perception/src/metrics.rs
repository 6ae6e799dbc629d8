//! Latency-aware evaluation: matching timestamped outputs to 500 Hz ground truth, and the
//! success / precision metrics of the official STARE toolkit (pytracking conventions).
//!
//! Everything here is a pure function. Output times are integer microseconds on the stream's
//! clock; ground-truth times are f64 seconds as read from `anno_t` (same origin: the first
//! event). The numbers reproduce the official toolkit to 2 decimals because every rounding
//! step follows it: the query is the f64 product `t * 1e6`; a box is truncated toward zero
//! where a prediction file is written (the official streaming evaluation writes its aligned
//! boxes with `%d`; [`to_row`], `dataset::format_predictions`) and a file is scored as its
//! values read (the official `extract_results` loads float64 and never truncates, so a float
//! file from another toolkit keeps its fractions); IoU and centre errors are f64,
//! per-sequence rates and their aggregation are f32.

use crate::BBox;

/// Number of IoU thresholds of the success curve: `i * 0.05`, `i = 0..=20`.
pub const N_THRESHOLDS: usize = 21;
/// Precision threshold (px) on the centre error.
pub const PRECISION_PX: f64 = 20.0;
/// Normalised-precision threshold on the centre error divided by the GT size
/// (`arange(0, 51) / 100` at index 20 in the official code).
pub const NORM_PRECISION: f64 = 20.0 / 100.0;
/// Annotation rate of ESOT500 ground truth (Hz), the "truth" of the Reconstruction Error.
pub const GT_RATE_HZ: f64 = 500.0;

/// Why a sequence could not be scored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricsError {
    /// The official evaluator rejects NaN anywhere or a negative width/height.
    #[error("invalid prediction at row {row} (counting from 0): {value:?} (NaN, infinite or negative w/h)")]
    InvalidPrediction { row: usize, value: [f64; 4] },
    #[error("the ground truth is empty")]
    EmptyGroundTruth,
    #[error("reconstruction error: {0}")]
    Reconstruction(String),
}

/// Scores of one sequence, or (from [`aggregate`]) of a whole dataset. Percentages in f32.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SequenceScores {
    /// Area under the success curve, in percent: mean over the 21 thresholds of 100 x rate.
    pub auc: f32,
    /// Success rate at IoU > 0.50 (percent).
    pub op50: f32,
    /// Success rate at IoU > 0.75 (percent).
    pub op75: f32,
    /// Fraction of rows with centre error <= 20 px (percent).
    pub precision20: f32,
    /// Fraction of rows with normalised centre error <= 0.20 (percent; invalid GT rows score
    /// -1 and therefore count as hits, as in the official evaluator).
    pub norm_precision20: f32,
    /// Success rate (fraction in [0, 1], f32) at threshold `i * 0.05`.
    pub success_curve: [f32; N_THRESHOLDS],
}

/// The threshold of success-curve entry `i`: `i * 0.05` in f64. The official code's
/// `torch.arange(0, 1.05, 0.05)` differs in two entries (0.6500000000000001 and
/// 0.7500000000000001 where this gives 0.65 and 0.75). On integer boxes that changes nothing:
/// an IoU is then a ratio p / q of pixel areas, and a ratio other than 13/20 (or 3/4) lies at
/// least 1 / (20 q) from it, far more than the 1.1e-16 between the two thresholds, while an
/// IoU of exactly 13/20 fails the strict `IoU > threshold` against both.
pub fn threshold(i: usize) -> f64 {
    i as f64 * 0.05
}

/// Eqs. 19/22 in the official form: for each GT row the matched output is `k = (number of
/// outputs with out_ts < q) - 1`, with `q = t * 1e6` (f64) and `out_ts[0] = 0` whatever
/// `outputs[0].0` says (the first output is the init box). Only strictly earlier outputs
/// match; a query at `q <= 0` gets `k = -1`, which (numpy indexing) is the last output — it
/// only ever concerns row 0, which scoring overwrites with the GT. `outputs` must be sorted by
/// time; an empty `outputs` gives an empty result (scored as all-zero boxes after padding).
pub fn align(gt_times_s: &[f64], outputs: &[(i64, BBox)]) -> Vec<BBox> {
    if outputs.is_empty() {
        return Vec::new();
    }
    let out_ts: Vec<f64> = outputs
        .iter()
        .enumerate()
        .map(|(i, &(t, _))| if i == 0 { 0.0 } else { t as f64 })
        .collect();
    gt_times_s
        .iter()
        .map(|&t| {
            let q = t * 1e6;
            let n_before = out_ts.partition_point(|&o| o < q);
            let k = if n_before == 0 { outputs.len() - 1 } else { n_before - 1 };
            outputs[k].1
        })
        .collect()
}

/// A BBox as the `[x, y, w, h]` row a prediction file holds for it: truncated toward zero,
/// as the official streaming evaluation writes its boxes (`np.savetxt(.., fmt='%d')`).
pub fn to_row(b: &BBox) -> [f64; 4] {
    [b.x.trunc(), b.y.trunc(), b.w.trunc(), b.h.trunc()]
}

/// Prediction cleaning, in the official order: NaN (or non-finite) anywhere or negative w/h is
/// an error; a row with w or h equal to 0 at `i >= 1` copies the previous (cleaned) row;
/// cut / zero-pad to the GT length; `pred[0] = gt[0]`. Values are scored as given: an integer
/// file is integers, a float file keeps its fractions, as in the official `extract_results`.
pub fn clean_predictions(gt: &[[i64; 4]], pred: &[[f64; 4]]) -> Result<Vec<[f64; 4]>, MetricsError> {
    if gt.is_empty() {
        return Err(MetricsError::EmptyGroundTruth);
    }
    if let Some((row, p)) = pred
        .iter()
        .enumerate()
        .find(|(_, p)| p.iter().any(|v| !v.is_finite()) || p[2] < 0.0 || p[3] < 0.0)
    {
        return Err(MetricsError::InvalidPrediction { row, value: *p });
    }
    let mut out: Vec<[f64; 4]> = pred.to_vec();
    for i in 1..out.len() {
        if out[i][2] == 0.0 || out[i][3] == 0.0 {
            out[i] = out[i - 1];
        }
    }
    out.resize(gt.len(), [0.0; 4]);
    out[0] = gt[0].map(|v| v as f64);
    Ok(out)
}

/// Pixel-inclusive IoU: `br = xy + wh - 1`, intersection side `br_min - tl_max + 1` clamped at
/// 0, `union = area_p + area_g - inter`.
pub fn iou(p: &[f64; 4], g: &[f64; 4]) -> f64 {
    let side = |a: usize| {
        let tl = p[a].max(g[a]);
        let br = (p[a] + p[a + 2] - 1.0).min(g[a] + g[a + 2] - 1.0);
        (br - tl + 1.0).max(0.0)
    };
    let inter = side(0) * side(1);
    let union = p[2] * p[3] + g[2] * g[3] - inter;
    inter / union
}

/// Centre `xy + 0.5 * (wh - 1)` (pixel-inclusive).
fn centre(b: &[f64; 4]) -> (f64, f64) {
    (b[0] + 0.5 * (b[2] - 1.0), b[1] + 0.5 * (b[3] - 1.0))
}

/// Centre error (px) and normalised centre error (each axis divided by the GT w, h).
pub fn centre_errors(p: &[f64; 4], g: &[f64; 4]) -> (f64, f64) {
    let ((px, py), (gx, gy)) = (centre(p), centre(g));
    let err = ((px - gx).powi(2) + (py - gy).powi(2)).sqrt();
    let norm = ((px / g[2] - gx / g[2]).powi(2) + (py / g[3] - gy / g[3]).powi(2)).sqrt();
    (err, norm)
}

/// A GT row is valid when all of x, y, w, h are > 0 (docs/reference.md §2 item 6).
pub fn gt_valid(g: &[i64; 4]) -> bool {
    g.iter().all(|&v| v > 0)
}

/// Per-row errors after cleaning: (IoU, centre error, normalised centre error), with invalid
/// GT rows at (-1, +inf, -1).
pub fn row_errors(gt: &[[i64; 4]], pred: &[[f64; 4]]) -> Result<Vec<(f64, f64, f64)>, MetricsError> {
    let pred = clean_predictions(gt, pred)?;
    Ok(gt
        .iter()
        .zip(&pred)
        .map(|(g, p)| {
            if !gt_valid(g) {
                return (-1.0, f64::INFINITY, -1.0);
            }
            let gf = g.map(|v| v as f64);
            let (e, n) = centre_errors(p, &gf);
            (iou(p, &gf), e, n)
        })
        .collect())
}

/// f32 mean, summed in order (the official aggregation is float32).
fn mean_f32(v: impl Iterator<Item = f32>) -> f32 {
    let (mut s, mut n) = (0.0f32, 0u32);
    for x in v {
        s += x;
        n += 1;
    }
    s / n as f32
}

/// Scores from a success curve (fractions) and the two precision rates (fractions).
fn scores_from(curve: [f32; N_THRESHOLDS], prec: f32, norm_prec: f32) -> SequenceScores {
    let pct: Vec<f32> = curve.iter().map(|&r| r * 100.0).collect();
    SequenceScores {
        auc: mean_f32(pct.iter().copied()),
        op50: pct[10],
        op75: pct[15],
        precision20: prec * 100.0,
        norm_precision20: norm_prec * 100.0,
        success_curve: curve,
    }
}

/// Scores one sequence: `gt` are the integer GT rows, `pred` the matched predictions (one per
/// GT row, e.g. `align(..)` mapped through [`to_row`]), cleaned by [`clean_predictions`].
/// Rates are `(count as f32) / (number of GT rows as f32)`; invalid GT rows stay in the
/// denominator. Success is strict (`IoU > threshold`), precision inclusive (`err <= 20`).
pub fn score_sequence(gt: &[[i64; 4]], pred: &[[f64; 4]]) -> Result<SequenceScores, MetricsError> {
    let rows = row_errors(gt, pred)?;
    let n = rows.len() as f32;
    let rate = |count: usize| count as f32 / n;
    let mut curve = [0.0f32; N_THRESHOLDS];
    for (i, c) in curve.iter_mut().enumerate() {
        let th = threshold(i);
        *c = rate(rows.iter().filter(|r| r.0 > th).count());
    }
    let prec = rate(rows.iter().filter(|r| r.1 <= PRECISION_PX).count());
    let norm = rate(rows.iter().filter(|r| r.2 <= NORM_PRECISION).count());
    Ok(scores_from(curve, prec, norm))
}

/// Dataset scores: the success curve is the f32 mean over sequences of their curves, then AUC,
/// OP50 and OP75 are read from it as in the official `auc_curve = mean(0) * 100`. Precision is
/// the f32 mean of the sequences' percentages (the official code averages the fractions and
/// then multiplies by 100; the two differ by a few f32 ulps, far below 0.01). An empty slice
/// gives NaN scores (0 / 0), as a mean over nothing.
pub fn aggregate(seqs: &[SequenceScores]) -> SequenceScores {
    let mut curve = [0.0f32; N_THRESHOLDS];
    for (i, c) in curve.iter_mut().enumerate() {
        *c = mean_f32(seqs.iter().map(|s| s.success_curve[i]));
    }
    let mut out = scores_from(curve, 0.0, 0.0);
    out.precision20 = mean_f32(seqs.iter().map(|s| s.precision20));
    out.norm_precision20 = mean_f32(seqs.iter().map(|s| s.norm_precision20));
    out
}

/// Reconstruction Error RE(f) (eq. 29): subsample the 500 Hz GT to `f_low_hz` (every
/// `round(500 / f)`-th row, starting at row 0), reconstruct every row between two consecutive
/// kept rows by linear interpolation in time, and return the mean L2 distance between the
/// reconstructed and the true `[x, y, w, h]` over all rows from the first to the last kept
/// row (kept rows count, with zero error; rows after the last kept one cannot be
/// interpolated and are left out).
pub fn reconstruction_error(gt_times_s: &[f64], gt: &[[f64; 4]], f_low_hz: f64) -> Result<f64, MetricsError> {
    let bad = |m: &str| Err(MetricsError::Reconstruction(m.to_string()));
    if gt_times_s.len() != gt.len() {
        return bad("times and boxes differ in length");
    }
    if !(f_low_hz.is_finite() && f_low_hz > 0.0 && f_low_hz <= GT_RATE_HZ) {
        return bad("f_low_hz must be in (0, 500]");
    }
    let stride = (GT_RATE_HZ / f_low_hz).round() as usize;
    if gt.len() < stride + 1 {
        return bad("sequence shorter than one low-rate interval");
    }
    let last = (gt.len() - 1) / stride * stride;
    let mut sum = 0.0;
    for j in 0..=last {
        let i0 = j / stride * stride;
        let recon = if i0 == j {
            gt[j]
        } else {
            let i1 = i0 + stride;
            let (t0, t1) = (gt_times_s[i0], gt_times_s[i1]);
            let a = (gt_times_s[j] - t0) / (t1 - t0);
            std::array::from_fn(|c| gt[i0][c] + a * (gt[i1][c] - gt[i0][c]))
        };
        sum += recon
            .iter()
            .zip(&gt[j])
            .map(|(r, g)| (r - g).powi(2))
            .sum::<f64>()
            .sqrt();
    }
    Ok(sum / (last + 1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(x: f64, y: f64, w: f64, h: f64) -> BBox {
        BBox { x, y, w, h }
    }

    #[test]
    fn matching_uses_strictly_earlier_outputs_only() {
        let init = b(1.0, 1.0, 1.0, 1.0);
        let (a, c) = (b(2.0, 2.0, 2.0, 2.0), b(3.0, 3.0, 3.0, 3.0));
        // outputs at 0 (init, whatever its stamp), 10 ms, 20 ms
        let outs = [(123, init), (10_000, a), (20_000, c)];
        // q = 0.002 s -> 2000 us: before the first real output -> init box
        // q = 0.010 s -> 10000 us: a tie with out_ts[1] -> must NOT match a; still init
        // q = 0.0100001 s -> after a; q = 0.02 -> tie with c -> a; q = 0.03 -> c
        let got = align(&[0.002, 0.010, 0.010_000_1, 0.020, 0.030], &outs);
        assert_eq!(got, vec![init, init, a, a, c]);
        // 0.01 * 1e6 is exactly 10000.0 in f64, so the tie really is a tie
        assert_eq!(0.010f64 * 1e6, 10_000.0);
        // q <= 0: k = -1 -> the last output (numpy indexing); row 0 is overwritten by pred[0] = gt[0]
        assert_eq!(align(&[0.0], &outs), vec![c]);
        assert!(align(&[0.1], &[]).is_empty());
    }

    #[test]
    fn iou_is_pixel_inclusive() {
        let g = [10.0, 10.0, 10.0, 10.0];
        assert_eq!(iou(&g, &g), 1.0);
        // offset by 5 px in x: pixels 15..=19 overlap, 5 x 10 = 50; union 100 + 100 - 50 = 150
        assert_eq!(iou(&[15.0, 10.0, 10.0, 10.0], &g), 50.0 / 150.0);
        // offset by 5 in both: 5 x 5 = 25 / 175
        assert_eq!(iou(&[15.0, 15.0, 10.0, 10.0], &g), 25.0 / 175.0);
        // touching at one pixel column: pred x = 19 covers 19..=28, g covers 10..=19 -> 1 x 10 = 10 / 190
        assert_eq!(iou(&[19.0, 10.0, 10.0, 10.0], &g), 10.0 / 190.0);
        // adjacent (x = 20): no shared pixel
        assert_eq!(iou(&[20.0, 10.0, 10.0, 10.0], &g), 0.0);
        // a 4x4 box inside: 16 / 100
        assert_eq!(iou(&[12.0, 12.0, 4.0, 4.0], &g), 0.16);
    }

    #[test]
    fn centre_is_xy_plus_half_wh_minus_one() {
        // centres (14.5, 14.5) and (19.5, 14.5): 5 px apart, 0.5 of the GT width
        let (e, n) = centre_errors(&[15.0, 10.0, 10.0, 10.0], &[10.0, 10.0, 10.0, 10.0]);
        assert_eq!((e, n), (5.0, 0.5));
    }

    #[test]
    fn auc_of_a_tiny_sequence_by_hand() {
        let gt = [[10, 10, 10, 10]; 4];
        // row 0 is replaced by the GT (IoU 1); row 1 identical (1); row 2 offset 5 px (1/3);
        // row 3 far away (0)
        let pred = [
            [0.0, 0.0, 3.0, 3.0],
            [10.0, 10.0, 10.0, 10.0],
            [15.0, 10.0, 10.0, 10.0],
            [100.0, 100.0, 10.0, 10.0],
        ];
        let s = score_sequence(&gt, &pred).unwrap();
        // IoU > th: th = 0 .. 0.30 (i = 0..=6): 3 rows; 0.35 .. 0.95 (i = 7..=19): 2 rows; 1.0: 0
        // AUC = 100 * (7 * 0.75 + 13 * 0.5 + 0) / 21 = 100 * 11.75 / 21 = 55.952...
        let want = 100.0 * 11.75 / 21.0;
        assert!((f64::from(s.auc) - want).abs() < 1e-4, "auc {}", s.auc);
        assert_eq!(s.success_curve[6], 0.75);
        assert_eq!(s.success_curve[7], 0.5);
        assert_eq!(s.success_curve[20], 0.0);
        assert_eq!((s.op50, s.op75), (50.0, 50.0));
        // centre errors 0, 0, 5, 127.3: 3 of 4 within 20 px; normalised 0, 0, 0.5, 12.7: 2 of 4
        assert_eq!((s.precision20, s.norm_precision20), (75.0, 50.0));
    }

    #[test]
    fn perfect_tracking_scores_at_most_20_of_21() {
        let gt: Vec<[i64; 4]> = (0..50).map(|i| [5 + i, 7, 12, 9]).collect();
        // boxes 0.9 px past the GT are written as the GT's integers: IoU 1, never > 1.0
        let boxes: Vec<BBox> = gt
            .iter()
            .map(|g| BBox {
                x: g[0] as f64 + 0.9,
                y: g[1] as f64 + 0.9,
                w: g[2] as f64 + 0.9,
                h: g[3] as f64 + 0.9,
            })
            .collect();
        let pred: Vec<[f64; 4]> = boxes.iter().map(to_row).collect();
        let s = score_sequence(&gt, &pred).unwrap();
        assert!((f64::from(s.auc) - 100.0 * 20.0 / 21.0).abs() < 1e-4, "auc {}", s.auc);
        assert_eq!((s.auc * 100.0).round() / 100.0, 95.24);
        assert_eq!(
            (s.op50, s.op75, s.precision20, s.norm_precision20),
            (100.0, 100.0, 100.0, 100.0)
        );
    }

    #[test]
    fn a_float_file_is_scored_as_its_floats() {
        // the official extract_results scores float64 rows untruncated. GT 10 x 10 at
        // (10, 10); a row at (10.5, 10.5) of the same size overlaps 9.5 x 9.5 (pixel-inclusive:
        // br = 19.5 vs 19, side 19 - 10.5 + 1), IoU 90.25 / 109.75 = 0.8223: it fails the
        // thresholds from 0.85 on (row 0 is the GT), where its truncation (10, 10) would pass
        let gt = [[10, 10, 10, 10]; 2];
        let pred = [[10.0, 10.0, 10.0, 10.0], [10.5, 10.5, 10.0, 10.0]];
        assert!((iou(&pred[1], &[10.0, 10.0, 10.0, 10.0]) - 90.25 / 109.75).abs() < 1e-12);
        let s = score_sequence(&gt, &pred).unwrap();
        assert_eq!(s.success_curve[16], 1.0, "IoU 0.82 > 0.80");
        assert_eq!(s.success_curve[17], 0.5, "IoU 0.82 < 0.85");
        // AUC: 17 thresholds (0 .. 0.80) at 1, three (0.85 .. 0.95) at 0.5, 1.0 at 0
        assert!((f64::from(s.auc) - 100.0 * 18.5 / 21.0).abs() < 1e-4, "{}", s.auc);
        let written: Vec<[f64; 4]> = pred
            .iter()
            .map(|p| {
                to_row(&BBox {
                    x: p[0],
                    y: p[1],
                    w: p[2],
                    h: p[3],
                })
            })
            .collect();
        assert_eq!(score_sequence(&gt, &written).unwrap().success_curve[17], 1.0);
    }

    #[test]
    fn zero_size_rows_copy_the_previous_row() {
        let gt = [[1, 1, 4, 4]; 4];
        let pred = [
            [9.0, 9.0, 9.0, 9.0],
            [2.7, 3.2, 5.9, 6.1],
            [50.0, 50.0, 0.0, 3.0],
            [-1.5, 2.5, 0.4, 2.0],
        ];
        let c = clean_predictions(&gt, &pred).unwrap();
        // row 2 (w = 0) copies row 1; row 3 (w = 0.4, not 0) is kept as it is, fractions and
        // all (no truncation at scoring); row 0 becomes the GT
        assert_eq!(
            c,
            vec![
                [1.0, 1.0, 4.0, 4.0],
                [2.7, 3.2, 5.9, 6.1],
                [2.7, 3.2, 5.9, 6.1],
                [-1.5, 2.5, 0.4, 2.0]
            ]
        );
        // cut or padded to the GT length
        assert_eq!(clean_predictions(&gt, &pred[..2]).unwrap()[2..], [[0.0; 4], [0.0; 4]]);
        assert_eq!(clean_predictions(&gt[..2], &pred).unwrap().len(), 2);
        // a zero-size row 0 is not copied (there is no previous row); it becomes the GT anyway
        let c = clean_predictions(&gt, &[[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 5.0]]).unwrap();
        assert_eq!(c[1], [0.0, 0.0, 0.0, 0.0], "row 1 copies the raw row 0");
        // written rows truncate toward zero: -1.5 -> -1, 0.4 -> 0
        let b = BBox {
            x: -1.5,
            y: 2.5,
            w: 0.4,
            h: 2.0,
        };
        assert_eq!(to_row(&b), [-1.0, 2.0, 0.0, 2.0]);
    }

    #[test]
    fn nan_and_negative_sizes_are_errors() {
        let gt = [[1, 1, 4, 4]; 3];
        let nan = [[1.0, 1.0, 4.0, 4.0], [f64::NAN, 1.0, 4.0, 4.0]];
        assert!(matches!(
            score_sequence(&gt, &nan),
            Err(MetricsError::InvalidPrediction { row: 1, .. })
        ));
        let neg = [[1.0, 1.0, 4.0, 4.0], [1.0, 1.0, 4.0, 4.0], [1.0, 1.0, 4.0, -0.5]];
        assert!(matches!(
            score_sequence(&gt, &neg),
            Err(MetricsError::InvalidPrediction { row: 2, .. })
        ));
        // a negative x is fine
        assert!(score_sequence(&gt, &[[-3.0, 1.0, 4.0, 4.0]]).is_ok());
        assert_eq!(score_sequence(&[], &[]), Err(MetricsError::EmptyGroundTruth));
    }

    #[test]
    fn invalid_gt_rows_score_minus_one_and_stay_in_the_denominator() {
        // rows 1 (x = 0) and 2 (w = 0) are invalid; the prediction is perfect everywhere
        let gt = [[5, 5, 10, 10], [0, 5, 10, 10], [5, 5, 0, 10], [5, 5, 10, 10]];
        let pred = [[5.0, 5.0, 10.0, 10.0]; 4];
        let rows = row_errors(&gt, &pred).unwrap();
        assert_eq!(rows[1], (-1.0, f64::INFINITY, -1.0));
        assert_eq!(rows[2], (-1.0, f64::INFINITY, -1.0));
        let s = score_sequence(&gt, &pred).unwrap();
        // success: 2 valid rows of 4 at every threshold below 1 -> 0.5; AUC = 100 * 20 * 0.5 / 21
        assert_eq!(s.success_curve[0], 0.5);
        assert!((f64::from(s.auc) - 100.0 * 10.0 / 21.0).abs() < 1e-4);
        // precision: +inf never <= 20 -> 50 %; normalised: -1 <= 0.2 counts -> 100 %
        assert_eq!((s.precision20, s.norm_precision20), (50.0, 100.0));
    }

    #[test]
    fn aggregation_averages_the_curves() {
        let gt = [[10, 10, 10, 10]; 4];
        let a = score_sequence(&gt, &[[10.0, 10.0, 10.0, 10.0]; 4]).unwrap(); // all IoU 1
        let z = score_sequence(&gt, &[[10.0, 10.0, 10.0, 10.0], [90.0, 90.0, 10.0, 10.0]]).unwrap(); // 1, 0, 0, 0
        let m = aggregate(&[a, z]);
        // curve below 1.0: (1 + 0.25) / 2 = 0.625; AUC = 100 * 20 * 0.625 / 21 = 59.5238
        assert_eq!(m.success_curve[3], 0.625);
        assert!((f64::from(m.auc) - 100.0 * 12.5 / 21.0).abs() < 1e-4);
        assert_eq!(m.op50, 62.5);
        // z: the zero-padded rows (0, 0, 0, 0) have centres at (-0.5, -0.5): far -> 25 %
        assert_eq!(m.precision20, (100.0 + 25.0) / 2.0);
        assert_eq!(aggregate(&[a]), a);
        assert!(aggregate(&[]).auc.is_nan());
    }

    #[test]
    fn reconstruction_error_by_hand() {
        let times: Vec<f64> = (0..=50).map(|i| i as f64 / 500.0).collect();
        // linear motion is reconstructed exactly
        let lin: Vec<[f64; 4]> = (0..=50).map(|i| [i as f64 * 0.3, 2.0, 8.0, 8.0]).collect();
        assert!(reconstruction_error(&times, &lin, 20.0).unwrap() < 1e-12);
        // a triangle wave x: 0 at rows 0, 50 and 10 at row 25; at 20 Hz (stride 25) the kept
        // rows 0, 25, 50 reproduce it exactly; at 10 Hz (stride 50) the reconstruction is
        // x = 0 and the error at row j is |x_j|: mean = (2 * sum_{j=0..25} 10 j/25 - 10) / 51
        let tri: Vec<[f64; 4]> = (0..=50)
            .map(|i| [10.0 * (1.0 - (i as f64 - 25.0).abs() / 25.0), 0.0, 1.0, 1.0])
            .collect();
        assert!(reconstruction_error(&times, &tri, 20.0).unwrap() < 1e-12);
        let want = (2.0 * (0..=25).map(|j| 10.0 * j as f64 / 25.0).sum::<f64>() - 10.0) / 51.0;
        assert!((reconstruction_error(&times, &tri, 10.0).unwrap() - want).abs() < 1e-12);
        assert!((want - 250.0 / 51.0).abs() < 1e-12); // = 4.902
        assert!(reconstruction_error(&times, &tri, 0.0).is_err());
        assert!(reconstruction_error(&times[..10], &tri[..10], 10.0).is_err());
    }
}
