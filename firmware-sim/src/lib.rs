#![no_std]
#![deny(unsafe_code)]
//! The agent core as microcontroller firmware.
//!
//! This crate holds what the firmware does, independent of the board: the reference problem (a
//! fixed, seeded single-agent MPC solve whose plan must be bit-identical on every target and on
//! the host), and the distributed agent's control loop ([`run`]): read the state, one ADMM tick
//! (discovery, neighbour selection, rounds of local/global/dual updates), every message
//! COBS-framed onto the UART, every UART byte fed through a [`CobsAccumulator`] into
//! [`Agent::receive`](dss_core::Agent), the control applied with the dynamics, one line printed
//! per tick. The board (console, UART, instruction counter, stack paint) is the [`Board`]
//! trait; the drivers live in the binary (`src/main.rs`), one per QEMU machine.
//!
//! Two builds: the default one runs the reference solve and a [`ReferenceAgent`] (M = 64,
//! H = 20, up to K = 4 neighbours); feature `paper-size` runs a [`PaperAgent`] (M = 1024,
//! H = 30, K = 8) for the footprint and cost figures. Both end with a tick against K phantom
//! neighbours, whose messages enter through the same receive path as UART bytes, so that the
//! measured tick optimises B = K + 1 blocks. The agent is the caller's: [`run`] configures it
//! in place ([`configure_agent`], [`Agent::reset`](dss_core::Agent::reset)), so that the
//! firmware keeps it in a `static` (`.bss`), never built or moved on the stack.
//!
//! # Number type
//!
//! Everything here (reference solve, agent, its dynamics and cost, the executed state) is
//! generic over [`FwScalar`]: `f32` or [`Fix32`] (Q16.16, saturating, integer-only; see
//! `dss_core::fixed`). A firmware binary runs one of them, [`FirmwareScalar`], chosen per
//! target by `build.rs`, which sets `cfg(fw_scalar = "f32" | "fix32")`:
//!
//! | target | default | feature `float` | feature `fixed-point` |
//! |---|---|---|---|
//! | Cortex-M0 (`thumbv6m-none-eabi`, no FPU) | `Fix32` | `f32` (soft-float) | `Fix32` |
//! | Cortex-M4F (`thumbv7em-none-eabihf`), RISC-V (`riscv32imac`) | `f32` | `f32` | `Fix32` |
//!
//! (The two features exclude each other.) The host binary is built without either and runs
//! both types by argument (`firmware-sim [plan] [f32|fix32]`, `firmware-sim firmware
//! [f32|fix32]`), so that `scripts/firmware.sh` can check each target's plan, ticks and UART
//! bytes bit for bit against the host run in the same number type: `f32` by IEEE-754
//! arithmetic (soft-float on the M0 included), `Fix32` by integer arithmetic. The wire carries
//! `f32` in both cases (`dss_core::wire`: `to_f64() as f32` out, `from_f64` in, both exact
//! conversions). The M0's `float` build exists to measure soft-float `f32` against `Fix32` on
//! the same problem (`scripts/firmware.sh` runs both and prints the ratio).

pub mod swarm;

use core::fmt::{self, Write};
use dss_core::msg::{self, Body, CobsAccumulator, CobsFeed, Header, Message, Values};
pub use dss_core::Fix32;
use dss_core::{
    ControlBounds, Dynamics, Encoding, NoiseKey, Obstacle, Scalar, Shape, SingleAgent, Solver,
    SsConfig, TrackingCost, Unicycle,
};

/// A number type the firmware runs in: what the firmware prints of it, besides [`Scalar`].
pub trait FwScalar: Scalar {
    /// Name printed in the banner and the measurements.
    const NAME: &'static str;
    /// The value's 4 bytes, little-endian (f32: IEEE-754 bits; [`Fix32`]: the raw Q16.16
    /// integer): what [`write_plan_hex`] prints.
    fn le_bytes(self) -> [u8; 4];
    /// The value as sent on the wire (`f32`, as `dss_core::wire` converts it).
    fn to_f32(self) -> f32;
    /// The value times 1e4, rounded half away from zero; `None` if not finite.
    fn ten_thousandths(self) -> Option<i64>;
}

