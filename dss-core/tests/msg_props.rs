//! Property tests of the wire layers: round trips through fragments and COBS, and robustness of
//! every decoder against random, truncated and corrupted input.

use dss_core::msg::{
    decode, decode_cobs, encode, encode_cobs, fragment, fragment_count, max_encoded_cobs_len,
    max_encoded_len, wire_size, Body, CheckedFrame, CobsAccumulator, CobsFeed, DecodeError,
    EncodeError, FragmentError, Fragmenter, Header, Message, QuantiseError, Reassembler, Values,
    FRAGMENT_HEADER_LEN,
};
use proptest::prelude::*;

const N: usize = 64;
const MAX: usize = max_encoded_len(N);
const COBS_MAX: usize = max_encoded_cobs_len(N);

fn finite_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        -10.0f32..10.0,
        prop::num::f32::NORMAL | prop::num::f32::POSITIVE | prop::num::f32::NEGATIVE,
        prop::num::f32::SUBNORMAL | prop::num::f32::ZERO | prop::num::f32::NEGATIVE,
    ]
}

fn values() -> impl Strategy<Value = Values<N>> {
    prop_oneof![
        prop::collection::vec(finite_f32(), 0..=N).prop_map(|v| Values::plain(&v).unwrap()),
        prop::collection::vec(finite_f32(), 0..=N).prop_map(|v| Values::quantised(&v).unwrap()),
        // Any scale and any i16 (also -32768, which quantised() never writes).
        (
            prop::num::f32::POSITIVE | prop::num::f32::NORMAL | prop::num::f32::SUBNORMAL,
            prop::collection::vec(any::<i16>(), 0..=N)
        )
            .prop_map(|(scale, q)| Values::Quantised {
                scale,
                values: heapless::Vec::from_slice(&q).unwrap(),
            }),
    ]
}

fn message() -> impl Strategy<Value = Message<N>> {
    let header = (any::<u16>(), any::<u32>(), any::<u16>(), any::<u32>())
        .prop_map(|(s, t, r, q)| Header::new(s, t, r, q));
    let body = prop_oneof![
        values().prop_map(|state| Body::State { state }),
        (any::<u16>(), values(), values()).prop_map(|(subject, x0, controls)| Body::Copy {
            subject,
            x0,
            controls
        }),
        (values(), values()).prop_map(|(states, controls)| Body::Global { states, controls }),
    ];
    (header, body).prop_map(|(header, body)| Message { header, body })
}

/// Bytes of `v` in postcard.
fn postcard_len<T: serde::Serialize>(v: &T) -> usize {
    let mut buf = [0u8; 32];
    postcard::to_slice(v, &mut buf).unwrap().len()
}

fn frame_of(msg: &Message<N>) -> Vec<u8> {
    let mut buf = [0u8; MAX];
    let n = encode(msg, &mut buf).unwrap();
    buf[..n].to_vec()
}

/// Fisher-Yates with a small LCG, keyed by the proptest seed.
fn shuffle<T>(v: &mut [T], mut seed: u64) {
    for i in (1..v.len()).rev() {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let j = ((seed >> 33) % (i as u64 + 1)) as usize;
        v.swap(i, j);
    }
}

fn fragments(frame: &[u8], sender: u16, id: u16, mtu: usize) -> Vec<Vec<u8>> {
    let mut f = Fragmenter::new(frame, sender, id, mtu).unwrap();
    let mut out = vec![0u8; mtu];
    let mut all = Vec::new();
    while let Some(r) = f.next_fragment(&mut out) {
        let n = r.unwrap();
        assert!(n <= mtu);
        all.push(out[..n].to_vec());
    }
    assert_eq!(all.len(), fragment_count(frame.len(), mtu).unwrap());
    all
}

/// Writes the CRC-16/IBM-SDLC fragment check of `f` (everything before its last 2 bytes) into
/// its last 2 bytes, as `fragment` does.
fn seal_fragment(f: &mut [u8]) {
    let crc = crc::Crc::<u16>::new(&crc::CRC_16_IBM_SDLC);
    let end = f.len() - 2;
    let check = crc.checksum(&f[..end]);
    f[end..].copy_from_slice(&check.to_le_bytes());
}

