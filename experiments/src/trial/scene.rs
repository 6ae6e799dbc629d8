//! The moving scene the event cameras see, recorded as a trial runs: the ball's history (its
//! position, and its orientation from the spin) and the arm's skeleton and bat per physics
//! step, interpolated between samples for any render instant.

use super::calibration::Calibration;
use super::history::History;
use super::rig::Rig;
use control::kinematics::Chain;
use nalgebra::{Point3, Vector3};
use perception::{BodyPart, Event, SelfFilter};
use sim::arm::BatState;
use sim::camera::{ArmPose, BatPose, Capsule, SceneState};

/// The bat's handle (m): ~25 mm thick.
const HANDLE_RADIUS_M: f64 = 0.0125;

/// The robot's own model at one encoder reading, by forward kinematics of the URDF chain: its
/// skeleton (base, joint origins, bat frame) and its bat frame's centre and face normal (the
/// frame's z axis).
#[derive(Clone, Debug)]
pub struct EncoderPose {
    pub skeleton: Vec<[f64; 3]>,
    pub bat_center: Point3<f64>,
    pub bat_normal: Vector3<f64>,
}

impl EncoderPose {
    pub fn new(chain: &Chain, q: &[f64]) -> Self {
        let (skeleton, tip) = chain.skeleton_and_tip(q);
        Self {
            skeleton,
            bat_center: Point3::from(tip.translation.vector),
            bat_normal: tip.rotation * Vector3::z(),
        }
    }
}

/// The arm at one physics step's end.
#[derive(Clone, Debug)]
struct ArmFrame {
    t_us: i64,
    bat_center: Point3<f64>,
    bat_normal: Vector3<f64>,
    /// Base, joint origins, bat centre.
    skeleton: Vec<Point3<f64>>,
}

/// The arm's recorded motion. Each skeleton segment is drawn as a capsule of the links'
/// radius, the last (the wrist to the blade's centre, mostly hidden by the blade) as the
/// handle's.
#[derive(Clone, Debug)]
pub struct ArmTrack {
    frames: Vec<ArmFrame>,
    bat_radius_m: f64,
    link_radius_m: f64,
}

impl ArmTrack {
    /// An empty track drawn with the rig's arm sizes: the URDF's bat cylinder and the mean of
    /// its links' cylinders (else a standard blade, ~150 mm across, and a cobot's ~4 cm links).
    pub fn new(rig: &Rig) -> Self {
        Self::with_radii(
            rig.arm.link_radius().unwrap_or(0.04),
            rig.arm.bat_radius().unwrap_or(0.076),
        )
    }

    /// An empty track drawn with these radii (m).
    pub fn with_radii(link_radius_m: f64, bat_radius_m: f64) -> Self {
        Self {
            frames: Vec::new(),
            bat_radius_m,
            link_radius_m,
        }
    }

    pub fn link_radius_m(&self) -> f64 {
        self.link_radius_m
    }

    pub fn bat_radius_m(&self) -> f64 {
        self.bat_radius_m
    }

    pub fn push(&mut self, t_us: i64, bat: &BatState, skeleton: &[[f64; 3]]) {
        self.push_pose(t_us, bat.center, bat.normal, skeleton);
    }

    pub fn push_pose(&mut self, t_us: i64, bat_center: Point3<f64>, bat_normal: Vector3<f64>, skeleton: &[[f64; 3]]) {
        self.frames.push(ArmFrame {
            t_us,
            bat_center,
            bat_normal,
            skeleton: skeleton.iter().map(|&p| Point3::from(p)).collect(),
        });
    }

    /// Appends the robot's own model at its encoders' reading `q` at `t_us` ([`EncoderPose`]).
    /// What the self-filter places; the cameras' track takes the simulated bat.
    pub fn push_encoders(&mut self, t_us: i64, chain: &Chain, q: &[f64]) {
        self.push_model(t_us, &EncoderPose::new(chain, q));
    }

    /// Appends a pose of the robot's own model at `t_us`.
    pub fn push_model(&mut self, t_us: i64, pose: &EncoderPose) {
        self.push_pose(t_us, pose.bat_center, pose.bat_normal, &pose.skeleton);
    }

