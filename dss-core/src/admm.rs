//! ADMM consensus between neighbouring agents: the "distributed" in distributed stochastic search
//! (paper Sec. III).
//!
//! Agent `i` optimises the augmented control sequence `[u_i, u^i_j for j in E_i]`: its own plan
//! (block 0 of the solver) and one *copy* per neighbour `j` (blocks 1..), its belief of `j`'s plan.
//! Each copy is rolled out from `j`'s state as heard at the start of the tick. The local cost is
//!
//! `L_i = J_i(x_i, u_i) + penalty * collisions(i, copies, obstacles)
//!        + sum_blocks sum_t [lam' (x - y) + rho/2 |x - y|^2 + xi' (u - z) + mu/2 |u - z|^2]`
//!
//! where `y_j, z_j` is agent `j`'s *global* (consensus) trajectory and `lam, xi` are the duals
//! agent `i` keeps for each block. One ADMM round, all agents in parallel:
//! 1. [`Agent::local_update`]: SS on `L_i`; then [`Agent::copy`] gives, for each neighbour `j`,
//!    the copy to send to `j`.
//! 2. [`Agent::hear_copy`] collects the copies others hold of `i`; [`Agent::global_update`] sets
//!    `y_i, z_i` to the mean of `i`'s own trajectory and those copies, to be broadcast.
//! 3. [`Agent::hear_global`] collects the neighbours' globals; [`Agent::dual_update`] does
//!    `lam += rho (x - y)`, `xi += mu (u - z)` for every block and reports the primal residual.
//!
//! The global is the plain mean of the copies. The paper's form, the mean of `copy + lam / rho`,
//! is the same here: with every dual starting at zero and updated against the same global, the
//! duals of the holders of one agent's trajectory sum to zero after every round.
//!
//! **Neighbourhood.** [`Agent::hear_state`] keeps, at most, the `B - 1` nearest agents within
//! `neighbour_radius` whose state it heard this tick; [`Agent::select_neighbours`] makes them the
//! neighbourhood of the tick. A neighbour that stays keeps its copy plan, global and duals (all
//! shifted by one step at each tick, like the warm start); a new neighbour's copy starts from
//! rest, with zero duals and no global until one arrives.
//!
//! **Loss.** Nothing here waits for a message. A copy of `i` that does not arrive in a round is
//! replaced by the last copy received from that holder while it is at most `max_age` ticks old,
//! then dropped from the mean; a missing global `y_j` is replaced by the last one received, also
//! aged out after `max_age` ticks, after which the block has no consensus term (the copy follows
//! only `i`'s own collision avoidance). A neighbour whose state message is lost stays a neighbour
//! for up to `max_age` ticks at its predicted state (the first step of its global, or of the
//! copy's plan when no global is fresh), then leaves the neighbourhood and *falls silent*: for
//! `silent_hold` ticks, or until it is heard again, the own plan treats its last heard position
//! as a standing agent (a robot that crashed or lost its radio is still there). The agent keeps
//! producing a plan whatever arrives.

use crate::cost::{agents_meet_lanes, TrackingCost};
use crate::dynamics::Dynamics;
use crate::error::{ConfigError, InboxError, SolveError};
use crate::noise::NoiseKey;
use crate::scalar::Scalar;
use crate::ss::{LaneScores, Rollout, Solver, SsConfig, SsStatus, LANES};
use heapless::Vec;

/// Settings of an ADMM agent. [`AgentConfig::new`] fills the documented defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AgentConfig<S, const NU: usize> {
    /// This agent's id (unique in the swarm).
    pub id: u16,
    /// Stochastic search per ADMM round (paper: 2 SS iterations, M = 1024, H = 30).
    pub ss: SsConfig<S, NU>,
    /// ADMM rounds per tick (paper: 50 unicycle, 20 Dubins, 40-50 quadcopter).
    pub rounds: usize,
    /// State penalty `rho` (paper: 0.2).
    pub rho: S,
    /// Control penalty `mu` (the paper gives one coefficient; default: `rho`).
    pub mu: S,
    /// Neighbourhood radius `delta` in metres. It should cover the closing distance over the
    /// horizon, about `2 v_max H dt`.
    pub neighbour_radius: S,
    /// Most neighbours to keep (the nearest), at most `B - 1` (default: `B - 1`, written as
    /// `usize::MAX`).
    pub max_neighbours: usize,
    /// Radius of every agent in metres: two agents collide when their centres come closer than
    /// twice this, checked continuously over each step.
    pub agent_radius: S,
    /// Extra clearance in metres the planner keeps between agents on top of the two radii
    /// (default 0.05): executed motion differs a little from the agreed plans, and a plan that
    /// grazes its neighbour at exactly `2 * agent_radius` collides in practice.
    pub safety_margin: S,
    /// Ticks a received copy or global stays usable when no newer one arrives (default 2).
    pub max_age: u32,
    /// Ticks a neighbour that fell silent (no state heard for more than `max_age` ticks) stays
    /// an obstacle at its last heard position, unless heard again first (default 500, 10 s at
    /// the paper's 0.02 s): a robot that crashed or lost its radio is still there.
    pub silent_hold: u32,
    /// Time step in seconds.
    pub dt: S,
}

