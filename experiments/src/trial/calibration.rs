//! What perception knows of each camera: its calibration. A calibrated rig triangulates with
//! ideal pinholes on undistorted image points; here the calibration is the renderer's camera
//! and lens as a calibration would find them, perturbed by `camera.calibration` (a focal
//! length off by a factor, a principal point off by some pixels, the distortion's coefficients
//! scaled), so that perception never reads the renderer's own optics.

use crate::config::CalibrationConfig;
use sim::optics::Distortion;
use vocabulary::Pinhole;

/// One camera's calibration and each pixel centre's ray (ideal normalised coordinates).
#[derive(Clone, Debug)]
pub struct Calibration {
    /// The calibrated ideal pinhole (intrinsics and pose).
    pub pinhole: Pinhole,
    /// The calibrated lens distortion.
    pub distortion: Distortion,
    /// Per pixel (row-major), its centre's ideal normalised coordinates; empty for an ideal
    /// lens, where they are `(x + 0.5 - cx) / fx` etc.
    rays: Vec<(f64, f64)>,
}

impl Calibration {
    /// The calibration of a camera whose truth is `pinhole` with `lens`, off by `error`.
    pub fn new(pinhole: &Pinhole, lens: &Distortion, error: &CalibrationConfig) -> Self {
        let mut pinhole = pinhole.clone();
        pinhole.fx *= error.focal_scale;
        pinhole.fy *= error.focal_scale;
        pinhole.cx += error.principal_offset_px[0];
        pinhole.cy += error.principal_offset_px[1];
        let s = error.distortion_scale;
        let distortion = Distortion {
            k1: lens.k1 * s,
            k2: lens.k2 * s,
            p1: lens.p1 * s,
            p2: lens.p2 * s,
        };
        let rays = if distortion.is_none() {
            Vec::new()
        } else {
            let (w, h) = (pinhole.width as usize, pinhole.height as usize);
            (0..w * h)
                .map(|i| distortion.pixel_to_normalised(&pinhole, (i % w) as f64 + 0.5, (i / w) as f64 + 0.5))
                .collect()
        };
        Self {
            pinhole,
            distortion,
            rays,
        }
    }

    /// An exact calibration of `pinhole` with `lens`.
    pub fn exact(pinhole: &Pinhole, lens: &Distortion) -> Self {
        let exact = CalibrationConfig {
            focal_scale: 1.0,
            principal_offset_px: [0.0, 0.0],
            distortion_scale: 1.0,
        };
        Self::new(pinhole, lens, &exact)
    }

    /// An image point (px, as the lens forms it) in the calibrated ideal pinhole's pixels: what
    /// triangulation takes.
    pub fn undistort_px(&self, (u, v): (f64, f64)) -> (f64, f64) {
        if self.distortion.is_none() {
            return (u, v);
        }
        let (x, y) = self.distortion.pixel_to_normalised(&self.pinhole, u, v);
        (
            self.pinhole.fx * x + self.pinhole.cx,
            self.pinhole.fy * y + self.pinhole.cy,
        )
    }

    /// Pixel `(x, y)`'s centre in ideal normalised coordinates (its ray's direction `(x, y, 1)`).
    pub fn ray(&self, x: u16, y: u16) -> (f64, f64) {
        match self.rays.get(y as usize * self.pinhole.width as usize + x as usize) {
            Some(&r) => r,
            None => (
                (x as f64 + 0.5 - self.pinhole.cx) / self.pinhole.fx,
                (y as f64 + 0.5 - self.pinhole.cy) / self.pinhole.fy,
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, Vector3};
    use sim::optics::SensorPreset;

    fn exact() -> CalibrationConfig {
        CalibrationConfig {
            focal_scale: 1.0,
            principal_offset_px: [0.0, 0.0],
            distortion_scale: 1.0,
        }
    }

    /// Points seen through the DAVIS346 preset lens, undistorted with an exact calibration,
    /// triangulate to where they are: within 1e-6 m over the pair's common view (the
    /// undistortion's Newton solve round-trips to 1e-6 px); with the distortion ignored
    /// (scale 0), up to centimetres off near the image's edges.
    #[test]
    fn undistorted_points_triangulate_to_the_truth() {
        let lens = SensorPreset::Davis346.lens_distortion();
        let target = Point3::new(0.0, -0.8, 0.15);
        let pins = [Point3::new(1.6, -0.4, 0.9), Point3::new(1.6, -1.4, 0.9)]
            .map(|eye| Pinhole::look_at(346, 260, 216.0, eye, target, Vector3::z()));
        let ignored = CalibrationConfig {
            distortion_scale: 0.0,
            ..exact()
        };
        let (mut worst_exact, mut worst_ignored): (f64, f64) = (0.0, 0.0);
        for i in 0..=10 {
            for j in 0..=6 {
                let p = Point3::new(-0.6 + 0.12 * i as f64, -1.5 + 0.1 * j as f64, 0.1 + 0.03 * j as f64);
                let seen: Vec<(f64, f64)> = pins.iter().map(|pin| lens.project(pin, &p).unwrap()).collect();
                if seen.iter().zip(&pins).any(|(&(u, v), pin)| !pin.in_image(u, v)) {
                    continue;
                }
                for (cal, worst) in [(exact(), &mut worst_exact), (ignored.clone(), &mut worst_ignored)] {
                    let cals: Vec<Calibration> = pins.iter().map(|pin| Calibration::new(pin, &lens, &cal)).collect();
                    let uv: Vec<(f64, f64)> = cals.iter().zip(&seen).map(|(c, &s)| c.undistort_px(s)).collect();
                    let t = perception::triangulate(&[&cals[0].pinhole, &cals[1].pinhole], &[uv[0], uv[1]]).unwrap();
                    *worst = worst.max((t.point - p).norm());
                }
            }
        }
        assert!(worst_exact < 1e-6, "{worst_exact}");
        assert!(worst_ignored > 0.01, "{worst_ignored}");
    }

    /// The per-pixel rays of a distorted calibration are its lens's undistortion of the pixel
    /// centres; an ideal lens's are the pinhole's.
    #[test]
    fn pixel_rays_undistort_the_pixel_centres() {
        let pin = SensorPreset::Davis346.pinhole_at(Point3::new(0.0, -3.0, 0.5), Point3::origin(), Vector3::z());
        let lens = SensorPreset::Davis346.lens_distortion();
        let cal = Calibration::new(&pin, &lens, &exact());
        let (x, y) = cal.ray(0, 0);
        let (xd, yd) = lens.distort(x, y);
        assert!((pin.fx * xd + pin.cx - 0.5).abs() < 1e-6 && (pin.fy * yd + pin.cy - 0.5).abs() < 1e-6);
        let ideal = Calibration::new(&pin, &Distortion::none(), &exact());
        assert_eq!(ideal.ray(10, 20), ((10.5 - pin.cx) / pin.fx, (20.5 - pin.cy) / pin.fy));
        // barrel distortion pulls the corner in: its ray points further out than the pinhole's
        assert!(x.abs() > ideal.ray(0, 0).0.abs());
    }
}
