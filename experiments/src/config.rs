//! The configuration: one TOML schema with embedded defaults, perception presets, a user file
//! and `--set key=value` overrides, merged in that order. Unknown keys and out-of-range values
//! are errors that name the key and what is allowed.

use serde::{Deserialize, Serialize};
use sim::ball::BallModel;
use sim::launcher::LauncherConfig;
use sim::world::Surfaces;
use std::collections::BTreeMap;
use toml::Value;

pub const DEFAULT_TOML: &str = include_str!("../configs/default.toml");
/// The paper's scenario (`pingpong reproduce`), an overlay on the defaults.
pub const PAPER_TOML: &str = include_str!("../configs/paper.toml");

/// The paper's scenarios (`reproduce --scenario NAME`): name -> TOML overlay. `paper` is the
/// rig of Fig. 5a (one arc from the machine to the bat); `paper-table` bounces the ball on the
/// robot's half first.
pub const SCENARIOS: &[(&str, &str)] = &[
    ("paper", PAPER_TOML),
    ("paper-table", include_str!("../configs/paper-table.toml")),
];

/// Preset names kept for an earlier name: (alias, the preset it stands for, why).
pub const PRESET_ALIASES: &[(&str, &str, &str)] = &[(
    "mixformer-40hz",
    "mixformer-37hz",
    "the paper's text calls its middle condition ~40 Hz; its figure measured 36.9 Hz",
)];

/// Built-in perception presets (`--perception NAME`): name -> TOML overlay (aliases included,
/// see [`PRESET_ALIASES`]).
pub fn perception_presets() -> BTreeMap<&'static str, &'static str> {
    BTreeMap::from([
        ("events", include_str!("../configs/perception/events.toml")),
        ("oracle", include_str!("../configs/perception/oracle.toml")),
        (
            "mixformer-23hz",
            include_str!("../configs/perception/mixformer-23hz.toml"),
        ),
        (
            "mixformer-37hz",
            include_str!("../configs/perception/mixformer-37hz.toml"),
        ),
        (
            "mixformer-40hz",
            include_str!("../configs/perception/mixformer-37hz.toml"),
        ),
        (
            "mixformer-55hz",
            include_str!("../configs/perception/mixformer-55hz.toml"),
        ),
        (
            "mixformer-frames-40hz",
            include_str!("../configs/perception/mixformer-frames-40hz.toml"),
        ),
        (
            "keeptrack-33hz",
            include_str!("../configs/perception/keeptrack-33hz.toml"),
        ),
    ])
}

/// The robots a configuration can start from (`--robot NAME`): name -> TOML overlay placing
/// the arm of that name (`rm65` is the defaults' own).
pub const ROBOTS: &[(&str, &str)] = &[("rm65", ""), ("iiwa14", include_str!("../configs/iiwa14.toml"))];

/// A configuration error: always names the key (or file) and what is allowed.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ConfigError(pub String);

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub trial: TrialConfig,
    pub ball: BallModel,
    pub surfaces: Surfaces,
    pub launcher: LauncherConfig,
    pub arm: ArmConfig,
    pub camera: CameraConfig,
    pub perception: PerceptionConfig,
    pub policy: PolicyConfig,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrialConfig {
    pub dt_us: i64,
    pub max_duration_s: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmConfig {
    pub urdf: String,
    pub bat_link: String,
    pub base_xyz: [f64; 3],
    pub base_yaw_deg: f64,
    pub q_seed: Vec<f64>,
    pub stiffness: f64,
    pub damping: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    pub width: u16,
    pub height: u16,
    pub focal_px: f64,
    pub left_eye: [f64; 3],
    pub right_eye: [f64; 3],
    pub target: [f64; 3],
    /// What the cameras draw in the closed loop.
    pub scene: CameraScene,
    /// The lens's radial-tangential distortion `[k1, k2, p1, p2]` (OpenCV's), through which
    /// the cameras render; perception undistorts with its calibration.
    pub distortion: [f64; 4],
    /// How far perception's calibration is off the cameras' true optics.
    pub calibration: CalibrationConfig,
    pub sensor: sim::camera::EventCameraConfig,
}

impl CameraConfig {
    /// The lens, as the renderer takes it.
    pub fn lens(&self) -> sim::optics::Distortion {
        let [k1, k2, p1, p2] = self.distortion;
        sim::optics::Distortion { k1, k2, p1, p2 }
    }
}

/// `camera.calibration`: the calibrated intrinsics are the true ones with the focal length
/// scaled by `focal_scale`, the principal point moved by `principal_offset_px` and the
/// distortion's coefficients scaled by `distortion_scale` (1, [0, 0], 1: an exact calibration).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationConfig {
    pub focal_scale: f64,
    pub principal_offset_px: [f64; 2],
    pub distortion_scale: f64,
}

