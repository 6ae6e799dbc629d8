//! `pingpong reproduce`: the paper's Fig. 5c, five perception conditions in batches of 20.

use super::{
    CliError, ConfigArgs, ReplayArgs, bad_input, create_out, interactive, worker_threads, write, write_png,
    write_replay,
};
use experiments::reproduce;
use experiments::trial::Rig;
use std::path::PathBuf;
use std::time::Instant;

/// Reproduce Fig. 5c: the paper's five perception conditions on its scenario, in batches
/// of 20 trials; writes fig5c.csv, fig5c.svg and fig5c.png.
#[derive(clap::Args)]
pub struct Args {
    /// Batches of 20 trials per condition: 10 by default, enough for the three findings to
    /// be significant; 1 is the paper's single batch.
    #[arg(long, default_value_t = 10)]
    pub batches: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The paper's scenario: paper (Fig. 5a: one arc from the machine to the bat) or
    /// paper-table (the ball bounces on the robot's half first).
    #[arg(long, default_value = "paper")]
    pub scenario: String,
    #[arg(long, default_value = "out/reproduce")]
    pub out: PathBuf,
    #[command(flatten)]
    pub cfg: ConfigArgs,
    #[arg(long)]
    pub threads: Option<usize>,
    /// (the replay shows the trials of every condition, under PRESET/trialK/)
    #[command(flatten)]
    pub replay: ReplayArgs,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let Args {
        batches,
        seed,
        scenario,
        out,
        cfg,
        threads,
        replay,
    } = args;
    if batches == 0 || batches > 1000 {
        return Err(bad_input(format!("--batches {batches}: allowed 1 ..= 1000")));
    }
    let replayed = replay.trials(batches * reproduce::TRIALS_PER_BATCH)?;
    let file_text = cfg.file()?;
    let file = file_text.as_ref().map(|(p, t)| (p.as_str(), t.as_str()));
    let threads = worker_threads(threads);
    let wall = Instant::now();
    let rs = reproduce::run(
        &scenario,
        cfg.robot.as_deref(),
        file,
        &cfg.sets,
        batches,
        seed,
        threads,
        interactive(),
    )
    .map_err(bad_input)?;
    create_out(&out)?;
    write(&out.join("fig5c.csv"), reproduce::csv(&rs).as_bytes())?;
    let svg = reproduce::svg(&rs);
    write(&out.join("fig5c.svg"), svg.as_bytes())?;
    write_png(&out, "fig5c.png", &svg)?;
    print!("{}", reproduce::table(&rs));
    eprintln!(
        "wall {:.1} s; wrote fig5c.csv, fig5c.svg and fig5c.png in {}",
        wall.elapsed().as_secs_f64(),
        out.display()
    );
    if let Some(path) = replay.rerun {
        let rigs = reproduce::rigs(&scenario, cfg.robot.as_deref(), file, &cfg.sets).map_err(bad_input)?;
        let sets: Vec<(&Rig, Vec<(usize, String)>)> = rigs
            .iter()
            .map(|(c, rig)| {
                (
                    rig,
                    replayed
                        .iter()
                        .map(|&k| (k, format!("{}/trial{k}/", c.preset)))
                        .collect(),
                )
            })
            .collect();
        write_replay(&sets, seed, &path)?;
    }
    Ok(())
}
