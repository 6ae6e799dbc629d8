//! `pingpong eval`: existing prediction files scored against a dataset's ground truth.

use super::{CliError, bad_input};
use experiments::evaluation as ev;
use std::path::PathBuf;

/// Score existing official-layout prediction files against a dataset's ground truth.
#[derive(clap::Args)]
pub struct Args {
    #[arg(long)]
    pub dataset: PathBuf,
    /// The folder with <seq>.txt prediction files.
    #[arg(long)]
    pub results: PathBuf,
    #[arg(long)]
    pub split: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let Args {
        dataset,
        results,
        split,
    } = args;
    let names = ev::split(&dataset, split.as_deref()).map_err(bad_input)?;
    let mut rows = Vec::new();
    for name in &names {
        let gt_path = dataset.join("anno_t").join(format!("{name}.txt"));
        let gt_text =
            std::fs::read_to_string(&gt_path).map_err(|e| bad_input(format!("{}: {e}", gt_path.display())))?;
        let (_, gt) = perception::dataset::parse_annotations(&gt_path, &gt_text).map_err(bad_input)?;
        let p = results.join(format!("{name}.txt"));
        let text = std::fs::read_to_string(&p).map_err(|e| bad_input(format!("{}: {e}", p.display())))?;
        let (scores, n) = ev::score_text(&gt, &p, &text).map_err(bad_input)?;
        if n != gt.len() {
            let fix = if n > gt.len() {
                "its extra rows ignored"
            } else {
                "its missing rows scored as empty boxes"
            };
            // the official scorer cuts or pads too, but stops with an IndexError on a file of
            // zero or one rows (numpy reads them as 1-D)
            let official = if n <= 1 {
                "where the official evaluator stops with an error on a file of 0 or 1 rows"
            } else {
                "as the official evaluator does"
            };
            eprintln!(
                "warning: {} has {} rows for {} GT rows: {fix}, {official}",
                p.display(),
                n,
                gt.len()
            );
        }
        rows.push((name.clone(), scores));
    }
    print!("{}", ev::table(rows).pretty());
    Ok(())
}
