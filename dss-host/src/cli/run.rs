//! `dss run`: one swarm run of a scenario, with its summary and output files.

use super::report::{check_writable, print_summary, run_with_bar, write_outputs};
use super::seeds::{parse_seeds, spread_lines, SeedList};
use super::{default_threads, load, loss_overrides, threads_arg, Failure, QUICK};
use crate::metrics::RunResult;
use crate::scenario::{Mode, Override, RunOptions, Scenario, ShapeKind};
use std::io::Write;
use std::path::PathBuf;

/// Runs a swarm scenario and writes its results, telemetry, pictures and replay.
///
/// The scenario defaults to the built-in quick swap of 4 unicycles. Writes results.json,
/// trajectories.csv, timeseries.csv, residuals.csv, trajectories.svg/.png, summary.svg/.png
/// and replay.html into --out (docs/outputs.md); with --seeds, one folder per seed
/// (OUT/seed-<k>) and the mean and spread of the outcome over the seeds.
#[derive(clap::Args)]
pub struct RunArgs {
    /// Scenario file (TOML); omitted: the built-in quick default.
    pub scenario: Option<PathBuf>,
    /// Shape function (default: the scenario's; sets `search.optimizer`), or `ipopt`: the
    /// IPOPT baseline, centralised mode, with the feature `ipopt` (sets `search.solver`,
    /// docs/ipopt.md).
    #[arg(long, value_parser = optimizer_choice())]
    pub optimizer: Option<Choice>,
    /// Distributed (ADMM between neighbours) or centralized (one search over all agents).
    #[arg(long, value_enum, default_value_t = Mode::Distributed)]
    pub mode: Mode,
    /// Radio frame loss probability (sets `radio.loss` and removes `radio.burst`).
    #[arg(long)]
    pub loss: Option<f64>,
    /// Authenticated frames: every message carries an HMAC-SHA256 tag under the swarm key
    /// (the scenario's `radio.key`, else a public demonstration key), and receivers refuse
    /// frames without a valid one (sets `radio.auth = true`).
    #[arg(long)]
    pub auth: bool,
    /// Control ticks to run (sets `ticks`).
    #[arg(long)]
    pub ticks: Option<u32>,
    /// Sets a scenario key, checked as if written in the file: `key=value` with a dotted key
    /// (`radio.loss=0.1`, `search.admm_rounds=20`, `agents.0.goal=[1.0, 0.0, 0.0]`) and a TOML
    /// value (text without quotes is a string). Repeatable; applied in order, before the
    /// options that set keys (--ticks, --loss, --auth, --optimizer).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = Override::parse)]
    pub set: Vec<Override>,
    /// Seed of the noise and of the radio.
    #[arg(long, default_value_t = 1, conflicts_with = "seeds")]
    pub seed: u64,
    /// Runs every seed of a list: `1..8` (1 to 8, both included) or `1,3,5`; each into
    /// OUT/seed-<k>, then prints the mean and spread of completion and collisions.
    #[arg(long, value_parser = parse_seeds)]
    pub seeds: Option<SeedList>,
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
    /// Streams the rows of timeseries.csv to stdout as JSON lines (one object per agent and
    /// tick, with `seed`); the summary goes to stderr.
    #[arg(long)]
    pub jsonl: bool,
    /// Worker threads, 1 to 256 (default: the machine's parallelism; results do not depend on it).
    #[arg(long, default_value_t = default_threads(), value_parser = threads_arg)]
    pub threads: usize,
    /// Output directory (checked writable before the run).
    #[arg(long, default_value = "out/run")]
    pub out: PathBuf,
}

impl RunArgs {
    /// The scenario keys the options set: --set in order, then --ticks, --loss, --auth and
    /// --optimizer.
    fn overrides(&self) -> Result<Vec<Override>, Failure> {
        let mut o = self.set.clone();
        o.extend(self.ticks.map(|t| Override::set("ticks", t as i64)));
        o.extend(loss_overrides(self.loss)?);
        if self.auth {
            o.push(Override::set("radio.auth", true));
        }
        o.extend(self.optimizer.map(|c| match c {
            Choice::Shape(k) => Override::set("search.optimizer", k.name()),
            Choice::Ipopt => Override::set("search.solver", "ipopt"),
        }));
        Ok(o)
    }

    /// Loads the scenario with the overrides, checks --out, then runs it for each seed under a
    /// progress bar, printing the summary and writing the outputs of each.
    pub fn execute(self) -> Result<(), Failure> {
        let mut scn = load(self.scenario.as_deref(), QUICK, &self.overrides()?)?;
        if self.paper {
            scn.as_published();
        }
        check_mode(&scn, self.mode)?;
        check_writable(&self.out)?;
        if let Some(warning) = demo_key_warning(&scn) {
            eprintln!("{warning}");
        }
        let seeds = self.seeds.clone().map_or_else(|| vec![self.seed], |s| s.0);
        let (mut stdout, mut stderr) = (std::io::stdout(), std::io::stderr());
        let say: &mut dyn Write = if self.jsonl { &mut stderr } else { &mut stdout };
        let mut results = Vec::new();
        for &seed in &seeds {
            let _ = writeln!(say, "{}", self.headline(&scn, seed));
            let dir = match self.seeds {
                Some(_) => self.out.join(format!("seed-{seed}")),
                None => self.out.clone(),
            };
            let mut result = self.run_one(&scn, seed, &dir, say)?;
            // Only the outcome is kept for the spread.
            result.series = Default::default();
            result.trajectories = Vec::new();
            results.push(result);
        }
        if self.seeds.is_some() {
            for line in spread_lines(&results) {
                let _ = writeln!(say, "{line}");
            }
        }
        Ok(())
    }