impl<S: Scalar, const NU: usize> AgentConfig<S, NU> {
    /// A configuration with the paper's unicycle values for the ADMM part: 50 rounds,
    /// rho = mu = 0.2, delta = 2 m, agent radius 0.1 m, max age 2 ticks.
    pub fn new(id: u16, ss: SsConfig<S, NU>, dt: S) -> Self {
        Self {
            id,
            ss,
            rounds: 50,
            rho: S::from_f64(0.2),
            mu: S::from_f64(0.2),
            neighbour_radius: S::from_f64(2.0),
            max_neighbours: usize::MAX,
            agent_radius: S::from_f64(0.1),
            safety_margin: S::from_f64(0.05),
            max_age: 2,
            silent_hold: 500,
            dt,
        }
    }

    /// The all-zero configuration of an unconfigured agent ([`Agent::unconfigured`]). Not
    /// valid: no rounds, no horizon, no samples.
    const fn unset() -> Self {
        Self {
            id: 0,
            ss: SsConfig::unset(),
            rounds: 0,
            rho: S::ZERO,
            mu: S::ZERO,
            neighbour_radius: S::ZERO,
            max_neighbours: 0,
            agent_radius: S::ZERO,
            safety_margin: S::ZERO,
            max_age: 0,
            silent_hold: 0,
            dt: S::ZERO,
        }
    }

    fn validate(&self) -> Result<(), ConfigError> {
        if self.rounds == 0 {
            return Err(ConfigError::NotPositive { field: "rounds" });
        }
        let non_negative = |v: S| v.is_finite() && v >= S::ZERO;
        if !non_negative(self.rho) {
            return Err(ConfigError::Negative { field: "rho" });
        }
        if !non_negative(self.mu) {
            return Err(ConfigError::Negative { field: "mu" });
        }
        if !non_negative(self.neighbour_radius) {
            return Err(ConfigError::Negative {
                field: "neighbour_radius",
            });
        }
        if !non_negative(self.agent_radius) {
            return Err(ConfigError::Negative {
                field: "agent_radius",
            });
        }
        if !non_negative(self.safety_margin) {
            return Err(ConfigError::Negative {
                field: "safety_margin",
            });
        }
        if !self.dt.is_finite() || self.dt <= S::ZERO {
            return Err(ConfigError::NotPositive { field: "dt" });
        }
        Ok(())
    }
}

/// A trajectory over the horizon: states after steps 1..=H and the controls of steps 0..H.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trajectory<S, const NX: usize, const NU: usize, const H: usize> {
    /// `x[t]`: the state after step `t`.
    pub x: [[S; NX]; H],
    /// `u[t]`: the control of step `t`.
    pub u: [[S; NU]; H],
}

impl<S: Scalar, const NX: usize, const NU: usize, const H: usize> Trajectory<S, NX, NU, H> {
    /// All zeros.
    pub const fn zero() -> Self {
        Self {
            x: [[S::ZERO; NX]; H],
            u: [[S::ZERO; NU]; H],
        }
    }

    /// Rolls `controls` (the first `horizon` steps) out from `x0`.
    pub fn rollout<D: Dynamics<S, NX, NU>>(
        dynamics: &D,
        dt: S,
        x0: &[S; NX],
        controls: &[[S; NU]],
    ) -> Self {
        let mut traj = Self::zero();
        let mut x = *x0;
        for (t, u) in controls.iter().take(H).enumerate() {
            x = dynamics.step(&x, u, dt);
            traj.x[t] = x;
            traj.u[t] = *u;
        }
        traj
    }

