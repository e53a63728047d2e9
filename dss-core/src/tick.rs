//! The distributed tick, in one place: the phase order every runner follows, and a driver that
//! steps a [`Participant`] (an [`Agent`]) through it over a [`Link`].
//!
//! One tick, as [`Phase::next`] orders it:
//!
//! ```text
//! Begin (measured state) -> StateOut -> [exchange] -> HearStates -> SelectNeighbours ->
//!   per ADMM round r:  Local(r) -> CopiesOut(r) -> [exchange] -> HearCopies(r) ->
//!                      Global(r) -> GlobalOut(r) -> [exchange] -> HearGlobals(r) -> Dual(r)
//! -> Control
//! ```
//!
//! `[exchange]` is where the bytes move between agents; it follows every phase for which
//! [`Phase::awaits_exchange`] holds, and it is the runner's, not the driver's:
//!
//! - a lock-step simulator steps all agents of a swarm with [`TickDriver::advance`] (each one up
//!   to its next exchange, in parallel if it likes), moves what their links queued, and calls
//!   `advance` again, until every agent is at [`Phase::Control`];
//! - a single agent on a board calls [`TickDriver::run_tick`], and its link's
//!   [`Link::drain`] reads (or waits for) what arrived.
//!
//! The driver is a small state machine: [`TickDriver::begin`] runs the first phase,
//! [`TickDriver::step`] runs the next one and returns it, and a call out of order (a `begin`
//! inside a tick, a `step` with no tick, another agent than the tick's) is a [`TickError`], not a
//! re-run. A failed local update (a [`SolveError`], which leaves the plan as it was) does not
//! end the tick: the round goes on, so that the neighbours still hear this agent, and the
//! status of every local update is in the [`TickReport`] that the link's [`Link::after`] hook
//! sees after each phase.

#[cfg(doc)]
use crate::admm::Agent;
use crate::admm::Residual;
use crate::error::{InboxError, SolveError};
use crate::msg::{Header, Message};
use crate::replay::ReplayGuard;
use crate::scalar::Scalar;
use crate::ss::SsStatus;
use crate::wire::{Encoding, OutboxError};
use core::fmt;
use serde::{Deserialize, Serialize};

/// One phase of the distributed tick (see the [module docs](self) for the order). A serde type,
/// so that a runner that drives agents elsewhere (the host of a firmware swarm) can name it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Phase {
    /// [`Agent::begin_tick`] from the measured state (warm start, discovery reset).
    Begin,
    /// The state message out, for discovery.
    StateOut,
    /// The states heard drained into the agent.
    HearStates,
    /// [`Agent::select_neighbours`]: this tick's neighbourhood.
    SelectNeighbours,
    /// [`Agent::local_update`] of ADMM round `round`.
    Local {
        /// The ADMM round.
        round: u16,
    },
    /// One copy message out per neighbour.
    CopiesOut {
        /// The ADMM round.
        round: u16,
    },
    /// The copies of this agent held by others drained into the agent.
    HearCopies {
        /// The ADMM round.
        round: u16,
    },
    /// [`Agent::global_update`].
    Global {
        /// The ADMM round.
        round: u16,
    },
    /// The global message out.
    GlobalOut {
        /// The ADMM round.
        round: u16,
    },
    /// The neighbours' globals drained into the agent.
    HearGlobals {
        /// The ADMM round.
        round: u16,
    },
    /// [`Agent::dual_update`].
    Dual {
        /// The ADMM round.
        round: u16,
    },
    /// The tick is done: [`Agent::control`] is the control to apply.
    Control,
}

impl Phase {
    /// The phase after this one in a tick of `rounds` ADMM rounds; `None` after
    /// [`Phase::Control`].
    pub const fn next(self, rounds: u16) -> Option<Phase> {
        let first_round = if rounds == 0 {
            Phase::Control
        } else {
            Phase::Local { round: 0 }
        };
        Some(match self {
            Phase::Begin => Phase::StateOut,
            Phase::StateOut => Phase::HearStates,
            Phase::HearStates => Phase::SelectNeighbours,
            Phase::SelectNeighbours => first_round,
            Phase::Local { round } => Phase::CopiesOut { round },
            Phase::CopiesOut { round } => Phase::HearCopies { round },
            Phase::HearCopies { round } => Phase::Global { round },
            Phase::Global { round } => Phase::GlobalOut { round },
            Phase::GlobalOut { round } => Phase::HearGlobals { round },
            Phase::HearGlobals { round } => Phase::Dual { round },
            Phase::Dual { round } if round + 1 < rounds => Phase::Local { round: round + 1 },
            Phase::Dual { .. } => Phase::Control,
            Phase::Control => return None,
        })
    }

