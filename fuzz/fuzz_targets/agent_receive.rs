//! Messages fed to `Agent::receive` (`dss-core/src/wire.rs`), between the agent's own phases.
//!
//! Three unicycle agents (ids 0 and 1 in `f32`, id 2 in `Fix32`; H = 4, M = 8, two neighbours,
//! one obstacle) run whatever sequence of operations the input spells. The input is a list of
//! records, each an op byte `o` (kind `o & 7`, flag `o & 8`, agent `(o >> 4) % 3`) and its
//! operands:
//!
//! | kind | operation | operands |
//! |---|---|---|
//! | 0 | every agent `begin_tick(tick + d)` | `d`, then per agent 3 `i8` (state / 8), or with the flag 3 raw `f32` LE |
//! | 1 | `select_neighbours` | |
//! | 2 | `local_update(round)` | `round` |
//! | 3 | `global_update` | |
//! | 4 | `dual_update`, `control` | |
//! | 5 | bytes to `msg::decode`, the message (if any) to `receive` | `len` (u16 LE), `len` bytes; with the flag a valid CRC-32 is appended first |
//! | 6 | a message built field by field (not validated: NaN, infinities, any lengths) to `receive` | see [`built`] |
//! | 7 | the agent's own State (`t % 3 == 0`), Copies (1) or Global (2) message, encoded, decoded and received by the two others | `t`; the flag quantises |
//!
//! Checked besides "never panics": the plan and the control stay finite, and every message an
//! agent builds of its own numbers is built, encodes and decodes.
//!
//! Seeds: `corpus/agent_receive/seed-*` (ADMM ticks spelled as above, valid frames of every
//! message type for agent 0, built messages, and `seed-huge-copies`: two copies near
//! `f32::MAX`, whose plain mean overflows to infinity: `Agent::global_update` must fall back to
//! a mean of scaled terms).

#![no_main]

use dss_core::msg::{decode, encode, max_encoded_len, Body, Header, Message, Values};
use dss_core::{
    Agent, AgentConfig, ControlBounds, Encoding, Fix32, Obstacle, Scalar, Shape, SsConfig,
    TrackingCost, Unicycle,
};
use libfuzzer_sys::fuzz_target;

const H: usize = 4;
const M: usize = 8;
const B: usize = 3;
/// Message capacity: H x NX = 12 values at most.
const N: usize = 16;
const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

type Unit<S> = Agent<S, Unicycle, 3, 2, 1, B, H, M>;

fn agent<S: Scalar>(id: u16) -> Unit<S> {
    let f = S::from_f64;
    let mut ss = SsConfig::new(M, H, 1, [f(0.8), f(0.8)]);
    ss.shape = Shape::tsallis_default();
    ss.bounds = Some(ControlBounds::symmetric([f(1.5), f(3.0)]));
    let mut cost = TrackingCost::new(
        [f(0.8), f(0.8), S::ZERO],
        [f(10.0), f(10.0), S::ZERO],
        [f(0.1), f(0.05)],
        [f(1.0), f(0.0), S::ZERO],
    );
    cost.agent_radius = f(0.1);
    let _ = cost.add_obstacle(Obstacle::Circle {
        center: [f(0.5), f(0.0)],
        radius: f(0.2),
    });
    let mut config = AgentConfig::new(id, ss, f(0.02));
    config.rounds = 2;
    config.max_age = 1;
    config.seed = 1;
    Agent::new(Unicycle, cost, config).expect("a valid agent")
}

/// Reads the input front to back; past its end every read is zero.
struct Input<'a>(&'a [u8]);

impl<'a> Input<'a> {
    fn byte(&mut self) -> u8 {
        match self.0.split_first() {
            Some((b, rest)) => {
                self.0 = rest;
                *b
            }
            None => 0,
        }
    }

    fn bytes(&mut self, n: usize) -> &'a [u8] {
        let (a, b) = self.0.split_at(n.min(self.0.len()));
        self.0 = b;
        a
    }

    fn f32(&mut self) -> f32 {
        f32::from_le_bytes([self.byte(), self.byte(), self.byte(), self.byte()])
    }
}

/// Type-erased access to the three agents of different number types.
trait Node {
    fn begin(&mut self, tick: u32, x: [f32; 3]);
    fn select(&mut self);
    fn local(&mut self, round: u16);
    fn global(&mut self);
    fn dual(&mut self);
    fn receive(&mut self, msg: &Message<N>);
    /// The messages of kind `t` this agent sends now.
    fn outbox(&mut self, t: u8, encoding: Encoding) -> Vec<Message<N>>;
    fn check(&self);
}

