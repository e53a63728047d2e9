//! The neighbour table: discovery (the states heard this tick), the selection of the
//! neighbourhood (the nearest, or by closest approach: [`approach`](super::approach)), and the
//! neighbours that fell silent and are held as obstacles.

use super::agent::Consensus;
use super::approach::{announced, Selection};
use super::copies::Received;
use super::trajectory::Trajectory;
use crate::cost::closest_approach_sq;
use crate::dynamics::Dynamics;
use crate::error::InboxError;
use crate::replay::Proximity;
use crate::scalar::Scalar;
use crate::ss::Solver;
use core::cmp::Ordering;
use heapless::Vec;

/// How much farther than its model's reach a neighbour's heard state may lie from the one
/// heard before, as a share of the reach (Euler steps in `f32`, a robot model that is only an
/// approximation of the real one).
const REACH_SLACK: f64 = 0.25;
/// And in metres on top: the rounding of a state on the wire (a quantised state is within half
/// a quantisation step, millimetres at these scales) with room to spare. A neighbour's state
/// may therefore move by this much within one tick.
const REACH_MARGIN: f64 = 0.05;

/// A neighbour that fell silent: an obstacle at its last heard position.
#[derive(Clone, Copy, Debug)]
pub(super) struct Silent<S> {
    pub(super) id: u16,
    pub(super) position: [S; 3],
    /// Tick its state was last heard in.
    pub(super) heard_tick: u32,
}

#[derive(Clone, Copy, Debug)]
pub(super) struct Neighbour<S, const NX: usize, const NU: usize, const H: usize> {
    pub(super) id: u16,
    /// Its state at the start of this tick, heard or (when its state message was lost) predicted:
    /// the copy's rollouts start there.
    pub(super) x0: [S; NX],
    /// Tick in which its state was last heard.
    pub(super) heard_tick: u32,
    /// Its state as last heard (not predicted).
    pub(super) heard_x0: [S; NX],
    /// Its latest global, `y_j, z_j`.
    pub(super) global: Option<Received<Trajectory<S, NX, NU, H>>>,
    /// This agent's duals for the copy of `j`.
    pub(super) dual: Trajectory<S, NX, NU, H>,
    /// Whether the copy's plan has been set from `j`'s own global yet (a new neighbour's copy
    /// starts at rest and adopts the first global heard).
    pub(super) seeded: bool,
}