/// The closed loop's camera scene (`camera.scene`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraScene {
    /// A flat ball over a uniform background (the trackers' calibrated scene).
    Ball,
    /// The table with its lines, the net, the textured spinning ball, the moving arm and bat.
    Full,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    Events,
    Oracle,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SamplingMode {
    Continuous,
    Frames,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LatencyKind {
    Profile,
    Fixed,
    Measured,
    /// A speed distribution fitted to a reported rate's mean, std, min and max.
    Speed,
    /// Per-cycle latencies replayed from a file.
    Trace,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatencyConfig {
    pub model: LatencyKind,
    pub mean_ms: f64,
    pub sigma_ms: f64,
    pub min_ms: f64,
    pub max_ms: f64,
    pub fixed_ms: f64,
    pub multiplier: f64,
    pub init_ms: f64,
    /// speed: the per-cycle output rate's statistics (Hz).
    pub speed_mean_hz: f64,
    pub speed_std_hz: f64,
    pub speed_min_hz: f64,
    pub speed_max_hz: f64,
    /// speed: a factor on all four (a faster or slower tracker of the same relative spread).
    pub speed_scale: f64,
    /// trace: the file (relative to the working directory) and how its rows are replayed.
    pub trace: String,
    pub trace_order: perception::latency::TraceOrder,
}

pub use perception::TrackerKind;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackerConfig {
    /// The tracker that follows the ball once the centroid detector has found it.
    pub kind: TrackerKind,
    pub search_margin_px: f64,
    pub min_events: usize,
    pub min_size_px: f64,
    pub cell_px: u16,
    /// external: the program and its arguments, and its timeouts.
    pub command: Vec<String>,
    pub startup_timeout_ms: f64,
    pub timeout_ms: f64,
}

impl TrackerConfig {
    /// The centroid family's parameters (the trackers' and the detector's).
    pub fn centroid(&self) -> perception::CentroidConfig {
        perception::CentroidConfig {
            search_margin_px: self.search_margin_px,
            min_events: self.min_events,
            min_size_px: self.min_size_px,
            cell_px: self.cell_px,
        }
    }

    /// The external tracker's settings.
    pub fn external(&self) -> perception::external::ExternalConfig {
        perception::external::ExternalConfig {
            command: self.command.clone(),
            startup_timeout_ms: self.startup_timeout_ms,
            timeout_ms: self.timeout_ms,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerceptionConfig {
    pub source: Source,
    pub sampling: SamplingMode,
    pub frame_hz: f64,
    pub window_ms: f64,
    pub min_period_us: i64,
    pub max_reprojection_px: f64,
    pub oracle_noise_m: f64,
    pub latency: LatencyConfig,
    pub tracker: TrackerConfig,
    pub self_filter: SelfFilterConfig,
}

/// `perception.self_filter`: the robot masks its own body (its URDF model placed by its
/// encoders' readings) out of the events before the trackers see them.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SelfFilterConfig {
    pub enabled: bool,
    pub margin_px: f64,
    pub bucket_us: i64,
}

impl SelfFilterConfig {
    /// The filter, if enabled.
    pub fn filter(&self) -> Option<perception::SelfFilter> {
        self.enabled.then_some(perception::SelfFilter {
            margin_px: self.margin_px,
            bucket_us: self.bucket_us,
        })
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyConfig {
    pub name: PolicyKind,
    /// paper-blocker: the face's tilt up from facing the opponent (deg).
    pub blocker_pitch_deg: f64,
    #[serde(flatten)]
    pub planner: control::planner::PlannerConfig,
}

/// The built-in policies (`policy.name`; see the README's Policies section).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum PolicyKind {
    /// The hit planner on a Kalman-filtered ball, estimates stamped at capture (t_in).
    PlannerKf,
    /// The hit planner, estimates stamped at arrival (t_out): latency uncompensated.
    Planner,
    /// The paper's authors' policy: a bat held in the ball's path.
    PaperBlocker,
}

impl PolicyKind {
    pub const ALL: [Self; 3] = [Self::PlannerKf, Self::Planner, Self::PaperBlocker];

    pub fn name(self) -> &'static str {
        match self {
            Self::PlannerKf => "planner-kf",
            Self::Planner => "planner",
            Self::PaperBlocker => "paper-blocker",
        }
    }
}

impl std::fmt::Display for PolicyKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for PolicyKind {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|k| k.name() == s).ok_or_else(|| {
            format!(
                "policy.name = {s:?} is unknown: allowed {}",
                Self::ALL.map(Self::name).join(", ")
            )
        })
    }
}

impl TryFrom<String> for PolicyKind {
    type Error = String;

    fn try_from(s: String) -> Result<Self, String> {
        s.parse()
    }
}

impl From<PolicyKind> for String {
    fn from(k: PolicyKind) -> String {
        k.name().to_owned()
    }
}

fn ms_to_us(ms: f64) -> i64 {
    (ms * 1000.0).round() as i64
}

impl LatencyConfig {
    /// The perception crate's latency model for this configuration; a trace is read (and
    /// checked) from its file here.
    pub fn model(&self) -> Result<perception::LatencyModel, ConfigError> {
        use perception::LatencyModel as M;
        Ok(match self.model {
            LatencyKind::Speed => M::Speed(perception::latency::SpeedStats {
                mean_hz: self.speed_mean_hz * self.speed_scale,
                std_hz: self.speed_std_hz * self.speed_scale,
                min_hz: self.speed_min_hz * self.speed_scale,
                max_hz: self.speed_max_hz * self.speed_scale,
            }),
            LatencyKind::Trace if self.trace.is_empty() => {
                return Err(ConfigError(
                    "perception.latency.trace: model = \"trace\" needs the trace file's path".into(),
                ));
            }
            LatencyKind::Trace => M::Trace(
                perception::latency::LatencyTrace::read(self.trace.as_ref(), self.trace_order)
                    .map_err(|e| ConfigError(format!("perception.latency.trace: {e}")))?,
            ),
            LatencyKind::Profile => M::Profile {
                mean_us: self.mean_ms * 1000.0,
                sigma_us: self.sigma_ms * 1000.0,
                min_us: ms_to_us(self.min_ms),
                max_us: ms_to_us(self.max_ms),
            },
            LatencyKind::Fixed => M::Fixed {
                latency_us: ms_to_us(self.fixed_ms),
            },
            LatencyKind::Measured => M::Measured {
                multiplier: self.multiplier,
            },
        })
    }
}

fn range(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    vocabulary::check_range(key, v, lo, hi).map_err(|e| ConfigError(e.to_string()))
}

/// A component's field-relative error, named from its section of the file.
fn in_section(section: &str) -> impl Fn(vocabulary::FieldError) -> ConfigError + '_ {
    move |e| ConfigError(e.in_section(section).to_string())
}

impl Config {
    /// Checks every value against its allowed range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        range("trial.dt_us", self.trial.dt_us as f64, 50.0, 1000.0)?;
        range("trial.max_duration_s", self.trial.max_duration_s, 0.1, 30.0)?;
        self.ball.validate().map_err(in_section("ball"))?;
        self.surfaces.table.validate().map_err(in_section("surfaces.table"))?;
        self.surfaces.bat.validate().map_err(in_section("surfaces.bat"))?;
        self.launcher.validate().map_err(in_section("launcher"))?;
        range("arm.stiffness", self.arm.stiffness, 1.0, 1e6)?;
        range("arm.damping", self.arm.damping, 0.0, 1e5)?;
        range("arm.base_yaw_deg", self.arm.base_yaw_deg, -360.0, 360.0)?;
        let c = &self.camera;
        range("camera.width", c.width as f64, 16.0, 4096.0)?;
        range("camera.height", c.height as f64, 16.0, 4096.0)?;
        range("camera.focal_px", c.focal_px, 10.0, 20000.0)?;
        c.sensor.validate().map_err(in_section("camera.sensor"))?;
        for (k, (v, lim)) in ["k1", "k2", "p1", "p2"]
            .iter()
            .zip(c.distortion.iter().zip([0.5, 0.5, 0.05, 0.05]))
        {
            range(&format!("camera.distortion ({k})"), *v, -lim, lim)?;
        }
        // the lens must not fold the image: r_d = r (1 + k1 r^2 + k2 r^4) rising with r out to
        // past the image's corner (else a distorted point has two ideal ones)
        let [k1, k2, _, _] = c.distortion;
        let r_corner = (0.25 * (c.width as f64).powi(2) + 0.25 * (c.height as f64).powi(2)).sqrt() / c.focal_px;
        if let Some(r) = (0..=100)
            .map(|i| 1.2 * r_corner * i as f64 / 100.0)
            .find(|r| 1.0 + 3.0 * k1 * r * r + 5.0 * k2 * r.powi(4) <= 0.0)
        {
            return Err(ConfigError(format!(
                "camera.distortion = {:?} folds the image at {:.0} px from its centre (the corner is at {:.0} px): allowed coefficients keep 1 + 3 k1 r^2 + 5 k2 r^4 > 0 out to 1.2x the corner's radius",
                c.distortion,
                r * c.focal_px,
                r_corner * c.focal_px
            )));
        }
        range("camera.calibration.focal_scale", c.calibration.focal_scale, 0.5, 2.0)?;
        for (k, v) in ["x", "y"].iter().zip(c.calibration.principal_offset_px) {
            range(
                &format!("camera.calibration.principal_offset_px ({k})"),
                v,
                -100.0,
                100.0,
            )?;
        }
        range(
            "camera.calibration.distortion_scale",
            c.calibration.distortion_scale,
            0.0,
            2.0,
        )?;
        if c.left_eye == c.right_eye {
            return Err(ConfigError(
                "camera.left_eye and camera.right_eye must differ (a stereo baseline)".into(),
            ));
        }
        let p = &self.perception;
        range("perception.frame_hz", p.frame_hz, 1.0, 10000.0)?;
        range("perception.window_ms", p.window_ms, 0.1, 1000.0)?;
        range("perception.min_period_us", p.min_period_us as f64, 1.0, 1e6)?;
        range("perception.max_reprojection_px", p.max_reprojection_px, 0.01, 1000.0)?;
        range("perception.oracle_noise_m", p.oracle_noise_m, 0.0, 1.0)?;
        let l = &p.latency;
        for (k, v) in [
            ("mean_ms", l.mean_ms),
            ("sigma_ms", l.sigma_ms),
            ("min_ms", l.min_ms),
            ("max_ms", l.max_ms),
            ("fixed_ms", l.fixed_ms),
            ("init_ms", l.init_ms),
        ] {
            range(&format!("perception.latency.{k}"), v, 0.0, 10000.0)?;
        }
        range("perception.latency.multiplier", l.multiplier, 1e-3, 1e3)?;
        for (k, v) in [
            ("speed_mean_hz", l.speed_mean_hz),
            ("speed_std_hz", l.speed_std_hz),
            ("speed_min_hz", l.speed_min_hz),
            ("speed_max_hz", l.speed_max_hz),
        ] {
            range(&format!("perception.latency.{k}"), v, 0.0, 100_000.0)?;
        }
        range("perception.latency.speed_scale", l.speed_scale, 0.01, 100.0)?;
        l.model()?.validate().map_err(|m| {
            // a speed model's fields are named speed_* in the file
            let field = if l.model == LatencyKind::Speed {
                format!("speed_{}", m.field)
            } else {
                m.field.to_string()
            };
            ConfigError(format!(
                "perception.latency.{field} must be {}, got {}",
                m.rule, m.value
            ))
        })?;
        let t = &p.tracker;
        range("perception.tracker.search_margin_px", t.search_margin_px, 0.0, 1000.0)?;
        range("perception.tracker.min_events", t.min_events as f64, 1.0, 1e6)?;
        range("perception.tracker.min_size_px", t.min_size_px, 0.5, 1000.0)?;
        range("perception.tracker.cell_px", t.cell_px as f64, 1.0, 256.0)?;
        range(
            "perception.tracker.startup_timeout_ms",
            t.startup_timeout_ms,
            1.0,
            600_000.0,
        )?;
        range("perception.tracker.timeout_ms", t.timeout_ms, 1.0, 600_000.0)?;
        let f = &p.self_filter;
        range("perception.self_filter.margin_px", f.margin_px, 0.0, 100.0)?;
        range("perception.self_filter.bucket_us", f.bucket_us as f64, 1.0, 10_000.0)?;
        if t.kind == TrackerKind::External && t.command.first().is_none_or(|p| p.is_empty()) {
            return Err(ConfigError("perception.tracker.kind = \"external\" needs perception.tracker.command, e.g. [\"python3\", \"my_tracker.py\"]".into()));
        }
        range("policy.blocker_pitch_deg", self.policy.blocker_pitch_deg, -45.0, 80.0)?;
        self.policy.planner.validate().map_err(in_section("policy"))
    }
}

