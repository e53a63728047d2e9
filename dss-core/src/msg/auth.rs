//! Authenticated frames (feature `auth`): a MAC under a key derived per sender from a pre-shared
//! swarm secret, so that a transmitter without the secret cannot inject messages.
//!
//! # Layout
//!
//! ```text
//! postcard bytes of the message | key id (1 byte) | tag (16 bytes) | CRC-32 of everything before it (4 bytes, LE)
//! ```
//!
//! The sender's key is `K = HMAC-SHA256(secret, "dss-agent-key" || key id || sender (u16 LE))`
//! and `tag` is the first [`TAG_LEN`] bytes of HMAC-SHA256 (RFC 2104, FIPS 198-1) under `K` of
//! `"dss-frame-v2" || postcard bytes || key id`: it covers the whole message, header
//! (version, sender, tick, round, seq) included, so a replayed frame cannot be given a fresh
//! header, and the key id. The receiver reads the sender from the header (the only field read
//! before the tag is checked: a header that does not parse is [`DecodeError::BadMac`], as it
//! cannot be authenticated), derives `K` and checks the tag in constant time before the message
//! is parsed. The CRC stays outermost, so radio noise is still reported as
//! [`DecodeError::BadCrc`]; a frame that arrived intact but fails the MAC is
//! [`DecodeError::BadMac`] (a foreign transmitter: wrong secret, no MAC at all, or a frame
//! sealed under another key id than the receiver's; [`open_auth`] reads the key id a frame
//! names, which is all a receiver can learn of a frame it cannot verify). The frame then travels like any
//! other: COBS-stuffed for a UART ([`encode_cobs_auth`] / [`decode_cobs_auth`], or a
//! [`CobsAccumulator`](super::CobsAccumulator) and [`decode_auth`]), or fragmented for a radio
//! (fragments carry bytes, whatever they are).
//!
//! # What the key id and the per-sender keys buy, and what they do not
//!
//! The key id names the epoch of the secret. A swarm rekeys by giving its members a new secret
//! under a new id; during the switch a receiver holds both [`SwarmKey`]s and tries the one whose
//! [`SwarmKey::key_id`] the frame names (the id is readable with [`open_auth`]), so no frame is
//! lost. An agent left out of the new epoch (a lost or captured robot) can no longer speak: that
//! is revocation, by epoch. The per-sender keys make a tag valid for one sender only, so a key
//! table provisioned per robot (a ground station that verifies everyone, or a deployment that
//! hands each robot only the keys of its own links) needs no code change. They do **not** stop an
//! insider: every robot that verifies every other holds the secret and can derive any sender's
//! key, so it can speak for any id until the next epoch. The receiver-side checks (the
//! [`ReplayGuard`](crate::ReplayGuard)'s jump cap, the plausibility checks on states and copies,
//! the robust global) bound what such an insider can do; docs/reliability.md measures it.
//!
//! A MAC does not stop replays of genuine frames: a [`ReplayGuard`](crate::ReplayGuard) does,
//! and the MAC is what makes the guard's sequence numbers trustworthy. Nor does it stop a
//! transmitter from jamming, or from sending fragments that claim a genuine sender and message
//! id (which can make that one message fail its CRC or MAC after reassembly: a loss, never an
//! injection).
//!
//! Cost per message: 17 bytes on the wire; four SHA-256 compressions to derive the sender's key
//! (the secret's pads are hashed once, in [`SwarmKey::new`]), and two per 64 bytes of message
//! plus one.

use super::cobs::{parse_cobs, CobsBytes, CobsWriter};
use super::codec::{
    check_encodable, map_ser, parse, strip_crc, CheckedFrame, Front, CRC32, CRC_LEN,
};
use super::{max_cobs_len, max_encoded_len, DecodeError, EncodeError, Header, Message};
use core::fmt;
use hmac::{Hmac, KeyInit, Mac};
use postcard::ser_flavors::{crc::CrcModifier, Flavor, Slice};
use sha2::Sha256;

/// Bytes of the tag (the left half of HMAC-SHA256, as RFC 2104 section 5 recommends at least).
pub const TAG_LEN: usize = 16;

