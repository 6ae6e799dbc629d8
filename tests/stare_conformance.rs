//! Conformance of `pingpong`'s scoring with the official STARE toolkit (ispc-lab/STARE), rule
//! by rule, through the product's public API as a user calls it: `perception::metrics` (the
//! alignment and the metrics), `perception::dataset` (files as written and read) and
//! `experiments::evaluation::score_text`, the one scoring path of `pingpong stare` and
//! `pingpong eval`.
//!
//! Each rule names where the official code states it, and each case is small enough that
//! its expected numbers are worked out by hand in the comment beside them. No official code
//! is reproduced here; the rules are restated in words.
//!
//! Tolerances: every per-sequence rate is one float32 division `count / rows`, as the
//! official code computes it, so rates are compared exactly (`== 1.0f32 / 3.0`, say). An AUC
//! is a float32 mean of 21 percentages; when those percentages are integers (or halves) every
//! partial sum is exact in f32 whatever the summation order, and the AUC is compared exactly
//! with `sum as f32 / 21.0`. Otherwise (a rate like 1/3) the official torch reduction may sum
//! in another order than the product: each of the 20 additions rounds by at most half an ulp
//! of a partial sum below 2048 (6.1e-5), so the mean moves by at most 20 * 6.1e-5 / 21 < 6e-5
//! and those AUCs are compared with 1e-4.

use experiments::evaluation::{self, ScoreTextError};
use perception::BBox;
use perception::dataset;
use perception::metrics::{self, MetricsError, N_THRESHOLDS, SequenceScores};
use std::path::Path;

/// A prediction file's path, as errors name it.
const FILE: &str = "results/seq.txt";

/// Scores a prediction file's text as `pingpong eval` (and `pingpong stare`, on the file it
/// writes) does: the scores and the file's row count.
fn scored(gt: &[[i64; 4]], text: &str) -> (SequenceScores, usize) {
    evaluation::score_text(gt, Path::new(FILE), text).expect("a scorable file")
}

/// A prediction file's rows as read.
fn rows_of(text: &str) -> Vec<[f64; 4]> {
    dataset::parse_predictions(Path::new(FILE), text).expect("a readable file")
}

/// A prediction file's rows after the official cleaning (rule 4).
fn cleaned(gt: &[[i64; 4]], text: &str) -> Vec<[f64; 4]> {
    metrics::clean_predictions(gt, &rows_of(text)).expect("cleanable rows")
}

fn bb(x: f64, y: f64, w: f64, h: f64) -> BBox {
    BBox { x, y, w, h }
}

/// A success curve from runs of (number of thresholds, rate), in threshold order.
fn curve(runs: &[(usize, f32)]) -> [f32; N_THRESHOLDS] {
    let v: Vec<f32> = runs.iter().flat_map(|&(n, r)| std::iter::repeat_n(r, n)).collect();
    v.try_into().expect("the runs cover the 21 thresholds")
}

/// `got` within `tol` of `want` (see the module comment for when a tolerance is needed).
fn close(got: f32, want: f64, tol: f64) -> bool {
    (f64::from(got) - want).abs() < tol
}

const G10: [i64; 4] = [10, 10, 10, 10];

// ---------------------------------------------------------------------------------------------
// Rule 1. Query time and matching. A GT row at t seconds asks at q = t * 1e6 (that f64
// product) for the last output stamped strictly before q (searchsorted, left side, minus one),
// and output 0, the initialisation box, counts as stamped at 0 whatever its stamp.
// Source: lib/pytracking/eval/streaming_eval_v3.py, find_last_pred.
// ---------------------------------------------------------------------------------------------

