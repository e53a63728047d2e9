//! `dss run`: one swarm run of a scenario, with its summary and output files.

use super::report::{check_writable, print_summary, run_with_bar, tick_bar, write_outputs};
use super::seeds::{parse_seeds, spread_lines, SeedList};
use super::{default_threads, load, loss_overrides, threads_arg, Failure, QUICK};
use crate::metrics::RunResult;
use crate::radio::ranks::Group;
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
    /// no check against announced globals, every contact counted, MPPI at its fixed
    /// temperature (the scenario's `plan_dt`, `[interaction]`, `approach_radius`,
    /// `avoid_globals`, `escape_contacts` and `search.mppi_ess` are ignored).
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
    /// Runs as one rank of an MPI job (`mpirun -np N dss run --mpi ...`, or `srun`): the agents
    /// are split over the ranks, the result is the one-process result, and rank 0 prints the
    /// summary and writes the outputs, with mpi-ranks.json (docs/mpi.md). Distributed mode
    /// only; needs a dss built with `--features mpi`.
    #[arg(long)]
    pub mpi: bool,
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
        if self.mpi && self.mode != Mode::Distributed {
            return Err(Failure::Input(
                "--mpi splits the agents' cores over ranks: it needs --mode distributed".into(),
            ));
        }
        if !self.mpi {
            return self.execute_on(&scn, None);
        }
        #[cfg(feature = "mpi")]
        {
            let group = crate::radio::mpi::MpiGroup::init().map_err(Failure::Run)?;
            let started = std::time::Instant::now();
            self.execute_on(&scn, Some(&group))?;
            ranks::report(&group, &scn, started.elapsed().as_secs_f64(), &self.out)
        }
        #[cfg(not(feature = "mpi"))]
        Err(Failure::Input(
            "--mpi needs a dss built with the mpi feature (cargo build -p dss-host --release --features mpi, with an MPI library installed; docs/mpi.md)".into(),
        ))
    }

    /// [`RunArgs::execute`] on this process alone, or as one rank of `group` (only rank 0
    /// prints and writes).
    fn execute_on(&self, scn: &Scenario, group: Option<&dyn Group>) -> Result<(), Failure> {
        let lead = group.is_none_or(|g| g.rank() == 0);
        if lead {
            check_writable(&self.out)?;
            if let Some(warning) = demo_key_warning(scn) {
                eprintln!("{warning}");
            }
        }
        let seeds = self.seeds.clone().map_or_else(|| vec![self.seed], |s| s.0);
        let (mut stdout, mut stderr, mut quiet) =
            (std::io::stdout(), std::io::stderr(), std::io::sink());
        let say: &mut dyn Write = match (lead, self.jsonl) {
            (false, _) => &mut quiet,
            (true, true) => &mut stderr,
            (true, false) => &mut stdout,
        };
        let mut results = Vec::new();
        for &seed in &seeds {
            let _ = writeln!(say, "{}", self.headline(scn, seed));
            let dir = match self.seeds {
                Some(_) => self.out.join(format!("seed-{seed}")),
                None => self.out.clone(),
            };
            let mut result = self.run_one(scn, seed, &dir, say, group)?;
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
        group: Option<&dyn Group>,
    ) -> Result<RunResult, Failure> {
        let options = RunOptions {
            mode: self.mode,
            optimizer: scn.optimizer,
            seed,
            threads: self.threads.max(1),
        };
        let result = match group {
            None => run_with_bar(scn, &options, &self.plan_ticks),
            Some(g) if g.rank() == 0 => {
                let bar = tick_bar(scn.ticks);
                let progress = |done, _| bar.set_position(done as u64);
                let result =
                    crate::swarm::run_ranked(scn, &options, &self.plan_ticks, &progress, g);
                bar.finish_and_clear();
                result
            }
            Some(g) => crate::swarm::run_ranked(scn, &options, &self.plan_ticks, &|_, _| {}, g),
        };
        if group.is_some_and(|g| g.rank() != 0) {
            return Ok(result);
        }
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

/// What each rank of an MPI run did (`dss run --mpi`).
#[cfg(feature = "mpi")]
mod ranks {
    use super::Failure;
    use crate::radio::mpi::MpiGroup;
    use crate::radio::ranks::{block, Group};
    use crate::scenario::Scenario;
    use std::path::Path;

    /// The peak resident memory of this process (`VmHWM` of /proc/self/status), in KiB; `None`
    /// where the kernel has no such file.
    fn peak_rss_kib() -> Option<u64> {
        let status = std::fs::read_to_string("/proc/self/status").ok()?;
        let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
        line.split_whitespace().nth(1)?.parse().ok()
    }

    /// The processor time of this process so far, user and system, in seconds (fields 14 and 15
    /// of /proc/self/stat, in the kernel's 100 Hz user ticks); `None` where there is no such
    /// file.
    fn cpu_s() -> Option<f64> {
        let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
        // The fields after the command name, which is in parentheses and may hold spaces.
        let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
        let ticks: u64 =
            fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?;
        Some(ticks as f64 / 100.0)
    }

    /// Gathers every rank's share of the run (collective); rank 0 prints a line per rank on
    /// stderr and writes them to `out`/mpi-ranks.json: its agents, the collective exchanges it
    /// took part in and the bytes it contributed to them, its peak resident memory, and its
    /// wall and processor time for the command (`wall_s`, `cpu_s`).
    pub(super) fn report(
        group: &MpiGroup,
        scn: &Scenario,
        wall_s: f64,
        out: &Path,
    ) -> Result<(), Failure> {
        let (gathers, bytes) = group.traffic();
        let gathers = group.all_gather_u64(gathers);
        let bytes = group.all_gather_u64(bytes);
        let rss = group.all_gather_u64(peak_rss_kib().unwrap_or(0));
        let wall = group.all_gather_u64(wall_s.to_bits());
        let cpu = group.all_gather_u64(cpu_s().unwrap_or(0.0).to_bits());
        let hosts = group.all_gather(group.processor().as_bytes());
        if group.rank() != 0 {
            return Ok(());
        }
        let size = group.size();
        let agents = scn.agents.len();
        let per_rank: Vec<serde_json::Value> = (0..size)
            .map(|r| {
                let mine = block(agents, r, size);
                let host = String::from_utf8_lossy(&hosts[r]).into_owned();
                let wall_s = f64::from_bits(wall[r]);
                let cpu_s = f64::from_bits(cpu[r]);
                eprintln!(
                    "rank {r}/{size} on {host}: agents {}..{}, {} exchanges, {} bytes sent, peak RSS {:.1} MiB, {wall_s:.2} s wall, {cpu_s:.2} s CPU",
                    mine.start,
                    mine.end,
                    gathers[r],
                    bytes[r],
                    rss[r] as f64 / 1024.0
                );
                serde_json::json!({
                    "rank": r,
                    "host": host,
                    "agents": [mine.start, mine.end],
                    "exchanges": gathers[r],
                    "bytes_sent": bytes[r],
                    "peak_rss_kib": rss[r],
                    "wall_s": wall_s,
                    "cpu_s": cpu_s,
                })
            })
            .collect();
        let doc = serde_json::json!({
            "ranks": size,
            "agents": agents,
            "ticks": scn.ticks,
            "per_rank": per_rank,
        });
        let path = out.join("mpi-ranks.json");
        std::fs::write(
            &path,
            serde_json::to_string_pretty(&doc).expect("JSON of numbers and strings"),
        )
        .map_err(|e| Failure::Input(format!("writing {}: {e}", path.display())))
    }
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
