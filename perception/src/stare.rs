//! STARE scheduling of perception cycles on the virtual clock.
//!
//! Continuous sampling (paper, Fig. 1c): a cycle starts at `t_in`, samples the newest events
//! (`t <= t_in`), and its output is published at `t_out = t_in + latency`; the next cycle
//! starts immediately at `t_out`. Frame-based latency-aware sampling (Fig. 9): cycles may only
//! start on frame instants `k * period`; frames that arrive while the model is busy are skipped.

/// How the next cycle's sampling instant is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampling {
    /// STARE continuous sampling: start again as soon as the previous cycle completes.
    Continuous,
    /// Fixed-rate frames at `period_us`; the first frame at or after completion is taken.
    Frames { period_us: i64 },
}

impl Sampling {
    /// The start time of the cycle after one that began at `t_in_us` and completed at
    /// `t_out_us`. `min_period_us >= 1` bounds the rate of a zero-latency source.
    pub fn next_start(&self, t_in_us: i64, t_out_us: i64, min_period_us: i64) -> i64 {
        let earliest = t_out_us.max(t_in_us + min_period_us.max(1));
        match *self {
            Sampling::Continuous => earliest,
            Sampling::Frames { period_us } => {
                let p = period_us.max(1);
                (earliest + p - 1).div_euclid(p) * p
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn continuous_starts_at_completion() {
        assert_eq!(Sampling::Continuous.next_start(1_000, 19_083, 1), 19_083);
        // a zero-latency source is held to its minimum period
        assert_eq!(Sampling::Continuous.next_start(1_000, 1_000, 500), 1_500);
    }

    #[test]
    fn frames_skip_while_busy() {
        let f = Sampling::Frames { period_us: 25_000 };
        // done at 30 ms: the 25 ms frame was skipped, the 50 ms frame is next
        assert_eq!(f.next_start(0, 30_000, 1), 50_000);
        // done exactly on a frame instant: that frame is taken
        assert_eq!(f.next_start(0, 25_000, 1), 25_000);
    }
}
