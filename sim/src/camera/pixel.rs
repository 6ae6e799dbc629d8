//! The DVS pixel (ESIM / v2e model, docs/reference.md §3): log intensity, a reference level
//! and ON/OFF thresholds, the photoreceptor low-pass. Everything here is per pixel and
//! independent of how the scene is rendered.

use super::round::fast_ceil;

/// `eps` of `L = ln(eps + I)`: keeps the log finite for a black pixel.
pub(super) const LOG_EPS: f64 = 1e-3;
/// A threshold counts as reached within this many log units. A pixel the ball leaves returns
/// exactly to the background's `L`, which its last OFF level equals up to float rounding: the
/// tolerance makes that last OFF event fire deterministically, so every pass of the ball
/// leaves its pixels' references at the background (ON count == OFF count per pixel).
pub(super) const LEVEL_TOL: f64 = 1e-9;
/// v2e's photoreceptor cutoff scaling: `f_cut(I) = f_max (I + 20/255) / (1 + 20/255)`, with
/// `I = 1` the full-white intensity (v2e: `(DN + 20) / 275`).
pub(super) const LOWPASS_DARK_OFFSET: f64 = 20.0 / 255.0;

/// `L = ln(eps + I)`.
#[inline]
pub(super) fn log_intensity(intensity: f64) -> f64 {
    (LOG_EPS + intensity).ln()
}

/// One render segment of a pixel: log intensity `la` at `ta_us`, `lb` at `tb_us`, and how it
/// goes between.
#[derive(Clone, Copy, Debug)]
pub(super) struct Segment {
    pub ta_us: f64,
    pub la: f64,
    pub tb_us: f64,
    pub lb: f64,
    pub ramp: Ramp,
}

/// How a segment's log intensity goes from its start to its end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Ramp {
    /// Linear in `L` (the exact model's, between renders half a pixel of motion apart).
    Log,
    /// Linear in the intensity `eps + I`, from `ea` to `eb` (`L` = its log): an edge's coverage
    /// ramp across a pixel, which the fast model renders as one segment, is linear in the
    /// intensity, and most of its log change comes where the intensity is lowest.
    Intensity { ea: f64, eb: f64 },
}

impl Segment {
    /// The interpolation's level at `t_us` (clamped into the segment).
    fn level_at(&self, t_us: f64) -> f64 {
        let span = self.tb_us - self.ta_us;
        if span <= 0.0 {
            return self.lb;
        }
        let s = ((t_us - self.ta_us) / span).clamp(0.0, 1.0);
        match self.ramp {
            Ramp::Log => self.la + (self.lb - self.la) * s,
            Ramp::Intensity { ea, eb } => (ea + (eb - ea) * s).ln(),
        }
    }

    /// The instant (us) at which the interpolation reaches `level`, clamped into the segment
    /// (a level already passed at `ta` crosses at `ta`).
    fn crossing_time_us(&self, level: f64) -> f64 {
        let frac = match self.ramp {
            _ if self.lb == self.la => 1.0,
            Ramp::Log => (level - self.la) / (self.lb - self.la),
            Ramp::Intensity { ea, eb } => (level.exp() - ea) / (eb - ea),
        };
        self.ta_us + frac.clamp(0.0, 1.0) * (self.tb_us - self.ta_us)
    }
}

/// No refractory hold pending (see [`PixelState::hold_end_us`]).
pub(super) const NO_HOLD: f64 = f64::NEG_INFINITY;

