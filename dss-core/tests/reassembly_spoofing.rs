//! Spoofed fragments: the fragment header is not authenticated, so anyone on the air can send a
//! fragment under a genuine sender's id and its next (predictable) message id. None of that
//! may silence the genuine frame for good, or evict the frames that are arriving.

use dss_core::msg::{
    decode, encode, fragment, fragment_count, max_encoded_len, Body, FragmentError, Header,
    Message, Reassembler, Values,
};

const N: usize = 64;
const MAX: usize = max_encoded_len(N);
const MTU: usize = 32;

/// A genuine frame of `sender` with `values` as its state (enough values for several
/// fragments at the MTU).
fn frame(sender: u16, values: usize) -> Vec<u8> {
    let state: Vec<f32> = (0..values).map(|i| i as f32 * 0.25 - 1.0).collect();
    let msg = Message::<N> {
        header: Header::new(sender, 7, 0, 1),
        body: Body::State {
            state: Values::plain(&state).unwrap(),
        },
    };
    let mut buf = [0u8; MAX];
    let n = encode(&msg, &mut buf).unwrap();
    buf[..n].to_vec()
}

/// Fragment `index` of `frame` as sent by `sender` with message id `id`.
fn frag(frame: &[u8], sender: u16, id: u16, index: usize) -> Vec<u8> {
    let mut out = [0u8; MTU];
    let n = fragment(frame, sender, id, MTU, index, &mut out).unwrap();
    out[..n].to_vec()
}

/// Pushes every fragment of `frame` in order; the decoded frame if it completed and decoded
/// (a completed frame that does not decode is rejected, as a receiver does).
fn deliver<const S: usize>(
    rx: &mut Reassembler<S, MAX>,
    frame: &[u8],
    sender: u16,
    id: u16,
) -> Option<Message<N>> {
    let mut got = None;
    for i in 0..fragment_count(frame.len(), MTU).unwrap() {
        got = complete(rx, &frag(frame, sender, id, i)).or(got);
    }
    got
}

/// One push; on a completed frame, its decoding, rejecting it if it does not decode.
fn complete<const S: usize>(rx: &mut Reassembler<S, MAX>, f: &[u8]) -> Option<Message<N>> {
    let frame = rx.push(f).ok().flatten()?.to_vec();
    match decode::<N>(&frame) {
        Ok(m) => Some(m),
        Err(_) => {
            assert!(rx.reject());
            None
        }
    }
}

#[test]
fn a_spoofed_single_fragment_frame_does_not_silence_the_genuine_one() {
    let genuine = frame(3, 2);
    assert_eq!(fragment_count(genuine.len(), MTU), Ok(1));
    // Same sender, next message id, same length, garbage bytes (with a valid fragment CRC).
    let garbage = vec![0x55u8; genuine.len()];
    let mut rx = Reassembler::<4, MAX>::new();
    assert_eq!(complete(&mut rx, &frag(&garbage, 3, 0, 0)), None);
    let got = deliver(&mut rx, &genuine, 3, 0).expect("the genuine frame is heard");
    assert_eq!(got.header.sender, 3);
    assert_eq!(rx.duplicates(), 0);
}

#[test]
fn other_bytes_at_a_held_index_are_a_conflict_not_a_duplicate() {
    let genuine = frame(5, 20);
    let count = fragment_count(genuine.len(), MTU).unwrap();
    assert!(count >= 3);
    let mut garbage = genuine.clone();
    garbage.iter_mut().for_each(|b| *b ^= 0xA5);
    let mut rx = Reassembler::<4, MAX>::new();
    // The spoofed first fragment arrives first and is kept; the genuine one is refused as a
    // conflict, counted, and the frame (spoof and genuine mixed) fails its CRC-32.
    assert_eq!(rx.push(&frag(&garbage, 5, 9, 0)), Ok(None));
    assert_eq!(
        rx.push(&frag(&genuine, 5, 9, 0)),
        Err(FragmentError::Conflict)
    );
    assert_eq!((rx.conflicts(), rx.duplicates()), (1, 0));
    let mut done = None;
    for i in 1..count {
        done = complete(&mut rx, &frag(&genuine, 5, 9, i)).or(done);
    }
    assert_eq!(done, None, "the mixed frame is refused");
    // Rejected, the slot is free: the frame sent again under the same id completes.
    assert_eq!(rx.in_flight(), 0);
    assert!(deliver(&mut rx, &genuine, 5, 9).is_some());
    // A true duplicate is still a duplicate.
    assert_eq!(rx.push(&frag(&genuine, 5, 9, 1)), Ok(None));
    assert_eq!(rx.duplicates(), 1);
}

#[test]
fn spoofed_first_fragments_do_not_evict_frames_that_are_arriving() {
    const SLOTS: usize = 64;
    let genuine: Vec<Vec<u8>> = (0..8).map(|s| frame(s, 20)).collect();
    let count = fragment_count(genuine[0].len(), MTU).unwrap();
    let mut rx = Reassembler::<SLOTS, MAX>::new();
    // Eight genuine frames, all but their last fragment received.
    for (s, f) in genuine.iter().enumerate() {
        for i in 0..count - 1 {
            assert_eq!(rx.push(&frag(f, s as u16, 0, i)), Ok(None));
        }
    }
    // A burst of spoofed first fragments, one per slot and more, under fresh ids.
    let garbage = vec![0x33u8; genuine[0].len()];
    for k in 0..2 * SLOTS as u16 {
        assert_eq!(rx.push(&frag(&garbage, 100 + k, k, 0)), Ok(None));
    }
    assert!(rx.evictions() > 0);
    // Every genuine frame still completes.
    for (s, f) in genuine.iter().enumerate() {
        let last = frag(f, s as u16, 0, count - 1);
        let got = rx.push(&last).unwrap().map(|b| decode::<N>(b).unwrap());
        assert_eq!(got.map(|m| m.header.sender), Some(s as u16), "sender {s}");
    }
}

#[test]
fn a_frame_that_stopped_arriving_goes_stale_and_is_evicted_first() {
    const SLOTS: usize = 4;
    let stale = Reassembler::<SLOTS, MAX>::STALE as usize;
    let f = frame(1, 20);
    let count = fragment_count(f.len(), MTU).unwrap();
    let mut rx = Reassembler::<SLOTS, MAX>::new();
    // Sender 1's frame loses its last fragment: all others received.
    for i in 0..count - 1 {
        assert_eq!(rx.push(&frag(&f, 1, 0, i)), Ok(None));
    }
    // Three more frames stay in flight, each fed a fragment at a time: the reassembler then
    // accepts many fragments while frame 1 hears nothing.
    let others: Vec<Vec<u8>> = (2..5).map(|s| frame(s, 60)).collect();
    let mut fed = 0;
    'feed: for i in 0..fragment_count(others[0].len(), MTU).unwrap() - 1 {
        for (k, o) in others.iter().enumerate() {
            assert_eq!(rx.push(&frag(o, 2 + k as u16, 0, i)), Ok(None));
            fed += 1;
            if fed >= stale {
                break 'feed;
            }
        }
    }
    assert!(fed >= stale, "the test feeds enough to make frame 1 stale");
    // A new frame evicts frame 1 (idle longest), although it has the most fragments.
    assert_eq!(
        rx.push(&frag(&frame(9, 2), 9, 0, 0)).map(|d| d.is_some()),
        Ok(true)
    );
    assert_eq!(rx.evictions(), 1);
    assert_eq!(
        rx.push(&frag(&f, 1, 0, count - 1)),
        Ok(None),
        "frame 1 restarted"
    );
}
