//! Forward kinematics and the geometric Jacobian of a serial chain read from a URDF.

use nalgebra::{DMatrix, Isometry3, Matrix3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

/// One revolute joint: its fixed origin in the parent frame and its axis.
#[derive(Clone, Debug)]
struct Revolute {
    origin: Isometry3<f64>,
    axis: Unit<Vector3<f64>>,
}

/// A serial chain from the URDF root to a tip link.
#[derive(Clone, Debug)]
pub struct Chain {
    base: Isometry3<f64>,
    joints: Vec<Revolute>,
    /// Fixed transforms folded in after the last revolute joint (e.g. the bat mount).
    tip: Isometry3<f64>,
    /// Fixed transforms between revolute joints, `pre[i]` applied before joint i's origin.
    pre: Vec<Isometry3<f64>>,
    /// The links moved by the chain's joints, each after the last revolute joint above it.
    bodies: Vec<Body>,
}

/// A link's mass properties, placed after revolute joint `joint` (in that joint's rotated
/// frame) by `at`: mass, centre of mass and inertia tensor about it in the link frame.
#[derive(Clone, Debug)]
struct Body {
    joint: usize,
    at: Isometry3<f64>,
    mass: f64,
    com: Point3<f64>,
    inertia: Matrix3<f64>,
}

const GRAVITY: f64 = 9.81;

fn body(joint: usize, at: Isometry3<f64>, link: &urdf_rs::Link) -> Body {
    let i = &link.inertial;
    let o = origin_of(&i.origin);
    let m = &i.inertia;
    let local = Matrix3::new(m.ixx, m.ixy, m.ixz, m.ixy, m.iyy, m.iyz, m.ixz, m.iyz, m.izz);
    let r = o.rotation.to_rotation_matrix();
    Body {
        joint,
        at,
        mass: i.mass.value,
        com: Point3::from(o.translation.vector),
        inertia: r * local * r.transpose(),
    }
}

fn origin_of(o: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(o.xyz[0], o.xyz[1], o.xyz[2]),
        UnitQuaternion::from_euler_angles(o.rpy[0], o.rpy[1], o.rpy[2]),
    )
}

/// Why a URDF gives no chain from its root to a link.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ChainError {
    #[error("joint loop above link '{tip_link}'")]
    Loop { tip_link: String },
    #[error("link '{tip_link}' is not in the URDF")]
    MissingLink { tip_link: String },
    #[error("joint '{joint}': type {kind} is not supported in the chain")]
    UnsupportedJoint { joint: String, kind: String },
}

