//! The camera's parameters (the `camera.sensor` config section): defaults, presets and
//! their ranges.

use vocabulary::{FieldError, check_range};

/// Parameters of [`EventCamera`](super::EventCamera) (the `camera.sensor` config section). Defaults: a
/// DAVIS346-like sensor in simulation practice (docs/reference.md §3) with the fixed-pattern
/// and photoreceptor effects off, which is the closed loop's calibrated behaviour;
/// [`EventCameraConfig::realistic`] turns them on at typical values (docs/reference.md §3).
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct EventCameraConfig {
    /// ON contrast threshold `C_on` (log-intensity units). Default 0.2.
    pub threshold_on: f64,
    /// OFF contrast threshold `C_off` (log-intensity units). Default 0.2.
    pub threshold_off: f64,
    /// Refractory period (us): see [`EventCamera`](super::EventCamera) for the convention. Default 100.
    pub refractory_us: i64,
    /// What the refractory period does to the pixel. Default [`RefractoryModel::Circuit`].
    pub refractory_model: RefractoryModel,
    /// How the ball's own render pass is stepped. Default [`PixelModel::Exact`].
    pub pixel_model: PixelModel,
    /// Intensity of the static background (same arbitrary units as `ball_intensity`). Default 0.15.
    pub background: f64,
    /// Intensity of the ball's lit white surface. Default 1.0.
    pub ball_intensity: f64,
    /// Shot-noise events per pixel per second, over the whole sensor (0 = none). Default 0.05.
    pub noise_rate_hz: f64,
    /// Largest motion (px) of the projected ball centre (plus its radius change, its logo's
    /// surface, the bat's rim, the arm links' ends) per render step (the ball's own pass up to
    /// 4x it under [`PixelModel::Fast`]). Default 0.5.
    pub max_step_px: f64,
    /// Largest motion (px) of the projected ball's disk (centre plus radius change) between two
    /// renders of its smooth interior: the pixels it covers fully, away from its logo's edge,
    /// whose input changes only with the ball's translation (the shading does not turn with
    /// the spin) and smoothly, so a longer linear segment times their crossings as well as
    /// the rim's fine steps do. At most `max_step_px`: the interior is rendered at every step.
    /// 4x it under [`PixelModel::Fast`]. Default 2.0.
    pub interior_step_px: f64,
    /// Per-pixel threshold mismatch: std (log units) of each pixel's fixed `C_on` and `C_off`
    /// around the nominal values (floor 0.01). Default 0 (docs/reference.md §3: 0.02-0.05).
    pub threshold_sigma: f64,
    /// Photoreceptor cutoff (Hz) at full-white intensity 1.0; dimmer pixels are slower (v2e:
    /// `f (I + 20/255) / (1 + 20/255)`). 0 = no low-pass. Default 0 (docs/reference.md §3: ~300).
    pub lowpass_cutoff_hz: f64,
    /// Leak (ON) events per pixel per second. Default 0 (docs/reference.md §3: 0.01-0.1).
    pub leak_rate_hz: f64,
    /// Fraction of pixels that are hot (a fixed, seeded set). Default 0.
    pub hot_pixel_fraction: f64,
    /// Events per second of each hot pixel (random polarity). Default 200.
    pub hot_pixel_rate_hz: f64,
}

impl Default for EventCameraConfig {
    fn default() -> Self {
        Self {
            threshold_on: 0.2,
            threshold_off: 0.2,
            refractory_us: 100,
            refractory_model: RefractoryModel::Circuit,
            pixel_model: PixelModel::Exact,
            background: 0.15,
            ball_intensity: 1.0,
            noise_rate_hz: 0.05,
            max_step_px: 0.5,
            interior_step_px: 2.0,
            threshold_sigma: 0.0,
            lowpass_cutoff_hz: 0.0,
            leak_rate_hz: 0.0,
            hot_pixel_fraction: 0.0,
            hot_pixel_rate_hz: 200.0,
        }
    }
}

/// What a pixel does in the refractory period after an event (docs/reference.md §3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RefractoryModel {
    /// The DVS pixel circuit (Lichtsteiner et al. 2008): the event's reset holds the change
    /// amplifier's reset switch closed for the period, the reference follows the photoreceptor,
    /// and the period ends with the reference at the photoreceptor's level then. No event fires
    /// in the period and the change over it is not counted (IEBCS's sensor model).
    #[default]
    Circuit,
    /// ESIM's rule: a crossing in the period is dropped, but still moves the reference by one
    /// threshold (so the change is counted, and no burst follows the period).
    Esim,
}

/// How the ball's own render pass is stepped (docs/reference.md §3). The arm's pass and a pass
/// drawing the ball and the arm together are the same in both: the arm's cost is its bands'
/// per call, not its steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PixelModel {
    /// The reference: the ball's rim and its logo's surface move at most `max_step_px` per
    /// render step, each pixel's log intensity linear between renders.
    #[default]
    Exact,
    /// The ball's own pass at steps up to 4x as coarse (`max_step_px` x 4, 2 px by default;
    /// less for a ball under 16 px in radius: see [`EventCameraConfig::ball_pass_step_for_px`])
    /// and its smooth interior over stretches 4x as long (`interior_step_px` x 4), the logo's
    /// band grown by half the step. Each pixel's change over a step is rendered only over the
    /// part of it where the ball's rim or its logo's edge (their distances to the pixel, linear
    /// over the step) crosses the pixel, linear in the intensity: a ramp about as steep as the
    /// exact model's, placed from distances instead of renders.
    Fast,
}

