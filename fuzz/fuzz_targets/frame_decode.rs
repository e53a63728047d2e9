//! `msg::decode` and `msg::decode_cobs` of arbitrary bytes; the same bytes with a valid CRC-32
//! appended, so that the postcard parser (not only the CRC check) sees every input; and the bytes
//! fed to a `CobsAccumulator`, whole and in chunks.
//!
//! Checked besides "never panics": a decoded message re-encodes (plain and COBS) to bytes that
//! decode to the same message; the accumulator's frames and errors do not depend on how the
//! stream is chunked and are those of the delimiter model below; the accumulator and
//! `decode_cobs` agree on every delimited frame.
//!
//! Seeds: `corpus/frame_decode/seed-*` (frames and COBS frames of every message type).

#![no_main]

use dss_core::msg::{
    decode, decode_cobs, encode, encode_cobs, max_encoded_cobs_len, max_encoded_len, wire_size,
    CobsAccumulator, CobsFeed, DecodeError, Message,
};
use libfuzzer_sys::fuzz_target;

const N: usize = 64;
const CAP: usize = max_encoded_cobs_len(N);
const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// What the accumulator reported for one frame: its un-stuffed bytes, or the error.
type Outcome = Result<Vec<u8>, DecodeError>;

fn round_trip(msg: &Message<N>) {
    let mut buf = [0u8; max_encoded_len(N)];
    let n = encode(msg, &mut buf).expect("a decoded message encodes");
    assert_eq!(n, wire_size(msg));
    assert_eq!(decode::<N>(&buf[..n]).as_ref(), Ok(msg));
    let mut cobs = [0u8; CAP];
    let n = encode_cobs(msg, &mut cobs).expect("a decoded message COBS-encodes");
    assert_eq!(decode_cobs::<N>(&cobs[..n]).as_ref(), Ok(msg));
}

fn check(r: Result<Message<N>, DecodeError>) {
    if let Ok(msg) = r {
        round_trip(&msg);
    }
}

/// Feeds `data` in chunks of `chunk` bytes (all at once for 0).
fn accumulate(data: &[u8], chunk: usize) -> Vec<Outcome> {
    let mut acc = CobsAccumulator::<CAP>::new();
    let mut out = Vec::new();
    let chunks: Vec<&[u8]> = if chunk == 0 {
        vec![data]
    } else {
        data.chunks(chunk).collect()
    };
    for c in chunks {
        let mut rest = c;
        loop {
            match acc.feed(rest) {
                CobsFeed::Consumed => break,
                CobsFeed::Frame { frame, remaining } => {
                    out.push(Ok(frame.to_vec()));
                    rest = remaining;
                }
                CobsFeed::Error { error, remaining } => {
                    out.push(Err(error));
                    rest = remaining;
                }
            }
        }
    }
    out
}

fuzz_target!(|data: &[u8]| {
    check(decode::<N>(data));
    check(decode_cobs::<N>(data));

    let mut framed = data.to_vec();
    framed.extend_from_slice(&CRC.checksum(data).to_le_bytes());
    check(decode::<N>(&framed));

    // The accumulator, whole and in chunks of 1..=8 bytes.
    let whole = accumulate(data, 0);
    let chunk = 1 + data.first().map_or(0, |b| (*b % 8) as usize);
    assert_eq!(whole, accumulate(data, chunk), "chunks of {chunk}");

    // The model: every non-empty run of bytes followed by a 0x00 is one outcome, `Overlong` if
    // longer than CAP; the run after the last 0x00 is still pending, unless it is already
    // longer than CAP (`Overlong` is reported as the buffer overflows, before the delimiter).
    let mut runs: Vec<&[u8]> = data.split(|b| *b == 0).collect();
    if runs.last().is_some_and(|r| r.len() <= CAP) {
        runs.pop();
    }
    runs.retain(|r| !r.is_empty());
    assert_eq!(whole.len(), runs.len());
    for (run, outcome) in runs.iter().zip(&whole) {
        if run.len() > CAP {
            assert_eq!(outcome, &Err(DecodeError::Overlong));
            continue;
        }
        let direct = decode_cobs::<N>(run);
        match outcome {
            Ok(frame) => {
                let via_frame = decode::<N>(frame);
                assert_eq!(direct, via_frame, "decode_cobs vs accumulator + decode");
                check(via_frame);
            }
            Err(e) => {
                assert_eq!(e, &DecodeError::BadCobs);
                assert_eq!(direct, Err(DecodeError::BadCobs));
            }
        }
    }
});