/// Fires one pixel's threshold crossings over one segment, in time order, updating its
/// reference `l_ref`; `emit(t_us, on)` receives each crossing's exact (unrounded) time.
/// Since `L` is linear (monotone) in a segment, its crossings are all ON or all OFF, except
/// when the segment starts beyond a threshold (a discontinuity), which this also handles.
///
/// The refractory hold (the pixel circuit's rule, `hold_us` > 0): after an event the pixel's
/// reset switch stays closed for `hold_us`, the reference follows the input, and the period
/// ends with the reference at the input's level then (`hold_end_us` marks a reset still to
/// come). With `hold_us` = 0 the reference moves by one threshold per crossing (ESIM's rule:
/// the refractory period then drops events after the fact). Without a hold, whether anything
/// fires depends on `lb` alone: a segment whose end lies within `(l_ref - C_off, l_ref + C_on)`
/// is silent whatever `la` is.
#[inline]
pub(super) fn pixel_crossings(
    l_ref: &mut f64,
    hold_end_us: &mut f64,
    seg: Segment,
    (c_on, c_off): (f64, f64),
    hold_us: f64,
    mut emit: impl FnMut(f64, bool),
) {
    loop {
        if *hold_end_us != NO_HOLD {
            if *hold_end_us >= seg.tb_us {
                return; // held to the segment's end and beyond
            }
            // (a hold that ended before the segment ended where the input was `la`)
            *l_ref = seg.level_at(hold_end_us.max(seg.ta_us));
            *hold_end_us = NO_HOLD;
        }
        let (level, on) = if seg.lb - *l_ref >= c_on - LEVEL_TOL {
            (*l_ref + c_on, true)
        } else if *l_ref - seg.lb >= c_off - LEVEL_TOL {
            (*l_ref - c_off, false)
        } else {
            return;
        };
        let t = seg.crossing_time_us(level);
        emit(t, on);
        *l_ref = level;
        if hold_us > 0.0 {
            *hold_end_us = t + hold_us;
        }
    }
}

/// The mutable state of one pixel.
#[derive(Clone, Copy, Debug)]
pub(super) struct PixelState {
    pub l_ref: f64,
    /// Photoreceptor output `Lf` at `tf_us` (equal to `l_in` without low-pass).
    pub lf: f64,
    pub tf_us: f64,
    /// The input `L` since `tf_us`, constant until the pixel is rendered again.
    pub l_in: f64,
    /// The linear intensity of `l_in`.
    pub i_in: f64,
    pub c_on: f64,
    pub c_off: f64,
    pub in_active: bool,
    /// Its render is deferred: the ball's smooth interior covers it, its input ramps from
    /// `l_in` at `tf_us` to whatever it is at its next render (see `interior_step_px`).
    pub deferred: bool,
    /// The end (us) of the refractory hold after its last event, when the reference is reset
    /// to the photoreceptor's output there ([`NO_HOLD`]: no reset pending).
    pub hold_end_us: f64,
}

/// Whether a pixel with constant input still has a crossing (or a hold's reset) ahead.
pub(super) fn has_pending_crossing(px: &PixelState) -> bool {
    px.hold_end_us != NO_HOLD || px.l_in - px.l_ref >= px.c_on - LEVEL_TOL || px.l_ref - px.l_in >= px.c_off - LEVEL_TOL
}

/// Photoreceptor time constant (us) at linear intensity `i` (v2e: the cutoff rises with
/// intensity): `tau = 1 / (2 pi f_cut(I))`.
#[inline]
pub(super) fn lowpass_tau_us(cutoff_hz: f64, i: f64) -> f64 {
    let f = cutoff_hz * (i.max(0.0) + LOWPASS_DARK_OFFSET) / (1.0 + LOWPASS_DARK_OFFSET);
    1e6 / (2.0 * std::f64::consts::PI * f)
}

/// The low-pass tail of a pixel whose input is the constant `l_in` from `tf_us` on:
/// `Lf(t) = l_in + (lf - l_in) exp(-(t - tf) / tau)`. Fires its crossings up to `t_end_us`
/// at their exact instants (a level within `LEVEL_TOL` of `l_in` counts as reached when `Lf`
/// is within `LEVEL_TOL` of it), then moves the state to `t_end_us`. Returns the instant of
/// the next crossing (or hold's end) after `t_end_us` (infinite if none is pending).
/// `hold_us`: the refractory hold, as in [`pixel_crossings`].
pub(super) fn settle(
    px: &mut PixelState,
    t_end_us: f64,
    tau_us: f64,
    hold_us: f64,
    emit: impl FnMut(f64, bool),
) -> f64 {
    let next_us = tail_crossings(px, t_end_us, tau_us, hold_us, emit);
    if t_end_us > px.tf_us {
        px.lf = px.l_in + (px.lf - px.l_in) * (-(t_end_us - px.tf_us) / tau_us).exp();
        px.tf_us = t_end_us;
    }
    next_us
}

