//! The `dss` command line: one [`clap::Args`] struct per subcommand, each in its own module
//! with the subcommand's `execute`, and the helpers they share (loading a scenario, the
//! `--loss` override, the progress bar, the summary lines and the output files).
//!
//! A subcommand returns a [`Failure`] when it fails; the binary prints its message, if any, as
//! `error: ...` on stderr and exits with [`Failure::code`] (0 when the subcommand succeeds).

mod bench;
mod faults;
mod firmware;
mod report;
mod run;
mod single;
mod table;

pub use bench::BenchArgs;
pub use faults::FaultsArgs;
pub use firmware::FirmwareArgs;
pub use run::RunArgs;
pub use single::SingleArgs;
pub use table::TableArgs;

use crate::scenario::{Scenario, ShapeKind};
use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Parser, Subcommand};
use std::path::Path;

/// Distributed stochastic search for multi-agent MPC: swarm runs on the host.
#[derive(Parser)]
#[command(name = "dss", version, about)]
pub struct Cli {
    /// The subcommand to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands; the help of each is the doc comment of its `Args` struct.
#[derive(Subcommand)]
pub enum Command {
    Run(RunArgs),
    Faults(FaultsArgs),
    Table(TableArgs),
    Bench(BenchArgs),
    Firmware(FirmwareArgs),
    Single(SingleArgs),
}

/// Why a subcommand failed.
#[derive(Debug, PartialEq, Eq)]
pub enum Failure {
    /// A check failed or a task was missed; the report on stdout says which (exit code 1).
    Check,
    /// A run failed or disagreed with its reference, with the message (exit code 1).
    Run(String),
    /// Bad input or an I/O error, with the message (exit code 2).
    Input(String),
}

impl Failure {
    /// The process's exit code.
    pub fn code(&self) -> u8 {
        match self {
            Failure::Check | Failure::Run(_) => 1,
            Failure::Input(_) => 2,
        }
    }

    /// What to print after `error: ` on stderr (`None`: stdout said it already).
    pub fn message(&self) -> Option<&str> {
        match self {
            Failure::Check => None,
            Failure::Run(m) | Failure::Input(m) => Some(m),
        }
    }
}

/// Parses a shape name (`mppi`, `tsallis`, `cem`, `cem-soft`), listing them in `--help`.
fn shape_kind() -> impl TypedValueParser<Value = ShapeKind> {
    PossibleValuesParser::new(ShapeKind::ALL.map(ShapeKind::name))
        .map(|name| name.parse::<ShapeKind>().expect("one of the listed names"))
}

/// The scenario at `path`, or the built-in quick default when there is none.
fn load(path: Option<&Path>) -> Result<Scenario, Failure> {
    match path {
        None => Ok(Scenario::quick_default()),
        Some(p) => Scenario::load(p).map_err(|e| Failure::Input(e.to_string())),
    }
}

/// `--loss P`: iid loss `P` in place of the scenario's radio loss model.
fn override_loss(scn: &mut Scenario, loss: Option<f64>) -> Result<(), Failure> {
    if let Some(loss) = loss {
        if !(0.0..=1.0).contains(&loss) {
            return Err(Failure::Input(format!(
                "--loss must be in [0, 1], got {loss}"
            )));
        }
        scn.radio.loss = loss;
        scn.radio.burst = None;
    }
    Ok(())
}

/// The arguments of the subcommand of `line` (words split at spaces, program name first), as
/// the binary parses them; for the subcommands' tests.
#[cfg(test)]
fn parse<A: clap::FromArgMatches>(line: &str) -> A {
    use clap::CommandFactory;
    let matches = Cli::command()
        .try_get_matches_from(line.split(' '))
        .expect("valid arguments");
    let (_, sub) = matches.subcommand().expect("a subcommand");
    A::from_arg_matches(sub).expect("the subcommand's arguments")
}

/// Whether the binary refuses `line` (words split at spaces); for the subcommands' tests.
#[cfg(test)]
fn refused(line: &str) -> bool {
    Cli::try_parse_from(line.split(' ')).is_err()
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn the_command_line_is_well_formed() {
        Cli::command().debug_assert();
    }

    #[test]
    fn loss_outside_the_unit_interval_is_bad_input() {
        let mut scn = Scenario::quick_default();
        let e = override_loss(&mut scn, Some(1.5)).unwrap_err();
        assert_eq!(e.code(), 2);
        assert_eq!(e.message(), Some("--loss must be in [0, 1], got 1.5"));
        override_loss(&mut scn, Some(0.25)).unwrap();
        assert_eq!((scn.radio.loss, scn.radio.burst), (0.25, None));
    }

    #[test]
    fn a_missing_scenario_file_is_bad_input() {
        let e = load(Some(Path::new("/nonexistent.toml"))).unwrap_err();
        assert_eq!(e.code(), 2);
        assert!(e
            .message()
            .unwrap()
            .starts_with("/nonexistent.toml: cannot read"));
    }
}
