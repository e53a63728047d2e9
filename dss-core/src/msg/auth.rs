//! Authenticated frames (feature `auth`): a MAC under a pre-shared swarm key, so that a
//! transmitter without the key cannot inject messages.
//!
//! # Layout
//!
//! ```text
//! postcard bytes of the message | tag (16 bytes) | CRC-32 of everything before it (4 bytes, LE)
//! ```
//!
//! `tag` is the first [`TAG_LEN`] bytes of HMAC-SHA256 (RFC 2104, FIPS 198-1) under the 32-byte
//! swarm key of `"dss-frame-v1" || postcard bytes`: it covers the whole message, header
//! (version, sender, tick, round, seq) included, so a replayed frame cannot be given a fresh
//! header. The CRC stays outermost, so radio noise is still reported as
//! [`DecodeError::BadCrc`] and only a frame that arrived intact but fails the MAC is
//! [`DecodeError::BadMac`] (a foreign transmitter: wrong key, or no MAC at all). The tag is
//! checked in constant time and before the message is parsed: nothing unauthenticated is ever
//! parsed. The frame then travels like any other: COBS-stuffed for a UART
//! ([`encode_cobs_auth`] / [`decode_cobs_auth`], or a [`CobsAccumulator`](super::CobsAccumulator)
//! and [`decode_auth`]), or fragmented for a radio (fragments carry bytes, whatever they are).
//!
//! A MAC does not stop replays of genuine frames: a [`ReplayGuard`](crate::ReplayGuard) does,
//! and the MAC is what makes the guard's sequence numbers trustworthy. Nor does it stop a
//! transmitter from jamming, or from sending fragments that claim a genuine sender and message
//! id (which can make that one message fail its CRC or MAC after reassembly: a loss, never an
//! injection). The key is symmetric and shared by the whole swarm: any member can speak for any
//! other; per-agent keys would need a key per link.
//!
//! Cost per message: 16 bytes on the wire, and two SHA-256 compressions per 64 bytes of message
//! plus two (the key's inner and outer pads are hashed once, in [`SwarmKey::new`]).

use super::cobs::{CobsBytes, CobsFlavor, CobsWriter};
use super::codec::{
    check_encodable, map_ser, parse, strip_crc, CheckedFrame, Front, CRC32, CRC_LEN,
};
use super::{max_cobs_len, max_encoded_len, DecodeError, EncodeError, Message};
use core::fmt;
use hmac::{Hmac, KeyInit, Mac};
use postcard::ser_flavors::{crc::CrcModifier, Flavor, Slice};
use serde::Deserialize;
use sha2::Sha256;

/// Bytes of the tag (the left half of HMAC-SHA256, as RFC 2104 section 5 recommends at least).
pub const TAG_LEN: usize = 16;

/// Bytes of the pre-shared swarm key.
pub const KEY_LEN: usize = 32;

/// Domain separation: the key authenticates dss frames of this layout only.
const DOMAIN: &[u8] = b"dss-frame-v1";

/// The shortest authenticated frame: the shortest message, the tag and the CRC.
const MIN_AUTH_FRAME_LEN: usize = super::codec::min_frame_len() + TAG_LEN;

/// A pre-shared swarm key, ready to authenticate frames (its HMAC pads already hashed).
///
/// About 230 bytes. `Debug` does not print the key.
#[derive(Clone)]
pub struct SwarmKey {
    mac: Hmac<Sha256>,
}

impl fmt::Debug for SwarmKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("SwarmKey(..)")
    }
}

impl SwarmKey {
    /// The key of a swarm.
    pub fn new(key: &[u8; KEY_LEN]) -> Self {
        // HMAC pads a key shorter than the hash's 64-byte block with zeros (RFC 2104), so the
        // padded block is the same key, and the infallible constructor takes it.
        let mut block = [0u8; 64];
        block[..KEY_LEN].copy_from_slice(key);
        let mut mac = <Hmac<Sha256> as KeyInit>::new(&block.into());
        mac.update(DOMAIN);
        SwarmKey { mac }
    }

    /// The tag of `message` (postcard bytes).
    pub fn tag(&self, message: &[u8]) -> [u8; TAG_LEN] {
        let mut mac = self.mac.clone();
        mac.update(message);
        finish(mac)
    }

    /// Whether `tag` is the tag of `message`, compared in constant time.
    pub fn verify(&self, message: &[u8], tag: &[u8]) -> bool {
        let mut mac = self.mac.clone();
        mac.update(message);
        tag.len() == TAG_LEN && mac.verify_truncated_left(tag).is_ok()
    }
}

