//! The copy table: the copies this agent holds of its neighbours (sent out), the copies
//! others hold of it (heard back and averaged into its global), and the neighbours' globals.

use super::agent::Consensus;
use super::trajectory::Trajectory;
use crate::dynamics::Dynamics;
use crate::error::InboxError;
use crate::scalar::Scalar;
use crate::ss::Solver;

/// A value received from another agent, with the tick it was received in.
#[derive(Clone, Copy, Debug)]
pub(super) struct Received<T> {
    pub(super) value: T,
    pub(super) tick: u32,
    /// Round of the tick in which it arrived.
    pub(super) round: u16,
}

impl<S: Scalar, const NX: usize, const NU: usize, const B: usize, const H: usize>
    Consensus<S, NX, NU, B, H>
{
    /// Whether `traj`, heard from another agent, starts near `x0` and stays near it
    /// ([`AgentConfig::max_deviation`](crate::AgentConfig::max_deviation)).
    fn plausible(&self, traj: &Trajectory<S, NX, NU, H>, x0: &[S; NX]) -> bool {
        let bounds = self.config.ss.bounds.as_ref();
        traj.plausible(
            self.config.ss.horizon,
            x0,
            bounds,
            self.config.max_deviation,
        )
    }

    /// [`Agent::hear_copy`](super::Agent::hear_copy), with the robot model that re-rolls the copy.
    pub(crate) fn hear_copy<D: Dynamics<S, NX, NU>>(
        &mut self,
        dynamics: &D,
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
        let traj = Trajectory::rollout(dynamics, self.config.dt, x0, controls);
        if !traj.is_finite(horizon) {
            return Err(InboxError::NonFinite);
        }
        if !self.plausible(&traj, &self.x0) {
            return Err(InboxError::Implausible { sender });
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

    /// [`Agent::global_update`](super::Agent::global_update)(super::Agent::global_update), the own trajectory rolled out with
    /// `dynamics` from the own plan in `solver`.
    pub(super) fn global_update<D: Dynamics<S, NX, NU>, const M: usize>(
        &mut self,
        dynamics: &D,
        solver: &Solver<S, NU, B, H, M>,
    ) -> (&Trajectory<S, NX, NU, H>, u32) {
        let horizon = self.config.ss.horizon;
        let own = self.own_trajectory(dynamics, solver);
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
    /// [`Agent::global_update`](super::Agent::global_update)).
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

    /// [`Agent::hear_global`](super::Agent::hear_global); a new neighbour's copy plan (in `solver`)
    /// adopts the global.
    pub(crate) fn hear_global<const M: usize>(
        &mut self,
        solver: &mut Solver<S, NU, B, H, M>,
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
        let received = Received {
            value: *global,
            tick,
            round,
        };
        let Some(k) = self.neighbours.iter().position(|n| n.id == sender) else {
            if let Some(h) = self.heard.iter().find(|h| h.id == sender) {
                if !self.plausible(global, &h.x0) {
                    return Err(InboxError::Implausible { sender });
                }
            }
            self.watch(sender, received);
            return Ok(());
        };
        if !self.plausible(global, &self.neighbours[k].x0) {
            return Err(InboxError::Implausible { sender });
        }
        let n = &mut self.neighbours[k];
        n.global = Some(received);
        if !n.seeded {
            // A new neighbour's copy adopts its announced plan instead of "at rest".
            n.seeded = true;
            let plan = solver.plan_mut(k + 1);
            plan.copy_from_slice(&global.u[..horizon]);
            if let Some(bounds) = &self.config.ss.bounds {
                plan.iter_mut().for_each(|u| bounds.clamp(u));
            }
        }
        Ok(())
    }
}
