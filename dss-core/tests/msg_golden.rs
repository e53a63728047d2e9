//! Golden bytes: the wire format of protocol version 1 is fixed by these literals. A change of
//! a message's bytes is a protocol change and must bump `PROTOCOL_VERSION`. The fragment layer
//! has no version field of its own: its layout (10-byte header with a CRC-16 check, see
//! `dss_core::msg::fragment`) is fixed by `golden_fragment*` below.

use dss_core::msg::{
    decode, decode_cobs, encode, encode_cobs, fragment, max_encoded_cobs_len, max_encoded_len,
    wire_size, Body, Header, Message, Reassembler, Values, PROTOCOL_VERSION,
};

const N: usize = 8;

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn header() -> Header {
    Header::new(3, 1000, 2, 77)
}

fn plain(v: &[f32]) -> Values<N> {
    Values::plain(v).unwrap()
}

fn quant(v: &[f32]) -> Values<N> {
    Values::quantised(v).unwrap()
}

fn state(q: bool) -> Message<N> {
    let v = [1.0, -2.5, 0.25];
    Message {
        header: header(),
        body: Body::State {
            state: if q { quant(&v) } else { plain(&v) },
        },
    }
}

fn copy(q: bool) -> Message<N> {
    let x0 = [0.5, 0.0, 1.5];
    let u = [0.1, -0.2, 0.3, -0.4];
    Message {
        header: header(),
        body: Body::Copy {
            subject: 5,
            x0: if q { quant(&x0) } else { plain(&x0) },
            controls: if q { quant(&u) } else { plain(&u) },
        },
    }
}

fn global(q: bool) -> Message<N> {
    let x = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
    let u = [0.5, -0.5];
    Message {
        header: header(),
        body: Body::Global {
            states: if q { quant(&x) } else { plain(&x) },
            controls: if q { quant(&u) } else { plain(&u) },
        },
    }
}

fn encoded(msg: &Message<N>) -> Vec<u8> {
    let mut buf = [0u8; max_encoded_len(N)];
    let n = encode(msg, &mut buf).unwrap();
    assert_eq!(n, wire_size(msg));
    buf[..n].to_vec()
}

fn check(msg: Message<N>, golden: &str) {
    let bytes = encoded(&msg);
    assert_eq!(hex(&bytes), golden);
    assert_eq!(decode::<N>(&bytes).unwrap(), msg);
}

#[test]
fn golden_state_plain() {
    check(
        state(false),
        "0103e807024d0000030000803f000020c00000803ef7787125",
    );
}

#[test]
fn golden_state_quantised() {
    check(
        state(true),
        "0103e807024d00014001a0380333330180cd0cfc496600",
    );
}

#[test]
fn golden_copy_plain() {
    check(
        copy(false),
        "0103e807024d010500030000003f000000000000c03f0004cdcccc3dcdcc4cbe9a99993ecdccccbe3c797b9f",
    );
}

#[test]
fn golden_copy_quantised() {
    check(
        copy(true),
        "0103e807024d0105018001403803aa2a0000ff7f0167ce4c3704002000c0ff5f0180512b42f2",
    );
}

#[test]
fn golden_global_plain() {
    check(global(false),
        "0103e807024d0200060000803f0000004000004040000080400000a0400000c04000020000003f000000bf33c68d14");
}

#[test]
fn golden_global_quantised() {
    check(
        global(true),
        "0103e807024d020180014039065515aa2a00405555aa6aff7f010001803702ff7f0180ff5b8ffb",
    );
}

#[test]
fn golden_header_layout() {
    // version, then varints: sender 3, tick 1000 = e8 07, round 2, seq 77 = 4d.
    let bytes = encoded(&state(false));
    assert_eq!(bytes[0], PROTOCOL_VERSION);
    assert_eq!(&bytes[..6], &[0x01, 0x03, 0xe8, 0x07, 0x02, 0x4d]);
}

#[test]
fn golden_cobs_frame() {
    let msg = state(false);
    let mut buf = [0u8; max_encoded_cobs_len(N)];
    let n = encode_cobs(&msg, &mut buf).unwrap();
    assert_eq!(
        hex(&buf[..n]),
        "070103e807024d0102030103803f010320c00107803ef778712500"
    );
    assert_eq!(buf[n - 1], 0);
    assert_eq!(decode_cobs::<N>(&buf[..n]).unwrap(), msg);
    assert_eq!(decode_cobs::<N>(&buf[..n - 1]).unwrap(), msg);
}