/// [`settle`]'s crossings alone: the state stays anchored at `tf_us` (exact as it is, the tail
/// being a closed form from there), only the reference moves.
pub(super) fn tail_crossings(
    px: &mut PixelState,
    t_end_us: f64,
    tau_us: f64,
    hold_us: f64,
    mut emit: impl FnMut(f64, bool),
) -> f64 {
    let (t0, d0) = (px.tf_us, px.lf - px.l_in);
    loop {
        if px.hold_end_us != NO_HOLD {
            if px.hold_end_us > t_end_us {
                break px.hold_end_us;
            }
            // the reference takes the output at the hold's end
            px.l_ref = px.l_in + d0 * (-(px.hold_end_us - t0).max(0.0) / tau_us).exp();
            px.hold_end_us = NO_HOLD;
        }
        let (target, on) = if px.l_in - px.l_ref >= px.c_on - LEVEL_TOL {
            (px.l_ref + px.c_on - px.l_in, true)
        } else if px.l_ref - px.l_in >= px.c_off - LEVEL_TOL {
            (px.l_ref - px.c_off - px.l_in, false)
        } else {
            break f64::INFINITY;
        };
        let s = if on {
            if d0 >= target - LEVEL_TOL {
                0.0
            } else {
                tau_us * (d0 / target.min(-LEVEL_TOL)).ln()
            }
        } else if d0 <= target + LEVEL_TOL {
            0.0
        } else {
            tau_us * (d0 / target.max(LEVEL_TOL)).ln()
        };
        let t = t0 + s.max(0.0);
        if t > t_end_us {
            break t;
        }
        emit(t, on);
        px.l_ref += if on { px.c_on } else { -px.c_off };
        if hold_us > 0.0 {
            px.hold_end_us = t + hold_us;
        }
    }
}

/// The photoreceptor's rate `1 / tau` (per us) at linear intensity `i` is `k (I + 20/255)`
/// with this `k` (one multiply per pixel where [`lowpass_tau_us`] divides twice).
#[inline]
pub(super) fn lowpass_rate_scale(cutoff_hz: f64) -> f64 {
    2.0 * std::f64::consts::PI * 1e-6 * cutoff_hz / (1.0 + LOWPASS_DARK_OFFSET)
}

/// The low-pass over one render segment of length `h_us` whose input ramps linearly from `la`
/// to `lb`, at rate `1 / tau = k (I + 20/255)` with `I` the segment's mean intensity: the exact
/// response `Lf(tb) = lb - g tau + (Lf(ta) - la + g tau) exp(-h / tau)`, `g = (lb - la) / h`.
#[inline]
pub(super) fn lowpass_ramp(lf_a: f64, la: f64, lb: f64, h_us: f64, rate_scale: f64, i_mean: f64) -> f64 {
    let h_rate = h_us * rate_scale * (i_mean.max(0.0) + LOWPASS_DARK_OFFSET);
    lowpass_ramp_decay(lf_a, la, lb, h_rate, (-h_rate).exp())
}

/// [`lowpass_ramp`] given `h / tau` and its decay `exp(-h / tau)`.
#[inline]
pub(super) fn lowpass_ramp_decay(lf_a: f64, la: f64, lb: f64, h_rate: f64, decay: f64) -> f64 {
    let g_tau = (lb - la) / h_rate; // g tau = (lb - la) / (h / tau)
    lb - g_tau + (lf_a - la + g_tau) * decay
}