/// Overlays `over` onto `base`; every key of `over` must exist in `base` (the defaults
/// define the schema). `path` is the dotted prefix for messages; `origin` names the source.
fn merge(base: &mut toml::Table, over: &toml::Table, path: &str, origin: &str) -> Result<(), ConfigError> {
    for (k, v) in over {
        let key = if path.is_empty() {
            k.clone()
        } else {
            format!("{path}.{k}")
        };
        let Some(slot) = base.get_mut(k) else {
            let allowed: Vec<&str> = base.keys().map(|s| s.as_str()).collect();
            return Err(ConfigError(format!(
                "{origin}: unknown key `{key}`: allowed keys here are {}",
                allowed.join(", ")
            )));
        };
        match (slot, v) {
            (Value::Table(b), Value::Table(o)) => merge(b, o, &key, origin)?,
            (Value::Table(_), _) => return Err(ConfigError(format!("{origin}: `{key}` is a section, not a value"))),
            (slot, v) => {
                // An integer where a float is expected is fine (`mean_ms = 20`).
                *slot = match (&*slot, v) {
                    (Value::Float(_), Value::Integer(i)) => Value::Float(*i as f64),
                    (Value::Array(a), Value::Array(o)) if a.first().is_some_and(|x| x.is_float()) => Value::Array(
                        o.iter()
                            .map(|x| {
                                if let Value::Integer(i) = x {
                                    Value::Float(*i as f64)
                                } else {
                                    x.clone()
                                }
                            })
                            .collect(),
                    ),
                    _ => v.clone(),
                };
            }
        }
    }
    Ok(())
}

