//! `dss single`: the single-agent tasks ([`crate::single::run_single`]) with a markdown table
//! and their trajectories in a CSV file.

use super::{shape_kind, Failure};
use crate::single::{run_single, ShapeKind, SingleSettings, System, GOAL_TOLERANCE, MAX_SAMPLES};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Runs the single-agent MPC tasks (unicycle, Dubins car, quadcopter).
///
/// The single-agent tasks: a unicycle, a Dubins car and a quadcopter each drive to a goal
/// past an obstacle that blocks the straight line (MPC with stochastic search).
#[derive(clap::Args)]
pub struct SingleArgs {
    /// Shape function of the search.
    #[arg(long, value_parser = shape_kind(), default_value_t = ShapeKind::Tsallis)]
    pub optimizer: ShapeKind,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Samples per SS iteration (1 to 1024).
    #[arg(long, default_value_t = 256)]
    pub samples: usize,
    /// SS iterations per control tick.
    #[arg(long, default_value_t = 3)]
    pub iterations: usize,
    /// Control ticks of 0.02 s.
    #[arg(long, default_value_t = 300)]
    pub steps: usize,
    /// Output directory for trajectories.csv.
    #[arg(long, default_value = "out/single")]
    pub out: PathBuf,
}

impl SingleArgs {
    /// The settings of the runs, or why the arguments are out of range.
    pub fn settings(&self) -> Result<SingleSettings, Failure> {
        if self.samples == 0 || self.samples > MAX_SAMPLES {
            return Err(Failure::Input(format!(
                "--samples must be between 1 and {MAX_SAMPLES}, got {}",
                self.samples
            )));
        }
        if self.iterations == 0 {
            return Err(Failure::Input("--iterations must be at least 1".into()));
        }
        Ok(SingleSettings {
            samples: self.samples,
            iterations: self.iterations,
            steps: self.steps,
            seed: self.seed,
        })
    }

    /// Runs every system; [`Failure::Check`] unless all arrive without a collision.
    pub fn execute(self) -> Result<(), Failure> {
        let settings = self.settings()?;
        match run_all(self.optimizer, &settings, &self.out) {
            Ok(true) => Ok(()),
            Ok(false) => Err(Failure::Check),
            Err(e) => Err(Failure::Input(format!(
                "writing to {}: {e}",
                self.out.display()
            ))),
        }
    }
}

/// Runs every single-agent system, a table row each, their positions into
/// `out/trajectories.csv`; `Ok(true)` when all arrive without a collision.
fn run_all(kind: ShapeKind, settings: &SingleSettings, out: &Path) -> std::io::Result<bool> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{parse, refused};

    #[test]
    fn the_defaults_are_the_default_settings_and_tsallis() {
        let a: SingleArgs = parse("dss single");
        assert_eq!(a.optimizer, ShapeKind::Tsallis);
        assert_eq!(a.settings(), Ok(SingleSettings::default()));
        assert_eq!(a.out, PathBuf::from("out/single"));
        assert!(refused("dss single --optimizer adam"));
    }

    #[test]
    fn samples_and_iterations_out_of_range_are_bad_input() {
        for (flags, message) in [
            ("--samples 0", "--samples must be between 1 and 1024, got 0"),
            (
                "--samples 1025",
                "--samples must be between 1 and 1024, got 1025",
            ),
            ("--iterations 0", "--iterations must be at least 1"),
        ] {
            let a: SingleArgs = parse(&format!("dss single {flags}"));
            let e = a.settings().unwrap_err();
            assert_eq!((e.code(), e.message()), (2, Some(message)));
        }
        let a: SingleArgs = parse("dss single --samples 1024 --iterations 1");
        assert_eq!(
            a.settings().map(|s| (s.samples, s.iterations)),
            Ok((1024, 1))
        );
    }
}
