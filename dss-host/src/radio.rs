//! The simulated radio: the only path between agents in the simulator.
//!
//! Every message an agent sends is one encoded frame (postcard + CRC-32, see `dss_core::msg`),
//! cut into fragments of at most `mtu` bytes. Each fragment is a radio frame, broadcast: every
//! other agent within `range` may hear it. Per frame and receiver, in this order: the sender's
//! per-phase byte budget (`bandwidth`, excess frames are not sent), loss (iid `loss`, or a
//! Gilbert-Elliott two-state channel per link), corruption (one random bit flipped; the frame CRC
//! must catch it), duplication (delivered twice). Delivered frames wait `latency` exchange phases,
//! may be shuffled per receiver (`reorder`), and are reassembled per receiver into frames in fixed
//! slots. All randomness comes from one seeded PCG stream drawn in a fixed order, so a run is the
//! same whatever the thread count.

use dss_core::msg::{fragment, fragment_count, Reassembler};
use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rayon::prelude::*;
use serde::Serialize;
use std::sync::Arc;

/// Largest encoded frame the receivers reassemble (a quadcopter global is under 2 KiB).
pub const MAX_FRAME: usize = 4096;
/// Messages in flight per receiver.
const SLOTS: usize = 64;

/// Gilbert-Elliott bursty loss: a two-state Markov chain per link, stepped once per frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GilbertElliott {
    /// Probability of going from the good to the bad state.
    pub good_to_bad: f64,
    /// Probability of going from the bad to the good state.
    pub bad_to_good: f64,
    /// Loss probability in the good state.
    pub loss_good: f64,
    /// Loss probability in the bad state.
    pub loss_bad: f64,
}

impl GilbertElliott {
    /// Long-run loss rate.
    pub fn mean_loss(&self) -> f64 {
        let p_bad = self.good_to_bad / (self.good_to_bad + self.bad_to_good);
        (1.0 - p_bad) * self.loss_good + p_bad * self.loss_bad
    }
}

/// Radio model settings. `Default`: perfect delivery, MTU 251, no range limit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RadioConfig {
    /// Independent per-frame loss probability (ignored when `burst` is set).
    pub loss: f64,
    /// Bursty loss instead of `loss`.
    pub burst: Option<GilbertElliott>,
    /// Range in metres; receivers farther away hear nothing.
    pub range: f64,
    /// Delay in exchange phases (0: delivered in the phase it was sent).
    pub latency: u32,
    /// Probability that a delivered frame arrives twice.
    pub duplication: f64,
    /// Whether frames due at a receiver in one phase arrive shuffled.
    pub reorder: bool,
    /// Probability that a delivered frame has one bit flipped.
    pub corruption: f64,
    /// Largest radio frame in bytes, fragment header included (32, 127 and 251 are common).
    pub mtu: usize,
    /// Bytes a sender may put on the air per exchange phase (`None`: unlimited).
    pub bandwidth: Option<usize>,
}

impl Default for RadioConfig {
    fn default() -> Self {
        Self {
            loss: 0.0,
            burst: None,
            range: f64::INFINITY,
            latency: 0,
            duplication: 0.0,
            reorder: false,
            corruption: 0.0,
            mtu: 251,
            bandwidth: None,
        }
    }
}

/// Per-run radio counters (radio frames unless said otherwise).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct RadioCounters {
    /// Messages handed to the radio.
    pub messages_sent: u64,
    /// Radio frames put on the air.
    pub frames_sent: u64,
    /// Bytes put on the air (fragment headers included).
    pub bytes_sent: u64,
    /// Frames not sent because the sender's per-phase budget was spent.
    pub frames_over_budget: u64,
    /// Frame receptions (one frame, one receiver) delivered.
    pub delivered: u64,
    /// Frame receptions lost.
    pub lost: u64,
    /// Frame receptions skipped because the receiver was out of range.
    pub out_of_range: u64,
    /// Extra copies delivered by duplication.
    pub duplicated: u64,
    /// Frame receptions with a bit flipped.
    pub corrupted: u64,
    /// Frames the reassembler refused (malformed or conflicting headers).
    pub rejected_fragments: u64,
    /// Complete messages reassembled and handed to the receiver.
    pub messages_delivered: u64,
}

/// How frames travel between agents: the radio model here, later UDP sockets or firmware UARTs.
pub trait Transport {
    /// Broadcasts one encoded message from agent `from`; `positions` are the agents' true
    /// positions (for the range limit).
    fn send(&mut self, from: usize, frame: &[u8], positions: &[[f64; 3]]);
    /// Ends an exchange phase: the complete messages that arrive now, as `(receiver, frame)`, in
    /// delivery order.
    fn deliver(&mut self) -> Vec<(usize, Vec<u8>)>;
    /// Counters so far.
    fn counters(&self) -> RadioCounters;
}

