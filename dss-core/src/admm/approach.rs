//! Neighbour selection by predicted closest approach ([`Selection::Approach`]).
//!
//! The nearest agents are not always the ones that matter. Two agents that pass each other
//! and drive apart stay near for a while; coupled by ADMM they keep negotiating over plans that
//! never meet, and each holds the other back (on circle-8 the final approach closes at x0.75
//! per 0.2 s in the swarm against x0.55 alone, docs/interaction.md). Meanwhile an agent that
//! comes fast from beyond the `max_neighbours` nearest is never checked at all.
//!
//! With approach selection the agent keeps the last announced global of every agent it hears
//! within the neighbour radius (its neighbours' in the neighbour table, the others' in a small
//! *watched* table), and at the start of each tick predicts, for each of them, the closest
//! approach over the horizon between its own plan and the other's announced one (continuous
//! per step: relative motion over one step is linear). The neighbourhood is the agents that
//! come within `radius` metres, the nearest now first, at most `max_neighbours`; an agent
//! whose plan it has not heard counts as approaching at distance zero. Since the prediction
//! starts at the current positions, every agent within `radius` now is a candidate too.
//! Approaching agents beyond `max_neighbours` are not negotiated with, but the own plan keeps
//! clear of the plans they announced (moving obstacles, like
//! [`AgentConfig::avoid_globals`](crate::AgentConfig::avoid_globals) for neighbours). An agent
//! left out altogether cannot come within `radius` while both follow the plans they announced;
//! each tick re-checks with the newest plans.
//!
//! Choose `radius` as the contact distance plus what two agents can close in one planning step
//! at full speed (`r_i + r_j + margin + 2 v_max dt`): between two checks a plan moves by at
//! most about one step.

use super::copies::Received;
use super::neighbours::Neighbour;
use super::trajectory::Trajectory;
use crate::error::ConfigError;
use crate::scalar::Scalar;
#[cfg(feature = "interaction")]
use heapless::Vec;

/// How an agent picks its neighbourhood among the agents heard within `neighbour_radius`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Selection<S> {
    /// The `max_neighbours` nearest (default; the paper takes every agent within the radius).
    Nearest,
    /// The agents whose announced plans come within `radius` metres of this agent's plan over
    /// the horizon, the nearest first, at most `max_neighbours` (module docs). Needs
    /// dss-core's `interaction` feature.
    Approach {
        /// Predicted closest approach, centre to centre, below which an agent is a neighbour.
        radius: S,
    },
}

impl<S: Scalar> Selection<S> {
    /// Whether this is the paper's selection (the nearest within the radius).
    pub fn is_published(&self) -> bool {
        matches!(self, Selection::Nearest)
    }

    pub(super) fn validate(&self) -> Result<(), ConfigError> {
        match *self {
            Selection::Nearest => Ok(()),
            Selection::Approach { radius } if radius.is_finite() && radius > S::ZERO => Ok(()),
            Selection::Approach { .. } => Err(ConfigError::NotPositive {
                field: "selection.radius",
            }),
        }
    }
}

/// The last announced globals of agents heard within the neighbour radius that are not
/// neighbours (at most `B`; the oldest entry makes room), and this tick's approaching agents
/// that did not fit in the neighbourhood. Empty and zero-sized without the `interaction`
/// feature.
#[derive(Clone, Debug)]
pub(super) struct Watched<S, const NX: usize, const NU: usize, const H: usize, const B: usize> {
    #[cfg(feature = "interaction")]
    entries: Vec<(u16, Received<Trajectory<S, NX, NU, H>>), B>,
    /// Approaching agents beyond `max_neighbours`: id and state at the start of the tick.
    #[cfg(feature = "interaction")]
    passing: Vec<(u16, [S; NX]), B>,
    #[cfg(not(feature = "interaction"))]
    entries: core::marker::PhantomData<S>,
}

impl<S: Scalar, const NX: usize, const NU: usize, const H: usize, const B: usize>
    Watched<S, NX, NU, H, B>
{
    pub(super) const fn new() -> Self {
        Self {
            #[cfg(feature = "interaction")]
            entries: Vec::new(),
            #[cfg(feature = "interaction")]
            passing: Vec::new(),
            #[cfg(not(feature = "interaction"))]
            entries: core::marker::PhantomData,
        }
    }

    pub(super) fn clear(&mut self) {
        #[cfg(feature = "interaction")]
        {
            self.entries.clear();
            self.passing.clear();
        }
    }

    /// This tick's approaching agents beyond `max_neighbours` (id, state at the tick's start).
    #[cfg(feature = "interaction")]
    pub(super) fn passing(&self) -> &[(u16, [S; NX])] {
        &self.passing
    }

    pub(super) fn set_passing(&mut self, passing: impl Iterator<Item = (u16, [S; NX])>) {
        #[cfg(feature = "interaction")]
        {
            self.passing.clear();
            self.passing.extend(passing);
        }
        #[cfg(not(feature = "interaction"))]
        let _ = passing;
    }

    /// Keeps `global` as `id`'s latest, replacing its earlier one or, when full, the oldest.
    pub(super) fn put(&mut self, id: u16, global: Received<Trajectory<S, NX, NU, H>>) {
        #[cfg(feature = "interaction")]
        {
            if let Some((_, slot)) = self.entries.iter_mut().find(|(k, _)| *k == id) {
                *slot = global;
            } else if let Err(entry) = self.entries.push((id, global)) {
                let age = |k: usize| (self.entries[k].1.tick, self.entries[k].1.round);
                if let Some(k) = (0..self.entries.len()).min_by_key(|&k| age(k)) {
                    self.entries[k] = entry;
                }
            }
        }
        #[cfg(not(feature = "interaction"))]
        let _ = (id, global);
    }

    /// `id`'s latest global, if any.
    pub(super) fn get(&self, id: u16) -> Option<&Received<Trajectory<S, NX, NU, H>>> {
        #[cfg(feature = "interaction")]
        return self.entries.iter().find(|(k, _)| *k == id).map(|(_, g)| g);
        #[cfg(not(feature = "interaction"))]
        {
            let _ = id;
            None
        }
    }

    /// Forgets the globals older than `max_age` ticks at `tick`, and shifts the others by one
    /// step if `shift` (the plans advanced a planning step).
    pub(super) fn advance(&mut self, tick: u32, max_age: u32, shift: Option<usize>) {
        #[cfg(feature = "interaction")]
        {
            self.entries
                .retain(|(_, g)| tick.wrapping_sub(g.tick) <= max_age);
            if let Some(horizon) = shift {
                self.entries
                    .iter_mut()
                    .for_each(|(_, g)| g.value.shift(horizon));
            }
        }
        #[cfg(not(feature = "interaction"))]
        let _ = (tick, max_age, shift);
    }
}

/// The latest global announced by `id`, from the neighbour table or the watched one, if at
/// most `max_age` ticks old at `tick` (`age = (tick, max_age)`).
pub(super) fn announced<'a, S, const NX: usize, const NU: usize, const H: usize, const B: usize>(
    neighbours: &'a [Neighbour<S, NX, NU, H>],
    watched: &'a Watched<S, NX, NU, H, B>,
    id: u16,
    (tick, max_age): (u32, u32),
) -> Option<&'a Trajectory<S, NX, NU, H>>
where
    S: Scalar,
{
    let neighbour = neighbours.iter().find(|n| n.id == id);
    let global = neighbour.and_then(|n| n.global.as_ref());
    global
        .or_else(|| watched.get(id))
        .filter(|g| tick.wrapping_sub(g.tick) <= max_age)
        .map(|g| &g.value)
}
