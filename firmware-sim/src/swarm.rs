//! The firmware swarm agent (feature `swarm` of the binary): one agent of a swarm whose world
//! and radio are the host (`dss firmware`, dss-host/src/firmware.rs), over the UART.
//!
//! # Protocol
//!
//! Both ways, every UART frame is COBS-stuffed and ends with `0x00`; its first (unstuffed) byte
//! is a tag. Numbers are little-endian; reals are `f32` bits. The host drives, the firmware
//! only answers:
//!
//! | host -> firmware | payload | firmware does | reply |
//! |---|---|---|---|
//! | `I` init | [`SwarmConfig`] (see [`SwarmConfig::parse`]) | builds its agent | `D` |
//! | `T` tick | tick `u32`, true state `3 x f32` | `begin_tick`, `state_message` | `M`..., `D` |
//! | `M` message | an encoded message (postcard + CRC-32) | decode, `receive` | none |
//! | `S` select | | `select_neighbours` | none |
//! | `L` local | round `u16` | `local_update(round, seed)`, one `copy_message` per neighbour | `M`..., `D` |
//! | `G` global | | `global_update`, `global_message` | `M`, `D` |
//! | `U` dual | | `dual_update` | none |
//! | `C` control | | `control` | `R`: `2 x f32`, frames refused since the last `R` (`u32`) |
//! | `Q` quit | | prints its counters, exits 0 | `D` |
//!
//! `M` from the firmware is one outgoing encoded message (the host puts it on its radio model);
//! `E` + text is an error (the firmware then exits 1). Received messages go through a
//! [`ReplayGuard`] of [`SWARM_GUARD`] senders (`Agent::receive_guarded`), as in the host swarm.
//! A refused frame counts like the host swarm counts it: a decode error, a replay guard refusal
//! (replay, duplicate, full table) or an inbox refusal other than `NotForMe` and `Stale`.
//!
//! The agent is [`SwarmAgent`]: `f32`, unicycle, at most [`SWARM_OBSTACLES`] obstacles,
//! [`SWARM_B`] blocks, horizon [`SWARM_H`], [`SWARM_M`] samples; the host's thread swarm uses
//! larger capacities, which do not change results (checked by `dss firmware --compare`).

use crate::Board;
use dss_core::msg::{self, CobsAccumulator, CobsFeed};
use dss_core::{
    AgentConfig, ControlBounds, Encoding, InboxError, Obstacle, ReplayGuard, Shape, SsConfig,
    TrackingCost, Unicycle,
};

/// Obstacle capacity of the swarm agent.
pub const SWARM_OBSTACLES: usize = 4;
/// Blocks: the agent and at most 4 neighbours.
pub const SWARM_B: usize = 5;
/// Horizon capacity.
pub const SWARM_H: usize = 30;
/// Sample capacity.
pub const SWARM_M: usize = 256;
/// Message capacity: H x NX = 90 values.
pub const SWARM_MSG_N: usize = 96;
/// Senders the replay guard holds (about 24 bytes each): the swarm agent hears at most this
/// many agents per tick.
pub const SWARM_GUARD: usize = 16;
/// The swarm agent.
pub type SwarmAgent =
    dss_core::Agent<f32, Unicycle, 3, 2, SWARM_OBSTACLES, SWARM_B, SWARM_H, SWARM_M>;

/// Largest unstuffed frame: tag + encoded message.
const RAW: usize = msg::max_encoded_len(SWARM_MSG_N) + 1;
/// Largest stuffed frame (without the delimiter).
const STUFFED: usize = RAW + RAW / 254 + 2;

/// Reads little-endian fields from a payload.
struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Option<[u8; N]> {
        let (head, rest) = self.0.split_first_chunk::<N>()?;
        self.0 = rest;
        Some(*head)
    }
    fn u8(&mut self) -> Option<u8> {
        self.take::<1>().map(|b| b[0])
    }
    fn u16(&mut self) -> Option<u16> {
        self.take().map(u16::from_le_bytes)
    }
    fn u32(&mut self) -> Option<u32> {
        self.take().map(u32::from_le_bytes)
    }
    fn u64(&mut self) -> Option<u64> {
        self.take().map(u64::from_le_bytes)
    }
    fn f32(&mut self) -> Option<f32> {
        self.take().map(f32::from_le_bytes)
    }
    fn f32s<const N: usize>(&mut self) -> Option<[f32; N]> {
        let mut v = [0.0; N];
        for x in &mut v {
            *x = self.f32()?;
        }
        Some(v)
    }
}

/// What the host's `I` frame sets: everything `dss_host::swarm` sets for an agent.
#[derive(Clone, Debug)]
pub struct SwarmConfig {
    /// The agent's configuration.
    pub agent: AgentConfig<f32, 2>,
    /// Its tracking cost.
    pub cost: TrackingCost<f32, 3, 2, SWARM_OBSTACLES>,
    /// Noise seed of `local_update`.
    pub seed: u64,
    /// Message encoding.
    pub encoding: Encoding,
}

