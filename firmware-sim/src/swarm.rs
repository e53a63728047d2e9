//! The firmware swarm agent (feature `swarm` of the binary): one agent of a swarm whose world
//! and radio are the host (`dss firmware`, dss-host/src/firmware.rs), over the UART in the
//! protocol of the `firmware-proto` crate (its docs have the table).
//!
//! The host sends [`Command::Tick`] with the true state; the agent runs the tick on dss-core's
//! [`TickDriver`] over a [`HostLink`]: every message it sends is a [`Reply::Message`], every
//! phase that sends ends with [`Reply::Done`], and every phase that hears drains the host's
//! [`Command::Message`] frames (the radio's deliveries) until [`Command::Exchanged`] names that
//! phase. At the end of the tick it replies [`Reply::Control`]. So it makes the same calls in
//! the same order as an agent of the host's thread swarm, and with the same seed the
//! trajectories are the same bits (`dss firmware --compare`).
//!
//! Received messages go through a [`ReplayGuard`] of [`GUARD`] senders
//! (`Agent::receive_guarded`), as in the host swarm. A refused frame counts like the host swarm
//! counts it: a decode error, a replay guard refusal (replay, duplicate, full table) or an inbox
//! refusal other than `NotForMe` and `Stale`.
//!
//! The agent is [`SwarmAgent`] (`firmware_proto`'s capacities); the host's thread swarm uses
//! larger capacities, which do not change results.

use crate::Board;
use dss_core::msg::{self, CobsAccumulator, CobsFeed};
use dss_core::{Encoding, Inbox, InboxError, Link, Phase, ReplayGuard, TickDriver};
use firmware_proto::{self as proto, Command, Reply, GUARD, MAX_FRAME, MAX_MESSAGE, MSG_N};
pub use firmware_proto::{SwarmAgent, BLOCKS, HORIZON, SAMPLES};

/// The firmware's receiving end of the UART: the stream split into frames.
struct Rx {
    acc: CobsAccumulator<MAX_FRAME>,
    /// The last frame, unstuffed.
    frame: [u8; MAX_FRAME],
    chunk: [u8; 64],
    chunk_len: usize,
    chunk_at: usize,
    frames: u32,
}

impl Rx {
    /// Blocks until the next whole, non-empty frame; returns its unstuffed length (in
    /// `self.frame`).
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
                    let n = frame.len().min(MAX_FRAME);
                    self.frame[..n].copy_from_slice(&frame[..n]);
                    (Some(n), remaining.len())
                }
                CobsFeed::Error { remaining, .. } => (None, remaining.len()),
            };
            self.chunk_at += before - left;
            if let Some(n) = frame {
                self.frames += 1;
                if n > 0 {
                    return n;
                }
            }
        }
    }

    /// The next command (blocking); `Err` if its frame does not decode.
    fn command<B: Board>(&mut self, board: &mut B) -> Result<Command<'_>, &'static str> {
        let n = self.next(board);
        proto::decode(&self.frame[..n]).map_err(|_| "bad command")
    }
}

/// The firmware's sending end of the UART.
struct Tx {
    buf: [u8; MAX_FRAME],
    frames: u32,
}

impl Tx {
    fn reply<B: Board>(&mut self, board: &mut B, reply: &Reply) {
        if let Ok(n) = proto::encode(reply, &mut self.buf) {
            board.uart_write(&self.buf[..n]);
            self.frames += 1;
        }
    }
}

/// The agent's side of the received messages: through the replay guard into the agent,
/// counting the refusals.
struct Hearing {
    guard: ReplayGuard<GUARD>,
    rejected: u32,
}

impl Hearing {
    fn hear<I: Inbox>(&mut self, agent: &mut I, frame: &[u8]) {
        let refused = match msg::decode::<MSG_N>(frame) {
            Ok(m) => !matches!(
                agent.receive_guarded(&m, &mut self.guard),
                Ok(()) | Err(InboxError::NotForMe { .. }) | Err(InboxError::Stale { .. })
            ),
            Err(_) => true,
        };
        if refused {
            self.rejected += 1;
        }
    }
}

/// The agent's [`Link`] to the host for one tick (see the [module docs](self)).
pub struct HostLink<'a, B: Board> {
    board: &'a mut B,
    rx: &'a mut Rx,
    tx: &'a mut Tx,
    hearing: &'a mut Hearing,
    encoding: Encoding,
    /// The phase running.
    phase: Phase,
}

