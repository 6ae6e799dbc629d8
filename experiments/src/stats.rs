//! Statistics of batches: Wilson score intervals and summary moments.

/// z for a two-sided 95 % interval.
const Z95: f64 = 1.959_963_984_540_054;

/// The Wilson score interval of k successes in n trials (Wilson 1927), 95 %.
pub fn wilson95(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = Z95 * Z95;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = Z95 * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// The central 95 % prediction interval of a binomial(n, p) count: the smallest k_lo with
/// P(X <= k_lo) >= 0.025 and the smallest k_hi with P(X <= k_hi) >= 0.975, so that at most
/// 2.5 % of the mass lies on either side outside [k_lo, k_hi].
pub fn binomial_prediction95(n: usize, p: f64) -> (usize, usize) {
    let p = p.clamp(0.0, 1.0);
    let mut cdf = 0.0;
    let mut lo = None;
    // pmf by the ratio P(k+1) / P(k) = (n - k) p / ((k + 1) (1 - p)), from P(0) = (1 - p)^n
    let mut pmf = (1.0 - p).powi(n as i32);
    for k in 0..=n {
        if k > 0 {
            pmf = if p >= 1.0 {
                if k == n { 1.0 } else { 0.0 }
            } else {
                pmf * (n - k + 1) as f64 * p / (k as f64 * (1.0 - p))
            };
        }
        cdf += pmf;
        if lo.is_none() && cdf >= 0.025 - 1e-12 {
            lo = Some(k);
        }
        if cdf >= 0.975 - 1e-12 {
            return (lo.unwrap_or(k), k);
        }
    }
    (lo.unwrap_or(n), n)
}

/// The one-sided two-proportion z statistic for "a/n_a < b/n_b" (pooled variance); the
/// difference is significant at 5 % when z > 1.645 (the normal's 95th percentile).
pub fn two_proportion_z(a: usize, n_a: usize, b: usize, n_b: usize) -> f64 {
    let (pa, pb) = (a as f64 / n_a as f64, b as f64 / n_b as f64);
    let pool = (a + b) as f64 / (n_a + n_b) as f64;
    let se = (pool * (1.0 - pool) * (1.0 / n_a as f64 + 1.0 / n_b as f64)).sqrt();
    if se == 0.0 { 0.0 } else { (pb - pa) / se }
}

/// McNemar's z for paired trials (the same launches under two conditions): with `b` pairs
/// where only the first condition succeeded and `c` where only the second did, the
/// continuity-corrected z = (c - b - 1) / sqrt(b + c) tests "the second succeeds more often"
/// (McNemar 1947; Edwards' correction). Zero when no pair is discordant.
pub fn mcnemar_z(b: usize, c: usize) -> f64 {
    if b + c == 0 {
        return 0.0;
    }
    // (f64::signum(0.0) is 1: the correction is written out so that no difference stays 0)
    let d = c as f64 - b as f64;
    let corrected = if d > 0.0 {
        d - 1.0
    } else if d < 0.0 {
        d + 1.0
    } else {
        0.0
    };
    corrected / ((b + c) as f64).sqrt()
}

/// z of a one-sided test at 5 %.
pub const Z_ONE_SIDED_95: f64 = 1.644_853_626_951_472;

/// Mean, min, max and (population) standard deviation; None for no data.
pub fn moments(xs: &[f64]) -> Option<(f64, f64, f64, f64)> {
    if xs.is_empty() {
        return None;
    }
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
    let min = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let max = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some((mean, min, max, var.sqrt()))
}

/// [`moments`] kept as data arrives (Welford's update), so a batch need not keep its samples.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Running {
    n: u64,
    mean: f64,
    m2: f64,
    min: f64,
    max: f64,
}

impl Running {
    pub fn push(&mut self, x: f64) {
        if self.n == 0 {
            (self.min, self.max) = (x, x);
        }
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
        self.min = self.min.min(x);
        self.max = self.max.max(x);
    }

    /// Mean, min, max and population standard deviation; None for no data.
    pub fn moments(&self) -> Option<(f64, f64, f64, f64)> {
        (self.n > 0).then(|| (self.mean, self.min, self.max, (self.m2 / self.n as f64).max(0.0).sqrt()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_moments_equal_the_two_pass_ones() {
        let xs: Vec<f64> = (0..1000).map(|i| 18.0 + ((i * 7919) % 101) as f64 * 0.01).collect();
        let mut r = Running::default();
        xs.iter().for_each(|x| r.push(*x));
        let (a, b) = (r.moments().unwrap(), moments(&xs).unwrap());
        assert!(
            (a.0 - b.0).abs() < 1e-12 && a.1 == b.1 && a.2 == b.2 && (a.3 - b.3).abs() < 1e-12,
            "{a:?} vs {b:?}"
        );
        assert_eq!(Running::default().moments(), None);
    }

    #[test]
    fn wilson_matches_the_reference_figure() {
        // docs/reference.md §1: 16/20 has a 95 % Wilson interval of 0.58-0.92.
        let (lo, hi) = wilson95(16, 20);
        assert!((lo - 0.584).abs() < 1e-3 && (hi - 0.919).abs() < 1e-3, "{lo} {hi}");
        let (lo, hi) = wilson95(0, 20);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.161).abs() < 1e-3, "{hi}");
    }

    #[test]
    fn binomial_prediction_intervals_match_the_quantiles() {
        // binomial(20, 0.35): P(X <= 2) = 0.0121, P(X <= 3) = 0.0444, P(X <= 10) = 0.9468,
        // P(X <= 11) = 0.9804 (binomial table), so the interval is [3, 11]
        assert_eq!(binomial_prediction95(20, 0.35), (3, 11));
        // binomial(20, 0.05): P(X = 0) = 0.358, P(X <= 3) = 0.9841 > 0.975 >= P(X <= 2) = 0.9245
        assert_eq!(binomial_prediction95(20, 0.05), (0, 3));
        assert_eq!(binomial_prediction95(20, 0.0), (0, 0));
        assert_eq!(binomial_prediction95(20, 1.0), (20, 20));
        assert_eq!(binomial_prediction95(20, 0.5), (6, 14));
    }

    #[test]
    fn the_two_proportion_z_of_a_textbook_case() {
        // 10/100 vs 20/100: pooled 0.15, SE sqrt(0.15 0.85 0.02) = 0.050498, z = 1.9803
        assert!((two_proportion_z(10, 100, 20, 100) - 1.980_295).abs() < 1e-5);
        assert!(two_proportion_z(20, 100, 10, 100) < 0.0);
        assert_eq!(two_proportion_z(0, 20, 0, 20), 0.0);
    }

    #[test]
    fn mcnemar_of_a_textbook_case() {
        // 5 pairs for the first, 15 for the second: (15 - 5 - 1) / sqrt(20) = 2.0125
        assert!((mcnemar_z(5, 15) - 2.012_461).abs() < 1e-6);
        assert!((mcnemar_z(15, 5) + 2.012_461).abs() < 1e-6);
        assert_eq!(mcnemar_z(0, 0), 0.0);
        assert_eq!(mcnemar_z(3, 3), 0.0);
    }

    #[test]
    fn moments_of_a_known_set() {
        let (m, lo, hi, sd) = moments(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]).unwrap();
        assert_eq!((m, lo, hi, sd), (5.0, 2.0, 9.0, 2.0));
    }
}
