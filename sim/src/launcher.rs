//! The launcher: sends balls from the far (+y) end toward the robot's half.
//!
//! A launch is sampled as (origin, aim point, flight time to the aim point, spin), each
//! uniform within its configured range, and the launch velocity is solved by shooting through
//! the full flight model (drag and Magnus), so the ball really passes the sampled point. The
//! aim point is a bounce on the robot's half (`aim = "bounce"`, a rally's serve-like ball) or
//! a point in the air at the robot (`aim = "direct"`: one arc from the machine to the bat, as
//! the paper's rig shoots, Fig. 5a). Launches whose flight would not clear the net by
//! `net_margin` are resampled from the same seeded stream.

use crate::ball::{BallModel, BallState, RADIUS};
use crate::table;
use nalgebra::Vector3;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

/// Uniform ranges `[lo, hi]` of the launch parameters (table frame, SI units).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LauncherConfig {
    /// `parametric` (the ranges below) or `rallies` (real measured balls, see `library`).
    pub source: LaunchSource,
    pub origin_x: [f64; 2],
    pub origin_y: [f64; 2],
    /// Height above the table surface.
    pub origin_z: [f64; 2],
    /// Where the ball is aimed: a bounce on the robot's half, or straight at the robot.
    pub aim: Aim,
    /// The aim point's x (both aims).
    pub bounce_x: [f64; 2],
    /// The bounce's y on the robot's half (`aim = "bounce"`).
    pub bounce_y: [f64; 2],
    /// The aim point's y and height (`aim = "direct"`): e.g. the robot's hitting plane.
    pub target_y: [f64; 2],
    pub target_z: [f64; 2],
    /// Flight time from launch to the aim point (s).
    pub flight_time_s: [f64; 2],
    /// Spin about x (rad/s; positive is topspin for a ball flying toward -y).
    pub spin_x: [f64; 2],
    /// Side spin about z (rad/s).
    pub spin_z: [f64; 2],
    /// Clearance over the net tape required of every launch (m).
    pub net_margin: f64,
}

impl Default for LauncherConfig {
    /// A ball machine at the far end: 4-6 m/s launches (docs/reference.md §4: open-simulator launchers
    /// shoot 2.5-6.2 m/s) that bounce in the middle of the robot's half.
    fn default() -> Self {
        Self {
            source: LaunchSource::Parametric,
            origin_x: [-0.15, 0.15],
            origin_y: [1.45, 1.55],
            origin_z: [0.20, 0.30],
            aim: Aim::Bounce,
            bounce_x: [-0.30, 0.30],
            bounce_y: [-0.85, -0.55],
            target_y: [-1.50, -1.50],
            target_z: [0.15, 0.45],
            flight_time_s: [0.40, 0.50],
            spin_x: [-30.0, 30.0],
            spin_z: [-20.0, 20.0],
            net_margin: 0.02,
        }
    }
}

/// What a parametric launch is aimed at.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Aim {
    /// A bounce on the robot's half (`bounce_x`, `bounce_y`), reached at the flight time.
    Bounce,
    /// A point in the air (`bounce_x`, `target_y`, `target_z`): no bounce before the robot.
    Direct,
}

impl Aim {
    /// Table bounces on the robot's half a legal return needs before the bat.
    pub fn bounces_before_hit(self) -> u32 {
        match self {
            Aim::Bounce => 1,
            Aim::Direct => 0,
        }
    }
}

/// Where launches come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LaunchSource {
    Parametric,
    Rallies,
}

/// One sampled launch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Launch {
    pub state: BallState,
    /// The aim point the flight passes at `flight_time_s`: the bounce, or the direct target.
    pub bounce: Vector3<f64>,
    pub flight_time_s: f64,
}

fn uniform<R: Rng>(rng: &mut R, r: [f64; 2]) -> f64 {
    if r[1] > r[0] {
        rng.random_range(r[0]..r[1])
    } else {
        r[0]
    }
}

impl LauncherConfig {
    /// Table bounces on the robot's half a legal return needs before the bat: real rallies'
    /// balls and bounce-aimed launches 1, direct shots 0.
    pub fn bounces_before_hit(&self) -> u32 {
        match self.source {
            LaunchSource::Rallies => 1,
            LaunchSource::Parametric => self.aim.bounces_before_hit(),
        }
    }

    pub fn validate(&self) -> Result<(), vocabulary::FieldError> {
        let ranges = [
            ("origin_x", self.origin_x, -0.76, 0.76),
            ("origin_y", self.origin_y, 0.3, 3.0),
            ("origin_z", self.origin_z, 0.03, 1.0),
            ("bounce_x", self.bounce_x, -0.74, 0.74),
            ("bounce_y", self.bounce_y, -1.35, -0.05),
            ("target_y", self.target_y, -3.0, -0.05),
            ("target_z", self.target_z, 0.03, 1.5),
            ("flight_time_s", self.flight_time_s, 0.15, 2.0),
            ("spin_x", self.spin_x, -1000.0, 1000.0),
            ("spin_z", self.spin_z, -1000.0, 1000.0),
        ];
        for (key, r, lo, hi) in ranges {
            if !(r[0] <= r[1]) {
                let rule = "the range must be [low, high] with low <= high".to_owned();
                return Err(vocabulary::FieldError::Invalid {
                    field: key.to_owned(),
                    value: format!("{r:?}"),
                    rule,
                });
            }
            vocabulary::check_range(key, r[0], lo, hi)?;
            vocabulary::check_range(key, r[1], lo, hi)?;
        }
        vocabulary::check_range("net_margin", self.net_margin, 0.0, 0.5)
    }