impl FwScalar for f32 {
    const NAME: &'static str = "f32";
    fn le_bytes(self) -> [u8; 4] {
        self.to_le_bytes()
    }
    fn to_f32(self) -> f32 {
        self
    }
    fn ten_thousandths(self) -> Option<i64> {
        if !self.is_finite() {
            return None;
        }
        // The f32 product, as the firmware always printed it.
        let scaled = self * 10000.0;
        Some(if scaled >= 0.0 {
            (scaled + 0.5) as i64
        } else {
            (scaled - 0.5) as i64
        })
    }
}

impl FwScalar for Fix32 {
    const NAME: &'static str = "Fix32";
    fn le_bytes(self) -> [u8; 4] {
        self.to_bits().to_le_bytes()
    }
    fn to_f32(self) -> f32 {
        self.to_f64() as f32
    }
    fn ten_thousandths(self) -> Option<i64> {
        // Exact: bits * 1e4 / 2^16, in integers.
        let n = self.to_bits() as i64 * 10000;
        let half = 1i64 << (Fix32::FRAC_BITS - 1);
        Some(if n >= 0 {
            (n + half) >> Fix32::FRAC_BITS
        } else {
            -((half - n) >> Fix32::FRAC_BITS)
        })
    }
}

/// The number type of this firmware build (see the crate docs): [`Fix32`] on the Cortex-M0,
/// or anywhere with feature `fixed-point`.
#[cfg(fw_scalar = "fix32")]
pub type FirmwareScalar = Fix32;
/// The number type of this firmware build (see the crate docs): `f32` on the Cortex-M4F, on
/// RISC-V, on the host, and on the Cortex-M0 with feature `float`.
#[cfg(not(fw_scalar = "fix32"))]
pub type FirmwareScalar = f32;

/// A configuration constant in `S` (rounded to nearest; for `f32` the same bits as the literal).
fn c<S: Scalar>(v: f64) -> S {
    S::from_f64(v)
}

/// Horizon of the reference problem (the paper's T_MPC).
pub const HORIZON: usize = 30;
/// Samples of the reference problem (the paper's M).
pub const SAMPLES: usize = 1024;

/// The reference problem's solver type: unicycle controls, one block.
pub type ReferenceSolver<S> = Solver<S, 2, 1, HORIZON, SAMPLES>;

/// The paper's unicycle tracking cost towards (3, 0), without obstacles.
fn unicycle_cost<S: Scalar>() -> TrackingCost<S, 3, 2, 1> {
    TrackingCost::new(
        [c(0.8), c(0.8), c(0.0)],
        [c(10.0), c(10.0), c(0.0)],
        [c(0.1), c(0.05)],
        [c(3.0), c(0.0), c(0.0)],
    )
}

/// Solves the reference problem (a unicycle at the origin, goal (3, 0), a disc obstacle at
/// (1.5, 0.05) of radius 0.4, paper weights, Tsallis, 2 SS iterations, seed 7) into `solver`'s
/// plan. Deterministic: the same bits on every target (per number type).
pub fn solve_reference<S: Scalar>(
    solver: &mut ReferenceSolver<S>,
) -> Result<(), dss_core::SolveError> {
    let mut cost = unicycle_cost::<S>();
    cost.agent_radius = c(0.1);
    // Capacity 1 holds the one obstacle.
    let _ = cost.add_obstacle(Obstacle::Circle {
        center: [c(1.5), c(0.05)],
        radius: c(0.4),
    });
    let problem = SingleAgent {
        dynamics: &Unicycle,
        cost: &cost,
        dt: c(0.02),
        x0: [S::ZERO; 3],
    };
    solver.reset([S::ZERO; 2]);
    solver.solve(&problem, NoiseKey::new(7)).map(|_| ())
}