    /// The exchanges of a tick of `rounds` ADMM rounds: the phases that await one.
    pub const fn exchanges(rounds: u16) -> usize {
        let mut count = 0;
        let mut phase = Some(Phase::Begin);
        while let Some(p) = phase {
            if p.awaits_exchange() {
                count += 1;
            }
            phase = p.next(rounds);
        }
        count
    }

    /// True for the phases that send ([`Phase::StateOut`], [`Phase::CopiesOut`],
    /// [`Phase::GlobalOut`]): the messages must be exchanged before the next phase hears them.
    pub const fn awaits_exchange(self) -> bool {
        matches!(
            self,
            Phase::StateOut | Phase::CopiesOut { .. } | Phase::GlobalOut { .. }
        )
    }
}

/// What a [`Link`] hands received messages to: an agent's inboxes. [`Agent`] implements it.
pub trait Inbox {
    /// The receiving agent's id.
    fn id(&self) -> u16;

    /// The header checks before the body is read: not this agent's id, this tick, then the
    /// replay guard (see [`Agent::admit`]).
    fn admit<const SENDERS: usize>(
        &self,
        header: &Header,
        guard: &mut ReplayGuard<SENDERS>,
    ) -> Result<(), InboxError>;

    /// Feeds a message into the inbox of its phase (see [`Agent::receive`]).
    fn receive<const N: usize>(&mut self, msg: &Message<N>) -> Result<(), InboxError>;

    /// [`Inbox::admit`] (by the header alone), then [`Inbox::receive`]. [`Agent`] overrides it
    /// with [`Agent::receive_guarded`], which also tells the guard how near a state's sender is.
    fn receive_guarded<const N: usize, const SENDERS: usize>(
        &mut self,
        msg: &Message<N>,
        guard: &mut ReplayGuard<SENDERS>,
    ) -> Result<(), InboxError> {
        self.admit(&msg.header, guard)?;
        self.receive(msg)
    }
}

/// What a [`TickDriver`] steps through a tick: the phases of one agent, with exactly the calls
/// the driver makes. [`Agent`] implements it (see its methods of the same names).
pub trait Participant<S: Scalar>: Inbox {
    /// The measured state a tick begins from (`[S; NX]` for an [`Agent`]).
    type State;
    /// The control a tick ends with (`[S; NU]` for an [`Agent`]).
    type Control;

    /// [`Agent::begin_tick`]: starts tick `tick` from the measured `state`.
    fn begin_tick(&mut self, tick: u32, state: &Self::State) -> Result<(), SolveError>;

    /// The ADMM rounds of a tick ([`AgentConfig::rounds`](crate::AgentConfig)).
    fn rounds(&self) -> usize;

    /// The current tick ([`Agent::tick`]).
    fn tick(&self) -> u32;

    /// [`Agent::state_message`]: this tick's state, for discovery.
    fn state_message<const N: usize>(
        &mut self,
        encoding: Encoding,
    ) -> Result<Message<N>, OutboxError>;

    /// [`Agent::select_neighbours`]; returns how many neighbours it selected.
    fn select_neighbours(&mut self) -> usize;

    /// The id of the `k`-th neighbour of this tick ([`Agent::neighbours`]).
    fn neighbour(&self, k: usize) -> Option<u16>;

    /// [`Agent::local_update`] of ADMM round `round`.
    fn local_update(&mut self, round: u16) -> Result<SsStatus<S>, SolveError>;

    /// [`Agent::copy_message`]: the copy this agent holds of `subject`, to send to it.
    fn copy_message<const N: usize>(
        &mut self,
        subject: u16,
        encoding: Encoding,
    ) -> Result<Option<Message<N>>, OutboxError>;

