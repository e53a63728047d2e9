//! The firmware swarm: every agent a QEMU firmware instance (`firmware-sim` built with feature
//! `swarm`, Cortex-M4F on `mps2-an386`, f32), its UART joined to the host over loopback TCP.
//! The host is the world: it holds the true states, steps the dynamics, runs the same seeded
//! radio model as the thread swarm ([`crate::radio::Radio`]) and records the same metrics.
//!
//! Protocol: the `firmware-proto` crate's [`Command`] and [`Reply`] (postcard, COBS). Per tick
//! the host sends every agent [`Command::Tick`] (the true state), then walks dss-core's phase
//! order ([`Phase::next`]): at each phase that awaits an exchange it collects every agent's
//! [`Reply::Message`]s up to [`Reply::Done`], hands them to the radio in agent order, forwards
//! what the radio delivers as [`Command::Message`] in delivery order, and tells every agent
//! [`Command::Exchanged`] with the phase that hears it; at [`Phase::Control`] it collects each
//! agent's [`Reply::Control`]. The agents run their ticks on dss-core's `TickDriver`, as in
//! [`crate::swarm`], so with the same seed the trajectories are the same bits
//! (`dss firmware --compare` checks it).

use crate::metrics::{Metrics, RunResult};
use crate::radio::Radio;
use crate::scenario::{Mode, Scenario, System};
use crate::series::AgentTick;
use crate::swarm::{arr, paper_cost, shape, RunOptions};
use dss_core::msg::{CobsAccumulator, CobsFeed};
use dss_core::{Dynamics, Phase, Unicycle};
use firmware_proto::{self as proto, Command, Init, Reply};
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{self, Child, Stdio};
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

/// The [`Command::Init`] of agent `id`: every value as [`crate::swarm`] converts it (`as f32`).
pub fn init(scenario: &Scenario, options: &RunOptions, id: u16) -> Init {
    let count = |v: usize| v.min(u16::MAX as usize) as u16;
    let f = |v: f64| v as f32;
    Init {
        id,
        samples: count(scenario.samples),
        horizon: count(scenario.horizon),
        iterations: count(scenario.ss_iterations),
        rounds: count(scenario.admm_rounds.get(options.optimizer)),
        max_neighbours: count(scenario.max_neighbours),
        silent_hold: scenario.silent_hold,
        shape: shape(scenario, options.optimizer),
        quantised: scenario.quantised,
        seed: options.seed,
        dt: f(scenario.dt),
        rho: f(scenario.rho.get(options.optimizer)),
        mu: f(scenario.mu.get(options.optimizer)),
        neighbour_radius: f(scenario.neighbour_radius),
        agent_radius: f(scenario.agent_radius),
        safety_margin: f(scenario.safety_margin),
        q: arr(&scenario.q),
        qf: arr(&scenario.qf),
        r: arr(&scenario.r),
        u_ref: arr(&scenario.u_ref),
        goal: arr(&scenario.agents[id as usize].goal),
        sigma: arr(&scenario.sigma),
        lower: arr(&scenario.lower),
        upper: arr(&scenario.upper),
        // `unsupported` refuses more than proto::OBSTACLES.
        obstacles: scenario
            .obstacles
            .iter()
            .take(proto::OBSTACLES)
            .map(|o| [f(o.center[0]), f(o.center[1]), f(o.radius)])
            .collect(),
    }
}

/// Why a scenario cannot run on the firmware agents, if it cannot.
pub fn unsupported(scenario: &Scenario, options: &RunOptions) -> Option<String> {
    if scenario.system != System::Unicycle {
        return Some("the firmware agent is a unicycle".into());
    }
    if options.mode != Mode::Distributed {
        return Some("the firmware swarm is distributed only".into());
    }
    let (samples, horizon) = (proto::SAMPLES, proto::HORIZON);
    if scenario.samples > samples || scenario.horizon > horizon {
        return Some(format!(
            "the firmware agent takes M <= {samples}, H <= {horizon} (scenario: M = {}, H = {})",
            scenario.samples, scenario.horizon
        ));
    }
    let (neighbours, obstacles) = (proto::NEIGHBOURS, proto::OBSTACLES);
    if scenario.max_neighbours > neighbours || scenario.obstacles.len() > obstacles {
        return Some(format!(
            "the firmware agent takes at most {neighbours} neighbours and {obstacles} obstacles"
        ));
    }
    if scenario.obstacles.iter().any(|o| o.z.is_some()) {
        return Some("the firmware agent takes discs, not cylinders".into());
    }
    if scenario.agents.len() > proto::GUARD + 1 {
        return Some(format!(
            "the firmware agent's replay guard holds {} senders: at most {} agents",
            proto::GUARD,
            proto::GUARD + 1
        ));
    }
    if scenario.radio.auth || scenario.radio.attack.is_some() {
        return Some("the firmware swarm agent sends plain frames (no auth, no attack)".into());
    }
    if scenario.method_on() {
        return Some(
            "the firmware agent runs the method as published: remove plan_dt, approach_radius, \
             avoid_globals, escape_contacts and [interaction] from the scenario"
                .into(),
        );
    }
    None
}

/// One QEMU agent: the process and its UART.
struct FwAgent {
    child: Child,
    stream: TcpStream,
    acc: Box<CobsAccumulator<{ proto::MAX_FRAME }>>,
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
    fn send(&mut self, command: &Command) -> Result<(), String> {
        let mut frame = vec![0u8; proto::MAX_FRAME];
        let n = proto::encode(command, &mut frame)
            .map_err(|e| format!("agent {}: command does not encode: {e}", self.id))?;
        self.stream
            .write_all(&frame[..n])
            .map_err(|e| format!("agent {}: UART write: {e}", self.id))
    }