#[derive(Clone, Copy, Debug)]
pub(super) struct Heard<S, const NX: usize> {
    pub(super) id: u16,
    pub(super) x0: [S; NX],
    pub(super) distance_sq: S,
    /// Tick the state was heard in (older for a neighbour carried over on a prediction).
    pub(super) tick: u32,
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

impl<S: Scalar, const NX: usize, const NU: usize, const B: usize, const H: usize>
    Consensus<S, NX, NU, B, H>
{
    /// [`Agent::hear_state`](super::Agent::hear_state), with the robot model that places `state`.
    pub(crate) fn hear_state<D: Dynamics<S, NX, NU>>(
        &mut self,
        dynamics: &D,
        sender: u16,
        state: &[S; NX],
    ) -> Result<(), InboxError> {
        if sender == self.config.id {
            return Err(InboxError::OwnId);
        }
        if !state.iter().all(|v| v.is_finite()) {
            return Err(InboxError::NonFinite);
        }
        if !self.believable(dynamics, sender, state) {
            return Err(InboxError::Implausible { sender });
        }
        self.silent.retain(|s| s.id != sender);
        if let Some(entry) = self.candidate(dynamics, sender, state, self.tick) {
            let cap = self.candidate_cap();
            offer(&mut self.heard, entry, cap);
        }
        Ok(())
    }

    /// Whether `sender` can have reached `state` since its state was last heard (this tick, or
    /// as a neighbour): its position within the model's [`reach`](Dynamics::reach) under the
    /// control bounds over the ticks elapsed, plus [`REACH_SLACK`] of it and [`REACH_MARGIN`].
    /// A second state of the same tick may differ by the margin only. True when there is
    /// nothing to compare with (a sender not heard before, or one held only as a silent
    /// obstacle), without control bounds, or for a model the controls do not bound.
    fn believable<D: Dynamics<S, NX, NU>>(
        &self,
        dynamics: &D,
        sender: u16,
        state: &[S; NX],
    ) -> bool {
        let Some(bounds) = self.config.ss.bounds.as_ref() else {
            return true;
        };
        let last = match self.heard.iter().find(|h| h.id == sender) {
            Some(h) => Some((h.x0, h.tick)),
            None => self
                .neighbours
                .iter()
                .find(|n| n.id == sender)
                .map(|n| (n.heard_x0, n.heard_tick)),
        };
        let Some((x, heard_tick)) = last else {
            return true;
        };
        let t = S::from_u32(self.tick.wrapping_sub(heard_tick)) * self.config.control_period();
        let Some(reach) = dynamics.reach(&x, bounds, t) else {
            return true;
        };
        let allowed = reach * S::from_f64(1.0 + REACH_SLACK) + S::from_f64(REACH_MARGIN);
        let (a, b) = (dynamics.position(&x), dynamics.position(state));
        let mut distance_sq = S::ZERO;
        for k in 0..3 {
            let d = b[k] - a[k];
            distance_sq += d * d;
        }
        distance_sq <= allowed * allowed
    }

    /// The squared distance to a robot at `state`, if within the neighbour radius of this agent.
    pub(crate) fn distance_sq_within<D: Dynamics<S, NX, NU>>(
        &self,
        dynamics: &D,
        state: &[S; NX],
    ) -> Option<S> {
        self.candidate(dynamics, 0, state, self.tick)
            .map(|h| h.distance_sq)
    }

    /// How near `id` stands for the replay guard, from what this tick knows of it: a neighbour
    /// is [`Proximity::NEAREST`] (its copies and globals are the consensus), a candidate heard
    /// within the radius stands at its distance, anyone else is a stranger.
    pub(crate) fn known_proximity(&self, id: u16) -> Proximity {
        if self.neighbours.iter().any(|n| n.id == id) {
            return Proximity::NEAREST;
        }
        self.heard
            .iter()
            .find(|h| h.id == id)
            .map_or(Proximity::STRANGER, |h| {
                Proximity::at_distance_sq(h.distance_sq.to_f64())
            })
    }

    /// A neighbour candidate at `state`, if within the neighbour radius.
    fn candidate<D: Dynamics<S, NX, NU>>(
        &self,
        dynamics: &D,
        id: u16,
        state: &[S; NX],
        tick: u32,
    ) -> Option<Heard<S, NX>> {
        let me = dynamics.position(&self.x0);
        let other = dynamics.position(state);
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

    /// [`Agent::select_neighbours`](super::Agent::select_neighbours): each neighbour keeps its copy's
    /// plan, solver block `k + 1`, when it moves in the list.
    pub(super) fn select_neighbours<D: Dynamics<S, NX, NU>, const M: usize>(
        &mut self,
        dynamics: &D,
        solver: &mut Solver<S, NU, B, H, M>,
    ) {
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
                self.fall_silent(dynamics, k);
                continue;
            }
            if let Some(entry) = self.candidate(dynamics, id, &x0, heard_tick) {
                offer(&mut heard, entry, self.candidate_cap());
            }
        }
        self.keep_approaching(dynamics, solver, &mut heard);
        self.keep_nearest(&mut heard);
        heard.sort_unstable_by_key(|h| h.id);
        let rest = dynamics.rest_control();
        // The list is rearranged in place, each neighbour with its copy's plan (solver block
        // k + 1): a neighbour is over 1 KiB at H = 30, and a second list on the stack would be
        // the largest frame of a microcontroller's tick. First the neighbours that leave go
        // (the order does not matter yet).
        let mut k = 0;
        while k < self.neighbours.len() {
            if heard.iter().any(|h| h.id == self.neighbours[k].id) {
                k += 1;
            } else {
                if let Some(global) = self.neighbours[k].global {
                    let id = self.neighbours[k].id;
                    self.watch(id, global);
                }
                let last = self.neighbours.len() - 1;
                self.neighbours.swap(k, last);
                solver.swap_blocks(k + 1, last + 1);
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
                    solver.swap_blocks(k + 1, p + 1);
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
                        solver.swap_blocks(k + 1, last + 1);
                    }
                    solver.plan_mut(k + 1).fill(rest);
                }
            }
        }
        for k in self.neighbours.len() + 1..B {
            solver.reset_block(k, rest);
        }
        // Copies from agents that no longer hold one are aged out in `global_update`.
    }

    /// The radius of approach selection, if it is on.
    pub(super) fn approach_radius(&self) -> Option<S> {
        match self.config.selection {
            Selection::Approach { radius } if cfg!(feature = "interaction") => Some(radius),
            _ => None,
        }
    }

    /// How many of the heard agents discovery keeps: all it can (`B - 1`) with the
    /// `interaction` feature, where the selection ranks them afterwards and keeps clear of
    /// those it leaves out ([`Self::keep_approaching`], [`Self::keep_nearest`]); without it
    /// the `max_neighbours` nearest.
    pub(super) fn candidate_cap(&self) -> usize {
        match cfg!(feature = "interaction") {
            true => B - 1,
            false => self.config.max_neighbours,
        }
    }

    /// Keeps the global of `id`, not a neighbour, if `id` is a candidate of this tick (with
    /// the `interaction` feature: the plans of the candidates left out of the neighbourhood
    /// are kept clear of).
    pub(super) fn watch(&mut self, id: u16, global: Received<Trajectory<S, NX, NU, H>>) {
        if cfg!(feature = "interaction") && self.heard.iter().any(|h| h.id == id) {
            self.watched.put(id, global);
        }
    }

    /// Nearest selection: keeps of `heard` the `max_neighbours` nearest (ties: the lower id,
    /// as discovery ranks them) and holds the rest, the agents within the neighbour radius
    /// that did not fit, as moving obstacles along the plans they announced (standing where
    /// they are when none is fresh), as approach selection holds its overflow: an agent pushed
    /// out of the neighbourhood by nearer ones (real, or states forged by a holder of the
    /// swarm key) is still kept clear of. Does nothing under [`Selection::Approach`] or without
    /// the `interaction` feature (discovery then keeps only the nearest).
    pub(super) fn keep_nearest(&mut self, heard: &mut Vec<Heard<S, NX>, B>) {
        if !cfg!(feature = "interaction") || self.approach_radius().is_some() {
            return;
        }
        heard.sort_unstable_by(|a, b| {
            (a.distance_sq, a.id)
                .partial_cmp(&(b.distance_sq, b.id))
                .unwrap_or(Ordering::Equal)
        });
        let cap = self.config.max_neighbours.min(heard.len());
        self.watched
            .set_passing(heard[cap..].iter().map(|h| (h.id, h.x0)));
        heard.truncate(cap);
    }

    /// The latest fresh global announced by `id` ([`announced`]).
    fn announced(&self, id: u16) -> Option<&Trajectory<S, NX, NU, H>> {
        let age = (self.tick, self.config.max_age);
        announced(&self.neighbours, &self.watched, id, age)
    }

    /// Approach selection: keeps of `heard` the agents predicted to come within the radius, the
    /// nearest now first (ties: the lower id), at most `max_neighbours`. Does nothing under
    /// [`Selection::Nearest`].
    pub(super) fn keep_approaching<D: Dynamics<S, NX, NU>, const M: usize>(
        &mut self,
        dynamics: &D,
        solver: &Solver<S, NU, B, H, M>,
        heard: &mut Vec<Heard<S, NX>, B>,
    ) {
        let Some(radius) = self.approach_radius() else {
            return;
        };
        let own = self.own_trajectory(dynamics, solver);
        let mut ranked: Vec<(S, u16), B> = Vec::new();
        for h in heard.iter() {
            let approach = match self.announced(h.id) {
                Some(other) => self.closest_approach(dynamics, &own, &h.x0, other),
                None => S::ZERO,
            };
            if approach < radius * radius {
                let _ = ranked.push((h.distance_sq, h.id)); // at most B - 1 heard
            }
        }
        ranked.sort_unstable_by(|a, b| a.partial_cmp(b).unwrap_or(Ordering::Equal));
        let cap = self.config.max_neighbours.min(ranked.len());
        let (kept, passing) = ranked.split_at(cap);
        let state = |id: u16| heard.iter().find(|h| h.id == id).map(|h| (id, h.x0));
        self.watched
            .set_passing(passing.iter().filter_map(|r| state(r.1)));
        heard.retain(|h| kept.iter().any(|r| r.1 == h.id));
    }

    /// Squared closest approach over the horizon between this agent on `own` (from its state)
    /// and another from `x0` along `other`, both piecewise linear per step.
    pub(super) fn closest_approach<D: Dynamics<S, NX, NU>>(
        &self,
        dynamics: &D,
        own: &Trajectory<S, NX, NU, H>,
        x0: &[S; NX],
        other: &Trajectory<S, NX, NU, H>,
    ) -> S {
        let position = |x: &[S; NX]| dynamics.position(x);
        let relative = |a: [S; 3], b: [S; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        let mut r0 = relative(position(&self.x0), position(x0));
        let mut best = closest_approach_sq(&r0, &r0, &[S::ZERO; 3]);
        for t in 0..self.config.ss.horizon.min(H) {
            let r1 = relative(position(&own.x[t]), position(&other.x[t]));
            let d = closest_approach_sq(&r0, &r1, &[S::ZERO; 3]);
            if d < best {
                best = d;
            }
            r0 = r1;
        }
        best
    }

    /// Holds neighbour `k`, not heard for more than `max_age` ticks, as an obstacle at its last
    /// heard position; when the list is full the farthest entry makes room if it is nearer.
    pub(super) fn fall_silent<D: Dynamics<S, NX, NU>>(&mut self, dynamics: &D, k: usize) {
        let n = &self.neighbours[k];
        let entry = Silent {
            id: n.id,
            position: dynamics.position(&n.heard_x0),
            heard_tick: n.heard_tick,
        };
        self.silent.retain(|s| s.id != n.id);
        let me = dynamics.position(&self.x0);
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
}
