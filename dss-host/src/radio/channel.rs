//! The channel: broadcast of fragments with range, per-sender byte budget, iid or bursty loss,
//! duplication, corruption, latency and reordering, all drawn from one seeded stream in a fixed
//! order; each receiver reassembles what reaches it.

use super::reassembly::receive;
use super::storage::{Delivered, InFlight, OnAir};
use super::{Air, RadioCounters, Transport, MAX_FRAME, SLOTS};
use crate::config::RadioConfig;
use dss_core::msg::{fragment, fragment_count, Reassembler};
use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rayon::prelude::*;

/// The seeded radio model.
pub struct Channel {
    config: RadioConfig,
    rng: Pcg64,
    agents: usize,
    /// Gilbert-Elliott state per (sender, receiver) link: true = bad.
    link_bad: Vec<bool>,
    /// Per receiver: the fragments in flight to it, in sending order.
    queues: Vec<Vec<InFlight>>,
    /// Receptions queued so far (the next [`InFlight::order`]).
    sent_order: u64,
    on_air: OnAir,
    /// Per receiver: the fragments arriving in this phase (kept between phases for capacity).
    arrivals: Vec<Vec<(bool, InFlight)>>,
    /// Per receiver: the messages delivered in the last phase.
    delivered: Vec<Delivered>,
    receivers: Vec<Box<Reassembler<SLOTS, MAX_FRAME>>>,
    phase: u64,
    budget_used: Vec<usize>,
    msg_ids: Vec<u16>,
    /// The foreign transmitter's receptions of this phase, one per agent and fragment.
    foreign: Vec<InFlight>,
    counters: RadioCounters,
}

impl Channel {
    /// A channel for `agents` agents.
    pub fn new(config: RadioConfig, agents: usize, seed: u64) -> Self {
        Self {
            config,
            rng: Pcg64::seed_from_u64(seed ^ 0x7261_6469_6f00_0000),
            agents,
            link_bad: vec![false; agents * agents],
            queues: (0..agents).map(|_| Vec::new()).collect(),
            sent_order: 0,
            on_air: OnAir::default(),
            arrivals: (0..agents).map(|_| Vec::new()).collect(),
            delivered: vec![Delivered::default(); agents],
            receivers: (0..agents).map(|_| Box::new(Reassembler::new())).collect(),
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
            for to in 0..self.agents {
                self.foreign.push(InFlight {
                    due: self.phase,
                    order: 0,
                    to: to as u32,
                    fragment,
                    flipped_bit: None,
                });
            }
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
                    let flipped_bit =
                        corrupt.then(|| (self.rng.next_u64() % (n as u64 * 8)) as u32);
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

    fn deliver(&mut self) -> &[Delivered] {
        let phase = self.phase;
        self.budget_used.iter_mut().for_each(|b| *b = 0);
        // What arrives now, per receiver in sending order (each receiver's queue is).
        let arrivals = &mut self.arrivals;
        arrivals
            .par_iter_mut()
            .zip(self.queues.par_iter_mut())
            .for_each(|(arrivals, queue)| {
                arrivals.clear();
                queue.retain(|f| {
                    let now = f.due <= phase;
                    if now {
                        arrivals.push((false, *f));
                    }
                    !now
                });
            });
        if self.config.reorder {
            // Fisher-Yates over all arrivals in sending order, with the radio's stream:
            // deterministic for a seed.
            let mut due: Vec<InFlight> = arrivals
                .iter_mut()
                .flat_map(|a| a.drain(..))
                .map(|(_, f)| f)
                .collect();
            due.sort_unstable_by_key(|f| f.order);
            for i in (1..due.len()).rev() {
                let j = (self.rng.next_u64() % (i as u64 + 1)) as usize;
                due.swap(i, j);
            }
            for f in due {
                arrivals[f.to as usize].push((false, f));
            }
        }
        for f in self.foreign.drain(..) {
            self.arrivals[f.to as usize].push((true, f));
        }
        self.phase += 1;
        let on_air = &self.on_air;
        let counters = self
            .receivers
            .par_iter_mut()
            .zip(self.arrivals.par_iter())
            .zip(self.delivered.par_iter_mut())
            .map(|((rx, arrivals), delivered)| receive(rx, arrivals, on_air, delivered))
            .reduce(RadioCounters::default, |mut a, b| {
                a.add_receptions(&b);
                a
            });
        self.on_air.keep_only(&mut self.queues);
        self.counters.add_receptions(&counters);
        &self.delivered
    }

    fn counters(&self) -> RadioCounters {
        self.counters
    }
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}
