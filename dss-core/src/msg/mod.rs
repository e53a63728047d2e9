//! ADMM wire messages: the types, their byte encoding and the framings for byte links (COBS)
//! and small-MTU radios (fragments).
//!
//! Every layer writes into caller buffers; nothing allocates, and no input bytes make any
//! function panic (they give a typed error).
//!
//! # Layers
//!
//! 1. [`encode`] / [`decode`]: a [`Message`] as [postcard] bytes followed by the CRC-32
//!    (CRC-32/ISO-HDLC, the zlib/Ethernet CRC) of those bytes, 4 bytes little-endian. This is the
//!    *frame*. [`max_encoded_len`] bounds its length, [`wire_size`] gives it exactly.
//! 2. [`encode_cobs`] / [`decode_cobs`] / [`CobsAccumulator`]: the frame COBS-stuffed and
//!    followed by one `0x00` delimiter, for UARTs; [`cobs_stuff`] / [`cobs_unstuff`] frame any
//!    other bytes the same way.
//! 3. [`fragment()`] / [`Fragmenter`] / [`Reassembler`]: the frame cut into fragments of at most
//!    `mtu` bytes, each with a 10-byte header holding its own CRC-16 (see
//!    [`fragment`](mod@fragment)), for radios.
//!
//! With the feature `auth`, `encode_auth` / `decode_auth` (and their COBS forms) write and check
//! *authenticated frames* instead: the message, a key id, a 16-byte HMAC-SHA256 tag under the
//! sender's key (derived from a pre-shared `SwarmKey` secret), then the CRC-32 (see the `auth`
//! module); `open_auth` splits one into its message, key id and tag without the key. They go through COBS and fragments unchanged. A receiver drops
//! replayed and duplicate frames with a [`ReplayGuard`](crate::ReplayGuard).
//!
//! # Wire format of a message (version 1)
//!
//! postcard: integers other than `u8` are LEB128 varints (signed ones zigzag first), `f32` is
//! 4 bytes little-endian, an enum is its variant index as a varint followed by its fields, a
//! vector is its length as a varint followed by its elements.
//!
//! ```text
//! Header  version:u8 sender:varint tick:varint round:varint seq:varint
//! Body    0 = State  { state }
//!         1 = Copy   { subject:varint, x0, controls }
//!         2 = Global { states, controls }
//! Values  0 = Plain     { len:varint, len x f32 }
//!         1 = Quantised { scale:f32, len:varint, len x i16 (2 bytes little-endian) }
//! ```
//!
//! A decoded message is valid only if its version is [`PROTOCOL_VERSION`], every plain value and
//! every scale is finite, and every scale is strictly positive.
//!
//! ```
//! use dss_core::msg::{decode, encode, max_encoded_len, Body, Header, Message, Reassembler, Values};
//! use dss_core::msg::{fragment, fragment_count};
//!
//! const N: usize = 64;
//! let msg = Message::<N> {
//!     header: Header::new(1, 100, 0, 7),
//!     body: Body::State { state: Values::quantised(&[0.5, -1.0, 0.25]).unwrap() },
//! };
//! let mut frame = [0u8; max_encoded_len(N)];
//! let len = encode(&msg, &mut frame).unwrap();
//! assert_eq!(decode::<N>(&frame[..len]).unwrap(), msg);
//!
//! // Over a 16-byte-MTU radio, last fragment first.
//! let mut rx = Reassembler::<4, { max_encoded_len(N) }>::new();
//! let mut air = [0u8; 16];
//! let count = fragment_count(len, 16).unwrap();
//! let mut done = None;
//! for i in (0..count).rev() {
//!     let n = fragment(&frame[..len], 1, 7, 16, i, &mut air).unwrap();
//!     if let Some(f) = rx.push(&air[..n]).unwrap() {
//!         done = Some(decode::<N>(f).unwrap());
//!     }
//! }
//! assert_eq!(done, Some(msg));
//! ```
//!
//! [postcard]: https://docs.rs/postcard

#[cfg(feature = "auth")]
pub mod auth;
mod cobs;
mod codec;
mod error;
pub mod fragment;

pub use self::cobs::{
    cobs_stuff, cobs_unstuff, decode_cobs, encode_cobs, max_cobs_len, CobsAccumulator, CobsFeed,
    CobsWriter,
};
#[cfg(feature = "auth")]
pub use auth::{
    check_auth, decode_auth, decode_cobs_auth, encode_auth, encode_cobs_auth, max_encoded_auth_len,
    max_encoded_cobs_auth_len, open_auth, wire_size_auth, OpenAuthFrame, SwarmKey, AUTH_LEN,
    KEY_ID_LEN, KEY_LEN, TAG_LEN,
};
pub use codec::{
    decode, encode, max_encoded_cobs_len, max_encoded_len, wire_size, CheckedFrame, Front, CRC_LEN,
};
pub use error::{CapacityError, DecodeError, EncodeError, FragmentError, QuantiseError};
pub use fragment::{
    fragment, fragment_count, Fragmenter, FrameStore, Reassembler, FRAGMENT_HEADER_LEN,
    MAX_FRAGMENTS,
};

