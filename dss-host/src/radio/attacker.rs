//! The foreign transmitter: a [`Transport`] wrapper (as smoltcp's `FaultInjector` wraps a
//! device) that hears every message the swarm sends and, when an exchange phase ends, puts its
//! own on the air of the channel it wraps. Two kinds, which may run together:
//!
//! - the outsider ([`Attack`]): forged messages (a captured message with its plan changed and
//!   its `seq` advanced, sealed under the attacker's own key, or with no MAC) and verbatim
//!   replays of captured genuine messages;
//! - the insider ([`Insider`]): it holds the swarm key (`RadioConfig::key`) and seals every
//!   message with [`SwarmKey::new`] and [`encode_auth`], the agents' own path, so its frames
//!   pass the MAC: impersonation of real agents, a flood of fake ids, fake neighbours, and a
//!   sequence lockout at the replay guard's jump cap.
//!
//! It draws from a stream of its own (the outsider's draws first, then the insider's) and
//! transmits after the genuine frames of the phase, from its own radio id.

use super::{Air, Delivered, RadioCounters, Transport};
use crate::config::{Attack, Insider, RadioConfig, MSG_CAPACITY};
use dss_core::msg::{
    decode, decode_auth, encode, encode_auth, max_encoded_auth_len, open_auth, Body, Header,
    Message, SwarmKey, Values,
};
use dss_core::replay::MAX_SEQ_JUMP;
use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::collections::VecDeque;
use std::ops::Range;

/// Messages the attacker remembers for replays.
const CAPTURED: usize = 256;
/// How far an impersonating state moves its sender, in metres along `x`.
const IMPERSONATION_SHIFT: f32 = 1.0;
/// How far from a real agent a flooding fake id says it is, in metres.
const FLOOD_DISTANCE: f32 = 1.9;
/// How far from a real agent a fake neighbour says it is, in metres.
const FAKE_NEIGHBOUR_DISTANCE: f32 = 0.5;

/// A channel `T` with a foreign transmitter on it.
pub struct Attacker<T> {
    inner: T,
    /// The outsider's forgeries and replays per phase (none: zero of each).
    attack: Attack,
    /// The insider's attack, if any.
    insider: Option<Insider>,
    /// The swarm key, as the agents hold it (the insider's).
    swarm_key: SwarmKey,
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
    /// The attacks of `config` (`attack` and `insider`) on `inner`, a channel of `agents`
    /// agents with the settings `config`; `seed` is the run's (the attacker's stream is its
    /// own).
    pub fn new(inner: T, config: &RadioConfig, agents: usize, seed: u64) -> Self {
        let own = if config.key == [0xA5; 32] {
            [0x5A; 32]
        } else {
            [0xA5; 32]
        };
        Attacker {
            inner,
            attack: config.attack.unwrap_or(Attack {
                forged: 0,
                replayed: 0,
            }),
            insider: config.insider,
            swarm_key: SwarmKey::new(&config.key),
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
        if let Some(insider) = self.insider {
            let forged = self.insider_messages(insider);
            self.injected_forged += forged.len() as u64;
            messages.extend(forged);
        }
        self.this_phase.clear();
        for frame in messages {
            let id = self.msg_id;
            self.msg_id = self.msg_id.wrapping_add(1);
            self.inner.transmit_foreign(self.from, id, &frame);
        }
    }
}

impl<T> Attacker<T> {
    /// A frame of this phase read as the insider reads it (with the swarm key, when the swarm
    /// authenticates its frames).
    fn read(&self, frame: &[u8]) -> Option<Message<MSG_CAPACITY>> {
        if self.auth {
            decode_auth(frame, &self.swarm_key).ok()
        } else {
            decode(frame).ok()
        }
    }

    /// `msg` sealed as an agent of the swarm seals it: under the swarm key when the swarm
    /// authenticates its frames, plain otherwise.
    fn seal_as_agent(&self, msg: &Message<MSG_CAPACITY>) -> Option<Vec<u8>> {
        seal(msg, self.auth.then_some(&self.swarm_key))
    }