fn finish(mac: Hmac<Sha256>) -> [u8; TAG_LEN] {
    let full = mac.finalize().into_bytes();
    let mut tag = [0u8; TAG_LEN];
    tag.copy_from_slice(&full[..TAG_LEN]);
    tag
}

/// An upper bound of [`encode_auth`]'s output for any `Message<n>`.
pub const fn max_encoded_auth_len(n: usize) -> usize {
    max_encoded_len(n) + TAG_LEN
}

/// An upper bound of [`encode_cobs_auth`]'s output (COBS overhead and the delimiter included)
/// for any `Message<n>`.
pub const fn max_encoded_cobs_auth_len(n: usize) -> usize {
    max_cobs_len(max_encoded_auth_len(n)) + 1
}

/// The authenticated frame length of `msg` ([`encode_auth`]'s output).
pub fn wire_size_auth<const N: usize>(msg: &Message<N>) -> usize {
    super::wire_size(msg) + TAG_LEN
}

/// A postcard output flavor that feeds every byte to the MAC and appends the tag at the end,
/// before the inner flavor (the CRC) finishes.
struct MacFlavor<F> {
    inner: F,
    mac: Hmac<Sha256>,
}

impl<F: Flavor> Flavor for MacFlavor<F> {
    type Output = F::Output;

    fn try_push(&mut self, data: u8) -> postcard::Result<()> {
        self.mac.update(&[data]);
        self.inner.try_push(data)
    }

    fn try_extend(&mut self, data: &[u8]) -> postcard::Result<()> {
        self.mac.update(data);
        self.inner.try_extend(data)
    }

    fn finalize(mut self) -> postcard::Result<Self::Output> {
        let tag = finish(self.mac);
        self.inner.try_extend(&tag)?;
        self.inner.finalize()
    }
}

/// Encodes `msg` into `buf` as an authenticated frame (see the [module](self) for the
/// layout); returns its length. A buffer of [`max_encoded_auth_len`]`(N)` bytes always
/// suffices. Refuses what [`encode`](super::encode) refuses.
pub fn encode_auth<const N: usize>(
    msg: &Message<N>,
    key: &SwarmKey,
    buf: &mut [u8],
) -> Result<usize, EncodeError> {
    check_encodable(msg)?;
    let flavor = MacFlavor {
        inner: CrcModifier::new(Slice::new(buf), CRC32.digest()),
        mac: key.mac.clone(),
    };
    postcard::serialize_with_flavor::<Message<N>, _, &mut [u8]>(msg, flavor)
        .map(|out| out.len())
        .map_err(map_ser)
}

/// Decodes an authenticated frame: checks the length, the CRC ([`DecodeError::BadCrc`]), the
/// tag ([`DecodeError::BadMac`]), then parses and validates the message as
/// [`decode`](super::decode) does.
pub fn decode_auth<const N: usize>(
    bytes: &[u8],
    key: &SwarmKey,
) -> Result<Message<N>, DecodeError> {
    check_auth(bytes, key)?.decode()
}

/// The checks of [`decode_auth`] without the parse: length, CRC, then the tag. The
/// [`CheckedFrame`] reads its front or its whole message, as a frame from
/// [`CheckedFrame::check`] does.
pub fn check_auth<'a>(bytes: &'a [u8], key: &SwarmKey) -> Result<CheckedFrame<'a>, DecodeError> {
    let open = open_auth(bytes)?;
    if !key.verify(open.message, open.tag) {
        return Err(DecodeError::BadMac);
    }
    Ok(CheckedFrame::checked(open.message))
}

/// An authenticated frame split into its parts, its CRC checked but its tag **not**: what any
/// listener can read off the air without the key (see [`open_auth`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OpenAuthFrame<'a> {
    /// The postcard bytes of the message, header first.
    pub message: &'a [u8],
    /// The tag the sender claims for `message`.
    pub tag: &'a [u8; TAG_LEN],
}

impl OpenAuthFrame<'_> {
    /// The message's header and copy subject, read as [`CheckedFrame::front`] does.
    pub fn front(&self) -> Result<Front, DecodeError> {
        CheckedFrame::checked(self.message).front()
    }

    /// The whole message, parsed and validated as [`decode`](super::decode) does but not
    /// authenticated: for tools that inspect or forge traffic, never for a receiver that acts
    /// on it ([`decode_auth`] is that).
    pub fn decode_unverified<const N: usize>(&self) -> Result<Message<N>, DecodeError> {
        parse(self.message)
    }
}

