//! The channel: broadcast of fragments with range, per-sender byte budget, iid or bursty loss,
//! duplication, corruption (single-bit, multi-bit or burst errors), latency and reordering, all drawn from one seeded stream in a fixed
//! order; each receiver reassembles what reaches it when it is read.

use super::reassembly::{receive, Pooled, Receiver};
use super::storage::{Delivered, InFlight, OnAir};
use super::{Air, RadioCounters, Transport};
use crate::config::{CorruptionMode, RadioConfig};
use dss_core::msg::{fragment, fragment_count, SwarmKey};
use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rayon::prelude::*;
use std::ops::Range;

/// The seeded radio model.
pub struct Channel {
    config: RadioConfig,
    /// The swarm key the receivers check frames under (with `auth`).
    key: Option<SwarmKey>,
    rng: Pcg64,
    agents: usize,
    /// Gilbert-Elliott state per (sender, receiver) link: true = bad (empty without `burst`).
    link_bad: Vec<bool>,
    /// Per receiver: the fragments in flight to it, in sending order (so those due by a phase
    /// come first: the latency is the same for all).
    queues: Vec<Vec<InFlight>>,
    /// Receptions queued so far (the next [`InFlight::order`]).
    sent_order: u64,
    on_air: OnAir,
    /// The messages of the receivers read last ([`Transport::receive`]), one per receiver of
    /// the range read: only a batch of receivers holds its messages at a time.
    delivered: Vec<Delivered>,
    receivers: Vec<Receiver>,
    /// The exchange phase on the air (the one that ended is `phase - 1`).
    phase: u64,
    budget_used: Vec<usize>,
    msg_ids: Vec<u16>,
    /// The foreign transmitter's fragments (in [`OnAir`]) with the phase they are sent in:
    /// every agent hears each in that phase.
    foreign: Vec<(u64, u32)>,
    counters: RadioCounters,
}

impl Channel {
    /// A channel for `agents` agents.
    pub fn new(config: RadioConfig, agents: usize, seed: u64) -> Self {
        Self {
            config,
            key: config.auth.then(|| SwarmKey::new(&config.key)),
            rng: Pcg64::seed_from_u64(seed ^ 0x7261_6469_6f00_0000),
            agents,
            link_bad: vec![
                false;
                if config.burst.is_some() {
                    agents * agents
                } else {
                    0
                }
            ],
            queues: (0..agents).map(|_| Vec::new()).collect(),
            sent_order: 0,
            on_air: OnAir::default(),
            delivered: Vec::new(),
            receivers: (0..agents)
                .map(|_| Receiver::with_store(Pooled::default()))
                .collect(),
            phase: 0,
            budget_used: vec![0; agents],
            msg_ids: vec![0; agents],
            foreign: Vec::new(),
            counters: RadioCounters::default(),
        }
    }

    fn uniform(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn lost(&mut self, from: usize, to: usize) -> bool {
        match self.config.burst {
            None => self.config.loss > 0.0 && self.uniform() < self.config.loss,
            Some(ge) => {
                let link = from * self.agents + to;
                let bad = self.link_bad[link];
                let flip = self.uniform() < if bad { ge.bad_to_good } else { ge.good_to_bad };
                let bad = bad != flip;
                self.link_bad[link] = bad;
                self.uniform() < if bad { ge.loss_bad } else { ge.loss_good }
            }
        }
    }
}

impl Air for Channel {
    fn transmit_foreign(&mut self, from: u16, id: u16, frame: &[u8]) {
        let Ok(count) = fragment_count(frame.len(), self.config.mtu) else {
            return;
        };
        let mut air = vec![0u8; self.config.mtu];
        for index in 0..count {
            let Ok(n) = fragment(frame, from, id, self.config.mtu, index, &mut air) else {
                continue;
            };
            let fragment = self.on_air.push(&air[..n]);
            self.foreign.push((self.phase, fragment));
        }
    }
}

impl Transport for Channel {
    fn send(&mut self, from: usize, frame: &[u8], positions: &[[f64; 3]]) {
        self.counters.messages_sent += 1;
        let id = self.msg_ids[from];
        self.msg_ids[from] = id.wrapping_add(1);
        let Ok(count) = fragment_count(frame.len(), self.config.mtu) else {
            return; // an MTU below the fragment header was refused when the scenario was read
        };
        let mut air = vec![0u8; self.config.mtu];
        for index in 0..count {
            let Ok(n) = fragment(frame, from as u16, id, self.config.mtu, index, &mut air) else {
                continue;
            };
            if let Some(budget) = self.config.bandwidth {
                if self.budget_used[from] + n > budget {
                    self.counters.frames_over_budget += 1;
                    continue;
                }
            }
            self.budget_used[from] += n;
            self.counters.frames_sent += 1;
            self.counters.bytes_sent += n as u64;
            let fragment = self.on_air.push(&air[..n]);
            for to in 0..self.agents {
                if to == from {
                    continue;
                }
                let d = distance(&positions[from], &positions[to]);
                if d > self.config.range {
                    self.counters.out_of_range += 1;
                    continue;
                }
                if self.lost(from, to) {
                    self.counters.lost += 1;
                    continue;
                }
                let copies =
                    if self.config.duplication > 0.0 && self.uniform() < self.config.duplication {
                        self.counters.duplicated += 1;
                        2
                    } else {
                        1
                    };
                let due = self.phase + self.config.latency as u64;
                for _ in 0..copies {
                    let corrupt =
                        self.config.corruption > 0.0 && self.uniform() < self.config.corruption;
                    let (fragment, flipped_bit) = if corrupt {
                        let (copy, bit) = self.corrupt(fragment, n);
                        (copy, Some(bit))
                    } else {
                        (fragment, None)
                    };
                    self.queues[to].push(InFlight {
                        due,
                        order: self.sent_order,
                        to: to as u32,
                        fragment,
                        flipped_bit,
                    });
                    self.sent_order += 1;
                }
            }
        }
    }