/// Parses one `--set key=value`: the value is read as TOML (number, bool, array, quoted
/// string), and anything else as a bare string.
pub fn parse_set(s: &str) -> Result<toml::Table, ConfigError> {
    let (key, raw) = s.split_once('=').ok_or_else(|| {
        ConfigError(format!(
            "--set {s:?}: expected key=value, e.g. perception.latency.mean_ms=25"
        ))
    })?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(|p| p.is_empty()) {
        return Err(ConfigError(format!(
            "--set {s:?}: the key must be dotted, like section.key"
        )));
    }
    let value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| Value::String(raw.trim().to_string()));
    let mut table = toml::Table::new();
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = &mut table;
    for p in &parts[..parts.len() - 1] {
        cur = cur
            .entry(p.to_string())
            .or_insert_with(|| Value::Table(toml::Table::new()))
            .as_table_mut()
            .expect("fresh table");
    }
    cur.insert(parts[parts.len() - 1].to_string(), value);
    Ok(table)
}

/// Where the pieces of a configuration come from.
#[derive(Default)]
pub struct Sources<'a> {
    /// Embedded overlays applied first (e.g. the paper's scenario): (name, contents).
    pub scenario: Option<(&'a str, &'a str)>,
    /// A robot of [`ROBOTS`], applied before the file.
    pub robot: Option<&'a str>,
    /// A user file: (path for messages, contents).
    pub file: Option<(&'a str, &'a str)>,
    pub perception: Option<&'a str>,
    pub sets: &'a [String],
}