/// A pixel whose low-pass output is still moving towards its constant input: its tail's
/// anchor (`tf_us` when `next_us` was computed) and the instant of its next crossing.
#[derive(Clone, Copy, Debug)]
pub(super) struct Tail {
    pub i: u32,
    pub anchor_us: f64,
    pub next_us: f64,
}

/// The pixel circuit's parameters for [`render_pixel`]: the photoreceptor's cutoff (Hz, 0 =
/// none), rate scale, and the longest piece (us) of a segment over which its output is
/// interpolated linearly; the refractory hold (us, 0 = none: see [`pixel_crossings`]).
pub(super) struct Circuit {
    pub cutoff: f64,
    pub rate_scale: f64,
    pub piece_us: f64,
    pub hold_us: f64,
    /// Without the low-pass, a render's input is linear in the intensity rather than in its
    /// log ([`Ramp::Intensity`]: the fast model's compressed edge ramps).
    pub intensity_ramps: bool,
}

/// Renders pixel `i` over `[ta_us, tb_us]`, its input ramping from `a` to `b` (each linear and
/// log intensity): the low-pass first (its tail up to `ta` if the pixel was left since), then
/// the threshold crossings, each passed to `emit` with its exact time.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(super) fn render_pixel(
    px: &mut PixelState,
    i: usize,
    ta_us: f64,
    tb_us: f64,
    (ia, la): (f64, f64),
    (ib, lb): (f64, f64),
    lp: &Circuit,
    active: &mut Vec<Tail>,
    emit: &mut impl FnMut(f64, bool),
) {
    let seg = if lp.cutoff > 0.0 {
        if px.tf_us < ta_us {
            settle(px, ta_us, lowpass_tau_us(lp.cutoff, px.i_in), lp.hold_us, &mut *emit);
        }
        // A deferred stretch's output bends (it lags its ramping input): solved in closed form
        // at render-step pieces, each crossing interpolated within its piece.
        let (lf_a, t0) = if tb_us - ta_us > lp.piece_us {
            // n equal pieces; the intensity ramps linearly, so the pieces' rates `h / tau`
            // rise in equal steps and their decays are a geometric sequence (two exps).
            debug_assert!(ia >= 0.0 && ib >= 0.0, "intensities are never negative");
            let n = fast_ceil((tb_us - ta_us) / lp.piece_us) as usize;
            let inv_n = 1.0 / n as f64;
            let (dt, dl, di) = ((tb_us - ta_us) * inv_n, (lb - la) * inv_n, (ib - ia) * inv_n);
            let h_scale = dt * lp.rate_scale;
            let (rate0, d_rate) = (h_scale * (ia + 0.5 * di + LOWPASS_DARK_OFFSET), h_scale * di);
            let (mut decay, ratio) = ((-rate0).exp(), (-d_rate).exp());
            let (mut lf_a, mut t0, mut l0) = (px.lf, ta_us, la);
            for k in 1..n {
                let (t1, l1) = (ta_us + k as f64 * dt, la + k as f64 * dl);
                let lf = lowpass_ramp_decay(lf_a, l0, l1, rate0 + (k - 1) as f64 * d_rate, decay);
                pixel_crossings(
                    &mut px.l_ref,
                    &mut px.hold_end_us,
                    Segment {
                        ta_us: t0,
                        la: lf_a,
                        tb_us: t1,
                        lb: lf,
                        ramp: Ramp::Log,
                    },
                    (px.c_on, px.c_off),
                    lp.hold_us,
                    &mut *emit,
                );
                (lf_a, decay, t0, l0) = (lf, decay * ratio, t1, l1);
            }
            px.lf = lowpass_ramp_decay(lf_a, l0, lb, rate0 + (n - 1) as f64 * d_rate, decay);
            (lf_a, t0)
        } else {
            // a render step: one piece
            let lf_a = px.lf;
            px.lf = lowpass_ramp(lf_a, la, lb, tb_us - ta_us, lp.rate_scale, 0.5 * (ia + ib));
            (lf_a, ta_us)
        };
        Segment {
            ta_us: t0,
            la: lf_a,
            tb_us,
            lb: px.lf,
            ramp: Ramp::Log,
        }
    } else {
        px.lf = lb;
        let ramp = if lp.intensity_ramps {
            Ramp::Intensity {
                ea: LOG_EPS + ia,
                eb: LOG_EPS + ib,
            }
        } else {
            Ramp::Log
        };
        Segment {
            ta_us,
            la,
            tb_us,
            lb,
            ramp,
        }
    };
    (px.tf_us, px.l_in, px.i_in) = (tb_us, lb, ib);
    pixel_crossings(
        &mut px.l_ref,
        &mut px.hold_end_us,
        seg,
        (px.c_on, px.c_off),
        lp.hold_us,
        emit,
    );
    // A lagging output whose input sits within the thresholds of the reference fires nothing
    // as it settles (it moves monotonically inside that band): only a pending crossing makes
    // the tail active.
    if lp.cutoff > 0.0 && !px.in_active && (px.lf - lb).abs() > LEVEL_TOL && has_pending_crossing(px) {
        px.in_active = true;
        active.push(Tail {
            i: i as u32,
            anchor_us: f64::NAN,
            next_us: f64::NAN,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::output::event_timestamp_us;

    /// L(t) = L0 + g t, rendered in uneven segments: the k-th ON crossing is at k C / g
    /// exactly (the interpolation of a linear L is exact), so its timestamp ceil(t_k) is within
    /// [t_k, t_k + 1] us (the closed end: an integer t_k computed a rounding error above
    /// itself rounds up to t_k + 1). Same for darkening and OFF.
    #[test]
    fn uniform_log_ramp_fires_at_predicted_times() {
        let (l0, c) = (-1.9, 0.2);
        for &g_per_us in &[1e-3, -1e-3, 3.7e-4, -2.2e-3] {
            let mut l_ref = l0;
            let mut times = Vec::new();
            let l_at = |t: f64| l0 + g_per_us * t;
            let mut ta = 0.0;
            let mut step = 37.0;
            while ta < 20_000.0 {
                let tb = ta + step;
                let seg = Segment {
                    ta_us: ta,
                    la: l_at(ta),
                    tb_us: tb,
                    lb: l_at(tb),
                    ramp: Ramp::Log,
                };
                let mut hold_end = NO_HOLD;
                pixel_crossings(&mut l_ref, &mut hold_end, seg, (c, c), 0.0, |t, on| times.push((t, on)));
                ta = tb;
                step = if step > 300.0 { 37.0 } else { step * 1.7 };
            }
            let expected_n = (g_per_us.abs() * ta / c).floor() as usize;
            assert!(
                times.len() + 1 >= expected_n && times.len() <= expected_n,
                "{} vs {expected_n}",
                times.len()
            );
            for (k, &(t, on)) in times.iter().enumerate() {
                let t_k = (k + 1) as f64 * c / g_per_us.abs();
                assert_eq!(on, g_per_us > 0.0);
                let t_us = event_timestamp_us(t, (0, i64::MAX)) as f64;
                assert!(
                    t_us >= t_k - 1e-6 && t_us <= t_k + 1.0 + 1e-6,
                    "crossing {k}: {t_us} vs {t_k}"
                );
            }
        }
    }

    /// A pixel at rest at `l0` whose full-white input steps to `l1` at t = 0.
    fn stepped_pixel(l0: f64, l1: f64, c: f64) -> PixelState {
        PixelState {
            l_ref: l0,
            lf: l0,
            tf_us: 0.0,
            l_in: l1,
            i_in: 1.0,
            c_on: c,
            c_off: c,
            in_active: false,
            deferred: false,
            hold_end_us: NO_HOLD,
        }
    }

    /// The pixel circuit's refractory hold on a log ramp `L = L0 + r t` (no low-pass): the k-th
    /// event fires at `t_k = k C / r + (k - 1) T_r` (C / r to the first threshold; then each
    /// hold ends T_r later with the reference at the ramp's level there, one more C / r to
    /// the next), so over `[0, T]` there are `N = floor((T + T_r) / (T_r + C / r))`, and after
    /// the k-th hold the reference is `L0 + k (C + r T_r)`. C = 0.25, r = 125 /s, T_r = 5 ms,
    /// T = 106.5 ms: N = floor(111.5 / 7) = 15, the last at 100 ms. ESIM's rule on the same ramp
    /// crosses every 2 ms (53 crossings) and keeps one per period: at 2 + 6 m ms, 18 events.
    /// Rendered in uneven segments, so that holds end inside, at and across their bounds.
    #[test]
    fn the_refractory_hold_on_a_ramp_matches_the_closed_form() {
        use crate::camera::output::refractory_keeps;
        let (l0, c, r_per_us, t_r, t_end): (f64, f64, f64, f64, f64) = (-1.5, 0.25, 125e-6, 5_000.0, 106_500.0);
        let run = |hold_us: f64| {
            let (mut l_ref, mut hold_end, mut times, mut refs) = (l0, NO_HOLD, Vec::new(), Vec::new());
            let (mut ta, mut step) = (0.0f64, 370.0f64);
            while ta < t_end {
                let tb = (ta + step).min(t_end);
                let seg = Segment {
                    ta_us: ta,
                    la: l0 + r_per_us * ta,
                    tb_us: tb,
                    lb: l0 + r_per_us * tb,
                    ramp: Ramp::Log,
                };
                pixel_crossings(&mut l_ref, &mut hold_end, seg, (c, c), hold_us, |t, on| {
                    assert!(on);
                    times.push(t);
                });
                // the reference once each hold has ended (none pending at the segment's end)
                if hold_end == NO_HOLD && refs.len() < times.len() {
                    refs.push((times.len(), l_ref));
                }
                ta = tb;
                step = if step > 3_000.0 { 370.0 } else { step * 1.9 };
            }
            (times, refs)
        };
        let (times, refs) = run(t_r);
        assert_eq!(times.len(), 15);
        for (k, &t) in times.iter().enumerate() {
            let k = (k + 1) as f64;
            let want = k * c / r_per_us + (k - 1.0) * t_r;
            assert!((t - want).abs() < 1e-6, "event {k}: {t} vs {want}");
        }
        assert!((times[14] - 100_000.0).abs() < 1e-6);
        // (a reference read after a segment reflects every hold ended by then: each pending
        // reset applied, no event fired since)
        for &(k, l) in &refs {
            let want = l0 + k as f64 * (c + r_per_us * t_r);
            assert!((l - want).abs() < 1e-9, "after event {k}: reference {l} vs {want}");
        }
        assert!(refs.len() >= 5, "{refs:?}");
        // ESIM: every crossing moves the reference, the period drops events afterwards
        let (crossings, _) = run(0.0);
        assert_eq!(crossings.len(), 53);
        let mut last = i64::MIN / 2;
        let kept = crossings
            .iter()
            .filter(|&&t| refractory_keeps(&mut last, t.ceil() as i64, t_r as i64))
            .count();
        assert_eq!(kept, 18);
    }

    /// The hold on the photoreceptor's step response (input L0 -> L1 at t = 0, output
    /// `Lf = L1 - D exp(-t / tau)`, D = L1 - L0): with `E_k = exp(-t_k / tau)`, the first event
    /// has `E_1 = 1 - C / D` and each hold resets the reference to `Lf(t_k + T_r)`, so
    /// `E_{k+1} = E_k exp(-T_r / tau) - C / D` while positive. Settled in two pieces, the
    /// second starting inside a hold.
    #[test]
    fn the_refractory_hold_on_the_lowpass_tail_matches_the_closed_form() {
        let (l0, l1, c, t_r) = (-1.9, -0.05, 0.2, 300.0);
        let tau = lowpass_tau_us(300.0, 1.0);
        let mut px = stepped_pixel(l0, l1, c);
        let mut times = Vec::new();
        settle(&mut px, 700.0, tau, t_r, |t, on| times.push((t, on)));
        assert!(px.hold_end_us > 700.0, "the first piece ends inside a hold");
        settle(&mut px, 1e5, tau, t_r, |t, on| times.push((t, on)));
        let d = l1 - l0;
        let mut want = vec![1.0 - c / d];
        while let Some(&e) = want.last() {
            let next = e * (-t_r / tau).exp() - c / d;
            if next <= 0.0 {
                break;
            }
            want.push(next);
        }
        let want: Vec<f64> = want.iter().map(|e| -tau * e.ln()).collect();
        assert!(want.len() >= 3 && want.len() < 9, "{want:?}");
        assert_eq!(times.len(), want.len());
        for (&(t, on), w) in times.iter().zip(&want) {
            assert!(on && (t - w).abs() < 1e-6, "{t} vs {w}");
        }
        // the last hold's reset: the output T_r after the last event
        let last = times.last().unwrap().0;
        let want_ref = l1 - d * (-(last + t_r) / tau).exp();
        assert!(
            px.hold_end_us == NO_HOLD && (px.l_ref - want_ref).abs() < 1e-9,
            "{} vs {want_ref}",
            px.l_ref
        );
    }

    /// Photoreceptor low-pass: after a step of the input from L0 to L1 (constant after), the
    /// k-th ON crossing is at tau ln((L1 - L0) / (L1 - L0 - k C)) exactly; tau shrinks as the
    /// intensity rises (v2e), 300 Hz at full white.
    #[test]
    fn camera_lowpass_step_response_matches_closed_form() {
        let (l0, l1, c) = (-1.9, -0.05, 0.2);
        let tau = lowpass_tau_us(300.0, 1.0);
        assert!((tau - 1e6 / (2.0 * std::f64::consts::PI * 300.0)).abs() < 1e-9);
        assert!(lowpass_tau_us(300.0, 0.1) > 4.0 * tau);
        let mut px = stepped_pixel(l0, l1, c);
        let mut times = Vec::new();
        // In two pieces, to check that the tail resumes exactly.
        settle(&mut px, 700.0, tau, 0.0, |t, on| times.push((t, on)));
        settle(&mut px, 1e5, tau, 0.0, |t, on| times.push((t, on)));
        let n = ((l1 - l0) / c).floor() as usize;
        assert_eq!(times.len(), n);
        for (k, &(t, on)) in times.iter().enumerate() {
            let expected = tau * ((l1 - l0) / (l1 - l0 - (k + 1) as f64 * c)).ln();
            assert!(on && (t - expected).abs() < 1e-6, "crossing {k}: {t} vs {expected}");
        }
        assert!((px.lf - l1).abs() < 1e-12 && !has_pending_crossing(&px));
        // The crossings alone, the state left anchored: the same instants (to rounding).
        let mut anchored = stepped_pixel(l0, l1, c);
        let mut again = Vec::new();
        let next = tail_crossings(&mut anchored, 700.0, tau, 0.0, |t, on| again.push((t, on)));
        assert!(
            next > 700.0 && (next - times[again.len()].0).abs() < 1e-9,
            "next crossing {next}"
        );
        tail_crossings(&mut anchored, 1e5, tau, 0.0, |t, on| again.push((t, on)));
        assert!(
            again.len() == times.len()
                && again
                    .iter()
                    .zip(&times)
                    .all(|(a, b)| a.1 == b.1 && (a.0 - b.0).abs() < 1e-9)
        );
        assert!((anchored.tf_us, anchored.lf) == (0.0, l0) && !has_pending_crossing(&anchored));
    }

    /// A stretch's low-pass in pieces (the decays a geometric sequence) against a fine RK4
    /// integration of `dLf/dt = (L(t) - Lf) / tau(I(t))`, the input and its intensity ramping
    /// linearly: the output within 2e-3 log units (1 % of C: each piece takes `tau` at its mean
    /// intensity, measured ~7e-4 for a 0.15 -> 1 ramp in 50 us pieces) and every crossing
    /// within 1.5 us (linear within a piece; measured <= 0.8 us, under the 1 us clock); the
    /// last case fires nothing.
    #[test]
    fn camera_lowpass_stretch_matches_integration() {
        let (cutoff, c) = (300.0, 0.2);
        for (ia, ib, lag, fires) in [
            (0.15, 1.0, 0.0, true),
            (1.0, 0.15, 0.0, true),
            (0.4, 0.9, -0.3, true),
            (0.5, 0.56, 0.05, false),
        ] {
            let (la, lb) = (log_intensity(ia), log_intensity(ib));
            let (ta, tb, piece) = (0.0, 600.0, 50.0);
            let l_ref0 = la + lag;
            let mut px = PixelState {
                l_ref: l_ref0,
                lf: la + lag,
                tf_us: ta,
                l_in: la,
                i_in: ia,
                c_on: c,
                c_off: c,
                in_active: false,
                deferred: false,
                hold_end_us: NO_HOLD,
            };
            let lp = Circuit {
                cutoff,
                rate_scale: lowpass_rate_scale(cutoff),
                piece_us: piece,
                hold_us: 0.0,
                intensity_ramps: false,
            };
            let (mut got, mut active) = (Vec::new(), Vec::new());
            render_pixel(
                &mut px,
                0,
                ta,
                tb,
                (ia, la),
                (ib, lb),
                &lp,
                &mut active,
                &mut |t, on| got.push((t, on)),
            );
            // RK4 at 0.01 us; crossings by linear interpolation within a step
            let f = |t: f64, lf: f64| {
                let u = (t - ta) / (tb - ta);
                (la + u * (lb - la) - lf) / lowpass_tau_us(cutoff, ia + u * (ib - ia))
            };
            let (mut lf, mut l_ref, dt) = (la + lag, l_ref0, 0.01);
            let mut want = Vec::new();
            for k in 0..((tb - ta) / dt) as usize {
                let t = ta + k as f64 * dt;
                let k1 = f(t, lf);
                let k2 = f(t + 0.5 * dt, lf + 0.5 * dt * k1);
                let k3 = f(t + 0.5 * dt, lf + 0.5 * dt * k2);
                let k4 = f(t + dt, lf + dt * k3);
                let next = lf + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
                while next >= l_ref + c || next <= l_ref - c {
                    let (level, on) = if next >= l_ref + c {
                        (l_ref + c, true)
                    } else {
                        (l_ref - c, false)
                    };
                    want.push((t + dt * (level - lf) / (next - lf), on));
                    l_ref = level;
                }
                lf = next;
            }
            assert!((px.lf - lf).abs() < 2e-3, "{ia} -> {ib}: output {} vs {lf}", px.lf);
            assert_eq!(got.len(), want.len(), "{ia} -> {ib}: {got:?} vs {want:?}");
            assert!(got.len() >= 2 || !fires, "{ia} -> {ib}: {} crossings", got.len());
            let worst = got
                .iter()
                .zip(&want)
                .map(|(g, w)| (g.0 - w.0).abs())
                .fold(0.0, f64::max);
            println!(
                "{ia} -> {ib}: output {:.6} vs {lf:.6}, {} crossings, worst {worst:.3} us apart",
                px.lf,
                got.len()
            );
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    g.1 == w.1 && (g.0 - w.0).abs() < 1.5,
                    "{ia} -> {ib}: crossing at {:.2} us vs {:.2} us",
                    g.0,
                    w.0
                );
            }
        }
    }
}