/// The reference solver's configuration.
pub fn reference_config<S: Scalar>() -> SsConfig<S, 2> {
    let mut config = SsConfig::new(SAMPLES, HORIZON, 2, [c(0.8), c(0.8)]);
    config.shape = Shape::tsallis_default();
    config
}

/// Appends the plan's bytes ([`FwScalar::le_bytes`], lower-case hex) to `out`: the line the
/// host binary prints and the firmware prints after `plan `.
pub fn write_plan_hex<W: Write, S: FwScalar>(out: &mut W, plan: &[[S; 2]]) -> fmt::Result {
    for u in plan {
        for v in u {
            for b in v.le_bytes() {
                write!(out, "{b:02x}")?;
            }
        }
    }
    Ok(())
}

/// Message capacity of the reference agent: its largest block is H x NX = 60 values.
pub const AGENT_MSG_CAPACITY: usize = 64;
/// Message capacity of the paper-size agent: H x NX = 90 values.
pub const PAPER_MSG_CAPACITY: usize = 96;

/// The firmware agent: a unicycle with one obstacle slot, at most 4 neighbours, H = 20, M = 64.
pub type ReferenceAgent<S> = dss_core::Agent<S, Unicycle, 3, 2, 1, 5, 20, 64>;
/// The paper-size agent: a unicycle with one obstacle slot, at most 8 neighbours, H = 30,
/// M = 1024.
pub type PaperAgent<S> = dss_core::Agent<S, Unicycle, 3, 2, 1, 9, 30, 1024>;

/// ADMM rounds per tick of the firmware agents.
pub const ROUNDS: usize = 1;
/// SS iterations per ADMM round of the firmware agents.
pub const SS_ITERATIONS: usize = 2;
/// Control period in seconds (converted with [`Scalar::from_f64`]).
pub const DT: f32 = 0.02;
/// Seed of the agents' noise streams.
pub const AGENT_SEED: u64 = 7;

/// The firmware agents' configuration (id 1): [`ROUNDS`] ADMM round of [`SS_ITERATIONS`] SS
/// iterations per tick, Tsallis, M samples and horizon H, v in [-1.5, 1.5] m/s and omega in
/// [-3, 3] rad/s.
pub fn unicycle_config<S: Scalar, const H: usize, const M: usize>() -> dss_core::AgentConfig<S, 2> {
    let mut ss = SsConfig::new(M, H, SS_ITERATIONS, [c(0.8), c(0.8)]);
    ss.shape = Shape::tsallis_default();
    ss.bounds = Some(ControlBounds::symmetric([c(1.5), c(3.0)]));
    let mut config = dss_core::AgentConfig::new(1, ss, c(DT as f64));
    config.rounds = ROUNDS;
    config
}

/// Configures (or reboots) a firmware agent in place ([`dss_core::Agent::reset`]): id 1 at the
/// origin heading for (3, 0), the paper's unicycle weights, [`unicycle_config`]. The agent
/// itself is never built on the stack: the firmware keeps an
/// [`Agent::unconfigured`](dss_core::Agent::unconfigured) one in a `static`.
pub fn configure_agent<S: Scalar, const B: usize, const H: usize, const M: usize>(
    agent: &mut dss_core::Agent<S, Unicycle, 3, 2, 1, B, H, M>,
) -> Result<(), dss_core::ConfigError> {
    agent.reset(unicycle_cost(), unicycle_config::<S, H, M>())
}

/// The agent of this build: [`ReferenceAgent`], or [`PaperAgent`] with feature `paper-size`.
#[cfg(not(feature = "paper-size"))]
pub mod variant {
    /// Name printed in the banner.
    pub const NAME: &str = "reference";
    /// Samples.
    pub const M: usize = 64;
    /// Horizon.
    pub const H: usize = 20;
    /// Blocks: the agent and its K = B - 1 neighbours at most.
    pub const B: usize = 5;
    /// Message capacity (values per block).
    pub const MSG_N: usize = super::AGENT_MSG_CAPACITY;
    /// Ticks run alone before the tick with phantom neighbours.
    pub const LONE_TICKS: u32 = 5;
    /// The agent of this build.
    pub type FirmwareAgent<S> = super::ReferenceAgent<S>;
}

