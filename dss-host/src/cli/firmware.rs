//! `dss firmware`: a swarm run with every agent a QEMU firmware instance
//! ([`crate::firmware::run`]), optionally compared with the thread swarm.

use super::report::{print_summary, tick_bar, write_outputs};
use super::{load, loss_overrides, Failure, QUICK};
use crate::firmware::{first_difference, unsupported, FirmwareOptions};
use crate::metrics::RunResult;
use crate::scenario::{Mode, RunOptions, Scenario};
use std::path::PathBuf;
use std::time::Duration;

/// Runs a swarm scenario with every agent a firmware instance under QEMU.
///
/// Runs a swarm scenario (unicycles, distributed) with every agent a QEMU firmware instance
/// (firmware-sim built with feature `swarm` for thumbv7em-none-eabihf) joined over loopback
/// TCP to the host's radio model; writes the same outputs as `run`.
#[derive(clap::Args)]
pub struct FirmwareArgs {
    /// Scenario file (TOML); omitted: the built-in quick default.
    pub scenario: Option<PathBuf>,
    /// The firmware ELF.
    #[arg(long)]
    pub elf: PathBuf,
    /// Radio frame loss probability (overrides the scenario's radio loss).
    #[arg(long)]
    pub loss: Option<f64>,
    /// Seed of the noise and of the radio.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The QEMU binary.
    #[arg(long, default_value = "qemu-system-arm")]
    pub qemu: String,
    /// Longest wait in seconds for one reply of one firmware agent.
    #[arg(long, default_value_t = 60)]
    pub reply_timeout: u64,
    /// Also run the thread swarm on the same scenario and seed and fail (exit 1) unless the
    /// trajectories and radio counters are bit-identical.
    #[arg(long)]
    pub compare: bool,
    /// Output directory (agents' console logs in DIR/firmware).
    #[arg(long, default_value = "out/firmware")]
    pub out: PathBuf,
}

impl FirmwareArgs {
    /// Loads the scenario, runs the firmware swarm under a progress bar, prints the summary,
    /// writes the outputs and, with `--compare`, checks them against the thread swarm.
    pub fn execute(self) -> Result<(), Failure> {
        let scn = load(self.scenario.as_deref(), QUICK, &loss_overrides(self.loss)?)?;
        let options = RunOptions {
            mode: Mode::Distributed,
            optimizer: scn.optimizer,
            seed: self.seed,
            threads: 2,
        };
        if let Some(why) = unsupported(&scn, &options) {
            return Err(Failure::Input(format!("{}: {why}", scn.name)));
        }
        let fw = FirmwareOptions {
            elf: self.elf,
            qemu: self.qemu,
            reply_timeout: Duration::from_secs(self.reply_timeout.max(1)),
            log_dir: self.out.join("firmware"),
        };
        println!(
            "{}: {} firmware agents (QEMU mps2-an386), distributed {}, {} ticks, seed {}",
            scn.name,
            scn.agents.len(),
            options.optimizer.name(),
            scn.ticks,
            self.seed
        );
        let bar = tick_bar(scn.ticks);
        let result = crate::firmware::run(&scn, &options, &fw, &|done, _| {
            bar.set_position(done as u64)
        });
        bar.finish_and_clear();
        let result = result.map_err(|e| {
            Failure::Run(format!(
                "firmware swarm: {e} (consoles: {})",
                fw.log_dir.display()
            ))
        })?;
        print_summary(&result, &mut std::io::stdout());
        write_outputs(&result, &scn, &self.out, &mut std::io::stdout())?;
        if self.compare {
            compare(&result, &scn, &options)?;
        }
        Ok(())
    }
}

/// Runs the thread swarm on the same scenario and options and checks that the firmware
/// swarm's `result` is bit-identical to it.
fn compare(result: &RunResult, scn: &Scenario, options: &RunOptions) -> Result<(), Failure> {
    let threads = crate::swarm::run(scn, options, &|_, _| {});
    match first_difference(result, &threads) {
        None => {
            println!(
                "firmware swarm matches the thread swarm: trajectories ({} agents x {} samples) and radio counters bit-identical",
                result.trajectories.len(),
                result.trajectories.first().map_or(0, Vec::len)
            );
            Ok(())
        }
        Some(d) => Err(Failure::Run(format!(
            "the firmware swarm differs from the thread swarm: {d}"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{parse, refused};

    #[test]
    fn the_elf_is_required_and_the_rest_defaults() {
        assert!(refused("dss firmware"));
        let a: FirmwareArgs = parse("dss firmware --elf fw.elf");
        assert_eq!((a.scenario, a.elf), (None, PathBuf::from("fw.elf")));
        assert_eq!(
            (a.loss, a.seed, a.reply_timeout, a.compare),
            (None, 1, 60, false)
        );
        assert_eq!(a.qemu, "qemu-system-arm");
        assert_eq!(a.out, PathBuf::from("out/firmware"));
    }
}