/// Splits an authenticated frame (see the [module](self) for the layout) into its message
/// bytes and tag after checking its length and CRC: [`DecodeError::Truncated`] or
/// [`DecodeError::BadCrc`] as [`decode_auth`] reports them, and [`DecodeError::BadMac`] for an
/// intact frame too short to hold a tag (a frame without a MAC). The tag is not verified.
pub fn open_auth(bytes: &[u8]) -> Result<OpenAuthFrame<'_>, DecodeError> {
    let sealed = strip_crc(bytes)?;
    if bytes.len() < MIN_AUTH_FRAME_LEN {
        return Err(DecodeError::BadMac);
    }
    let (message, tag) = sealed.split_at(sealed.len() - TAG_LEN);
    let tag = tag.try_into().map_err(|_| DecodeError::Truncated)?;
    Ok(OpenAuthFrame { message, tag })
}

/// Encodes `msg` as COBS(authenticated frame) followed by one `0x00` delimiter; returns the
/// bytes written. A buffer of [`max_encoded_cobs_auth_len`]`(N)` bytes always suffices.
pub fn encode_cobs_auth<const N: usize>(
    msg: &Message<N>,
    key: &SwarmKey,
    buf: &mut [u8],
) -> Result<usize, EncodeError> {
    check_encodable(msg)?;
    let flavor = MacFlavor {
        inner: CrcModifier::new(CobsWriter::new(buf), CRC32.digest()),
        mac: key.mac.clone(),
    };
    postcard::serialize_with_flavor::<Message<N>, _, usize>(msg, flavor).map_err(map_ser)
}

