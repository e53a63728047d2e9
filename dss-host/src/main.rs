//! `dss`: command-line front end of dss-host ([`dss_host::cli`]).

use clap::Parser;
use dss_host::cli::{Cli, Command};
use std::process::ExitCode;

fn main() -> ExitCode {
    let outcome = match Cli::parse().command {
        Command::Run(args) => args.execute(),
        Command::Faults(args) => args.execute(),
        Command::Table(args) => args.execute(),
        Command::Bench(args) => args.execute(),
        Command::Firmware(args) => args.execute(),
        Command::Single(args) => args.execute(),
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            if let Some(message) = failure.message() {
                eprintln!("error: {message}");
            }
            ExitCode::from(failure.code())
        }
    }
}