/// The agent of this build: [`ReferenceAgent`], or [`PaperAgent`] with feature `paper-size`.
#[cfg(feature = "paper-size")]
pub mod variant {
    /// Name printed in the banner.
    pub const NAME: &str = "paper-size";
    /// Samples.
    pub const M: usize = 1024;
    /// Horizon.
    pub const H: usize = 30;
    /// Blocks: the agent and its K = B - 1 neighbours at most.
    pub const B: usize = 9;
    /// Message capacity (values per block).
    pub const MSG_N: usize = super::PAPER_MSG_CAPACITY;
    /// Ticks run alone before the tick with phantom neighbours.
    pub const LONE_TICKS: u32 = 2;
    /// The agent of this build.
    pub type FirmwareAgent<S> = super::PaperAgent<S>;
}

pub use variant::FirmwareAgent;
use variant::MSG_N;

/// Neighbours of the measured tick: K = B - 1 phantom agents.
pub const PHANTOMS: usize = variant::B - 1;
/// Bytes of the largest COBS frame of this build (delimiter included).
pub const FRAME_CAP: usize = msg::max_encoded_cobs_len(MSG_N);

/// What the firmware needs from its board.
pub trait Board {
    /// Writes text to the console (semihosting on the targets, stdout on the host).
    fn print(&mut self, text: &str);
    /// Writes bytes to the radio link's UART (blocking).
    fn uart_write(&mut self, bytes: &[u8]);
    /// Reads the bytes the UART has received, without waiting; returns how many.
    fn uart_read(&mut self, buf: &mut [u8]) -> usize;
    /// Waits (sleeping if the board can) until the UART may have received a byte; returns at
    /// once if it holds one. May return early. Default: returns at once (the caller polls).
    fn uart_wait(&mut self) {}
    /// Instructions executed so far (under QEMU `-icount shift=0`, virtual time in ns is the
    /// instruction count), or `None` without a counter.
    fn instructions(&mut self) -> Option<u64>;
    /// Deepest stack use in bytes since the stack was last painted (at reset, or by
    /// [`Board::repaint_stack`]), found by scanning for the paint; `None` if unknown.
    fn stack_high_water(&mut self) -> Option<usize>;
    /// Paints the free stack again (below the current stack pointer), so that the next
    /// [`Board::stack_high_water`] measures the phase that follows.
    fn repaint_stack(&mut self) {}
}

/// The deepest stack use over the phases measured so far.
struct StackPeak(Option<usize>);

impl StackPeak {
    /// Prints phase `name`'s stack high-water mark, keeps the peak, repaints for the next phase.
    fn phase<B: Board>(&mut self, board: &mut B, name: &str) {
        if let Some(bytes) = board.stack_high_water() {
            say(
                board,
                format_args!("measure stack-high-water-{name} {bytes}\n"),
            );
            self.0 = Some(self.0.map_or(bytes, |p| p.max(bytes)));
            board.repaint_stack();
        }
    }
}

/// Formats into a small buffer and hands it to [`Board::print`] in chunks.
struct Console<'a, B: Board> {
    board: &'a mut B,
    buf: [u8; 96],
    len: usize,
}

impl<'a, B: Board> Console<'a, B> {
    fn new(board: &'a mut B) -> Self {
        Console {
            board,
            buf: [0; 96],
            len: 0,
        }
    }

    fn flush(&mut self) {
        // Only whole UTF-8 strings are ever copied in, and only ASCII is printed.
        if let Ok(s) = core::str::from_utf8(&self.buf[..self.len]) {
            self.board.print(s);
        }
        self.len = 0;
    }
}

impl<B: Board> Write for Console<'_, B> {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for chunk in s.as_bytes().chunks(self.buf.len()) {
            if self.len + chunk.len() > self.buf.len() {
                self.flush();
            }
            self.buf[self.len..self.len + chunk.len()].copy_from_slice(chunk);
            self.len += chunk.len();
        }
        Ok(())
    }
}

