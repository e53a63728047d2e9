//! The foreign transmitter: a [`Transport`] wrapper (as smoltcp's `FaultInjector` wraps a
//! device) that hears every message the swarm sends and, when an exchange phase ends, puts its
//! own on the air of the channel it wraps: forged messages (a captured message with its plan
//! changed and its `seq` advanced, sealed under the attacker's own key, or with no MAC) and
//! verbatim replays of captured genuine messages. It draws from a stream of its own and
//! transmits after the genuine frames of the phase, from its own radio id.

use super::{Air, Delivered, RadioCounters, Transport};
use crate::config::{Attack, RadioConfig, MSG_CAPACITY};
use dss_core::msg::{
    decode, encode, encode_auth, max_encoded_auth_len, open_auth, Body, Message, SwarmKey, Values,
};
use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::collections::VecDeque;
use std::ops::Range;

/// Messages the attacker remembers for replays.
const CAPTURED: usize = 256;

/// A channel `T` with a foreign transmitter on it.
pub struct Attacker<T> {
    inner: T,
    attack: Attack,
    /// Whether the swarm's frames are authenticated (how a capture is read).
    auth: bool,
    /// Its radio id: one past the agents'.
    from: u16,
    rng: Pcg64,
    /// Its own key (never the swarm's).
    key: SwarmKey,
    /// The last messages heard, for replays.
    captured: VecDeque<Vec<u8>>,
    /// The messages heard in this phase, to forge from.
    this_phase: Vec<Vec<u8>>,
    msg_id: u16,
    injected_forged: u64,
    injected_replayed: u64,
}

impl<T: Air> Attacker<T> {
    /// `attack` on `inner`, a channel of `agents` agents with the settings `config`; `seed` is
    /// the run's (the attacker's stream is its own).
    pub fn new(inner: T, attack: Attack, config: &RadioConfig, agents: usize, seed: u64) -> Self {
        let own = if config.key == [0xA5; 32] {
            [0x5A; 32]
        } else {
            [0xA5; 32]
        };
        Attacker {
            inner,
            attack,
            auth: config.auth,
            from: agents as u16,
            rng: Pcg64::seed_from_u64(seed ^ 0x6174_7461_636b_0000),
            key: SwarmKey::new(&own),
            captured: VecDeque::new(),
            this_phase: Vec::new(),
            msg_id: 0,
            injected_forged: 0,
            injected_replayed: 0,
        }
    }

    /// The attacker's messages of this phase, put on the inner channel for every agent (no
    /// loss, no corruption), due now.
    fn inject(&mut self) {
        let mut messages = Vec::new();
        for _ in 0..self.attack.forged {
            if self.this_phase.is_empty() {
                break;
            }
            let pick = (self.rng.next_u64() % self.this_phase.len() as u64) as usize;
            let with_key = self.injected_forged.is_multiple_of(2);
            if let Some(f) = forge(
                &self.this_phase[pick],
                self.auth,
                with_key.then_some(&self.key),
            ) {
                self.injected_forged += 1;
                messages.push(f);
            }
        }
        for _ in 0..self.attack.replayed {
            if self.captured.is_empty() {
                break;
            }
            let pick = (self.rng.next_u64() % self.captured.len() as u64) as usize;
            self.injected_replayed += 1;
            messages.push(self.captured[pick].clone());
        }
        self.this_phase.clear();
        for frame in messages {
            let id = self.msg_id;
            self.msg_id = self.msg_id.wrapping_add(1);
            self.inner.transmit_foreign(self.from, id, &frame);
        }
    }
}

impl<T: Air> Transport for Attacker<T> {
    fn send(&mut self, from: usize, frame: &[u8], positions: &[[f64; 3]]) {
        if self.captured.len() == CAPTURED {
            self.captured.pop_front();
        }
        self.captured.push_back(frame.to_vec());
        self.this_phase.push(frame.to_vec());
        self.inner.send(from, frame, positions);
    }

    fn end_phase(&mut self) {
        self.inject();
        self.inner.end_phase();
    }

    fn receive(&mut self, receivers: Range<usize>) -> &[Delivered] {
        self.inner.receive(receivers)
    }

    fn counters(&self) -> RadioCounters {
        RadioCounters {
            injected_forged: self.injected_forged,
            injected_replayed: self.injected_replayed,
            ..self.inner.counters()
        }
    }
}

/// A forged message from a captured frame `genuine`: every number changed, `seq` advanced by
/// 32 (ahead of the genuine frames still to come in the phase, so that a replay guard takes it
/// as new; within its jump cap, `dss_core::replay::MAX_SEQ_JUMP`), sealed under `key` or, with `None`,
/// sent as a plain frame without a MAC. `None` if the capture does not decode.
fn forge(genuine: &[u8], auth: bool, key: Option<&SwarmKey>) -> Option<Vec<u8>> {
    // Anyone can read a frame: the tag only authenticates it.
    let mut msg = if auth {
        open_auth(genuine).ok()?.decode_unverified::<MSG_CAPACITY>()
    } else {
        decode::<MSG_CAPACITY>(genuine)
    }
    .ok()?;
    msg.header.seq = msg.header.seq.wrapping_add(32);
    let shift = |v: &mut Values<MSG_CAPACITY>| match v {
        Values::Plain(x) => x.iter_mut().for_each(|a| *a += 0.5),
        Values::Quantised { scale, .. } => *scale *= 2.0,
    };
    match &mut msg.body {
        Body::State { state } => shift(state),
        Body::Copy { x0, controls, .. } => {
            shift(x0);
            shift(controls);
        }
        Body::Global { states, controls } => {
            shift(states);
            shift(controls);
        }
    }
    seal(&msg, key)
}

fn seal(msg: &Message<MSG_CAPACITY>, key: Option<&SwarmKey>) -> Option<Vec<u8>> {
    let mut buf = vec![0u8; max_encoded_auth_len(MSG_CAPACITY)];
    let n = match key {
        Some(k) => encode_auth(msg, k, &mut buf).ok()?,
        None => encode(msg, &mut buf).ok()?,
    };
    buf.truncate(n);
    Some(buf)
}
