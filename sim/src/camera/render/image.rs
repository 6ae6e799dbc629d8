//! The static image: every pixel's ray through the lens and the static scene's radiance along
//! it, rendered once and shared by the cameras that see the same.

use nalgebra::Vector3;
use std::sync::{Arc, Mutex};
use vocabulary::Pinhole;

use crate::camera::pixel::{PixelState, log_intensity};
use crate::camera::scene::Scene;
use crate::optics::Distortion;

/// What a camera sees of the static scene, per pixel: its ray (the ideal normalised
/// coordinates of its centre, undistorted) and the static radiance (times the light level) and
/// its log. Rendered once (the table's lines are 3 x 3 supersampled; the lens is inverted per
/// pixel corner) and shared (`Arc`) by every camera with the same pinhole, lens, scene and
/// background: a batch renders its rig's once, not per trial.
#[derive(Debug)]
pub struct StaticImage {
    pub(crate) pinhole: Pinhole,
    pub(crate) distortion: Distortion,
    pub(crate) scene: Scene,
    pub(crate) background: f64,
    pub(crate) rays: Vec<[f64; 2]>,
    pub(crate) i_static: Vec<f64>,
    pub(crate) l_static: Vec<f64>,
    /// The per-pixel buffers of cameras dropped, for the next camera to fill: a batch's trials
    /// reuse their memory instead of faulting ~6 MB of fresh pages per DAVIS346 camera.
    /// Their contents are overwritten whole ([`StaticImage::spare_buffers`]).
    spare: Mutex<Vec<PixelBuffers>>,
}

/// A camera's per-pixel state and refractory clocks (`Tile::px`, `Tile::last_event_us`).
pub(in crate::camera) type PixelBuffers = (Vec<PixelState>, Vec<i64>);

impl StaticImage {
    pub fn render(pinhole: Pinhole, distortion: Distortion, scene: Scene, background: f64) -> Arc<Self> {
        let (w, h) = (pinhole.width as usize, pinhole.height as usize);
        let n_pixels = w * h;
        // Rays of the pixel corners; centres and supersamples interpolate them bilinearly.
        let corners: Vec<[f64; 2]> = (0..=h)
            .flat_map(|y| (0..=w).map(move |x| (x, y)))
            .map(|(x, y)| {
                let (xn, yn) = distortion.pixel_to_normalised(&pinhole, x as f64, y as f64);
                [xn, yn]
            })
            .collect();
        let ray_at = |x: usize, y: usize, fx: f64, fy: f64| -> [f64; 2] {
            let c = |xx: usize, yy: usize| corners[yy * (w + 1) + xx];
            let (a, b, c2, d) = (c(x, y), c(x + 1, y), c(x, y + 1), c(x + 1, y + 1));
            let lerp = |k: usize| (1.0 - fy) * ((1.0 - fx) * a[k] + fx * b[k]) + fy * ((1.0 - fx) * c2[k] + fx * d[k]);
            [lerp(0), lerp(1)]
        };
        let mut rays = Vec::with_capacity(n_pixels);
        for y in 0..h {
            for x in 0..w {
                rays.push(if distortion.is_none() {
                    [
                        (x as f64 + 0.5 - pinhole.cx) / pinhole.fx,
                        (y as f64 + 0.5 - pinhole.cy) / pinhole.fy,
                    ]
                } else {
                    ray_at(x, y, 0.5, 0.5)
                });
            }
        }
        let light = scene.light_level;
        let i_static: Vec<f64> = if scene.table.is_none() && scene.net.is_none() {
            vec![background * light; n_pixels]
        } else {
            let r_wc = pinhole.r_cw.inverse();
            const SS: usize = 3;
            let mut out = Vec::with_capacity(n_pixels);
            for y in 0..h {
                for x in 0..w {
                    let mut sum = 0.0;
                    for sy in 0..SS {
                        for sx in 0..SS {
                            let (fx, fy) = ((sx as f64 + 0.5) / SS as f64, (sy as f64 + 0.5) / SS as f64);
                            let r = ray_at(x, y, fx, fy);
                            let dir = r_wc * Vector3::new(r[0], r[1], 1.0);
                            sum += scene.static_radiance(&pinhole.center, &dir, background);
                        }
                    }
                    out.push(light * sum / (SS * SS) as f64);
                }
            }
            out
        };
        let l_static: Vec<f64> = i_static.iter().map(|&i| log_intensity(i)).collect();
        Arc::new(Self {
            pinhole,
            distortion,
            scene,
            background,
            rays,
            i_static,
            l_static,
            spare: Mutex::default(),
        })
    }

    /// Empty buffers with room for every pixel: a dropped camera's, or new ones.
    pub(in crate::camera) fn spare_buffers(&self) -> PixelBuffers {
        let n = self.rays.len();
        let (mut px, mut last) = self
            .spare
            .lock()
            .map(|mut s| s.pop())
            .ok()
            .flatten()
            .unwrap_or_default();
        px.clear();
        px.reserve(n);
        last.clear();
        last.reserve(n);
        (px, last)
    }

    /// Keeps a dropped camera's buffers for the next camera of this image.
    pub(in crate::camera) fn give_back(&self, buffers: PixelBuffers) {
        if let Ok(mut s) = self.spare.lock() {
            s.push(buffers);
        }
    }
}
