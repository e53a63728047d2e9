//! The firmware swarm: every agent a QEMU firmware instance (`firmware-sim` built with feature
//! `swarm`, Cortex-M4F on `mps2-an386`, f32), its UART joined to the host over loopback TCP.
//! The host is the world: it holds the true states, steps the dynamics, runs the same seeded
//! radio model as the thread swarm ([`crate::radio::Radio`]) and records the same metrics.
//!
//! Protocol (firmware-sim/src/swarm.rs has the table): COBS frames both ways, a tag byte first.
//! Per tick the host sends every agent `T` (tick, true state) and collects its `M` frames (its
//! encoded messages) up to `D`; hands them to the radio in agent order; forwards what the radio
//! delivers as `M` frames in delivery order; sends `S` (select neighbours); then per ADMM round
//! `L` (local update, copies out), exchange, `G` (global update, global out), exchange, `U`
//! (dual update); finally `C`, answered by `R` (control, frames refused). The agent does the same
//! calls in the same order as in [`crate::swarm`], so with the same seed the trajectories are
//! the same bits (`dss firmware --compare` checks it).

use crate::metrics::{Metrics, RunResult};
use crate::radio::{Radio, Transport};
use crate::scenario::{Mode, Optimizer, Scenario, System};
use crate::swarm::{arr, paper_cost, RunOptions};
use dss_core::msg::{cobs_stuff, max_cobs_len, CobsAccumulator, CobsFeed};
use dss_core::{Dynamics, Unicycle};
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// How to start the firmware agents.
#[derive(Clone, Debug)]
pub struct FirmwareOptions {
    /// The firmware ELF (thumbv7em-none-eabihf, feature `swarm`).
    pub elf: PathBuf,
    /// The QEMU binary.
    pub qemu: String,
    /// Longest wait for one reply of one agent.
    pub reply_timeout: Duration,
    /// Directory for each agent's console output (`agent-<i>.log`).
    pub log_dir: PathBuf,
}

/// Capacities of the firmware agent (firmware-sim/src/swarm.rs).
const FW_SAMPLES: usize = 256;
const FW_HORIZON: usize = 30;
const FW_NEIGHBOURS: usize = 4;
const FW_OBSTACLES: usize = 4;
/// firmware-sim's `SWARM_GUARD`: senders its replay guard holds.
const FW_GUARD: usize = 16;
/// Largest frame the host accepts from a firmware agent.
const MAX_FRAME: usize = 2048;

/// The `I` payload for agent `id` (layout: `SwarmConfig::parse` in firmware-sim/src/swarm.rs).
/// Every value as [`crate::swarm`] converts it (`as f32`).
pub fn init_payload(scenario: &Scenario, options: &RunOptions, id: u16) -> Vec<u8> {
    let mut p = Vec::new();
    let f = |p: &mut Vec<u8>, v: f64| p.extend_from_slice(&(v as f32).to_le_bytes());
    let fs = |p: &mut Vec<u8>, v: &[f64], n: usize| {
        for k in 0..n {
            p.extend_from_slice(&(v.get(k).copied().unwrap_or(0.0) as f32).to_le_bytes());
        }
    };
    for v in [
        id as usize,
        scenario.samples,
        scenario.horizon,
        scenario.ss_iterations,
        scenario.admm_rounds.get(options.optimizer),
        scenario.max_neighbours,
    ] {
        p.extend_from_slice(&(v.min(u16::MAX as usize) as u16).to_le_bytes());
    }
    let (kind, a, b) = match options.optimizer {
        Optimizer::Mppi => (0u8, scenario.mppi_eta, 0.0),
        Optimizer::Cem => (1, scenario.elite, 0.0),
        Optimizer::Tsallis => (2, scenario.tsallis_q, scenario.elite),
    };
    p.push(kind);
    p.push(scenario.quantised as u8);
    p.extend_from_slice(&options.seed.to_le_bytes());
    for v in [
        scenario.dt,
        scenario.rho.get(options.optimizer),
        scenario.mu.get(options.optimizer),
        scenario.neighbour_radius,
        scenario.agent_radius,
        scenario.safety_margin,
        a,
        b,
    ] {
        f(&mut p, v);
    }
    let agent = &scenario.agents[id as usize];
    fs(&mut p, &scenario.q, 3);
    fs(&mut p, &scenario.qf, 3);
    fs(&mut p, &scenario.r, 2);
    fs(&mut p, &scenario.u_ref, 2);
    fs(&mut p, &agent.goal, 3);
    fs(&mut p, &scenario.sigma, 2);
    fs(&mut p, &scenario.lower, 2);
    fs(&mut p, &scenario.upper, 2);
    p.push(scenario.obstacles.len() as u8);
    for o in &scenario.obstacles {
        fs(&mut p, &o.center, 2);
        f(&mut p, o.radius);
    }
    p
}