/// Bytes of the key id.
pub const KEY_ID_LEN: usize = 1;

/// Bytes an authenticated frame adds to a plain one: the key id and the tag.
pub const AUTH_LEN: usize = KEY_ID_LEN + TAG_LEN;

/// Bytes of the pre-shared swarm secret.
pub const KEY_LEN: usize = 32;

/// Domain separation of the per-sender key derivation.
const AGENT_KEY_DOMAIN: &[u8] = b"dss-agent-key";

/// Domain separation: a sender's key authenticates dss frames of this layout only.
const FRAME_DOMAIN: &[u8] = b"dss-frame-v2";

/// The largest postcard header (a u8 and varints of at most 3 + 5 + 3 + 5 bytes).
const MAX_HEADER_LEN: usize = 17;

/// The shortest authenticated frame: the shortest message, the key id, the tag and the CRC.
const MIN_AUTH_FRAME_LEN: usize = super::codec::min_frame_len() + AUTH_LEN;

/// A pre-shared swarm secret of one key id (epoch), ready to derive the senders' keys (its
/// HMAC pads already hashed).
///
/// About 230 bytes. `Debug` prints the key id, never the secret.
#[derive(Clone)]
pub struct SwarmKey {
    secret: Hmac<Sha256>,
    key_id: u8,
}

impl fmt::Debug for SwarmKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "SwarmKey(id {}, ..)", self.key_id)
    }
}

/// An HMAC-SHA256 keyed with a key of at most one block. HMAC pads a key shorter than the
/// hash's 64-byte block with zeros (RFC 2104), so the padded block is the same key, and the
/// infallible constructor takes it.
fn keyed(key: &[u8; KEY_LEN]) -> Hmac<Sha256> {
    let mut block = [0u8; 64];
    block[..KEY_LEN].copy_from_slice(key);
    <Hmac<Sha256> as KeyInit>::new(&block.into())
}

impl SwarmKey {
    /// The secret of a swarm, as key id 0.
    pub fn new(secret: &[u8; KEY_LEN]) -> Self {
        Self::with_key_id(secret, 0)
    }

    /// The secret of a swarm under key id `key_id` (its epoch: see the [module](self)).
    pub fn with_key_id(secret: &[u8; KEY_LEN], key_id: u8) -> Self {
        SwarmKey {
            secret: keyed(secret),
            key_id,
        }
    }

    /// The key id frames sealed under this key carry.
    pub const fn key_id(&self) -> u8 {
        self.key_id
    }

    /// The MAC of `sender`'s frames, its domain already fed.
    fn sender_mac(&self, sender: u16) -> Hmac<Sha256> {
        let mut derive = self.secret.clone();
        derive.update(AGENT_KEY_DOMAIN);
        derive.update(&[self.key_id]);
        derive.update(&sender.to_le_bytes());
        let key: [u8; KEY_LEN] = derive.finalize().into_bytes().into();
        let mut mac = keyed(&key);
        mac.update(FRAME_DOMAIN);
        mac
    }

    /// The tag of `covered` (postcard bytes of a message followed by the key id) under the key
    /// of the sender its header names; `None` when no header can be read.
    pub fn tag(&self, covered: &[u8]) -> Option<[u8; TAG_LEN]> {
        let mut mac = self.sender_mac(sender_of(covered)?);
        mac.update(covered);
        Some(finish(mac))
    }

    /// Whether `tag` is the tag of `covered` (see [`SwarmKey::tag`]), compared in constant
    /// time.
    pub fn verify(&self, covered: &[u8], tag: &[u8]) -> bool {
        let Some(sender) = sender_of(covered) else {
            return false;
        };
        let mut mac = self.sender_mac(sender);
        mac.update(covered);
        tag.len() == TAG_LEN && mac.verify_truncated_left(tag).is_ok()
    }
}

/// The sender a message's header names, read without checking anything else.
fn sender_of(message: &[u8]) -> Option<u16> {
    postcard::take_from_bytes::<Header>(message)
        .ok()
        .map(|(h, _)| h.sender)
}

