//! The simulated radio: the only path between agents in the simulator.
//!
//! Every message an agent sends is one encoded frame (postcard + CRC-32, see `dss_core::msg`;
//! with `auth`, a 16-byte HMAC tag before the CRC), cut into fragments of at most `mtu` bytes,
//! each with its own CRC-16. Each fragment is a radio frame, broadcast: every other agent within
//! `range` may hear it. Per frame and receiver, in this order: the sender's per-phase byte budget
//! (`bandwidth`, excess frames are not sent), loss (iid `loss`, or a Gilbert-Elliott two-state
//! channel per link), duplication (delivered twice), and for each copy delivered, corruption (one
//! random bit flipped). Delivered frames wait `latency` exchange phases, may be shuffled per
//! receiver (`reorder`), and are reassembled per receiver into frames in fixed slots, where every
//! fragment's CRC-16 is checked on arrival: each corrupted reception is refused and counted
//! (`rejected_corrupt == corrupted`, both counted when the frame reaches its receiver). All
//! randomness comes from one seeded PCG stream drawn in a fixed order, so a run is the same
//! whatever the thread count.
//!
//! An optional foreign transmitter (`attack`) listens to every message and, in each exchange
//! phase, injects forged messages (a captured message with its plan changed and its `seq`
//! advanced, sealed under the attacker's own key, or with no MAC) and verbatim replays of
//! captured genuine messages. It draws from a stream of its own and transmits after the genuine
//! frames of the phase, from its own radio id (it does not spoof fragment headers: that would be
//! jamming, which no MAC prevents), so when every injected frame is refused the swarm's run is
//! exactly the run without it.

use crate::config::MSG_CAPACITY;
pub use crate::config::{Attack, GilbertElliott, RadioConfig, DEFAULT_SWARM_KEY};
use dss_core::msg::{
    decode, encode, encode_auth, fragment, fragment_count, max_encoded_auth_len, open_auth, Body,
    FragmentError, Message, Reassembler, SwarmKey, Values,
};
use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::VecDeque;

/// Largest encoded frame the receivers reassemble (a quadcopter global is under 2 KiB).
pub const MAX_FRAME: usize = 4096;
/// Messages in flight per receiver.
const SLOTS: usize = 64;
/// Messages the attacker remembers for replays.
const CAPTURED: usize = 256;

/// Per-run radio counters (radio frames, i.e. fragments, unless said otherwise). The
/// attacker's frames are counted only in `injected_*`.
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
    /// Frame receptions (one frame, one receiver) delivered to the receiver's reassembler,
    /// duplicates and corrupted ones included.
    pub delivered: u64,
    /// Frame receptions lost.
    pub lost: u64,
    /// Frame receptions skipped because the receiver was out of range.
    pub out_of_range: u64,
    /// Extra copies made by duplication.
    pub duplicated: u64,
    /// Delivered frame receptions with a bit flipped.
    pub corrupted: u64,
    /// Delivered frame receptions refused for their CRC-16 (every corrupted one: the test
    /// suites hold `rejected_corrupt == corrupted`).
    pub rejected_corrupt: u64,
    /// Duplicate frame receptions dropped by the reassembler.
    pub duplicate_fragments: u64,
    /// Frame receptions the reassembler refused otherwise (malformed or conflicting headers).
    pub rejected_fragments: u64,
    /// Complete messages reassembled and handed to the receiver.
    pub messages_delivered: u64,
    /// Forged messages the attacker put on the air.
    pub injected_forged: u64,
    /// Replayed messages the attacker put on the air.
    pub injected_replayed: u64,
    /// The attacker's messages reassembled and handed to a receiver (each goes to every
    /// agent, without loss).
    pub injected_delivered: u64,
}

impl RadioCounters {
    /// Adds the counts the receivers keep (what their reassembly made of the arrivals).
    fn add_receptions(&mut self, other: &RadioCounters) {
        self.delivered += other.delivered;
        self.corrupted += other.corrupted;
        self.injected_delivered += other.injected_delivered;
        self.messages_delivered += other.messages_delivered;
        self.duplicate_fragments += other.duplicate_fragments;
        self.rejected_corrupt += other.rejected_corrupt;
        self.rejected_fragments += other.rejected_fragments;
    }
}