/// One frame on its way to one receiver.
struct Reception {
    /// Exchange phase at which it arrives.
    due: u64,
    to: usize,
    /// The frame as sent, shared by every receiver of the broadcast.
    bytes: Arc<[u8]>,
    /// The bit the channel flipped, if any.
    flipped_bit: Option<usize>,
}

/// The seeded radio model.
pub struct Radio {
    config: RadioConfig,
    rng: Pcg64,
    agents: usize,
    /// Gilbert-Elliott state per (sender, receiver) link: true = bad.
    link_bad: Vec<bool>,
    /// Frames in flight, each held once however many receivers hear it.
    queue: Vec<Reception>,
    receivers: Vec<Box<Reassembler<SLOTS, MAX_FRAME>>>,
    phase: u64,
    budget_used: Vec<usize>,
    msg_ids: Vec<u16>,
    counters: RadioCounters,
}

impl Radio {
    /// A radio for `agents` agents.
    pub fn new(config: RadioConfig, agents: usize, seed: u64) -> Self {
        Self {
            config,
            rng: Pcg64::seed_from_u64(seed ^ 0x7261_6469_6f00_0000),
            agents,
            link_bad: vec![false; agents * agents],
            queue: Vec::new(),
            receivers: (0..agents).map(|_| Box::new(Reassembler::new())).collect(),
            phase: 0,
            budget_used: vec![0; agents],
            msg_ids: vec![0; agents],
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

impl Transport for Radio {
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
            let bytes: Arc<[u8]> = Arc::from(&air[..n]);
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
                let mut flipped_bit = None;
                if self.config.corruption > 0.0 && self.uniform() < self.config.corruption {
                    flipped_bit = Some((self.rng.next_u64() % (n as u64 * 8)) as usize);
                    self.counters.corrupted += 1;
                }
                let reception = Reception {
                    due: self.phase + self.config.latency as u64,
                    to,
                    bytes: bytes.clone(),
                    flipped_bit,
                };
                if self.config.duplication > 0.0 && self.uniform() < self.config.duplication {
                    self.counters.duplicated += 1;
                    self.queue.push(Reception {
                        bytes: reception.bytes.clone(),
                        ..reception
                    });
                }
                self.queue.push(reception);
            }
        }
    }

    fn deliver(&mut self) -> Vec<(usize, Vec<u8>)> {
        let phase = self.phase;
        self.phase += 1;
        self.budget_used.iter_mut().for_each(|b| *b = 0);
        let (mut due, later): (Vec<_>, Vec<_>) = self.queue.drain(..).partition(|r| r.due <= phase);
        self.queue = later;
        if self.config.reorder {
            // Fisher-Yates with the radio's stream: deterministic for a seed.
            for i in (1..due.len()).rev() {
                let j = (self.rng.next_u64() % (i as u64 + 1)) as usize;
                due.swap(i, j);
            }
        }
        // Receivers reassemble independently, each in its own arrival order: in parallel, and
        // the same result whatever the thread count.
        let mut per_receiver: Vec<Vec<Reception>> = (0..self.agents).map(|_| Vec::new()).collect();
        self.counters.delivered += due.len() as u64;
        for r in due {
            per_receiver[r.to].push(r);
        }
        let results: Vec<(u64, Vec<Vec<u8>>)> = self
            .receivers
            .par_iter_mut()
            .zip(per_receiver.into_par_iter())
            .map(|(rx, receptions)| {
                let mut rejected = 0u64;
                let mut frames = Vec::new();
                let mut flipped = Vec::new();
                for r in receptions {
                    let bytes: &[u8] = match r.flipped_bit {
                        None => &r.bytes,
                        Some(bit) => {
                            flipped.clear();
                            flipped.extend_from_slice(&r.bytes);
                            flipped[bit / 8] ^= 1 << (bit % 8);
                            &flipped
                        }
                    };
                    match rx.push(bytes) {
                        Ok(Some(frame)) => frames.push(frame.to_vec()),
                        Ok(None) => {}
                        Err(_) => rejected += 1,
                    }
                }
                (rejected, frames)
            })
            .collect();
        let mut out = Vec::new();
        for (to, (rejected, frames)) in results.into_iter().enumerate() {
            self.counters.rejected_fragments += rejected;
            self.counters.messages_delivered += frames.len() as u64;
            out.extend(frames.into_iter().map(|f| (to, f)));
        }
        out
    }

