//! Centralised MPC: one stochastic search over the joint controls of a whole swarm, the
//! baseline the distributed [`Agent`](crate::Agent) is compared with (paper Sec. IV).
//!
//! Every agent is one control block of the solver; a joint sample is scored by the sum of the
//! agents' tracking costs and by the collisions of every agent with the obstacles and with every
//! other agent, checked continuously over each step as the [`Agent`](crate::Agent) checks its
//! copies. With dss-core's `interaction` feature the planner takes the agent's interaction
//! options too (a planning step of several control ticks, the soft interaction terms, contacts
//! counted only while closing in; docs/interaction.md); without it it refuses them.

use crate::cost::{collision_reach, TrackingCost};
use crate::dynamics::Dynamics;
use crate::error::{require_non_negative, require_positive, ConfigError, SolveError};
use crate::interaction::{require_feature, Interaction};
use crate::noise::NoiseKey;
use crate::scalar::Scalar;
use crate::ss::{LaneScores, Rollout, Solver, SsConfig, SsStatus, LANES};
use heapless::Vec;

/// Receding-horizon control of up to `N` agents at once (`NO` obstacles per agent, horizon
/// `H`, `M` joint samples). The agents share one robot model `D`.
#[derive(Clone, Debug)]
pub struct JointMpc<
    S,
    D,
    const NX: usize,
    const NU: usize,
    const NO: usize,
    const N: usize,
    const H: usize,
    const M: usize,
> {
    dynamics: D,
    /// One tracking cost per agent; its `agent_radius` is the agent's size.
    costs: Vec<TrackingCost<S, NX, NU, NO>, N>,
    dt: S,
    safety_margin: S,
    ticks_per_step: u32,
    interaction: Interaction<S>,
    escape_contacts: bool,
    solver: Solver<S, NU, N, H, M>,
}

impl<
        S,
        D,
        const NX: usize,
        const NU: usize,
        const NO: usize,
        const N: usize,
        const H: usize,
        const M: usize,
    > JointMpc<S, D, NX, NU, NO, N, H, M>
where
    S: Scalar,
    D: Dynamics<S, NX, NU>,
{
    /// Validates everything and starts every agent's plan from the robot's rest control. There
    /// are as many agents as `costs`; `dt` is the planning step; `safety_margin` is the
    /// clearance kept between two agents on top of their radii, as in
    /// [`AgentConfig::safety_margin`](crate::AgentConfig). One control tick per planning step,
    /// no interaction terms, the plain swept contact test: the paper's method (see
    /// [`JointMpc::with_planning_step`] and [`JointMpc::with_interaction`]).
    pub fn new(
        dynamics: D,
        costs: &[TrackingCost<S, NX, NU, NO>],
        dt: S,
        safety_margin: S,
        config: SsConfig<S, NU>,
    ) -> Result<Self, ConfigError> {
        require_positive("dt", dt)?;
        require_non_negative("safety_margin", safety_margin)?;
        if costs.is_empty() {
            return Err(ConfigError::NotPositive { field: "agents" });
        }
        let costs = Vec::from_slice(costs).map_err(|_| ConfigError::ExceedsCapacity {
            field: "agents",
            value: costs.len(),
            capacity: N,
        })?;
        for cost in &costs {
            cost.validate()?;
        }
        let solver = Solver::at_rest(config, dynamics.rest_control())?;
        Ok(Self {
            dynamics,
            costs,
            dt,
            safety_margin,
            ticks_per_step: 1,
            interaction: Interaction::OFF,
            escape_contacts: false,
            solver,
        })
    }

    /// The same planner with a planning step of `ticks_per_step` control ticks, as
    /// [`AgentConfig::ticks_per_step`](crate::AgentConfig): `dt` stays the rollouts' step, the
    /// plans advance one step every `ticks_per_step` ticks ([`JointMpc::end_tick`]). Anything
    /// but 1 needs dss-core's `interaction` feature.
    pub fn with_planning_step(mut self, ticks_per_step: u32) -> Result<Self, ConfigError> {
        if ticks_per_step == 0 {
            return Err(ConfigError::NotPositive {
                field: "ticks_per_step",
            });
        }
        require_feature(ticks_per_step == 1, "ticks_per_step")?;
        self.ticks_per_step = ticks_per_step;
        Ok(self)
    }

    /// The same planner with the soft `interaction` terms added for every pair of agents and,
    /// if `escape_contacts`, contacts counted only while a pair closes in
    /// ([`closing_contact_lanes`](crate::interaction::closing_contact_lanes)), as
    /// [`AgentConfig::interaction`](crate::AgentConfig) and
    /// [`AgentConfig::escape_contacts`](crate::AgentConfig) do for an agent. Anything but
    /// [`Interaction::OFF`] and `false` needs dss-core's `interaction` feature.
    pub fn with_interaction(
        mut self,
        interaction: Interaction<S>,
        escape_contacts: bool,
    ) -> Result<Self, ConfigError> {
        interaction.validate()?;
        require_feature(
            !interaction.is_on() && !escape_contacts,
            "interaction, escape_contacts",
        )?;
        self.interaction = interaction;
        self.escape_contacts = escape_contacts;
        Ok(self)
    }

    /// The number of agents.
    pub fn agents(&self) -> usize {
        self.costs.len()
    }

    /// Plans all agents from their measured `states` (one per agent, in the order of the
    /// costs). Read the controls with [`JointMpc::control`], then end the tick with
    /// [`JointMpc::end_tick`].
    pub fn solve(&mut self, states: &[[S; NX]], key: NoiseKey) -> Result<SsStatus<S>, SolveError> {
        if states.len() != self.costs.len() {
            return Err(SolveError::StateCount {
                expected: self.costs.len(),
                got: states.len(),
            });
        }
        let joint = Joint {
            dynamics: &self.dynamics,
            costs: &self.costs,
            x0: states,
            dt: self.dt,
            safety_margin: self.safety_margin,
            interaction: self.interaction,
            escape_contacts: self.escape_contacts,
        };
        self.solver.solve(&joint, key)
    }

    /// The control agent `agent` applies now: the first step of its plan (zero for an index
    /// beyond the agents).
    pub fn control(&self, agent: usize) -> [S; NU] {
        self.solver.first_control(agent)
    }

    /// Agent `agent`'s plan over the horizon (empty beyond the agents).
    pub fn plan(&self, agent: usize) -> &[[S; NU]] {
        self.solver.plan(agent)
    }

    /// Ends control tick `tick` (counted from 0): when it completes a planning step (every
    /// `ticks_per_step` ticks, every tick by default) the applied step of every plan is dropped,
    /// the warm start of the next step.
    pub fn end_tick(&mut self, tick: u32) {
        let per_step = match cfg!(feature = "interaction") {
            true => self.ticks_per_step,
            false => 1,
        };
        if tick % per_step == per_step - 1 {
            self.solver.shift();
        }
    }

    /// The robot model.
    pub fn dynamics(&self) -> &D {
        &self.dynamics
    }

    /// The solver (configuration and plans).
    pub fn solver(&self) -> &Solver<S, NU, N, H, M> {
        &self.solver
    }
}

