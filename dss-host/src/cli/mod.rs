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
mod seeds;
mod single;
mod table;

pub use bench::BenchArgs;
pub use faults::FaultsArgs;
pub use firmware::FirmwareArgs;
pub use run::RunArgs;
pub use seeds::SeedList;
pub use single::SingleArgs;
pub use table::TableArgs;

use crate::scenario::{Override, Scenario, ShapeKind};
use crate::swarm::MAX_THREADS;
use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Parser, Subcommand};
use std::path::Path;

/// The version `--version` prints: the crate's, and the git commit it was built from
/// (`unknown` when built outside a git checkout).
pub const VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (commit ",
    env!("DSS_GIT_COMMIT"),
    ")"
);

/// What the exit codes mean (the end of `--help`).
const EXIT_CODES: &str = "Exit codes: 0 success; 1 a check failed or a run failed or disagreed \
with its reference (dss faults, dss firmware --compare); 2 bad input: a bad option or value, \
a scenario file that cannot be read or is invalid, an --out that cannot be written, an I/O \
error.";

/// Distributed stochastic search for multi-agent MPC: swarm runs on the host.
#[derive(Parser)]
#[command(name = "dss", version = VERSION, about, after_help = EXIT_CODES)]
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

/// A scenario built into the binary: what it is called in messages and its text.
type BuiltIn = (&'static str, &'static str);

/// The built-in default of `dss run` and `dss firmware`.
const QUICK: BuiltIn = (
    "scenarios/quick-swap-4.toml (built in)",
    crate::scenario::QUICK_DEFAULT,
);

/// The built-in default of `dss faults`.
const FORMATION: BuiltIn = (
    "scenarios/quick-formation-8.toml (built in)",
    crate::scenario::QUICK_FORMATION,
);

/// The scenario at `path` (or the built-in `default` when there is none) with `overrides`.
fn load(
    path: Option<&Path>,
    default: BuiltIn,
    overrides: &[Override],
) -> Result<Scenario, Failure> {
    match path {
        None => Scenario::parse_with(default.0, default.1, overrides),
        Some(p) => Scenario::load_with(p, overrides),
    }
    .map_err(|e| Failure::Input(e.to_string()))
}

/// `--loss P`: iid loss `P` in place of the scenario's radio loss model (`radio.loss = P`,
/// `radio.burst` removed).
fn loss_overrides(loss: Option<f64>) -> Result<Vec<Override>, Failure> {
    let Some(loss) = loss else {
        return Ok(Vec::new());
    };
    if !(0.0..=1.0).contains(&loss) {
        return Err(Failure::Input(format!(
            "--loss must be in [0, 1], got {loss}"
        )));
    }
    Ok(vec![
        Override::set("radio.loss", loss),
        Override::remove("radio.burst"),
    ])
}

/// The worker threads when `--threads` is not given: the machine's parallelism.
fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// A `--threads` value: a whole number from 1 to [`MAX_THREADS`].
fn threads_arg(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (1..=MAX_THREADS).contains(&n) => Ok(n),
        _ => Err(format!("a whole number from 1 to {MAX_THREADS}, got {s:?}")),
    }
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
        let e = loss_overrides(Some(1.5)).unwrap_err();
        assert_eq!(e.code(), 2);
        assert_eq!(e.message(), Some("--loss must be in [0, 1], got 1.5"));
        let burst = format!("{}\n[radio.burst]\ngood_to_bad = 0.1\nbad_to_good = 0.5\nloss_good = 0.0\nloss_bad = 0.9\n", QUICK.1);
        let bursty = Scenario::parse("b.toml", &burst).unwrap();
        assert!(bursty.radio.burst.is_some());
        let scn =
            Scenario::parse_with("b.toml", &burst, &loss_overrides(Some(0.25)).unwrap()).unwrap();
        assert_eq!((scn.radio.loss, scn.radio.burst), (0.25, None));
        assert!(loss_overrides(None).unwrap().is_empty());
    }

    #[test]
    fn the_default_scenarios_are_built_in() {
        let quick = load(None, QUICK, &[]).unwrap();
        assert_eq!(quick, Scenario::quick_default());
        let formation = load(None, FORMATION, &[]).unwrap();
        assert_eq!(
            (formation.name.as_str(), formation.agents.len()),
            ("quick-formation-8", 8)
        );
    }

    #[test]
    fn a_missing_scenario_file_is_bad_input() {
        let e = load(Some(Path::new("/nonexistent.toml")), QUICK, &[]).unwrap_err();
        assert_eq!(e.code(), 2);
        assert!(e
            .message()
            .unwrap()
            .starts_with("/nonexistent.toml: cannot read"));
    }
}