/// Why a scenario cannot run on the firmware agents, if it cannot.
pub fn unsupported(scenario: &Scenario, options: &RunOptions) -> Option<String> {
    if scenario.system != System::Unicycle {
        return Some("the firmware agent is a unicycle".into());
    }
    if options.mode != Mode::Distributed {
        return Some("the firmware swarm is distributed only".into());
    }
    if scenario.samples > FW_SAMPLES || scenario.horizon > FW_HORIZON {
        return Some(format!(
            "the firmware agent takes M <= {FW_SAMPLES}, H <= {FW_HORIZON} (scenario: M = {}, H = {})",
            scenario.samples, scenario.horizon
        ));
    }
    if scenario.max_neighbours > FW_NEIGHBOURS || scenario.obstacles.len() > FW_OBSTACLES {
        return Some(format!(
            "the firmware agent takes at most {FW_NEIGHBOURS} neighbours and {FW_OBSTACLES} obstacles"
        ));
    }
    if scenario.obstacles.iter().any(|o| o.z.is_some()) {
        return Some("the firmware agent takes discs, not cylinders".into());
    }
    if scenario.agents.len() > FW_GUARD + 1 {
        return Some(format!(
            "the firmware agent's replay guard holds {FW_GUARD} senders: at most {} agents",
            FW_GUARD + 1
        ));
    }
    if scenario.radio.auth || scenario.radio.attack.is_some() {
        return Some("the firmware swarm agent sends plain frames (no auth, no attack)".into());
    }
    if scenario.method_on() {
        return Some(
            "the firmware agent runs the method as published: remove plan_dt, avoid_globals, \
             escape_contacts and [interaction] from the scenario"
                .into(),
        );
    }
    None
}

/// One QEMU agent: the process and its UART.
struct FwAgent {
    child: Child,
    stream: TcpStream,
    acc: Box<CobsAccumulator<MAX_FRAME>>,
    buf: Vec<u8>,
    at: usize,
    id: usize,
}

impl Drop for FwAgent {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

impl FwAgent {
    fn send(&mut self, tag: u8, payload: &[u8]) -> Result<(), String> {
        let mut raw = Vec::with_capacity(payload.len() + 1);
        raw.push(tag);
        raw.extend_from_slice(payload);
        let mut stuffed = vec![0u8; max_cobs_len(raw.len()) + 1];
        let n =
            cobs_stuff(&raw, &mut stuffed).map_err(|e| format!("agent {}: COBS: {e}", self.id))?;
        self.stream
            .write_all(&stuffed[..n])
            .map_err(|e| format!("agent {}: UART write: {e}", self.id))
    }

    /// The next frame from the firmware (tag first).
    fn next(&mut self) -> Result<Vec<u8>, String> {
        loop {
            if self.at == self.buf.len() {
                self.buf.resize(4096, 0);
                let n = self
                    .stream
                    .read(&mut self.buf)
                    .map_err(|e| format!("agent {}: no reply from the firmware ({e})", self.id))?;
                if n == 0 {
                    return Err(format!("agent {}: the firmware closed its UART", self.id));
                }
                self.buf.truncate(n);
                self.at = 0;
            }
            let chunk = &self.buf[self.at..];
            let len = chunk.len();
            let (frame, left) = match self.acc.feed(chunk) {
                CobsFeed::Consumed => (None, 0),
                CobsFeed::Frame { frame, remaining } => (Some(frame.to_vec()), remaining.len()),
                CobsFeed::Error { error, .. } => {
                    return Err(format!(
                        "agent {}: bad frame from the firmware: {error:?}",
                        self.id
                    ))
                }
            };
            self.at += len - left;
            if let Some(f) = frame.filter(|f| !f.is_empty()) {
                if f[0] == b'E' {
                    return Err(format!(
                        "agent {}: firmware error: {}",
                        self.id,
                        String::from_utf8_lossy(&f[1..])
                    ));
                }
                return Ok(f);
            }
        }
    }