fn reseal(body: &[u8]) -> Vec<u8> {
    let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(body);
    let mut v = body.to_vec();
    v.extend_from_slice(&crc.to_le_bytes());
    v
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn encode_decode_round_trip(msg in message()) {
        let frame = frame_of(&msg);
        prop_assert_eq!(frame.len(), wire_size(&msg));
        prop_assert!(frame.len() <= MAX);
        prop_assert_eq!(decode::<N>(&frame).unwrap(), msg);
    }

    #[test]
    fn front_is_the_header_and_the_copy_subject(msg in message(), cut in any::<prop::sample::Index>()) {
        let frame = frame_of(&msg);
        let checked = CheckedFrame::check(&frame).unwrap();
        let front = checked.front().unwrap();
        prop_assert_eq!(front.header, msg.header);
        let subject = match msg.body {
            Body::Copy { subject, .. } => Some(subject),
            Body::State { .. } | Body::Global { .. } => None,
        };
        prop_assert_eq!(front.subject, subject);
        prop_assert_eq!(checked.decode::<N>().unwrap(), msg.clone());
        // The front needs only the bytes up to the subject: a message cut after them (its CRC
        // made to match) still shows its front, and fails the whole decode.
        let body = &frame[..frame.len() - dss_core::msg::CRC_LEN];
        // Header, the one-byte variant index, the subject.
        let front_len = postcard_len(&msg.header) + 1 + subject.map_or(0, |s| postcard_len(&s));
        let keep = front_len + cut.index(body.len() - front_len);
        let mut short = body[..keep].to_vec();
        let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&short);
        short.extend_from_slice(&crc.to_le_bytes());
        if short.len() >= 12 {
            let cut_frame = CheckedFrame::check(&short).unwrap();
            prop_assert_eq!(cut_frame.front().unwrap(), front);
            prop_assert!(cut_frame.decode::<N>().is_err());
        }
    }

    #[test]
    fn fragment_shuffle_duplicate_reassemble(
        a in message(),
        b in message(),
        mtu in 16usize..=255,
        seed in any::<u64>(),
        dups in prop::collection::vec(any::<prop::sample::Index>(), 0..8),
    ) {
        let (fa, fb) = (frame_of(&a), frame_of(&b));
        let mut all: Vec<(usize, Vec<u8>)> = Vec::new();
        for f in fragments(&fa, 1, 7, mtu) {
            all.push((0, f));
        }
        for f in fragments(&fb, 2, 7, mtu) {
            all.push((1, f));
        }
        for d in &dups {
            let extra = all[d.index(all.len())].clone();
            all.push(extra);
        }
        shuffle(&mut all, seed);
        let mut r = Reassembler::<2, MAX>::new();
        let mut got: [Vec<Vec<u8>>; 2] = [Vec::new(), Vec::new()];
        for (who, f) in &all {
            if let Some(frame) = r.push(f).unwrap() {
                got[*who].push(frame.to_vec());
            }
        }
        prop_assert_eq!(got[0].len(), 1);
        prop_assert_eq!(got[1].len(), 1);
        prop_assert_eq!(decode::<N>(&got[0][0]).unwrap(), a);
        prop_assert_eq!(decode::<N>(&got[1][0]).unwrap(), b);
        prop_assert_eq!(r.evictions(), 0);
    }

    #[test]
    fn corrupted_fragments_are_refused_on_arrival(
        msg in message(),
        mtu in 16usize..=255,
        bits in prop::collection::vec(any::<prop::sample::Index>(), 1..4),
    ) {
        // One bit flipped (anywhere: header, check or payload) in every fragment: each is
        // refused with BadCrc as it arrives and leaves nothing behind; the genuine fragments
        // then reassemble the frame.
        let frame = frame_of(&msg);
        let frags = fragments(&frame, 4, 11, mtu);
        let mut r = Reassembler::<2, MAX>::new();
        for f in &frags {
            for bit in &bits {
                let mut c = f.clone();
                let b = bit.index(c.len() * 8);
                c[b / 8] ^= 1 << (b % 8);
                prop_assert_eq!(r.push(&c), Err(FragmentError::BadCrc));
            }
        }
        prop_assert_eq!(r.in_flight(), 0);
        let mut got = None;
        for f in &frags {
            if let Some(done) = r.push(f).unwrap() {
                got = Some(done.to_vec());
            }
        }
        prop_assert_eq!(got, Some(frame));
    }

    #[test]
    fn cobs_chunks_round_trip(
        a in message(),
        b in message(),
        noise in prop::collection::vec(any::<u8>(), 0..40),
        chunks in prop::collection::vec(1usize..64, 1..64),
    ) {
        let mut stream = noise.clone();
        stream.push(0);
        for m in [&a, &b] {
            let mut buf = [0u8; COBS_MAX];
            let n = encode_cobs(m, &mut buf).unwrap();
            prop_assert_eq!(decode_cobs::<N>(&buf[..n]).unwrap(), m.clone());
            stream.extend_from_slice(&buf[..n]);
        }
        let mut acc = CobsAccumulator::<COBS_MAX>::new();
        let mut decoded = Vec::new();
        let mut pos = 0;
        let mut k = 0;
        while pos < stream.len() {
            let size = chunks[k % chunks.len()];
            k += 1;
            let end = (pos + size).min(stream.len());
            let mut rest = &stream[pos..end];
            pos = end;
            loop {
                match acc.feed(rest) {
                    CobsFeed::Consumed => break,
                    CobsFeed::Frame { frame, remaining } => {
                        if let Ok(m) = decode::<N>(frame) {
                            decoded.push(m);
                        }
                        rest = remaining;
                    }
                    CobsFeed::Error { remaining, .. } => rest = remaining,
                }
            }
        }
        prop_assert_eq!(decoded, vec![a, b]);
        prop_assert_eq!(acc.pending(), 0);
    }

    #[test]
    fn random_bytes_are_refused(bytes in prop::collection::vec(any::<u8>(), 0..700)) {
        prop_assert!(decode::<N>(&bytes).is_err());
        prop_assert!(decode_cobs::<N>(&bytes).is_err());
        prop_assert!(decode::<4>(&bytes).is_err());
        let mut r = Reassembler::<3, 128>::new();
        let _ = r.push(&bytes);
    }

    #[test]
    fn truncations_and_bit_flips_are_refused(msg in message()) {
        let frame = frame_of(&msg);
        for k in 0..frame.len() {
            prop_assert!(decode::<N>(&frame[..k]).is_err(), "prefix {} accepted", k);
        }
        let mut f = frame.clone();
        for bit in 0..frame.len() * 8 {
            f[bit / 8] ^= 1 << (bit % 8);
            prop_assert_eq!(decode::<N>(&f), Err(DecodeError::BadCrc));
            f[bit / 8] ^= 1 << (bit % 8);
        }
        let mut buf = [0u8; COBS_MAX];
        let n = encode_cobs(&msg, &mut buf).unwrap();
        let cobs = buf[..n].to_vec();
        for k in 0..n - 1 {
            // A prefix may only decode if it is itself a complete encoding of the same frame:
            // a frame whose last COBS group is full (code 0xFF) ends with a redundant 0x01 code,
            // and the prefix without it decodes to the same bytes. Nothing else may pass.
            if let Ok(decoded) = decode_cobs::<N>(&cobs[..k]) {
                prop_assert_eq!(&decoded, &msg, "cobs prefix {} decoded to another message", k);
                prop_assert_eq!(k, n - 2, "cobs prefix {} accepted", k);
            }
        }
        let mut c = cobs.clone();
        for bit in 0..(n - 1) * 8 {
            c[bit / 8] ^= 1 << (bit % 8);
            prop_assert!(decode_cobs::<N>(&c).is_err(), "cobs flip {} accepted", bit);
            c[bit / 8] ^= 1 << (bit % 8);
        }
    }

    #[test]
    fn reassembler_survives_random_fragments(
        frags in prop::collection::vec(
            (0u16..3, 0u16..3, 0u8..6, 0u8..6, 0u16..80, prop::collection::vec(any::<u8>(), 0..40)),
            0..200,
        ),
    ) {
        // Headers drawn from small ranges so that fragments collide, conflict and complete.
        let mut r = Reassembler::<2, 64>::new();
        for (sender, id, index, count, len, payload) in frags {
            let mut f = Vec::new();
            f.extend_from_slice(&sender.to_le_bytes());
            f.extend_from_slice(&id.to_le_bytes());
            f.push(index);
            f.push(count);
            f.extend_from_slice(&len.to_le_bytes());
            f.extend_from_slice(&payload);
            f.extend_from_slice(&[0, 0]);
            seal_fragment(&mut f);
            if let Ok(Some(frame)) = r.push(&f) {
                prop_assert_eq!(frame.len(), len as usize);
                let _ = decode::<N>(frame);
            }
        }
    }

    #[test]
    fn accumulator_survives_random_bytes(
        bytes in prop::collection::vec(prop_oneof![Just(0u8), any::<u8>()], 0..600),
        chunk in 1usize..50,
    ) {
        let mut acc = CobsAccumulator::<32>::new();
        for c in bytes.chunks(chunk) {
            let mut rest = c;
            loop {
                match acc.feed(rest) {
                    CobsFeed::Consumed => break,
                    CobsFeed::Frame { frame, remaining } => {
                        prop_assert!(frame.len() <= 32);
                        let _ = decode::<N>(frame);
                        rest = remaining;
                    }
                    CobsFeed::Error { remaining, .. } => rest = remaining,
                }
            }
        }
    }

    #[test]
    fn quantisation_error_bound(v in prop::collection::vec(finite_f32(), 0..=N)) {
        let q = Values::<N>::quantised(&v).unwrap();
        let Values::Quantised { scale, values } = &q else { panic!("not quantised") };
        prop_assert!(*scale > 0.0 && scale.is_finite());
        prop_assert_eq!(q.len(), v.len());
        let mut out = [0f32; N];
        prop_assert_eq!(q.write_to(&mut out).unwrap(), v.len());
        for (i, &x) in v.iter().enumerate() {
            prop_assert!(values[i] != i16::MIN);
            let got = q.get(i).unwrap();
            prop_assert_eq!(got, out[i]);
            // |v - q*scale| <= scale/2, plus f32 rounding of the division and the product.
            let err = (x as f64 - got as f64).abs();
            let bound = *scale as f64 * 0.5 + 2.0 * f32::EPSILON as f64 * (x as f64).abs();
            prop_assert!(err <= bound, "v {} got {} scale {} err {} bound {}", x, got, scale, err, bound);
        }
        prop_assert_eq!(q.get(v.len()), None);
    }
}