#[test]
fn rule1_query_is_t_times_1e6_matched_to_the_last_output_strictly_before() {
    // the GT times as an anno_t file holds them; parsed as f64 seconds
    let anno = "0.000050 10 10 10 10\n0.000123 10 10 10 10\n0.000249 10 10 10 10\n\
                0.000250 10 10 10 10\n0.000500 10 10 10 10\n0.000501 10 10 10 10\n";
    let (times, gt) = dataset::parse_annotations(Path::new("anno_t/seq.txt"), anno).unwrap();
    // the f64 products, by IEEE arithmetic (0.000123 is stored just above 1.23e-4, etc.):
    assert_eq!(times[0] * 1e6, 50.0);
    assert!(times[1] * 1e6 > 123.0, "0.000123 * 1e6 = 123.00000000000001");
    assert!(times[2] * 1e6 < 249.0, "0.000249 * 1e6 = 248.99999999999997");
    assert_eq!(times[3] * 1e6, 250.0);
    assert_eq!(times[4] * 1e6, 500.0);
    assert!(times[5] * 1e6 > 501.0, "0.000501 * 1e6 = 501.00000000000006");

    let init = bb(10.0, 10.0, 10.0, 10.0);
    let (a, c, d) = (
        bb(11.0, 10.0, 10.0, 10.0),
        bb(12.0, 10.0, 10.0, 10.0),
        bb(13.0, 10.0, 10.0, 10.0),
    );
    // the init box is stamped 100 us (init latency), then outputs at 123, 249 and 500 us
    let outs = [(100, init), (123, a), (249, c), (500, d)];
    let got = metrics::align(&times, &outs);
    // with out_ts = [0, 123, 249, 500]:
    // q = 50: only 0 < 50 -> k = 0 -> init (had the init kept its stamp 100, nothing would be
    //   before 50 and k = -1 would pick d)
    // q = 123.00000000000001: 0, 123 are before -> a (a query rounded to 123 would tie: init)
    // q = 248.99999999999997: 0, 123 -> a (249 is not before)
    // q = 250: 0, 123, 249 -> c
    // q = 500: a tie with 500, which does not count -> c
    // q = 501.00000000000006: all four -> d
    assert_eq!(got, vec![init, a, a, c, c, d]);

    // The same rows written and scored, as `stare` does. IoU with the GT (10, 10, 10, 10),
    // pixel-inclusive, the boxes shifted right by 1, 2, 3 px: a 9 x 10 = 90 / 110 = 9/11 =
    // 0.818, c 80 / 120 = 2/3, d 70 / 130 = 7/13 = 0.538; row 0 is replaced by the GT (IoU 1).
    // Row IoUs 1, 9/11, 9/11, 2/3, 2/3, 7/13. Rows above threshold i * 0.05:
    //   i = 0..=10 (<= 0.50): 6;  i = 11..=13 (0.55..0.65): 5;  i = 14..=16 (0.70..0.80): 3;
    //   i = 17..=19 (0.85..0.95): 1;  i = 20: 0.
    // AUC = 100 * (11 * 6 + 3 * 5 + 3 * 3 + 3 * 1) / 6 / 21 = 100 * 93 / 126 = 73.809524
    let (s, n) = scored(&gt, &dataset::format_predictions(&got));
    assert_eq!(n, 6);
    let sixth = |k: f32| k / 6.0;
    assert_eq!(
        s.success_curve,
        curve(&[(11, 1.0), (3, sixth(5.0)), (3, sixth(3.0)), (3, sixth(1.0)), (1, 0.0)])
    );
    assert!(close(s.auc, 100.0 * 93.0 / 126.0, 1e-4), "auc {}", s.auc);
}

#[test]
fn rule1_a_query_at_or_before_zero_takes_the_last_output_and_row_0_is_the_gt_anyway() {
    // q <= 0: no output is strictly before, k = -1, which numpy-style indexing reads as the
    // last output (the product documents this; docs/reference.md section 2 rule 2). Only row 0
    // can sit there, and scoring replaces row 0 by the GT (rule 4). The official code then
    // stops on its assertion instead (see the ignored test below).
    let init = bb(10.0, 10.0, 10.0, 10.0);
    let last = bb(90.0, 90.0, 10.0, 10.0);
    let outs = [(0, init), (1000, last)];
    let got = metrics::align(&[0.0, 0.002], &outs);
    assert_eq!(got, vec![last, last]);
    // GT (10, 10, 10, 10) x 2: row 0 scored as the GT (IoU 1), row 1 far away (IoU 0):
    // 1 of 2 rows at each of the 20 thresholds below 1.0: AUC = 100 * 20 * 0.5 / 21 = 1000 / 21
    let (s, _) = scored(&[G10; 2], &dataset::format_predictions(&got));
    assert_eq!(s.success_curve, curve(&[(20, 0.5), (1, 0.0)]));
    assert_eq!(s.auc, 1000.0 / 21.0);
}

#[test]
fn rule1_a_query_at_or_before_zero_takes_the_last_output() {
    // Documented difference: the official find_last_pred picks index -1 for q <= 0 (the last
    // output) and then stops on its assertion `pred_last_time <= gt_t` whenever an output is
    // stamped after q. The product keeps numpy's index -1 without stopping: harmless for row 0
    // (scoring replaces it by the GT); exports put row 0 a lead-in after the first event, so
    // none of their rows asks at q <= 0.
    let (a, b) = (bb(10.0, 10.0, 10.0, 10.0), bb(90.0, 90.0, 10.0, 10.0));
    let outs = [(0, a), (1000, b)];
    // q = 0, 0: searchsorted([0, 1000], 0) - 1 = -1 -> b; q = 2000: index 1 -> b
    assert_eq!(metrics::align(&[0.0, 0.0, 0.002], &outs), vec![b, b, b]);
}

// ---------------------------------------------------------------------------------------------
// Rule 2. Integer rows where a file is written: the streaming evaluation saves the aligned
// boxes with `%d`, i.e. truncated toward zero, and the file is scored as written (so a
// sub-pixel box becomes a zero-size row, cleaned by rule 4).
// Source: lib/pytracking/eval/streaming_eval_v3.py, eval_sequence_stream (np.savetxt fmt='%d').
// ---------------------------------------------------------------------------------------------

#[test]
fn rule2_rows_are_written_truncated_toward_zero() {
    // '%d' % 10.9 = '10', '%d' % -0.5 = '0', '%d' % -1.7 = '-1' (toward zero, not floor),
    // '%d' % 7.999 = '7'
    let b = bb(10.9, -0.5, 4.2, 7.999);
    assert_eq!(metrics::to_row(&b), [10.0, 0.0, 4.0, 7.0]);
    assert_eq!(metrics::to_row(&bb(-1.7, 3.0, 2.5, 0.2)), [-1.0, 3.0, 2.0, 0.0]);
    assert_eq!(
        dataset::format_predictions(&[b, bb(-1.7, 3.0, 2.5, 0.2)]),
        "10\t0\t4\t7\n-1\t3\t2\t0\n"
    );
}