    /// The `M` frames up to `D`.
    fn outbox(&mut self) -> Result<Vec<Vec<u8>>, String> {
        let mut out = Vec::new();
        loop {
            let f = self.next()?;
            match f[0] {
                b'M' => out.push(f[1..].to_vec()),
                b'D' => return Ok(out),
                t => {
                    return Err(format!(
                        "agent {}: unexpected reply {:?}",
                        self.id, t as char
                    ))
                }
            }
        }
    }
}

/// Starts `n` QEMU agents, each joined to its own loopback listener.
fn start(n: usize, fw: &FirmwareOptions) -> Result<Vec<FwAgent>, String> {
    std::fs::create_dir_all(&fw.log_dir).map_err(|e| format!("{}: {e}", fw.log_dir.display()))?;
    let mut agents = Vec::new();
    for id in 0..n {
        let listener =
            TcpListener::bind("127.0.0.1:0").map_err(|e| format!("listening on loopback: {e}"))?;
        let port = listener.local_addr().map_err(|e| e.to_string())?.port();
        let log = std::fs::File::create(fw.log_dir.join(format!("agent-{id}.log")))
            .map_err(|e| format!("{}: {e}", fw.log_dir.display()))?;
        let err = log.try_clone().map_err(|e| e.to_string())?;
        let mut child = Command::new(&fw.qemu)
            .args(["-machine", "mps2-an386", "-nographic", "-monitor", "none"])
            .args([
                "-chardev",
                &format!("socket,id=u0,host=127.0.0.1,port={port}"),
            ])
            .args(["-serial", "chardev:u0"])
            .args(["-semihosting-config", "enable=on,target=native", "-kernel"])
            .arg(&fw.elf)
            .stdin(Stdio::null())
            .stdout(log)
            .stderr(err)
            .spawn()
            .map_err(|e| format!("starting {}: {e}", fw.qemu))?;
        listener.set_nonblocking(true).map_err(|e| e.to_string())?;
        let deadline = Instant::now() + Duration::from_secs(20);
        let stream = loop {
            match listener.accept() {
                Ok((s, _)) => break s,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    if let Ok(Some(status)) = child.try_wait() {
                        return Err(format!(
                            "agent {id}: QEMU exited ({status}) before connecting"
                        ));
                    }
                    if Instant::now() > deadline {
                        let _ = child.kill();
                        let _ = child.wait();
                        return Err(format!("agent {id}: QEMU did not connect within 20 s"));
                    }
                    std::thread::sleep(Duration::from_millis(10));
                }
                Err(e) => return Err(format!("agent {id}: accept: {e}")),
            }
        };
        let setup = (|| {
            stream.set_nonblocking(false)?;
            stream.set_nodelay(true)?;
            stream.set_read_timeout(Some(fw.reply_timeout))
        })();
        let agent = FwAgent {
            child,
            stream,
            acc: Box::new(CobsAccumulator::new()),
            buf: Vec::new(),
            at: 0,
            id,
        };
        setup.map_err(|e| format!("agent {id}: socket: {e}"))?;
        agents.push(agent);
    }
    Ok(agents)
}

/// Sends `tag` to every agent, then collects each one's outbox (in agent order): the agents
/// compute in parallel.
fn phase(agents: &mut [FwAgent], tag: u8, payload: &[u8]) -> Result<Vec<Vec<Vec<u8>>>, String> {
    for a in agents.iter_mut() {
        a.send(tag, payload)?;
    }
    agents.iter_mut().map(FwAgent::outbox).collect()
}