    /// [`Agent::global_update`]; returns how many copies of this agent it averaged.
    fn global_update(&mut self) -> u32;

    /// [`Agent::global_message`]: this agent's global.
    fn global_message<const N: usize>(
        &mut self,
        encoding: Encoding,
    ) -> Result<Message<N>, OutboxError>;

    /// [`Agent::dual_update`]; returns the primal residual.
    fn dual_update(&mut self) -> Residual<S>;

    /// [`Agent::control`]: the control to apply.
    fn control(&self) -> Self::Control;
}

/// How an agent's messages leave and arrive, for messages of capacity `N`: the runner's side of
/// the tick. In the manner of a network device driver: the driver hands it whole messages and
/// asks it to drain what arrived; how the bytes move (framing, radio, UART, a simulator's
/// queues) is the link's.
pub trait Link<const N: usize> {
    /// Why the link failed.
    type Error;

    /// How the agent writes the trajectories and states of its messages for this link.
    /// Default: [`Encoding::Plain`].
    fn encoding(&self) -> Encoding {
        Encoding::Plain
    }

    /// Sends (or queues) one message.
    fn send(&mut self, msg: &Message<N>) -> Result<(), Self::Error>;

    /// Hands every message that has arrived since the last drain to `inbox`. A refused message
    /// is the link's to count or log (the agent is unchanged by it); a blocking link waits here
    /// until its exchange is over.
    fn drain<I: Inbox>(&mut self, inbox: &mut I) -> Result<(), Self::Error>;

    /// Called before each phase runs. Default: nothing.
    fn before(&mut self, phase: Phase) -> Result<(), Self::Error> {
        let _ = phase;
        Ok(())
    }

    /// Called after each phase ran, with the tick so far (counters, telemetry, the status of
    /// the local update). Default: nothing.
    fn after<S: Scalar>(
        &mut self,
        phase: Phase,
        report: &TickReport<S>,
    ) -> Result<(), Self::Error> {
        let _ = (phase, report);
        Ok(())
    }
}

/// Why a tick could not go on. The agent keeps what the phases before did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum TickError<E> {
    /// [`TickDriver::begin`] inside a tick: `next` is the phase the tick is at.
    InProgress {
        /// The phase the tick would run next.
        next: Phase,
    },
    /// [`TickDriver::step`] with no tick begun (or after [`Phase::Control`]).
    Idle,
    /// [`TickDriver::step`] with another agent than the one the tick began with (another id,
    /// or an agent at another tick).
    OtherAgent {
        /// The tick's agent id.
        id: u16,
        /// The tick.
        tick: u32,
    },
    /// The measured state is not finite ([`Agent::begin_tick`]).
    Begin(SolveError),
    /// An outgoing message could not be built.
    Outbox(OutboxError),
    /// The link failed.
    Link(E),
}

impl<E: fmt::Display> fmt::Display for TickError<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TickError::InProgress { next } => {
                write!(f, "a tick is under way (next phase {next:?})")
            }
            TickError::Idle => write!(f, "no tick under way"),
            TickError::OtherAgent { id, tick } => {
                write!(f, "not the agent of this tick (agent {id}, tick {tick})")
            }
            TickError::Begin(e) => write!(f, "begin tick: {e}"),
            TickError::Outbox(e) => write!(f, "outgoing message: {e}"),
            TickError::Link(e) => write!(f, "link: {e}"),
        }
    }
}

impl<E: fmt::Debug + fmt::Display> core::error::Error for TickError<E> {}

/// The tick so far, as the driver has seen it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickReport<S> {
    /// The tick.
    pub tick: u32,
    /// Neighbours selected (after [`Phase::SelectNeighbours`]).
    pub neighbours: usize,
    /// Messages sent this tick.
    pub sent: u32,
    /// The last local update's status (`Err`: the solve did not run and the plan stayed).
    pub local: Option<Result<SsStatus<S>, SolveError>>,
    /// Copies of this agent averaged into the last global.
    pub copies: u32,
    /// The last dual update's primal residual.
    pub residual: Option<Residual<S>>,
}

impl<S> TickReport<S> {
    const fn new(tick: u32) -> Self {
        TickReport {
            tick,
            neighbours: 0,
            sent: 0,
            local: None,
            copies: 0,
            residual: None,
        }
    }
}