impl Chain {
    /// The chain from the root link to `tip_link`, with the robot's base placed at `base`.
    /// Errors name the link that cannot be reached.
    pub fn from_urdf(robot: &urdf_rs::Robot, tip_link: &str, base: Isometry3<f64>) -> Result<Self, ChainError> {
        // Walk from the tip up to the root, then reverse.
        let mut path = Vec::new();
        let mut link = tip_link.to_string();
        while let Some(j) = robot.joints.iter().find(|j| j.child.link == link) {
            path.push(j);
            link = j.parent.link.clone();
            if path.len() > robot.joints.len() {
                return Err(ChainError::Loop {
                    tip_link: tip_link.to_owned(),
                });
            }
        }
        if path.is_empty() && !robot.links.iter().any(|l| l.name == tip_link) {
            return Err(ChainError::MissingLink {
                tip_link: tip_link.to_owned(),
            });
        }
        path.reverse();
        let mut joints = Vec::new();
        let mut pre = Vec::new();
        let mut bodies = Vec::new();
        let mut acc = Isometry3::identity();
        let link_named = |name: &str| robot.links.iter().find(|l| l.name == name);
        for j in path {
            match j.joint_type {
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    pre.push(acc);
                    acc = Isometry3::identity();
                    let a = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
                    joints.push(Revolute {
                        origin: origin_of(&j.origin),
                        axis: Unit::new_normalize(a),
                    });
                }
                urdf_rs::JointType::Fixed => acc *= origin_of(&j.origin),
                ref t => {
                    return Err(ChainError::UnsupportedJoint {
                        joint: j.name.clone(),
                        kind: format!("{t:?}"),
                    });
                }
            }
            if let (Some(k), Some(link)) = (joints.len().checked_sub(1), link_named(&j.child.link)) {
                bodies.push(body(k, acc, link));
            }
        }
        Ok(Self {
            base,
            joints,
            tip: acc,
            pre,
            bodies,
        })
    }

    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The tip pose and the world frames of each joint (for the Jacobian).
    fn frames(&self, q: &[f64]) -> (Isometry3<f64>, Vec<Isometry3<f64>>) {
        let mut t = self.base;
        let mut frames = Vec::with_capacity(self.joints.len());
        for (i, j) in self.joints.iter().enumerate() {
            t = t * self.pre[i] * j.origin;
            frames.push(t);
            t *= UnitQuaternion::from_axis_angle(&j.axis, q[i]);
        }
        (t * self.tip, frames)
    }

    /// The arm as a polyline for drawing: the base, every joint's origin and the tip (world).
    pub fn skeleton(&self, q: &[f64]) -> Vec<[f64; 3]> {
        self.skeleton_and_tip(q).0
    }

    /// [`Chain::skeleton`] and [`Chain::fk`] from one pass over the joints.
    pub fn skeleton_and_tip(&self, q: &[f64]) -> (Vec<[f64; 3]>, Isometry3<f64>) {
        let (tip, frames) = self.frames(q);
        let point = |t: &Isometry3<f64>| t.translation.vector.into();
        let skeleton = std::iter::once(point(&self.base))
            .chain(frames.iter().map(point))
            .chain(std::iter::once(point(&tip)))
            .collect();
        (skeleton, tip)
    }

    /// Forward kinematics: the tip pose in the world frame.
    pub fn fk(&self, q: &[f64]) -> Isometry3<f64> {
        self.frames(q).0
    }

    /// Per joint at `q`: the inertia it drives about its axis with the other joints locked
    /// (the joint-space mass matrix's diagonal M_ii, kg m^2) and the torque gravity puts on it
    /// (N m, the sign of a rotation about the axis), from the URDF's inertials.
    pub fn mass_properties(&self, q: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let (_, frames) = self.frames(q);
        let rotated: Vec<Isometry3<f64>> = frames
            .iter()
            .zip(&self.joints)
            .zip(q)
            .map(|((f, j), qi)| f * UnitQuaternion::from_axis_angle(&j.axis, *qi))
            .collect();
        (0..self.joints.len())
            .map(|i| {
                let (o, z) = (
                    frames[i].translation.vector,
                    frames[i].rotation * self.joints[i].axis.into_inner(),
                );
                let (mut m_ii, mut tau_g) = (0.0, 0.0);
                for b in self.bodies.iter().filter(|b| b.joint >= i) {
                    let w = rotated[b.joint] * b.at;
                    let r = w.rotation.to_rotation_matrix();
                    let c = (w * b.com).coords - o;
                    m_ii += z.dot(&(r * b.inertia * r.transpose() * z)) + b.mass * z.cross(&c).norm_squared();
                    tau_g += z.dot(&c.cross(&Vector3::new(0.0, 0.0, -GRAVITY * b.mass)));
                }
                (m_ii, tau_g)
            })
            .unzip()
    }

    /// Per joint, the torque its rated `effort` leaves once gravity is held, over the inertia
    /// it drives: (effort_i - |gravity torque_i|) / M_ii (rad/s^2, at least 0) at `q`, the
    /// top acceleration its motor gives there.
    pub fn torque_limited_acceleration(&self, q: &[f64], effort: &[f64]) -> Vec<f64> {
        let (m, g) = self.mass_properties(q);
        m.iter()
            .zip(&g)
            .zip(effort)
            .map(|((m, g), e)| ((e - g.abs()) / m).max(0.0))
            .collect()
    }

    /// The 6 x n geometric Jacobian of the tip point: rows 0-2 linear, 3-5 angular velocity.
    pub fn jacobian(&self, q: &[f64]) -> (Isometry3<f64>, DMatrix<f64>) {
        let (tip, frames) = self.frames(q);
        let p = tip.translation.vector;
        let mut jac = DMatrix::zeros(6, self.joints.len());
        for (i, (f, j)) in frames.iter().zip(&self.joints).enumerate() {
            let z = f.rotation * j.axis.into_inner();
            let lin = z.cross(&(p - f.translation.vector));
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        (tip, jac)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rm65() -> Chain {
        let robot = urdf_rs::read_from_string(include_str!("../../robots/rm65_bat.urdf")).unwrap();
        Chain::from_urdf(&robot, "bat", Isometry3::identity()).unwrap()
    }

    #[test]
    fn zero_pose_is_the_straight_arm() {
        // d1 + a2 + d4 + (d6 + handle + blade radius) = 0.2405 + 0.256 + 0.210 + 0.320
        let tip = rm65().fk(&[0.0; 6]);
        assert!((tip.translation.vector - Vector3::new(0.0, 0.0, 1.0265)).norm() < 1e-12);
        // the bat mount turns the flange's x axis into the face normal (bat z)
        assert!((tip.rotation * Vector3::z() - Vector3::x()).norm() < 1e-9);
    }

    #[test]
    fn the_skeleton_of_the_straight_arm_stacks_its_link_lengths() {
        let pts = rm65().skeleton(&[0.0; 6]);
        assert_eq!(pts.len(), 1 + 6 + 1);
        assert_eq!(pts[0], [0.0; 3]);
        assert_eq!(
            *pts.last().unwrap(),
            <[f64; 3]>::from(rm65().fk(&[0.0; 6]).translation.vector)
        );
        // straight up: every joint origin on the z axis, heights non-decreasing to the tip's 1.0265 m
        assert!(pts.iter().all(|p| p[0].abs() < 1e-12 && p[1].abs() < 1e-12));
        assert!(pts.windows(2).all(|w| w[1][2] >= w[0][2] - 1e-12));
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let c = rm65();
        let q = [0.3, 0.5, 1.1, -0.4, 0.7, 0.2];
        let (tip, j) = c.jacobian(&q);
        let h = 1e-7;
        for i in 0..6 {
            let mut qp = q;
            qp[i] += h;
            let tp = c.fk(&qp);
            let dp = (tp.translation.vector - tip.translation.vector) / h;
            let dr = (tp.rotation * tip.rotation.inverse()).scaled_axis() / h;
            for k in 0..3 {
                assert!(
                    (j[(k, i)] - dp[k]).abs() < 1e-5,
                    "lin {k},{i}: {} vs {}",
                    j[(k, i)],
                    dp[k]
                );
                assert!((j[(3 + k, i)] - dr[k]).abs() < 1e-5, "ang {k},{i}");
            }
        }
    }

    #[test]
    fn mass_properties_of_an_offset_rod_match_the_closed_form() {
        // one joint about y carrying 2 kg whose centre of mass is 0.3 m out along x, its own
        // inertia about y 0.01 kg m^2: M = 0.01 + 2 * 0.3^2, gravity torque 2 g 0.3 (about +y,
        // the mass pulling x down), at q = 0; at q = pi/2 the mass hangs below: no torque
        let urdf = r#"<robot name="rod">
          <link name="base"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
          <link name="rod"><inertial><origin xyz="0.3 0 0" rpy="0 0 0"/><mass value="2"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
          <joint name="j" type="revolute"><parent link="base"/><child link="rod"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" velocity="3" effort="10"/></joint>
        </robot>"#;
        let c = Chain::from_urdf(&urdf_rs::read_from_string(urdf).unwrap(), "rod", Isometry3::identity()).unwrap();
        let (m, g) = c.mass_properties(&[0.0]);
        assert!(
            (m[0] - 0.19).abs() < 1e-12 && (g[0] - 2.0 * GRAVITY * 0.3).abs() < 1e-12,
            "{m:?} {g:?}"
        );
        assert!((c.torque_limited_acceleration(&[0.0], &[10.0])[0] - (10.0 - 5.886) / 0.19).abs() < 1e-9);
        let (m, g) = c.mass_properties(&[std::f64::consts::FRAC_PI_2]);
        assert!((m[0] - 0.19).abs() < 1e-12 && g[0].abs() < 1e-12, "{m:?} {g:?}");
    }
}