fn say<B: Board>(board: &mut B, args: fmt::Arguments) {
    let mut console = Console::new(board);
    let _ = console.write_fmt(args);
    console.flush();
}

/// A value printed with 4 fixed decimals ([`FwScalar::ten_thousandths`]), without `core`'s
/// float formatting: the same text on every target, and small.
pub struct Fixed<S>(pub S);

impl<S: FwScalar> fmt::Display for Fixed<S> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let Some(r) = self.0.ten_thousandths() else {
            return f.write_str("nan");
        };
        let sign = if r < 0 { "-" } else { "" };
        let a = r.unsigned_abs();
        write!(f, "{sign}{}.{:04}", a / 10000, a % 10000)
    }
}

/// Counts instructions over the parts of a tick that the agent does (not the phantoms).
#[derive(Default)]
struct Meter {
    total: u64,
    since: Option<u64>,
}

impl Meter {
    fn start<B: Board>(&mut self, board: &mut B) {
        self.since = board.instructions();
    }

    fn stop<B: Board>(&mut self, board: &mut B) {
        if let (Some(a), Some(b)) = (self.since.take(), board.instructions()) {
            self.total += b.wrapping_sub(a);
        }
    }
}

/// The agent's side of the byte link: COBS frames out, a [`CobsAccumulator`] in.
pub struct Link {
    acc: CobsAccumulator<FRAME_CAP>,
    tx: [u8; FRAME_CAP],
    /// Bytes written to the UART.
    pub tx_bytes: u32,
    /// Frames written to the UART.
    pub tx_frames: u32,
    /// Frames received and accepted by the agent.
    pub rx_frames: u32,
    /// Frames received and refused (bad COBS, CRC, decoding, or the agent's inbox checks).
    pub rx_rejected: u32,
}

impl Default for Link {
    fn default() -> Self {
        Self::new()
    }
}

impl Link {
    /// An idle link.
    pub const fn new() -> Self {
        Link {
            acc: CobsAccumulator::new(),
            tx: [0; FRAME_CAP],
            tx_bytes: 0,
            tx_frames: 0,
            rx_frames: 0,
            rx_rejected: 0,
        }
    }

    /// Encodes `msg` (postcard, CRC, COBS, delimiter) and writes it to the UART.
    pub fn send<B: Board>(&mut self, board: &mut B, msg: &Message<MSG_N>) -> Result<(), Failure> {
        let n = msg::encode_cobs(msg, &mut self.tx).map_err(|_| Failure("encode"))?;
        board.uart_write(&self.tx[..n]);
        self.tx_bytes += n as u32;
        self.tx_frames += 1;
        Ok(())
    }

    /// Drains the UART into the accumulator and the agent.
    pub fn poll<S: Scalar, B: Board>(&mut self, board: &mut B, agent: &mut FirmwareAgent<S>) {
        let mut buf = [0u8; 32];
        loop {
            let n = board.uart_read(&mut buf);
            if n == 0 {
                break;
            }
            self.feed(agent, &buf[..n]);
        }
    }

    /// Feeds received bytes: each complete frame is decoded and handed to the agent.
    pub fn feed<S: Scalar>(&mut self, agent: &mut FirmwareAgent<S>, mut bytes: &[u8]) {
        loop {
            match self.acc.feed(bytes) {
                CobsFeed::Consumed => return,
                CobsFeed::Frame { frame, remaining } => {
                    match msg::decode::<MSG_N>(frame) {
                        Ok(m) if agent.receive(&m).is_ok() => self.rx_frames += 1,
                        _ => self.rx_rejected += 1,
                    }
                    bytes = remaining;
                }
                CobsFeed::Error { remaining, .. } => {
                    self.rx_rejected += 1;
                    bytes = remaining;
                }
            }
        }
    }
}

/// Why the firmware stopped early.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Failure(pub &'static str);

