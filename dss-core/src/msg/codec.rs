//! Layer 1: postcard bytes followed by a CRC-32.

use super::{DecodeError, EncodeError, Header, Message, PROTOCOL_VERSION};
use crc::{Crc, Table, CRC_32_ISO_HDLC};
use postcard::ser_flavors::{crc::CrcModifier, Slice};
use serde::Deserialize;

/// The CRC-32/ISO-HDLC (zlib, Ethernet) used on every frame.
pub(super) const CRC32: Crc<u32> = Crc::<u32>::new(&CRC_32_ISO_HDLC);

/// CRC table lanes for checks of whole received byte strings: 16 with the `crc-tables` feature
/// (a receiver checks every frame it hears), else the bytewise table the encoders use anyway.
#[cfg(feature = "crc-tables")]
pub(super) type CheckTable = Table<16>;
#[cfg(not(feature = "crc-tables"))]
pub(super) type CheckTable = Table<1>;

/// [`CRC32`] for checking received frames; the same values, see [`CheckTable`].
pub(super) const CRC32_CHECK: Crc<u32, CheckTable> = Crc::<u32, CheckTable>::new(&CRC_32_ISO_HDLC);

/// Bytes of CRC after the postcard bytes.
pub const CRC_LEN: usize = 4;

/// The shortest possible postcard message: 5 one-byte header fields, the body variant, the
/// values variant and an empty length.
const MIN_MESSAGE_LEN: usize = 8;

/// The shortest possible frame (message and CRC).
pub(super) const fn min_frame_len() -> usize {
    MIN_MESSAGE_LEN + CRC_LEN
}

/// Bytes of a LEB128 varint holding `v`.
const fn varint_len(mut v: usize) -> usize {
    let mut n = 1;
    while v >= 0x80 {
        v >>= 7;
        n += 1;
    }
    n
}

/// The largest encoding of a `Values<n>`: variant byte, length varint and the larger of the
/// plain (`4n`) and quantised (scale and `2n`) forms.
const fn max_values_len(n: usize) -> usize {
    let plain = 4 * n;
    let quant = 4 + 2 * n;
    1 + varint_len(n) + if plain > quant { plain } else { quant }
}

/// An upper bound of the frame length ([`encode`]'s output, CRC included) of any
/// `Message<n>`: size a `[u8; max_encoded_len(N)]` with it.
///
/// Header at most 17 bytes (u8, and varints of at most 3 + 5 + 3 + 5 bytes), body variant 1,
/// `Copy` (the largest body) `subject` at most 3 and two blocks of numbers, and the CRC.
pub const fn max_encoded_len(n: usize) -> usize {
    17 + 1 + 3 + 2 * max_values_len(n) + CRC_LEN
}

/// An upper bound of [`encode_cobs`](super::encode_cobs)'s output (COBS overhead and the
/// delimiter included) for any `Message<n>`.
pub const fn max_encoded_cobs_len(n: usize) -> usize {
    super::max_cobs_len(max_encoded_len(n)) + 1
}

/// Maps postcard's serializer errors to [`EncodeError`].
pub(super) fn map_ser(e: postcard::Error) -> EncodeError {
    match e {
        postcard::Error::SerializeBufferFull => EncodeError::BufferTooSmall,
        _ => EncodeError::Serialize,
    }
}

/// Refuses messages a receiver would refuse for their numbers (the version is not checked,
/// so that tests can write other versions).
pub(super) fn check_encodable<const N: usize>(msg: &Message<N>) -> Result<(), EncodeError> {
    match msg.body.validate() {
        Ok(()) => Ok(()),
        Err(DecodeError::BadScale) => Err(EncodeError::BadScale),
        Err(_) => Err(EncodeError::NonFinite),
    }
}

/// Encodes `msg` into `buf` as postcard bytes followed by their CRC-32 (4 bytes,
/// little-endian); returns the frame length.
///
/// A message holding a non-finite number or a non-positive scale is refused (a receiver would
/// refuse it); too small a buffer is [`EncodeError::BufferTooSmall`] (a buffer of
/// [`max_encoded_len`]`(N)` bytes always suffices).
pub fn encode<const N: usize>(msg: &Message<N>, buf: &mut [u8]) -> Result<usize, EncodeError> {
    check_encodable(msg)?;
    let flavor = CrcModifier::new(Slice::new(buf), CRC32.digest());
    postcard::serialize_with_flavor::<Message<N>, _, &mut [u8]>(msg, flavor)
        .map(|out| out.len())
        .map_err(map_ser)
}

/// The frame length of `msg` ([`encode`]'s output, CRC included): the bytes it takes on a
/// link before COBS or fragment overhead.
pub fn wire_size<const N: usize>(msg: &Message<N>) -> usize {
    // The size-counting serializer cannot fail for these types.
    postcard::serialize_with_flavor(msg, postcard::ser_flavors::Size::default()).unwrap_or(0)
        + CRC_LEN
}

/// Decodes a frame written by [`encode`]: checks the length, the CRC, the version byte, then
/// parses (bytes after the message are an error) and validates the numbers.
pub fn decode<const N: usize>(bytes: &[u8]) -> Result<Message<N>, DecodeError> {
    CheckedFrame::check(bytes)?.decode()
}

/// A received frame whose CRC (and MAC, from [`check_auth`](super::auth::check_auth)) has been
/// checked, read in two steps: its [`Front`] (header, and whose copy it is), then, if the
/// receiver wants it, the whole message. A copy meant for another agent (most of what a robot
/// hears in a swarm) is then dropped without decoding its numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CheckedFrame<'a> {
    /// The postcard bytes of the message (CRC, and tag, removed).
    message: &'a [u8],
}