    /// The next frame from the firmware (unstuffed).
    fn next_frame(&mut self) -> Result<Vec<u8>, String> {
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
                return Ok(f);
            }
        }
    }

    /// Reads the next reply into `f` (its frame); a [`Reply::Error`] is an `Err`.
    fn reply<'f>(&mut self, frame: &'f mut Vec<u8>) -> Result<Reply<'f>, String> {
        *frame = self.next_frame()?;
        match proto::decode::<Reply>(frame) {
            Ok(Reply::Error(why)) => Err(format!("agent {}: firmware error: {why}", self.id)),
            Ok(reply) => Ok(reply),
            Err(e) => Err(format!("agent {}: bad reply: {e}", self.id)),
        }
    }

    /// The [`Reply::Message`]s up to [`Reply::Done`].
    fn outbox(&mut self) -> Result<Vec<Vec<u8>>, String> {
        let mut out = Vec::new();
        let mut frame = Vec::new();
        loop {
            match self.reply(&mut frame)? {
                Reply::Message(m) => out.push(m.to_vec()),
                Reply::Done => return Ok(out),
                r => return Err(format!("agent {}: unexpected reply {r:?}", self.id)),
            }
        }
    }

    /// The [`Reply::Control`] that ends a tick: the control and the frames refused.
    fn control(&mut self) -> Result<([f32; 2], u32), String> {
        let mut frame = Vec::new();
        match self.reply(&mut frame)? {
            Reply::Control { control, rejected } => Ok((control, rejected)),
            r => Err(format!("agent {}: expected a control, got {r:?}", self.id)),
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
        let mut child = process::Command::new(&fw.qemu)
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

/// The exchange after `phase`: every agent's outbox (collected in agent order: the agents
/// compute in parallel) on the air in agent order, the deliveries forwarded in delivery order,
/// then every agent told that the exchange is over and which phase hears it.
fn exchange(
    radio: &mut Radio,
    agents: &mut [FwAgent],
    phase: Phase,
    rounds: u16,
    positions: &[[f64; 3]],
) -> Result<(), String> {
    let outboxes = agents
        .iter_mut()
        .map(FwAgent::outbox)
        .collect::<Result<Vec<_>, _>>()?;
    for (from, frames) in outboxes.iter().enumerate() {
        for f in frames {
            radio.send(from, f, positions);
        }
    }
    for (to, f) in radio.deliver_frames() {
        agents[to].send(&Command::Message(&f))?;
    }
    let heard = phase
        .next(rounds)
        .ok_or("a phase that sends is followed by one that hears")?;
    for a in agents.iter_mut() {
        a.send(&Command::Exchanged { heard })?;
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
        a.send(&Command::Init(init(scenario, options, id as u16)))?;
    }
    for a in agents.iter_mut() {
        a.outbox()?;
    }
    let mut states: Vec<[f32; 3]> = scenario.agents.iter().map(|a| arr(&a.start)).collect();
    let mut metrics = Metrics::new(scenario, &states.iter().map(position).collect::<Vec<_>>());
    let mut radio = Radio::new(scenario.radio, n, options.seed);
    let mut rejects = 0u64;
    let dt = scenario.dt as f32;
    let rounds = scenario
        .admm_rounds
        .get(options.optimizer)
        .min(u16::MAX as usize) as u16;
    for tick in 0..scenario.ticks {
        let positions: Vec<[f64; 3]> = states.iter().map(position).collect();
        for (a, x) in agents.iter_mut().zip(&states) {
            a.send(&Command::Tick { tick, state: *x })?;
        }
        // dss-core's phase order; the agents run the phases, the host moves the bytes.
        let mut phase = Phase::Begin;
        while let Some(next) = phase.next(rounds) {
            phase = next;
            if phase.awaits_exchange() {
                exchange(&mut radio, &mut agents, phase, rounds, &positions)?;
            }
        }
        let mut controls = Vec::with_capacity(n);
        for a in agents.iter_mut() {
            let (control, rejected) = a.control()?;
            controls.push(control);
            rejects += rejected as u64;
        }
        let next: Vec<[f32; 3]> = states
            .iter()
            .zip(&controls)
            .map(|(x, u)| Unicycle.step(x, u, dt))
            .collect();
        let before: Vec<[f64; 3]> = states.iter().map(position).collect();
        let after: Vec<[f64; 3]> = next.iter().map(position).collect();
        let stage: Vec<f32> = next
            .iter()
            .zip(&controls)
            .zip(&scenario.agents)
            .map(|((x, u), a)| paper_cost::<3, 2, 0>(scenario, &a.goal).stage(x, u))
            .collect();
        let stage_f64: Vec<f64> = stage.iter().map(|&c| c as f64).collect();
        metrics.record(scenario, &before, &after, &stage_f64);
        let rows = (0..n)
            .map(|a| AgentTick {
                up: true,
                state: next[a].to_vec(),
                control: controls[a].to_vec(),
                stage_cost: stage[a],
                ..AgentTick::default()
            })
            .collect();
        metrics.record_agents(scenario, rows);
        states = next;
        progress(tick + 1, scenario.ticks);
    }
    quit(&mut agents)?;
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

/// Stops every agent and waits for its QEMU to exit successfully.
fn quit(agents: &mut [FwAgent]) -> Result<(), String> {
    for a in agents.iter_mut() {
        a.send(&Command::Quit)?;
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
    Ok(())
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
        // The firmware agent is configured as the thread swarm's agent is.
        let init = init(&s, &o, 1);
        assert_eq!(
            init.agent_config(),
            crate::swarm::agent_config::<2>(&s, o.optimizer, 1, o.seed)
        );
        assert_eq!(init.obstacles.len(), s.obstacles.len());
    }
}
