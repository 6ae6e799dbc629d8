//! `pingpong`: the closed-loop robotic table-tennis simulator with event-camera perception.

use clap::{Parser, Subcommand};
use experiments::batch;
use experiments::config::{self, Sources};
use experiments::rig::Rig;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(name = "pingpong", version, about = "Closed-loop robotic table tennis with event-camera perception under STARE")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a batch of trials and write summary.json and trials.csv.
    Batch {
        /// Number of trials.
        #[arg(long, default_value_t = 20)]
        trials: usize,
        /// Batch seed: trial i uses a seed derived from (seed, i).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output folder (created if missing).
        #[arg(long, default_value = "out/batch")]
        out: PathBuf,
        /// A TOML file overriding the embedded defaults.
        #[arg(long)]
        config: Option<PathBuf>,
        /// A perception preset: events (default) or oracle.
        #[arg(long)]
        perception: Option<String>,
        /// The policy (policy.name).
        #[arg(long)]
        policy: Option<String>,
        /// Override one key, e.g. --set perception.latency.mean_ms=40 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Worker threads (results do not depend on it); default: all cores.
        #[arg(long)]
        threads: Option<usize>,
    },
}

/// Bad input: message on stderr, exit code 2.
fn bad_input(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {msg}");
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Batch { trials, seed, out, config, perception, policy, mut sets, threads } => {
            let file_text = match &config {
                Some(p) => match std::fs::read_to_string(p) {
                    Ok(t) => Some((p.display().to_string(), t)),
                    Err(e) => return bad_input(format!("--config {}: {e}", p.display())),
                },
                None => None,
            };
            if let Some(p) = policy {
                sets.push(format!("policy.name=\"{p}\""));
            }
            let src = Sources { file: file_text.as_ref().map(|(p, t)| (p.as_str(), t.as_str())), perception: perception.as_deref(), sets: &sets };
            let cfg = match config::load(&src) {
                Ok(c) => c,
                Err(e) => return bad_input(e),
            };
            let rig = match Rig::new(cfg) {
                Ok(r) => r,
                Err(e) => return bad_input(e),
            };
            if trials == 0 {
                return bad_input("--trials must be at least 1");
            }
            if let Err(e) = std::fs::create_dir_all(&out) {
                return bad_input(format!("--out {}: {e}", out.display()));
            }
            let threads = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            let wall = Instant::now();
            let records = batch::run(&rig, trials, seed, threads, std::io::IsTerminal::is_terminal(&std::io::stderr()));
            let wall_s = wall.elapsed().as_secs_f64();
            let summary = batch::summary(&rig, &records, seed);
            let json = serde_json::to_string_pretty(&summary).expect("summary serialises") + "\n";
            for (name, bytes) in [("summary.json", json.as_bytes()), ("trials.csv", batch::csv(&records).as_bytes())] {
                if let Err(e) = batch::write_atomic(&out.join(name), bytes) {
                    eprintln!("error: writing {}: {e}", out.join(name).display());
                    return ExitCode::from(1);
                }
            }
            print!("{}", batch::table(&summary));
            let sim_s = summary["simulated_s"].as_f64().unwrap_or(0.0);
            eprintln!("wall {wall_s:.2} s on {threads} threads; simulated {sim_s:.2} s ({:.1}x real time overall)", sim_s / wall_s.max(1e-9));
            eprintln!("wrote {} and {}", out.join("summary.json").display(), out.join("trials.csv").display());
            ExitCode::SUCCESS
        }
    }
}
