//! Settings shared by the layers of a run, at the bottom of the module graph: the radio model's
//! settings (read by [`scenario`](crate::scenario), used by [`radio`](crate::radio)) and the
//! message capacity of the swarm's agents (used by the swarm and by the radio's attacker).

use serde::Serialize;

/// Message capacity: the largest block is H x NX = 360 values (quadcopter).
pub const MSG_CAPACITY: usize = 360;

/// The swarm key of the simulations when a scenario names none (public: a demonstration).
pub const DEFAULT_SWARM_KEY: [u8; 32] = *b"dss simulation swarm key (public";

/// A foreign transmitter on the channel (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Attack {
    /// Forged messages injected per exchange phase (alternately under the attacker's key and
    /// with no MAC), each a captured message of the phase with its numbers changed and its
    /// `seq` advanced by 2^20.
    pub forged: usize,
    /// Captured genuine messages re-transmitted verbatim per exchange phase, drawn uniformly
    /// from the last 256 captured (this phase, earlier phases and earlier ticks).
    pub replayed: usize,
}

/// An attacker inside the swarm: it holds the swarm key (`RadioConfig::key`) and seals its
/// frames with it exactly as the agents do (`encode_auth`), so every frame it sends passes the
/// MAC. It listens to every message and, when an exchange phase ends, sends after the phase's
/// genuine frames (like [`Attack`], from its own radio id, to every agent without loss).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Insider {
    /// Per exchange phase, `per_phase` captured messages of the phase re-sent under their real
    /// sender's id with `seq` advanced by 32: a state placed 1 m away in `x` from where the
    /// sender said it is, a copy or global with every number moved by 0.5.
    Impersonation {
        /// Messages per phase.
        per_phase: usize,
    },
    /// In each phase with states (discovery), states from `ids` fake ids (above the agents'
    /// and the attacker's radio id), all 1.9 m from one victim, the first agent heard in the
    /// phase (inside the default 2 m neighbour radius, so that none is a stranger to the
    /// victim's replay guard): more than 128 fill its guard.
    GuardFlood {
        /// Fake ids per discovery phase.
        ids: usize,
    },
    /// In each discovery phase, `per_agent` fake ids per real agent, each a state 0.5 m from
    /// that agent: nearer than its real neighbours, so that they push them out of the
    /// nearest-`max_neighbours` set.
    FakeNeighbours {
        /// Fake neighbours planted around each agent.
        per_agent: usize,
    },
    /// Per exchange phase, `per_phase` captured messages of the phase re-sent verbatim under
    /// their real sender's id at `seq + MAX_SEQ_JUMP - 1` (the replay guard's jump cap,
    /// `dss_core::replay::MAX_SEQ_JUMP`): the guard's window moves past the sender's genuine
    /// frames still to come in the tick.
    SeqLockout {
        /// Messages per phase.
        per_phase: usize,
    },
}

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
    /// Every frame lost in the bad state and none in the good one, with the long-run loss rate
    /// `mean` (below 1) in bad runs of `run` frames on average (`bad_to_good = 1 / run`).
    pub fn bursts(mean: f64, run: f64) -> Self {
        let bad_to_good = 1.0 / run;
        GilbertElliott {
            good_to_bad: bad_to_good * mean / (1.0 - mean),
            bad_to_good,
            loss_good: 0.0,
            loss_bad: 1.0,
        }
    }

    /// Long-run loss rate.
    pub fn mean_loss(&self) -> f64 {
        let p_bad = self.good_to_bad / (self.good_to_bad + self.bad_to_good);
        (1.0 - p_bad) * self.loss_good + p_bad * self.loss_bad
    }
}

/// What a corrupted reception has wrong (`radio.corruption_bits`, `radio.corruption_burst`).
///
/// The fragments' CRC-16 (X.25: generator with the factor x + 1, Hamming distance 4 at every
/// fragment length) refuses every error of 1, 2 or 3 bits, of any odd number of bits, and every
/// burst of at most 16 bits; other errors pass it with a probability of about 2^-15 and are
/// then refused by the frame's CRC-32 (and the MAC) after reassembly.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CorruptionMode {
    /// `k` distinct bits flipped anywhere in the fragment (default: 1, a single-bit error).
    Bits(u32),
    /// A burst of `b` bits at a random place: its first and last bits flipped, each bit
    /// between them flipped with probability 1/2 (at most the fragment's length).
    Burst(u32),
}

impl CorruptionMode {
    /// A single flipped bit (the default).
    pub const SINGLE_BIT: CorruptionMode = CorruptionMode::Bits(1);

    /// Whether this is the default single-bit error (results leave the key out then).
    pub fn is_single_bit(&self) -> bool {
        *self == Self::SINGLE_BIT
    }

    /// Whether the fragments' CRC-16 refuses every error of this kind (see the type).
    pub fn always_detected(&self) -> bool {
        match *self {
            CorruptionMode::Bits(k) => k <= 3 || k % 2 == 1,
            CorruptionMode::Burst(b) => b <= 16,
        }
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
    /// Probability that a delivered frame is corrupted (by `corruption_mode`).
    pub corruption: f64,
    /// What a corrupted frame has wrong (default one flipped bit).
    #[serde(skip_serializing_if = "CorruptionMode::is_single_bit")]
    pub corruption_mode: CorruptionMode,
    /// Largest radio frame in bytes, fragment header included (32, 127 and 251 are common).
    pub mtu: usize,
    /// Bytes a sender may put on the air per exchange phase (`None`: unlimited).
    pub bandwidth: Option<usize>,
    /// Authenticated frames: every message carries an HMAC-SHA256 tag under `key`, and
    /// receivers refuse frames whose tag does not verify.
    pub auth: bool,
    /// The pre-shared swarm key (used with `auth`; not written to results).
    #[serde(skip)]
    pub key: [u8; 32],
    /// A foreign transmitter injecting forged and replayed messages.
    pub attack: Option<Attack>,
    /// An attacker holding the swarm key (results list it only when set).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub insider: Option<Insider>,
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
            corruption_mode: CorruptionMode::SINGLE_BIT,
            mtu: 251,
            bandwidth: None,
            auth: false,
            key: DEFAULT_SWARM_KEY,
            attack: None,
            insider: None,
        }
    }
}
