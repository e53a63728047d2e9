//! The ADMM agent: the robot (its model and cost), its solver and its consensus state; its
//! construction and reset, the start of a tick, the plan it gives and the phases of a round.
//! Each phase, and each message in or out, hands the consensus state the robot parts it needs;
//! the logic lives with what it works on: [`neighbours`](super::neighbours),
//! [`copies`](super::copies), [`lagrangian`](super::lagrangian) and the messages in
//! [`wire`](crate::wire). Here too the agent's side of a [`TickDriver`](crate::TickDriver):
//! [`Inbox`] and [`Participant`].

use super::approach::Watched;
use super::config::AgentConfig;
use super::copies::Received;
use super::hook::{LocalSolver, Solving};
use super::lagrangian::Residual;
use super::neighbours::{Heard, Neighbour, Silent};
use super::trajectory::{zero_trajectory, Trajectory};
use crate::cost::TrackingCost;
use crate::dynamics::Dynamics;
use crate::error::{ConfigError, InboxError, SolveError};
use crate::msg::{Header, Message};
use crate::replay::{Proximity, ReplayGuard, MAX_SEQ_JUMP};
use crate::scalar::Scalar;
use crate::ss::{Solver, SsStatus};
use crate::tick::{Inbox, Participant};
use crate::wire::{Encoding, OutboxError};
use heapless::Vec;

/// The ADMM agent core: one robot with dynamics `D`, `NO` obstacles, `B - 1` neighbours at most,
/// horizon `H` and `M` samples.
#[derive(Clone, Debug)]
pub struct Agent<
    S,
    D,
    const NX: usize,
    const NU: usize,
    const NO: usize,
    const B: usize,
    const H: usize,
    const M: usize,
> {
    pub(super) dynamics: D,
    pub(super) cost: TrackingCost<S, NX, NU, NO>,
    pub(super) solver: Solver<S, NU, B, H, M>,
    pub(super) consensus: Consensus<S, NX, NU, B, H>,
}

/// What an agent knows of the swarm and of its own consensus, apart from the robot (its model
/// and cost) and its solver: the configuration, this tick, the neighbour table, the copies and
/// the globals and duals. The phases work on it, each given the robot model, cost or solver it
/// needs ([`neighbours`](super::neighbours), [`copies`](super::copies),
/// [`lagrangian`](super::lagrangian)); its type does not depend on the obstacles or the samples.
#[derive(Clone, Debug)]
pub(crate) struct Consensus<S, const NX: usize, const NU: usize, const B: usize, const H: usize> {
    pub(crate) config: AgentConfig<S, NU>,
    pub(crate) tick: u32,
    pub(crate) x0: [S; NX],
    /// Agents heard this tick: the nearest within the radius, at most B - 1.
    pub(super) heard: Vec<Heard<S, NX>, B>,
    /// The neighbourhood of this tick; neighbour `k` is solver block `k + 1`.
    pub(super) neighbours: Vec<Neighbour<S, NX, NU, H>, B>,
    /// Former neighbours gone silent, held as obstacles (the nearest `B` when more).
    pub(super) silent: Vec<Silent<S>, B>,
    /// The last globals of agents heard this tick that are not neighbours (approach selection).
    pub(super) watched: Watched<S, NX, NU, H, B>,
    /// This agent's own global `y_i, z_i` and duals.
    pub(crate) global: Trajectory<S, NX, NU, H>,
    pub(super) has_global: bool,
    pub(super) dual: Trajectory<S, NX, NU, H>,
    /// Copies of this agent's trajectory received from holders, by holder.
    pub(super) held: Vec<(u16, Received<Trajectory<S, NX, NU, H>>), B>,
    /// Holders whose copies were dropped because `held` was full.
    pub(super) dropped_copies: u32,
    pub(crate) round: u16,
    /// Sequence number of the next outgoing message.
    pub(super) seq: u32,
}

