//! Error types of the wire layer: one small enum per operation, each with `Display`.

use core::fmt;

/// A slice does not fit a fixed capacity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CapacityError {
    /// Elements needed.
    pub needed: usize,
    /// Elements available.
    pub capacity: usize,
}

impl fmt::Display for CapacityError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} elements do not fit a capacity of {}",
            self.needed, self.capacity
        )
    }
}

/// Why a block of numbers could not be quantised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum QuantiseError {
    /// More values than the block holds.
    Capacity(CapacityError),
    /// The value at `index` is NaN or infinite.
    NonFinite {
        /// Index of the first non-finite value.
        index: usize,
    },
}

impl fmt::Display for QuantiseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            QuantiseError::Capacity(e) => write!(f, "cannot quantise: {e}"),
            QuantiseError::NonFinite { index } => {
                write!(f, "cannot quantise: value {index} is not finite")
            }
        }
    }
}

impl From<CapacityError> for QuantiseError {
    fn from(e: CapacityError) -> Self {
        QuantiseError::Capacity(e)
    }
}

/// Why a message could not be encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum EncodeError {
    /// The output buffer is too small for the encoded message.
    BufferTooSmall,
    /// The message holds a NaN or an infinity (a receiver would refuse it).
    NonFinite,
    /// A quantised block has a scale that is not strictly positive.
    BadScale,
    /// The serializer failed for another reason.
    Serialize,
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            EncodeError::BufferTooSmall => "output buffer too small for the encoded message",
            EncodeError::NonFinite => "message holds a non-finite number",
            EncodeError::BadScale => "quantisation scale must be positive",
            EncodeError::Serialize => "serialization failed",
        })
    }
}

/// Why received bytes were refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum DecodeError {
    /// Fewer bytes than the smallest frame (message and CRC).
    Truncated,
    /// The CRC-32 does not match the bytes.
    BadCrc,
    /// The frame was written by another protocol version.
    BadVersion {
        /// The version byte found.
        found: u8,
    },
    /// The frame arrived intact (its CRC holds) but its MAC does not match under the swarm key:
    /// a foreign transmitter, a wrong key, or a frame without a MAC (feature `auth`).
    BadMac,
    /// The bytes are not a message (postcard refused them, or bytes follow the message).
    Malformed,
    /// The message holds a NaN or an infinity.
    NonFinite,
    /// A quantised block has a scale that is not strictly positive.
    BadScale,
    /// The COBS framing is invalid.
    BadCobs,
    /// A COBS frame is longer than the receive buffer; it was dropped.
    Overlong,
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DecodeError::Truncated => f.write_str("frame truncated"),
            DecodeError::BadCrc => f.write_str("CRC mismatch"),
            DecodeError::BadVersion { found } => write!(
                f,
                "protocol version {found}, expected {}",
                super::PROTOCOL_VERSION
            ),
            DecodeError::BadMac => f.write_str("MAC mismatch: not from a holder of the swarm key"),
            DecodeError::Malformed => f.write_str("malformed message"),
            DecodeError::NonFinite => f.write_str("message holds a non-finite number"),
            DecodeError::BadScale => f.write_str("quantisation scale must be positive"),
            DecodeError::BadCobs => f.write_str("invalid COBS framing"),
            DecodeError::Overlong => f.write_str("COBS frame longer than the receive buffer"),
        }
    }
}

/// Why a frame could not be fragmented, or a fragment was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum FragmentError {
    /// The MTU leaves no room for payload after the fragment header.
    MtuTooSmall {
        /// The MTU given.
        mtu: usize,
        /// The smallest usable MTU.
        min: usize,
    },
    /// The frame would need more than 255 fragments at this MTU.
    TooManyFragments {
        /// Fragments needed.
        needed: usize,
    },
    /// An empty frame cannot be fragmented.
    EmptyFrame,
    /// The frame is longer than the 16-bit length field allows.
    FrameTooLong {
        /// Frame length.
        len: usize,
    },
    /// The fragment index is not below the fragment count.
    IndexOutOfRange,
    /// The output buffer is too small for the fragment.
    BufferTooSmall,
    /// A received fragment's CRC-16 does not match its bytes (it was corrupted on the way).
    BadCrc,
    /// A received fragment is malformed (too short, zero count or length, wrong payload length).
    Malformed,
    /// A received fragment disagrees with earlier fragments of its message (count or length).
    Conflict,
    /// The announced frame is longer than the reassembly buffer.
    TooLarge {
        /// Announced frame length.
        len: usize,
        /// Reassembly buffer capacity.
        capacity: usize,
    },
    /// The reassembler has no slots (`SLOTS == 0`).
    NoSlots,
}

impl fmt::Display for FragmentError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FragmentError::MtuTooSmall { mtu, min } => {
                write!(f, "MTU {mtu} is below the minimum {min}")
            }
            FragmentError::TooManyFragments { needed } => {
                write!(f, "{needed} fragments needed, at most 255 allowed")
            }
            FragmentError::EmptyFrame => f.write_str("empty frame"),
            FragmentError::FrameTooLong { len } => {
                write!(f, "frame of {len} bytes exceeds 65535")
            }
            FragmentError::IndexOutOfRange => f.write_str("fragment index out of range"),
            FragmentError::BufferTooSmall => f.write_str("output buffer too small for fragment"),
            FragmentError::BadCrc => f.write_str("fragment CRC-16 mismatch"),
            FragmentError::Malformed => f.write_str("malformed fragment"),
            FragmentError::Conflict => {
                f.write_str("fragment conflicts with earlier fragments of its message")
            }
            FragmentError::TooLarge { len, capacity } => write!(
                f,
                "frame of {len} bytes exceeds the reassembly capacity {capacity}"
            ),
            FragmentError::NoSlots => f.write_str("reassembler has no slots"),
        }
    }
}

impl core::error::Error for CapacityError {}
impl core::error::Error for QuantiseError {}
impl core::error::Error for EncodeError {}
impl core::error::Error for DecodeError {}
impl core::error::Error for FragmentError {}
