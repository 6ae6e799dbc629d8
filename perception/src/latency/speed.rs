//! A tracker's per-cycle speed as a distribution in speed space (outputs per second), fitted
//! to the four numbers a paper reports: mean, std, min and max of the measured rate.
//!
//! The family is the four-parameter Beta on [min, max], fitted by the method of moments
//! (docs/latency.md): its support is exactly the reported range, its mean and std are the
//! reported ones in closed form (no numerical fit, no hard-coded draws), and its skew follows
//! from where the mean sits in the range, as the measured speeds' does (Fig. 5c's 40 Hz
//! frames condition: mean 39.9 Hz in [19.0, 83.7], a long fast tail). A normal or log-normal
//! would need truncation and a numerical fit to hit both moments and still fix the skew's
//! sign; the Beta needs neither.

use super::LatencyError;
use rand_distr::{Beta, Distribution};

/// Speed statistics in Hz: a per-cycle output rate with this mean and std on [min, max].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SpeedStats {
    pub mean_hz: f64,
    pub std_hz: f64,
    pub min_hz: f64,
    pub max_hz: f64,
}

/// The fitted distribution: `min + (max - min) X` with X ~ Beta(alpha, beta), or the mean
/// itself when the std is zero.
#[derive(Clone, Debug)]
pub struct SpeedDistribution {
    stats: SpeedStats,
    /// (alpha, beta) and the sampler; `None` for a zero std (a constant speed).
    beta: Option<(f64, f64, Beta<f64>)>,
}

fn err(field: &'static str, rule: impl Into<String>, value: f64) -> LatencyError {
    LatencyError {
        field,
        rule: rule.into(),
        value: value.to_string(),
    }
}

impl SpeedStats {
    /// The Beta's shape (alpha, beta) by the method of moments, `None` for a zero std; the
    /// error names the field that makes the four numbers inconsistent.
    ///
    /// With m = (mean - min) / (max - min) and v = (std / (max - min))^2, a Beta with mean m
    /// and variance v has alpha = m k and beta = (1 - m) k, k = m (1 - m) / v - 1. Both are
    /// required >= 1: a single-peaked density that vanishes (or stays finite) at the bounds,
    /// as a measured speed histogram does; this bounds the std (see [`SpeedStats::max_std_hz`]).
    pub fn shape(&self) -> Result<Option<(f64, f64)>, LatencyError> {
        let SpeedStats {
            mean_hz,
            std_hz,
            min_hz,
            max_hz,
        } = *self;
        if !(min_hz.is_finite() && min_hz > 0.0) {
            return Err(err("min_hz", "finite and > 0", min_hz));
        }
        if !(max_hz.is_finite() && max_hz > min_hz) {
            return Err(err("max_hz", format!("finite and > min_hz ({min_hz})"), max_hz));
        }
        if !(mean_hz > min_hz && mean_hz < max_hz) {
            return Err(err(
                "mean_hz",
                format!("inside (min_hz, max_hz) = ({min_hz}, {max_hz})"),
                mean_hz,
            ));
        }
        let max_std = self.max_std_hz();
        if !(std_hz.is_finite() && std_hz >= 0.0 && std_hz <= max_std) {
            return Err(err(
                "std_hz",
                format!("in [0, {max_std:.4}] (a single-peaked speed density on [min_hz, max_hz] with this mean)"),
                std_hz,
            ));
        }
        if std_hz == 0.0 {
            return Ok(None);
        }
        let range = max_hz - min_hz;
        let m = (mean_hz - min_hz) / range;
        let v = (std_hz / range).powi(2);
        let k = m * (1.0 - m) / v - 1.0;
        // rounding at the bound max_std can leave a shape a hair under 1
        Ok(Some(((m * k).max(1.0), ((1.0 - m) * k).max(1.0))))
    }

    /// The largest std the mean and range allow with both shapes >= 1: k >= max(1/m, 1/(1-m)).
    pub fn max_std_hz(&self) -> f64 {
        let range = self.max_hz - self.min_hz;
        let m = (self.mean_hz - self.min_hz) / range;
        let k = (1.0 / m).max(1.0 / (1.0 - m));
        range * (m * (1.0 - m) / (k + 1.0)).sqrt()
    }
}