#[test]
fn quantisation_bound_at_full_scale() {
    // A value at the maximum maps to +-32767 exactly; the error there is rounding only.
    let v = [3.0f32, -3.0, 1.5, 0.0, 1e-3];
    let q = Values::<8>::quantised(&v).unwrap();
    let Values::Quantised { scale, values } = &q else {
        panic!()
    };
    assert_eq!(*scale, 3.0 / 32767.0);
    assert_eq!(&values[..2], &[32767, -32767]);
    for (i, &x) in v.iter().enumerate() {
        assert!((x - q.get(i).unwrap()).abs() <= scale * 0.5 + 2.0 * f32::EPSILON * x.abs());
    }
    // All zero: scale 1.
    let z = Values::<4>::quantised(&[0.0, -0.0]).unwrap();
    assert_eq!(
        z,
        Values::Quantised {
            scale: 1.0,
            values: heapless::Vec::from_slice(&[0, 0]).unwrap()
        }
    );
    // Tiny values: the scale stays normal (never 0).
    let t = Values::<4>::quantised(&[1e-44, -1e-45]).unwrap();
    let Values::Quantised { scale, .. } = t else {
        panic!()
    };
    assert_eq!(scale, f32::MIN_POSITIVE);
}

#[test]
fn values_errors() {
    assert_eq!(
        Values::<2>::quantised(&[1.0, f32::NAN]),
        Err(QuantiseError::NonFinite { index: 1 })
    );
    assert_eq!(
        Values::<2>::quantised(&[f32::INFINITY]),
        Err(QuantiseError::NonFinite { index: 0 })
    );
    assert!(matches!(
        Values::<2>::quantised(&[1.0; 3]),
        Err(QuantiseError::Capacity(_))
    ));
    let e = Values::<2>::plain(&[1.0; 3]).unwrap_err();
    assert_eq!((e.needed, e.capacity), (3, 2));
    let v = Values::<4>::plain(&[1.0, 2.0, 3.0]).unwrap();
    assert_eq!(v.len(), 3);
    assert!(!v.is_empty());
    assert!(Values::<4>::plain(&[]).unwrap().is_empty());
    let mut small = [0f32; 2];
    assert!(v.write_to(&mut small).is_err());
    let _ = format!("{e} {}", QuantiseError::NonFinite { index: 0 });
}

