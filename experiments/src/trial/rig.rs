//! The rig: everything a trial needs, built once from the configuration and the URDF
//! (MuJoCo's mjModel split: immutable here, the mutable state is the [`TrialState`](super::TrialState)).

use super::calibration::Calibration;
use crate::config::{CameraScene, Config, ConfigError};
use control::ik::Limits;
use control::kinematics::Chain;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use perception::Pinhole;
use sim::arm::ArmModel;
use sim::camera::{Scene, StaticImage};
use sim::world::WorldModel;
use std::sync::{Arc, OnceLock};

/// The arms shipped in `robots/`, embedded: `arm.urdf` names one of them or a file path.
pub const BUILTIN_ARMS: &[(&str, &str, &str)] = &[
    (
        "rm65",
        "robots/rm65_bat.urdf",
        include_str!("../../../robots/rm65_bat.urdf"),
    ),
    (
        "iiwa14",
        "robots/iiwa14_bat.urdf",
        include_str!("../../../robots/iiwa14_bat.urdf"),
    ),
];

/// The least acceleration (rad/s^2) a joint's rated torque must give at the ready pose.
const MIN_ACCELERATION: f64 = 1.0;

pub struct Rig {
    pub cfg: Config,
    pub world: WorldModel,
    pub arm: ArmModel,
    pub chain: Chain,
    pub limits: Limits,
    /// The cameras as they render (ideal pinholes; the lens is `cfg.camera.distortion`).
    pub cameras: [Pinhole; 2],
    /// What perception knows of them: their calibration.
    pub calibrations: Arc<[Calibration; 2]>,
    /// The policy's ready pose, solved once.
    pub ready_q: Vec<f64>,
    /// The perception latency model (a trace read once, shared by every trial).
    pub latency: perception::LatencyModel,
    /// The cameras' static images (rays and static radiance), rendered on first use and
    /// shared by every trial.
    images: OnceLock<[Arc<StaticImage>; 2]>,
}

impl Rig {
    pub fn new(cfg: Config) -> Result<Self, ConfigError> {
        let a = &cfg.arm;
        let (file, text) = if let Some((_, file, text)) = BUILTIN_ARMS.iter().find(|(name, _, _)| *name == a.urdf) {
            (file.to_string(), text.to_string())
        } else if a.urdf.ends_with(".urdf") {
            let text = std::fs::read_to_string(&a.urdf)
                .map_err(|e| ConfigError(format!("arm.urdf: cannot read {}: {e}", a.urdf)))?;
            (a.urdf.clone(), text)
        } else {
            let names: Vec<&str> = BUILTIN_ARMS.iter().map(|(n, _, _)| *n).collect();
            return Err(ConfigError(format!(
                "arm.urdf = {:?}: allowed {} or a path to a .urdf file",
                a.urdf,
                names.join(", ")
            )));
        };
        Self::from_urdf(cfg, &file, &text)
    }

    /// The rig with the arm described by `text` (the contents of `file`, named in errors)
    /// in place of the file `arm.urdf` names.
    pub fn from_urdf(cfg: Config, file: &str, text: &str) -> Result<Self, ConfigError> {
        let a = &cfg.arm;
        let base = Isometry3::from_parts(
            Translation3::new(a.base_xyz[0], a.base_xyz[1], a.base_xyz[2]),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a.base_yaw_deg.to_radians()),
        );
        let arm = ArmModel::from_urdf_str(file, text, &a.bat_link, base).map_err(|e| ConfigError(e.to_string()))?;
        if a.q_seed.len() != arm.dof() {
            return Err(ConfigError(format!(
                "arm.q_seed has {} values: the arm in {file} has {} joints",
                a.q_seed.len(),
                arm.dof()
            )));
        }
        let chain = Chain::from_urdf(&arm.urdf, &a.bat_link, base).map_err(|e| ConfigError(format!("{file}: {e}")))?;
        // The controller drives the joints on the way to the bat, the simulator all of them.
        if chain.dof() != arm.dof() {
            return Err(ConfigError(format!(
                "{file}: {} of its {} revolute joints lie between the root and the bat link: all must",
                chain.dof(),
                arm.dof()
            )));
        }
        // Both index joints by position: the controller in root-to-bat order, the simulator
        // (and the limits below) in the file's order. They must agree.
        let listed: Vec<&str> = arm.joints.iter().map(|j| j.name.as_str()).collect();
        let path = revolute_path(&arm.urdf, &a.bat_link);
        if listed != path {
            return Err(ConfigError(format!(
                "{file}: the revolute joints are listed in the order {}, not root to bat link ({}): list them root to bat",
                listed.join(", "),
                path.join(", ")
            )));
        }
        let limits = Limits {
            lower: arm.joints.iter().map(|j| j.lower).collect(),
            upper: arm.joints.iter().map(|j| j.upper).collect(),
            velocity: arm.joints.iter().map(|j| j.velocity).collect(),
            effort: arm.joints.iter().map(|j| j.effort).collect(),
        };
        let c = &cfg.camera;
        let cam = |eye: [f64; 3]| {
            Pinhole::look_at(
                c.width,
                c.height,
                c.focal_px,
                Point3::from(eye),
                Point3::from(c.target),
                Vector3::z(),
            )
        };
        let cameras = [cam(c.left_eye), cam(c.right_eye)];
        let calibrations = Arc::new(
            cameras
                .clone()
                .map(|pin| Calibration::new(&pin, &c.lens(), &c.calibration)),
        );
        let world = WorldModel {
            ball: cfg.ball,
            surfaces: cfg.surfaces,
        };
        // (the planner's error in the configuration's terms: its keys are policy.ready_xyz, arm.q_seed)
        let ready_q =
            control::planner::Planner::ready_pose(&cfg.policy.planner, &chain, &limits, &a.q_seed).map_err(|e| {
                ConfigError(format!(
                    "policy.ready_xyz = {:?} is out of the arm's reach from arm.q_seed (misses by {:.3} m, {:.1} deg)",
                    e.ready_xyz, e.position_error_m, e.normal_error_deg
                ))
            })?;
        // a joint whose rated torque barely holds the arm up at the ready pose cannot swing it
        let (_, gravity) = chain.mass_properties(&ready_q);
        for ((acc, g), j) in chain
            .torque_limited_acceleration(&ready_q, &limits.effort)
            .iter()
            .zip(&gravity)
            .zip(&arm.joints)
        {
            if !(*acc >= MIN_ACCELERATION) {
                return Err(ConfigError(format!(
                    "{file}: joint {}: effort {} N m leaves {acc:.2} rad/s^2 at the ready pose after holding gravity ({:.2} N m): at least {MIN_ACCELERATION} needed",
                    j.name,
                    j.effort,
                    g.abs()
                )));
            }
        }
        let latency = cfg.perception.latency.model()?;
        Ok(Self {
            cfg,
            world,
            arm,
            chain,
            limits,
            cameras,
            calibrations,
            ready_q,
            latency,
            images: OnceLock::new(),
        })
    }

    /// The size of the cameras' sensor, as trackers are built for it.
    pub fn sensor_size(&self) -> perception::SensorSize {
        perception::SensorSize {
            width: self.cfg.camera.width,
            height: self.cfg.camera.height,
        }
    }

    /// The static images of the two cameras for the configured `camera.scene`, through the
    /// configured lens (perception undistorts with its calibration).
    pub fn camera_images(&self) -> &[Arc<StaticImage>; 2] {
        self.images.get_or_init(|| {
            let scene = match self.cfg.camera.scene {
                CameraScene::Ball => Scene::ball_only(sim::ball::RADIUS),
                CameraScene::Full => Scene::table_tennis(),
            };
            let background = self.cfg.camera.sensor.background;
            self.cameras
                .clone()
                .map(|pin| StaticImage::render(pin, self.cfg.camera.lens(), scene.clone(), background))
        })
    }
}