/// Phantom neighbour `k` (id `k + 2`): where it stands relative to the agent. All within the
/// 2 m neighbour radius, so the measured tick has K = B - 1 neighbours.
const PHANTOM_OFFSETS: [[f32; 2]; 8] = [
    [1.0, 0.5],
    [1.0, -0.5],
    [-0.8, 0.6],
    [-0.8, -0.6],
    [0.3, 1.2],
    [0.3, -1.2],
    [1.6, 0.0],
    [-1.5, 0.0],
];

/// The messages the phantom neighbours send, built and COBS-encoded outside the measured
/// part of the tick, then fed to the agent through [`Link::feed`] like UART bytes.
struct Phantoms {
    states: [[f32; 3]; PHANTOMS],
    frame: [u8; FRAME_CAP],
    seq: u32,
}

impl Phantoms {
    fn around<S: FwScalar>(x: &[S; 3]) -> Self {
        let mut states = [[0.0; 3]; PHANTOMS];
        for (s, o) in states.iter_mut().zip(PHANTOM_OFFSETS.iter()) {
            *s = [x[0].to_f32() + o[0], x[1].to_f32() + o[1], 0.0];
        }
        Phantoms {
            states,
            frame: [0; FRAME_CAP],
            seq: 0,
        }
    }

    fn id(k: usize) -> u16 {
        k as u16 + 2
    }

    /// Encodes phantom `k`'s message into `self.frame`; returns its length.
    fn encode(&mut self, k: usize, tick: u32, round: u16, body: Body<MSG_N>) -> usize {
        self.seq += 1;
        let m = Message {
            header: Header::new(Self::id(k), tick, round, self.seq),
            body,
        };
        msg::encode_cobs(&m, &mut self.frame).unwrap_or(0)
    }

    fn state(&mut self, k: usize, tick: u32) -> usize {
        let state = Values::plain(&self.states[k]).unwrap_or(Values::Plain(Default::default()));
        self.encode(k, tick, 0, Body::State { state })
    }

    /// Phantom `k`'s copy of the agent: it agrees with the agent's current plan.
    fn copy<S: FwScalar>(&mut self, k: usize, agent: &FirmwareAgent<S>, round: u16) -> usize {
        let x0 = wire_values(agent.state());
        let controls = wire_values(agent.plan().as_flattened());
        let body = Body::Copy {
            subject: agent.id(),
            x0,
            controls,
        };
        self.encode(k, agent.tick(), round, body)
    }

    /// Phantom `k`'s global: it stays where it is.
    fn global<S: Scalar>(&mut self, k: usize, agent: &FirmwareAgent<S>, round: u16) -> usize {
        let mut states = heapless_plain();
        let mut controls = heapless_plain();
        let horizon = agent.config().ss.horizon;
        if let (Values::Plain(s), Values::Plain(c)) = (&mut states, &mut controls) {
            for _ in 0..horizon {
                let _ = s.extend_from_slice(&self.states[k]);
                let _ = c.extend_from_slice(&[0.0, 0.0]);
            }
        }
        self.encode(k, agent.tick(), round, Body::Global { states, controls })
    }
}

fn heapless_plain() -> Values<MSG_N> {
    Values::Plain(Default::default())
}

/// `values` as plain wire values ([`FwScalar::to_f32`]); empty if they do not fit.
fn wire_values<S: FwScalar>(values: &[S]) -> Values<MSG_N> {
    let mut out = heapless_plain();
    if let Values::Plain(v) = &mut out {
        for x in values {
            if v.push(x.to_f32()).is_err() {
                v.clear();
                break;
            }
        }
    }
    out
}

/// What one tick did.
struct TickReport<S> {
    control: [S; 2],
    neighbours: usize,
    /// Instructions of the whole tick (the agent's part), of its rounds, and of the SS
    /// (local updates) inside them.
    tick: u64,
    rounds: u64,
    local: u64,
}