use heapless::Vec;
use postcard::experimental::max_size::MaxSize;
use serde::{Deserialize, Serialize};

/// The protocol version written into every [`Header`]; a decoder refuses any other.
pub const PROTOCOL_VERSION: u8 = 1;

/// The largest quantised magnitude: `|q| <= QUANT_MAX`, so `-q` never overflows.
pub const QUANT_MAX: i16 = i16::MAX;

/// `heapless::Vec<i16, N>` as a postcard sequence of fixed 2-byte little-endian values (a
/// plain `i16` would be a zigzag varint of up to 3 bytes).
mod fixed_i16 {
    use core::fmt;
    use heapless::Vec;
    use serde::de::{Error, SeqAccess, Visitor};
    use serde::ser::SerializeSeq;
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer, const N: usize>(
        v: &Vec<i16, N>,
        s: S,
    ) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(v.len()))?;
        for q in v {
            seq.serialize_element(&q.to_le_bytes())?;
        }
        seq.end()
    }

    struct Fixed<const N: usize>;

    impl<'de, const N: usize> Visitor<'de> for Fixed<N> {
        type Value = Vec<i16, N>;

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "at most {N} two-byte values")
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
            let mut out = Vec::new();
            while let Some(b) = seq.next_element::<[u8; 2]>()? {
                out.push(i16::from_le_bytes(b))
                    .map_err(|_| A::Error::invalid_length(N + 1, &self))?;
            }
            Ok(out)
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>, const N: usize>(
        d: D,
    ) -> Result<Vec<i16, N>, D::Error> {
        d.deserialize_seq(Fixed::<N>)
    }
}

/// The header of every message.
#[derive(Serialize, Deserialize, MaxSize, Clone, Copy, Debug, PartialEq, Eq)]
pub struct Header {
    /// [`PROTOCOL_VERSION`] when sent; checked on receipt.
    pub version: u8,
    /// The sending agent.
    pub sender: u16,
    /// The MPC tick the message belongs to.
    pub tick: u32,
    /// The ADMM round within the tick.
    pub round: u16,
    /// Per-sender sequence number.
    pub seq: u32,
}

impl Header {
    /// A header of the current [`PROTOCOL_VERSION`].
    pub const fn new(sender: u16, tick: u32, round: u16, seq: u32) -> Self {
        Header {
            version: PROTOCOL_VERSION,
            sender,
            tick,
            round,
            seq,
        }
    }
}

/// A block of numbers on the wire: plain f32, or i16 with one per-message scale (value = q * scale).
///
/// [`Values::quantised`] picks `scale = max|v| / 32767` (1.0 when every value is zero, and
/// never below `f32::MIN_POSITIVE`) and `q = round(v / scale)`, so that
/// `|v - q * scale| <= scale / 2`, up to f32 rounding (a few units in the last place of `|v|`).
/// A quantised value costs 2 bytes on the wire (fixed, little-endian) instead of 4, so a
/// block's size depends only on its length: plain `1 + varint(len) + 4 len`, quantised
/// `1 + 4 + varint(len) + 2 len` bytes.
#[derive(Serialize, Deserialize, MaxSize, Clone, Debug, PartialEq)]
pub enum Values<const N: usize> {
    /// Plain f32 values.
    Plain(Vec<f32, N>),
    /// Quantised values: value `i` is `values[i] as f32 * scale`.
    Quantised {
        /// The step between quantisation levels; finite and strictly positive.
        scale: f32,
        /// The quantised values, `|q| <= 32767` when made by [`Values::quantised`]; on the
        /// wire each is 2 bytes little-endian (not a varint), after the count.
        #[serde(with = "fixed_i16")]
        values: Vec<i16, N>,
    },
}

impl<const N: usize> Values<N> {
    /// Plain values copied from `v`.
    pub fn plain(v: &[f32]) -> Result<Self, CapacityError> {
        Vec::from_slice(v)
            .map(Values::Plain)
            .map_err(|_| CapacityError {
                needed: v.len(),
                capacity: N,
            })
    }