/// The revolute joints from the root to `tip_link`, in that order (the controller's chain).
fn revolute_path<'u>(urdf: &'u urdf_rs::Robot, tip_link: &str) -> Vec<&'u str> {
    let mut path = Vec::new();
    let mut link = tip_link;
    while let Some(j) = urdf.joints.iter().find(|j| j.child.link == link) {
        if j.joint_type == urdf_rs::JointType::Revolute {
            path.push(j.name.as_str());
        }
        link = &j.parent.link;
        if path.len() > urdf.joints.len() {
            break; // a loop; the arm's own check refuses it
        }
    }
    path.reverse();
    path
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Sources, load};

    #[test]
    fn a_joint_too_weak_to_hold_the_arm_is_an_error() {
        // joint2 rated 10 N m: gravity alone takes 15.1 at the ready pose
        let text = include_str!("../../../robots/rm65_bat.urdf").replace(
            r#"<limit lower="-2.268928" upper="2.268928" velocity="3.141593" effort="60"/>"#,
            r#"<limit lower="-2.268928" upper="2.268928" velocity="3.141593" effort="10"/>"#,
        );
        let cfg = load(&Sources::default()).unwrap();
        let e = Rig::from_urdf(cfg, "weak.urdf", &text)
            .err()
            .expect("refused")
            .to_string();
        assert_eq!(
            e,
            "weak.urdf: joint joint2: effort 10 N m leaves 0.00 rad/s^2 at the ready pose after holding gravity (15.15 N m): at least 1 needed"
        );
    }

    #[test]
    fn joints_listed_out_of_root_to_bat_order_are_an_error() {
        // joint3's element moved before joint2's: the same tree, listed out of chain order.
        // The simulator's joint i would be the controller's joint i+-1, with the wrong limits.
        let text = include_str!("../../../robots/rm65_bat.urdf");
        let j2 = text.find(r#"<joint name="joint2""#).unwrap();
        let j3 = text.find(r#"<joint name="joint3""#).unwrap();
        let j4 = text.find(r#"<joint name="joint4""#).unwrap();
        let swapped = [&text[..j2], &text[j3..j4], &text[j2..j3], &text[j4..]].concat();
        let cfg = load(&Sources::default()).unwrap();
        let e = Rig::from_urdf(cfg, "swapped.urdf", &swapped)
            .err()
            .expect("refused")
            .to_string();
        assert_eq!(
            e,
            "swapped.urdf: the revolute joints are listed in the order joint1, joint3, joint2, joint4, joint5, joint6, not root to bat link (joint1, joint2, joint3, joint4, joint5, joint6): list them root to bat"
        );
        let cfg = load(&Sources::default()).unwrap();
        assert!(
            Rig::from_urdf(cfg, "rm65.urdf", text).is_ok(),
            "the file's own order loads"
        );
    }

    #[test]
    fn a_revolute_joint_off_the_way_to_the_bat_is_an_error() {
        // fuzz/regressions/urdf/branch.urdf: the ready-pose IK indexed the controller's
        // 1-joint chain with the simulator's 2 joints and panicked
        let text = include_str!("../../../fuzz/regressions/urdf/branch.urdf");
        let mut cfg = load(&Sources::default()).unwrap();
        cfg.arm.q_seed = vec![0.0; 2];
        let e = Rig::from_urdf(cfg, "branch.urdf", text)
            .err()
            .expect("refused")
            .to_string();
        assert_eq!(
            e,
            "branch.urdf: 1 of its 2 revolute joints lie between the root and the bat link: all must"
        );
    }
}
