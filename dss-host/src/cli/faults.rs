//! `dss faults`: the radio fault campaign on one scenario, as a markdown table.

use super::{default_threads, load, threads_arg, Failure, FORMATION};
use crate::scenario::{Mode, RunOptions};
use std::path::PathBuf;
use std::time::Instant;

/// Runs the radio fault campaign (loss, duplication, reordering, corruption, attacks).
///
/// Runs a scenario (default: scenarios/quick-formation-8.toml, built in) under
/// iid and bursty loss, duplication, reordering, single-bit, multi-bit and burst corruption,
/// with the MAC on under injected forged and replayed frames and under an insider holding the
/// swarm key (impersonation, guard flood, fake neighbours, sequence lockout), and with an agent
/// crashing or rebooting; checks every run (no stall, no collision, every corrupted fragment refused or
/// caught by the frame CRC, nothing forged or replayed accepted) and prints a markdown table.
/// Exit code 1 if a check fails.
#[derive(clap::Args)]
pub struct FaultsArgs {
    /// Scenario file (TOML); omitted: the built-in scenarios/quick-formation-8.toml.
    pub scenario: Option<PathBuf>,
    /// Ticks per run, at least 1 (default: the scenario's).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub ticks: Option<u32>,
    /// Seed of the noise and of the radio.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Worker threads, 1 to 256 (default: the machine's parallelism; results do not depend on it).
    #[arg(long, default_value_t = default_threads(), value_parser = threads_arg)]
    pub threads: usize,
}

impl FaultsArgs {
    /// Runs the campaign ([`crate::faults::campaign`]), a progress line per run on stderr,
    /// and prints the table; [`Failure::Check`] when a run fails a check.
    pub fn execute(self) -> Result<(), Failure> {
        let scn = load(self.scenario.as_deref(), FORMATION, &[])?;
        let options = RunOptions {
            mode: Mode::Distributed,
            optimizer: scn.optimizer,
            seed: self.seed,
            threads: self.threads.max(1),
        };
        let shown = self.ticks.unwrap_or(scn.ticks);
        let started = Instant::now();
        let all = crate::faults::faults(&scn.radio, shown, scn.agents.len()).len();
        let done = std::cell::Cell::new(0);
        let rows = crate::faults::campaign(&scn, &options, self.ticks, &|f| {
            done.set(done.get() + 1);
            eprintln!(
                "[{}/{all}] {} ({:.0} s so far)",
                done.get(),
                f.name,
                started.elapsed().as_secs_f64()
            );
        });
        println!(
            "Radio fault campaign: {} ({} agents, {} ticks), distributed {}, seed {}, MTU {}",
            scn.name,
            scn.agents.len(),
            shown,
            options.optimizer.name(),
            self.seed,
            scn.radio.mtu
        );
        println!();
        print!("{}", crate::faults::markdown(&rows));
        let failed = rows.iter().filter(|r| !r.problems().is_empty()).count();
        println!();
        println!(
            "{} runs, {failed} with a failed check, {:.0} s",
            rows.len(),
            started.elapsed().as_secs_f64()
        );
        if failed == 0 {
            Ok(())
        } else {
            Err(Failure::Check)
        }
    }
}
