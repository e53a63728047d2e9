//! `dss`: command-line front end of dss-host.

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Parser, Subcommand};
use dss_host::scenario::{Mode, Scenario};
use dss_host::single::{
    run_single, ShapeKind, SingleSettings, System, GOAL_TOLERANCE, MAX_SAMPLES,
};
use dss_host::swarm::{run, RunOptions};
use dss_host::table::{run_plan, Done, Preset, TablePlan, TableRun};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Distributed stochastic search for multi-agent MPC: swarm runs on the host.
#[derive(Parser)]
#[command(name = "dss", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Runs a swarm scenario (default: the built-in quick swap of 4 unicycles) and writes
    /// results.json, trajectories.csv and trajectories.svg/.png into --out.
    Run {
        /// Scenario file (TOML); omitted: the built-in quick default.
        scenario: Option<PathBuf>,
        /// Shape function (default: the scenario's).
        #[arg(long, value_parser = shape_kind())]
        optimizer: Option<ShapeKind>,
        /// Distributed (ADMM between neighbours) or centralized (one search over all agents).
        #[arg(long, value_enum, default_value_t = Mode::Distributed)]
        mode: Mode,
        /// Radio frame loss probability (overrides the scenario's radio loss).
        #[arg(long)]
        loss: Option<f64>,
        /// Authenticated frames: every message carries an HMAC-SHA256 tag under the swarm key
        /// (the scenario's `radio.key`, else a public demonstration key), and receivers refuse
        /// frames without a valid one (as `radio.auth = true` in the scenario).
        #[arg(long)]
        auth: bool,
        /// Seed of the noise and of the radio.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Run the method as published: planning at the control period, no interaction terms,
        /// no check against announced globals, every contact counted (the scenario's
        /// `plan_dt`, `[interaction]`, `avoid_globals` and `escape_contacts` are ignored).
        #[arg(long)]
        paper: bool,
        /// Worker threads (results do not depend on it).
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Output directory.
        #[arg(long, default_value = "out/run")]
        out: PathBuf,
    },
    /// Radio fault campaign: runs a scenario (default: scenarios/quick-formation-8.toml) under
    /// iid and bursty loss, duplication, reordering, corruption, and with the MAC on under
    /// injected forged and replayed frames; checks every run (no stall, every corrupted
    /// fragment refused, nothing corrupted or forged delivered) and prints a markdown table.
    /// Exit code 1 if a check fails.
    Faults {
        /// Scenario file (TOML).
        #[arg(default_value = "scenarios/quick-formation-8.toml")]
        scenario: PathBuf,
        /// Ticks per run (default: the scenario's).
        #[arg(long)]
        ticks: Option<u32>,
        /// Seed of the noise and of the radio.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Worker threads (results do not depend on it).
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// Table I: runs scenarios x presets x modes x optimizers x seeds and writes one JSON per
    /// run (its results.json) as OUT/<task>/<preset>-<mode>-<optimizer>-seed<k>.json, and
    /// OUT/summary.csv with a line per JSON under OUT. A run whose JSON exists is not run
    /// again (unless --force), so an interrupted table resumes. Centralised runs of scenarios
    /// beyond that mode's limits, and method runs of scenarios without method keys (the same
    /// run as the paper preset), are skipped with a note.
    Table {
        /// Scenario files.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Optimizers to run.
        #[arg(long, value_parser = shape_kind(), num_args = 1.., default_values_t = [ShapeKind::Tsallis, ShapeKind::Cem, ShapeKind::Mppi])]
        optimizers: Vec<ShapeKind>,
        /// Modes to run.
        #[arg(long, value_enum, num_args = 1.., default_values_t = [Mode::Distributed, Mode::Centralized])]
        modes: Vec<Mode>,
        /// Seeds.
        #[arg(long, num_args = 1.., default_values_t = [1, 2, 3])]
        seeds: Vec<u64>,
        /// Presets: paper (the method as published, as `dss run --paper`) and method (the
        /// scenario as written).
        #[arg(long, value_enum, num_args = 1.., default_values_t = [Preset::Paper, Preset::Method])]
        presets: Vec<Preset>,
        /// Run again even if the run's JSON exists.
        #[arg(long)]
        force: bool,
        /// Worker threads per run (results do not depend on it).
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Output directory.
        #[arg(long, default_value = "results/table-i")]
        out: PathBuf,
    },
    /// Scaling benchmark: per-tick wall time, sample-steps/s and the 1- vs 2-thread speed-up of
    /// the distributed swarm for N = 8, 16, 32, 64 agents.
    Bench {
        /// Agent counts.
        #[arg(long, num_args = 1.., default_values_t = [8, 16, 32, 64])]
        agents: Vec<usize>,
        /// Ticks per measurement.
        #[arg(long, default_value_t = 3)]
        ticks: u32,
    },
    /// Runs a swarm scenario (unicycles, distributed) with every agent a QEMU firmware instance
    /// (firmware-sim built with feature `swarm` for thumbv7em-none-eabihf) joined over loopback
    /// TCP to the host's radio model; writes the same outputs as `run`.
    Firmware {
        /// Scenario file (TOML); omitted: the built-in quick default.
        scenario: Option<PathBuf>,
        /// The firmware ELF.
        #[arg(long)]
        elf: PathBuf,
        /// Radio frame loss probability (overrides the scenario's radio loss).
        #[arg(long)]
        loss: Option<f64>,
        /// Seed of the noise and of the radio.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// The QEMU binary.
        #[arg(long, default_value = "qemu-system-arm")]
        qemu: String,
        /// Longest wait in seconds for one reply of one firmware agent.
        #[arg(long, default_value_t = 60)]
        reply_timeout: u64,
        /// Also run the thread swarm on the same scenario and seed and fail (exit 1) unless the
        /// trajectories and radio counters are bit-identical.
        #[arg(long)]
        compare: bool,
        /// Output directory (agents' console logs in DIR/firmware).
        #[arg(long, default_value = "out/firmware")]
        out: PathBuf,
    },
    /// The single-agent tasks: a unicycle, a Dubins car and a quadcopter each drive to a goal
    /// past an obstacle that blocks the straight line (MPC with stochastic search).
    Single {
        /// Shape function of the search.
        #[arg(long, value_parser = shape_kind(), default_value_t = ShapeKind::Tsallis)]
        optimizer: ShapeKind,
        /// Noise seed.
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
        #[arg(long, default_value = "out/single")]
        out: PathBuf,
    },
}