    fn counters(&self) -> RadioCounters {
        self.counters
    }
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use dss_core::msg::{decode, encode, max_encoded_len, Body, Header, Message, Values};

    fn frame() -> Vec<u8> {
        let msg = Message::<64> {
            header: Header::new(0, 1, 0, 0),
            body: Body::State {
                state: Values::plain(&[1.0; 40]).unwrap(),
            },
        };
        let mut buf = [0u8; max_encoded_len(64)];
        let n = encode(&msg, &mut buf).unwrap();
        buf[..n].to_vec()
    }

    #[test]
    fn perfect_radio_delivers_everything_once() {
        let mut radio = Radio::new(RadioConfig::default(), 3, 1);
        let pos = [[0.0; 3]; 3];
        radio.send(0, &frame(), &pos);
        let got = radio.deliver();
        assert_eq!(got.len(), 2);
        assert!(got.iter().all(|(_, f)| decode::<64>(f).is_ok()));
        assert_eq!(radio.counters().lost, 0);
    }

    #[test]
    fn iid_loss_rate_is_close_to_the_setting() {
        let config = RadioConfig {
            loss: 0.2,
            mtu: 251,
            ..RadioConfig::default()
        };
        let mut radio = Radio::new(config, 2, 9);
        let pos = [[0.0; 3]; 2];
        for _ in 0..5000 {
            radio.send(0, &frame(), &pos);
            radio.deliver();
        }
        let c = radio.counters();
        let rate = c.lost as f64 / (c.lost + c.delivered) as f64;
        assert!((rate - 0.2).abs() < 0.02, "{rate}");
    }

    #[test]
    fn bursty_loss_has_its_mean_and_comes_in_runs() {
        let ge = GilbertElliott {
            good_to_bad: 0.05,
            bad_to_good: 0.2,
            loss_good: 0.0,
            loss_bad: 1.0,
        };
        let config = RadioConfig {
            burst: Some(ge),
            ..RadioConfig::default()
        };
        let mut radio = Radio::new(config, 2, 3);
        let pos = [[0.0; 3]; 2];
        let mut outcomes = Vec::new();
        for _ in 0..20000 {
            let before = radio.counters().lost;
            radio.send(0, &frame(), &pos);
            radio.deliver();
            outcomes.push(radio.counters().lost > before);
        }
        let rate = outcomes.iter().filter(|l| **l).count() as f64 / outcomes.len() as f64;
        assert!(
            (rate - ge.mean_loss()).abs() < 0.03,
            "{rate} vs {}",
            ge.mean_loss()
        );
        // P(loss | previous loss) is far above the mean: losses cluster.
        let pairs = outcomes.windows(2).filter(|w| w[0]).count() as f64;
        let runs = outcomes.windows(2).filter(|w| w[0] && w[1]).count() as f64;
        assert!(runs / pairs > 0.6, "{}", runs / pairs);
    }

    #[test]
    fn corruption_never_reaches_the_receiver_intact() {
        let config = RadioConfig {
            corruption: 1.0,
            mtu: 32,
            ..RadioConfig::default()
        };
        let mut radio = Radio::new(config, 2, 5);
        let pos = [[0.0; 3]; 2];
        for _ in 0..200 {
            radio.send(0, &frame(), &pos);
            for (_, f) in radio.deliver() {
                assert!(decode::<64>(&f).is_err(), "a corrupted frame decoded");
            }
        }
        assert!(radio.counters().corrupted > 0);
    }

    #[test]
    fn range_latency_duplication_and_budget() {
        let pos = [[0.0, 0.0, 0.0], [5.0, 0.0, 0.0], [50.0, 0.0, 0.0]];
        let config = RadioConfig {
            range: 10.0,
            latency: 2,
            duplication: 1.0,
            ..RadioConfig::default()
        };
        let mut radio = Radio::new(config, 3, 1);
        radio.send(0, &frame(), &pos);
        assert!(radio.deliver().is_empty());
        assert!(radio.deliver().is_empty());
        let got = radio.deliver();
        // Only agent 1 is in range; its duplicate is recognised by the reassembler.
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].0, 1);
        assert!(radio.counters().out_of_range > 0 && radio.counters().duplicated > 0);
        let config = RadioConfig {
            bandwidth: Some(100),
            mtu: 32,
            ..RadioConfig::default()
        };
        let mut radio = Radio::new(config, 2, 1);
        radio.send(0, &frame(), &pos);
        assert!(
            radio.deliver().is_empty(),
            "the frame does not fit the budget"
        );
        assert!(radio.counters().frames_over_budget > 0);
    }
}