impl<S: Scalar, const NX: usize, const NU: usize, const B: usize, const H: usize>
    Consensus<S, NX, NU, B, H>
{
    /// All zero: an unconfigured agent's.
    const fn unconfigured() -> Self {
        Consensus {
            config: AgentConfig::unset(),
            tick: 0,
            x0: [S::ZERO; NX],
            heard: Vec::new(),
            neighbours: Vec::new(),
            silent: Vec::new(),
            watched: Watched::new(),
            global: Trajectory::zero(),
            has_global: false,
            dual: Trajectory::zero(),
            held: Vec::new(),
            dropped_copies: 0,
            round: 0,
            seq: 0,
        }
    }

    /// Whether a value received in tick `tick` is at most `max_age` ticks old.
    pub(super) fn fresh(&self, tick: u32) -> bool {
        self.tick.wrapping_sub(tick) <= self.config.max_age
    }

    /// [`Agent::next_seq`].
    pub(crate) fn next_seq(&mut self) -> u32 {
        let seq = self.seq;
        self.seq = self.seq.wrapping_add(1);
        seq
    }

    /// [`Agent::copy`]: the copy's plan is solver block `k + 1` of `solver`.
    pub(crate) fn copy<'a, const M: usize>(
        &self,
        solver: &'a Solver<S, NU, B, H, M>,
        subject: u16,
    ) -> Option<([S; NX], &'a [[S; NU]])> {
        let k = self.neighbours.iter().position(|n| n.id == subject)?;
        Some((self.neighbours[k].x0, solver.plan(k + 1)))
    }

    /// The own trajectory: the own plan (solver block 0) rolled out from this tick's state.
    pub(super) fn own_trajectory<D: Dynamics<S, NX, NU>, const M: usize>(
        &self,
        dynamics: &D,
        solver: &Solver<S, NU, B, H, M>,
    ) -> Trajectory<S, NX, NU, H> {
        Trajectory::rollout(dynamics, self.config.dt, &self.x0, solver.plan(0))
    }
}

impl<
        S,
        D,
        const NX: usize,
        const NU: usize,
        const NO: usize,
        const B: usize,
        const H: usize,
        const M: usize,
    > Agent<S, D, NX, NU, NO, B, H, M>