    /// Drops step 0 and repeats the last step (the warm-start shift between ticks).
    pub fn shift(&mut self, horizon: usize) {
        let horizon = horizon.min(H);
        if horizon > 1 {
            self.x.copy_within(1..horizon, 0);
            self.u.copy_within(1..horizon, 0);
        }
    }

    fn is_finite(&self, horizon: usize) -> bool {
        self.x[..horizon.min(H)]
            .iter()
            .flatten()
            .all(|v| v.is_finite())
            && self.u[..horizon.min(H)]
                .iter()
                .flatten()
                .all(|v| v.is_finite())
    }
}

/// A neighbour that fell silent: an obstacle at its last heard position.
#[derive(Clone, Copy, Debug)]
struct Silent<S> {
    id: u16,
    position: [S; 3],
    /// Tick its state was last heard in.
    heard_tick: u32,
}

/// A value received from another agent, with the tick it was received in.
#[derive(Clone, Copy, Debug)]
struct Received<T> {
    value: T,
    tick: u32,
    /// Round of the tick in which it arrived.
    round: u16,
}

#[derive(Clone, Copy, Debug)]
struct Neighbour<S, const NX: usize, const NU: usize, const H: usize> {
    id: u16,
    /// Its state at the start of this tick, heard or (when its state message was lost) predicted:
    /// the copy's rollouts start there.
    x0: [S; NX],
    /// Tick in which its state was last heard.
    heard_tick: u32,
    /// Its state as last heard (not predicted).
    heard_x0: [S; NX],
    /// Its latest global, `y_j, z_j`.
    global: Option<Received<Trajectory<S, NX, NU, H>>>,
    /// This agent's duals for the copy of `j`.
    dual: Trajectory<S, NX, NU, H>,
    /// Whether the copy's plan has been set from `j`'s own global yet (a new neighbour's copy
    /// starts at rest and adopts the first global heard).
    seeded: bool,
}

#[derive(Clone, Copy, Debug)]
struct Heard<S, const NX: usize> {
    id: u16,
    x0: [S; NX],
    distance_sq: S,
    /// Tick the state was heard in (older for a neighbour carried over on a prediction).
    tick: u32,
}

/// Adds `entry` to the list of the `cap` (at most `B - 1`) nearest: a repeat replaces the earlier entry; when full, the
/// farthest is replaced if `entry` is nearer (ties: lower id wins, so that the result does not
/// depend on arrival order).
fn offer<S: Scalar, const NX: usize, const B: usize>(
    list: &mut Vec<Heard<S, NX>, B>,
    entry: Heard<S, NX>,
    cap: usize,
) {
    if let Some(existing) = list.iter_mut().find(|h| h.id == entry.id) {
        *existing = entry;
        return;
    }
    let cap = cap.min(B - 1);
    if cap == 0 {
        return;
    }
    if list.len() < cap {
        let _ = list.push(entry); // below capacity: cannot fail
        return;
    }
    let farthest = list
        .iter()
        .enumerate()
        .fold(None::<(usize, S, u16)>, |acc, (k, h)| match acc {
            Some((_, d, id)) if (d, id) >= (h.distance_sq, h.id) => acc,
            _ => Some((k, h.distance_sq, h.id)),
        });
    if let Some((k, d, id)) = farthest {
        if (entry.distance_sq, entry.id) < (d, id) {
            list[k] = entry;
        }
    }
}

