//! The agent on the wire: builds the [`Message`]s an [`Agent`] sends in each phase and
//! feeds received ones into its inboxes.
//!
//! | phase | sent by [`Agent`] | to | carries |
//! |---|---|---|---|
//! | discovery | [`Agent::state_message`] | everyone in range | the state at the start of the tick |
//! | local update | [`Agent::copy_message`] | each neighbour `j` | the copy of `j`: `x0` and controls (states are re-rolled by `j`) |
//! | global update | [`Agent::global_message`] | everyone holding a copy of it | the global `y, z`: states and controls |
//!
//! Values travel as `f32` ([`Encoding::Plain`], exact for an `f32` agent) or as `i16` with a
//! per-block scale ([`Encoding::Quantised`], half the bytes, error at most half a step of the
//! scale). Every outgoing message carries the agent's next sequence number.
//! [`Agent::receive`] refuses, with an [`InboxError`] and no change of state, a message from
//! another tick, one that claims this agent's id, one whose lengths do not fit the agent's
//! dimensions and horizon, and a copy meant for another agent.
//! [`Agent::receive_guarded`] adds replay and duplicate protection with a [`ReplayGuard`].

#[cfg(doc)]
use crate::admm::Agent;
use crate::admm::{Consensus, Trajectory};
use crate::dynamics::Dynamics;
use crate::error::InboxError;
use crate::msg::{Body, CapacityError, Header, Message, QuantiseError, Values};
use crate::replay::{Proximity, ReplayGuard};
use crate::scalar::Scalar;
use crate::ss::Solver;
use core::fmt;
use heapless::Vec;

/// How trajectories and states are written on the wire.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// 4-byte `f32` values.
    Plain,
    /// 2-byte `i16` values with one `f32` scale per block.
    Quantised,
}

/// Why an outgoing message could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum OutboxError {
    /// A block has more values than the message capacity `N` (the error's `capacity`).
    Capacity(CapacityError),
    /// A value to send is NaN or infinite, or beyond the `f32` range. The agent keeps its
    /// numbers finite whatever it receives; this happens only when the state given to
    /// [`Agent::begin_tick`] is itself so large that rolling it out overflows.
    NonFinite,
}

impl fmt::Display for OutboxError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OutboxError::Capacity(CapacityError { needed, capacity }) => {
                write!(
                    f,
                    "{needed} values do not fit a message block of {capacity}"
                )
            }
            OutboxError::NonFinite => write!(f, "a value to send is not finite"),
        }
    }
}

impl core::error::Error for OutboxError {}

impl From<CapacityError> for OutboxError {
    fn from(e: CapacityError) -> Self {
        OutboxError::Capacity(e)
    }
}

impl From<QuantiseError> for OutboxError {
    fn from(e: QuantiseError) -> Self {
        match e {
            QuantiseError::Capacity(c) => c.into(),
            QuantiseError::NonFinite { .. } => OutboxError::NonFinite,
        }
    }
}

/// Writes `values` as one block; a value that is not finite as `f32` is
/// [`OutboxError::NonFinite`] in either encoding (a receiver would refuse it).
fn block<S: Scalar, const N: usize>(
    values: impl Iterator<Item = S> + Clone,
    encoding: Encoding,
) -> Result<Values<N>, OutboxError> {
    let mut buf: Vec<f32, N> = Vec::new();
    let needed = values.clone().count();
    for v in values {
        let v = v.to_f64() as f32;
        if !v.is_finite() {
            return Err(OutboxError::NonFinite);
        }
        buf.push(v).map_err(|_| CapacityError {
            needed,
            capacity: N,
        })?;
    }
    Ok(match encoding {
        Encoding::Plain => Values::plain(&buf)?,
        Encoding::Quantised => Values::quantised(&buf)?,
    })
}

/// Reads a block of exactly `out.len()` values.
fn read_block<S: Scalar, const N: usize>(
    values: &Values<N>,
    out: &mut [S],
) -> Result<(), InboxError> {
    let wrong = InboxError::WrongLength {
        expected: out.len(),
        got: values.len(),
    };
    if values.len() != out.len() {
        return Err(wrong);
    }
    for (k, o) in out.iter_mut().enumerate() {
        let v = values.get(k).ok_or(wrong)?;
        if !v.is_finite() {
            return Err(InboxError::NonFinite);
        }
        *o = S::from_f64(v as f64);
    }
    Ok(())
}

