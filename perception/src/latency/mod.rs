//! Perception latency on the virtual clock: how long after sampling a cycle's output appears.
//!
//! STARE stamps each output at `t_in + latency`. The latency is either simulated (fixed, a
//! seeded normal profile, a speed distribution fitted to a paper's reported rates, or a
//! recorded trace replayed, so runs are reproducible bit for bit) or the measured wall time of
//! the tracker call scaled by a speed multiplier (to emulate a slower or faster machine).

mod speed;
mod trace;

pub use speed::{SpeedDistribution, SpeedStats};
pub use trace::{LatencyTrace, TraceError, TraceOrder, format_trace};

use std::time::Duration;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// How the latency of one perception cycle is obtained.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LatencyModel {
    Fixed {
        latency_us: i64,
    },
    /// N(mean, sigma) clipped to [min_us, max_us] (seeded).
    Profile {
        mean_us: f64,
        sigma_us: f64,
        min_us: i64,
        max_us: i64,
    },
    /// The measured wall time of the call times a speed multiplier (the only model that reads the wall clock).
    Measured {
        multiplier: f64,
    },
    /// Each cycle's speed (outputs per second) drawn from a Beta fitted to these statistics;
    /// latency = 1 / speed (seeded).
    Speed(SpeedStats),
    /// Latencies replayed from a recorded trace, in order or drawn (seeded).
    Trace(LatencyTrace),
}

/// A latency parameter out of its range: the field, the rule it breaks and its value.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field} must be {rule}, got {value}")]
pub struct LatencyError {
    pub field: &'static str,
    pub rule: String,
    pub value: String,
}

fn invalid(field: &'static str, rule: impl Into<String>, value: impl std::fmt::Display) -> Result<(), LatencyError> {
    Err(LatencyError {
        field,
        rule: rule.into(),
        value: value.to_string(),
    })
}

impl LatencyModel {
    /// Checks the parameters; the error names the field and its allowed range.
    pub fn validate(&self) -> Result<(), LatencyError> {
        match *self {
            LatencyModel::Fixed { latency_us } if latency_us < 0 => invalid("latency_us", ">= 0", latency_us),
            LatencyModel::Fixed { .. } => Ok(()),
            LatencyModel::Profile {
                mean_us,
                sigma_us,
                min_us,
                max_us,
            } => {
                if !(mean_us.is_finite() && mean_us > 0.0) {
                    invalid("mean_us", "finite and > 0", mean_us)
                } else if !(sigma_us.is_finite() && sigma_us >= 0.0) {
                    invalid("sigma_us", "finite and >= 0", sigma_us)
                } else if min_us < 1 {
                    invalid("min_us", ">= 1", min_us)
                } else if max_us < min_us {
                    invalid("max_us", format!(">= min_us ({min_us})"), max_us)
                } else {
                    Ok(())
                }
            }
            LatencyModel::Measured { multiplier } if !(multiplier.is_finite() && multiplier > 0.0) => {
                invalid("multiplier", "finite and > 0", multiplier)
            }
            LatencyModel::Measured { .. } => Ok(()),
            LatencyModel::Speed(stats) => stats.shape().map(|_| ()),
            LatencyModel::Trace(_) => Ok(()),
        }
    }

    /// The nominal mean latency (us) for reports: the profile's unclipped mean, a speed
    /// distribution's E[1 / speed], a trace's mean; `None` for a measured model, whose mean is
    /// only known after the run.
    pub fn mean_us(&self) -> Option<f64> {
        match self {
            LatencyModel::Fixed { latency_us } => Some(*latency_us as f64),
            LatencyModel::Profile { mean_us, .. } => Some(*mean_us),
            LatencyModel::Measured { .. } => None,
            LatencyModel::Speed(stats) => SpeedDistribution::new(*stats).ok().map(|d| d.mean_latency_us()),
            LatencyModel::Trace(t) => Some(t.mean_us()),
        }
    }
}

/// A latency model with its own random stream, so the latencies of one run do not depend on
/// how many random numbers any other component drew.
#[derive(Clone, Debug)]
pub struct Latency {
    model: LatencyModel,
    init_us: i64,
    rng: ChaCha8Rng,
    /// The fitted sampler of a `Speed` model.
    speed: Option<SpeedDistribution>,
    /// The next row of a `Trace` replayed in sequence.
    cursor: usize,
    /// Every cycle's latency so far, when kept (see [`Latency::keep_log`]).
    log: Option<Vec<i64>>,
}