fn finish(mac: Hmac<Sha256>) -> [u8; TAG_LEN] {
    let full = mac.finalize().into_bytes();
    let mut tag = [0u8; TAG_LEN];
    tag.copy_from_slice(&full[..TAG_LEN]);
    tag
}

/// An upper bound of [`encode_auth`]'s output for any `Message<n>`.
pub const fn max_encoded_auth_len(n: usize) -> usize {
    max_encoded_len(n) + AUTH_LEN
}

/// An upper bound of [`encode_cobs_auth`]'s output (COBS overhead and the delimiter included)
/// for any `Message<n>`.
pub const fn max_encoded_cobs_auth_len(n: usize) -> usize {
    max_cobs_len(max_encoded_auth_len(n)) + 1
}

/// The authenticated frame length of `msg` ([`encode_auth`]'s output).
pub fn wire_size_auth<const N: usize>(msg: &Message<N>) -> usize {
    super::wire_size(msg) + AUTH_LEN
}

/// A postcard output flavor that feeds every byte to the MAC and, when the message is done,
/// appends the key id (to the MAC too) and the tag, before the inner flavor (the CRC) finishes.
struct MacFlavor<F> {
    inner: F,
    mac: Hmac<Sha256>,
    key_id: u8,
}

impl<F: Flavor> MacFlavor<F> {
    fn new<const N: usize>(inner: F, key: &SwarmKey, msg: &Message<N>) -> Self {
        MacFlavor {
            inner,
            mac: key.sender_mac(msg.header.sender),
            key_id: key.key_id,
        }
    }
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
        self.try_push(self.key_id)?;
        let tag = finish(self.mac);
        self.inner.try_extend(&tag)?;
        self.inner.finalize()
    }
}

/// Encodes `msg` into `buf` as an authenticated frame under the key of `msg`'s sender (see the
/// [module](self) for the layout); returns its length. A buffer of
/// [`max_encoded_auth_len`]`(N)` bytes always suffices. Refuses what
/// [`encode`](super::encode) refuses.
pub fn encode_auth<const N: usize>(
    msg: &Message<N>,
    key: &SwarmKey,
    buf: &mut [u8],
) -> Result<usize, EncodeError> {
    seal(msg, key, Slice::new(buf)).map(|out| out.len())
}

/// Serializes `msg` into `out` as an authenticated frame: the message and the key id through
/// the MAC, the tag, then the CRC-32 of all of it. Refuses what [`encode`](super::encode)
/// refuses.
fn seal<const N: usize, F: Flavor>(
    msg: &Message<N>,
    key: &SwarmKey,
    out: F,
) -> Result<F::Output, EncodeError> {
    check_encodable(msg)?;
    let flavor = MacFlavor::new(CrcModifier::new(out, CRC32.digest()), key, msg);
    postcard::serialize_with_flavor::<Message<N>, _, F::Output>(msg, flavor).map_err(map_ser)
}

/// Decodes an authenticated frame: checks the length, the CRC ([`DecodeError::BadCrc`]), the
/// key id and the tag under the header's sender's key ([`DecodeError::BadMac`]), then parses and validates the message as
/// [`decode`](super::decode) does.
pub fn decode_auth<const N: usize>(
    bytes: &[u8],
    key: &SwarmKey,
) -> Result<Message<N>, DecodeError> {
    check_auth(bytes, key)?.decode()
}

/// The checks of [`decode_auth`] without the parse: length, CRC, key id, then the tag. The
/// [`CheckedFrame`] reads its front or its whole message, as a frame from
/// [`CheckedFrame::check`] does.
pub fn check_auth<'a>(bytes: &'a [u8], key: &SwarmKey) -> Result<CheckedFrame<'a>, DecodeError> {
    let open = open_auth(bytes)?;
    if open.key_id != key.key_id || !key.verify(open.covered, open.tag) {
        return Err(DecodeError::BadMac);
    }
    Ok(CheckedFrame::checked(open.message))
}