fn state_msg(state: Values<8>) -> Message<8> {
    Message {
        header: Header::new(1, 2, 3, 4),
        body: Body::State { state },
    }
}

#[test]
fn encode_refuses_invalid_numbers_and_small_buffers() {
    let mut buf = [0u8; max_encoded_len(8)];
    let nan = state_msg(Values::Plain(
        heapless::Vec::from_slice(&[f32::NAN]).unwrap(),
    ));
    assert_eq!(encode(&nan, &mut buf), Err(EncodeError::NonFinite));
    let zero = state_msg(Values::Quantised {
        scale: 0.0,
        values: heapless::Vec::new(),
    });
    assert_eq!(encode(&zero, &mut buf), Err(EncodeError::BadScale));
    assert_eq!(encode_cobs(&zero, &mut buf), Err(EncodeError::BadScale));
    let ok = state_msg(Values::plain(&[1.0, 2.0]).unwrap());
    let n = wire_size(&ok);
    for k in 0..n {
        assert_eq!(encode(&ok, &mut buf[..k]), Err(EncodeError::BufferTooSmall));
    }
    assert_eq!(encode(&ok, &mut buf[..n]), Ok(n));
    let mut cbuf = [0u8; max_encoded_cobs_len(8)];
    let c = encode_cobs(&ok, &mut cbuf).unwrap();
    for k in 0..c {
        assert_eq!(
            encode_cobs(&ok, &mut cbuf[..k]),
            Err(EncodeError::BufferTooSmall)
        );
    }
}