impl Latency {
    /// Panics on an invalid model or a negative `init_us`: validate configuration first
    /// (with [`LatencyModel::validate`] or [`Latency::try_new`]).
    pub fn new(model: LatencyModel, init_us: i64, seed: u64) -> Self {
        match Self::try_new(model, init_us, seed) {
            Ok(l) => l,
            Err(msg) => panic!("invalid latency model: {msg}"),
        }
    }

    /// As [`new`](Self::new), returning the validation message instead of panicking.
    pub fn try_new(model: LatencyModel, init_us: i64, seed: u64) -> Result<Self, LatencyError> {
        model.validate()?;
        if init_us < 0 {
            invalid("init_us", ">= 0", init_us)?;
        }
        let speed = match &model {
            LatencyModel::Speed(stats) => Some(SpeedDistribution::new(*stats)?),
            _ => None,
        };
        Ok(Self {
            model,
            init_us,
            rng: ChaCha8Rng::seed_from_u64(seed),
            speed,
            cursor: 0,
            log: None,
        })
    }

    pub fn model(&self) -> &LatencyModel {
        &self.model
    }

    /// Virtual latency of one cycle in whole microseconds (>= 1), given its measured wall time.
    /// The one exception is `Fixed { latency_us: 0 }`, a zero-latency oracle, which returns 0;
    /// the scheduler bounds its rate separately. Only `Measured` reads `measured`.
    pub fn cycle_us(&mut self, measured: Duration) -> i64 {
        let l = self.draw_us(measured);
        if let Some(log) = &mut self.log {
            log.push(l);
        }
        l
    }

    /// Keeps every cycle's latency from now on, to be written as a trace
    /// ([`format_trace`]) that a `Trace` model replays.
    pub fn keep_log(&mut self) {
        self.log.get_or_insert_with(Vec::new);
    }

    /// The latencies kept since [`Latency::keep_log`] (emptied).
    pub fn take_log(&mut self) -> Vec<i64> {
        self.log.as_mut().map(std::mem::take).unwrap_or_default()
    }

    fn draw_us(&mut self, measured: Duration) -> i64 {
        match &self.model {
            LatencyModel::Speed(stats) => {
                let hz = self
                    .speed
                    .as_ref()
                    .expect("built with the model")
                    .sample_hz(&mut self.rng);
                let (lo, hi) = ((1e6 / stats.max_hz).round(), (1e6 / stats.min_hz).round());
                ((1e6 / hz).round().clamp(lo, hi) as i64).max(1)
            }
            LatencyModel::Trace(t) => {
                let rows = t.latencies_us();
                let k = match t.order() {
                    TraceOrder::Sequence => {
                        let k = self.cursor % rows.len();
                        self.cursor += 1;
                        k
                    }
                    TraceOrder::Draw => self.rng.random_range(0..rows.len()),
                };
                rows[k]
            }
            &LatencyModel::Fixed { latency_us } => latency_us,
            &LatencyModel::Profile {
                mean_us,
                sigma_us,
                min_us,
                max_us,
            } => {
                let z: f64 = self.rng.sample(StandardNormal);
                let x = (mean_us + sigma_us * z).clamp(min_us as f64, max_us as f64);
                (x.round() as i64).clamp(min_us, max_us)
            }
            &LatencyModel::Measured { multiplier } => {
                ((measured.as_secs_f64() * 1e6 * multiplier).round() as i64).max(1)
            }
        }
    }

