//! The robot's view of itself, as an exported full-scene sequence carries it for the offline
//! self-filter (`pingpong stare --self-filter`): `robot/<seq>.json`, the robot's model at each
//! encoder reading (the URDF chain's skeleton and bat frame by forward kinematics, the links'
//! and blade's radii), and `calibration/<seq>.json`, the camera's calibration (pinhole and
//! lens). Times are microseconds after the sequence's first event, the clock the evaluation
//! re-bases the events to.

use crate::trial::Calibration;
use crate::trial::scene::ArmTrack;
use nalgebra::{Matrix3, Point3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};
use sim::optics::Distortion;
use std::path::{Path, PathBuf};
use vocabulary::Pinhole;

/// One encoder reading's body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyFrame {
    pub t_us: i64,
    /// The base, each joint's origin and the bat frame's origin (m, world).
    pub skeleton: Vec<[f64; 3]>,
    pub bat_center: [f64; 3],
    pub bat_normal: [f64; 3],
}

/// `robot/<seq>.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    pub link_radius_m: f64,
    pub bat_radius_m: f64,
    pub frames: Vec<BodyFrame>,
}

/// `calibration/<seq>.json`: the pinhole (OpenCV frame: x right, y down, z forward), its pose
/// (world to camera rotation, centre) and the lens's `[k1, k2, p1, p2]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    pub width: u16,
    pub height: u16,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Rows of the world-to-camera rotation.
    pub r_cw: [[f64; 3]; 3],
    pub center: [f64; 3],
    pub distortion: [f64; 4],
}

impl CameraFile {
    pub fn new(pin: &Pinhole, lens: &Distortion) -> Self {
        let m = pin.r_cw.matrix();
        Self {
            width: pin.width,
            height: pin.height,
            fx: pin.fx,
            fy: pin.fy,
            cx: pin.cx,
            cy: pin.cy,
            r_cw: [0, 1, 2].map(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]]),
            center: pin.center.coords.into(),
            distortion: [lens.k1, lens.k2, lens.p1, lens.p2],
        }
    }

    /// The calibration it records (exact: it is what the camera rendered with).
    pub fn calibration(&self) -> Calibration {
        let r = Matrix3::from_fn(|i, j| self.r_cw[i][j]);
        let pin = Pinhole {
            width: self.width,
            height: self.height,
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
            r_cw: Rotation3::from_matrix_unchecked(r),
            center: Point3::from(self.center),
        };
        let [k1, k2, p1, p2] = self.distortion;
        Calibration::exact(&pin, &Distortion { k1, k2, p1, p2 })
    }
}

/// Why a sequence's body or calibration file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum BodyFileError {
    #[error("{}: {error} (--self-filter needs the robot/ and calibration/ files a full-scene export writes)", path.display())]
    Read { path: PathBuf, error: std::io::Error },
    #[error("{}: {error}", path.display())]
    Parse { path: PathBuf, error: serde_json::Error },
    #[error("{}: {what}", path.display())]
    Invalid { path: PathBuf, what: String },
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, BodyFileError> {
    let text = std::fs::read_to_string(path).map_err(|error| BodyFileError::Read {
        path: path.to_path_buf(),
        error,
    })?;
    serde_json::from_str(&text).map_err(|error| BodyFileError::Parse {
        path: path.to_path_buf(),
        error,
    })
}