/// The joint problem of one tick: every agent's block rolled out side by side.
struct Joint<'a, S, D, const NX: usize, const NU: usize, const NO: usize> {
    dynamics: &'a D,
    costs: &'a [TrackingCost<S, NX, NU, NO>],
    x0: &'a [[S; NX]],
    dt: S,
    safety_margin: S,
    interaction: Interaction<S>,
    escape_contacts: bool,
}

impl<S, D, const NX: usize, const NU: usize, const NO: usize, const N: usize> Rollout<S, NU, N>
    for Joint<'_, S, D, NX, NU, NO>
where
    S: Scalar,
    D: Dynamics<S, NX, NU>,
{
    type State = [[[S; LANES]; NX]; N];

    fn blocks(&self) -> usize {
        self.x0.len()
    }

    fn check_input(&self) -> Result<(), SolveError> {
        if self.x0.iter().flatten().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(SolveError::NonFiniteInput)
        }
    }

    fn initial(&self) -> Self::State {
        let mut s = [[[S::ZERO; LANES]; NX]; N];
        for (b, x) in self.x0.iter().enumerate().take(N) {
            s[b] = x.map(|v| [v; LANES]);
        }
        s
    }

    fn step(
        &self,
        _t: usize,
        state: &mut Self::State,
        u: &[[[S; LANES]; NU]; N],
        scores: &mut LaneScores<S>,
    ) {
        let n = self.x0.len();
        let mut before = [[[S::ZERO; LANES]; 3]; N];
        let mut after = [[[S::ZERO; LANES]; 3]; N];
        for b in 0..n {
            before[b] = self.dynamics.position_lanes(&state[b]);
            self.dynamics.step_lanes(&mut state[b], &u[b], self.dt);
            after[b] = self.dynamics.position_lanes(&state[b]);
            scores.add_costs(&self.costs[b].stage_lanes(&state[b], &u[b]));
            if !self.costs[b].obstacles().is_empty() {
                self.costs[b].add_obstacle_hits_lanes(
                    &before[b],
                    &after[b],
                    &mut scores.collisions,
                );
            }
        }
        for a in 0..n {
            for b in a + 1..n {
                let reach = collision_reach(
                    self.costs[a].agent_radius,
                    self.costs[b].agent_radius,
                    self.safety_margin,
                );
                let (own, other) = ((&before[a], &after[a]), (&before[b], &after[b]));
                let escape = self.escape_contacts;
                self.interaction
                    .add_pair_lanes(escape, own, other, reach, scores);
            }
        }
    }

    fn terminal(&self, state: &Self::State, scores: &mut LaneScores<S>) {
        for b in 0..self.x0.len() {
            scores.add_costs(&self.costs[b].terminal_lanes(&state[b]));
        }
    }
}