/// An authenticated frame split into its parts, its CRC checked but its tag **not**: what any
/// listener can read off the air without the secret (see [`open_auth`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OpenAuthFrame<'a> {
    /// The postcard bytes of the message, header first.
    pub message: &'a [u8],
    /// The key id the frame was sealed under.
    pub key_id: u8,
    /// The bytes the tag covers: `message` and the key id.
    pub covered: &'a [u8],
    /// The tag the sender claims for `covered`.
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
/// bytes, key id and tag after checking its length and CRC: [`DecodeError::Truncated`] or
/// [`DecodeError::BadCrc`] as [`decode_auth`] reports them, and [`DecodeError::BadMac`] for an
/// intact frame too short to hold a key id and a tag (a frame without a MAC). The tag is not
/// verified.
pub fn open_auth(bytes: &[u8]) -> Result<OpenAuthFrame<'_>, DecodeError> {
    let sealed = strip_crc(bytes)?;
    if bytes.len() < MIN_AUTH_FRAME_LEN {
        return Err(DecodeError::BadMac);
    }
    let (covered, tag) = sealed.split_at(sealed.len() - TAG_LEN);
    let (message, key_id) = covered.split_at(covered.len() - KEY_ID_LEN);
    let tag = tag.try_into().map_err(|_| DecodeError::Truncated)?;
    Ok(OpenAuthFrame {
        message,
        key_id: key_id[0],
        covered,
        tag,
    })
}

/// Encodes `msg` as COBS(authenticated frame) followed by one `0x00` delimiter; returns the
/// bytes written. A buffer of [`max_encoded_cobs_auth_len`]`(N)` bytes always suffices.
pub fn encode_cobs_auth<const N: usize>(
    msg: &Message<N>,
    key: &SwarmKey,
    buf: &mut [u8],
) -> Result<usize, EncodeError> {
    seal(msg, key, CobsWriter::new(buf))
}

/// Decodes a COBS frame written by [`encode_cobs_auth`], with or without its trailing `0x00`,
/// without a buffer (the frame is un-stuffed three times on the fly): the COBS rules, length,
/// CRC, key id, tag, then the parse, as [`decode_auth`].
pub fn decode_cobs_auth<const N: usize>(
    frame: &[u8],
    key: &SwarmKey,
) -> Result<Message<N>, DecodeError> {
    let frame = match frame.split_last() {
        Some((0, rest)) => rest,
        _ => frame,
    };
    let pass = cobs_crc_pass(frame)?;
    if pass.len < MIN_AUTH_FRAME_LEN {
        return Err(DecodeError::BadMac);
    }
    if pass.tail[0] != key.key_id {
        return Err(DecodeError::BadMac);
    }
    let message_len = pass.len - HOLD;
    let sender = sender_of(&pass.head[..message_len.min(MAX_HEADER_LEN)]);
    let mut mac = key.sender_mac(sender.ok_or(DecodeError::BadMac)?);
    for b in CobsBytes::new(frame).take(message_len + KEY_ID_LEN) {
        mac.update(&[b?]);
    }
    if mac
        .verify_truncated_left(&pass.tail[KEY_ID_LEN..AUTH_LEN])
        .is_err()
    {
        return Err(DecodeError::BadMac);
    }
    // The message bytes are authenticated now: parse them.
    parse_cobs(frame, message_len)
}

/// Bytes [`cobs_crc_pass`] holds back at the end of a frame: key id, tag and CRC.
const HOLD: usize = AUTH_LEN + CRC_LEN;

/// What the first pass over a COBS frame keeps: its un-stuffed length, its first bytes (the
/// header) and its last [`HOLD`] bytes.
struct CobsPass {
    len: usize,
    head: [u8; MAX_HEADER_LEN],
    tail: [u8; HOLD],
}