#[test]
fn decode_refuses_invalid_numbers_versions_and_trailing_bytes() {
    let ok = state_msg(Values::plain(&[1.0, 2.0]).unwrap());
    let frame = {
        let mut buf = [0u8; max_encoded_len(8)];
        let n = encode(&ok, &mut buf).unwrap();
        buf[..n].to_vec()
    };
    let body = &frame[..frame.len() - 4];
    assert_eq!(decode::<8>(&reseal(body)).unwrap(), ok);
    // The first value (bytes 8..12: header 5, body 0, plain 0, len 2) as NaN, then infinity.
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut b = body.to_vec();
        b[8..12].copy_from_slice(&bad.to_le_bytes());
        assert_eq!(decode::<8>(&reseal(&b)), Err(DecodeError::NonFinite));
    }
    // Version 2.
    let mut b = body.to_vec();
    b[0] = 2;
    assert_eq!(
        decode::<8>(&reseal(&b)),
        Err(DecodeError::BadVersion { found: 2 })
    );
    // A trailing byte.
    let mut b = body.to_vec();
    b.push(0);
    assert_eq!(decode::<8>(&reseal(&b)), Err(DecodeError::Malformed));
    // More values than N.
    assert_eq!(decode::<1>(&frame), Err(DecodeError::Malformed));
    // Quantised with scale 0, -1, NaN.
    let q = state_msg(Values::quantised(&[1.0]).unwrap());
    let mut buf = [0u8; max_encoded_len(8)];
    let n = encode(&q, &mut buf).unwrap();
    for (scale, err) in [
        (0.0f32, DecodeError::BadScale),
        (-1.0, DecodeError::BadScale),
        (f32::NAN, DecodeError::NonFinite),
        (f32::INFINITY, DecodeError::NonFinite),
    ] {
        let mut b = buf[..n - 4].to_vec();
        b[7..11].copy_from_slice(&scale.to_le_bytes());
        assert_eq!(decode::<8>(&reseal(&b)), Err(err));
    }
    // Truncated and an unknown body variant.
    assert_eq!(decode::<8>(&[1, 2, 3]), Err(DecodeError::Truncated));
    let mut b = body.to_vec();
    b[5] = 9;
    assert_eq!(decode::<8>(&reseal(&b)), Err(DecodeError::Malformed));
    let _ = format!("{}", DecodeError::BadVersion { found: 2 });
}