    /// `v` quantised to i16 with one scale (see the type's documentation for the error bound).
    pub fn quantised(v: &[f32]) -> Result<Self, QuantiseError> {
        if v.len() > N {
            return Err(QuantiseError::Capacity(CapacityError {
                needed: v.len(),
                capacity: N,
            }));
        }
        let mut max = 0.0f32;
        for (index, &x) in v.iter().enumerate() {
            if !x.is_finite() {
                return Err(QuantiseError::NonFinite { index });
            }
            let a = libm::fabsf(x);
            if a > max {
                max = a;
            }
        }
        let scale = if max == 0.0 {
            1.0
        } else {
            let s = max / QUANT_MAX as f32;
            if s < f32::MIN_POSITIVE {
                f32::MIN_POSITIVE
            } else {
                s
            }
        };
        let mut values = Vec::new();
        for &x in v {
            let q = libm::roundf(x / scale);
            let q = q.clamp(-(QUANT_MAX as f32), QUANT_MAX as f32) as i16;
            // Cannot fail: v.len() <= N was checked above.
            let _ = values.push(q);
        }
        Ok(Values::Quantised { scale, values })
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            Values::Plain(v) => v.len(),
            Values::Quantised { values, .. } => values.len(),
        }
    }

    /// True when there are no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Value `i` (dequantised), or `None` past the end.
    pub fn get(&self, i: usize) -> Option<f32> {
        match self {
            Values::Plain(v) => v.get(i).copied(),
            Values::Quantised { scale, values } => values.get(i).map(|&q| q as f32 * scale),
        }
    }

    /// Writes the (dequantised) values to the front of `out`; returns how many.
    pub fn write_to(&self, out: &mut [f32]) -> Result<usize, CapacityError> {
        let n = self.len();
        let Some(dst) = out.get_mut(..n) else {
            return Err(CapacityError {
                needed: n,
                capacity: out.len(),
            });
        };
        match self {
            Values::Plain(v) => dst.copy_from_slice(v),
            Values::Quantised { scale, values } => {
                for (d, &q) in dst.iter_mut().zip(values.iter()) {
                    *d = q as f32 * scale;
                }
            }
        }
        Ok(n)
    }

    /// Checks that every number is finite and every scale strictly positive.
    pub fn validate(&self) -> Result<(), DecodeError> {
        match self {
            Values::Plain(v) => {
                if v.iter().all(|x| x.is_finite()) {
                    Ok(())
                } else {
                    Err(DecodeError::NonFinite)
                }
            }
            Values::Quantised { scale, .. } => {
                if !scale.is_finite() {
                    Err(DecodeError::NonFinite)
                } else if *scale <= 0.0 {
                    Err(DecodeError::BadScale)
                } else {
                    Ok(())
                }
            }
        }
    }
}

/// The body of a message.
#[derive(Serialize, Deserialize, MaxSize, Clone, Debug, PartialEq)]
pub enum Body<const N: usize> {
    /// Discovery: the sender's measured state at the start of a tick.
    State {
        /// The measured state (NX values).
        state: Values<N>,
    },
    /// The sender's copy of agent `subject`'s plan, sent to `subject`: the initial state the
    /// copy was rolled out from and its control sequence (the receiver re-rolls the states with
    /// the same deterministic dynamics).
    Copy {
        /// The agent whose plan this is a copy of (and the intended receiver).
        subject: u16,
        /// The initial state of the roll-out (NX values).
        x0: Values<N>,
        /// The control sequence, row-major H x NU.
        controls: Values<N>,
    },
    /// The sender's consensus (global) plan: states for steps 1..=H (row-major, H x NX) and
    /// controls (H x NU).
    Global {
        /// States for steps 1..=H, row-major H x NX.
        states: Values<N>,
        /// Controls, row-major H x NU.
        controls: Values<N>,
    },
}

impl<const N: usize> Body<N> {
    /// Checks every block of numbers (see [`Values::validate`]).
    pub fn validate(&self) -> Result<(), DecodeError> {
        match self {
            Body::State { state } => state.validate(),
            Body::Copy { x0, controls, .. } => {
                x0.validate()?;
                controls.validate()
            }
            Body::Global { states, controls } => {
                states.validate()?;
                controls.validate()
            }
        }
    }
}

/// One message: header and body. `N` is the capacity of each block of numbers.
#[derive(Serialize, Deserialize, MaxSize, Clone, Debug, PartialEq)]
pub struct Message<const N: usize> {
    /// The header.
    pub header: Header,
    /// The body.
    pub body: Body<N>,
}

impl<const N: usize> Message<N> {
    /// Checks the version and every block of numbers, as [`decode`] does.
    pub fn validate(&self) -> Result<(), DecodeError> {
        if self.header.version != PROTOCOL_VERSION {
            return Err(DecodeError::BadVersion {
                found: self.header.version,
            });
        }
        self.body.validate()
    }
}