/// Sequence `name`'s robot and camera from `dataset`, checked: frames in time order with
/// finite coordinates, positive radii and focal lengths, the camera's size that of its events.
pub fn load(dataset: &Path, name: &str, size: (u16, u16)) -> Result<(ArmTrack, Calibration), BodyFileError> {
    let robot_path = dataset.join("robot").join(format!("{name}.json"));
    let cam_path = dataset.join("calibration").join(format!("{name}.json"));
    let robot: RobotFile = read_json(&robot_path)?;
    let cam: CameraFile = read_json(&cam_path)?;
    let invalid = |path: &Path, what: String| BodyFileError::Invalid {
        path: path.to_path_buf(),
        what,
    };
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !(robot.link_radius_m > 0.0 && robot.bat_radius_m > 0.0) {
        return Err(invalid(
            &robot_path,
            "link_radius_m and bat_radius_m must be > 0".into(),
        ));
    }
    for (k, f) in robot.frames.iter().enumerate() {
        let coords: Vec<f64> = f
            .skeleton
            .iter()
            .flatten()
            .chain(&f.bat_center)
            .chain(&f.bat_normal)
            .copied()
            .collect();
        if !finite(&coords) || f.skeleton.len() < 2 || Vector3::from(f.bat_normal).norm() == 0.0 {
            return Err(invalid(
                &robot_path,
                format!(
                    "frames[{k}]: a skeleton of at least 2 finite points and a finite, non-zero bat normal are needed"
                ),
            ));
        }
        if k > 0 && f.t_us <= robot.frames[k - 1].t_us {
            return Err(invalid(
                &robot_path,
                format!("frames[{k}]: t_us {} is not after the previous frame's", f.t_us),
            ));
        }
    }
    if (cam.width, cam.height) != size {
        return Err(invalid(
            &cam_path,
            format!(
                "the camera is {} x {}, the sequence's events {} x {}",
                cam.width, cam.height, size.0, size.1
            ),
        ));
    }
    if !(cam.fx > 0.0
        && cam.fy > 0.0
        && finite(&[cam.cx, cam.cy])
        && finite(cam.r_cw.as_flattened())
        && finite(&cam.center)
        && finite(&cam.distortion))
    {
        return Err(invalid(
            &cam_path,
            "fx and fy must be > 0 and every value finite".into(),
        ));
    }
    let mut track = ArmTrack::with_radii(robot.link_radius_m, robot.bat_radius_m);
    for f in &robot.frames {
        track.push_pose(
            f.t_us,
            Point3::from(f.bat_center),
            Vector3::from(f.bat_normal),
            &f.skeleton,
        );
    }
    Ok((track, cam.calibration()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> (Pinhole, Distortion) {
        let pin = Pinhole::look_at(
            346,
            260,
            216.0,
            Point3::new(1.6, -0.4, 0.9),
            Point3::new(0.0, -0.8, 0.15),
            Vector3::z(),
        );
        let lens = Distortion {
            k1: -0.12,
            k2: 0.02,
            p1: 1e-4,
            p2: -1e-4,
        };
        (pin, lens)
    }

    /// A camera file read back is the camera it was written from: the same pinhole (pose to
    /// the last bit through JSON's shortest round-trip floats) and lens.
    #[test]
    fn a_camera_file_round_trips() {
        let (pin, lens) = camera();
        let text = serde_json::to_string(&CameraFile::new(&pin, &lens)).unwrap();
        let back: CameraFile = serde_json::from_str(&text).unwrap();
        let cal = back.calibration();
        assert_eq!(cal.pinhole, pin);
        assert_eq!(cal.distortion, lens);
    }

    /// Bad files are named with what is wrong: a missing robot file, frames out of order, a
    /// camera of another size than the events'.
    #[test]
    fn bad_body_files_are_named() {
        let dir = std::env::temp_dir().join(format!("pingpong-body-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("calibration")).unwrap();
        std::fs::create_dir_all(dir.join("robot")).unwrap();
        let (pin, lens) = camera();
        std::fs::write(
            dir.join("calibration/s.json"),
            serde_json::to_string(&CameraFile::new(&pin, &lens)).unwrap(),
        )
        .unwrap();
        let e = load(&dir, "s", (346, 260)).err().unwrap().to_string();
        assert!(e.contains("robot/s.json") && e.contains("--self-filter needs"), "{e}");
        let frame = |t_us| BodyFrame {
            t_us,
            skeleton: vec![[0.0, -1.9, 0.3], [0.0, -1.9, 0.5]],
            bat_center: [0.0, -1.6, 0.3],
            bat_normal: [0.0, 1.0, 0.0],
        };
        let robot = |frames| RobotFile {
            link_radius_m: 0.04,
            bat_radius_m: 0.076,
            frames,
        };
        let write =
            |r: &RobotFile| std::fs::write(dir.join("robot/s.json"), serde_json::to_string(r).unwrap()).unwrap();
        write(&robot(vec![frame(0), frame(0)]));
        let e = load(&dir, "s", (346, 260)).err().unwrap().to_string();
        assert!(e.contains("frames[1]: t_us 0 is not after"), "{e}");
        write(&robot(vec![frame(0), frame(1000)]));
        let e = load(&dir, "s", (1280, 720)).err().unwrap().to_string();
        assert!(
            e.contains("calibration/s.json: the camera is 346 x 260, the sequence's events 1280 x 720"),
            "{e}"
        );
        assert!(load(&dir, "s", (346, 260)).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