/// The first pass of [`decode_cobs_auth`]: un-stuffs `frame`, checks its length and its CRC
/// ([`DecodeError::Truncated`], [`DecodeError::BadCrc`]; an intact frame too short for a tag is
/// [`DecodeError::BadMac`]) and keeps its head and tail.
fn cobs_crc_pass(frame: &[u8]) -> Result<CobsPass, DecodeError> {
    let mut digest = CRC32.digest();
    let mut pass = CobsPass {
        len: 0,
        head: [0; MAX_HEADER_LEN],
        tail: [0; HOLD],
    };
    for b in CobsBytes::new(frame) {
        let b = b?;
        if pass.len < MAX_HEADER_LEN {
            pass.head[pass.len] = b;
        }
        if pass.len >= HOLD {
            digest.update(&pass.tail[..1]);
        }
        pass.tail.copy_within(1.., 0);
        pass.tail[HOLD - 1] = b;
        pass.len += 1;
    }
    let len = pass.len;
    if len < super::codec::min_frame_len() {
        return Err(DecodeError::Truncated);
    }
    if len < HOLD {
        // Too short for a tag; the CRC of the `len - CRC_LEN` bytes held back decides.
        let mut d = CRC32.digest();
        d.update(&pass.tail[HOLD - len..HOLD - CRC_LEN]);
        let mut crc = [0u8; CRC_LEN];
        crc.copy_from_slice(&pass.tail[HOLD - CRC_LEN..]);
        return Err(if d.finalize() == u32::from_le_bytes(crc) {
            DecodeError::BadMac
        } else {
            DecodeError::BadCrc
        });
    }
    digest.update(&pass.tail[..AUTH_LEN]);
    let mut crc = [0u8; CRC_LEN];
    crc.copy_from_slice(&pass.tail[AUTH_LEN..]);
    if digest.finalize() != u32::from_le_bytes(crc) {
        return Err(DecodeError::BadCrc);
    }
    Ok(pass)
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
    fn key_id_and_sender_are_bound_to_the_tag() {
        let secret = [7; KEY_LEN];
        let key = SwarmKey::with_key_id(&secret, 4);
        let mut buf = [0u8; max_encoded_auth_len(8)];
        let n = encode_auth(&msg(), &key, &mut buf).unwrap();
        let open = open_auth(&buf[..n]).unwrap();
        assert_eq!(open.key_id, 4);
        assert_eq!(open.covered.len(), open.message.len() + KEY_ID_LEN);
        assert_eq!(decode_auth::<8>(&buf[..n], &key), Ok(msg()));
        // The same secret under another epoch: refused; the frame names its key id.
        let epoch5 = SwarmKey::with_key_id(&secret, 5);
        assert_eq!(
            decode_auth::<8>(&buf[..n], &epoch5),
            Err(DecodeError::BadMac)
        );
        let mut cobs = [0u8; max_encoded_cobs_auth_len(8)];
        let c = encode_cobs_auth(&msg(), &key, &mut cobs).unwrap();
        assert_eq!(decode_cobs_auth::<8>(&cobs[..c], &key), Ok(msg()));
        assert_eq!(
            decode_cobs_auth::<8>(&cobs[..c], &epoch5),
            Err(DecodeError::BadMac)
        );
        // A key id rewritten (CRC fixed up) is refused by the MAC under the epoch it names.
        let mut relabelled = buf;
        relabelled[open.message.len()] = 5;
        let crc = CRC32.checksum(&relabelled[..n - CRC_LEN]);
        relabelled[n - CRC_LEN..n].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(
            decode_auth::<8>(&relabelled[..n], &epoch5),
            Err(DecodeError::BadMac)
        );
        // Each sender has its own key: the same bytes but for the sender get another tag.
        let mut other = msg();
        other.header.sender = 4;
        let mut b2 = [0u8; max_encoded_auth_len(8)];
        let m = encode_auth(&other, &key, &mut b2).unwrap();
        assert_eq!(m, n);
        assert_ne!(
            buf[n - CRC_LEN - TAG_LEN..n - CRC_LEN],
            b2[m - CRC_LEN - TAG_LEN..m - CRC_LEN]
        );
        assert_eq!(key.tag(open.covered).as_ref(), Some(open.tag));
        assert!(key.verify(open.covered, open.tag));
        // A header that does not parse cannot be authenticated.
        assert_eq!(key.tag(&[1, 0xFF, 0xFF, 0xFF, 0xFF]), None);
        assert!(!key.verify(&[1, 0xFF, 0xFF, 0xFF, 0xFF], open.tag));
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