    fn end_phase(&mut self) {
        self.budget_used.iter_mut().for_each(|b| *b = 0);
        // The foreign fragments of earlier phases were heard then; those of this phase stay.
        let phase = self.phase;
        self.foreign.retain(|&(sent, _)| sent == phase);
        self.on_air.keep_only(&mut self.queues, &mut self.foreign);
        if self.config.reorder {
            self.shuffle_due();
        }
        self.phase += 1;
    }

    fn receive(&mut self, receivers: Range<usize>) -> &[Delivered] {
        let ended = self.phase.wrapping_sub(1);
        if self.delivered.len() < receivers.len() {
            self.delivered
                .resize_with(receivers.len(), Delivered::default);
        }
        let foreign: Vec<u32> = self
            .foreign
            .iter()
            .filter(|&&(sent, _)| sent == ended)
            .map(|&(_, f)| f)
            .collect();
        let (on_air, key) = (&self.on_air, self.key.as_ref());
        let counters = self.receivers[receivers.clone()]
            .par_iter_mut()
            .zip(self.queues[receivers.clone()].par_iter_mut())
            .zip(self.delivered.par_iter_mut())
            .map(|((rx, queue), delivered)| {
                let due = queue.partition_point(|f| f.due <= ended);
                let c = receive(rx, &queue[..due], &foreign, on_air, key, delivered);
                queue.drain(..due);
                c
            })
            .reduce(RadioCounters::default, |mut a, b| {
                a.add_receptions(&b);
                a
            });
        self.counters.add_receptions(&counters);
        &self.delivered[..receivers.len()]
    }

    fn skip(&mut self, receivers: Range<usize>) {
        let ended = self.phase.wrapping_sub(1);
        for queue in &mut self.queues[receivers] {
            let due = queue.partition_point(|f| f.due <= ended);
            queue.drain(..due);
        }
    }

    fn counters(&self) -> RadioCounters {
        self.counters
    }
}

impl Channel {
    /// Draws the error of one corrupted reception of `fragment` (`n` bytes) by the radio's
    /// [`CorruptionMode`]: the fragment the reception carries and the bit its receiver flips
    /// ([`InFlight::flipped_bit`]). A single-bit error is the bit alone (one draw); an error
    /// of several bits is a copy of the fragment on the air with every erroneous bit but the
    /// last flipped, and that last bit.
    fn corrupt(&mut self, fragment: u32, n: usize) -> (u32, u32) {
        let bits = n as u64 * 8;
        let mut errors = Vec::new();
        match self.config.corruption_mode {
            CorruptionMode::Bits(k) => {
                let k = (k as u64).clamp(1, bits) as usize;
                while errors.len() < k {
                    let bit = (self.rng.next_u64() % bits) as u32;
                    if !errors.contains(&bit) {
                        errors.push(bit);
                    }
                }
            }
            CorruptionMode::Burst(b) => {
                let b = (b as u64).clamp(1, bits);
                let start = self.rng.next_u64() % (bits - b + 1);
                let mut draw = 0;
                for i in 0..b {
                    if i % 64 == 0 {
                        draw = self.rng.next_u64();
                    }
                    if i == 0 || i == b - 1 || (draw >> (i % 64)) & 1 == 1 {
                        errors.push((start + i) as u32);
                    }
                }
            }
        }
        let last = errors.pop().expect("an error has at least one bit");
        if errors.is_empty() {
            return (fragment, last);
        }
        let mut copy = self.on_air.get(fragment).to_vec();
        for bit in errors {
            copy[bit as usize / 8] ^= 1 << (bit % 8);
        }
        (self.on_air.push(&copy), last)
    }