/// Steps one agent through its ticks (see the [module docs](self)).
#[derive(Clone, Debug)]
pub struct TickDriver<S> {
    /// The phase to run next; `None` between ticks.
    next: Option<Phase>,
    rounds: u16,
    id: u16,
    report: TickReport<S>,
}

impl<S: Scalar> Default for TickDriver<S> {
    fn default() -> Self {
        Self::new()
    }
}

impl<S: Scalar> TickDriver<S> {
    /// A driver between ticks (the local updates' noise is keyed by the agent's
    /// [`AgentConfig::seed`](crate::AgentConfig)).
    pub const fn new() -> Self {
        TickDriver {
            next: None,
            rounds: 0,
            id: 0,
            report: TickReport::new(0),
        }
    }

    /// The phase the next [`TickDriver::step`] runs; `None` between ticks.
    pub fn next_phase(&self) -> Option<Phase> {
        self.next
    }

    /// The tick so far (the last tick's, between ticks).
    pub fn report(&self) -> &TickReport<S> {
        &self.report
    }

    /// Begins tick `tick` of `agent` from the measured `state`: runs [`Phase::Begin`].
    pub fn begin<A: Participant<S>, L: Link<N>, const N: usize>(
        &mut self,
        agent: &mut A,
        link: &mut L,
        tick: u32,
        state: &A::State,
    ) -> Result<Phase, TickError<L::Error>> {
        if let Some(next) = self.next {
            return Err(TickError::InProgress { next });
        }
        link.before(Phase::Begin).map_err(TickError::Link)?;
        agent.begin_tick(tick, state).map_err(TickError::Begin)?;
        self.rounds = agent.rounds().min(u16::MAX as usize) as u16;
        self.id = agent.id();
        self.report = TickReport::new(tick);
        self.next = Phase::Begin.next(self.rounds);
        link.after(Phase::Begin, &self.report)
            .map_err(TickError::Link)?;
        Ok(Phase::Begin)
    }

    /// Runs the next phase of the tick and returns it. After [`Phase::Control`] the driver is
    /// between ticks. On an error the tick is over (the next call is [`TickDriver::begin`]).
    pub fn step<A: Participant<S>, L: Link<N>, const N: usize>(
        &mut self,
        agent: &mut A,
        link: &mut L,
    ) -> Result<Phase, TickError<L::Error>> {
        let phase = self.next.ok_or(TickError::Idle)?;
        if agent.id() != self.id || agent.tick() != self.report.tick {
            return Err(TickError::OtherAgent {
                id: self.id,
                tick: self.report.tick,
            });
        }
        let ran = self.run(phase, agent, link);
        self.next = match ran {
            Ok(()) => phase.next(self.rounds),
            Err(_) => None,
        };
        ran.map(|()| phase)
    }

    // Not inlined: one copy of the phase bodies whatever steps through them (flash on a
    // microcontroller). Each phase's work runs `apart`, in a frame of its own, so that `run`'s
    // frame stays small: the local update's rollouts are the deepest calls of a tick (on a
    // microcontroller, the stack's peak), and under them sit only `run` and the local update's
    // own frame, not the locals of the other phases (an outgoing message holds up to two blocks
    // of N values, the global and dual updates their trajectories).
    #[inline(never)]
    fn run<A: Participant<S>, L: Link<N>, const N: usize>(
        &mut self,
        phase: Phase,
        agent: &mut A,
        link: &mut L,
    ) -> Result<(), TickError<L::Error>> {
        link.before(phase).map_err(TickError::Link)?;
        let encoding = link.encoding();
        let report = &mut self.report;
        match phase {
            // `begin` runs it; a driver never has it as its next phase.
            Phase::Begin => {}
            Phase::StateOut => {
                build_and_send(link, || agent.state_message::<N>(encoding))?;
                report.sent += 1;
            }
            Phase::HearStates | Phase::HearCopies { .. } | Phase::HearGlobals { .. } => {
                apart(|| link.drain(agent)).map_err(TickError::Link)?;
            }
            Phase::SelectNeighbours => {
                report.neighbours = apart(|| agent.select_neighbours());
            }
            Phase::Local { round } => {
                report.local = Some(apart(|| agent.local_update(round)));
            }
            Phase::CopiesOut { .. } => {
                // By index: a copy message takes the agent mutably (its sequence number).
                for k in 0..report.neighbours {
                    let Some(j) = agent.neighbour(k) else {
                        break;
                    };
                    let sent = apart(|| match agent.copy_message::<N>(j, encoding) {
                        Ok(Some(m)) => link.send(&m).map(|()| true).map_err(TickError::Link),
                        Ok(None) => Ok(false),
                        Err(e) => Err(TickError::Outbox(e)),
                    })?;
                    report.sent += sent as u32;
                }
            }
            Phase::Global { .. } => {
                report.copies = apart(|| agent.global_update());
            }
            Phase::GlobalOut { .. } => {
                build_and_send(link, || agent.global_message::<N>(encoding))?;
                report.sent += 1;
            }
            Phase::Dual { .. } => {
                report.residual = Some(apart(|| agent.dual_update()));
            }
            Phase::Control => {}
        }
        link.after(phase, &self.report).map_err(TickError::Link)
    }