    /// The self-filter's drops from `events` (in time order) with this track as the body,
    /// seen through `calibration`; returns how many, appended to `dropped` if given.
    pub fn mask_events(
        &self,
        filter: &SelfFilter,
        calibration: &Calibration,
        events: &mut Vec<Event>,
        dropped: Option<&mut Vec<Event>>,
    ) -> usize {
        filter.retain(
            &calibration.pinhole,
            |x, y| calibration.ray(x, y),
            events,
            |t, parts| self.body_at(t, parts),
            dropped,
        )
    }

    /// The body at `t_us` as self-filter parts, appended to `parts`: the links' capsules and
    /// the blade, as [`ArmTrack::at`] places them (without its allocations: this runs per
    /// bucket of events).
    pub fn body_at(&self, t_us: f64, parts: &mut Vec<BodyPart>) {
        let Some((fa, fb, s)) = self.bracket(t_us) else {
            return;
        };
        let lerp = |p: &Point3<f64>, q: &Point3<f64>| p + (q - p) * s;
        let n_seg = fa.skeleton.len().saturating_sub(1);
        for k in 0..n_seg {
            let (a, b) = (
                lerp(&fa.skeleton[k], &fb.skeleton[k]),
                lerp(&fa.skeleton[k + 1], &fb.skeleton[k + 1]),
            );
            if (b - a).norm() > 1e-3 {
                parts.push(BodyPart::Link {
                    a,
                    b,
                    radius_m: self.segment_radius(k, n_seg),
                });
            }
        }
        parts.push(BodyPart::Blade {
            center: lerp(&fa.bat_center, &fb.bat_center),
            normal: fa.bat_normal.lerp(&fb.bat_normal, s),
            radius_m: self.bat_radius_m,
        });
    }

    /// The frames around `t_us` and the fraction of the way from the first to the second (the
    /// first alone, twice, outside them).
    fn bracket(&self, t_us: f64) -> Option<(&ArmFrame, &ArmFrame, f64)> {
        let j = self.frames.partition_point(|f| (f.t_us as f64) <= t_us);
        match (j.checked_sub(1).map(|i| &self.frames[i]), self.frames.get(j)) {
            (Some(fa), Some(fb)) => Some((fa, fb, (t_us - fa.t_us as f64) / (fb.t_us - fa.t_us) as f64)),
            (Some(f), None) | (None, Some(f)) => Some((f, f, 0.0)),
            (None, None) => None,
        }
    }

    /// Skeleton segment `k` of `n_seg`'s radius: the links', the last (the handle) the handle's.
    fn segment_radius(&self, k: usize, n_seg: usize) -> f64 {
        if k + 1 == n_seg {
            HANDLE_RADIUS_M
        } else {
            self.link_radius_m
        }
    }

    /// The bat and links at `t_us`, linear between the frames around it (held outside them).
    pub fn at(&self, t_us: f64) -> (Option<BatPose>, ArmPose) {
        let Some((fa, fb, s)) = self.bracket(t_us) else {
            return (None, ArmPose::default());
        };
        let lerp = |p: &Point3<f64>, q: &Point3<f64>| p + (q - p) * s;
        // (per probe and render instant: the joints are interpolated in place, no buffer)
        let joint = |k: usize| lerp(&fa.skeleton[k], &fb.skeleton[k]);
        let n_seg = fa.skeleton.len().min(fb.skeleton.len()).saturating_sub(1);
        let links = (0..n_seg)
            .map(|k| (k, joint(k), joint(k + 1)))
            .filter(|(_, a, b)| (b - a).norm() > 1e-3)
            .map(|(k, a, b)| Capsule {
                a,
                b,
                radius_m: self.segment_radius(k, n_seg),
            });
        let bat = BatPose {
            center: lerp(&fa.bat_center, &fb.bat_center),
            normal: fa.bat_normal.lerp(&fb.bat_normal, s),
            radius_m: self.bat_radius_m,
        };
        (Some(bat), ArmPose::new(links))
    }
}

