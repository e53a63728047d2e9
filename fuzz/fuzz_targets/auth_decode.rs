//! The authenticated decoders (`dss-core/src/msg/auth.rs`, feature `auth`): `decode_auth`,
//! `check_auth` and its front, `open_auth`, `decode_cobs_auth`.
//!
//! The input's first byte picks the key (bit 0: the swarm's or another) and the form of the
//! rest: as it is (bit 1 clear), or sealed (bit 1 set): the rest taken as a message's postcard
//! bytes, with the swarm key's key id, its tag and a valid CRC-32 appended, so that the parse behind the
//! MAC is reached. Checked besides "never panics":
//!
//! - `decode_auth`, `check_auth(..).decode()` and, for a frame that passes the MAC,
//!   `open_auth(..).decode_unverified()` agree; a frame that decodes has a front with its
//!   header and subject;
//! - under the other key a sealed frame is `BadMac`, and so is any frame with one bit of its
//!   tag flipped and its CRC fixed;
//! - a decoded message re-encodes (`encode_auth`, `encode_cobs_auth`) into frames, at most as
//!   long, that decode to it (not always to the same bytes: the parse accepts overlong varints);
//!   the input as COBS never panics either.
//!
//! Seeds: `corpus/auth_decode/seed-*` (sealed frames of every message type).

#![no_main]

use dss_core::msg::{
    check_auth, decode_auth, decode_cobs_auth, encode_auth, encode_cobs_auth, max_encoded_auth_len,
    max_encoded_cobs_auth_len, open_auth, Body, DecodeError, SwarmKey,
};
use libfuzzer_sys::fuzz_target;

const N: usize = 64;
const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);
const TAG: usize = 16;

/// `message`, the key's id and the tag of both (zeros where `message` has no header to name a
/// sender), then the CRC.
fn seal(message: &[u8], key: &SwarmKey) -> Vec<u8> {
    let mut frame = message.to_vec();
    frame.push(key.key_id());
    let tag = key.tag(&frame).unwrap_or([0; TAG]);
    frame.extend_from_slice(&tag);
    let crc = CRC.checksum(&frame);
    frame.extend_from_slice(&crc.to_le_bytes());
    frame
}

fn check(frame: &[u8], key: &SwarmKey) {
    let decoded = decode_auth::<N>(frame, key);
    let checked = check_auth(frame, key);
    match &checked {
        Ok(c) => assert_eq!(c.decode::<N>(), decoded),
        Err(e) => assert_eq!(decoded.as_ref().err(), Some(e)),
    }
    let _ = decode_cobs_auth::<N>(frame, key);
    let Ok(msg) = decoded else { return };
    let open = open_auth(frame).expect("a frame that decodes opens");
    assert_eq!(open.decode_unverified::<N>().as_ref(), Ok(&msg));
    let front = checked
        .unwrap()
        .front()
        .expect("a frame that decodes has a front");
    assert_eq!(open.front(), Ok(front));
    assert_eq!(front.header, msg.header);
    let subject = match msg.body {
        Body::Copy { subject, .. } => Some(subject),
        _ => None,
    };
    assert_eq!(front.subject, subject);
    // The parse accepts overlong varints (postcard), so a frame need not be the canonical
    // encoding of its message: its re-encoding must decode to the same message.
    let mut buf = [0u8; max_encoded_auth_len(N)];
    let n = encode_auth(&msg, key, &mut buf).expect("a decoded message encodes");
    assert!(n <= frame.len(), "re-encoded longer");
    assert_eq!(
        decode_auth::<N>(&buf[..n], key).as_ref(),
        Ok(&msg),
        "re-encoded"
    );
    let mut cobs = [0u8; max_encoded_cobs_auth_len(N)];
    let n = encode_cobs_auth(&msg, key, &mut cobs).expect("a decoded message encodes");
    assert_eq!(decode_cobs_auth::<N>(&cobs[..n], key), Ok(msg));
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let swarm = SwarmKey::new(&[0x5A; 32]);
    let other = SwarmKey::new(&[0xA5; 32]);
    let key = if mode & 1 == 0 { &swarm } else { &other };
    if mode & 2 == 0 {
        check(rest, key);
        return;
    }
    let frame = seal(rest, &swarm);
    check(&frame, &swarm);
    if !matches!(
        open_auth(&frame),
        Err(DecodeError::BadMac | DecodeError::Truncated)
    ) {
        // The frame holds a tag: any other key, or any flipped tag bit, fails the MAC.
        assert_eq!(check_auth(&frame, &other).err(), Some(DecodeError::BadMac));
        let bit = (mode as usize >> 2) % (TAG * 8);
        let mut forged = frame[..frame.len() - 4].to_vec();
        let at = forged.len() - TAG + bit / 8;
        forged[at] ^= 1 << (bit % 8);
        let crc = CRC.checksum(&forged);
        forged.extend_from_slice(&crc.to_le_bytes());
        assert_eq!(check_auth(&forged, &swarm).err(), Some(DecodeError::BadMac));
    }
});