impl SwarmConfig {
    /// Parses the `I` payload: `u16` id, samples, horizon, SS iterations, rounds, max
    /// neighbours; `u8` shape (0 MPPI, 1 CEM, 2 Tsallis), `u8` quantised; `u64` seed; `f32`
    /// dt, rho, mu, neighbour radius, agent radius, safety margin, shape parameters a and b
    /// (MPPI: eta; CEM: elite; Tsallis: q, elite), q[3], qf[3], r[2], u_ref[2], goal[3],
    /// sigma[2], lower[2], upper[2]; `u8` obstacle count, then per obstacle (x, y, radius).
    pub fn parse(payload: &[u8]) -> Option<Self> {
        let mut r = Reader(payload);
        let id = r.u16()?;
        let samples = r.u16()? as usize;
        let horizon = r.u16()? as usize;
        let iterations = r.u16()? as usize;
        let rounds = r.u16()? as usize;
        let max_neighbours = r.u16()? as usize;
        let shape_kind = r.u8()?;
        let quantised = r.u8()? != 0;
        let seed = r.u64()?;
        let [dt, rho, mu, neighbour_radius, agent_radius, safety_margin, a, b] = r.f32s()?;
        let q = r.f32s()?;
        let qf = r.f32s()?;
        let rw = r.f32s()?;
        let u_ref = r.f32s()?;
        let goal = r.f32s()?;
        let sigma = r.f32s()?;
        let lower = r.f32s()?;
        let upper = r.f32s()?;
        let mut ss = SsConfig::new(samples, horizon, iterations, sigma);
        ss.shape = match shape_kind {
            0 => Shape::Mppi { eta: a },
            1 => Shape::CemHard { elite: a },
            2 => Shape::Tsallis { q: a, elite: b },
            _ => return None,
        };
        ss.bounds = Some(ControlBounds { lower, upper });
        let mut agent = AgentConfig::new(id, ss, dt);
        agent.rounds = rounds;
        agent.rho = rho;
        agent.mu = mu;
        agent.neighbour_radius = neighbour_radius;
        agent.agent_radius = agent_radius;
        agent.safety_margin = safety_margin;
        agent.max_neighbours = max_neighbours;
        let mut cost = TrackingCost::new(q, qf, rw, goal);
        cost.u_ref = u_ref;
        cost.agent_radius = agent_radius;
        for _ in 0..r.u8()? {
            let [x, y, radius] = r.f32s()?;
            cost.add_obstacle(Obstacle::Circle {
                center: [x, y],
                radius,
            })
            .ok()?;
        }
        if !r.0.is_empty() {
            return None;
        }
        Some(SwarmConfig {
            agent,
            cost,
            seed,
            encoding: if quantised {
                Encoding::Quantised
            } else {
                Encoding::Plain
            },
        })
    }
}

/// The firmware's end of the link.
struct Io {
    acc: CobsAccumulator<STUFFED>,
    rx: [u8; RAW],
    raw: [u8; RAW],
    tx: [u8; STUFFED + 1],
    chunk: [u8; 64],
    chunk_len: usize,
    chunk_at: usize,
    tx_frames: u32,
    rx_frames: u32,
}

impl Io {
    /// Blocks until the next whole frame; returns its unstuffed length (in `self.rx`).
    fn next<B: Board>(&mut self, board: &mut B) -> usize {
        loop {
            if self.chunk_at == self.chunk_len {
                self.chunk_at = 0;
                self.chunk_len = board.uart_read(&mut self.chunk);
                if self.chunk_len == 0 {
                    board.uart_wait();
                }
                continue;
            }
            let bytes = &self.chunk[self.chunk_at..self.chunk_len];
            let before = bytes.len();
            let (frame, left) = match self.acc.feed(bytes) {
                CobsFeed::Consumed => (None, 0),
                CobsFeed::Frame { frame, remaining } => {
                    let n = frame.len().min(RAW);
                    self.rx[..n].copy_from_slice(&frame[..n]);
                    (Some(n), remaining.len())
                }
                CobsFeed::Error { remaining, .. } => (None, remaining.len()),
            };
            self.chunk_at += before - left;
            if let Some(n) = frame {
                self.rx_frames += 1;
                return n;
            }
        }
    }

    fn send<B: Board>(&mut self, board: &mut B, tag: u8, payload: &[u8]) {
        let n = payload.len().min(RAW - 1);
        self.raw[0] = tag;
        self.raw[1..=n].copy_from_slice(&payload[..n]);
        if let Ok(len) = msg::cobs_stuff(&self.raw[..=n], &mut self.tx) {
            board.uart_write(&self.tx[..len]);
            self.tx_frames += 1;
        }
    }

    fn send_msg<B: Board>(&mut self, board: &mut B, m: &msg::Message<SWARM_MSG_N>) -> bool {
        let mut buf = [0u8; RAW - 1];
        match msg::encode(m, &mut buf) {
            Ok(n) => {
                self.send(board, b'M', &buf[..n]);
                true
            }
            Err(_) => false,
        }
    }
}