/// Decodes a COBS frame written by [`encode_cobs_auth`], with or without its trailing `0x00`,
/// without a buffer (the frame is un-stuffed twice on the fly): the COBS rules, length, CRC,
/// tag, then the parse, as [`decode_auth`].
pub fn decode_cobs_auth<const N: usize>(
    frame: &[u8],
    key: &SwarmKey,
) -> Result<Message<N>, DecodeError> {
    let frame = match frame.split_last() {
        Some((0, rest)) => rest,
        _ => frame,
    };
    // Pass 1: the last TAG_LEN + CRC_LEN bytes are held back; the rest goes to both the CRC
    // and the MAC, the tag to the CRC only.
    const HOLD: usize = TAG_LEN + CRC_LEN;
    let mut digest = CRC32.digest();
    let mut mac = key.mac.clone();
    let mut tail = [0u8; HOLD];
    let mut len = 0usize;
    for b in CobsBytes::new(frame) {
        let b = b?;
        if len >= HOLD {
            digest.update(&tail[..1]);
            mac.update(&tail[..1]);
        }
        tail.copy_within(1.., 0);
        tail[HOLD - 1] = b;
        len += 1;
    }
    if len < super::codec::min_frame_len() {
        return Err(DecodeError::Truncated);
    }
    if len < HOLD {
        // Too short for a tag; the CRC of the `len - CRC_LEN` bytes held back decides.
        let mut d = CRC32.digest();
        d.update(&tail[HOLD - len..HOLD - CRC_LEN]);
        let mut crc = [0u8; CRC_LEN];
        crc.copy_from_slice(&tail[HOLD - CRC_LEN..]);
        return Err(if d.finalize() == u32::from_le_bytes(crc) {
            DecodeError::BadMac
        } else {
            DecodeError::BadCrc
        });
    }
    digest.update(&tail[..TAG_LEN]);
    let mut crc = [0u8; CRC_LEN];
    crc.copy_from_slice(&tail[TAG_LEN..]);
    if digest.finalize() != u32::from_le_bytes(crc) {
        return Err(DecodeError::BadCrc);
    }
    if len < MIN_AUTH_FRAME_LEN {
        return Err(DecodeError::BadMac);
    }
    if mac.verify_truncated_left(&tail[..TAG_LEN]).is_err() {
        return Err(DecodeError::BadMac);
    }
    // Pass 2: parse the message bytes (authenticated now).
    let mut first = CobsBytes::new(frame);
    super::codec::check_version(first.next().and_then(Result::ok))?;
    let flavor = CobsFlavor::new(CobsBytes::new(frame), len - HOLD);
    let mut de = postcard::Deserializer::from_flavor(flavor);
    let msg = Message::<N>::deserialize(&mut de).map_err(|_| DecodeError::Malformed)?;
    if de.finalize().map_err(|_| DecodeError::Malformed)? != 0 {
        return Err(DecodeError::Malformed);
    }
    msg.validate()?;
    Ok(msg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{decode, encode, Body, Header, Values};

    fn msg() -> Message<8> {
        Message {
            header: Header::new(3, 1000, 2, 77),
            body: Body::State {
                state: Values::plain(&[1.0, -2.5, 0.25]).unwrap(),
            },
        }
    }

    #[test]
    fn round_trips_and_refuses_other_keys_and_plain_frames() {
        let key = SwarmKey::new(&[7; KEY_LEN]);
        let other = SwarmKey::new(&[8; KEY_LEN]);
        let mut buf = [0u8; max_encoded_auth_len(8)];
        let n = encode_auth(&msg(), &key, &mut buf).unwrap();
        assert_eq!(n, wire_size_auth(&msg()));
        assert_eq!(decode_auth::<8>(&buf[..n], &key), Ok(msg()));
        assert_eq!(
            decode_auth::<8>(&buf[..n], &other),
            Err(DecodeError::BadMac)
        );
        // Without the key's tag the CRC still holds, so a plain decoder sees trailing bytes.
        assert_eq!(decode::<8>(&buf[..n]), Err(DecodeError::Malformed));
        // A frame without a MAC, offered to an authenticating receiver.
        let mut plain = [0u8; max_encoded_len(8)];
        let p = encode(&msg(), &mut plain).unwrap();
        assert_eq!(
            decode_auth::<8>(&plain[..p], &key),
            Err(DecodeError::BadMac)
        );
        // Every bit flip: BadCrc (noise), never BadMac, never accepted.
        for bit in 0..n * 8 {
            let mut f = buf;
            f[bit / 8] ^= 1 << (bit % 8);
            assert_eq!(decode_auth::<8>(&f[..n], &key), Err(DecodeError::BadCrc));
        }
        // A forged header with a recomputed CRC (but no key): BadMac.
        let mut forged = buf;
        forged[3] ^= 0x01; // the tick
        let crc = CRC32.checksum(&forged[..n - CRC_LEN]);
        forged[n - CRC_LEN..n].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(
            decode_auth::<8>(&forged[..n], &key),
            Err(DecodeError::BadMac)
        );
    }

    #[test]
    fn cobs_round_trip_matches_the_raw_frame() {
        let key = SwarmKey::new(&[1; KEY_LEN]);
        let mut raw = [0u8; max_encoded_auth_len(8)];
        let n = encode_auth(&msg(), &key, &mut raw).unwrap();
        let mut buf = [0u8; max_encoded_cobs_auth_len(8)];
        let c = encode_cobs_auth(&msg(), &key, &mut buf).unwrap();
        assert_eq!(buf[c - 1], 0);
        assert_eq!(decode_cobs_auth::<8>(&buf[..c], &key), Ok(msg()));
        assert_eq!(decode_cobs_auth::<8>(&buf[..c - 1], &key), Ok(msg()));
        assert_eq!(
            decode_cobs_auth::<8>(&buf[..c], &SwarmKey::new(&[2; KEY_LEN])),
            Err(DecodeError::BadMac)
        );
        // A COBS frame without a MAC (short, and long enough to hold one).
        let mut plain = [0u8; crate::msg::max_encoded_cobs_len(8)];
        let p = crate::msg::encode_cobs(&msg(), &mut plain).unwrap();
        assert_eq!(
            decode_cobs_auth::<8>(&plain[..p], &key),
            Err(DecodeError::BadMac)
        );
        let long = Message::<8> {
            header: msg().header,
            body: Body::State {
                state: Values::plain(&[1.0; 8]).unwrap(),
            },
        };
        let p = crate::msg::encode_cobs(&long, &mut plain).unwrap();
        assert_eq!(
            decode_cobs_auth::<8>(&plain[..p], &key),
            Err(DecodeError::BadMac)
        );
        let mut flipped = plain;
        flipped[5] ^= 0x10;
        assert_eq!(
            decode_cobs_auth::<8>(&flipped[..p], &key),
            Err(DecodeError::BadCrc)
        );
        // Un-stuffed, it is the raw frame.
        let mut acc = crate::msg::CobsAccumulator::<64>::new();
        match acc.feed(&buf[..c]) {
            crate::msg::CobsFeed::Frame { frame, .. } => {
                assert_eq!(frame, &raw[..n]);
                assert_eq!(decode_auth::<8>(frame, &key), Ok(msg()));
            }
            _ => panic!("no frame"),
        }
    }
}