#[test]
fn rule2_a_written_file_is_scored_as_written() {
    // GT (10, 10, 10, 10) x 3. Boxes: the init box; (11.9, 10.3, 10.6, 9.99), written
    // "11 10 10 9"; a sub-pixel box (15.5, 15.5, 0.7, 0.7), written "15 15 0 0", a zero-size
    // row, which takes the previous row (11, 10, 10, 9).
    let gt = [G10; 3];
    let boxes = [
        bb(10.0, 10.0, 10.0, 10.0),
        bb(11.9, 10.3, 10.6, 9.99),
        bb(15.5, 15.5, 0.7, 0.7),
    ];
    let text = dataset::format_predictions(&boxes);
    assert_eq!(text, "10\t10\t10\t10\n11\t10\t10\t9\n15\t15\t0\t0\n");
    let (s, n) = scored(&gt, &text);
    assert_eq!(n, 3);
    // (11, 10, 10, 9) vs (10, 10, 10, 10): x pixels 11..=19 (9), y 10..=18 (9): 81;
    // union 90 + 100 - 81 = 109; IoU 81 / 109 = 0.7431 (rows 1 and 2), row 0 = GT (1).
    // Above threshold: i = 0..=14 (<= 0.70): 3 of 3; i = 15..=19 (0.75..0.95): 1 of 3; i = 20: 0
    let third = 1.0f32 / 3.0;
    assert_eq!(s.success_curve, curve(&[(15, 1.0), (5, third), (1, 0.0)]));
    // AUC = 100 * (15 + 5 / 3) / 21 = 5000 / 63 = 79.365079
    assert!(close(s.auc, 5000.0 / 63.0, 1e-4), "auc {}", s.auc);
    assert_eq!((s.op50, s.op75), (100.0, third * 100.0));
    // centres (15.5, 14) vs (14.5, 14.5): error sqrt(1 + 0.25) = 1.118 px, normalised
    // sqrt(0.1^2 + 0.05^2) = 0.112: every row precise
    assert_eq!((s.precision20, s.norm_precision20), (100.0, 100.0));
}

// ---------------------------------------------------------------------------------------------
// Rule 3. Files are read as float64 and scored as they are: a float file keeps its fractions.
// Source: lib/pytracking/pytracking/analysis/extract_results.py, extract_results
// (load_text(.., dtype=np.float64)).
// ---------------------------------------------------------------------------------------------

#[test]
fn rule3_a_float_file_is_scored_as_its_floats() {
    let gt = [G10; 2];
    // row 1 (10.5, 10, 10, 10): x side min(19.5, 19) - 10.5 + 1 = 9.5, y side 10: 95;
    // union 100 + 100 - 95 = 105; IoU 0.904762 > 0.90 (i = 18) but not > 0.95 (i = 19)
    let (s, _) = scored(&gt, "10\t10\t10\t10\n10.5\t10\t10\t10\n");
    assert_eq!(s.success_curve, curve(&[(19, 1.0), (1, 0.5), (1, 0.0)]));
    // AUC = (19 * 100 + 50) / 21 = 1950 / 21 = 92.857143
    assert_eq!(s.auc, 1950.0 / 21.0);
    // truncated, it would be "10 10 10 10": IoU 1 on both rows, AUC 2000 / 21 = 95.238095
    let (t, _) = scored(&gt, "10\t10\t10\t10\n10\t10\t10\t10\n");
    assert_eq!(t.auc, 2000.0 / 21.0);
    // the same rows given to `evaluation::score` directly score the same
    let direct = evaluation::score(
        &gt,
        &[[10.0, 10.0, 10.0, 10.0], [10.5, 10.0, 10.0, 10.0]],
        Path::new(FILE),
    );
    assert_eq!(direct.unwrap(), s);
}

#[test]
fn rule3_a_fractional_size_is_not_a_zero_size_row() {
    // row 1 (10, 10, 0.5, 10): w = 0.5 != 0, so it is kept (truncated it would be a zero-size
    // row copying row 0). x side: br min(10 + 0.5 - 1, 19) = 9.5, tl 10: 9.5 - 10 + 1 = 0.5;
    // y side 10: overlap 5; union 0.5 * 10 + 100 - 5 = 100; IoU 5 / 100 = 0.05, which passes
    // threshold 0 and fails 0.05 (strict) and above.
    let (s, _) = scored(&[G10; 2], "10\t10\t10\t10\n10\t10\t0.5\t10\n");
    assert_eq!(s.success_curve, curve(&[(1, 1.0), (19, 0.5), (1, 0.0)]));
    // AUC = (100 + 19 * 50) / 21 = 1050 / 21 = 50 exactly
    assert_eq!(s.auc, 50.0);
    // centre x 10 + 0.5 * (0.5 - 1) = 9.75 vs 14.5: 4.75 px (precise); normalised 0.475 > 0.2
    assert_eq!((s.precision20, s.norm_precision20), (100.0, 50.0));
}