/// The primal residual of a round, over the blocks that have a global: the consensus gap.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Residual<S> {
    /// `sqrt(sum over blocks and steps of |x - y|^2)`, in state units (metres for positions).
    pub states: S,
    /// `sqrt(sum over blocks and steps of |u - z|^2)`, in control units.
    pub controls: S,
}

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
    config: AgentConfig<S, NU>,
    dynamics: D,
    cost: TrackingCost<S, NX, NU, NO>,
    solver: Solver<S, NU, B, H, M>,
    tick: u32,
    x0: [S; NX],
    /// Agents heard this tick: the nearest within the radius, at most B - 1.
    heard: Vec<Heard<S, NX>, B>,
    /// The neighbourhood of this tick; neighbour `k` is solver block `k + 1`.
    neighbours: Vec<Neighbour<S, NX, NU, H>, B>,
    /// Former neighbours gone silent, held as obstacles (the nearest `B` when more).
    silent: Vec<Silent<S>, B>,
    /// This agent's own global `y_i, z_i` and duals.
    global: Trajectory<S, NX, NU, H>,
    has_global: bool,
    dual: Trajectory<S, NX, NU, H>,
    /// Copies of this agent's trajectory received from holders, by holder.
    held: Vec<(u16, Received<Trajectory<S, NX, NU, H>>), B>,
    /// Holders whose copies were dropped because `held` was full.
    dropped_copies: u32,
    round: u16,
    /// Sequence number of the next outgoing message.
    seq: u32,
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

    /// Starts a tick from the measured state: shifts the plans, globals and duals by one step
    /// (warm start) unless this is the first tick, and forgets the states heard last tick.
    /// Returns the state to broadcast for discovery.
    pub fn begin_tick(&mut self, tick: u32, state: &[S; NX]) -> Result<[S; NX], SolveError> {
        if !state.iter().all(|v| v.is_finite()) {
            return Err(SolveError::NonFiniteInput);
        }
        let horizon = self.config.ss.horizon;
        if tick != self.tick {
            // Each neighbour's predicted state for this tick, in case its state message is lost:
            // the first step of its global if fresh, else its copy's first step.
            for k in 0..self.neighbours.len() {
                let n = self.neighbours[k];
                let fresh = n
                    .global
                    .filter(|g| self.tick.wrapping_sub(g.tick) <= self.config.max_age);
                self.neighbours[k].x0 = match fresh {
                    Some(g) => g.value.x[0],
                    None => {
                        self.dynamics
                            .step(&n.x0, &self.solver.first_control(k + 1), self.config.dt)
                    }
                };
            }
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

    /// Discovery inbox: another agent's state at the start of this tick. Agents beyond the
    /// neighbour radius are ignored; when `B - 1` nearer ones are already known the farthest
    /// is replaced or the newcomer ignored, so that the nearest are kept.
    pub fn hear_state(&mut self, sender: u16, state: &[S; NX]) -> Result<(), InboxError> {
        if sender == self.config.id {
            return Err(InboxError::OwnId);
        }
        if !state.iter().all(|v| v.is_finite()) {
            return Err(InboxError::NonFinite);
        }
        self.silent.retain(|s| s.id != sender);
        if let Some(entry) = self.candidate(sender, state, self.tick) {
            offer(&mut self.heard, entry, self.config.max_neighbours);
        }
        Ok(())
    }

    /// A neighbour candidate at `state`, if within the neighbour radius.
    fn candidate(&self, id: u16, state: &[S; NX], tick: u32) -> Option<Heard<S, NX>> {
        let me = self.dynamics.position(&self.x0);
        let other = self.dynamics.position(state);
        let mut distance_sq = S::ZERO;
        for k in 0..3 {
            let d = other[k] - me[k];
            distance_sq += d * d;
        }
        let radius = self.config.neighbour_radius;
        (distance_sq <= radius * radius).then_some(Heard {
            id,
            x0: *state,
            distance_sq,
            tick,
        })
    }

    /// Fixes this tick's neighbourhood from the states heard (call after discovery, before the
    /// first round). Neighbours are ordered by id, so the result does not depend on the order in
    /// which states arrived.
    pub fn select_neighbours(&mut self) {
        let mut heard = self.heard.clone();
        // Neighbours whose state message was lost this tick stay, at their predicted state,
        // while their last state is at most `max_age` ticks old.
        let (tick, hold) = (self.tick, self.config.silent_hold);
        self.silent
            .retain(|s| tick.wrapping_sub(s.heard_tick) <= hold);
        for k in 0..self.neighbours.len() {
            let n = &self.neighbours[k];
            let (id, heard_tick, x0) = (n.id, n.heard_tick, n.x0);
            if heard.iter().any(|h| h.id == id) {
                continue;
            }
            if tick.wrapping_sub(heard_tick) > self.config.max_age {
                self.fall_silent(k);
                continue;
            }
            if let Some(entry) = self.candidate(id, &x0, heard_tick) {
                offer(&mut heard, entry, self.config.max_neighbours);
            }
        }
        heard.sort_unstable_by_key(|h| h.id);
        let rest = self.dynamics.rest_control();
        // The list is rearranged in place, each neighbour with its copy's plan (solver block
        // k + 1): a neighbour is over 1 KiB at H = 30, and a second list on the stack would be
        // the largest frame of a microcontroller's tick. First the neighbours that leave go
        // (the order does not matter yet).
        let mut k = 0;
        while k < self.neighbours.len() {
            if heard.iter().any(|h| h.id == self.neighbours[k].id) {
                k += 1;
            } else {
                let last = self.neighbours.len() - 1;
                self.neighbours.swap(k, last);
                self.solver.swap_blocks(k + 1, last + 1);
                self.neighbours.truncate(last);
            }
        }
        // Then slot k gets the k-th heard agent: a neighbour that stays keeps its copy plan,
        // global and duals; a new neighbour's copy starts at rest, with zero duals and no
        // global. Slots before k hold other ids, so a staying neighbour is found at k or later.
        for (k, h) in heard.iter().enumerate() {
            let previous = self.neighbours.iter().position(|n| n.id == h.id);
            match previous {
                Some(p) => {
                    self.neighbours.swap(k, p);
                    self.solver.swap_blocks(k + 1, p + 1);
                    let n = &mut self.neighbours[k];
                    if h.tick == tick {
                        n.heard_x0 = h.x0;
                    }
                    n.x0 = h.x0;
                    n.heard_tick = h.tick;
                }
                None => {
                    let neighbour = Neighbour {
                        id: h.id,
                        x0: h.x0,
                        heard_tick: h.tick,
                        heard_x0: h.x0,
                        global: None,
                        dual: Trajectory::zero(),
                        seeded: false,
                    };
                    // At most B - 1 neighbours stay and at most B - 1 are heard: this fits.
                    if self.neighbours.push(neighbour).is_ok() {
                        let last = self.neighbours.len() - 1;
                        self.neighbours.swap(k, last);
                        self.solver.swap_blocks(k + 1, last + 1);
                    }
                    self.solver.plan_mut(k + 1).fill(rest);
                }
            }
        }
        for k in self.neighbours.len() + 1..B {
            self.solver.reset_block(k, rest);
        }
        // Copies from agents that no longer hold one are aged out in `global_update`.
    }

    /// The neighbourhood of this tick, by id.
    pub fn neighbours(&self) -> impl Iterator<Item = u16> + '_ {
        self.neighbours.iter().map(|n| n.id)
    }

    /// Former neighbours gone silent and held as obstacles: `(id, last heard position)`.
    pub fn silent(&self) -> impl Iterator<Item = (u16, [S; 3])> + '_ {
        self.silent.iter().map(|s| (s.id, s.position))
    }

    /// Holds neighbour `k`, not heard for more than `max_age` ticks, as an obstacle at its last
    /// heard position; when the list is full the farthest entry makes room if it is nearer.
    fn fall_silent(&mut self, k: usize) {
        let n = &self.neighbours[k];
        let entry = Silent {
            id: n.id,
            position: self.dynamics.position(&n.heard_x0),
            heard_tick: n.heard_tick,
        };
        self.silent.retain(|s| s.id != n.id);
        let me = self.dynamics.position(&self.x0);
        let distance_sq = |p: &[S; 3]| {
            let mut d2 = S::ZERO;
            for k in 0..3 {
                let d = p[k] - me[k];
                d2 += d * d;
            }
            d2
        };
        if let Err(entry) = self.silent.push(entry) {
            let farthest = (0..self.silent.len()).fold(None::<(usize, S)>, |acc, k| {
                let d = distance_sq(&self.silent[k].position);
                match acc {
                    Some((_, best)) if best >= d => acc,
                    _ => Some((k, d)),
                }
            });
            if let Some((k, d)) = farthest {
                if distance_sq(&entry.position) < d {
                    self.silent[k] = entry;
                }
            }
        }
    }

    /// Phase 1 of a round: stochastic search on the augmented Lagrangian.
    pub fn local_update(&mut self, round: u16, seed: u64) -> Result<SsStatus<S>, SolveError> {
        self.round = round;
        let key = NoiseKey {
            seed,
            agent: self.config.id as u32,
            tick: self.tick,
            round: round as u32,
            iteration: 0,
        };
        let mut x0 = [[S::ZERO; NX]; B];
        let mut targets: [Option<&Trajectory<S, NX, NU, H>>; B] = [None; B];
        let mut duals = [&self.dual; B];
        x0[0] = self.x0;
        if self.has_global {
            targets[0] = Some(&self.global);
        }
        let (tick, max_age) = (self.tick, self.config.max_age);
        for (k, n) in self.neighbours.iter().enumerate() {
            x0[k + 1] = n.x0;
            targets[k + 1] = n
                .global
                .as_ref()
                .filter(|g| tick.wrapping_sub(g.tick) <= max_age)
                .map(|g| &g.value);
            duals[k + 1] = &n.dual;
        }
        let mut silent = [[S::ZERO; 3]; B];
        for (k, s) in self.silent.iter().enumerate() {
            silent[k] = s.position;
        }
        let problem = Augmented {
            dynamics: &self.dynamics,
            cost: &self.cost,
            config: &self.config,
            blocks: 1 + self.neighbours.len(),
            x0,
            targets,
            duals,
            silent: &silent[..self.silent.len()],
        };
        self.solver.solve(&problem, key)
    }

    fn fresh(&self, tick: u32) -> bool {
        self.tick.wrapping_sub(tick) <= self.config.max_age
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

    /// The copy this agent holds of neighbour `subject`: the state it was rolled out from and its
    /// controls over the horizon; `None` if `subject` is not a neighbour this tick.
    pub fn copy(&self, subject: u16) -> Option<([S; NX], &[[S; NU]])> {
        let k = self.neighbours.iter().position(|n| n.id == subject)?;
        Some((self.neighbours[k].x0, self.solver.plan(k + 1)))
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
        if sender == self.config.id {
            return Err(InboxError::OwnId);
        }
        let horizon = self.config.ss.horizon;
        if controls.len() != horizon {
            return Err(InboxError::WrongLength {
                expected: horizon,
                got: controls.len(),
            });
        }
        if !x0.iter().all(|v| v.is_finite()) || !controls.iter().flatten().all(|v| v.is_finite()) {
            return Err(InboxError::NonFinite);
        }
        let traj = Trajectory::rollout(&self.dynamics, self.config.dt, x0, controls);
        if !traj.is_finite(horizon) {
            return Err(InboxError::NonFinite);
        }
        let received = Received {
            value: traj,
            tick: self.tick,
            round: self.round,
        };
        if let Some((_, slot)) = self.held.iter_mut().find(|(id, _)| *id == sender) {
            *slot = received;
            return Ok(());
        }
        if self.held.push((sender, received)).is_err() {
            // Full: replace the oldest entry if it is stale, else count the drop.
            let oldest =
                (0..self.held.len()).min_by_key(|&k| (self.held[k].1.tick, self.held[k].1.round));
            match oldest {
                Some(k) if !self.fresh(self.held[k].1.tick) => self.held[k] = (sender, received),
                _ => self.dropped_copies += 1,
            }
        }
        Ok(())
    }

    /// Phase 2: the global `y_i, z_i` = the mean of this agent's own trajectory and the copies of
    /// it that are fresh (received within `max_age` ticks). Returns it, to be broadcast.
    ///
    /// Every copy is finite, but copies near the largest number (a faulty or hostile neighbour)
    /// can overflow the sum: then the mean is taken as a sum of scaled terms, and if even that
    /// is not finite the copies are left out (the global is the own trajectory, as with no
    /// copies). Inputs whose sum does not overflow take the plain sum, bit for bit as before.
    pub fn global_update(&mut self) -> (&Trajectory<S, NX, NU, H>, u32) {
        let horizon = self.config.ss.horizon;
        let own = self.own_trajectory();
        let mut sum = own;
        let mut count = 1u32;
        let tick = self.tick;
        let max_age = self.config.max_age;
        self.held
            .retain(|(_, c)| tick.wrapping_sub(c.tick) <= max_age);
        for (_, copy) in self.held.iter() {
            for t in 0..horizon {
                for k in 0..NX {
                    sum.x[t][k] += copy.value.x[t][k];
                }
                for k in 0..NU {
                    sum.u[t][k] += copy.value.u[t][k];
                }
            }
            count += 1;
        }
        let scale = S::ONE / S::from_u32(count);
        for t in 0..horizon {
            for k in 0..NX {
                self.global.x[t][k] = sum.x[t][k] * scale;
            }
            for k in 0..NU {
                self.global.u[t][k] = sum.u[t][k] * scale;
            }
        }
        if !self.global.is_finite(horizon) {
            self.global = self.scaled_mean(&own, scale);
        }
        if !self.global.is_finite(horizon) {
            self.global = own;
            count = 1;
        }
        // With no copy of this agent anywhere there is nothing to agree on: no consensus term for
        // the own block (it would only hold the plan back towards the previous round's).
        self.has_global = count > 1;
        (&self.global, count - 1)
    }

    /// The mean of `own` and the held copies as a sum of terms each scaled by `scale` first
    /// (no overflow of the sum of terms below the largest number; the fallback of
    /// [`Agent::global_update`]).
    fn scaled_mean(&self, own: &Trajectory<S, NX, NU, H>, scale: S) -> Trajectory<S, NX, NU, H> {
        let mut mean = Trajectory::zero();
        for t in 0..self.config.ss.horizon.min(H) {
            for k in 0..NX {
                mean.x[t][k] = own.x[t][k] * scale;
            }
            for k in 0..NU {
                mean.u[t][k] = own.u[t][k] * scale;
            }
            for (_, copy) in self.held.iter() {
                for k in 0..NX {
                    mean.x[t][k] += copy.value.x[t][k] * scale;
                }
                for k in 0..NU {
                    mean.u[t][k] += copy.value.u[t][k] * scale;
                }
            }
        }
        mean
    }

    /// Phase 3 inbox: neighbour `sender`'s global. Ignored (Ok) if `sender` is not a neighbour
    /// this tick.
    pub fn hear_global(
        &mut self,
        sender: u16,
        global: &Trajectory<S, NX, NU, H>,
    ) -> Result<(), InboxError> {
        if sender == self.config.id {
            return Err(InboxError::OwnId);
        }
        if !global.is_finite(self.config.ss.horizon) {
            return Err(InboxError::NonFinite);
        }
        let (tick, round) = (self.tick, self.round);
        let horizon = self.config.ss.horizon;
        if let Some(k) = self.neighbours.iter().position(|n| n.id == sender) {
            let n = &mut self.neighbours[k];
            n.global = Some(Received {
                value: *global,
                tick,
                round,
            });
            if !n.seeded {
                // A new neighbour's copy adopts its announced plan instead of "at rest".
                n.seeded = true;
                let plan = self.solver.plan_mut(k + 1);
                plan.copy_from_slice(&global.u[..horizon]);
                if let Some(bounds) = &self.config.ss.bounds {
                    plan.iter_mut().for_each(|u| bounds.clamp(u));
                }
            }
        }
        Ok(())
    }

    /// Phase 3: the dual update for every block with a (fresh) global; returns the primal
    /// residual.
    pub fn dual_update(&mut self) -> Residual<S> {
        let horizon = self.config.ss.horizon;
        let (rho, mu) = (self.config.rho, self.config.mu);
        let mut residual_sq = (S::ZERO, S::ZERO);
        let own = self.own_trajectory();
        let mut add = |(a, b): (S, S)| {
            residual_sq.0 += a;
            residual_sq.1 += b;
        };
        if self.has_global {
            add(dual_step(
                &mut self.dual,
                &own,
                &self.global,
                rho,
                mu,
                horizon,
            ));
        }
        for k in 0..self.neighbours.len() {
            let n = self.neighbours[k];
            let Some(global) = n.global.filter(|g| self.fresh(g.tick)) else {
                continue;
            };
            let copy = Trajectory::rollout(
                &self.dynamics,
                self.config.dt,
                &n.x0,
                self.solver.plan(k + 1),
            );
            add(dual_step(
                &mut self.neighbours[k].dual,
                &copy,
                &global.value,
                rho,
                mu,
                horizon,
            ));
        }
        Residual {
            states: residual_sq.0.sqrt(),
            controls: residual_sq.1.sqrt(),
        }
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

/// Sets every state and control of `traj` to zero, in place.
fn zero_trajectory<S: Scalar, const NX: usize, const NU: usize, const H: usize>(
    traj: &mut Trajectory<S, NX, NU, H>,
) {
    traj.x.fill([S::ZERO; NX]);
    traj.u.fill([S::ZERO; NU]);
}

/// `dual += (rho (x - y), mu (u - z))`; returns `(sum |x - y|^2, sum |u - z|^2)`.
fn dual_step<S: Scalar, const NX: usize, const NU: usize, const H: usize>(
    dual: &mut Trajectory<S, NX, NU, H>,
    traj: &Trajectory<S, NX, NU, H>,
    global: &Trajectory<S, NX, NU, H>,
    rho: S,
    mu: S,
    horizon: usize,
) -> (S, S) {
    let (mut sx, mut su) = (S::ZERO, S::ZERO);
    for t in 0..horizon.min(H) {
        for k in 0..NX {
            let d = traj.x[t][k] - global.x[t][k];
            dual.x[t][k] += rho * d;
            sx += d * d;
        }
        for k in 0..NU {
            let d = traj.u[t][k] - global.u[t][k];
            dual.u[t][k] += mu * d;
            su += d * d;
        }
    }
    (sx, su)
}

/// The local problem of one ADMM round: own block and copies, rolled out side by side.
struct Augmented<
    'a,
    S,
    D,
    const NX: usize,
    const NU: usize,
    const NO: usize,
    const B: usize,
    const H: usize,
> {
    dynamics: &'a D,
    cost: &'a TrackingCost<S, NX, NU, NO>,
    config: &'a AgentConfig<S, NU>,
    blocks: usize,
    x0: [[S; NX]; B],
    /// Global of each block, if one is known.
    targets: [Option<&'a Trajectory<S, NX, NU, H>>; B],
    duals: [&'a Trajectory<S, NX, NU, H>; B],
    /// Silent former neighbours: static agents at these positions.
    silent: &'a [[S; 3]],
}

impl<S, D, const NX: usize, const NU: usize, const NO: usize, const B: usize, const H: usize>
    Rollout<S, NU, B> for Augmented<'_, S, D, NX, NU, NO, B, H>
where
    S: Scalar,
    D: Dynamics<S, NX, NU>,
{
    type State = [[[S; LANES]; NX]; B];

    fn blocks(&self) -> usize {
        self.blocks
    }

    fn check_input(&self) -> Result<(), SolveError> {
        if self.x0[..self.blocks]
            .iter()
            .flatten()
            .all(|v| v.is_finite())
        {
            Ok(())
        } else {
            Err(SolveError::NonFiniteInput)
        }
    }

    fn initial(&self) -> Self::State {
        self.x0.map(|x| x.map(|v| [v; LANES]))
    }

    #[inline(always)]
    fn step(
        &self,
        t: usize,
        state: &mut Self::State,
        u: &[[[S; LANES]; NU]; B],
        scores: &mut LaneScores<S>,
    ) {
        let before = self.dynamics.position_lanes(&state[0]);
        self.dynamics
            .step_lanes(&mut state[0], &u[0], self.config.dt);
        // Own tracking cost and obstacles.
        scores.add_costs(&self.cost.stage_lanes(&state[0], &u[0]));
        let after = self.dynamics.position_lanes(&state[0]);
        if !self.cost.obstacles().is_empty() {
            self.cost
                .add_obstacle_hits_lanes(&before, &after, &mut scores.collisions);
        }
        // Collisions with each copy, continuously over the step (relative motion is linear).
        let reach = self.config.agent_radius + self.config.agent_radius + self.config.safety_margin;
        for b in 1..self.blocks {
            let before_copy = self.dynamics.position_lanes(&state[b]);
            self.dynamics
                .step_lanes(&mut state[b], &u[b], self.config.dt);
            let after_copy = self.dynamics.position_lanes(&state[b]);
            let hits = agents_meet_lanes(&before, &after, &before_copy, &after_copy, reach);
            for l in 0..LANES {
                scores.collisions[l] = scores.collisions[l].saturating_add(hits[l] as u32);
            }
        }
        // Silent former neighbours stand still where they were last heard.
        for p in self.silent {
            let at = p.map(|v| [v; LANES]);
            let hits = agents_meet_lanes(&before, &after, &at, &at, reach);
            for l in 0..LANES {
                scores.collisions[l] = scores.collisions[l].saturating_add(hits[l] as u32);
            }
        }
        // Consensus terms: lam' (x - y) + rho/2 |x - y|^2 + xi' (u - z) + mu/2 |u - z|^2.
        let half = S::from_f64(0.5);
        let (half_rho, half_mu) = (half * self.config.rho, half * self.config.mu);
        for b in 0..self.blocks {
            let Some(target) = self.targets[b] else {
                continue;
            };
            let dual = self.duals[b];
            let mut term = [S::ZERO; LANES];
            for k in 0..NX {
                let (y, lam) = (target.x[t][k], dual.x[t][k]);
                for l in 0..LANES {
                    let d = state[b][k][l] - y;
                    term[l] += d * (lam + half_rho * d);
                }
            }
            for k in 0..NU {
                let (z, xi) = (target.u[t][k], dual.u[t][k]);
                for l in 0..LANES {
                    let d = u[b][k][l] - z;
                    term[l] += d * (xi + half_mu * d);
                }
            }
            scores.add_costs(&term);
        }
    }

    fn terminal(&self, state: &Self::State, scores: &mut LaneScores<S>) {
        scores.add_costs(&self.cost.terminal_lanes(&state[0]));
    }
}