    /// The one-off cost of initialising the tracker (us).
    pub fn init_us(&self) -> i64 {
        self.init_us
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile(mean_us: f64, sigma_us: f64, min_us: i64, max_us: i64) -> LatencyModel {
        LatencyModel::Profile {
            mean_us,
            sigma_us,
            min_us,
            max_us,
        }
    }

    fn draws(model: LatencyModel, seed: u64, n: usize) -> Vec<i64> {
        let mut l = Latency::new(model, 0, seed);
        (0..n).map(|_| l.cycle_us(Duration::ZERO)).collect()
    }

    fn mean_std(v: &[i64]) -> (f64, f64) {
        let n = v.len() as f64;
        let m = v.iter().map(|&x| x as f64).sum::<f64>() / n;
        let var = v.iter().map(|&x| (x as f64 - m).powi(2)).sum::<f64>() / (n - 1.0);
        (m, var.sqrt())
    }

    #[test]
    fn same_seed_same_sequence_different_seed_differs() {
        let m = profile(15_000.0, 3_000.0, 1, 1_000_000);
        assert_eq!(draws(m.clone(), 42, 100), draws(m.clone(), 42, 100));
        let (a, b) = (draws(m.clone(), 42, 100), draws(m, 43, 100));
        // two independent N(15000, 3000) integer draws coincide with probability ~1e-4 each
        assert!(a.iter().zip(&b).filter(|(x, y)| x == y).count() < 5);
    }

    #[test]
    fn unclipped_profile_has_the_normal_mean_and_std() {
        // bounds 5 sigma away: the clipped mass is 3e-7, so this is the plain normal
        let (mu, sigma, n) = (15_000.0, 3_000.0, 20_000);
        let (m, s) = mean_std(&draws(profile(mu, sigma, 1, 30_000), 1, n));
        let se_mean = sigma / (n as f64).sqrt(); // 21.2 us
        let se_std = sigma / (2.0 * n as f64).sqrt(); // 15.0 us
        assert!((m - mu).abs() < 3.0 * se_mean, "mean {m}");
        assert!((s - sigma).abs() < 3.0 * se_std, "std {s}");
    }

    #[test]
    fn clipped_profile_matches_the_censored_normal() {
        // clip at mu +- 1 sigma. With Phi(1) = 0.841344746 and phi(1) = 0.241970725 (normal
        // table), for Y = clip(Z, -1, 1): E[Y] = 0 by symmetry; the mass at each bound is
        // q = 1 - Phi(1); E[Y^2] = (1 - 2q) - 2 phi(1) + 2q; E[Y^4] = 3 (1 - 2q - 2 phi(1)) - 2 phi(1) + 2q.
        let (big_phi, small_phi): (f64, f64) = (0.841_344_746_068_543, 0.241_970_724_519_143);
        let q = 1.0 - big_phi;
        let inner2 = 1.0 - 2.0 * q - 2.0 * small_phi; // E[Z^2; |Z| < 1]
        let var_y = inner2 + 2.0 * q;
        let m4_y = 3.0 * inner2 - 2.0 * small_phi + 2.0 * q;
        let (mu, sigma, n) = (20_000.0, 4_000.0, 20_000usize);
        let v = draws(profile(mu, sigma, 16_000, 24_000), 2, n);
        assert!(v.iter().all(|&x| (16_000..=24_000).contains(&x)), "clip bounds hold");
        let (m, s) = mean_std(&v);
        let nf = n as f64;
        let std_y = var_y.sqrt(); // 0.7184
        let se_mean = sigma * std_y / nf.sqrt();
        // delta method: SE(s) = sqrt(mu4 - var^2) / (2 std sqrt(n))
        let se_std = sigma * (m4_y - var_y * var_y).sqrt() / (2.0 * std_y * nf.sqrt());
        assert!((m - mu).abs() < 3.0 * se_mean, "mean {m} vs {mu} (se {se_mean})");
        assert!(
            (s - sigma * std_y).abs() < 3.0 * se_std,
            "std {s} vs {} (se {se_std})",
            sigma * std_y
        );
        // the mass at each bound is a binomial proportion q = 0.1587
        let se_q = (q * (1.0 - q) / nf).sqrt();
        for bound in [16_000, 24_000] {
            let frac = v.iter().filter(|&&x| x == bound).count() as f64 / nf;
            assert!((frac - q).abs() < 3.0 * se_q, "mass {frac} at {bound}");
        }
    }

    #[test]
    fn fixed_and_measured_are_exact() {
        let mut f = Latency::new(LatencyModel::Fixed { latency_us: 15_000 }, 26_000, 0);
        assert_eq!(f.cycle_us(Duration::from_millis(3)), 15_000);
        assert_eq!(f.init_us(), 26_000);
        let mut zero = Latency::new(LatencyModel::Fixed { latency_us: 0 }, 0, 0);
        assert_eq!(zero.cycle_us(Duration::from_secs(1)), 0);
        let mut m = Latency::new(LatencyModel::Measured { multiplier: 2.5 }, 0, 0);
        assert_eq!(m.cycle_us(Duration::from_micros(4_000)), 10_000);
        assert_eq!(m.cycle_us(Duration::from_nanos(1_234_400)), 3_086); // 3086.0 us
        assert_eq!(m.cycle_us(Duration::ZERO), 1, "at least one microsecond");
    }

    #[test]
    fn a_speed_model_draws_rates_with_the_fitted_moments() {
        // the 23.0 Hz condition of Fig. 5c: mean 23.0, std 4.7 on [12.4, 37.0]
        let stats = SpeedStats {
            mean_hz: 23.0,
            std_hz: 4.7,
            min_hz: 12.4,
            max_hz: 37.0,
        };
        let n = 50_000;
        let lat = draws(LatencyModel::Speed(stats), 9, n);
        let hz: Vec<f64> = lat.iter().map(|&l| 1e6 / l as f64).collect();
        let m = hz.iter().sum::<f64>() / n as f64;
        let s = (hz.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        // the SEs of a sample mean and std (the Beta's kurtosis is below the normal's, so the
        // normal SE of the std is conservative); whole-us rounding moves a rate by < 0.001 Hz
        assert!((m - 23.0).abs() < 4.0 * 4.7 / (n as f64).sqrt(), "mean {m}");
        assert!((s - 4.7).abs() < 4.0 * 4.7 / (2.0 * n as f64).sqrt(), "std {s}");
        let (lo, hi) = (
            hz.iter().cloned().fold(f64::MAX, f64::min),
            hz.iter().cloned().fold(0.0, f64::max),
        );
        assert!(lo >= 12.4 - 1e-3 && hi <= 37.0 + 1e-3, "support {lo} {hi}");
        let mean_lat = lat.iter().sum::<i64>() as f64 / n as f64;
        let nominal = LatencyModel::Speed(stats).mean_us().unwrap();
        assert!(
            (mean_lat - nominal).abs() < 0.01 * nominal,
            "{mean_lat} vs E[1/S] {nominal}"
        );
    }

    #[test]
    fn a_trace_replays_in_sequence_or_draws_its_rows() {
        let t = |order| LatencyTrace::new(vec![10_000, 20_000, 90_000], order).unwrap();
        let seq = draws(LatencyModel::Trace(t(TraceOrder::Sequence)), 1, 7);
        assert_eq!(seq, [10_000, 20_000, 90_000, 10_000, 20_000, 90_000, 10_000]);
        let model = LatencyModel::Trace(t(TraceOrder::Draw));
        let n = 30_000;
        let d = draws(model.clone(), 4, n);
        assert_eq!(d, draws(model.clone(), 4, n), "seeded");
        assert_ne!(d, draws(model, 5, n));
        for row in [10_000, 20_000, 90_000] {
            // each row a binomial(n, 1/3) share: SE 0.0027
            let f = d.iter().filter(|&&x| x == row).count() as f64 / n as f64;
            assert!((f - 1.0 / 3.0).abs() < 0.011, "{row}: {f}");
        }
        assert!(LatencyTrace::new(vec![], TraceOrder::Draw).is_none());
        assert!(LatencyTrace::new(vec![5, 0], TraceOrder::Draw).is_none());
    }

    #[test]
    fn validate_names_the_field() {
        let bad = [
            (LatencyModel::Fixed { latency_us: -1 }, "latency_us"),
            (profile(0.0, 1.0, 1, 10), "mean_us"),
            (profile(5.0, -1.0, 1, 10), "sigma_us"),
            (profile(5.0, 1.0, 0, 10), "min_us"),
            (profile(5.0, 1.0, 5, 4), "max_us"),
            (LatencyModel::Measured { multiplier: 0.0 }, "multiplier"),
            (LatencyModel::Measured { multiplier: f64::NAN }, "multiplier"),
        ];
        for (m, field) in bad {
            let e = m.validate().unwrap_err();
            assert_eq!(e.field, field);
            assert!(e.to_string().starts_with(field), "{e}");
        }
        assert!(profile(5.0, 0.0, 5, 5).validate().is_ok());
        assert!(Latency::try_new(LatencyModel::Fixed { latency_us: 1 }, -1, 0).is_err());
        assert_eq!(profile(19_000.0, 0.0, 1, 99_999).mean_us(), Some(19_000.0));
        assert_eq!(LatencyModel::Measured { multiplier: 1.0 }.mean_us(), None);
    }
}