    /// The insider's frames for the phase that ends, from what it heard in it.
    fn insider_messages(&mut self, insider: Insider) -> Vec<Vec<u8>> {
        let heard: Vec<Message<MSG_CAPACITY>> = self
            .this_phase
            .iter()
            .filter_map(|f| self.read(f))
            .collect();
        let states: Vec<&Message<MSG_CAPACITY>> = heard
            .iter()
            .filter(|m| matches!(m.body, Body::State { .. }))
            .collect();
        // Fake ids start above the attacker's own radio id (one past the agents').
        let from = self.from;
        let fake = |k: usize| from.saturating_add(1).saturating_add(k as u16);
        let mut out: Vec<Message<MSG_CAPACITY>> = Vec::new();
        match insider {
            Insider::Impersonation { per_phase } | Insider::SeqLockout { per_phase } => {
                for _ in 0..per_phase {
                    if heard.is_empty() {
                        break;
                    }
                    let pick = (self.rng.next_u64() % heard.len() as u64) as usize;
                    let mut msg = heard[pick].clone();
                    if let Insider::SeqLockout { .. } = insider {
                        msg.header.seq = msg.header.seq.wrapping_add(MAX_SEQ_JUMP - 1);
                    } else {
                        msg.header.seq = msg.header.seq.wrapping_add(32);
                        impersonate(&mut msg.body);
                    }
                    out.push(msg);
                }
            }
            Insider::GuardFlood { ids } => {
                // All around one victim, the first agent heard in the phase: each fake id is
                // within its neighbour radius, so none is a stranger to its guard.
                let n = if states.is_empty() { 0 } else { ids };
                for k in 0..n {
                    let real = states[0];
                    let angle = core::f32::consts::TAU * k as f32 / ids as f32;
                    if let Some(m) = planted(real, fake(k), FLOOD_DISTANCE, angle) {
                        out.push(m);
                    }
                }
            }
            Insider::FakeNeighbours { per_agent } => {
                for (i, real) in states.iter().enumerate() {
                    for k in 0..per_agent {
                        let angle = core::f32::consts::TAU * (k as f32 + 0.5) / per_agent as f32;
                        let id = fake(i * per_agent + k);
                        if let Some(m) = planted(real, id, FAKE_NEIGHBOUR_DISTANCE, angle) {
                            out.push(m);
                        }
                    }
                }
            }
        }
        out.iter().filter_map(|m| self.seal_as_agent(m)).collect()
    }
}

/// The values of `v`, dequantised.
fn values(v: &Values<MSG_CAPACITY>) -> Vec<f32> {
    (0..v.len()).filter_map(|i| v.get(i)).collect()
}

/// An impersonation of the sender of `body`: a state moved by [`IMPERSONATION_SHIFT`] along
/// `x` (the first state component in every model), a copy or global with every number moved
/// by 0.5.
fn impersonate(body: &mut Body<MSG_CAPACITY>) {
    let moved = |v: &Values<MSG_CAPACITY>, by: f32, all: bool| {
        let mut x = values(v);
        for (k, a) in x.iter_mut().enumerate() {
            if all || k == 0 {
                *a += by;
            }
        }
        Values::plain(&x).unwrap_or_else(|_| v.clone())
    };
    match body {
        Body::State { state } => *state = moved(state, IMPERSONATION_SHIFT, false),
        Body::Copy { x0, controls, .. } => {
            *x0 = moved(x0, 0.5, true);
            *controls = moved(controls, 0.5, true);
        }
        Body::Global { states, controls } => {
            *states = moved(states, 0.5, true);
            *controls = moved(controls, 0.5, true);
        }
    }
}

/// A state message of the fake id `id`, of the tick of the genuine state `real`, that places
/// it `distance` metres from `real`'s sender at `angle` in the x-y plane (the first two state
/// components are `x` and `y` in every model; the rest is the real sender's).
fn planted(
    real: &Message<MSG_CAPACITY>,
    id: u16,
    distance: f32,
    angle: f32,
) -> Option<Message<MSG_CAPACITY>> {
    let Body::State { state } = &real.body else {
        return None;
    };
    let mut x = values(state);
    if x.len() < 2 {
        return None;
    }
    x[0] += distance * angle.cos();
    x[1] += distance * angle.sin();
    Some(Message {
        header: Header::new(id, real.header.tick, real.header.round, 0),
        body: Body::State {
            state: Values::plain(&x).ok()?,
        },
    })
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

    fn skip(&mut self, receivers: Range<usize>) {
        self.inner.skip(receivers);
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