impl SpeedDistribution {
    pub fn new(stats: SpeedStats) -> Result<Self, LatencyError> {
        let beta = stats
            .shape()?
            .map(|(a, b)| (a, b, Beta::new(a, b).expect("shapes >= 1 are valid")));
        Ok(Self { stats, beta })
    }

    pub fn stats(&self) -> SpeedStats {
        self.stats
    }

    /// (alpha, beta), `None` for a constant speed.
    pub fn shape(&self) -> Option<(f64, f64)> {
        self.beta.map(|(a, b, _)| (a, b))
    }

    /// One cycle's speed (Hz).
    pub fn sample_hz<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        let s = &self.stats;
        match &self.beta {
            None => s.mean_hz,
            Some((_, _, d)) => s.min_hz + (s.max_hz - s.min_hz) * d.sample(rng),
        }
    }

    /// E[1 / speed] in us: the mean latency, which is not 1 / the mean speed (Jensen). The
    /// Beta has no closed form for it; a 4096-point midpoint rule on the unnormalised density
    /// (bounded, since both shapes are >= 1) is exact to ~1e-7 relative.
    pub fn mean_latency_us(&self) -> f64 {
        let s = &self.stats;
        let Some((a, b, _)) = self.beta else {
            return 1e6 / s.mean_hz;
        };
        let n = 4096;
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..n {
            let x = (i as f64 + 0.5) / n as f64;
            let w = x.powf(a - 1.0) * (1.0 - x).powf(b - 1.0);
            num += w * 1e6 / (s.min_hz + (s.max_hz - s.min_hz) * x);
            den += w;
        }
        num / den
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn stats(mean_hz: f64, std_hz: f64, min_hz: f64, max_hz: f64) -> SpeedStats {
        SpeedStats {
            mean_hz,
            std_hz,
            min_hz,
            max_hz,
        }
    }

    #[test]
    fn the_fit_reproduces_mean_and_std_in_closed_form() {
        // Fig. 5c's 55.3 Hz condition: m = 44.7 / 84.4, v = (17.2 / 84.4)^2, k = 4.998
        let s = stats(55.3, 17.2, 10.6, 95.0);
        let (a, b) = s.shape().unwrap().unwrap();
        assert!((a - 2.6468).abs() < 1e-3 && (b - 2.3508).abs() < 1e-3, "{a} {b}");
        // Beta moments: mean a / (a + b), variance a b / ((a + b)^2 (a + b + 1))
        let r = 84.4;
        assert!((10.6 + r * a / (a + b) - 55.3).abs() < 1e-9);
        let var = a * b / ((a + b).powi(2) * (a + b + 1.0));
        assert!((r * var.sqrt() - 17.2).abs() < 1e-9);
    }

    #[test]
    fn inconsistent_statistics_name_their_field() {
        for (s, field) in [
            (stats(55.3, 17.2, 0.0, 95.0), "min_hz"),
            (stats(55.3, 17.2, 10.6, 10.0), "max_hz"),
            (stats(95.0, 17.2, 10.6, 95.0), "mean_hz"),
            (stats(55.3, -1.0, 10.6, 95.0), "std_hz"),
            (stats(55.3, f64::NAN, 10.6, 95.0), "std_hz"),
            // the range's half-width is the std of a two-point distribution, far past a peak
            (stats(55.3, 40.0, 10.6, 95.0), "std_hz"),
        ] {
            assert_eq!(s.shape().unwrap_err().field, field, "{s:?}");
        }
        let at_bound = stats(55.3, 0.0, 10.6, 95.0);
        let bound = at_bound.max_std_hz();
        let (a, b) = stats(55.3, bound, 10.6, 95.0).shape().unwrap().unwrap();
        assert!(
            (a.min(b) - 1.0).abs() < 1e-9,
            "at the bound the smaller shape is 1: {a} {b}"
        );
        assert_eq!(at_bound.shape().unwrap(), None, "zero std: a constant speed");
    }

    #[test]
    fn the_mean_latency_is_the_expectation_of_one_over_speed() {
        let d = SpeedDistribution::new(stats(55.3, 17.2, 10.6, 95.0)).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| 1e6 / d.sample_hz(&mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        let q = d.mean_latency_us();
        assert!((mean - q).abs() < 4.0 * sd / (n as f64).sqrt(), "{mean} vs {q}");
        // Jensen: E[1/S] > 1/E[S] = 18.08 ms
        assert!(q > 1e6 / 55.3 + 1000.0, "{q}");
    }
}