where
    S: Scalar,
    D: Dynamics<S, NX, NU>,
{
    /// An agent that is not configured yet, built at compile time: every field zero besides
    /// `dynamics`. With a unit-struct model ([`Unicycle`](crate::Unicycle),
    /// [`Dubins`](crate::Dubins)) a `static` of it is all zero, so it lands in `.bss`, costs no
    /// flash and is never built on the stack (a model with nonzero parameters, such as a
    /// [`Quadcopter`](crate::Quadcopter), would make the whole `static` initialised data, a
    /// copy of it in flash). On a microcontroller the agent is such a `static` (firmware-sim
    /// takes its one `&mut` at start-up), configured in place with [`Agent::reset`]:
    ///
    /// ```
    /// use dss_core::{Agent, AgentConfig, SsConfig, TrackingCost, Unicycle};
    ///
    /// type Robot = Agent<f32, Unicycle, 3, 2, 0, 9, 30, 1024>; // about 33 KiB
    /// static IDLE: Robot = Robot::unconfigured(Unicycle); // a constant
    /// assert!(IDLE.plan().is_empty());
    ///
    /// let mut agent = Box::new(Robot::unconfigured(Unicycle));
    /// let cost = TrackingCost::new([0.8, 0.8, 0.0], [10.0, 10.0, 0.0], [0.1, 0.05], [3.0, 0.0, 0.0]);
    /// let config = AgentConfig::new(1, SsConfig::new(1024, 30, 2, [0.8, 0.8]), 0.02);
    /// agent.reset(cost, config).unwrap();
    /// assert_eq!(agent.plan().len(), 30);
    /// ```
    ///
    /// Until [`Agent::reset`] configures it, it is an idle agent with id 0, horizon 0, no
    /// samples and no neighbours: every method may be called and none panics, but it plans
    /// nothing (its plan is empty, its control zero) and refuses every copy or global that
    /// carries a trajectory.
    pub const fn unconfigured(dynamics: D) -> Self {
        const { assert!(B >= 1, "B = 1 + the number of neighbours, at least 1") };
        Self {
            dynamics,
            cost: TrackingCost::new([S::ZERO; NX], [S::ZERO; NX], [S::ZERO; NU], [S::ZERO; NX]),
            solver: Solver::unconfigured(),
            consensus: Consensus::unconfigured(),
        }
    }

    /// Validates everything; the plan starts at the robot's rest control. The same as
    /// [`Agent::unconfigured`] followed by [`Agent::reset`]; to keep a large agent off the stack
    /// (a microcontroller), put an unconfigured one in a `static` and reset it there.
    pub fn new(
        dynamics: D,
        cost: TrackingCost<S, NX, NU, NO>,
        config: AgentConfig<S, NU>,
    ) -> Result<Self, ConfigError> {
        let mut agent = Self::unconfigured(dynamics);
        agent.reset(cost, config)?;
        Ok(agent)
    }

    /// Reboots the agent in place: validates `cost` and `config` as [`Agent::new`] does (the
    /// same checks in the same order, the same [`ConfigError`]), then sets every field as
    /// [`Agent::new`] would: the plan at the robot's rest control, no neighbours, no copies,
    /// globals or duals, tick 0, sequence numbers from 0. The dynamics are kept. On error the
    /// agent is unchanged.
    ///
    /// This is the whole state of an agent, so `reset` followed by the same calls gives the
    /// same bits as a new agent; it is how a robot restarts after a crash or a reboot
    /// without rebuilding (or moving) the agent, and how an [`Agent::unconfigured`] agent in
    /// a `static` is first configured. Nothing large passes through the stack.
    pub fn reset(
        &mut self,
        cost: TrackingCost<S, NX, NU, NO>,
        config: AgentConfig<S, NU>,
    ) -> Result<(), ConfigError> {
        config.validate()?;
        // A tick's messages (a state, then per round a copy per neighbour and a global) must
        // fit the replay guard's jump cap, or a receiver that missed a tick of this agent
        // would refuse it from then on.
        let max_rounds = (MAX_SEQ_JUMP as usize - 1) / B;
        if config.rounds > max_rounds {
            return Err(ConfigError::ExceedsCapacity {
                field: "rounds",
                value: config.rounds,
                capacity: max_rounds,
            });
        }
        cost.validate()?;
        self.solver.configure(config.ss)?;
        self.solver.reset(self.dynamics.rest_control());
        self.consensus.config = config;
        self.cost = cost;
        self.consensus.tick = 0;
        self.consensus.x0 = [S::ZERO; NX];
        self.consensus.heard.clear();
        self.consensus.neighbours.clear();
        self.consensus.silent.clear();
        self.consensus.watched.clear();
        zero_trajectory(&mut self.consensus.global);
        self.consensus.has_global = false;
        zero_trajectory(&mut self.consensus.dual);
        self.consensus.held.clear();
        self.consensus.dropped_copies = 0;
        self.consensus.round = 0;
        self.consensus.seq = 0;
        Ok(())
    }

    /// This agent's id.
    pub fn id(&self) -> u16 {
        self.consensus.config.id
    }

    /// The configuration.
    pub fn config(&self) -> &AgentConfig<S, NU> {
        &self.consensus.config
    }

    /// The current tick (set by [`Agent::begin_tick`]).
    pub fn tick(&self) -> u32 {
        self.consensus.tick
    }

    /// The current ADMM round (set by [`Agent::local_update`]).
    pub fn round(&self) -> u16 {
        self.consensus.round
    }

    /// The state of this tick (set by [`Agent::begin_tick`]).
    pub fn state(&self) -> &[S; NX] {
        &self.consensus.x0
    }

    /// Takes the next outgoing sequence number (per sender, wrapping).
    pub fn next_seq(&mut self) -> u32 {
        self.consensus.next_seq()
    }

    /// The robot's tracking cost (goal, weights, obstacles).
    pub fn cost(&self) -> &TrackingCost<S, NX, NU, NO> {
        &self.cost
    }

    /// The robot model.
    pub fn dynamics(&self) -> &D {
        &self.dynamics
    }

    /// Starts a tick from the measured state: shifts the plans, globals and duals by one step
    /// (warm start) unless this is the first tick, and forgets the states heard last tick.
    /// Returns the state to broadcast for discovery.
    pub fn begin_tick(&mut self, tick: u32, state: &[S; NX]) -> Result<[S; NX], SolveError> {
        if !state.iter().all(|v| v.is_finite()) {
            return Err(SolveError::NonFiniteInput);
        }
        let horizon = self.consensus.config.ss.horizon;
        // At least 1: the all-zero unconfigured agent (a `static` in `.bss`) holds 0.
        let per_step = match cfg!(feature = "interaction") {
            true => self.consensus.config.ticks_per_step.max(1),
            false => 1,
        };
        if tick != self.consensus.tick {
            // Each neighbour's predicted state for this tick, in case its state message is lost:
            // the first step of its global if fresh, else its copy's first step (one control
            // tick of it when a planning step spans several).
            let period = self.consensus.config.control_period();
            for k in 0..self.consensus.neighbours.len() {
                let n = self.consensus.neighbours[k];
                let fresh = n.global.filter(|g| {
                    self.consensus.tick.wrapping_sub(g.tick) <= self.consensus.config.max_age
                });
                self.consensus.neighbours[k].x0 = match fresh {
                    Some(g) if per_step == 1 => g.value.x[0],
                    Some(g) => self.dynamics.step(&n.x0, &g.value.u[0], period),
                    None => self
                        .dynamics
                        .step(&n.x0, &self.solver.first_control(k + 1), period),
                };
            }
        }
        // The plans advance one planning step every `ticks_per_step` ticks.
        let shift = tick / per_step != self.consensus.tick / per_step;
        let max_age = self.consensus.config.max_age;
        self.consensus
            .watched
            .advance(tick, max_age, shift.then_some(horizon));
        if shift {
            self.solver.shift();
            self.consensus.global.shift(horizon);
            for n in self.consensus.neighbours.iter_mut() {
                if let Some(g) = n.global.as_mut() {
                    g.value.shift(horizon);
                }
            }
            for (_, c) in self.consensus.held.iter_mut() {
                c.value.shift(horizon);
            }
        }
        // Duals restart every tick. The sampled search never drives the residual to zero, so
        // duals carried across ticks would random-walk and, once neighbours leave, keep pushing
        // the plan off its optimum by -lam / rho.
        self.consensus.dual = Trajectory::zero();
        for n in self.consensus.neighbours.iter_mut() {
            n.dual = Trajectory::zero();
        }
        self.consensus.tick = tick;
        self.consensus.x0 = *state;
        self.consensus.heard.clear();
        self.consensus.round = 0;
        Ok(*state)
    }

    /// This agent's current own trajectory (its plan rolled out from its state).
    pub fn own_trajectory(&self) -> Trajectory<S, NX, NU, H> {
        self.consensus.own_trajectory(&self.dynamics, &self.solver)
    }

    /// The control to apply now: the first step of the own plan.
    pub fn control(&self) -> [S; NU] {
        self.solver.first_control(0)
    }

    /// The own plan over the horizon.
    pub fn plan(&self) -> &[[S; NU]] {
        self.solver.plan(0)
    }

    /// This agent's latest global (after the first [`Agent::global_update`]; with no copies of
    /// this agent held anywhere it is simply its own trajectory).
    pub fn global(&self) -> &Trajectory<S, NX, NU, H> {
        &self.consensus.global
    }

    /// Copies dropped because the holder table was full.
    pub fn dropped_copies(&self) -> u32 {
        self.consensus.dropped_copies
    }

    /// Discovery inbox: another agent's state at the start of this tick. Agents beyond the
    /// neighbour radius are ignored; when `B - 1` nearer ones are already known the farthest
    /// is replaced or the newcomer ignored, so that the nearest are kept.
    pub fn hear_state(&mut self, sender: u16, state: &[S; NX]) -> Result<(), InboxError> {
        self.consensus.hear_state(&self.dynamics, sender, state)
    }

    /// Fixes this tick's neighbourhood from the states heard (call after discovery, before the
    /// first round). Neighbours are ordered by id, so the result does not depend on the order in
    /// which states arrived.
    pub fn select_neighbours(&mut self) {
        self.consensus
            .select_neighbours(&self.dynamics, &mut self.solver)
    }

    /// The neighbourhood of this tick, by id.
    pub fn neighbours(&self) -> impl Iterator<Item = u16> + '_ {
        self.consensus.neighbours.iter().map(|n| n.id)
    }

    /// Former neighbours gone silent and held as obstacles: `(id, last heard position)`.
    pub fn silent(&self) -> impl Iterator<Item = (u16, [S; 3])> + '_ {
        self.consensus.silent.iter().map(|s| (s.id, s.position))
    }

    /// Phase 1 of a round: stochastic search on the augmented Lagrangian, its noise keyed by
    /// the configured seed, this agent's id, the tick and `round`.
    pub fn local_update(&mut self, round: u16) -> Result<SsStatus<S>, SolveError> {
        let (dynamics, cost) = (&self.dynamics, &self.cost);
        self.consensus
            .local_update(dynamics, cost, &mut self.solver, round)
    }

    /// Phase 1 of a round by another solver: the round's local problem, the same one
    /// [`Agent::local_update`] searches, solved by `local` (see
    /// [`LocalSolver`](super::LocalSolver)). It is the round's local update: the copies sent
    /// after it are its copy blocks, the global and dual updates work on its plans. No noise
    /// is drawn.
    pub fn local_update_with<L: LocalSolver<S, NX, NU, H>>(
        &mut self,
        round: u16,
        local: &mut L,
    ) -> Result<SsStatus<S>, SolveError> {
        let (dynamics, cost) = (&self.dynamics, &self.cost);
        self.consensus
            .local_update_with(dynamics, cost, &mut self.solver, round, local)
    }

    /// This agent as a [`Participant`] whose local update is [`Agent::local_update_with`]
    /// `local`: every other phase is the agent's own.
    pub fn solving_with<'a, L: LocalSolver<S, NX, NU, H>>(
        &'a mut self,
        local: &'a mut L,
    ) -> Solving<'a, Self, L> {
        Solving { agent: self, local }
    }

    /// The copy this agent holds of neighbour `subject`: the state it was rolled out from and its
    /// controls over the horizon; `None` if `subject` is not a neighbour this tick.
    pub fn copy(&self, subject: u16) -> Option<([S; NX], &[[S; NU]])> {
        self.consensus.copy(&self.solver, subject)
    }

    /// Phase 2 inbox: the copy `sender` holds of this agent, as sent by [`Agent::copy`]. The
    /// states are re-rolled here from `x0` with the same dynamics (bit-identical to the
    /// sender's), so only the controls travel.
    pub fn hear_copy(
        &mut self,
        sender: u16,
        x0: &[S; NX],
        controls: &[[S; NU]],
    ) -> Result<(), InboxError> {
        self.consensus
            .hear_copy(&self.dynamics, sender, x0, controls)
    }

    /// Phase 2: the global `y_i, z_i` = the mean of this agent's own trajectory and the copies of
    /// it that are fresh (received within `max_age` ticks). Returns it, to be broadcast.
    ///
    /// Every copy is finite, but copies near the largest number (a faulty or hostile neighbour)
    /// can overflow the sum: then the mean is taken as a sum of scaled terms, and if even that
    /// is not finite the copies are left out (the global is the own trajectory, as with no
    /// copies). Inputs whose sum does not overflow take the plain sum, bit for bit.
    pub fn global_update(&mut self) -> (&Trajectory<S, NX, NU, H>, u32) {
        self.consensus.global_update(&self.dynamics, &self.solver)
    }

    /// Phase 3 inbox: neighbour `sender`'s global. From an agent that is not a neighbour this
    /// tick it is kept only for [`Selection::Approach`](crate::Selection) (when `sender` was heard
    /// within the neighbour radius), else ignored (Ok).
    pub fn hear_global(
        &mut self,
        sender: u16,
        global: &Trajectory<S, NX, NU, H>,
    ) -> Result<(), InboxError> {
        self.consensus.hear_global(&mut self.solver, sender, global)
    }

    /// Phase 3: the dual update for every block with a (fresh) global; returns the primal
    /// residual.
    pub fn dual_update(&mut self) -> Residual<S> {
        self.consensus.dual_update(&self.dynamics, &self.solver)
    }

    /// Discovery: this tick's state (call after [`Agent::begin_tick`]).
    pub fn state_message<const N: usize>(
        &mut self,
        encoding: Encoding,
    ) -> Result<Message<N>, OutboxError> {
        self.consensus.state_message(encoding)
    }

    /// Phase 1 output: the copy this agent holds of `subject`, to send to `subject`; `None` if
    /// `subject` is not a neighbour this tick.
    pub fn copy_message<const N: usize>(
        &mut self,
        subject: u16,
        encoding: Encoding,
    ) -> Result<Option<Message<N>>, OutboxError> {
        self.consensus.copy_message(&self.solver, subject, encoding)
    }

    /// Phase 2 output: this agent's global (call after [`Agent::global_update`]).
    pub fn global_message<const N: usize>(
        &mut self,
        encoding: Encoding,
    ) -> Result<Message<N>, OutboxError> {
        self.consensus.global_message(encoding)
    }

    /// [`Agent::receive`] behind a [`ReplayGuard`]: refuses a message with this agent's id
    /// ([`InboxError::OwnId`]) or of another tick ([`InboxError::Stale`]), then asks the guard
    /// ([`InboxError::Replayed`], [`InboxError::Duplicate`], [`InboxError::GuardFull`]), then
    /// feeds the inbox. A message the guard admits is recorded there even if the inbox then
    /// refuses it (a copy meant for another agent, say): the guard tracks frames heard, not
    /// their use, so a replay of it is still a replay.
    ///
    /// The guard is told how near the sender stands ([`Agent::proximity`]): when it is full,
    /// the farthest sender gives way to a nearer one and a stranger never takes room from a
    /// sender that concerns this agent ([`ReplayGuard::admit_at`]), so neither a crowd of
    /// distant senders nor a crowd farther away than its neighbours can make this agent deaf
    /// to the agents near it. Call it with messages that passed their CRC (and MAC, when the
    /// swarm authenticates frames).
    pub fn receive_guarded<const N: usize, const SENDERS: usize>(
        &mut self,
        msg: &Message<N>,
        guard: &mut ReplayGuard<SENDERS>,
    ) -> Result<(), InboxError> {
        self.consensus.check_header(&msg.header)?;
        guard.admit_at(&msg.header, self.proximity(msg))?;
        self.receive(msg)
    }

    /// How near the sender of `msg` stands, for the replay guard: a neighbour of this tick is
    /// [`Proximity::NEAREST`]; a state from within the neighbour radius, or a candidate heard
    /// there this tick, stands at its distance; a state that does not decode (the inbox refuses
    /// it) is [`Proximity::FARTHEST`]; anyone else is a [`Proximity::STRANGER`].
    pub fn proximity<const N: usize>(&self, msg: &Message<N>) -> Proximity {
        self.consensus.proximity(&self.dynamics, msg)
    }

    /// The header checks of [`Agent::receive_guarded`], before it reads the body: not our own
    /// id, this tick, then the replay guard (which records the frame; a sender that is not a
    /// neighbour or candidate of this tick is a stranger to it). A receiver that has read
    /// only the [`Front`](crate::msg::Front) of a frame uses it to drop a copy meant for another
    /// agent without decoding it, with the guard and the refusals as `receive_guarded` leaves
    /// them (that copy then counts as [`InboxError::NotForMe`] whatever its numbers hold).
    pub fn admit<const SENDERS: usize>(
        &self,
        header: &Header,
        guard: &mut ReplayGuard<SENDERS>,
    ) -> Result<(), InboxError> {
        self.consensus.admit(header, guard)
    }

    /// Feeds a received message into the inbox of its phase.
    pub fn receive<const N: usize>(&mut self, msg: &Message<N>) -> Result<(), InboxError> {
        self.consensus
            .receive(&self.dynamics, &mut self.solver, msg)
    }
}