/// Builds the configuration: defaults, then the file, the preset, and the `--set`s.
pub fn load(src: &Sources) -> Result<Config, ConfigError> {
    let mut base: toml::Table = toml::from_str(DEFAULT_TOML).expect("embedded defaults parse");
    if let Some((name, text)) = src.scenario {
        let over: toml::Table = toml::from_str(text).expect("embedded scenarios parse");
        merge(&mut base, &over, "", name)?;
    }
    if let Some(name) = src.robot {
        let (_, text) = ROBOTS.iter().find(|(n, _)| *n == name).ok_or_else(|| {
            ConfigError(format!(
                "--robot {name:?} is unknown: allowed {}",
                ROBOTS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
            ))
        })?;
        let over: toml::Table = toml::from_str(text).expect("embedded robots parse");
        merge(&mut base, &over, "", &format!("robot {name}"))?;
    }
    if let Some((path, text)) = src.file {
        let over: toml::Table =
            toml::from_str(text).map_err(|e| ConfigError(format!("{path}: {}", e.to_string().trim())))?;
        merge(&mut base, &over, "", path)?;
    }
    if let Some(name) = src.perception {
        let presets = perception_presets();
        let text = presets.get(name).ok_or_else(|| {
            ConfigError(format!(
                "--perception {name:?} is unknown: allowed {}",
                presets.keys().copied().collect::<Vec<_>>().join(", ")
            ))
        })?;
        let over: toml::Table = toml::from_str(text).expect("embedded presets parse");
        merge(&mut base, &over, "", &format!("preset {name}"))?;
    }
    for s in src.sets {
        merge(&mut base, &parse_set(s)?, "", &format!("--set {s}"))?;
    }
    let cfg: Config = Value::Table(base)
        .try_into()
        .map_err(|e: toml::de::Error| ConfigError(format!("invalid value: {}", e.to_string().trim())))?;
    cfg.validate()?;
    Ok(cfg)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load_sets(sets: &[&str]) -> Result<Config, ConfigError> {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        load(&Sources {
            sets: &sets,
            ..Default::default()
        })
    }

    #[test]
    fn defaults_load_and_validate() {
        let c = load_sets(&[]).unwrap();
        assert_eq!(c.perception.source, Source::Events);
        assert_eq!(c.trial.dt_us, 1000);
    }

    /// The defaults file is the schema `--set` and config files are checked against: every
    /// field the structs have must be in it (else it could not be set), and it must hold the
    /// structs' own defaults where they have them (the camera's sensor section).
    #[test]
    fn every_config_field_is_in_the_defaults_file() {
        fn keys(t: &toml::Table, path: &str, out: &mut Vec<String>) {
            for (k, v) in t {
                let key = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                match v {
                    toml::Value::Table(sub) => keys(sub, &key, out),
                    _ => out.push(key),
                }
            }
        }
        let file: toml::Table = DEFAULT_TOML.parse().unwrap();
        let structs = toml::Table::try_from(load_sets(&[]).unwrap()).unwrap();
        let (mut in_file, mut in_structs) = (Vec::new(), Vec::new());
        keys(&file, "", &mut in_file);
        keys(&structs, "", &mut in_structs);
        let missing: Vec<&String> = in_structs.iter().filter(|k| !in_file.contains(k)).collect();
        assert!(
            missing.is_empty(),
            "not in configs/default.toml (so not settable): {missing:?}"
        );
        let sensor = toml::Table::try_from(sim::camera::EventCameraConfig::default()).unwrap();
        assert_eq!(
            &toml::Value::Table(sensor),
            &file["camera"]["sensor"],
            "camera.sensor differs from EventCameraConfig::default()"
        );
        // and a realistic sensor is one --set away
        let c = load_sets(&[
            "camera.sensor.threshold_sigma=0.03",
            "camera.sensor.lowpass_cutoff_hz=300",
            "camera.sensor.hot_pixel_fraction=1e-4",
        ])
        .unwrap();
        assert_eq!(
            (
                c.camera.sensor.threshold_sigma,
                c.camera.sensor.lowpass_cutoff_hz,
                c.camera.sensor.hot_pixel_fraction
            ),
            (0.03, 300.0, 1e-4)
        );
    }

    /// A lens that folds the image (r_d falling with r before the corner) is refused, naming
    /// where: k1 = -0.5 folds at r = 1 / sqrt(1.5) = 0.816, 176 px at f = 216 (the corner is at
    /// 216 px); the DAVIS346 C-mount lens does not.
    #[test]
    fn a_lens_that_folds_the_image_is_refused() {
        let e = load_sets(&["camera.distortion=[-0.5, 0, 0, 0]"]).unwrap_err().0;
        assert!(
            e.contains("camera.distortion")
                && e.contains("folds the image at 177 px")
                && e.contains("corner is at 216 px"),
            "{e}"
        );
        assert!(load_sets(&["camera.distortion=[-0.12, 0.02, 1e-4, -1e-4]"]).is_ok());
        let e = load_sets(&["camera.distortion=[0, 0, 0.2, 0]"]).unwrap_err().0;
        assert!(e.contains("camera.distortion (p1)") && e.contains("0.05"), "{e}");
    }

    #[test]
    fn set_overrides_and_coerces_integers() {
        let c = load_sets(&["perception.latency.mean_ms=25", "policy.target_xy=[0.1, 0.9]"]).unwrap();
        assert_eq!(c.perception.latency.mean_ms, 25.0);
        assert_eq!(c.policy.planner.target_xy, [0.1, 0.9]);
        let c = load_sets(&["perception.source=oracle"]).unwrap();
        assert_eq!(c.perception.source, Source::Oracle);
    }

    #[test]
    fn unknown_keys_and_bad_values_name_the_key() {
        let e = load_sets(&["perception.latncy.mean_ms=3"]).unwrap_err().0;
        assert!(e.contains("perception.latncy") && e.contains("latency"), "{e}");
        let e = load_sets(&["trial.dt_us=5000"]).unwrap_err().0;
        assert!(e.contains("trial.dt_us") && e.contains("50 ..= 1000"), "{e}");
        let e = load_sets(&["perception.source=camera"]).unwrap_err().0;
        assert!(e.contains("source") || e.contains("camera"), "{e}");
        let e = load_sets(&["policy.name=dancer"]).unwrap_err().0;
        assert!(e.contains("policy.name") && e.contains("planner-kf"), "{e}");
        let e = load_sets(&["nokey"]).unwrap_err().0;
        assert!(e.contains("key=value"), "{e}");
    }

    #[test]
    fn presets_apply_and_unknown_presets_are_named() {
        let c = load(&Sources {
            perception: Some("oracle"),
            ..Default::default()
        })
        .unwrap();
        assert_eq!(c.perception.source, Source::Oracle);
        assert_eq!(c.perception.latency.model, LatencyKind::Fixed);
        let e = load(&Sources {
            perception: Some("nope"),
            ..Default::default()
        })
        .unwrap_err()
        .0;
        assert!(e.contains("events") && e.contains("oracle"), "{e}");
    }
}