/// One distributed control tick from state `x`: discovery, [`ROUNDS`] ADMM rounds, every
/// message onto the UART and every received byte into the agent. With `phantoms`, their
/// messages arrive at each phase.
fn control_tick<S: FwScalar, B: Board>(
    board: &mut B,
    agent: &mut FirmwareAgent<S>,
    link: &mut Link,
    tick: u32,
    x: &[S; 3],
    mut phantoms: Option<&mut Phantoms>,
) -> Result<TickReport<S>, Failure> {
    let (mut whole, mut rounds, mut local) = (Meter::default(), Meter::default(), Meter::default());
    whole.start(board);
    agent
        .begin_tick(tick, x)
        .map_err(|_| Failure("begin_tick"))?;
    let m = agent
        .state_message(Encoding::Plain)
        .map_err(|_| Failure("state_message"))?;
    link.send(board, &m)?;
    link.poll(board, agent);
    if let Some(p) = phantoms.as_deref_mut() {
        for k in 0..PHANTOMS {
            whole.stop(board);
            let n = p.state(k, tick);
            whole.start(board);
            link.feed(agent, &p.frame[..n]);
        }
    }
    agent.select_neighbours();
    let mut ids = [0u16; variant::B];
    let mut count = 0;
    for (slot, id) in ids.iter_mut().zip(agent.neighbours()) {
        *slot = id;
        count += 1;
    }
    for round in 0..agent.config().rounds as u16 {
        rounds.start(board);
        local.start(board);
        agent
            .local_update(round, AGENT_SEED)
            .map_err(|_| Failure("local_update"))?;
        local.stop(board);
        for &j in &ids[..count] {
            let m = agent
                .copy_message(j, Encoding::Plain)
                .map_err(|_| Failure("copy_message"))?;
            if let Some(m) = m {
                link.send(board, &m)?;
            }
        }
        link.poll(board, agent);
        if let Some(p) = phantoms.as_deref_mut() {
            for k in 0..PHANTOMS {
                whole.stop(board);
                rounds.stop(board);
                let n = p.copy(k, agent, round);
                whole.start(board);
                rounds.start(board);
                link.feed(agent, &p.frame[..n]);
            }
        }
        agent.global_update();
        let m = agent
            .global_message(Encoding::Plain)
            .map_err(|_| Failure("global_message"))?;
        link.send(board, &m)?;
        link.poll(board, agent);
        if let Some(p) = phantoms.as_deref_mut() {
            for k in 0..PHANTOMS {
                whole.stop(board);
                rounds.stop(board);
                let n = p.global(k, agent, round);
                whole.start(board);
                rounds.start(board);
                link.feed(agent, &p.frame[..n]);
            }
        }
        agent.dual_update();
        rounds.stop(board);
    }
    let control = agent.control();
    whole.stop(board);
    Ok(TickReport {
        control,
        neighbours: count,
        tick: whole.total,
        rounds: rounds.total,
        local: local.total,
    })
}

/// The reference solve: prints `plan <hex>`.
#[cfg(not(feature = "paper-size"))]
#[inline(never)]
fn reference_solve<S: FwScalar, B: Board>(board: &mut B) -> Result<(), Failure> {
    // Built once, where it is used (10.8 KB), and configured in place.
    let mut solver = ReferenceSolver::<S>::unconfigured();
    solver
        .configure(reference_config())
        .map_err(|_| Failure("config"))?;
    let solver = &mut solver;
    let mut meter = Meter::default();
    meter.start(board);
    solve_reference(solver).map_err(|_| Failure("solve"))?;
    meter.stop(board);
    let mut console = Console::new(board);
    let _ = console.write_str("plan ");
    let _ = write_plan_hex(&mut console, solver.plan(0));
    let _ = console.write_str("\n");
    console.flush();
    if board.instructions().is_some() {
        say(
            board,
            format_args!(
                "measure reference-solve instructions {} (M={SAMPLES} H={HORIZON}, 2 SS iterations, {})\n",
                meter.total,
                S::NAME,
            ),
        );
    }
    Ok(())
}