    /// Shuffles the receptions due in the phase that ends (Fisher-Yates over all of them in
    /// sending order, with the radio's stream: deterministic for a seed) and puts them back in
    /// front of their receivers' queues in the shuffled order.
    fn shuffle_due(&mut self) {
        let phase = self.phase;
        let mut due: Vec<InFlight> = Vec::new();
        for queue in &mut self.queues {
            let n = queue.partition_point(|f| f.due <= phase);
            due.extend(queue.drain(..n));
        }
        due.sort_unstable_by_key(|f| f.order);
        for i in (1..due.len()).rev() {
            let j = (self.rng.next_u64() % (i as u64 + 1)) as usize;
            due.swap(i, j);
        }
        let mut front: Vec<Vec<InFlight>> = vec![Vec::new(); self.agents];
        for f in due {
            front[f.to as usize].push(f);
        }
        for (queue, mut first) in self.queues.iter_mut().zip(front) {
            first.append(queue);
            *queue = first;
        }
    }
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frame of `len` bytes (the channel carries any bytes; the receivers only reassemble).
    fn frame(len: usize, tag: u8) -> Vec<u8> {
        (0..len).map(|i| (i as u8).wrapping_mul(31) ^ tag).collect()
    }

    /// Every agent broadcasts a frame of several fragments per phase; each receiver is read.
    fn broadcast(channel: &mut Channel, agents: usize, phases: usize, len: usize) {
        let positions = vec![[0.0; 3]; agents];
        for p in 0..phases {
            for from in 0..agents {
                channel.send(from, &frame(len, (p + from) as u8), &positions);
            }
            channel.end_phase();
            let delivered = channel.receive(0..agents);
            assert!(delivered.iter().all(|d| d.len() == agents - 1));
        }
    }

    #[test]
    fn reassembly_buffers_follow_the_frames_in_flight_not_the_agents() {
        // On a lossless channel a receiver completes each frame before the next one starts:
        // it holds one buffer for the frame in flight and one for the frame handed out,
        // however many agents send (64 fixed 4 KiB slots would be 256 KiB).
        let len = 300;
        for agents in [8, 200] {
            let config = RadioConfig {
                mtu: 32,
                ..RadioConfig::default()
            };
            let mut channel = Channel::new(config, agents, 1);
            broadcast(&mut channel, agents, 3, len);
            for rx in &channel.receivers {
                assert!(rx.store().allocated() <= 2, "{}", rx.store().allocated());
                assert!(rx.store().bytes() <= 2 * len, "{}", rx.store().bytes());
            }
        }
    }

    #[test]
    fn receivers_read_in_batches_hear_what_they_hear_read_at_once() {
        let config = RadioConfig {
            loss: 0.2,
            duplication: 0.2,
            corruption: 0.1,
            latency: 1,
            reorder: true,
            mtu: 40,
            ..RadioConfig::default()
        };
        let agents = 23;
        let positions = vec![[0.0; 3]; agents];
        let mut whole = Channel::new(config, agents, 4);
        let mut batched = Channel::new(config, agents, 4);
        let mut heard = 0;
        for p in 0..6 {
            for channel in [&mut whole, &mut batched] {
                for from in 0..agents {
                    channel.send(from, &frame(50 + 13 * from, p as u8), &positions);
                }
                channel.end_phase();
            }
            let all: Vec<Vec<Vec<u8>>> = whole
                .receive(0..agents)
                .iter()
                .map(|d| d.iter().map(<[u8]>::to_vec).collect())
                .collect();
            let mut read = Vec::new();
            for first in (0..agents).step_by(5) {
                let range = first..(first + 5).min(agents);
                read.extend(
                    batched
                        .receive(range)
                        .iter()
                        .map(|d| d.iter().map(<[u8]>::to_vec).collect::<Vec<_>>()),
                );
            }
            assert_eq!(all, read, "phase {p}");
            heard += all.iter().flatten().count();
        }
        assert!(heard > 0);
        assert_eq!(whole.counters(), batched.counters());
        assert!(whole.counters().rejected_corrupt > 0 && whole.counters().duplicate_fragments > 0);
    }
}
