//! The phantom neighbours of the measured tick: messages built outside the measured part of
//! the tick and fed to the agent like UART bytes.

use crate::agent::{variant::MSG_N, FirmwareAgent, FRAME_CAP, PHANTOMS};
use crate::scalar::FwScalar;
use dss_core::msg::{self, Body, Header, Message, Values};
use dss_core::Scalar;

/// Phantom neighbour `k` (id `k + 2`): where it stands relative to the agent. All within the
/// 2 m neighbour radius, so the measured tick has K = B - 1 neighbours.
const PHANTOM_OFFSETS: [[f32; 2]; 8] = [
    [1.0, 0.5],
    [1.0, -0.5],
    [-0.8, 0.6],
    [-0.8, -0.6],
    [0.3, 1.2],
    [0.3, -1.2],
    [1.6, 0.0],
    [-1.5, 0.0],
];

/// The messages the phantom neighbours send, built and COBS-encoded outside the measured
/// part of the tick, then fed to the agent through [`Port::feed`] like UART bytes.
pub(crate) struct Phantoms {
    states: [[f32; 3]; PHANTOMS],
    pub(crate) frame: [u8; FRAME_CAP],
    seq: u32,
}

impl Phantoms {
    pub(crate) fn around<S: FwScalar>(x: &[S; 3]) -> Self {
        let mut states = [[0.0; 3]; PHANTOMS];
        for (s, o) in states.iter_mut().zip(PHANTOM_OFFSETS.iter()) {
            *s = [x[0].to_f32() + o[0], x[1].to_f32() + o[1], 0.0];
        }
        Phantoms {
            states,
            frame: [0; FRAME_CAP],
            seq: 0,
        }
    }

    fn id(k: usize) -> u16 {
        k as u16 + 2
    }

    /// Encodes phantom `k`'s message into `self.frame`; returns its length.
    fn encode(&mut self, k: usize, tick: u32, round: u16, body: Body<MSG_N>) -> usize {
        self.seq += 1;
        let m = Message {
            header: Header::new(Self::id(k), tick, round, self.seq),
            body,
        };
        msg::encode_cobs(&m, &mut self.frame).unwrap_or(0)
    }

    pub(crate) fn state(&mut self, k: usize, tick: u32) -> usize {
        let state = Values::plain(&self.states[k]).unwrap_or(Values::Plain(Default::default()));
        self.encode(k, tick, 0, Body::State { state })
    }

    /// Phantom `k`'s copy of the agent: it agrees with the agent's current plan.
    pub(crate) fn copy<S: FwScalar>(
        &mut self,
        k: usize,
        agent: &FirmwareAgent<S>,
        round: u16,
    ) -> usize {
        let x0 = wire_values(agent.state());
        let controls = wire_values(agent.plan().as_flattened());
        let body = Body::Copy {
            subject: agent.id(),
            x0,
            controls,
        };
        self.encode(k, agent.tick(), round, body)
    }

    /// Phantom `k`'s global: it stays where it is.
    pub(crate) fn global<S: Scalar>(
        &mut self,
        k: usize,
        agent: &FirmwareAgent<S>,
        round: u16,
    ) -> usize {
        let mut states = heapless_plain();
        let mut controls = heapless_plain();
        let horizon = agent.config().ss.horizon;
        if let (Values::Plain(s), Values::Plain(c)) = (&mut states, &mut controls) {
            for _ in 0..horizon {
                let _ = s.extend_from_slice(&self.states[k]);
                let _ = c.extend_from_slice(&[0.0, 0.0]);
            }
        }
        self.encode(k, agent.tick(), round, Body::Global { states, controls })
    }
}

fn heapless_plain() -> Values<MSG_N> {
    Values::Plain(Default::default())
}

/// `values` as plain wire values ([`FwScalar::to_f32`]); empty if they do not fit.
fn wire_values<S: FwScalar>(values: &[S]) -> Values<MSG_N> {
    let mut out = heapless_plain();
    if let Values::Plain(v) = &mut out {
        for x in values {
            if v.push(x.to_f32()).is_err() {
                v.clear();
                break;
            }
        }
    }
    out
}