/// How frames travel between agents: the radio model here, later UDP sockets or firmware UARTs.
pub trait Transport {
    /// Broadcasts one encoded message from agent `from`; `positions` are the agents' true
    /// positions (for the range limit).
    fn send(&mut self, from: usize, frame: &[u8], positions: &[[f64; 3]]);
    /// Ends an exchange phase: the complete messages that arrive now, per receiver (one entry
    /// per agent), each in delivery order.
    fn deliver(&mut self) -> &[Delivered];
    /// Counters so far.
    fn counters(&self) -> RadioCounters;
}

/// The complete messages one receiver got in an exchange phase, in delivery order, one after
/// another in one buffer.
#[derive(Clone, Debug, Default)]
pub struct Delivered {
    bytes: Vec<u8>,
    /// End of each message in `bytes`.
    ends: Vec<usize>,
}

impl Delivered {
    /// Forgets the messages, keeps the buffers.
    pub fn clear(&mut self) {
        self.bytes.clear();
        self.ends.clear();
    }

    /// Appends a message.
    pub fn push(&mut self, frame: &[u8]) {
        self.bytes.extend_from_slice(frame);
        self.ends.push(self.bytes.len());
    }

    /// Number of messages.
    pub fn len(&self) -> usize {
        self.ends.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }

    /// The messages, in delivery order.
    pub fn iter(&self) -> impl Iterator<Item = &[u8]> + '_ {
        let starts = core::iter::once(0).chain(self.ends.iter().copied());
        starts
            .zip(self.ends.iter())
            .map(|(a, &b)| &self.bytes[a..b])
    }
}

/// A fragment on its way to one receiver (small and without a reference count: a swarm of 64
/// has about 20,000 of them in flight per exchange).
#[derive(Clone, Copy)]
struct InFlight {
    /// Exchange phase at which it arrives.
    due: u64,
    /// Place in the radio's sending order (the order [`RadioConfig::reorder`] shuffles).
    order: u64,
    to: u32,
    /// The fragment as sent, in [`OnAir`]: held once for every receiver of the broadcast.
    fragment: u32,
    /// The bit the channel flipped on the way to this receiver, if any.
    flipped_bit: Option<u32>,
}

/// The bytes of every fragment still in flight, one after another.
#[derive(Default)]
struct OnAir {
    bytes: Vec<u8>,
    /// Start of each fragment in `bytes` (and its end: the next start, or the end of `bytes`).
    starts: Vec<usize>,
}

impl OnAir {
    /// Stores a fragment; returns its index.
    fn push(&mut self, fragment: &[u8]) -> u32 {
        self.starts.push(self.bytes.len());
        self.bytes.extend_from_slice(fragment);
        (self.starts.len() - 1) as u32
    }

    fn get(&self, index: u32) -> &[u8] {
        let i = index as usize;
        let end = self.starts.get(i + 1).copied().unwrap_or(self.bytes.len());
        &self.bytes[self.starts[i]..end]
    }

    /// Forgets the fragments stored before the first one a reception in `queues` still refers
    /// to (all of them when nothing is in flight) and renumbers the queues' references.
    fn keep_only(&mut self, queues: &mut [Vec<InFlight>]) {
        let Some(first) = queues.iter().flatten().map(|f| f.fragment).min() else {
            self.bytes.clear();
            self.starts.clear();
            return;
        };
        let cut = self.starts[first as usize];
        self.bytes.drain(..cut);
        self.starts.drain(..first as usize);
        self.starts.iter_mut().for_each(|s| *s -= cut);
        queues
            .iter_mut()
            .flatten()
            .for_each(|f| f.fragment -= first);
    }
}

/// The foreign transmitter's state.
struct Attacker {
    attack: Attack,
    rng: Pcg64,
    /// Its own key (never the swarm's).
    key: SwarmKey,
    /// The last messages heard, for replays.
    captured: VecDeque<Vec<u8>>,
    /// The messages heard in this phase, to forge from.
    this_phase: Vec<Vec<u8>>,
    msg_id: u16,
    forged: u64,
}