/// Implements [`Inbox`] and [`Participant`] for `$ty`, a type through which `$agent` (of the
/// binding `$this`) reaches an [`Agent`], with `$local` (of `$this` and the round `$round`) as
/// its local update: every other call is the agent's own. The one body of both traits, for an
/// agent and for an agent with a [`LocalSolver`](super::LocalSolver)
/// ([`Agent::solving_with`]).
macro_rules! participant {
    (
        impl[$($generics:tt)*] $ty:ty where [$($bounds:tt)*],
        |$this:ident| $agent:expr,
        local_update: |$round:ident| $local:expr $(,)?
    ) => {
        impl<$($generics)*> Inbox for $ty
        where
            $($bounds)*
        {
            fn id(&self) -> u16 {
                let $this = self;
                $agent.id()
            }

            fn admit<const SENDERS: usize>(
                &self,
                header: &Header,
                guard: &mut ReplayGuard<SENDERS>,
            ) -> Result<(), InboxError> {
                let $this = self;
                $agent.admit(header, guard)
            }

            fn receive<const N: usize>(&mut self, msg: &Message<N>) -> Result<(), InboxError> {
                let $this = self;
                $agent.receive(msg)
            }

            fn receive_guarded<const N: usize, const SENDERS: usize>(
                &mut self,
                msg: &Message<N>,
                guard: &mut ReplayGuard<SENDERS>,
            ) -> Result<(), InboxError> {
                let $this = self;
                $agent.receive_guarded(msg, guard)
            }
        }

        impl<$($generics)*> Participant<S> for $ty
        where
            $($bounds)*
        {
            type State = [S; NX];
            type Control = [S; NU];

            fn begin_tick(&mut self, tick: u32, state: &[S; NX]) -> Result<(), SolveError> {
                let $this = self;
                $agent.begin_tick(tick, state).map(|_| ())
            }

            fn rounds(&self) -> usize {
                let $this = self;
                $agent.config().rounds
            }

            fn tick(&self) -> u32 {
                let $this = self;
                $agent.tick()
            }

            fn state_message<const N: usize>(
                &mut self,
                encoding: Encoding,
            ) -> Result<Message<N>, OutboxError> {
                let $this = self;
                $agent.state_message(encoding)
            }

            fn select_neighbours(&mut self) -> usize {
                let $this = self;
                $agent.select_neighbours();
                $agent.neighbours().count()
            }

            fn neighbour(&self, k: usize) -> Option<u16> {
                let $this = self;
                $agent.neighbours().nth(k)
            }

            fn local_update(&mut self, $round: u16) -> Result<SsStatus<S>, SolveError> {
                let $this = self;
                $local
            }

            fn copy_message<const N: usize>(
                &mut self,
                subject: u16,
                encoding: Encoding,
            ) -> Result<Option<Message<N>>, OutboxError> {
                let $this = self;
                $agent.copy_message(subject, encoding)
            }

            fn global_update(&mut self) -> u32 {
                let $this = self;
                $agent.global_update().1
            }

            fn global_message<const N: usize>(
                &mut self,
                encoding: Encoding,
            ) -> Result<Message<N>, OutboxError> {
                let $this = self;
                $agent.global_message(encoding)
            }

            fn dual_update(&mut self) -> Residual<S> {
                let $this = self;
                $agent.dual_update()
            }

            fn control(&self) -> [S; NU] {
                let $this = self;
                $agent.control()
            }
        }
    };
}
pub(super) use participant;

participant! {
    impl[S, D, const NX: usize, const NU: usize, const NO: usize, const B: usize, const H: usize,
        const M: usize] Agent<S, D, NX, NU, NO, B, H, M>
    where [S: Scalar, D: Dynamics<S, NX, NU>],
    |agent| agent,
    local_update: |round| agent.local_update(round),
}