// ---------------------------------------------------------------------------------------------
// Rule 4. Cleaning, in order: from row 1 on, a row whose w or h is 0 takes the previous
// (already cleaned) row; then cut / pad (rule 5); then row 0 is set to GT row 0. So a
// zero-size row 1 copies the file's own row 0, not the GT.
// Source: lib/pytracking/pytracking/analysis/extract_results.py, calc_seq_err_robust.
// ---------------------------------------------------------------------------------------------

#[test]
fn rule4_zero_size_rows_copy_the_previous_row_and_row_0_becomes_the_gt() {
    let gt = [G10; 4];
    let text = "11\t10\t10\t10\n0\t0\t0\t7\n30\t30\t10\t0\n10\t10\t10\t10\n";
    // row 1 (w = 0) copies the raw row 0; row 2 (h = 0) copies the cleaned row 1; row 0 = GT
    assert_eq!(
        cleaned(&gt, text),
        vec![
            [10.0, 10.0, 10.0, 10.0],
            [11.0, 10.0, 10.0, 10.0],
            [11.0, 10.0, 10.0, 10.0],
            [10.0, 10.0, 10.0, 10.0]
        ]
    );
    let (s, n) = scored(&gt, text);
    assert_eq!(n, 4);
    // IoUs 1, 9/11, 9/11, 1 ((11, 10, 10, 10): 9 x 10 = 90 / 110 = 0.818).
    // Above threshold: i = 0..=16 (<= 0.80): 4 of 4; i = 17..=19: 2 of 4; i = 20: 0
    assert_eq!(s.success_curve, curve(&[(17, 1.0), (3, 0.5), (1, 0.0)]));
    // AUC = (17 * 100 + 3 * 50) / 21 = 1850 / 21 = 88.095238. (Had row 0 been replaced by
    // the GT before the copy, rows 1 and 2 would score IoU 1 and AUC 2000 / 21.)
    assert_eq!(s.auc, 1850.0 / 21.0);
    // centre errors 0, 1, 1, 0 px; normalised 0, 0.1, 0.1, 0: all precise
    assert_eq!((s.precision20, s.norm_precision20), (100.0, 100.0));
}

#[test]
fn rule4_a_zero_size_row_0_is_copied_as_it_is() {
    // the copy starts at row 1, so a zero-size row 0 stays (and is then replaced by the GT);
    // row 1 "0 0 5 0" copies the raw row 0 (0, 0, 0, 0): overlap 0, union 0 + 100: IoU 0
    let gt = [G10; 2];
    let text = "0\t0\t0\t0\n0\t0\t5\t0\n";
    assert_eq!(cleaned(&gt, text), vec![[10.0, 10.0, 10.0, 10.0], [0.0; 4]]);
    // 1 of 2 at the 20 thresholds below 1.0: AUC = 20 * 50 / 21 = 1000 / 21 = 47.619048
    let (s, _) = scored(&gt, text);
    assert_eq!(s.auc, 1000.0 / 21.0);
}

#[test]
fn rule4_row_0_is_scored_as_the_gt_whatever_the_file_holds() {
    // row 0 far away (IoU 0 against the GT) scores IoU 1, as the GT replaces it
    let (s, _) = scored(&[G10; 2], "200\t200\t3\t3\n10\t10\t10\t10\n");
    assert_eq!(s.success_curve, curve(&[(20, 1.0), (1, 0.0)]));
    assert_eq!(s.auc, 2000.0 / 21.0); // 20 * 100 / 21 = 95.238095, the ceiling
}

#[test]
fn rule4_nan_and_negative_sizes_are_refused() {
    // the official evaluator raises on NaN anywhere or a negative w / h (a negative x is fine)
    let gt = [G10; 3];
    for (text, bad_row) in [
        ("10\t10\t10\t10\nnan\t10\t10\t10\n", 1),
        ("10\t10\t10\t10\n10\t10\t10\t10\n10\t10\t-1\t10\n", 2),
    ] {
        match evaluation::score_text(&gt, Path::new(FILE), text) {
            Err(ScoreTextError::Score(e)) => {
                assert!(matches!(e.error, MetricsError::InvalidPrediction { row, .. } if row == bad_row));
                assert_eq!(e.path, Path::new(FILE));
            }
            other => panic!("{text:?} must be refused, got {other:?}"),
        }
    }
    assert!(evaluation::score_text(&gt, Path::new(FILE), "-3\t10\t10\t10\n").is_ok());
}

#[test]
fn rule4_an_infinite_value_is_refused() {
    // Documented difference: the official calc_seq_err_robust refuses only NaN and negative
    // w / h, so "inf 10 10 10" would be scored (IoU 0: x tl max(inf, 10) = inf, side
    // (19 - inf + 1) clamped to 0; centre error inf; AUC 1000 / 21 on 2 rows). The product
    // refuses any non-finite value, naming the file and row: such a file is broken, not a
    // miss.
    match evaluation::score_text(&[G10; 2], Path::new(FILE), "10\t10\t10\t10\ninf\t10\t10\t10\n") {
        Err(ScoreTextError::Score(e)) => {
            assert!(
                matches!(e.error, MetricsError::InvalidPrediction { row: 1, .. }),
                "{e:?}"
            );
            assert_eq!(e.path, Path::new(FILE));
        }
        other => panic!("an infinite value must be refused, got {other:?}"),
    }
}