impl<S: Scalar, const NX: usize, const NU: usize, const B: usize, const H: usize>
    Consensus<S, NX, NU, B, H>
{
    fn header(&mut self) -> Header {
        Header::new(self.config.id, self.tick, self.round, self.next_seq())
    }

    /// [`Agent::state_message`].
    pub(crate) fn state_message<const N: usize>(
        &mut self,
        encoding: Encoding,
    ) -> Result<Message<N>, OutboxError> {
        let state = block(self.x0.iter().copied(), encoding)?;
        Ok(Message {
            header: self.header(),
            body: Body::State { state },
        })
    }

    /// [`Agent::copy_message`]: the copy's plan is solver block `k + 1` of `solver`.
    pub(crate) fn copy_message<const N: usize, const M: usize>(
        &mut self,
        solver: &Solver<S, NU, B, H, M>,
        subject: u16,
        encoding: Encoding,
    ) -> Result<Option<Message<N>>, OutboxError> {
        let Some((x0, controls)) = self.copy(solver, subject) else {
            return Ok(None);
        };
        let x0 = block(x0.iter().copied(), encoding)?;
        let controls = block(controls.iter().flatten().copied(), encoding)?;
        Ok(Some(Message {
            header: self.header(),
            body: Body::Copy {
                subject,
                x0,
                controls,
            },
        }))
    }

    /// [`Agent::global_message`].
    pub(crate) fn global_message<const N: usize>(
        &mut self,
        encoding: Encoding,
    ) -> Result<Message<N>, OutboxError> {
        let horizon = self.config.ss.horizon;
        let global = &self.global;
        let states = block(global.x[..horizon].iter().flatten().copied(), encoding)?;
        let controls = block(global.u[..horizon].iter().flatten().copied(), encoding)?;
        Ok(Message {
            header: self.header(),
            body: Body::Global { states, controls },
        })
    }

    /// [`Agent::admit`]: the header checks, then the guard (a sender that is not a neighbour
    /// or candidate of this tick is a stranger to it).
    pub(crate) fn admit<const SENDERS: usize>(
        &self,
        header: &Header,
        guard: &mut ReplayGuard<SENDERS>,
    ) -> Result<(), InboxError> {
        self.check_header(header)?;
        guard.admit_at(header, self.known_proximity(header.sender))
    }

    /// [`Agent::proximity`], with the robot model that places a state.
    pub(crate) fn proximity<D: Dynamics<S, NX, NU>, const N: usize>(
        &self,
        dynamics: &D,
        msg: &Message<N>,
    ) -> Proximity {
        let known = self.known_proximity(msg.header.sender);
        let Body::State { state } = &msg.body else {
            return known;
        };
        let mut x = [S::ZERO; NX];
        let heard = match read_block(state, &mut x) {
            Ok(()) => self
                .distance_sq_within(dynamics, &x)
                .map_or(Proximity::STRANGER, |d| {
                    Proximity::at_distance_sq(d.to_f64())
                }),
            // The inbox refuses it; the guard still records it, as the first to give way.
            Err(_) => Proximity::FARTHEST,
        };
        known.min(heard)
    }

    /// Not this agent's own id ([`InboxError::OwnId`]), this tick ([`InboxError::Stale`]).
    pub(crate) fn check_header(&self, header: &Header) -> Result<(), InboxError> {
        if header.sender == self.config.id {
            return Err(InboxError::OwnId);
        }
        if header.tick != self.tick {
            return Err(InboxError::Stale { tick: header.tick });
        }
        Ok(())
    }

    /// [`Agent::receive`], with the robot model and the solver the inboxes need.
    pub(crate) fn receive<D: Dynamics<S, NX, NU>, const N: usize, const M: usize>(
        &mut self,
        dynamics: &D,
        solver: &mut Solver<S, NU, B, H, M>,
        msg: &Message<N>,
    ) -> Result<(), InboxError> {
        let sender = msg.header.sender;
        if sender == self.config.id {
            return Err(InboxError::OwnId);
        }
        if msg.header.tick != self.tick {
            return Err(InboxError::Stale {
                tick: msg.header.tick,
            });
        }
        let horizon = self.config.ss.horizon;
        match &msg.body {
            Body::State { state } => {
                let mut x = [S::ZERO; NX];
                read_block(state, &mut x)?;
                self.hear_state(dynamics, sender, &x)
            }
            Body::Copy {
                subject,
                x0,
                controls,
            } => {
                if *subject != self.config.id {
                    return Err(InboxError::NotForMe { subject: *subject });
                }
                let mut x = [S::ZERO; NX];
                read_block(x0, &mut x)?;
                let mut u = [[S::ZERO; NU]; H];
                if controls.len() != horizon * NU {
                    return Err(InboxError::WrongLength {
                        expected: horizon * NU,
                        got: controls.len(),
                    });
                }
                read_block(controls, u[..horizon].as_flattened_mut())?;
                self.hear_copy(dynamics, sender, &x, &u[..horizon])
            }
            Body::Global { states, controls } => {
                let mut traj = Trajectory::<S, NX, NU, H>::zero();
                if states.len() != horizon * NX || controls.len() != horizon * NU {
                    return Err(InboxError::WrongLength {
                        expected: horizon * (NX + NU),
                        got: states.len() + controls.len(),
                    });
                }
                read_block(states, traj.x[..horizon].as_flattened_mut())?;
                read_block(controls, traj.u[..horizon].as_flattened_mut())?;
                // Steps beyond the horizon repeat the last one (never used, kept finite); an
                // unconfigured agent (horizon 0) has none.
                if let Some(last) = horizon.checked_sub(1) {
                    for t in horizon..H {
                        traj.x[t] = traj.x[last];
                        traj.u[t] = traj.u[last];
                    }
                }
                self.hear_global(solver, sender, &traj)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_block_refuses_what_a_receiver_would_refuse() {
        for encoding in [Encoding::Plain, Encoding::Quantised] {
            let ok: Result<Values<4>, _> = block([1.0f32, -2.0].into_iter(), encoding);
            assert_eq!(ok.map(|v| v.len()), Ok(2));
            for bad in [f32::INFINITY, f32::NAN] {
                let r: Result<Values<4>, _> = block([1.0, bad].into_iter(), encoding);
                assert_eq!(r, Err(OutboxError::NonFinite), "{encoding:?}");
            }
            // An f64 beyond the f32 range becomes an f32 infinity.
            let r: Result<Values<4>, _> = block([1e300f64].into_iter(), encoding);
            assert_eq!(r, Err(OutboxError::NonFinite), "{encoding:?}");
            let r: Result<Values<1>, _> = block([1.0f32, 2.0].into_iter(), encoding);
            assert_eq!(
                r,
                Err(OutboxError::Capacity(CapacityError {
                    needed: 2,
                    capacity: 1
                }))
            );
        }
    }
}
