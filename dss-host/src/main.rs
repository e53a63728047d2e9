//! `dss`: command-line front end of dss-host.

use clap::{Parser, Subcommand, ValueEnum};
use dss_host::single::{
    run_single, ShapeKind, SingleSettings, System, GOAL_TOLERANCE, MAX_SAMPLES,
};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Distributed stochastic search for multi-agent MPC: host runs.
#[derive(Parser)]
#[command(name = "dss", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Runs the built-in single-agent tasks: a unicycle, a Dubins car and a quadcopter each drive
    /// to a goal past an obstacle that blocks the straight line (MPC with stochastic search).
    Run {
        /// Shape function of the search.
        #[arg(long, value_enum, default_value_t = Optimizer::Tsallis)]
        optimizer: Optimizer,
        /// Noise seed (runs are replayable: same seed, same trajectories).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Samples per SS iteration (1 to 1024).
        #[arg(long, default_value_t = 256)]
        samples: usize,
        /// SS iterations per control tick.
        #[arg(long, default_value_t = 3)]
        iterations: usize,
        /// Control ticks of 0.02 s.
        #[arg(long, default_value_t = 300)]
        steps: usize,
        /// Output directory for trajectories.csv.
        #[arg(long, default_value = "out/run")]
        out: PathBuf,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum Optimizer {
    Mppi,
    Tsallis,
    Cem,
    CemSoft,
}

impl From<Optimizer> for ShapeKind {
    fn from(o: Optimizer) -> Self {
        match o {
            Optimizer::Mppi => ShapeKind::Mppi,
            Optimizer::Tsallis => ShapeKind::Tsallis,
            Optimizer::Cem => ShapeKind::CemHard,
            Optimizer::CemSoft => ShapeKind::CemSoft,
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            optimizer,
            seed,
            samples,
            iterations,
            steps,
            out,
        } => {
            if samples == 0 || samples > MAX_SAMPLES {
                eprintln!("error: --samples must be between 1 and {MAX_SAMPLES}, got {samples}");
                return ExitCode::from(2);
            }
            if iterations == 0 {
                eprintln!("error: --iterations must be at least 1");
                return ExitCode::from(2);
            }
            let settings = SingleSettings {
                samples,
                iterations,
                steps,
                seed,
            };
            match run(optimizer.into(), &settings, &out) {
                Ok(true) => ExitCode::SUCCESS,
                Ok(false) => ExitCode::from(1),
                Err(e) => {
                    eprintln!("error: writing to {}: {e}", out.display());
                    ExitCode::from(2)
                }
            }
        }
    }
}

/// Runs every system; `Ok(true)` when all arrive without a collision.
fn run(kind: ShapeKind, settings: &SingleSettings, out: &PathBuf) -> std::io::Result<bool> {
    std::fs::create_dir_all(out)?;
    let csv_path = out.join("trajectories.csv");
    let mut csv = std::io::BufWriter::new(std::fs::File::create(&csv_path)?);
    writeln!(csv, "system,optimizer,tick,x,y,z")?;
    println!(
        "single-agent MPC, {}, M = {}, {} SS iterations per tick, {} ticks of 0.02 s, seed {}",
        kind.name(),
        settings.samples,
        settings.iterations,
        settings.steps,
        settings.seed
    );
    println!("| system | arrived (tick) | final error (m) | collisions | wall time (s) |");
    println!("|---|---|---|---|---|");
    let mut all_ok = true;
    for system in System::ALL {
        let start = Instant::now();
        let outcome = run_single::<f32>(system, kind, settings);
        let seconds = start.elapsed().as_secs_f64();
        for (tick, p) in outcome.positions.iter().enumerate() {
            writeln!(
                csv,
                "{},{},{tick},{},{},{}",
                system.name(),
                kind.name(),
                p[0],
                p[1],
                p[2]
            )?;
        }
        let arrived = outcome
            .arrived_at
            .map_or("no".to_string(), |t| t.to_string());
        println!(
            "| {} | {arrived} | {:.3} | {} | {seconds:.2} |",
            system.name(),
            outcome.final_error,
            outcome.collisions
        );
        all_ok &= outcome.success();
    }
    csv.flush()?;
    println!(
        "{}; trajectories in {}",
        if all_ok {
            format!("all arrived within {GOAL_TOLERANCE} m without a collision")
        } else {
            "NOT all arrived without a collision".to_string()
        },
        csv_path.display()
    );
    Ok(all_ok)
}