// ---------------------------------------------------------------------------------------------
// Rule 5. Row count: a file longer than the GT is cut to it, a shorter one padded with
// all-zero rows (after the zero-size copy, so padding is not copied). The official code stops
// with an IndexError on a file of 0 or 1 rows (numpy reads it as 1-D) and on a zero-size row
// past the GT's length; the product documents that it cuts / pads in every case, with a
// warning from `pingpong eval` (the library returns the file's row count for it).
// Source: lib/pytracking/pytracking/analysis/extract_results.py, calc_seq_err_robust.
// ---------------------------------------------------------------------------------------------

#[test]
fn rule5_a_longer_file_is_cut() {
    let gt = [G10; 3];
    // rows 3 and 4 lie past the GT and are ignored; row 4 is zero-size (the official code
    // would stop there: its zero-size copy reads GT row 4, which does not exist; the product
    // documents that it cuts)
    let text = "10\t10\t10\t10\n10\t10\t10\t10\n10\t10\t10\t10\n200\t200\t5\t5\n1\t1\t0\t0\n";
    let (s, n) = scored(&gt, text);
    assert_eq!(n, 5, "the row count `pingpong eval` warns with (5 rows for 3 GT rows)");
    // three perfect rows: AUC 2000 / 21 = 95.238095
    assert_eq!(s.auc, 2000.0 / 21.0);
    assert_eq!(s.precision20, 100.0);
}

#[test]
fn rule5_a_shorter_file_is_padded_with_zero_rows() {
    let gt = [G10; 4];
    let (s, n) = scored(&gt, "10\t10\t10\t10\n10\t10\t10\t10\n");
    assert_eq!(n, 2);
    // rows 2 and 3 are (0, 0, 0, 0), not copies of row 1: IoU 0 (overlap 0, union 100).
    // 2 of 4 at the 20 thresholds below 1: AUC = 20 * 50 / 21 = 1000 / 21 = 47.619048
    assert_eq!(s.success_curve, curve(&[(20, 0.5), (1, 0.0)]));
    assert_eq!(s.auc, 1000.0 / 21.0);
    // a zero row's centre is (-0.5, -0.5), 15 px per axis from (14.5, 14.5): 21.2 px > 20,
    // normalised 2.12 > 0.2: 2 of 4 precise
    assert_eq!((s.precision20, s.norm_precision20), (50.0, 50.0));
}

#[test]
fn rule5_one_row_and_empty_files_are_padded() {
    // the official code stops (IndexError) on these; the product pads them, as documented.
    // GT x 3: row 0 = GT (IoU 1), rows 1 and 2 zero rows (IoU 0): rate 1/3 in f32
    let gt = [G10; 3];
    let (one, n1) = scored(&gt, "10\t10\t10\t10\n");
    let (empty, n0) = scored(&gt, "");
    assert_eq!((n1, n0), (1, 0));
    let third = 1.0f32 / 3.0;
    assert_eq!(one.success_curve, curve(&[(20, third), (1, 0.0)]));
    // AUC = 100 * 20 / 3 / 21 = 2000 / 63 = 31.746032
    assert!(close(one.auc, 2000.0 / 63.0, 1e-4), "auc {}", one.auc);
    assert_eq!((one.precision20, one.norm_precision20), (third * 100.0, third * 100.0));
    assert_eq!(
        empty, one,
        "an empty file scores as its padding: the GT row 0, then zeros"
    );
}

// ---------------------------------------------------------------------------------------------
// Rule 6. IoU counts pixels inclusively (bottom-right xy + wh - 1, overlap side br - tl + 1
// clamped at 0, union area_p + area_g - overlap); centres are xy + (wh - 1) / 2, the error is
// their distance, and the normalised error divides each centre by the GT w, h first.
// Source: lib/pytracking/pytracking/analysis/extract_results.py, calc_iou_overlap and
// calc_err_center.
// ---------------------------------------------------------------------------------------------

#[test]
fn rule6_iou_is_pixel_inclusive() {
    let g = [5.0, 5.0, 10.0, 10.0];
    // pred covers pixels 0..=9, the GT 5..=14: 5 x 5 = 25 shared; union 100 + 100 - 25 = 175
    assert_eq!(metrics::iou(&[0.0, 0.0, 10.0, 10.0], &g), 25.0 / 175.0);
    assert!((metrics::iou(&[0.0, 0.0, 10.0, 10.0], &g) - 0.142_857_142_857).abs() < 1e-12);
    // sharing the single column x = 14: 1 x 10 = 10 / (200 - 10) = 10 / 190
    assert_eq!(metrics::iou(&[14.0, 5.0, 10.0, 10.0], &g), 10.0 / 190.0);
    // adjacent (x = 15 covers 15..=24): nothing shared
    assert_eq!(metrics::iou(&[15.0, 5.0, 10.0, 10.0], &g), 0.0);
    // (the + 1 and - 1 cancel: the pixel-inclusive overlap equals the continuous one, which
    // is why a plain-area IoU agrees; a br = xy + wh - 1 without the + 1 would give 16 / 184)
}