    /// Steps until a phase that awaits an exchange ([`Phase::awaits_exchange`]) or
    /// [`Phase::Control`] has run, and returns it: one call per agent between two exchanges of
    /// a lock-step simulator.
    pub fn advance<A: Participant<S>, L: Link<N>, const N: usize>(
        &mut self,
        agent: &mut A,
        link: &mut L,
    ) -> Result<Phase, TickError<L::Error>> {
        loop {
            let phase = self.step(agent, link)?;
            if phase.awaits_exchange() || phase == Phase::Control {
                return Ok(phase);
            }
        }
    }

    /// One whole tick of `agent` from the measured `state`; returns the control to apply. For a
    /// single agent whose link's [`Link::drain`] gets (or waits for) what the others sent.
    pub fn run_tick<A: Participant<S>, L: Link<N>, const N: usize>(
        &mut self,
        agent: &mut A,
        link: &mut L,
        tick: u32,
        state: &A::State,
    ) -> Result<A::Control, TickError<L::Error>> {
        self.begin(agent, link, tick, state)?;
        while self.step(agent, link)? != Phase::Control {}
        Ok(agent.control())
    }
}

/// Builds one outgoing message with `build` and sends it on `link`, in a frame of its own
/// ([`apart`]): the message's room is taken only while it is built and sent.
fn build_and_send<L: Link<N>, const N: usize>(
    link: &mut L,
    build: impl FnOnce() -> Result<Message<N>, OutboxError>,
) -> Result<(), TickError<L::Error>> {
    apart(|| {
        let m = build().map_err(TickError::Outbox)?;
        link.send(&m).map_err(TickError::Link)
    })
}

/// Runs `f` in a stack frame of its own: every closure is its own instance of `apart`, never
/// inlined into its caller, so that the closure's locals do not take room in the caller's frame
/// (see `TickDriver::run`).
#[inline(never)]
fn apart<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_phase_order_of_a_tick() {
        let order = |rounds| {
            let mut phases = [Phase::Begin; 32];
            let mut n = 1;
            let mut p = Phase::Begin;
            while let Some(next) = p.next(rounds) {
                phases[n] = next;
                n += 1;
                p = next;
            }
            (phases, n)
        };
        let (p, n) = order(0);
        assert_eq!(
            &p[..n],
            &[
                Phase::Begin,
                Phase::StateOut,
                Phase::HearStates,
                Phase::SelectNeighbours,
                Phase::Control
            ]
        );
        let (p, n) = order(2);
        assert_eq!(n, 4 + 2 * 7 + 1);
        assert_eq!(p[4], Phase::Local { round: 0 });
        assert_eq!(p[10], Phase::Dual { round: 0 });
        assert_eq!(p[11], Phase::Local { round: 1 });
        assert_eq!(p[17], Phase::Dual { round: 1 });
        assert_eq!(p[18], Phase::Control);
        let exchanges = p[..n].iter().filter(|p| p.awaits_exchange()).count();
        assert_eq!(exchanges, 1 + 2 * 2);
        assert_eq!(Phase::exchanges(2), exchanges);
        assert_eq!(Phase::exchanges(0), 1);
    }
}