/// The control loop: configures `agent` in place, runs [`variant::LONE_TICKS`] ticks alone,
/// then one with [`PHANTOMS`] phantom neighbours.
#[inline(never)]
fn control_loop<S: FwScalar, B: Board>(
    board: &mut B,
    agent: &mut FirmwareAgent<S>,
    peak: &mut StackPeak,
) -> Result<(), Failure> {
    // In place: the agent (33 KiB at paper size) lives in the caller's storage (a `static` in
    // the firmware) and never passes through the stack.
    configure_agent(agent).map_err(|_| Failure("agent config"))?;
    peak.phase(board, "agent-setup");
    let mut link = Link::new();
    let mut x = [S::ZERO; 3];
    let dt = c(DT as f64);
    let counted = board.instructions().is_some();
    for tick in 0..=variant::LONE_TICKS {
        let mut phantoms = (tick == variant::LONE_TICKS).then(|| Phantoms::around(&x));
        let r = control_tick(board, agent, &mut link, tick, &x, phantoms.as_mut())?;
        x = Unicycle.step(&x, &r.control, dt);
        say(
            board,
            format_args!(
                "tick {tick} neighbours={} v={} omega={} x={} y={} theta={}\n",
                r.neighbours,
                Fixed(r.control[0]),
                Fixed(r.control[1]),
                Fixed(x[0]),
                Fixed(x[1]),
                Fixed(x[2]),
            ),
        );
        if counted {
            say(
                board,
                format_args!(
                    "measure tick {tick} neighbours {} instructions {} rounds {} ss {} (per round {}, per SS iteration {}, {})\n",
                    r.neighbours,
                    r.tick,
                    r.rounds,
                    r.local,
                    r.rounds / ROUNDS as u64,
                    r.local / (ROUNDS * SS_ITERATIONS) as u64,
                    S::NAME,
                ),
            );
        }
    }
    say(
        board,
        format_args!(
            "uart tx-frames={} tx-bytes={} rx-frames={} rx-rejected={}\n",
            link.tx_frames, link.tx_bytes, link.rx_frames, link.rx_rejected
        ),
    );
    peak.phase(board, "agent-loop");
    Ok(())
}

/// The whole firmware program in number type `S` (a firmware binary passes
/// [`FirmwareScalar`]) with `agent` as the agent's storage (the firmware passes its `static`
/// [`Agent::unconfigured`](dss_core::Agent::unconfigured) agent; whatever it holds, it is
/// reset first); returns the exit code (0: every step succeeded).
///
/// Output, one line each: a banner; `plan <hex>` (default build); `tick N ...` per control tick
/// (fixed decimals); the UART counters; `done`. Lines starting `measure ` are measurements
/// (instructions, stack per phase and at its peak) that depend on the compiler and QEMU, not on
/// the algorithm; they are printed only when the board can measure them.
pub fn run<S: FwScalar, B: Board>(
    board: &mut B,
    agent: &mut FirmwareAgent<S>,
    target: &str,
    machine: &str,
) -> i32 {
    say(
        board,
        format_args!(
            "dss firmware {target} on {machine}: {} agent M={} H={} B={} in {}, {ROUNDS} round x {SS_ITERATIONS} SS iterations per tick\n",
            variant::NAME,
            variant::M,
            variant::H,
            variant::B,
            S::NAME,
        ),
    );
    let mut peak = StackPeak(None);
    #[cfg(not(feature = "paper-size"))]
    {
        if let Err(Failure(what)) = reference_solve::<S, B>(board) {
            say(board, format_args!("error {what}\n"));
            return 1;
        }
        peak.phase(board, "reference-solve");
    }
    if let Err(Failure(what)) = control_loop::<S, B>(board, agent, &mut peak) {
        say(board, format_args!("error {what}\n"));
        return 1;
    }
    if let Some(bytes) = peak.0 {
        say(board, format_args!("measure stack-high-water {bytes}\n"));
    }
    say(board, format_args!("done\n"));
    0
}
