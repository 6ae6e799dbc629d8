//! `pingpong export`: simulated sequences in the ESOT500 layout.

use super::{CliError, ConfigArgs, bad_input, failed, interactive, load};
use experiments::export::{self, DEFAULT_LEAD_IN_MS, GT_HZ, MIN_ROWS};
use experiments::trial::Rig;
use std::path::{Path, PathBuf};

/// Write simulated ping-pong sequences in the ESOT500 layout (aedat4/, anno_t/, test.txt)
/// with the events' signal/noise labels (labels/).
#[derive(clap::Args)]
pub struct Args {
    /// The dataset folder to write (new or empty).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of sequences.
    #[arg(long, default_value_t = 8, allow_negative_numbers = true)]
    pub sequences: usize,
    #[arg(long, value_enum, default_value = "davis346")]
    pub camera: export::Sensor,
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seed: u64,
    /// Simulated seconds of ground truth per sequence, from GT row 0 (a full-scene trial may
    /// end sooner).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub duration: f64,
    /// Events before GT row 0 (ms), from the ball's coming into view: the official
    /// preprocessing keeps every GT row of a window up to this long (0: row 0 at the first
    /// event, as exports were before).
    #[arg(long, default_value_t = DEFAULT_LEAD_IN_MS, allow_negative_numbers = true, value_parser = lead_in_ms)]
    pub lead_in_ms: u32,
    /// `ball`: the closed loop's flat ball alone; `full`: table, net, spinning textured ball
    /// and the bat of a closed-loop trial, through the sensor preset's lens.
    #[arg(long, value_enum, default_value = "ball")]
    pub scene: export::SceneKind,
    /// Both cameras of the rig: sequences `<name>_left` and `<name>_right` of the same motion.
    #[arg(long)]
    pub stereo: bool,
    #[command(flatten)]
    pub cfg: ConfigArgs,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let Args {
        out,
        sequences,
        camera,
        seed,
        duration,
        lead_in_ms,
        scene,
        stereo,
        cfg,
    } = args;
    if sequences == 0 || sequences > 10_000 {
        return Err(bad_input(format!("--sequences {sequences}: allowed 1 ..= 10000")));
    }
    // (at least a few rows of the 500 Hz ground truth)
    let min_s = MIN_ROWS as f64 / GT_HZ;
    if !(duration >= min_s && duration <= 60.0) {
        return Err(bad_input(format!("--duration {duration}: allowed {min_s} ..= 60 s")));
    }
    // The geometry and the scene come from the flags: a --set of them would be ignored.
    for set in &cfg.sets {
        let key = set.split('=').next().unwrap_or_default().trim();
        let flag = match key {
            "camera.width" | "camera.height" | "camera.focal_px" => {
                "--camera (davis346: 346 x 260 px, 4 mm lens; imx636: 1280 x 720 px, 8 mm lens)"
            }
            "camera.scene" => "--scene (ball or full)",
            _ => continue,
        };
        return Err(bad_input(format!("--set {key}: export takes it from {flag}")));
    }
    fresh_dir("--out", &out)?;
    // The full scene's trial plays with oracle perception: the sequence shows the world, not a tracker's effect on it.
    // Its trial runs until the ball has been in view for --duration at the latest, unless its outcome ends it sooner.
    let eyes = if stereo {
        export::Eyes::Stereo
    } else {
        export::Eyes::Left
    };
    let shot = export::Shot {
        sensor: camera,
        scene,
        eyes,
        duration_s: duration,
        lead_in_ms,
        tiles: export::camera_tiles(camera, sequences, eyes),
    };
    let full = scene == export::SceneKind::Full;
    let extra: Vec<String> = if full {
        vec![format!("trial.max_duration_s={}", shot.horizon_s().min(30.0))]
    } else {
        Vec::new()
    };
    let rig = Rig::new(load(&cfg, full.then_some("oracle"), &extra)?).map_err(bad_input)?;
    if camera == export::Sensor::Imx636 && !out.to_string_lossy().trim_end_matches('/').ends_with('H') {
        // esot500_preprocess.py takes a folder ending in "H" for ESOT500-H (1280 x 720) and any
        // other for 346 x 260
        eprintln!(
            "note: the official preprocessing reads a folder whose name does not end in 'H' as 346 x 260; \
             name an IMX636 export's folder like ESOT500-H (e.g. {}-H) for its 1280 x 720",
            out.display()
        );
    }
    // Sequences are independent: rendered in parallel, written in order.
    use rayon::prelude::*;
    let bar = experiments::output::progress_bar(sequences, 0, interactive());
    let seqs: Result<Vec<Vec<_>>, _> = (0..sequences)
        .into_par_iter()
        .map(|i| {
            let s = export::sequence(&rig, &shot, seed, i);
            bar.inc(1);
            s
        })
        .collect::<Result<_, _>>();
    bar.finish_and_clear();
    let seqs: Vec<_> = seqs.map_err(bad_input)?.into_iter().flatten().collect();
    let names = export::write_dataset(&out, &seqs).map_err(failed)?;
    let events: usize = seqs.iter().map(|s| s.events.len()).sum();
    eprintln!("wrote {} sequences ({events} events) to {}", names.len(), out.display());
    Ok(())
}

/// `--lead-in-ms`: whole milliseconds, 0 ..= 1000.
fn lead_in_ms(s: &str) -> Result<u32, String> {
    s.trim()
        .parse::<u32>()
        .ok()
        .filter(|&ms| ms <= 1000)
        .ok_or_else(|| format!("{s}: allowed whole milliseconds 0 ..= 1000"))
}

/// Checks that `dir` (the value of `flag`) is a new or empty directory, so that writing a
/// dataset there replaces nothing.
fn fresh_dir(flag: &str, dir: &Path) -> Result<(), CliError> {
    let allowed = "allowed: a new or empty directory";
    if dir.exists() && !dir.is_dir() {
        return Err(bad_input(format!(
            "{flag} {}: a file, not a directory; {allowed}",
            dir.display()
        )));
    }
    match std::fs::read_dir(dir).map(|mut entries| entries.next().is_none()) {
        Ok(true) => Ok(()),
        Ok(false) => Err(bad_input(format!(
            "{flag} {}: the directory is not empty; {allowed}",
            dir.display()
        ))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(bad_input(format!("{flag} {}: {e}; {allowed}", dir.display()))),
    }
}