/// The seeded radio model.
pub struct Radio {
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
    attacker: Option<Attacker>,
    counters: RadioCounters,
}

impl Radio {
    /// A radio for `agents` agents.
    pub fn new(config: RadioConfig, agents: usize, seed: u64) -> Self {
        let attacker = config.attack.map(|attack| {
            let own = if config.key == [0xA5; 32] {
                [0x5A; 32]
            } else {
                [0xA5; 32]
            };
            Attacker {
                attack,
                rng: Pcg64::seed_from_u64(seed ^ 0x6174_7461_636b_0000),
                key: SwarmKey::new(&own),
                captured: VecDeque::new(),
                this_phase: Vec::new(),
                msg_id: 0,
                forged: 0,
            }
        });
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
            attacker,
            counters: RadioCounters::default(),
        }
    }

    /// [`Transport::deliver`] as `(receiver, frame)` pairs, receiver by receiver, each in
    /// delivery order.
    pub fn deliver_frames(&mut self) -> Vec<(usize, Vec<u8>)> {
        let delivered = self.deliver();
        let mut out = Vec::new();
        for (to, frames) in delivered.iter().enumerate() {
            out.extend(frames.iter().map(|f| (to, f.to_vec())));
        }
        out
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

    /// The attacker's messages of this phase, fragmented from its own radio id, for every
    /// agent (no loss, no corruption), due now.
    fn inject(&mut self) -> Vec<InFlight> {
        let Some(a) = self.attacker.as_mut() else {
            return Vec::new();
        };
        let mut messages = Vec::new();
        for _ in 0..a.attack.forged {
            if a.this_phase.is_empty() {
                break;
            }
            let pick = (a.rng.next_u64() % a.this_phase.len() as u64) as usize;
            let with_key = a.forged % 2 == 0;
            if let Some(f) = forge(
                &a.this_phase[pick],
                self.config.auth,
                with_key.then_some(&a.key),
            ) {
                a.forged += 1;
                self.counters.injected_forged += 1;
                messages.push(f);
            }
        }
        for _ in 0..a.attack.replayed {
            if a.captured.is_empty() {
                break;
            }
            let pick = (a.rng.next_u64() % a.captured.len() as u64) as usize;
            self.counters.injected_replayed += 1;
            messages.push(a.captured[pick].clone());
        }
        a.this_phase.clear();
        let from = self.agents as u16; // the attacker's own radio id
        let mut out = Vec::new();
        let mut air = vec![0u8; self.config.mtu];
        for frame in messages {
            let id = a.msg_id;
            a.msg_id = a.msg_id.wrapping_add(1);
            let Ok(count) = fragment_count(frame.len(), self.config.mtu) else {
                continue;
            };
            for index in 0..count {
                let Ok(n) = fragment(&frame, from, id, self.config.mtu, index, &mut air) else {
                    continue;
                };
                let fragment = self.on_air.push(&air[..n]);
                for to in 0..self.agents {
                    out.push(InFlight {
                        due: self.phase,
                        order: 0,
                        to: to as u32,
                        fragment,
                        flipped_bit: None,
                    });
                }
            }
        }
        out
    }
}

