//! The simulated radio: the only path between agents in the simulator.
//!
//! Every message an agent sends is one encoded frame (postcard + CRC-32, see `dss_core::msg`;
//! with `auth`, a 16-byte HMAC tag before the CRC), cut into fragments of at most `mtu` bytes,
//! each with its own CRC-16. Each fragment is a radio frame, broadcast: every other agent within
//! `range` may hear it. Per frame and receiver, in this order: the sender's per-phase byte budget
//! (`bandwidth`, excess frames are not sent), loss (iid `loss`, or a Gilbert-Elliott two-state
//! channel per link), duplication (delivered twice), and for each copy delivered, corruption (one
//! random bit flipped, `corruption_bits` random bits, or a burst of `corruption_burst` bits).
//! Delivered frames wait `latency` exchange phases, may be shuffled per
//! receiver (`reorder`), and are reassembled per receiver, when the receiver is read, into frames
//! in fixed slots (a slot holds a buffer only while its frame is in flight), where every
//! fragment's CRC-16 is checked on arrival: each corrupted reception is refused and counted
//! (`rejected_corrupt`), every one for the errors the CRC-16 always detects (1 to 3 bits, an odd
//! number, a burst of up to 16); a multi-bit error it misses meets the frame's CRC-32 after
//! reassembly (docs/reliability.md). All
//! randomness comes from one seeded PCG stream drawn in a fixed order, so a run is the same
//! whatever the thread count.
//!
//! An optional foreign transmitter (`attack`) listens to every message and, in each exchange
//! phase, injects forged messages (a captured message with its plan changed and its `seq`
//! advanced, sealed under the attacker's own key, or with no MAC) and verbatim replays of
//! captured genuine messages. It draws from a stream of its own and transmits after the genuine
//! frames of the phase, from its own radio id, so when every injected frame is refused the
//! swarm's run is exactly the run without it. An insider (`insider`) holds the swarm key and
//! seals its messages as the agents do: impersonations of real agents, a flood of fake ids,
//! fake neighbours, a sequence lockout at the replay guard's jump cap (docs/reliability.md,
//! "What an insider can still do"). A receiver checks every frame it reassembles (CRC-32,
//! and the MAC with `auth`) and gives a bad one back to its reassembler
//! ([`dss_core::msg::Reassembler::reject`]), so that a spoofed fragment under a genuine sender's
//! id cannot make the genuine frame a duplicate of garbage.
//!
//! The channel model is `channel`, its buffers `storage`, a receiver's reassembly
//! `reassembly`, and the foreign transmitter [`Attacker`], a [`Transport`] wrapper around the
//! channel.

mod attacker;
mod channel;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod ranks;
mod reassembly;
mod storage;

pub use crate::config::{Attack, GilbertElliott, Insider, RadioConfig, DEFAULT_SWARM_KEY};
pub use attacker::Attacker;
pub use channel::Channel;
pub use storage::Delivered;

use dss_core::msg::{check_auth, CheckedFrame, DecodeError, SwarmKey};
use serde::Serialize;
use std::ops::{Deref, DerefMut, Range};

/// Checks a reassembled frame as its receiver does: the CRC-32, and the MAC under `key` when
/// the swarm authenticates its frames.
pub(crate) fn check_frame<'a>(
    frame: &'a [u8],
    key: Option<&SwarmKey>,
) -> Result<CheckedFrame<'a>, DecodeError> {
    match key {
        None => CheckedFrame::check(frame),
        Some(k) => check_auth(frame, k),
    }
}

/// Largest encoded frame the receivers reassemble (a quadcopter global is under 2 KiB).
pub const MAX_FRAME: usize = 4096;
/// Messages in flight per receiver.
const SLOTS: usize = 64;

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
    /// Delivered frame receptions corrupted (bits flipped).
    pub corrupted: u64,
    /// Delivered frame receptions refused for their CRC-16 (every corrupted one when the
    /// errors are of a kind the CRC-16 always detects).
    pub rejected_corrupt: u64,
    /// Duplicate frame receptions dropped by the reassembler.
    pub duplicate_fragments: u64,
    /// Frame receptions the reassembler refused otherwise (malformed or conflicting headers).
    pub rejected_fragments: u64,
    /// Complete messages reassembled and handed to the receiver.
    pub messages_delivered: u64,
    /// Forged messages the attacker put on the air (the insider's included: every message it
    /// sends is forged, under the swarm key).
    pub injected_forged: u64,
    /// Replayed messages the attacker put on the air.
    pub injected_replayed: u64,
    /// The attacker's messages reassembled and handed to a receiver (each goes to every
    /// agent, without loss).
    pub injected_delivered: u64,
}

impl RadioCounters {
    /// Adds the counts the receivers keep (what their reassembly made of the arrivals).
    pub(crate) fn add_receptions(&mut self, other: &RadioCounters) {
        add_fields!(self, other; delivered, corrupted, injected_delivered, messages_delivered,
            duplicate_fragments, rejected_corrupt, rejected_fragments);
    }
}