/// The radio exchange: outboxes on the air in agent order, deliveries forwarded as `M`.
fn exchange(
    radio: &mut Radio,
    agents: &mut [FwAgent],
    outboxes: Vec<Vec<Vec<u8>>>,
    positions: &[[f64; 3]],
) -> Result<(), String> {
    for (from, frames) in outboxes.iter().enumerate() {
        for f in frames {
            radio.send(from, f, positions);
        }
    }
    for (to, f) in radio.deliver_frames() {
        agents[to].send(b'M', &f)?;
    }
    Ok(())
}

fn position(x: &[f32; 3]) -> [f64; 3] {
    Unicycle.position(x).map(|v| v as f64)
}

/// Runs a scenario with firmware agents (unicycle, distributed); same outputs as
/// [`crate::swarm::run`].
pub fn run(
    scenario: &Scenario,
    options: &RunOptions,
    fw: &FirmwareOptions,
    progress: crate::swarm::Progress,
) -> Result<RunResult, String> {
    if let Some(why) = unsupported(scenario, options) {
        return Err(why);
    }
    let started = Instant::now();
    let n = scenario.agents.len();
    let mut agents = start(n, fw)?;
    for (id, a) in agents.iter_mut().enumerate() {
        a.send(b'I', &init_payload(scenario, options, id as u16))?;
    }
    for a in agents.iter_mut() {
        a.outbox()?;
    }
    let mut states: Vec<[f32; 3]> = scenario.agents.iter().map(|a| arr(&a.start)).collect();
    let mut metrics = Metrics::new(scenario, &states.iter().map(position).collect::<Vec<_>>());
    let mut radio = Radio::new(scenario.radio, n, options.seed);
    let mut rejects = 0u64;
    let dt = scenario.dt as f32;
    for tick in 0..scenario.ticks {
        let positions: Vec<[f64; 3]> = states.iter().map(position).collect();
        for (a, x) in agents.iter_mut().zip(&states) {
            let mut p = tick.to_le_bytes().to_vec();
            for v in x {
                p.extend_from_slice(&v.to_le_bytes());
            }
            a.send(b'T', &p)?;
        }
        let out = agents
            .iter_mut()
            .map(FwAgent::outbox)
            .collect::<Result<_, _>>()?;
        exchange(&mut radio, &mut agents, out, &positions)?;
        for a in agents.iter_mut() {
            a.send(b'S', &[])?;
        }
        for round in 0..scenario.admm_rounds.get(options.optimizer) as u16 {
            let out = phase(&mut agents, b'L', &round.to_le_bytes())?;
            exchange(&mut radio, &mut agents, out, &positions)?;
            let out = phase(&mut agents, b'G', &[])?;
            exchange(&mut radio, &mut agents, out, &positions)?;
            for a in agents.iter_mut() {
                a.send(b'U', &[])?;
            }
        }
        for a in agents.iter_mut() {
            a.send(b'C', &[])?;
        }
        let mut controls = Vec::with_capacity(n);
        for a in agents.iter_mut() {
            let f = a.next()?;
            if f[0] != b'R' || f.len() != 13 {
                return Err(format!("agent {}: expected a control reply", a.id));
            }
            let v = |k: usize| f32::from_le_bytes(f[1 + 4 * k..5 + 4 * k].try_into().unwrap());
            controls.push([v(0), v(1)]);
            rejects += u32::from_le_bytes(f[9..13].try_into().unwrap()) as u64;
        }
        let next: Vec<[f32; 3]> = states
            .iter()
            .zip(&controls)
            .map(|(x, u)| Unicycle.step(x, u, dt))
            .collect();
        let before: Vec<[f64; 3]> = states.iter().map(position).collect();
        let after: Vec<[f64; 3]> = next.iter().map(position).collect();
        let stage: Vec<f64> = next
            .iter()
            .zip(&controls)
            .zip(&scenario.agents)
            .map(|((x, u), a)| paper_cost::<3, 2, 0>(scenario, &a.goal).stage(x, u) as f64)
            .collect();
        metrics.record(scenario, &before, &after, &stage);
        states = next;
        progress(tick + 1, scenario.ticks);
    }
    for a in agents.iter_mut() {
        a.send(b'Q', &[])?;
    }
    for a in agents.iter_mut() {
        a.outbox()?;
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            match a.child.try_wait() {
                Ok(Some(s)) if s.success() => break,
                Ok(Some(s)) => return Err(format!("agent {}: QEMU exited {s}", a.id)),
                _ if Instant::now() > deadline => {
                    return Err(format!("agent {}: QEMU did not exit", a.id))
                }
                _ => std::thread::sleep(Duration::from_millis(10)),
            }
        }
    }
    let terminal: f64 = states
        .iter()
        .zip(&scenario.agents)
        .map(|(x, a)| paper_cost::<3, 2, 0>(scenario, &a.goal).terminal(x) as f64)
        .sum();
    Ok(metrics.finish(
        scenario,
        options,
        started.elapsed().as_secs_f64(),
        radio.counters(),
        rejects,
        terminal,
    ))
}