#[test]
fn golden_fragment() {
    let frame = encoded(&global(false));
    let mut out = [0u8; 16];
    // sender 0x0102, msg id 0x0304, MTU 16 (6 payload bytes): the second fragment.
    let n = fragment(&frame, 0x0102, 0x0304, 16, 1, &mut out).unwrap();
    // Header 02 01 | 04 03 | index 01 | count 08 | frame_len 2f 00, then frame bytes 6..12, then
    // the check (CRC-16/IBM-SDLC of all before it), last. Computed independently in Python.
    assert_eq!(frame.len(), 47);
    assert_eq!(hex(&out[..n]), "0201040301082f00020006000080bd39");
    let mut r = Reassembler::<1, { max_encoded_len(N) }>::new();
    let count = dss_core::msg::fragment_count(frame.len(), 16).unwrap();
    assert_eq!(count, 8);
    let mut done = None;
    for i in (0..count).rev() {
        let n = fragment(&frame, 0x0102, 0x0304, 16, i, &mut out).unwrap();
        if let Some(f) = r.push(&out[..n]).unwrap() {
            done = Some(f.to_vec());
        }
    }
    assert_eq!(done.as_deref(), Some(&frame[..]));
}

#[test]
fn golden_fragment_check_is_crc16_ibm_sdlc() {
    // The check of a one-fragment frame of bytes "123456789" (the CRC catalogue's check input)
    // with an all-zero header: CRC-16/IBM-SDLC over the header then the payload, at the end.
    let mut out = [0u8; 32];
    let n = fragment(b"123456789", 0, 0, 32, 0, &mut out).unwrap();
    assert_eq!(n, 19);
    let crc = crc::Crc::<u16>::new(&crc::CRC_16_IBM_SDLC);
    assert_eq!(crc.checksum(b"123456789"), 0x906e);
    let mut d = crc.digest();
    d.update(&[0, 0, 0, 0, 0, 1, 9, 0]);
    d.update(b"123456789");
    assert_eq!(out[n - 2..n], d.finalize().to_le_bytes());
    assert_eq!(hex(&out[..n]), "0000000000010900313233343536373839fb85");
}

/// The authenticated frame (feature `auth`): message bytes, the key id (0), the first 16 bytes
/// of HMAC-SHA256(K, "dss-frame-v2" || message bytes || key id) with the sender's key
/// K = HMAC-SHA256(secret, "dss-agent-key" || key id || sender as u16 LE), then the CRC-32 of
/// all before it. Computed independently with Python's hmac, hashlib, struct and zlib.
#[cfg(feature = "auth")]
#[test]
fn golden_authenticated_frame() {
    use dss_core::msg::{
        decode_auth, decode_cobs_auth, encode_auth, encode_cobs_auth, max_encoded_auth_len,
        max_encoded_cobs_auth_len, DecodeError, SwarmKey, AUTH_LEN, TAG_LEN,
    };
    let key_bytes: [u8; 32] = core::array::from_fn(|i| i as u8);
    let key = SwarmKey::new(&key_bytes);
    let msg = state(false);
    let mut buf = [0u8; max_encoded_auth_len(N)];
    let n = encode_auth(&msg, &key, &mut buf).unwrap();
    assert_eq!(n, wire_size(&msg) + AUTH_LEN);
    assert_eq!(AUTH_LEN, 1 + TAG_LEN);
    assert_eq!(
        hex(&buf[..n]),
        "0103e807024d0000030000803f000020c00000803e00b76b25497679d89d0412a772c30bbf6e30eea7b9"
    );
    assert_eq!(decode_auth::<N>(&buf[..n], &key).unwrap(), msg);
    let wrong = SwarmKey::new(&[0xAA; 32]);
    assert_eq!(
        decode_auth::<N>(&buf[..n], &wrong),
        Err(DecodeError::BadMac)
    );
    let mut cobs = [0u8; max_encoded_cobs_auth_len(N)];
    let c = encode_cobs_auth(&msg, &key, &mut cobs).unwrap();
    assert_eq!(decode_cobs_auth::<N>(&cobs[..c], &key).unwrap(), msg);
    // Key id 7 of the same secret: another sender key, so another tag.
    let epoch7 = SwarmKey::with_key_id(&key_bytes, 7);
    let n = encode_auth(&msg, &epoch7, &mut buf).unwrap();
    assert_eq!(
        hex(&buf[..n]),
        "0103e807024d0000030000803f000020c00000803e070adbf6d73d912c3cacee8ee29fc5ffb1bc187b68"
    );
    assert_eq!(decode_auth::<N>(&buf[..n], &epoch7).unwrap(), msg);
    assert_eq!(decode_auth::<N>(&buf[..n], &key), Err(DecodeError::BadMac));
}