/// How frames travel between agents: the radio model here, later UDP sockets or firmware UARTs.
pub trait Transport {
    /// Broadcasts one encoded message from agent `from`; `positions` are the agents' true
    /// positions (for the range limit).
    fn send(&mut self, from: usize, frame: &[u8], positions: &[[f64; 3]]);
    /// Ends an exchange phase; what arrives now is then read with [`Transport::receive`],
    /// every receiver once, before the next phase's first send.
    fn end_phase(&mut self);
    /// The complete messages that arrive at the agents `receivers` in the phase that ended,
    /// one entry per receiver, each in delivery order. Receivers are reassembled when they are
    /// read, so the messages of only one range are held at a time.
    fn receive(&mut self, receivers: Range<usize>) -> &[Delivered];
    /// Drops what arrives at the agents `receivers` in the phase that ended, unread and
    /// uncounted: the receivers another rank reads ([`ranks::Ranked`]).
    fn skip(&mut self, receivers: Range<usize>);
    /// The agents' true positions for the sends of this tick, told once per tick before its
    /// first exchange. A transport that puts other ranks' frames on the air needs them
    /// ([`ranks::Ranked`]); the others take the positions with each send and ignore this.
    fn at_positions(&mut self, _positions: &[[f64; 3]]) {}
    /// Counters so far.
    fn counters(&self) -> RadioCounters;
}

/// A channel on which a transmitter outside the swarm can put frames (what [`Attacker`] needs
/// of the transport it wraps).
pub trait Air: Transport {
    /// Broadcasts `frame` as message `id` of radio id `from`: heard by every agent in this
    /// exchange phase, without loss, range limit or corruption, after the phase's genuine
    /// receptions.
    fn transmit_foreign(&mut self, from: u16, id: u16, frame: &[u8]);
}

/// The seeded radio model of a run: the channel, behind an [`Attacker`] when the settings
/// have one.
pub struct Radio {
    inner: Box<dyn Transport + Send>,
    agents: usize,
}

impl Radio {
    /// A radio for `agents` agents.
    pub fn new(config: RadioConfig, agents: usize, seed: u64) -> Self {
        let channel = Channel::new(config, agents, seed);
        let inner: Box<dyn Transport + Send> = match (config.attack, config.insider) {
            (None, None) => Box::new(channel),
            _ => Box::new(Attacker::new(channel, &config, agents, seed)),
        };
        Radio { inner, agents }
    }

    /// Ends the exchange phase and reads every receiver: `(receiver, frame)` pairs, receiver
    /// by receiver, each in delivery order.
    pub fn deliver_frames(&mut self) -> Vec<(usize, Vec<u8>)> {
        self.inner.end_phase();
        let delivered = self.inner.receive(0..self.agents);
        let mut out = Vec::new();
        for (to, frames) in delivered.iter().enumerate() {
            out.extend(frames.iter().map(|f| (to, f.to_vec())));
        }
        out
    }

    /// The transport alone, for a run that wraps it again ([`ranks::Ranked`]).
    pub fn into_transport(self) -> Box<dyn Transport + Send> {
        self.inner
    }
}

/// A radio is its transport: every [`Transport`] call goes to it.
impl Deref for Radio {
    type Target = dyn Transport + Send;

    fn deref(&self) -> &Self::Target {
        &*self.inner
    }
}

impl DerefMut for Radio {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut *self.inner
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dss_core::msg::{
        decode, encode, encode_auth, max_encoded_auth_len, max_encoded_len, Body, Header, Message,
        SwarmKey, Values,
    };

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

    /// Agent 0 of two side by side sends [`frame`] `sends` times on a radio of `config` and
    /// `seed`, each time delivered at once and handed to `each` with the radio; the radio.
    fn to_neighbour(
        config: RadioConfig,
        seed: u64,
        sends: usize,
        mut each: impl FnMut(&Radio, Vec<(usize, Vec<u8>)>),
    ) -> Radio {
        let mut radio = Radio::new(config, 2, seed);
        for _ in 0..sends {
            radio.send(0, &frame(), &[[0.0; 3]; 2]);
            let got = radio.deliver_frames();
            each(&radio, got);
        }
        radio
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
            ..RadioConfig::default()
        };
        let c = to_neighbour(config, 9, 5000, |_, _| {}).counters();
        let rate = c.lost as f64 / (c.lost + c.delivered) as f64;
        assert!((rate - 0.2).abs() < 0.02, "{rate}");
    }

    #[test]
    fn bursty_loss_has_its_mean_and_comes_in_runs() {
        let ge = GilbertElliott::bursts(0.2, 5.0);
        let config = RadioConfig {
            burst: Some(ge),
            ..RadioConfig::default()
        };
        let mut outcomes = Vec::new();
        let mut lost = 0;
        to_neighbour(config, 3, 20000, |radio, _| {
            let before = std::mem::replace(&mut lost, radio.counters().lost);
            outcomes.push(lost > before);
        });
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
        let radio = to_neighbour(config, 5, 200, |_, got| {
            for (_, f) in got {
                assert!(decode::<64>(&f).is_err(), "a corrupted frame decoded");
            }
        });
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
