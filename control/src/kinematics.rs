//! Forward kinematics and the geometric Jacobian of a serial chain read from a URDF.

use nalgebra::{DMatrix, Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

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
}

fn origin_of(o: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(o.xyz[0], o.xyz[1], o.xyz[2]),
        UnitQuaternion::from_euler_angles(o.rpy[0], o.rpy[1], o.rpy[2]),
    )
}

impl Chain {
    /// The chain from the root link to `tip_link`, with the robot's base placed at `base`.
    /// Errors name the link that cannot be reached.
    pub fn from_urdf(robot: &urdf_rs::Robot, tip_link: &str, base: Isometry3<f64>) -> Result<Self, String> {
        // Walk from the tip up to the root, then reverse.
        let mut path = Vec::new();
        let mut link = tip_link.to_string();
        while let Some(j) = robot.joints.iter().find(|j| j.child.link == link) {
            path.push(j);
            link = j.parent.link.clone();
            if path.len() > robot.joints.len() {
                return Err(format!("joint loop above link '{tip_link}'"));
            }
        }
        if path.is_empty() && !robot.links.iter().any(|l| l.name == tip_link) {
            return Err(format!("link '{tip_link}' is not in the URDF"));
        }
        path.reverse();
        let mut joints = Vec::new();
        let mut pre = Vec::new();
        let mut acc = Isometry3::identity();
        for j in path {
            match j.joint_type {
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    pre.push(acc);
                    acc = Isometry3::identity();
                    let a = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
                    joints.push(Revolute { origin: origin_of(&j.origin), axis: Unit::new_normalize(a) });
                }
                urdf_rs::JointType::Fixed => acc *= origin_of(&j.origin),
                ref t => return Err(format!("joint '{}': type {t:?} is not supported in the chain", j.name)),
            }
        }
        Ok(Self { base, joints, tip: acc, pre })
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
        let (tip, frames) = self.frames(q);
        let point = |t: &Isometry3<f64>| t.translation.vector.into();
        std::iter::once(point(&self.base)).chain(frames.iter().map(point)).chain(std::iter::once(point(&tip))).collect()
    }

    /// Forward kinematics: the tip pose in the world frame.
    pub fn fk(&self, q: &[f64]) -> Isometry3<f64> {
        self.frames(q).0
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
        assert_eq!(*pts.last().unwrap(), <[f64; 3]>::from(rm65().fk(&[0.0; 6]).translation.vector));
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
                assert!((j[(k, i)] - dp[k]).abs() < 1e-5, "lin {k},{i}: {} vs {}", j[(k, i)], dp[k]);
                assert!((j[(3 + k, i)] - dr[k]).abs() < 1e-5, "ang {k},{i}");
            }
        }
    }
}
