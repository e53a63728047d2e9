//! The settings of an ADMM agent and their validation.

use super::approach::Selection;
use crate::error::{require_non_negative, require_positive, ConfigError};
use crate::interaction::{require_feature, Interaction};
use crate::scalar::Scalar;
use crate::ss::SsConfig;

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
    /// Most neighbours to keep, at most `B - 1` (default: `B - 1`, written as `usize::MAX`).
    pub max_neighbours: usize,
    /// Which of the agents heard within `neighbour_radius` become neighbours (default
    /// [`Selection::Nearest`]: the `max_neighbours` nearest).
    pub selection: Selection<S>,
    /// Extra clearance in metres the planner keeps between agents on top of the two radii
    /// (default 0.05): executed motion differs a little from the agreed plans, and a plan that
    /// grazes its neighbour at exactly twice the radius collides in practice. The radius of every
    /// agent is the cost's [`agent_radius`](crate::TrackingCost::agent_radius).
    pub safety_margin: S,
    /// Seed of the sampling noise (default 0): with the agent id, the tick and the round it keys
    /// the noise of every [`Agent::local_update`](crate::Agent::local_update).
    pub seed: u64,
    /// Ticks a received copy or global stays usable when no newer one arrives (default 2).
    pub max_age: u32,
    /// Ticks a neighbour that fell silent (no state heard for more than `max_age` ticks) stays
    /// an obstacle at its last heard position, unless heard again first (default 500, 10 s at
    /// the paper's 0.02 s): a robot that crashed or lost its radio is still there.
    pub silent_hold: u32,
    /// Planning step in seconds: the rollouts' Euler step. The plan's first step is applied for
    /// `ticks_per_step` control ticks, so the horizon covers `H * dt` seconds whatever the
    /// control period.
    pub dt: S,
    /// Control ticks per planning step (default 1: the paper, planning at the control period).
    /// With `k > 1` the control period is `dt / k`; the agent still plans every tick, and its
    /// plans, globals and duals shift by one step every `k` ticks.
    pub ticks_per_step: u32,
    /// Soft interaction terms between agents (default [`Interaction::OFF`], the paper's cost).
    pub interaction: Interaction<S>,
    /// Whether the own plan must also stay clear of each neighbour's announced global
    /// trajectory, not only of the copy this agent proposes for it (default `false`: the
    /// paper). The copies are free variables held to the globals only by `rho`, so with few
    /// rounds each agent can plan that the other gives way and both drive on; checking the
    /// announced plans too makes each agent keep clear of what the other said it would do.
    pub avoid_globals: bool,
    /// Whether a pair of agents already within the planning reach counts as colliding only
    /// while it closes in ([`crate::interaction::closing_contact_lanes`]; default `false`: the
    /// paper's test, every step in contact counts).
    pub escape_contacts: bool,
    /// How far a trajectory heard from another agent may lie from the state it starts from, in
    /// each state component and in the state's units (metres, radians, metres per second;
    /// default 100): a copy of this agent whose states lie farther than this from this agent's
    /// own state, or whose controls lie farther outside the control bounds, is refused as
    /// [`InboxError::Implausible`](crate::InboxError::Implausible), and so is a neighbour's
    /// global measured against the neighbour's heard state. An honest trajectory moves a robot
    /// a few metres over a horizon; the bound keeps one faulty or hostile neighbour from
    /// overflowing the consensus terms (which would freeze the plan) and limits how far it can
    /// move this agent's global: by at most `2 max_deviation / n` per component, `n` the
    /// number of trajectories averaged.
    pub max_deviation: S,
}

impl<S: Scalar, const NU: usize> AgentConfig<S, NU> {
    /// A configuration with the paper's unicycle values for the ADMM part: 50 rounds,
    /// rho = mu = 0.2, delta = 2 m, max age 2 ticks; seed 0.
    pub fn new(id: u16, ss: SsConfig<S, NU>, dt: S) -> Self {
        Self {
            id,
            ss,
            rounds: 50,
            rho: S::from_f64(0.2),
            mu: S::from_f64(0.2),
            neighbour_radius: S::from_f64(2.0),
            max_neighbours: usize::MAX,
            selection: Selection::Nearest,
            safety_margin: S::from_f64(0.05),
            seed: 0,
            max_age: 2,
            silent_hold: 500,
            dt,
            ticks_per_step: 1,
            interaction: Interaction::OFF,
            avoid_globals: false,
            escape_contacts: false,
            max_deviation: S::from_f64(100.0),
        }
    }

    /// The all-zero configuration of an unconfigured agent ([`Agent::unconfigured`]). Not
    /// valid: no rounds, no horizon, no samples.
    pub(super) const fn unset() -> Self {
        Self {
            id: 0,
            ss: SsConfig::unset(),
            rounds: 0,
            rho: S::ZERO,
            mu: S::ZERO,
            neighbour_radius: S::ZERO,
            max_neighbours: 0,
            selection: Selection::Nearest,
            safety_margin: S::ZERO,
            seed: 0,
            max_age: 0,
            silent_hold: 0,
            dt: S::ZERO,
            ticks_per_step: 0,
            interaction: Interaction::OFF,
            avoid_globals: false,
            escape_contacts: false,
            max_deviation: S::ZERO,
        }
    }

    /// The control period in seconds: the planning step `dt` over the control ticks it spans
    /// ([`AgentConfig::ticks_per_step`]; always `dt` without the `interaction` feature).
    pub(super) fn control_period(&self) -> S {
        match self.ticks_per_step {
            _ if !cfg!(feature = "interaction") => self.dt,
            0 | 1 => self.dt,
            k => self.dt / S::from_u32(k),
        }
    }

    pub(super) fn validate(&self) -> Result<(), ConfigError> {
        if self.rounds == 0 {
            return Err(ConfigError::NotPositive { field: "rounds" });
        }
        require_non_negative("rho", self.rho)?;
        require_non_negative("mu", self.mu)?;
        require_non_negative("neighbour_radius", self.neighbour_radius)?;
        require_non_negative("safety_margin", self.safety_margin)?;
        require_positive("max_deviation", self.max_deviation)?;
        require_positive("dt", self.dt)?;
        if self.ticks_per_step == 0 {
            return Err(ConfigError::NotPositive {
                field: "ticks_per_step",
            });
        }
        self.interaction.validate()?;
        self.selection.validate()?;
        let published = self.ticks_per_step == 1
            && self.selection.is_published()
            && !self.interaction.is_on()
            && !self.avoid_globals
            && !self.escape_contacts;
        require_feature(
            published,
            "ticks_per_step, interaction, selection, avoid_globals, escape_contacts",
        )
    }
}
