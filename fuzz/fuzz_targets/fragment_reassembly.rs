//! Fragments into a `Reassembler`, two ways, chosen by the first byte (even / odd):
//!
//! - **raw** (`[m] ([len] [len bytes])*`, `m` even): arbitrary fragments pushed into a 4-slot
//!   reassembler sized for any `Message<64>` and into a 1-slot one of 40 bytes (eviction and
//!   `TooLarge`); every completed frame is decoded. With bit 1 of `m` clear, the CRC-16 of
//!   every fragment of at least a header and a check is fixed up first (its last 2 bytes, over
//!   all before them), so that the input reaches the header checks and the slots; with it set,
//!   the fragments go in as they are (the CRC check itself). Never a panic; a completed frame
//!   has the announced length, at most the capacity.
//! - **round trip** (`[1] [mtu] [seed: 8 bytes] [flags] [frame...]`): the frame (any bytes;
//!   the seeds are valid frames) is fragmented at MTU `9 + mtu % 247`, as sender 1 and, with
//!   flag bit 0, also as sender 2; the fragments of both are shuffled together (seeded), each
//!   pushed twice with flag bit 1. Every push is `Ok`, and each sender's frame comes out exactly
//!   once, byte for byte.
//!
//! Seeds: `corpus/fragment_reassembly/seed-*` (fragments at MTU 32 of every message type).

#![no_main]

use dss_core::msg::{
    decode, fragment, fragment_count, max_encoded_len, Reassembler, FRAGMENT_HEADER_LEN,
};
use libfuzzer_sys::fuzz_target;

const N: usize = 64;
const MAX: usize = max_encoded_len(N);

/// The fragments' CRC-16 (`dss-core/src/msg/fragment.rs`).
const CRC16: crc::Crc<u16> = crc::Crc::<u16>::new(&crc::CRC_16_IBM_SDLC);

/// `frag` with its check field (its last 2 bytes) set to the CRC-16 of everything before it.
fn fix_crc(frag: &[u8]) -> Vec<u8> {
    let mut out = frag.to_vec();
    if out.len() >= FRAGMENT_HEADER_LEN {
        let end = out.len() - 2;
        let check = CRC16.checksum(&out[..end]);
        out[end..].copy_from_slice(&check.to_le_bytes());
    }
    out
}

fn raw(mode: u8, mut data: &[u8]) {
    let mut big = Reassembler::<4, MAX>::new();
    let mut small = Reassembler::<1, 40>::new();
    while let Some((&len, rest)) = data.split_first() {
        let len = (len as usize).min(rest.len());
        let (frag, rest) = rest.split_at(len);
        data = rest;
        let fixed = if mode & 2 == 0 {
            fix_crc(frag)
        } else {
            frag.to_vec()
        };
        let frag = &fixed[..];
        // The announced frame length, bytes 6..8 of the header.
        let announced = frag
            .get(6..8)
            .map(|b| u16::from_le_bytes([b[0], b[1]]) as usize);
        if let Ok(Some(frame)) = big.push(frag) {
            assert_eq!(Some(frame.len()), announced);
            assert!(frame.len() <= MAX);
            if let Ok(msg) = decode::<N>(frame) {
                msg.validate().expect("a decoded message is valid");
            }
        }
        if let Ok(Some(frame)) = small.push(frag) {
            assert_eq!(Some(frame.len()), announced);
            assert!(frame.len() <= 40);
        }
        assert!(big.in_flight() <= 4 && small.in_flight() <= 1);
    }
}

/// splitmix64.
fn next(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn round_trip(data: &[u8]) {
    if data.len() < 11 {
        return;
    }
    let mtu = 9 + (data[0] % 247) as usize;
    let mut seed = u64::from_le_bytes(data[1..9].try_into().unwrap());
    let flags = data[9];
    let frame = &data[10..];
    if frame.len() > MAX {
        return;
    }
    let Ok(count) = fragment_count(frame.len(), mtu) else {
        return;
    };
    let senders: &[u16] = if flags & 1 != 0 { &[1, 2] } else { &[1] };
    let msg_id = (seed >> 48) as u16;
    let mut air = Vec::new();
    for &s in senders {
        for i in 0..count {
            let mut out = vec![0u8; mtu];
            let n = fragment(frame, s, msg_id, mtu, i, &mut out).expect("fragment fits the MTU");
            assert!(n <= mtu);
            out.truncate(n);
            air.push((s, out.clone()));
            if flags & 2 != 0 {
                air.push((s, out));
            }
        }
    }
    for i in (1..air.len()).rev() {
        let j = (next(&mut seed) % (i as u64 + 1)) as usize;
        air.swap(i, j);
    }
    let mut rx = Reassembler::<4, MAX>::new();
    let mut done = Vec::new();
    for (s, f) in &air {
        match rx.push(f) {
            Ok(Some(out)) => {
                assert_eq!(out, frame, "sender {s}");
                done.push(*s);
            }
            Ok(None) => {}
            Err(e) => panic!("fragment of a valid split refused: {e}"),
        }
    }
    done.sort_unstable();
    assert_eq!(done, senders, "each frame exactly once");
    assert_eq!(rx.evictions(), 0);
}

fuzz_target!(|data: &[u8]| {
    match data.split_first() {
        Some((&mode, rest)) if mode % 2 == 0 => raw(mode, rest),
        Some((_, rest)) => round_trip(rest),
        None => {}
    }
});