    /// What runs: scenario, agents, mode, optimizer, ticks and seed.
    fn headline(&self, scn: &Scenario, seed: u64) -> String {
        format!(
            "{}: {} {} agents, {} {}, {} ticks, seed {seed}",
            scn.name,
            scn.agents.len(),
            scn.system.name(),
            self.mode.name(),
            scn.optimizer_name(),
            scn.ticks,
        )
    }

    /// One run of `scn` with `seed`: its summary on `say`, its rows on stdout with --jsonl,
    /// its outputs in `dir`.
    fn run_one(
        &self,
        scn: &Scenario,
        seed: u64,
        dir: &std::path::Path,
        say: &mut dyn Write,
    ) -> Result<RunResult, Failure> {
        let options = RunOptions {
            mode: self.mode,
            optimizer: scn.optimizer,
            seed,
            threads: self.threads.max(1),
        };
        let result = run_with_bar(scn, &options, &self.plan_ticks);
        print_summary(&result, say);
        if self.jsonl {
            let mut out = std::io::BufWriter::new(std::io::stdout().lock());
            crate::telemetry::write_jsonl(&result, scn.system, &mut out)
                .and_then(|()| out.flush())
                .map_err(|e| Failure::Input(format!("writing to stdout: {e}")))?;
        }
        if self.seeds.is_some() {
            check_writable(dir)?;
        }
        write_outputs(&result, scn, dir, say)?;
        Ok(result)
    }
}

/// What `--optimizer` names: a shape function of the stochastic search, or the IPOPT baseline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Choice {
    /// Stochastic search with this shape function.
    Shape(ShapeKind),
    /// The IPOPT baseline.
    Ipopt,
}

/// Parses `--optimizer`: a shape name or `ipopt`, listing them in `--help`.
fn optimizer_choice() -> impl clap::builder::TypedValueParser<Value = Choice> {
    use clap::builder::TypedValueParser;
    let names: Vec<&'static str> = ShapeKind::ALL
        .map(ShapeKind::name)
        .into_iter()
        .chain(["ipopt"])
        .collect();
    clap::builder::PossibleValuesParser::new(names).map(|name| match name.as_str() {
        "ipopt" => Choice::Ipopt,
        name => Choice::Shape(name.parse::<ShapeKind>().expect("one of the listed names")),
    })
}

/// Whether `scn` can run in `mode` ([`crate::swarm::runnable`]), as an input error.
fn check_mode(scn: &Scenario, mode: Mode) -> Result<(), Failure> {
    crate::swarm::runnable(scn, mode).map_err(Failure::Input)
}

/// The warning for authenticated frames under the public demonstration key (the default when a
/// scenario names no `radio.key`): anyone can forge such frames, so it must not leave the
/// simulator.
fn demo_key_warning(scn: &Scenario) -> Option<&'static str> {
    (scn.radio.auth && scn.radio.key == crate::config::DEFAULT_SWARM_KEY).then_some(
        "warning: radio.auth uses the public demonstration key; set radio.key to a secret \
         of your own before relying on the MAC",
    )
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
        assert_eq!((a.seed, a.threads), (1, default_threads()));
        assert_eq!((a.ticks, a.seeds, a.jsonl), (None, None, false));
        assert!(a.set.is_empty());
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
        assert_eq!(a.optimizer, Some(Choice::Shape(ShapeKind::CemSoft)));
        let b: RunArgs = parse("dss run --optimizer ipopt --mode centralized");
        assert_eq!(b.optimizer, Some(Choice::Ipopt));
        assert_eq!(a.mode, Mode::Centralized);
        assert_eq!((a.loss, a.auth, a.paper), (Some(0.5), true, true));
        assert_eq!((a.seed, a.threads), (7, 1));
        assert_eq!(a.out, PathBuf::from("o"));
        assert_eq!(a.plan_ticks, vec![0, 50, 100]);
        let a: RunArgs =
            parse("dss run --ticks 5 --set radio.loss=0.1 --set ticks=3 --seeds 2..4 --jsonl");
        assert_eq!(
            (a.ticks, a.seeds.clone(), a.jsonl),
            (Some(5), Some(SeedList(vec![2, 3, 4])), true)
        );
        let keys: Vec<&str> = a.set.iter().map(|o| o.key.as_str()).collect();
        assert_eq!(keys, ["radio.loss", "ticks"]);
        let o = a.overrides().unwrap();
        assert_eq!(o.last(), Some(&Override::set("ticks", 5i64)));
        assert!(refused("dss run --seed 1 --seeds 1..2"));
        assert!(refused("dss run --set ticks"));
        assert!(refused("dss run --seeds 3..1"));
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