/// Compares two runs' trajectories bit for bit; `None` if identical, else where they part.
pub fn first_difference(a: &RunResult, b: &RunResult) -> Option<String> {
    if a.trajectories.len() != b.trajectories.len() {
        return Some(format!(
            "{} vs {} agents",
            a.trajectories.len(),
            b.trajectories.len()
        ));
    }
    for (i, (ta, tb)) in a.trajectories.iter().zip(&b.trajectories).enumerate() {
        if ta.len() != tb.len() {
            return Some(format!("agent {i}: {} vs {} samples", ta.len(), tb.len()));
        }
        for (t, (pa, pb)) in ta.iter().zip(tb).enumerate() {
            if pa.map(f64::to_bits) != pb.map(f64::to_bits) {
                return Some(format!("agent {i}, sample {t}: {pa:?} vs {pb:?}"));
            }
        }
    }
    if a.radio != b.radio || a.rejected_messages != b.rejected_messages {
        return Some(format!(
            "radio counters: {:?} / {} vs {:?} / {}",
            a.radio, a.rejected_messages, b.radio, b.rejected_messages
        ));
    }
    None
}

/// The default firmware ELF under a cargo target directory.
pub fn default_elf(target_dir: &Path) -> PathBuf {
    target_dir.join("thumbv7em-none-eabihf/release/firmware-sim")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cobs_stuffing_round_trips_through_the_accumulator() {
        for len in [0usize, 1, 253, 254, 255, 256, 508, 600] {
            for zeros in [false, true] {
                let src: Vec<u8> = (0..len)
                    .map(|k| {
                        if zeros && k % 97 == 3 {
                            0
                        } else {
                            (k % 255 + 1) as u8
                        }
                    })
                    .collect();
                let mut stuffed = vec![0u8; max_cobs_len(len) + 1];
                let n = cobs_stuff(&src, &mut stuffed).unwrap();
                let stuffed = &stuffed[..n];
                assert!(stuffed[..stuffed.len() - 1].iter().all(|&b| b != 0));
                let mut acc = CobsAccumulator::<2048>::new();
                match acc.feed(stuffed) {
                    CobsFeed::Frame { frame, .. } => assert_eq!(frame, &src[..], "len {len}"),
                    CobsFeed::Consumed => assert!(src.is_empty()),
                    CobsFeed::Error { error, .. } => panic!("len {len}: {error:?}"),
                }
            }
        }
    }

    #[test]
    fn quick_swap_fits_the_firmware_agent_but_not_the_quadcopter() {
        // The default carries the unicycle's method keys, which the firmware agent refuses; it
        // takes the method as published.
        let mut s = Scenario::quick_default();
        let o = RunOptions {
            mode: Mode::Distributed,
            optimizer: s.optimizer,
            seed: 1,
            threads: 1,
        };
        assert!(unsupported(&s, &o).is_some_and(|why| why.contains("plan_dt")));
        s.as_published();
        assert_eq!(unsupported(&s, &o), None);
        // 6 u16, 2 u8, u64, 8 f32, 19 f32, count, 1 obstacle of 3 f32.
        assert_eq!(init_payload(&s, &o, 0).len(), 12 + 2 + 8 + 32 + 76 + 1 + 12);
    }
}