#[test]
fn rule6_centre_errors_by_hand() {
    let g = [5.0, 5.0, 10.0, 10.0];
    // centres (0 + 4.5, 0 + 4.5) and (5 + 4.5, 5 + 4.5): 5 px per axis, sqrt(50) = 7.0710678;
    // normalised: 0.5 per axis, sqrt(0.5) = 0.70710678
    let (e, n) = metrics::centre_errors(&[0.0, 0.0, 10.0, 10.0], &g);
    assert_eq!(e, 50.0f64.sqrt());
    // 1e-12: the normalised error divides 4.5 and 9.5 by 10 before subtracting, and 0.45,
    // 0.95 are not exact in binary
    assert!((n - 0.5f64.sqrt()).abs() < 1e-12, "{n}");
    // unequal sizes: (0, 0, 4, 6) has centre (1.5, 2.5); vs (9.5, 9.5): 8 and 7 px,
    // sqrt(113) = 10.630146; normalised sqrt(0.8^2 + 0.7^2) = sqrt(1.13) = 1.0630146
    let (e, n) = metrics::centre_errors(&[0.0, 0.0, 4.0, 6.0], &g);
    assert_eq!(e, 113.0f64.sqrt());
    assert!((n - 1.13f64.sqrt()).abs() < 1e-12, "{n}");
}

#[test]
fn rule6_a_sequence_with_the_hand_iou() {
    // GT (5, 5, 10, 10) x 2, row 1 predicted (0, 0, 10, 10): IoU 1/7 = 0.142857, above 0, 0.05,
    // 0.10 and not 0.15: curve 1 at i = 0..=2, 0.5 at i = 3..=19, 0 at 20.
    let (s, _) = scored(&[[5, 5, 10, 10]; 2], "5\t5\t10\t10\n0\t0\t10\t10\n");
    assert_eq!(s.success_curve, curve(&[(3, 1.0), (17, 0.5), (1, 0.0)]));
    // AUC = (3 * 100 + 17 * 50) / 21 = 1150 / 21 = 54.761905
    assert_eq!(s.auc, 1150.0 / 21.0);
    // centre error 7.07 px <= 20 (precise); normalised 0.707 > 0.20 (not)
    assert_eq!((s.precision20, s.norm_precision20), (100.0, 50.0));
}

// ---------------------------------------------------------------------------------------------
// Rule 7. Success at thresholds arange(0, 1.05, 0.05) (21 values, f64), strict `IoU > th`;
// precision at 20 px and normalised precision at 0.20, both inclusive (`<=`); per-sequence
// rates `count.float() / rows` in float32 with every GT row in the denominator; AUC = mean over
// the 21 thresholds of 100 x the mean-over-sequences success rate; OP50 / OP75 read from that
// curve; precision = mean over sequences. A dataset score is a mean over sequences, not rows.
// Source: lib/pytracking/pytracking/analysis/extract_results.py, extract_results (threshold
// sets, float32 rates); lib/pytracking/pytracking/analysis/plot_results.py, get_auc_curve,
// get_prec_curve, print_results.
// ---------------------------------------------------------------------------------------------

#[test]
fn rule7_twenty_one_thresholds() {
    assert_eq!(N_THRESHOLDS, 21);
    assert_eq!(
        (metrics::threshold(0), metrics::threshold(10), metrics::threshold(20)),
        (0.0, 0.5, 1.0)
    );
    // every threshold within 1.2e-16 (half an ulp at 1) of i / 20; the official arange's
    // values are the same up to such an ulp (the product notes 0.65 and 0.75 one ulp up in
    // torch), which no integer-box IoU (a ratio of pixel areas) can fall between
    for i in 0..N_THRESHOLDS {
        assert!((metrics::threshold(i) - i as f64 / 20.0).abs() <= 1.2e-16, "{i}");
    }
    assert_eq!((metrics::PRECISION_PX, metrics::NORM_PRECISION), (20.0, 0.2));
}

#[test]
fn rule7_success_is_strict_and_auc_is_the_mean_over_21_thresholds() {
    // four rows whose IoUs sit exactly on thresholds:
    //   r0: any, scored as the GT: IoU 1
    //   r1: GT (10, 10, 10, 10), pred (10, 10, 10, 5): 50 / (50 + 100 - 50) = 0.5
    //   r2: GT (10, 10, 4, 4), pred (10, 10, 4, 3): 12 / (12 + 16 - 12) = 0.75
    //   r3: GT (10, 10, 20, 1), pred (10, 10, 13, 1): 13 / (13 + 20 - 13) = 0.65
    let gt = [G10, G10, [10, 10, 4, 4], [10, 10, 20, 1]];
    let text = "0\t0\t1\t1\n10\t10\t10\t5\n10\t10\t4\t3\n10\t10\t13\t1\n";
    let (s, _) = scored(&gt, text);
    // rows with IoU > th: i = 0..=9 (<= 0.45): 4; i = 10 (0.5, r1 fails, strict): 3;
    // i = 11, 12: 3; i = 13 (0.65, r3 fails): 2; i = 14: 2; i = 15 (0.75, r2 fails)..=19: 1;
    // i = 20 (1.0, IoU 1 is not > 1): 0
    assert_eq!(
        s.success_curve,
        curve(&[(10, 1.0), (3, 0.75), (2, 0.5), (5, 0.25), (1, 0.0)])
    );
    // AUC = (10 * 100 + 3 * 75 + 2 * 50 + 5 * 25 + 0) / 21 = 1450 / 21 = 69.047619
    assert_eq!(s.auc, 1450.0 / 21.0);
    // OP50 at i = 10, OP75 at i = 15
    assert_eq!((s.op50, s.op75), (75.0, 25.0));
    // centre errors: r1 (14.5, 12) vs (14.5, 14.5): 2.5 px, normalised 0.25 (not <= 0.2);
    // r2 (11.5, 11) vs (11.5, 11.5): 0.5, normalised 0.125; r3 (16, 10) vs (19.5, 10): 3.5,
    // normalised 3.5 / 20 = 0.175. Precision 4 / 4, normalised 3 / 4
    assert_eq!((s.precision20, s.norm_precision20), (100.0, 75.0));
}