impl<B: Board> Link<MSG_N> for HostLink<'_, B> {
    type Error = &'static str;

    fn encoding(&self) -> Encoding {
        self.encoding
    }

    fn send(&mut self, m: &msg::Message<MSG_N>) -> Result<(), &'static str> {
        let mut frame = [0u8; MAX_MESSAGE];
        let n = msg::encode(m, &mut frame).map_err(|_| "encode")?;
        self.tx.reply(self.board, &Reply::Message(&frame[..n]));
        Ok(())
    }

    fn drain<I: Inbox>(&mut self, agent: &mut I) -> Result<(), &'static str> {
        loop {
            match self.rx.command(self.board)? {
                Command::Message(frame) => self.hearing.hear(agent, frame),
                Command::Exchanged { heard } if heard == self.phase => return Ok(()),
                Command::Exchanged { .. } => return Err("exchange out of order"),
                _ => return Err("unexpected command"),
            }
        }
    }

    fn before(&mut self, phase: Phase) -> Result<(), &'static str> {
        self.phase = phase;
        Ok(())
    }

    fn after<S: dss_core::Scalar>(
        &mut self,
        phase: Phase,
        _: &dss_core::TickReport<S>,
    ) -> Result<(), &'static str> {
        if phase.awaits_exchange() {
            self.tx.reply(self.board, &Reply::Done);
        }
        Ok(())
    }
}

/// What the main loop does with a command.
enum Next {
    Tick(u32, [f32; 3]),
    Quit,
    Heard,
}

/// Runs the swarm agent until the host sends [`Command::Quit`]; returns the exit code. `agent`
/// is the agent's storage (the firmware's `static` [`SwarmAgent::unconfigured`] agent): the
/// init command configures it in place ([`dss_core::Agent::reset`]).
pub fn run_swarm<B: Board>(
    board: &mut B,
    agent: &mut SwarmAgent,
    target: &str,
    machine: &str,
) -> i32 {
    crate::console::say(
        board,
        format_args!(
            "dss firmware {target} on {machine}: swarm agent M<={SAMPLES} H<={HORIZON} B={BLOCKS} in f32, waiting for the host on the UART\n"
        ),
    );
    let mut rx = Rx {
        acc: CobsAccumulator::new(),
        frame: [0; MAX_FRAME],
        chunk: [0; 64],
        chunk_len: 0,
        chunk_at: 0,
        frames: 0,
    };
    let mut tx = Tx {
        buf: [0; MAX_FRAME],
        frames: 0,
    };
    match serve(board, agent, &mut rx, &mut tx) {
        Ok(ticks) => {
            tx.reply(board, &Reply::Done);
            crate::console::say(
                board,
                format_args!(
                    "swarm agent {}: ticks={ticks} rx-frames={} tx-frames={}\ndone\n",
                    agent.id(),
                    rx.frames,
                    tx.frames
                ),
            );
            0
        }
        Err(why) => {
            crate::log::error!("swarm agent: {=str}", why);
            tx.reply(board, &Reply::Error(why));
            1
        }
    }
}

/// Configures the agent from the host's [`Command::Init`] (other commands before it are
/// ignored), then runs its ticks until [`Command::Quit`]; returns the ticks run.
fn serve<B: Board>(
    board: &mut B,
    agent: &mut SwarmAgent,
    rx: &mut Rx,
    tx: &mut Tx,
) -> Result<u32, &'static str> {
    let init = loop {
        if let Command::Init(init) = rx.command(board).map_err(|_| "bad init")? {
            break init;
        }
    };
    // In place (see `control_loop` in lib.rs).
    agent
        .reset(init.cost(), init.agent_config())
        .map_err(|_| "agent config")?;
    tx.reply(board, &Reply::Done);
    let mut driver = TickDriver::<f32>::new();
    let mut hearing = Hearing {
        guard: ReplayGuard::new(),
        rejected: 0,
    };
    let mut ticks = 0u32;
    loop {
        let next = match rx.command(board)? {
            Command::Tick { tick, state } => Next::Tick(tick, state),
            Command::Quit => Next::Quit,
            // Between ticks: heard as any other (a late one is stale).
            Command::Message(frame) => {
                hearing.hear(agent, frame);
                Next::Heard
            }
            _ => return Err("unexpected command"),
        };
        let (tick, state) = match next {
            Next::Tick(tick, state) => (tick, state),
            Next::Quit => return Ok(ticks),
            Next::Heard => continue,
        };
        ticks += 1;
        let mut link = HostLink {
            board,
            rx,
            tx,
            hearing: &mut hearing,
            encoding: init.encoding(),
            phase: Phase::Begin,
        };
        let control = driver
            .run_tick(agent, &mut link, tick, &state)
            .map_err(|e| match e {
                dss_core::TickError::Link(why) => why,
                _ => "tick failed",
            })?;
        let rejected = core::mem::take(&mut hearing.rejected);
        tx.reply(board, &Reply::Control { control, rejected });
    }
}