impl<S: Scalar> Node for Unit<S> {
    fn begin(&mut self, tick: u32, x: [f32; 3]) {
        let x = x.map(|v| S::from_f64(v as f64));
        let _ = self.begin_tick(tick, &x);
    }
    fn select(&mut self) {
        self.select_neighbours();
    }
    fn local(&mut self, round: u16) {
        let _ = self.local_update(round);
    }
    fn global(&mut self) {
        let _ = self.global_update();
    }
    fn dual(&mut self) {
        let _ = self.dual_update();
        let _ = self.control();
    }
    fn receive(&mut self, msg: &Message<N>) {
        let _ = Agent::receive(self, msg);
    }
    fn outbox(&mut self, t: u8, encoding: Encoding) -> Vec<Message<N>> {
        match t % 3 {
            0 => vec![self.state_message(encoding).expect("state message")],
            1 => {
                let ids: Vec<u16> = self.neighbours().collect();
                ids.into_iter()
                    .map(|j| {
                        self.copy_message(j, encoding)
                            .expect("copy message")
                            .expect("a neighbour has a copy")
                    })
                    .collect()
            }
            _ => vec![self.global_message(encoding).expect("global message")],
        }
    }
    fn check(&self) {
        assert!(self.control().iter().all(|u| u.is_finite()), "control");
        assert!(self.plan().iter().flatten().all(|u| u.is_finite()), "plan");
    }
}

/// Kind 6: `[sender] [tick offset] [body] [subject] (block block)`, the body `b % 3` (State,
/// Copy, Global) with one block for a State and two otherwise; a block is `[len] [kind]` then
/// `len % 17` raw `f32` (kind even) or a raw `f32` scale and `len % 17` `i16` (kind odd).
fn built(input: &mut Input, tick: u32) -> Message<N> {
    let sender = (input.byte() % 4) as u16;
    let tick = tick.wrapping_add(input.byte() as u32 % 3).wrapping_sub(1);
    let body = input.byte();
    let subject = (input.byte() % 4) as u16;
    let block = |input: &mut Input| {
        let len = input.byte() as usize % (N + 1);
        if input.byte() % 2 == 0 {
            let v: Vec<f32> = (0..len).map(|_| input.f32()).collect();
            Values::Plain(heapless::Vec::from_slice(&v).unwrap())
        } else {
            let scale = input.f32();
            let q: Vec<i16> = (0..len)
                .map(|_| i16::from_le_bytes([input.byte(), input.byte()]))
                .collect();
            Values::Quantised {
                scale,
                values: heapless::Vec::from_slice(&q).unwrap(),
            }
        }
    };
    let body = match body % 3 {
        0 => Body::State {
            state: block(input),
        },
        1 => Body::Copy {
            subject,
            x0: block(input),
            controls: block(input),
        },
        _ => Body::Global {
            states: block(input),
            controls: block(input),
        },
    };
    Message {
        header: Header::new(sender, tick, 0, 0),
        body,
    }
}

fuzz_target!(|data: &[u8]| {
    let mut a0: Unit<f32> = agent(0);
    let mut a1: Unit<f32> = agent(1);
    let mut a2: Unit<Fix32> = agent(2);
    let mut agents: [&mut dyn Node; 3] = [&mut a0, &mut a1, &mut a2];
    let mut input = Input(data);
    let mut tick = 0u32;
    while !input.0.is_empty() {
        let op = input.byte();
        let (kind, flag, k) = (op & 7, op & 8 != 0, ((op >> 4) % 3) as usize);
        match kind {
            0 => {
                tick = tick.wrapping_add(input.byte() as u32);
                for a in agents.iter_mut() {
                    let x = if flag {
                        [input.f32(), input.f32(), input.f32()]
                    } else {
                        [0; 3].map(|_| input.byte() as i8 as f32 / 8.0)
                    };
                    a.begin(tick, x);
                }
            }
            1 => agents[k].select(),
            2 => {
                let round = input.byte() as u16;
                agents[k].local(round);
            }
            3 => agents[k].global(),
            4 => agents[k].dual(),
            5 => {
                let len = u16::from_le_bytes([input.byte(), input.byte()]) as usize;
                let mut frame = input.bytes(len).to_vec();
                if flag {
                    let crc = CRC.checksum(&frame);
                    frame.extend_from_slice(&crc.to_le_bytes());
                }
                if let Ok(msg) = decode::<N>(&frame) {
                    agents[k].receive(&msg);
                }
            }
            6 => {
                let msg = built(&mut input, tick);
                agents[k].receive(&msg);
            }
            _ => {
                let encoding = if flag {
                    Encoding::Quantised
                } else {
                    Encoding::Plain
                };
                let t = input.byte();
                for msg in agents[k].outbox(t, encoding) {
                    let mut buf = [0u8; max_encoded_len(N)];
                    let n = encode(&msg, &mut buf).expect("an agent's message encodes");
                    let back = decode::<N>(&buf[..n]).expect("an agent's message decodes");
                    for (j, other) in agents.iter_mut().enumerate() {
                        if j != k {
                            other.receive(&back);
                        }
                    }
                }
            }
        }
        agents[k].check();
    }
    for a in agents.iter() {
        a.check();
    }
});