#[test]
fn rule7_precision_at_20_px_and_normalised_precision_at_0_2() {
    let (a, b) = (G10, [10, 10, 200, 200]);
    let gt = [a, b, a, b, b];
    // centres: GT a (14.5, 14.5), GT b (109.5, 109.5)
    //   r0: scored as the GT: 0 px, 0                       precise, normalised-precise
    //   r1: (22, 26, 200, 200): (121.5, 125.5): 12, 16 px -> exactly 20 px (inclusive: yes);
    //       normalised sqrt(0.06^2 + 0.08^2) = 0.1              yes, yes
    //   r2: (13, 10, 10, 10): 3 px; normalised 0.3               yes, no
    //   r3: (40, 10, 200, 200): 30 px; normalised 0.15           no, yes
    //   r4: (22, 27, 200, 200): sqrt(12^2 + 17^2) = sqrt(433) = 20.81 px; normalised 0.104
    //                                                            no, yes
    let text = "0\t0\t1\t1\n22\t26\t200\t200\n13\t10\t10\t10\n40\t10\t200\t200\n22\t27\t200\t200\n";
    assert_eq!(
        metrics::centre_errors(&[22.0, 26.0, 200.0, 200.0], &[10.0, 10.0, 200.0, 200.0]).0,
        20.0
    );
    let (s, _) = scored(&gt, text);
    // precision 3 / 5 and normalised 4 / 5, each a float32 rate times 100 in float32:
    // 0.6f32 = 0.60000002, x 100 rounds to 60.000004 (the f32 next to 60), as the official
    // float32 code gives
    assert_eq!(s.precision20, (3.0f32 / 5.0) * 100.0);
    assert_eq!(s.norm_precision20, (4.0f32 / 5.0) * 100.0);
    assert!(close(s.precision20, 60.0, 1e-5) && close(s.norm_precision20, 80.0, 1e-5));
}

#[test]
fn rule7_rates_are_float32() {
    // GT x 3, one perfect row and two far ones: 1 row of 3 at each threshold below 1.0
    let (s, _) = scored(&[G10; 3], "10\t10\t10\t10\n100\t100\t10\t10\n100\t100\t10\t10\n");
    // the rate is the f32 division 1 / 3 = 0.33333334, not the f64 1 / 3 = 0.333...33
    assert_eq!(s.success_curve[0], 1.0f32 / 3.0);
    assert_ne!(f64::from(s.success_curve[0]), 1.0 / 3.0);
    // OP50 = 100 x that rate in f32 = 33.333332
    assert_eq!(s.op50, (1.0f32 / 3.0) * 100.0);
}

#[test]
fn rule7_a_dataset_score_is_the_mean_over_sequences_not_over_rows() {
    // A: GT (10, 10, 10, 10) x 2, both rows perfect: curve 1 below 1.0, precision 100
    // B: GT x 4, row 0 the GT, rows 1-3 at (100, 100, 10, 10) (IoU 0, centre error
    //    sqrt(2) * 90 = 127 px): curve 0.25 below 1.0, precision 25, normalised 25
    let (sa, _) = scored(&[G10; 2], "10\t10\t10\t10\n10\t10\t10\t10\n");
    let (sb, _) = scored(
        &[G10; 4],
        "10\t10\t10\t10\n100\t100\t10\t10\n100\t100\t10\t10\n100\t100\t10\t10\n",
    );
    assert_eq!(sb.success_curve, curve(&[(20, 0.25), (1, 0.0)]));
    let m = metrics::aggregate(&[sa, sb]);
    // mean over sequences: curve (1 + 0.25) / 2 = 0.625 below 1.0;
    // AUC = 20 * 62.5 / 21 = 1250 / 21 = 59.523810; OP50 = OP75 = 62.5
    assert_eq!(m.success_curve, curve(&[(20, 0.625), (1, 0.0)]));
    assert_eq!(m.auc, 1250.0 / 21.0);
    assert_eq!((m.op50, m.op75), (62.5, 62.5));
    // precision (100 + 25) / 2 = 62.5 (the official mean of the fractions, (1 + 0.25) / 2 x 100,
    // is the same number here)
    assert_eq!((m.precision20, m.norm_precision20), (62.5, 62.5));
    // pooled over the 6 rows it would be 3 / 6 = 0.5 and AUC 1000 / 21 = 47.62: not that
    assert_ne!(m.auc, 1000.0 / 21.0);
    // the `pingpong eval` table's overall row is this mean
    let t = evaluation::table(vec![("a".into(), sa), ("b".into(), sb)]);
    assert_eq!(t.overall, m);
    assert_eq!(
        t.csv(),
        "sequence,auc,op50,op75,precision20,norm_precision20\n\
         a,95.24,100.00,100.00,100.00,100.00\n\
         b,23.81,25.00,25.00,25.00,25.00\n\
         overall,59.52,62.50,62.50,62.50,62.50\n"
    );
}