/// Parses a shape name (`mppi`, `tsallis`, `cem`, `cem-soft`), listing them in `--help`.
fn shape_kind() -> impl TypedValueParser<Value = ShapeKind> {
    PossibleValuesParser::new(ShapeKind::ALL.map(ShapeKind::name))
        .map(|name| name.parse::<ShapeKind>().expect("one of the listed names"))
}

fn main() -> ExitCode {
    match Cli::parse().command {
        Command::Run {
            scenario,
            optimizer,
            mode,
            loss,
            auth,
            seed,
            paper,
            threads,
            out,
        } => {
            let mut scn = match load(scenario.as_deref()) {
                Ok(s) => s,
                Err(code) => return code,
            };
            if paper {
                scn.as_published();
            }
            if let Err(code) = override_loss(&mut scn, loss) {
                return code;
            }
            scn.radio.auth |= auth;
            let options = RunOptions {
                mode,
                optimizer: optimizer.unwrap_or(scn.optimizer),
                seed,
                threads: threads.max(1),
            };
            if let Some(code) = check_centralized(&scn, mode) {
                return code;
            }
            println!(
                "{}: {} {} agents, {} {}, {} ticks, seed {seed}",
                scn.name,
                scn.agents.len(),
                format!("{:?}", scn.system).to_lowercase(),
                mode.name(),
                options.optimizer.name(),
                scn.ticks
            );
            let result = run_with_bar(&scn, &options);
            print_summary(&result);
            match result.write(&scn, &out) {
                Ok(()) => {
                    println!(
                        "outputs: {}/results.json, trajectories.csv, trajectories.svg, trajectories.png",
                        out.display()
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: writing to {}: {e}", out.display());
                    ExitCode::from(2)
                }
            }
        }
        Command::Table {
            scenarios,
            optimizers,
            modes,
            seeds,
            presets,
            force,
            threads,
            out,
        } => {
            let mut loaded = Vec::new();
            for path in &scenarios {
                match load(Some(path)) {
                    Ok(s) => loaded.push(s),
                    Err(code) => return code,
                }
            }
            let plan = TablePlan {
                scenarios: loaded,
                presets,
                modes,
                optimizers,
                seeds,
                threads,
                force,
            };
            table(&plan, &out)
        }
        Command::Firmware {
            scenario,
            elf,
            loss,
            seed,
            qemu,
            reply_timeout,
            compare,
            out,
        } => firmware(FirmwareArgs {
            scenario,
            elf,
            loss,
            seed,
            qemu,
            reply_timeout,
            compare,
            out,
        }),
        Command::Faults {
            scenario,
            ticks,
            seed,
            threads,
        } => faults(&scenario, ticks, seed, threads),
        Command::Bench { agents, ticks } => {
            bench(&agents, ticks);
            ExitCode::SUCCESS
        }
        Command::Single {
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
            match single(optimizer, &settings, &out) {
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

struct FirmwareArgs {
    scenario: Option<PathBuf>,
    elf: PathBuf,
    loss: Option<f64>,
    seed: u64,
    qemu: String,
    reply_timeout: u64,
    compare: bool,
    out: PathBuf,
}

fn firmware(a: FirmwareArgs) -> ExitCode {
    let mut scn = match load(a.scenario.as_deref()) {
        Ok(s) => s,
        Err(code) => return code,
    };
    if let Err(code) = override_loss(&mut scn, a.loss) {
        return code;
    }
    let options = RunOptions {
        mode: Mode::Distributed,
        optimizer: scn.optimizer,
        seed: a.seed,
        threads: 2,
    };
    if let Some(why) = dss_host::firmware::unsupported(&scn, &options) {
        eprintln!("error: {}: {why}", scn.name);
        return ExitCode::from(2);
    }
    let fw = dss_host::firmware::FirmwareOptions {
        elf: a.elf,
        qemu: a.qemu,
        reply_timeout: std::time::Duration::from_secs(a.reply_timeout.max(1)),
        log_dir: a.out.join("firmware"),
    };
    println!(
        "{}: {} firmware agents (QEMU mps2-an386), distributed {}, {} ticks, seed {}",
        scn.name,
        scn.agents.len(),
        options.optimizer.name(),
        scn.ticks,
        a.seed
    );
    let bar = ProgressBar::new(scn.ticks as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} ticks, {elapsed} elapsed, ETA {eta}")
            .expect("a valid template"),
    );
    let result = dss_host::firmware::run(&scn, &options, &fw, &|done, _| {
        bar.set_position(done as u64)
    });
    bar.finish_and_clear();
    let result = match result {
        Ok(r) => r,
        Err(e) => {
            eprintln!(
                "error: firmware swarm: {e} (consoles: {})",
                fw.log_dir.display()
            );
            return ExitCode::from(1);
        }
    };
    print_summary(&result);
    if let Err(e) = result.write(&scn, &a.out) {
        eprintln!("error: writing to {}: {e}", a.out.display());
        return ExitCode::from(2);
    }
    println!(
        "outputs: {}/results.json, trajectories.csv, trajectories.svg, trajectories.png",
        a.out.display()
    );
    if a.compare {
        let threads = run(&scn, &options, &|_, _| {});
        match dss_host::firmware::first_difference(&result, &threads) {
            None => println!(
                "firmware swarm matches the thread swarm: trajectories ({} agents x {} samples) and radio counters bit-identical",
                result.trajectories.len(),
                result.trajectories.first().map_or(0, Vec::len)
            ),
            Some(d) => {
                eprintln!("error: the firmware swarm differs from the thread swarm: {d}");
                return ExitCode::from(1);
            }
        }
    }
    ExitCode::SUCCESS
}

/// `dss table`: runs the plan, a line per run on stdout, and the summary's path at the end.
fn table(plan: &TablePlan, out: &Path) -> ExitCode {
    let total = plan.scenarios.len()
        * plan.presets.len()
        * plan.modes.len()
        * plan.optimizers.len()
        * plan.seeds.len();
    let mut k = 0;
    let mut each = |run: &TableRun, done: &Done| {
        k += 1;
        let o = &run.options;
        let what = format!(
            "[{k}/{total}] {} {} {} {} seed {}",
            run.scenario.name,
            run.preset.name(),
            o.mode.name(),
            o.optimizer.name(),
            o.seed
        );
        match done {
            Done::Ran(r) => println!(
                "{what}: completion {:.1} %, collisions {} / {}, cost {:.2}, {:.1} s",
                r.completion_percent,
                r.inter_agent_collisions,
                r.obstacle_collisions,
                r.trajectory_cost,
                r.wall_time_s
            ),
            Done::Kept => println!("{what}: kept {}", run.path.display()),
            Done::Skipped(why) => println!("{what}: skipped ({why})"),
        }
    };
    match run_plan(plan, out, &|s, o| run_with_bar(s, o), &mut each) {
        Ok(()) => {
            println!("summary: {}", out.join("summary.csv").display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: writing to {}: {e}", out.display());
            ExitCode::from(2)
        }
    }
}

fn faults(path: &Path, ticks: Option<u32>, seed: u64, threads: usize) -> ExitCode {
    let scn = match load(Some(path)) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let options = RunOptions {
        mode: Mode::Distributed,
        optimizer: scn.optimizer,
        seed,
        threads: threads.max(1),
    };
    let shown = ticks.unwrap_or(scn.ticks);
    let started = Instant::now();
    let all = dss_host::faults::faults(&scn.radio).len();
    let done = std::cell::Cell::new(0);
    let rows = dss_host::faults::campaign(&scn, &options, ticks, &|f| {
        done.set(done.get() + 1);
        eprintln!(
            "[{}/{all}] {} ({:.0} s so far)",
            done.get(),
            f.name,
            started.elapsed().as_secs_f64()
        );
    });
    println!(
        "Radio fault campaign: {} ({} agents, {} ticks), distributed {}, seed {seed}, MTU {}",
        scn.name,
        scn.agents.len(),
        shown,
        options.optimizer.name(),
        scn.radio.mtu
    );
    println!();
    print!("{}", dss_host::faults::markdown(&rows));
    let failed = rows.iter().filter(|r| !r.problems().is_empty()).count();
    println!();
    println!(
        "{} runs, {failed} with a failed check, {:.0} s",
        rows.len(),
        started.elapsed().as_secs_f64()
    );
    if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

fn load(path: Option<&Path>) -> Result<Scenario, ExitCode> {
    match path {
        None => Ok(Scenario::quick_default()),
        Some(p) => Scenario::load(p).map_err(|e| {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }),
    }
}

/// `--loss P`: iid loss `P` in place of the scenario's radio loss model.
fn override_loss(scn: &mut Scenario, loss: Option<f64>) -> Result<(), ExitCode> {
    if let Some(loss) = loss {
        if !(0.0..=1.0).contains(&loss) {
            eprintln!("error: --loss must be in [0, 1], got {loss}");
            return Err(ExitCode::from(2));
        }
        scn.radio.loss = loss;
        scn.radio.burst = None;
    }
    Ok(())
}

fn check_centralized(scn: &Scenario, mode: Mode) -> Option<ExitCode> {
    if mode == Mode::Centralized && !scn.faults.is_empty() {
        eprintln!(
            "error: {} has agent faults, which need the distributed mode (a centralized planner has no per-agent cores to crash)",
            scn.name
        );
        return Some(ExitCode::from(2));
    }
    let cap = dss_host::scenario::MAX_AGENTS_CENTRALIZED;
    (mode == Mode::Centralized && scn.agents.len() > cap).then(|| {
        eprintln!(
            "error: the centralized mode holds at most {cap} agents, {} has {}",
            scn.name,
            scn.agents.len()
        );
        ExitCode::from(2)
    })
}

fn run_with_bar(scn: &Scenario, options: &RunOptions) -> dss_host::metrics::RunResult {
    let bar = ProgressBar::new(scn.ticks as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} ticks, {elapsed} elapsed, ETA {eta}")
            .expect("a valid template"),
    );
    let result = run(scn, options, &|done, _| bar.set_position(done as u64));
    bar.finish_and_clear();
    result
}

fn print_summary(r: &dss_host::metrics::RunResult) {
    println!(
        "completion {:.1} %, inter-agent collisions {}, obstacle collisions {}, trajectory cost {:.2}, wall time {:.1} s",
        r.completion_percent, r.inter_agent_collisions, r.obstacle_collisions, r.trajectory_cost, r.wall_time_s
    );
    let c = &r.radio;
    println!(
        "radio: {} messages, {} frames ({} bytes) sent, {} delivered, {} lost, {} duplicated ({} duplicate frames dropped), {} corrupted ({} rejected), {} other frames rejected, {} messages rejected",
        c.messages_sent,
        c.frames_sent,
        c.bytes_sent,
        c.delivered,
        c.lost,
        c.duplicated,
        c.duplicate_fragments,
        c.corrupted,
        c.rejected_corrupt,
        c.rejected_fragments,
        r.rejected_messages
    );
    if let Some(i) = &r.inbox {
        if i.rejected_auth + i.rejected_replay + i.rejected_duplicate + i.guard_full > 0
            || c.injected_forged + c.injected_replayed > 0
        {
            println!(
                "security: {} forged and {} replayed messages injected; refused {} for their MAC, {} as replays, {} as duplicates, {} for a full replay guard; {} stale",
                c.injected_forged,
                c.injected_replayed,
                i.rejected_auth,
                i.rejected_replay,
                i.rejected_duplicate,
                i.guard_full,
                i.stale
            );
        }
    }
}

/// Agents on a ring swapping to the antipodes, sized to `n`, for the scaling benchmark.
fn ring_scenario(n: usize, ticks: u32) -> Scenario {
    let mut scn = Scenario::quick_default();
    scn.name = format!("bench-ring-{n}");
    scn.ticks = ticks;
    scn.obstacles.clear();
    let radius = 0.25 * n as f64 / std::f64::consts::PI + 1.0;
    scn.agents = (0..n)
        .map(|i| {
            let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            let (x, y) = (radius * a.cos(), radius * a.sin());
            let th = (-y).atan2(-x);
            dss_host::scenario::AgentSpec {
                start: vec![x, y, th],
                goal: vec![-x, -y, th],
            }
        })
        .collect();
    scn
}

fn bench(counts: &[usize], ticks: u32) {
    println!(
        "| agents | threads | wall time per tick (ms) | sample-steps/s | speed-up 2 vs 1 thread |"
    );
    println!("|---|---|---|---|---|");
    for &n in counts {
        let scn = ring_scenario(n, ticks);
        let mut per_tick = [0.0f64; 2];
        for (k, threads) in [1usize, 2].into_iter().enumerate() {
            let options = RunOptions {
                mode: Mode::Distributed,
                optimizer: scn.optimizer,
                seed: 1,
                threads,
            };
            let start = Instant::now();
            let _ = run(&scn, &options, &|_, _| {});
            per_tick[k] = start.elapsed().as_secs_f64() / ticks as f64;
        }
        // Sample-steps of the own block per tick (copies add more blocks per sample-step).
        let steps = (n
            * scn.admm_rounds.get(scn.optimizer)
            * scn.ss_iterations
            * scn.samples
            * scn.horizon) as f64;
        for (k, threads) in [1usize, 2].into_iter().enumerate() {
            let speedup = if k == 1 {
                format!("{:.2}", per_tick[0] / per_tick[1])
            } else {
                String::new()
            };
            println!(
                "| {n} | {threads} | {:.1} | {:.3e} | {speedup} |",
                per_tick[k] * 1e3,
                steps / per_tick[k]
            );
        }
    }
}

/// Runs every single-agent system; `Ok(true)` when all arrive without a collision.
fn single(kind: ShapeKind, settings: &SingleSettings, out: &Path) -> std::io::Result<bool> {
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