/// A forged message from a captured frame `genuine`: every number changed, `seq` advanced by
/// 2^20 (so that a replay guard would take it as new), sealed under `key` or, with `None`,
/// sent as a plain frame without a MAC. `None` if the capture does not decode.
fn forge(genuine: &[u8], auth: bool, key: Option<&SwarmKey>) -> Option<Vec<u8>> {
    // Anyone can read a frame: the tag only authenticates it.
    let mut msg = if auth {
        open_auth(genuine).ok()?.decode_unverified::<MSG_CAPACITY>()
    } else {
        decode::<MSG_CAPACITY>(genuine)
    }
    .ok()?;
    msg.header.seq = msg.header.seq.wrapping_add(1 << 20);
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

impl Transport for Radio {
    fn send(&mut self, from: usize, frame: &[u8], positions: &[[f64; 3]]) {
        self.counters.messages_sent += 1;
        if let Some(a) = self.attacker.as_mut() {
            if a.captured.len() == CAPTURED {
                a.captured.pop_front();
            }
            a.captured.push_back(frame.to_vec());
            a.this_phase.push(frame.to_vec());
        }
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
        for f in self.inject() {
            self.arrivals[f.to as usize].push((true, f));
        }
        self.phase += 1;
        let on_air = &self.on_air;
        let counters = self
            .receivers
            .par_iter_mut()
            .zip(self.arrivals.par_iter())
            .zip(self.delivered.par_iter_mut())
            .map(|((rx, arrivals), delivered)| {
                let mut c = RadioCounters::default();
                let mut flipped = Vec::new();
                delivered.clear();
                for (injected, f) in arrivals {
                    if !injected {
                        c.delivered += 1;
                        c.corrupted += f.flipped_bit.is_some() as u64;
                    }
                    let sent = on_air.get(f.fragment);
                    let bytes: &[u8] = match f.flipped_bit {
                        None => sent,
                        Some(bit) => {
                            flipped.clear();
                            flipped.extend_from_slice(sent);
                            flipped[bit as usize / 8] ^= 1 << (bit % 8);
                            &flipped
                        }
                    };
                    let duplicates = rx.duplicates();
                    match rx.push(bytes) {
                        Ok(Some(frame)) => {
                            if *injected {
                                c.injected_delivered += 1;
                            } else {
                                c.messages_delivered += 1;
                            }
                            delivered.push(frame);
                        }
                        Ok(None) => {
                            c.duplicate_fragments +=
                                rx.duplicates().wrapping_sub(duplicates) as u64;
                        }
                        Err(FragmentError::BadCrc) => c.rejected_corrupt += 1,
                        Err(_) => c.rejected_fragments += 1,
                    }
                }
                c
            })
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

#[cfg(test)]
mod tests {
    use super::*;
    use dss_core::msg::{max_encoded_len, Header};

    #[test]
    fn delivered_gives_back_its_messages_in_order() {
        let mut d = Delivered::default();
        assert!(d.is_empty() && d.iter().next().is_none());
        d.push(b"one");
        d.push(b"");
        d.push(b"three");
        assert_eq!(d.len(), 3);
        assert_eq!(d.iter().collect::<Vec<_>>(), [&b"one"[..], b"", b"three"]);
        d.clear();
        assert!(d.is_empty() && d.iter().next().is_none());
    }

    #[test]
    fn on_air_keeps_what_is_still_in_flight() {
        let mut air = OnAir::default();
        let ids: Vec<u32> = [&b"ab"[..], b"cde", b"f", b"ghij"]
            .iter()
            .map(|f| air.push(f))
            .collect();
        assert_eq!(ids, [0, 1, 2, 3]);
        assert_eq!(air.get(1), b"cde");
        assert_eq!(air.get(3), b"ghij");
        let late = |fragment| InFlight {
            due: 9,
            order: 0,
            to: 0,
            fragment,
            flipped_bit: None,
        };
        let mut queues = vec![vec![late(3)], vec![], vec![late(2)]];
        air.keep_only(&mut queues);
        // The two fragments before the first one in flight are gone; references renumbered.
        assert_eq!(
            queues
                .iter()
                .flatten()
                .map(|f| f.fragment)
                .collect::<Vec<_>>(),
            [1, 0]
        );
        assert_eq!(air.get(0), b"f");
        assert_eq!(air.get(1), b"ghij");
        assert_eq!(air.push(b"kl"), 2);
        air.keep_only(&mut []);
        assert!(air.bytes.is_empty() && air.starts.is_empty());
    }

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
        let got = radio.deliver_frames();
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
            radio.deliver_frames();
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
            radio.deliver_frames();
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
            for (_, f) in radio.deliver_frames() {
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
        assert!(radio.deliver_frames().is_empty());
        assert!(radio.deliver_frames().is_empty());
        let got = radio.deliver_frames();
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
            radio.deliver_frames().is_empty(),
            "the frame does not fit the budget"
        );
        assert!(radio.counters().frames_over_budget > 0);
    }

    /// Frames of several senders and sizes, sent and delivered for `phases` exchange phases,
    /// then flushed; returns the radio and every delivered frame with its receiver.
    fn traffic(
        config: RadioConfig,
        seed: u64,
        phases: usize,
    ) -> (Radio, Vec<Vec<u8>>, Vec<Vec<u8>>) {
        let agents = 4;
        let mut radio = Radio::new(config, agents, seed);
        let pos = [[0.0; 3]; 4];
        let mut sent = Vec::new();
        let mut got = Vec::new();
        for p in 0..phases {
            for from in 0..agents {
                let len = 1 + (p * 7 + from * 13) % 60;
                let msg = Message::<64> {
                    header: Header::new(from as u16, p as u32, 0, p as u32),
                    body: Body::State {
                        state: Values::plain(&vec![p as f32 * 0.5; len]).unwrap(),
                    },
                };
                let mut buf = [0u8; max_encoded_len(64)];
                let n = encode(&msg, &mut buf).unwrap();
                radio.send(from, &buf[..n], &pos);
                sent.push(buf[..n].to_vec());
            }
            got.extend(radio.deliver_frames().into_iter().map(|(_, f)| f));
        }
        for _ in 0..=config.latency {
            got.extend(radio.deliver_frames().into_iter().map(|(_, f)| f));
        }
        (radio, sent, got)
    }

    #[test]
    fn every_corrupted_reception_is_rejected_and_nothing_corrupted_is_delivered() {
        for (k, corruption) in [0.01, 0.05, 0.1, 0.2, 0.5].into_iter().enumerate() {
            for seed in 0..4u64 {
                let config = RadioConfig {
                    loss: 0.1,
                    corruption,
                    duplication: 0.1,
                    reorder: true,
                    latency: (seed % 2) as u32,
                    mtu: 32,
                    ..RadioConfig::default()
                };
                let (radio, sent, got) = traffic(config, seed * 10 + k as u64, 60);
                let c = radio.counters();
                assert!(c.corrupted > 0, "{c:?}");
                assert_eq!(
                    c.corrupted, c.rejected_corrupt,
                    "{corruption} {seed}: {c:?}"
                );
                assert_eq!(c.rejected_fragments, 0, "{c:?}");
                for f in &got {
                    assert!(
                        sent.contains(f),
                        "a delivered frame differs from every sent one"
                    );
                    assert!(decode::<64>(f).is_ok());
                }
                assert!(c.duplicate_fragments > 0 && c.duplicate_fragments <= c.duplicated);
            }
        }
    }

    #[test]
    fn the_attacker_forges_and_replays_from_its_own_radio_id() {
        let key = SwarmKey::new(&DEFAULT_SWARM_KEY);
        let config = RadioConfig {
            auth: true,
            attack: Some(Attack {
                forged: 2,
                replayed: 3,
            }),
            ..RadioConfig::default()
        };
        let mut radio = Radio::new(config, 3, 1);
        let pos = [[0.0; 3]; 3];
        let mut sent = Vec::new();
        let mut forged = 0;
        let mut replayed = 0;
        for p in 0..20u32 {
            let msg = Message::<64> {
                header: Header::new(0, p, 0, p),
                body: Body::State {
                    state: Values::plain(&[1.0, 2.0, 3.0]).unwrap(),
                },
            };
            let mut buf = [0u8; max_encoded_auth_len(64)];
            let n = encode_auth(&msg, &key, &mut buf).unwrap();
            radio.send(0, &buf[..n], &pos);
            sent.push(buf[..n].to_vec());
            for (_, f) in radio.deliver_frames() {
                match dss_core::msg::decode_auth::<64>(&f, &key) {
                    Ok(_) => {
                        assert!(sent.contains(&f));
                        replayed += 1;
                    }
                    Err(dss_core::msg::DecodeError::BadMac) => forged += 1,
                    Err(e) => panic!("{e}"),
                }
            }
        }
        let c = radio.counters();
        assert_eq!(c.injected_forged, 40);
        assert_eq!(c.injected_replayed, 60);
        assert_eq!(c.injected_delivered, 3 * 100);
        // Every agent hears every injected message; the genuine ones reach agents 1 and 2.
        assert_eq!(forged, 3 * 40);
        assert_eq!(replayed, 3 * 60 + 2 * 20);
        assert_eq!(c.messages_delivered, 2 * 20);
    }
}