// ---------------------------------------------------------------------------------------------
// Rule 8. Invalid GT rows: a row counts only when its GT x, y, w and h are all > 0 (so a box
// at x = 0 is invalid too); an invalid row scores IoU -1, centre error +inf and normalised
// error -1, and stays in the denominator (the official default, exclude_invalid_frames=False).
// So it never succeeds, is never precise, and always counts as normalised-precise (-1 <= 0.2).
// Source: lib/pytracking/pytracking/analysis/extract_results.py, calc_seq_err_robust (valid,
// the -1 / inf / -1 overwrite) and extract_results (seq_length = GT rows).
// ---------------------------------------------------------------------------------------------

#[test]
fn rule8_invalid_gt_rows_score_minus_one_and_stay_in_the_denominator() {
    // rows 1 (x = 0, a real box at the left edge) and 2 (w = 0) are invalid; the prediction
    // equals every valid GT row
    let gt = [G10, [0, 10, 10, 10], [10, 10, 0, 10], G10];
    let text = "10\t10\t10\t10\n0\t10\t10\t10\n10\t10\t10\t10\n10\t10\t10\t10\n";
    let e = metrics::row_errors(&gt, &rows_of(text)).unwrap();
    assert_eq!(e[0], (1.0, 0.0, 0.0));
    assert_eq!(
        e[1],
        (-1.0, f64::INFINITY, -1.0),
        "x = 0 is invalid, though row 1 matches it"
    );
    assert_eq!(e[2], (-1.0, f64::INFINITY, -1.0));
    let (s, _) = scored(&gt, text);
    // 2 valid rows of 4 succeed below 1.0: 0.5; AUC = 20 * 50 / 21 = 1000 / 21 = 47.619048
    assert_eq!(s.success_curve, curve(&[(20, 0.5), (1, 0.0)]));
    assert_eq!(s.auc, 1000.0 / 21.0);
    // precision 2 / 4 (inf is never <= 20); normalised 4 / 4 (-1 <= 0.2)
    assert_eq!((s.precision20, s.norm_precision20), (50.0, 100.0));
}

#[test]
fn rule8_an_invalid_gt_row_0_is_invalid_too() {
    // row 0 becomes the GT (0, 0, 10, 10), which is invalid: IoU -1; row 1 perfect: 1 of 2
    let (s, _) = scored(&[[0, 0, 10, 10], G10], "0\t0\t10\t10\n10\t10\t10\t10\n");
    assert_eq!(s.auc, 1000.0 / 21.0);
    assert_eq!((s.precision20, s.norm_precision20), (50.0, 100.0));
}

// ---------------------------------------------------------------------------------------------
// GT boxes: the official pipeline's scorer reads `groundtruth.txt`, which the preprocessing
// writes from `anno_t` with `%d` (truncation toward zero), so an `anno_t` box is scored
// truncated; `parse_annotations` truncates it so. (The stream dataset itself loads that file as
// float64 and never truncates: a `groundtruth.txt` with fractions, not one the preprocessing
// wrote, would be scored as its floats.)
// Sources: lib/event_utils_new/esot500_preprocess.py, preprocess_esot500 (np.savetxt fmt='%d');
// lib/pytracking/pytracking/evaluation/esot500Streamdataset.py, _construct_sequence.
// ---------------------------------------------------------------------------------------------

#[test]
fn gt_boxes_are_scored_as_the_preprocessing_writes_them() {
    // anno_t (10.5, 10, 10, 10) x 2 -> groundtruth.txt "10,10,10,10" x 2. Predicted (10.5, 10,
    // 10, 10): row 0 is the GT (IoU 1); row 1 overlaps 9.5 x 10 = 95 of 100 + 100 - 95 = 105,
    // IoU 0.905, which passes thresholds 0 ..= 0.90 (19 of 21) and fails 0.95 and 1.0. Rates:
    // 1 at 19 thresholds, 0.5 at 0.95, 0 at 1.0: AUC 100 * (19 + 0.5) / 21 = 1950 / 21 = 92.857
    let anno = "0.000 10.5 10 10 10\n0.002 10.5 10 10 10\n";
    let (_, gt) = dataset::parse_annotations(Path::new("anno_t/seq.txt"), anno).unwrap();
    assert_eq!(gt, vec![G10, G10]);
    let (s, _) = scored(&gt, "10.5\t10\t10\t10\n10.5\t10\t10\t10\n");
    assert_eq!(s.success_curve, curve(&[(19, 1.0), (1, 0.5), (1, 0.0)]));
    assert_eq!(s.auc, 1950.0 / 21.0);
}