/// The scene at `t_us`: the ball from its history (Hermite position, orientation from the
/// recorded spin), the arm from its track.
pub fn state_at(history: &History, arm: &ArmTrack, t_us: f64) -> SceneState {
    let (bat, arm) = arm.at(t_us);
    SceneState {
        ball_center: history.at(t_us),
        ball_orientation: history.orientation_at(t_us),
        bat,
        arm,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{CameraScene, Sources, load};
    use sim::arm::{Arm, ServoGains};
    use sim::camera::EventCamera;

    /// The arm swinging in the full scene, the ball out of view: the self-filter, placing the
    /// URDF model at the simulated arm's joint readings, drops nearly every event the arm and bat
    /// fire (the drawn bat is the simulated body's pose, the filter's the chain's forward
    /// kinematics), and none elsewhere: the events it keeps are the few within a pixel or two
    /// beyond the margin, from the anti-aliased edges.
    #[test]
    fn the_self_filter_drops_the_swinging_arms_events() {
        let mut cfg = load(&Sources::default()).unwrap();
        cfg.camera.scene = CameraScene::Full;
        cfg.camera.sensor.noise_rate_hz = 0.0;
        let rig = super::super::Rig::new(cfg).unwrap();
        let dt_us = rig.cfg.trial.dt_us;
        let gains = ServoGains {
            stiffness: rig.cfg.arm.stiffness,
            damping: rig.cfg.arm.damping,
        };
        let mut arm = Arm::new(&rig.arm, &rig.ready_q, gains, dt_us as f64 * 1e-6);
        let (mut drawn, mut body) = (ArmTrack::new(&rig), ArmTrack::new(&rig));
        drawn.push(0, &arm.bat(), &rig.chain.skeleton(&arm.q()));
        body.push_encoders(0, &rig.chain, &arm.q());
        // a 150 ms swing of the shoulder and elbow, about 4 rad/s at its fastest
        let n = 150;
        for k in 0..n {
            let t = (k + 1) as f64 * dt_us as f64 * 1e-6;
            let w = 2.0 * std::f64::consts::PI / 0.15;
            let mut q = rig.ready_q.clone();
            let mut qd = vec![0.0; q.len()];
            for j in [0, 1, 2] {
                q[j] += 0.6 * (1.0 - (w * t).cos()) / 2.0;
                qd[j] = 0.3 * w * (w * t).sin();
            }
            arm.set_targets(&q, &qd);
            arm.step();
            let t_us = (k + 1) as i64 * dt_us;
            drawn.push(t_us, &arm.bat(), &rig.chain.skeleton(&arm.q()));
            body.push_encoders(t_us, &rig.chain, &arm.q());
        }
        let away = Point3::new(0.0, 30.0, -5.0); // the ball: below the floor, far behind the net
        for (k, image) in rig.camera_images().iter().enumerate() {
            let mut cam = EventCamera::with_image(image.clone(), rig.cfg.camera.sensor.clone(), 1, 0);
            let mut events: Vec<Event> = Vec::new();
            let state = |t: f64| {
                let (bat, arm) = drawn.at(t);
                sim::camera::SceneState {
                    ball_center: away,
                    ball_orientation: nalgebra::UnitQuaternion::identity(),
                    bat,
                    arm,
                }
            };
            cam.advance_scene(n as i64 * dt_us, &state, &mut events, None);
            let fired = events.len();
            assert!(fired > 10_000, "the arm fires: {fired}");
            let kept = |margin_px: f64| {
                let mut e = events.clone();
                let filter = SelfFilter {
                    margin_px,
                    ..SelfFilter::default()
                };
                body.mask_events(&filter, &rig.calibrations[k], &mut e, None);
                e.len() as f64 / fired as f64
            };
            // Events fire where the outline moves, in pixels it partly covers: without a
            // margin over a quarter of them have their centres outside the outline (measured
            // 56 % and 43 %). The default 1.5 px leaves under 1 % (0.7 %, 0.4 %), 3 px none.
            let (bare, default, wide) = (kept(0.0), kept(SelfFilter::default().margin_px), kept(3.0));
            assert!(bare > 0.25, "{bare}");
            assert!(default < 0.01, "{default}");
            assert_eq!(wide, 0.0);
        }
    }
}