#[test]
fn accumulator_drops_overlong_frames_and_resynchronises() {
    let ok = state_msg(Values::plain(&[1.0, 2.0]).unwrap());
    let mut cbuf = [0u8; max_encoded_cobs_len(8)];
    let n = encode_cobs(&ok, &mut cbuf).unwrap();
    let mut stream = vec![0x55u8; 100];
    stream.push(0);
    stream.extend_from_slice(&cbuf[..n]);
    let mut acc = CobsAccumulator::<40>::new();
    let mut rest = &stream[..];
    match acc.feed(rest) {
        CobsFeed::Error { error, remaining } => {
            assert_eq!(error, DecodeError::Overlong);
            rest = remaining;
        }
        other => panic!("{other:?}"),
    }
    match acc.feed(rest) {
        CobsFeed::Frame { frame, remaining } => {
            assert_eq!(decode::<8>(frame).unwrap(), ok);
            assert!(remaining.is_empty());
        }
        other => panic!("{other:?}"),
    }
    // Invalid COBS (a code running past the frame end).
    assert!(matches!(
        acc.feed(&[0x05, 0x01, 0x00]),
        CobsFeed::Error {
            error: DecodeError::BadCobs,
            ..
        }
    ));
    assert_eq!(decode_cobs::<8>(&[]), Err(DecodeError::BadCobs));
    assert_eq!(decode_cobs::<8>(&[0]), Err(DecodeError::BadCobs));
    assert_eq!(decode_cobs::<8>(&[1, 0, 0]), Err(DecodeError::BadCobs));
}

#[test]
fn fragment_errors() {
    let frame = [1u8; 100];
    let mut out = [0u8; 64];
    assert!(matches!(
        fragment_count(100, FRAGMENT_HEADER_LEN),
        Err(FragmentError::MtuTooSmall { .. })
    ));
    assert_eq!(fragment_count(100, FRAGMENT_HEADER_LEN + 1), Ok(100));
    assert_eq!(fragment_count(0, 32), Err(FragmentError::EmptyFrame));
    assert_eq!(
        fragment_count(300, FRAGMENT_HEADER_LEN + 1),
        Err(FragmentError::TooManyFragments { needed: 300 })
    );
    assert_eq!(
        fragment_count(70000, 1500),
        Err(FragmentError::FrameTooLong { len: 70000 })
    );
    assert_eq!(
        fragment(&frame, 0, 0, 32, 5, &mut out),
        Err(FragmentError::IndexOutOfRange)
    );
    assert_eq!(
        fragment(&frame, 0, 0, 32, 0, &mut out[..10]),
        Err(FragmentError::BufferTooSmall)
    );
    // Reassembler: malformed, too large, conflict, duplicate.
    let mut r = Reassembler::<2, 64>::new();
    assert_eq!(r.push(&[1, 2, 3]), Err(FragmentError::Malformed));
    let n = fragment(&frame, 0, 0, 32, 0, &mut out).unwrap();
    assert_eq!(
        r.push(&out[..n]),
        Err(FragmentError::TooLarge {
            len: 100,
            capacity: 64
        })
    );
    let small = [2u8; 40];
    let n = fragment(&small, 9, 1, 32, 0, &mut out).unwrap();
    assert_eq!(r.push(&out[..n]), Ok(None));
    assert_eq!(r.push(&out[..n]), Ok(None));
    // Well-formed on its own (count 3: 14-byte fragments), but the slot has count 2.
    let mut conflicting = out[..8].to_vec();
    conflicting[5] = 3;
    conflicting.extend_from_slice(&[2u8; 14]);
    conflicting.extend_from_slice(&[0, 0]);
    seal_fragment(&mut conflicting);
    assert_eq!(r.push(&conflicting), Err(FragmentError::Conflict));
    // One byte short: the CRC no longer matches; resealed, the length is wrong.
    let mut short = out[..n].to_vec();
    short.pop();
    assert_eq!(r.push(&short), Err(FragmentError::BadCrc));
    seal_fragment(&mut short);
    assert_eq!(r.push(&short), Err(FragmentError::Malformed));
    // A flipped bit anywhere, header or payload: refused on arrival.
    let mut flipped = out[..n].to_vec();
    flipped[5] ^= 0x02;
    assert_eq!(r.push(&flipped), Err(FragmentError::BadCrc));
    assert_eq!(r.duplicates(), 1);
    let n = fragment(&small, 9, 1, 32, 1, &mut out).unwrap();
    assert_eq!(r.push(&out[..n]).unwrap(), Some(&small[..]));
    // A late duplicate of a completed frame is ignored.
    assert_eq!(r.push(&out[..n]), Ok(None));
    assert_eq!(
        Reassembler::<0, 64>::new().push(&out[..n]),
        Err(FragmentError::NoSlots)
    );
    let _ = format!("{}", FragmentError::Conflict);
}

