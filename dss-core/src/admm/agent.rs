//! The ADMM agent: its state, construction and reset, the start of a tick and the plan it
//! gives. The phases of a round live with the state they work on: [`neighbours`](super::neighbours),
//! [`copies`](super::copies) and [`lagrangian`](super::lagrangian).

use super::approach::Watched;
use super::config::AgentConfig;
use super::copies::Received;
use super::neighbours::{Heard, Neighbour, Silent};
use super::trajectory::{zero_trajectory, Trajectory};
use crate::cost::TrackingCost;
use crate::dynamics::Dynamics;
use crate::error::{ConfigError, SolveError};
use crate::scalar::Scalar;
use crate::ss::Solver;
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
    pub(super) config: AgentConfig<S, NU>,
    pub(super) dynamics: D,
    pub(super) cost: TrackingCost<S, NX, NU, NO>,
    pub(super) solver: Solver<S, NU, B, H, M>,
    pub(super) tick: u32,
    pub(super) x0: [S; NX],
    /// Agents heard this tick: the nearest within the radius, at most B - 1.
    pub(super) heard: Vec<Heard<S, NX>, B>,
    /// The neighbourhood of this tick; neighbour `k` is solver block `k + 1`.
    pub(super) neighbours: Vec<Neighbour<S, NX, NU, H>, B>,
    /// Former neighbours gone silent, held as obstacles (the nearest `B` when more).
    pub(super) silent: Vec<Silent<S>, B>,
    /// The last globals of agents heard this tick that are not neighbours (approach selection).
    pub(super) watched: Watched<S, NX, NU, H, B>,
    /// This agent's own global `y_i, z_i` and duals.
    pub(super) global: Trajectory<S, NX, NU, H>,
    pub(super) has_global: bool,
    pub(super) dual: Trajectory<S, NX, NU, H>,
    /// Copies of this agent's trajectory received from holders, by holder.
    pub(super) held: Vec<(u16, Received<Trajectory<S, NX, NU, H>>), B>,
    /// Holders whose copies were dropped because `held` was full.
    pub(super) dropped_copies: u32,
    pub(super) round: u16,
    /// Sequence number of the next outgoing message.
    pub(super) seq: u32,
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
            config: AgentConfig::unset(),
            dynamics,
            cost: TrackingCost::new([S::ZERO; NX], [S::ZERO; NX], [S::ZERO; NU], [S::ZERO; NX]),
            solver: Solver::unconfigured(),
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
        cost.validate()?;
        self.solver.configure(config.ss)?;
        self.solver.reset(self.dynamics.rest_control());
        self.config = config;
        self.cost = cost;
        self.tick = 0;
        self.x0 = [S::ZERO; NX];
        self.heard.clear();
        self.neighbours.clear();
        self.silent.clear();
        self.watched.clear();
        zero_trajectory(&mut self.global);
        self.has_global = false;
        zero_trajectory(&mut self.dual);
        self.held.clear();
        self.dropped_copies = 0;
        self.round = 0;
        self.seq = 0;
        Ok(())
    }

    /// This agent's id.
    pub fn id(&self) -> u16 {
        self.config.id
    }

    /// The configuration.
    pub fn config(&self) -> &AgentConfig<S, NU> {
        &self.config
    }

    /// The current tick (set by [`Agent::begin_tick`]).
    pub fn tick(&self) -> u32 {
        self.tick
    }

    /// The current ADMM round (set by [`Agent::local_update`]).
    pub fn round(&self) -> u16 {
        self.round
    }

    /// The state of this tick (set by [`Agent::begin_tick`]).
    pub fn state(&self) -> &[S; NX] {
        &self.x0
    }

    /// Takes the next outgoing sequence number (per sender, wrapping).
    pub fn next_seq(&mut self) -> u32 {
        let seq = self.seq;
        self.seq = self.seq.wrapping_add(1);
        seq
    }

    /// The robot's tracking cost (goal, weights, obstacles).
    pub fn cost(&self) -> &TrackingCost<S, NX, NU, NO> {
        &self.cost
    }

    /// The robot model.
    pub fn dynamics(&self) -> &D {
        &self.dynamics
    }

    /// The control period: the planning step over the control ticks it spans.
    fn control_dt(&self) -> S {
        match self.config.ticks_per_step {
            _ if !cfg!(feature = "interaction") => self.config.dt,
            0 | 1 => self.config.dt,
            k => self.config.dt / S::from_u32(k),
        }
    }

    /// Starts a tick from the measured state: shifts the plans, globals and duals by one step
    /// (warm start) unless this is the first tick, and forgets the states heard last tick.
    /// Returns the state to broadcast for discovery.
    pub fn begin_tick(&mut self, tick: u32, state: &[S; NX]) -> Result<[S; NX], SolveError> {
        if !state.iter().all(|v| v.is_finite()) {
            return Err(SolveError::NonFiniteInput);
        }
        let horizon = self.config.ss.horizon;
        // At least 1: the all-zero unconfigured agent (a `static` in `.bss`) holds 0.
        let per_step = match cfg!(feature = "interaction") {
            true => self.config.ticks_per_step.max(1),
            false => 1,
        };
        if tick != self.tick {
            // Each neighbour's predicted state for this tick, in case its state message is lost:
            // the first step of its global if fresh, else its copy's first step (one control
            // tick of it when a planning step spans several).
            for k in 0..self.neighbours.len() {
                let n = self.neighbours[k];
                let fresh = n
                    .global
                    .filter(|g| self.tick.wrapping_sub(g.tick) <= self.config.max_age);
                self.neighbours[k].x0 = match fresh {
                    Some(g) if per_step == 1 => g.value.x[0],
                    Some(g) => self.dynamics.step(&n.x0, &g.value.u[0], self.control_dt()),
                    None => self.dynamics.step(
                        &n.x0,
                        &self.solver.first_control(k + 1),
                        self.control_dt(),
                    ),
                };
            }
        }
        // The plans advance one planning step every `ticks_per_step` ticks.
        let shift = tick / per_step != self.tick / per_step;
        let max_age = self.config.max_age;
        self.watched
            .advance(tick, max_age, shift.then_some(horizon));
        if shift {
            self.solver.shift();
            self.global.shift(horizon);
            for n in self.neighbours.iter_mut() {
                if let Some(g) = n.global.as_mut() {
                    g.value.shift(horizon);
                }
            }
            for (_, c) in self.held.iter_mut() {
                c.value.shift(horizon);
            }
        }
        // Duals restart every tick. The sampled search never drives the residual to zero, so
        // duals carried across ticks would random-walk and, once neighbours leave, keep pushing
        // the plan off its optimum by -lam / rho.
        self.dual = Trajectory::zero();
        for n in self.neighbours.iter_mut() {
            n.dual = Trajectory::zero();
        }
        self.tick = tick;
        self.x0 = *state;
        self.heard.clear();
        self.round = 0;
        Ok(*state)
    }

    /// This agent's current own trajectory (its plan rolled out from its state).
    pub fn own_trajectory(&self) -> Trajectory<S, NX, NU, H> {
        Trajectory::rollout(
            &self.dynamics,
            self.config.dt,
            &self.x0,
            self.solver.plan(0),
        )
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
        &self.global
    }

    /// Copies dropped because the holder table was full.
    pub fn dropped_copies(&self) -> u32 {
        self.dropped_copies
    }
}