/// Runs the swarm agent until the host sends `Q`; returns the exit code. `agent` is the
/// agent's storage (the firmware's `static` [`SwarmAgent::unconfigured`] agent): the init
/// command configures it in place ([`dss_core::Agent::reset`]).
pub fn run_swarm<B: Board>(
    board: &mut B,
    agent: &mut SwarmAgent,
    target: &str,
    machine: &str,
) -> i32 {
    crate::console::say(
        board,
        format_args!(
            "dss firmware {target} on {machine}: swarm agent M<={SWARM_M} H<={SWARM_H} B={SWARM_B} in f32, waiting for the host on the UART\n"
        ),
    );
    let mut io = Io {
        acc: CobsAccumulator::new(),
        rx: [0; RAW],
        raw: [0; RAW],
        tx: [0; STUFFED + 1],
        chunk: [0; 64],
        chunk_len: 0,
        chunk_at: 0,
        tx_frames: 0,
        rx_frames: 0,
    };
    let config = loop {
        let n = io.next(board);
        if n > 0 && io.rx[0] == b'I' {
            match SwarmConfig::parse(&io.rx[1..n]) {
                Some(c) => break c,
                None => {
                    io.send(board, b'E', b"bad init");
                    return 1;
                }
            }
        }
    };
    // In place (see `control_loop` in lib.rs).
    if agent.reset(config.cost.clone(), config.agent).is_err() {
        io.send(board, b'E', b"agent config");
        return 1;
    }
    io.send(board, b'D', &[]);
    let (seed, encoding) = (config.seed, config.encoding);
    let mut guard = ReplayGuard::<SWARM_GUARD>::new();
    let mut rejected = 0u32;
    let mut ticks = 0u32;
    loop {
        let n = io.next(board);
        if n == 0 {
            continue;
        }
        let payload = &io.rx[1..n];
        let mut r = Reader(payload);
        let ok = match io.rx[0] {
            b'T' => {
                let (Some(tick), Some(x)) = (r.u32(), r.f32s::<3>()) else {
                    io.send(board, b'E', b"bad tick");
                    return 1;
                };
                ticks += 1;
                agent.begin_tick(tick, &x).is_ok()
                    && match agent.state_message::<SWARM_MSG_N>(encoding) {
                        Ok(m) => io.send_msg(board, &m),
                        Err(_) => false,
                    }
            }
            b'M' => {
                match msg::decode::<SWARM_MSG_N>(payload) {
                    Ok(m) => match agent.receive_guarded(&m, &mut guard) {
                        Ok(())
                        | Err(InboxError::NotForMe { .. })
                        | Err(InboxError::Stale { .. }) => {}
                        Err(_) => rejected += 1,
                    },
                    Err(_) => rejected += 1,
                }
                continue;
            }
            b'S' => {
                agent.select_neighbours();
                continue;
            }
            b'L' => {
                let Some(round) = r.u16() else {
                    io.send(board, b'E', b"bad local");
                    return 1;
                };
                // A non-finite state was refused by begin_tick, so the solve runs.
                let _ = agent.local_update(round, seed);
                let mut ids = [0u16; SWARM_B];
                let mut count = 0;
                for (slot, id) in ids.iter_mut().zip(agent.neighbours()) {
                    *slot = id;
                    count += 1;
                }
                let mut ok = true;
                for &j in &ids[..count] {
                    match agent.copy_message::<SWARM_MSG_N>(j, encoding) {
                        Ok(Some(m)) => ok &= io.send_msg(board, &m),
                        Ok(None) => {}
                        Err(_) => ok = false,
                    }
                }
                ok
            }
            b'G' => {
                agent.global_update();
                match agent.global_message::<SWARM_MSG_N>(encoding) {
                    Ok(m) => io.send_msg(board, &m),
                    Err(_) => false,
                }
            }
            b'U' => {
                agent.dual_update();
                continue;
            }
            b'C' => {
                let u = agent.control();
                let mut out = [0u8; 12];
                out[..4].copy_from_slice(&u[0].to_le_bytes());
                out[4..8].copy_from_slice(&u[1].to_le_bytes());
                out[8..].copy_from_slice(&rejected.to_le_bytes());
                rejected = 0;
                io.send(board, b'R', &out);
                continue;
            }
            b'Q' => {
                io.send(board, b'D', &[]);
                crate::console::say(
                    board,
                    format_args!(
                        "swarm agent {}: ticks={ticks} rx-frames={} tx-frames={}\ndone\n",
                        agent.id(),
                        io.rx_frames,
                        io.tx_frames
                    ),
                );
                return 0;
            }
            _ => {
                io.send(board, b'E', b"unknown command");
                return 1;
            }
        };
        if ok {
            io.send(board, b'D', &[]);
        } else {
            io.send(board, b'E', b"phase failed");
            return 1;
        }
    }
}
