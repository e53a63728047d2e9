//! `dss run`: one swarm run of a scenario, with its summary and output files.

use super::report::{print_summary, run_with_bar, write_outputs};
use super::{load, override_loss, shape_kind, Failure};
use crate::scenario::{Mode, RunOptions, Scenario, ShapeKind};
use std::path::PathBuf;

/// Runs a swarm scenario (default: the built-in quick swap of 4 unicycles) and writes
/// results.json, trajectories.csv, trajectories.svg/.png, summary.svg/.png and replay.html
/// into --out.
#[derive(clap::Args)]
pub struct RunArgs {
    /// Scenario file (TOML); omitted: the built-in quick default.
    pub scenario: Option<PathBuf>,
    /// Shape function (default: the scenario's).
    #[arg(long, value_parser = shape_kind())]
    pub optimizer: Option<ShapeKind>,
    /// Distributed (ADMM between neighbours) or centralized (one search over all agents).
    #[arg(long, value_enum, default_value_t = Mode::Distributed)]
    pub mode: Mode,
    /// Radio frame loss probability (overrides the scenario's radio loss).
    #[arg(long)]
    pub loss: Option<f64>,
    /// Authenticated frames: every message carries an HMAC-SHA256 tag under the swarm key
    /// (the scenario's `radio.key`, else a public demonstration key), and receivers refuse
    /// frames without a valid one (as `radio.auth = true` in the scenario).
    #[arg(long)]
    pub auth: bool,
    /// Seed of the noise and of the radio.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Run the method as published: planning at the control period, no interaction terms,
    /// no check against announced globals, every contact counted (the scenario's
    /// `plan_dt`, `[interaction]`, `approach_radius`, `avoid_globals` and `escape_contacts` are
    /// ignored).
    #[arg(long)]
    pub paper: bool,
    /// Ticks at which every agent's planned trajectory is recorded and drawn dashed in the
    /// trajectory picture, e.g. `0,50,100` (ticks past the run's end are ignored).
    #[arg(long, value_delimiter = ',')]
    pub plan_ticks: Vec<u32>,
    /// Worker threads (results do not depend on it).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Output directory.
    #[arg(long, default_value = "out/run")]
    pub out: PathBuf,
}

impl RunArgs {
    /// Loads the scenario, applies the overrides, runs it under a progress bar, prints the
    /// summary and writes the outputs.
    pub fn execute(self) -> Result<(), Failure> {
        let mut scn = load(self.scenario.as_deref())?;
        if self.paper {
            scn.as_published();
        }
        override_loss(&mut scn, self.loss)?;
        scn.radio.auth |= self.auth;
        let options = RunOptions {
            mode: self.mode,
            optimizer: self.optimizer.unwrap_or(scn.optimizer),
            seed: self.seed,
            threads: self.threads.max(1),
        };
        check_mode(&scn, self.mode)?;
        println!(
            "{}: {} {} agents, {} {}, {} ticks, seed {}",
            scn.name,
            scn.agents.len(),
            scn.system.name(),
            self.mode.name(),
            options.optimizer.name(),
            scn.ticks,
            self.seed
        );
        let result = run_with_bar(&scn, &options, &self.plan_ticks);
        print_summary(&result);
        write_outputs(&result, &scn, &self.out)
    }
}

/// Whether `scn` can run in `mode`: the centralised mode has no agent faults (they crash
/// per-agent cores) and a bounded agent count ([`crate::table::unsupported`]).
fn check_mode(scn: &Scenario, mode: Mode) -> Result<(), Failure> {
    if mode == Mode::Centralized && !scn.faults.is_empty() {
        return Err(Failure::Input(format!(
            "{} has agent faults, which need the distributed mode (a centralized planner has no per-agent cores to crash)",
            scn.name
        )));
    }
    crate::table::unsupported(scn, mode).map_or(Ok(()), |why| Err(Failure::Input(why)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{parse, refused};

    #[test]
    fn defaults() {
        let a: RunArgs = parse("dss run");
        assert_eq!(a.scenario, None);
        assert_eq!(a.optimizer, None);
        assert_eq!(a.mode, Mode::Distributed);
        assert_eq!((a.loss, a.auth, a.paper), (None, false, false));
        assert_eq!((a.seed, a.threads), (1, 2));
        assert!(a.plan_ticks.is_empty());
        assert_eq!(a.out, PathBuf::from("out/run"));
    }

    #[test]
    fn flags() {
        let line = "dss run s.toml --optimizer cem-soft --mode centralized --loss 0.5 --auth";
        let a: RunArgs = parse(&format!(
            "{line} --seed 7 --paper --threads 1 --out o --plan-ticks 0,50,100"
        ));
        assert_eq!(a.scenario, Some(PathBuf::from("s.toml")));
        assert_eq!(a.optimizer, Some(ShapeKind::CemSoft));
        assert_eq!(a.mode, Mode::Centralized);
        assert_eq!((a.loss, a.auth, a.paper), (Some(0.5), true, true));
        assert_eq!((a.seed, a.threads), (7, 1));
        assert_eq!(a.out, PathBuf::from("o"));
        assert_eq!(a.plan_ticks, vec![0, 50, 100]);
        assert!(refused("dss run --optimizer adam"));
        assert!(refused("dss run --plan-ticks 1,x"));
    }

    #[test]
    fn the_centralized_mode_refuses_agent_faults_and_large_swarms() {
        let mut scn = Scenario::quick_default();
        assert_eq!(check_mode(&scn, Mode::Centralized), Ok(()));
        let crash = crate::scenario::Fault {
            agent: 0,
            kind: crate::scenario::FaultKind::Crash,
            tick: 1,
            down_ticks: 0,
        };
        scn.faults.push(crash);
        let e = check_mode(&scn, Mode::Centralized).unwrap_err();
        assert_eq!(e.code(), 2);
        assert!(e.message().unwrap().contains("has agent faults"));
        assert_eq!(check_mode(&scn, Mode::Distributed), Ok(()));
        scn.faults.clear();
        let agent = scn.agents[0].clone();
        scn.agents = vec![agent; crate::scenario::MAX_AGENTS_CENTRALIZED + 1];
        let e = check_mode(&scn, Mode::Centralized).unwrap_err();
        assert_eq!(e.code(), 2);
        assert!(e
            .message()
            .unwrap()
            .starts_with("the centralized mode holds at most"));
        assert_eq!(check_mode(&scn, Mode::Distributed), Ok(()));
    }
}