    /// Samples a launch of the configured source. Deterministic in the rng stream.
    pub fn sample<R: Rng>(&self, world: &crate::world::WorldModel, rng: &mut R) -> Launch {
        match self.source {
            LaunchSource::Parametric => self.sample_parametric(&world.ball, rng),
            LaunchSource::Rallies => {
                let lib = crate::library::rallies(world);
                let b = lib[rng.random_range(0..lib.len())];
                Launch {
                    state: b.state,
                    bounce: b.bounce,
                    flight_time_s: b.flight_time_s,
                }
            }
        }
    }

    /// Samples a launch from the parametric ranges.
    pub fn sample_parametric<R: Rng>(&self, model: &BallModel, rng: &mut R) -> Launch {
        loop {
            let p0 = Vector3::new(
                uniform(rng, self.origin_x),
                uniform(rng, self.origin_y),
                uniform(rng, self.origin_z),
            );
            let bounce = match self.aim {
                Aim::Bounce => Vector3::new(uniform(rng, self.bounce_x), uniform(rng, self.bounce_y), RADIUS),
                Aim::Direct => Vector3::new(
                    uniform(rng, self.bounce_x),
                    uniform(rng, self.target_y),
                    uniform(rng, self.target_z),
                ),
            };
            let t = uniform(rng, self.flight_time_s);
            let w = Vector3::new(uniform(rng, self.spin_x), 0.0, uniform(rng, self.spin_z));
            if let Some(v) = solve_launch(model, &p0, &w, &bounce, t) {
                let state = BallState { p: p0, v, w };
                if clears_net(model, &state, t, self.net_margin) {
                    return Launch {
                        state,
                        bounce,
                        flight_time_s: t,
                    };
                }
            }
        }
    }
}

const SOLVE_DT: f64 = 5e-4;

/// Position after `t` seconds of free flight.
pub fn fly(model: &BallModel, s: &BallState, t: f64) -> BallState {
    let n = (t / SOLVE_DT).ceil().max(1.0) as usize;
    let dt = t / n as f64;
    (0..n).fold(*s, |s, _| model.step(&s, dt))
}

/// The launch velocity that reaches `target` after `t` seconds, by fixed-point shooting
/// (v <- v + miss / t); None if it does not converge to 0.1 mm.
pub fn solve_launch(
    model: &BallModel,
    p0: &Vector3<f64>,
    w: &Vector3<f64>,
    target: &Vector3<f64>,
    t: f64,
) -> Option<Vector3<f64>> {
    let g = Vector3::new(0.0, 0.0, -crate::ball::GRAVITY);
    let mut v = (target - p0 - 0.5 * g * t * t) / t;
    for _ in 0..30 {
        let miss = target - fly(model, &BallState { p: *p0, v, w: *w }, t).p;
        if miss.norm() < 1e-4 {
            return Some(v);
        }
        v += miss / t;
    }
    None
}

/// Whether the flight crosses y = 0 above the net tape with `margin` to spare.
fn clears_net(model: &BallModel, s: &BallState, t: f64, margin: f64) -> bool {
    let n = (t / SOLVE_DT).ceil() as usize;
    let mut s = *s;
    for _ in 0..n {
        let next = model.step(&s, SOLVE_DT);
        if s.p.y > 0.0 && next.p.y <= 0.0 {
            return next.p.z - RADIUS > table::NET_HEIGHT + margin;
        }
        s = next;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn launches_bounce_where_sampled_and_clear_the_net() {
        let m = BallModel::default();
        let cfg = LauncherConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..50 {
            let l = cfg.sample_parametric(&m, &mut rng);
            let end = fly(&m, &l.state, l.flight_time_s);
            assert!((end.p - l.bounce).norm() < 1e-4);
            assert!(l.bounce.y >= cfg.bounce_y[0] && l.bounce.y <= cfg.bounce_y[1]);
            let speed = l.state.v.norm();
            assert!((3.0..8.0).contains(&speed), "speed {speed}");
        }
    }

    #[test]
    fn direct_launches_pass_their_target_in_one_arc_above_the_table() {
        let m = BallModel::default();
        let cfg = LauncherConfig {
            aim: Aim::Direct,
            flight_time_s: [0.42, 0.48],
            ..LauncherConfig::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..50 {
            let l = cfg.sample_parametric(&m, &mut rng);
            assert!((fly(&m, &l.state, l.flight_time_s).p - l.bounce).norm() < 1e-4);
            assert!(
                l.bounce.y == -1.5 && (0.15..=0.45).contains(&l.bounce.z),
                "{:?}",
                l.bounce
            );
            // above the table (z = 0) all the way: the flight never touches it before the robot
            let n = 200;
            let lowest = (0..=n)
                .map(|k| fly(&m, &l.state, l.flight_time_s * k as f64 / n as f64).p.z)
                .fold(f64::INFINITY, f64::min);
            assert!(lowest > RADIUS, "lowest {lowest}");
            // 3.0 m in 0.42-0.48 s against drag: the 7.5-9.9 m/s launches of the table variant
            // (0.28-0.32 s to a bounce 2.0-2.4 m away)
            let speed = l.state.v.norm();
            assert!((7.3..9.9).contains(&speed), "speed {speed}");
        }
    }

    #[test]
    fn same_seed_same_launches() {
        let m = BallModel::default();
        let cfg = LauncherConfig::default();
        let a: Vec<_> = {
            let mut r = ChaCha8Rng::seed_from_u64(3);
            (0..5).map(|_| cfg.sample_parametric(&m, &mut r)).collect()
        };
        let b: Vec<_> = {
            let mut r = ChaCha8Rng::seed_from_u64(3);
            (0..5).map(|_| cfg.sample_parametric(&m, &mut r)).collect()
        };
        assert_eq!(a, b);
    }
}