impl PixelModel {
    /// How many times coarser than the configured steps the ball's pass is rendered.
    fn coarsening(self) -> f64 {
        match self {
            PixelModel::Exact => 1.0,
            PixelModel::Fast => 4.0,
        }
    }
}

impl EventCameraConfig {
    /// The largest motion (px) of the ball's rim and logo per step of the ball's own pass, at
    /// most (`r_px` = infinity).
    pub(crate) fn ball_pass_step_px(&self) -> f64 {
        self.max_step_px * self.pixel_model.coarsening()
    }

    /// [`Self::ball_pass_step_px`] for a ball of `r_px` (its largest radius over the call). Two
    /// disks `m` apart leave a waist of their hull uncovered, `m^2 / (8 r)` wide, whose
    /// pixels the ball crosses unseen between renders: the fast model's step keeps it no
    /// wider than the exact step leaves on a 1 px ball, `m = max_step_px sqrt(r_px)`.
    pub(crate) fn ball_pass_step_for_px(&self, r_px: f64) -> f64 {
        match self.pixel_model {
            PixelModel::Exact => self.max_step_px,
            PixelModel::Fast => (self.max_step_px * r_px.max(1.0).sqrt()).min(self.ball_pass_step_px()),
        }
    }

    /// The largest motion (px) of the ball's disk between renders of its smooth interior.
    pub(crate) fn interior_stretch_px(&self) -> f64 {
        self.interior_step_px * self.pixel_model.coarsening()
    }

    /// The refractory hold of the pixel circuit (us; 0 under ESIM's rule, which drops the
    /// period's events after the fact instead).
    pub(crate) fn hold_us(&self) -> f64 {
        match self.refractory_model {
            RefractoryModel::Circuit => self.refractory_us as f64,
            RefractoryModel::Esim => 0.0,
        }
    }

    /// The same configuration without shot noise, leak events, hot pixels or threshold
    /// mismatch: every event is a signal event and every pixel has the nominal thresholds.
    pub fn noise_free(self) -> Self {
        Self {
            noise_rate_hz: 0.0,
            leak_rate_hz: 0.0,
            hot_pixel_fraction: 0.0,
            threshold_sigma: 0.0,
            ..self
        }
    }

    /// The defaults plus the non-ideal effects at docs/reference.md §3 values: mismatch
    /// sigma 0.03, photoreceptor cutoff 300 Hz, leak 0.05 Hz, 1e-4 hot pixels at 200 Hz.
    pub fn realistic() -> Self {
        Self {
            threshold_sigma: 0.03,
            lowpass_cutoff_hz: 300.0,
            leak_rate_hz: 0.05,
            hot_pixel_fraction: 1e-4,
            ..Self::default()
        }
    }

    /// `Ok` if every field is in its allowed range, else a message naming the field (as
    /// `camera.sensor.<field>`) and the range. Thresholds below 0.01 would make a ball pass
    /// cost thousands of events per pixel; steps below 0.01 px would render pointlessly finely.
    /// Checks every parameter against its allowed range (fields named relative to this struct).
    pub fn validate(&self) -> Result<(), FieldError> {
        check_range("threshold_on", self.threshold_on, 0.01, 10.0)?;
        check_range("threshold_off", self.threshold_off, 0.01, 10.0)?;
        check_range("refractory_us", self.refractory_us as f64, 0.0, 1e6)?;
        check_range("background", self.background, 0.0, 1e6)?;
        check_range("ball_intensity", self.ball_intensity, 0.0, 1e6)?;
        check_range("noise_rate_hz", self.noise_rate_hz, 0.0, 1e4)?;
        check_range("max_step_px", self.max_step_px, 0.01, 5.0)?;
        check_range("interior_step_px", self.interior_step_px, 0.01, 20.0)?;
        check_range("threshold_sigma", self.threshold_sigma, 0.0, 1.0)?;
        check_range("lowpass_cutoff_hz", self.lowpass_cutoff_hz, 0.0, 1e6)?;
        check_range("leak_rate_hz", self.leak_rate_hz, 0.0, 1e4)?;
        check_range("hot_pixel_fraction", self.hot_pixel_fraction, 0.0, 0.1)?;
        check_range("hot_pixel_rate_hz", self.hot_pixel_rate_hz, 0.0, 1e5)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_config_is_valid_and_errors_name_the_field() {
        assert_eq!(EventCameraConfig::default().validate(), Ok(()));
        let bad = EventCameraConfig {
            threshold_off: 0.0,
            ..Default::default()
        };
        let msg = bad.validate().unwrap_err().to_string();
        assert!(msg.contains("threshold_off") && msg.contains("0.01"), "{msg}");
        let bad = EventCameraConfig {
            max_step_px: f64::NAN,
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().field(), "max_step_px");
        let bad = EventCameraConfig {
            interior_step_px: 0.0,
            ..Default::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .in_section("camera.sensor")
                .to_string()
                .contains("camera.sensor.interior_step_px")
        );
    }
}