fn largest<const M: usize>() -> Message<M> {
    let fill = [f32::from_bits(0x3f8f_8f8f); M];
    let quant = Values::Quantised {
        scale: f32::from_bits(0x3f8f_8f8f),
        values: heapless::Vec::from_slice(&[i16::MIN; M]).unwrap(),
    };
    let plain = Values::plain(&fill).unwrap();
    let block = if wire_size(&state_msg_n::<M>(quant.clone()))
        > wire_size(&state_msg_n::<M>(plain.clone()))
    {
        quant
    } else {
        plain
    };
    Message {
        header: Header::new(u16::MAX, u32::MAX, u16::MAX, u32::MAX),
        body: Body::Copy {
            subject: u16::MAX,
            x0: block.clone(),
            controls: block,
        },
    }
}

fn state_msg_n<const M: usize>(state: Values<M>) -> Message<M> {
    Message {
        header: Header::new(1, 2, 3, 4),
        body: Body::State { state },
    }
}

fn check_largest<const M: usize>() {
    let msg = largest::<M>();
    assert_eq!(wire_size(&msg), max_encoded_len(M), "N = {M}");
    let mut buf = vec![0u8; max_encoded_len(M)];
    assert_eq!(encode(&msg, &mut buf), Ok(max_encoded_len(M)));
    assert_eq!(decode::<M>(&buf).unwrap(), msg);
    let mut cbuf = vec![0u8; max_encoded_cobs_len(M)];
    let n = encode_cobs(&msg, &mut cbuf).unwrap();
    assert!(n <= max_encoded_cobs_len(M));
    assert_eq!(decode_cobs::<M>(&cbuf[..n]).unwrap(), msg);
}

#[test]
fn largest_message_fits_max_encoded_len() {
    macro_rules! at {
        ($($n:literal),*) => { $(check_largest::<$n>();)* };
    }
    at!(0, 1, 2, 3, 31, 32, 127, 128, 480, 5000);
}

#[cfg(feature = "auth")]
mod auth {
    use super::*;
    use dss_core::msg::{
        check_auth, decode_auth, decode_cobs_auth, encode_auth, encode_cobs_auth,
        max_encoded_auth_len, max_encoded_cobs_auth_len, SwarmKey,
    };

    const AMAX: usize = max_encoded_auth_len(N);

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn authenticated_frames_through_fragments_and_cobs(
            msg in message(),
            key in any::<[u8; 32]>(),
            other in any::<[u8; 32]>(),
            mtu in 16usize..=255,
            seed in any::<u64>(),
            bit in any::<prop::sample::Index>(),
        ) {
            let k = SwarmKey::new(&key);
            let mut buf = [0u8; AMAX];
            let n = encode_auth(&msg, &k, &mut buf).unwrap();
            let frame = buf[..n].to_vec();
            // Fragmented, shuffled, reassembled: the same authenticated frame.
            let mut frags = fragments(&frame, 5, 1, mtu);
            shuffle(&mut frags, seed);
            let mut r = Reassembler::<1, AMAX>::new();
            let mut got = None;
            for f in &frags {
                if let Some(done) = r.push(f).unwrap() {
                    got = Some(done.to_vec());
                }
            }
            let got = got.unwrap();
            prop_assert_eq!(decode_auth::<N>(&got, &k).unwrap(), msg.clone());
            prop_assert_eq!(check_auth(&got, &k).unwrap().front().unwrap().header, msg.header);
            if other != key {
                prop_assert_eq!(
                    decode_auth::<N>(&got, &SwarmKey::new(&other)),
                    Err(DecodeError::BadMac)
                );
            }
            // A plain frame of the same message is refused by an authenticating receiver.
            prop_assert_eq!(decode_auth::<N>(&frame_of(&msg), &k), Err(DecodeError::BadMac));
            // One bit flipped: never accepted.
            let mut f = frame.clone();
            let b = bit.index(f.len() * 8);
            f[b / 8] ^= 1 << (b % 8);
            prop_assert_eq!(decode_auth::<N>(&f, &k), Err(DecodeError::BadCrc));
            // COBS.
            let mut cobs = [0u8; max_encoded_cobs_auth_len(N)];
            let c = encode_cobs_auth(&msg, &k, &mut cobs).unwrap();
            prop_assert_eq!(decode_cobs_auth::<N>(&cobs[..c], &k).unwrap(), msg);
        }
    }
}