/// The front of a message: what a receiver needs to decide whether to read the rest.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Front {
    /// The message's header.
    pub header: Header,
    /// For a [`Body::Copy`](super::Body::Copy), the agent it is a copy of (its intended
    /// receiver); `None` for the other bodies, which are for every neighbour.
    pub subject: Option<u16>,
}

/// The leading fields of a [`Body`](super::Body), in its variant order (postcard writes the
/// variant index, then the fields; `subject` is the first field of a copy).
#[derive(Deserialize)]
enum BodyFront {
    State,
    Copy { subject: u16 },
    Global,
}

impl<'a> CheckedFrame<'a> {
    /// Checks the length and the CRC of a frame (postcard bytes followed by their CRC-32).
    pub fn check(bytes: &'a [u8]) -> Result<Self, DecodeError> {
        Ok(Self {
            message: strip_crc(bytes)?,
        })
    }

    /// A frame whose checks the caller has made; `message` is its postcard bytes.
    #[cfg(feature = "auth")]
    pub(super) fn checked(message: &'a [u8]) -> Self {
        Self { message }
    }

    /// The header and, for a copy, its subject, read without the message's numbers (nothing
    /// after them is checked: a frame whose front reads may still fail [`CheckedFrame::decode`]).
    pub fn front(&self) -> Result<Front, DecodeError> {
        check_version(self.message.first().copied())?;
        let ((header, body), _) = postcard::take_from_bytes::<(Header, BodyFront)>(self.message)
            .map_err(|_| DecodeError::Malformed)?;
        let subject = match body {
            BodyFront::Copy { subject } => Some(subject),
            BodyFront::State | BodyFront::Global => None,
        };
        Ok(Front { header, subject })
    }

    /// The whole message, validated as [`decode`] does.
    pub fn decode<const N: usize>(&self) -> Result<Message<N>, DecodeError> {
        parse(self.message)
    }
}

/// The bytes before a frame's CRC-32, if the frame is long enough to hold a message and the
/// CRC matches them.
pub(super) fn strip_crc(bytes: &[u8]) -> Result<&[u8], DecodeError> {
    if bytes.len() < min_frame_len() {
        return Err(DecodeError::Truncated);
    }
    let (covered, crc) = bytes.split_at(bytes.len() - CRC_LEN);
    let mut crc_bytes = [0u8; CRC_LEN];
    crc_bytes.copy_from_slice(crc);
    if CRC32_CHECK.checksum(covered) != u32::from_le_bytes(crc_bytes) {
        return Err(DecodeError::BadCrc);
    }
    Ok(covered)
}

pub(super) fn parse<const N: usize>(body: &[u8]) -> Result<Message<N>, DecodeError> {
    check_version(body.first().copied())?;
    let (msg, rest) =
        postcard::take_from_bytes::<Message<N>>(body).map_err(|_| DecodeError::Malformed)?;
    if !rest.is_empty() {
        return Err(DecodeError::Malformed);
    }
    msg.validate()?;
    Ok(msg)
}

/// The version is the first byte (a postcard `u8` is one raw byte): checked before parsing so
/// that a frame of another version is reported as such, whatever its layout.
pub(super) fn check_version(first: Option<u8>) -> Result<(), DecodeError> {
    match first {
        None => Err(DecodeError::Truncated),
        Some(PROTOCOL_VERSION) => Ok(()),
        Some(found) => Err(DecodeError::BadVersion { found }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Body, Header, Values};
    use postcard::experimental::max_size::MaxSize;

    fn max_size_of<const N: usize>() -> usize {
        Message::<N>::POSTCARD_MAX_SIZE + CRC_LEN
    }

    #[test]
    fn hand_bound_within_postcard_max_size() {
        // postcard's derived bound counts a quantised i16 as a 3-byte varint (the wire has 2
        // fixed bytes), so it is an upper bound of the hand bound, equal where plain dominates.
        fn check<const N: usize>() {
            assert!(max_encoded_len(N) <= max_size_of::<N>());
        }
        check::<0>();
        check::<1>();
        check::<3>();
        check::<127>();
        check::<128>();
        check::<480>();
        check::<20000>();
        assert_eq!(max_encoded_len(4), max_size_of::<4>());
        assert_eq!(max_encoded_len(480), max_size_of::<480>());
    }

    #[test]
    fn varint_len_edges() {
        assert_eq!(varint_len(0), 1);
        assert_eq!(varint_len(127), 1);
        assert_eq!(varint_len(128), 2);
        assert_eq!(varint_len(16383), 2);
        assert_eq!(varint_len(16384), 3);
    }

    #[test]
    fn version_checked_first() {
        let msg = Message::<4> {
            header: Header {
                version: 9,
                ..Header::new(1, 2, 3, 4)
            },
            body: Body::State {
                state: Values::plain(&[1.0]).unwrap(),
            },
        };
        let mut buf = [0u8; max_encoded_len(4)];
        let n = encode(&msg, &mut buf).unwrap();
        assert_eq!(
            decode::<4>(&buf[..n]),
            Err(DecodeError::BadVersion { found: 9 })
        );
    }

    #[test]
    fn check_table_gives_the_encoders_crc() {
        // Lengths around the 16-byte slicing stride, over a non-trivial byte pattern.
        let bytes: [u8; 100] = core::array::from_fn(|i| (i as u8).wrapping_mul(37) ^ 0x5A);
        for len in 0..bytes.len() {
            assert_eq!(
                CRC32_CHECK.checksum(&bytes[..len]),
                CRC32.checksum(&bytes[..len])
            );
        }
    }
}
