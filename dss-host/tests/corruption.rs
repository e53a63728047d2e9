//! Corruption beyond one flipped bit, at the radio: multi-bit and burst errors
//! (`radio.corruption_bits`, `radio.corruption_burst`) against the fragments' CRC-16 and the
//! frames' CRC-32 behind it, counted against the frames actually sent.

use dss_core::msg::{
    encode, fragment_count, max_encoded_len, Body, CheckedFrame, Header, Message, Values,
};
use dss_host::config::CorruptionMode;
use dss_host::radio::{Channel, RadioConfig, RadioCounters, Transport};
use dss_host::scenario::Scenario;
use std::collections::HashSet;

const MTU: usize = 251;
/// Fragments of each frame at [`MTU`].
const FRAGMENTS: usize = 1;

/// Frame `k` of the test: a state message of 40 values (postcard and CRC-32, one fragment at
/// MTU 251, so that a fragment the CRC-16 misses completes a frame), distinct for each `k`.
fn frame(k: u32) -> Vec<u8> {
    let values: Vec<f32> = (0..40).map(|i| (k as f32) * 0.37 + i as f32).collect();
    let msg = Message::<64> {
        header: Header::new(0, k, 0, k),
        body: Body::State {
            state: Values::plain(&values).unwrap(),
        },
    };
    let mut buf = [0u8; max_encoded_len(64)];
    let n = encode(&msg, &mut buf).unwrap();
    buf[..n].to_vec()
}

/// What became of the frames one agent sent another through a channel corrupting every
/// reception by `mode`.
struct Outcome {
    counters: RadioCounters,
    /// Delivered frames that failed their CRC-32 (caught behind a CRC-16 miss).
    caught: u64,
    /// Delivered frames that passed their CRC-32 but are not a frame that was sent.
    wrong: u64,
}

/// `sends` distinct frames ([`frame`]) from agent 0 to agent 1.
fn through(mode: CorruptionMode, sends: usize, seed: u64) -> Outcome {
    let config = RadioConfig {
        corruption: 1.0,
        corruption_mode: mode,
        mtu: MTU,
        ..RadioConfig::default()
    };
    let positions = [[0.0; 3]; 2];
    let mut channel = Channel::new(config, 2, seed);
    let mut sent = HashSet::new();
    let (mut caught, mut wrong) = (0, 0);
    for k in 0..sends {
        let frame = frame(k as u32);
        assert_eq!(fragment_count(frame.len(), MTU), Ok(FRAGMENTS));
        channel.send(0, &frame, &positions);
        sent.insert(frame);
        channel.end_phase();
        for f in channel.receive(1..2)[0].iter() {
            if CheckedFrame::check(f).is_err() {
                caught += 1;
            } else if !sent.contains(f) {
                wrong += 1;
            }
        }
    }
    Outcome {
        counters: channel.counters(),
        caught,
        wrong,
    }
}

#[test]
fn errors_the_crc16_always_detects_are_all_refused() {
    for mode in [
        CorruptionMode::Bits(1),
        CorruptionMode::Bits(2),
        CorruptionMode::Bits(3),
        CorruptionMode::Bits(7),
        CorruptionMode::Burst(2),
        CorruptionMode::Burst(16),
    ] {
        assert!(mode.always_detected());
        let o = through(mode, 5_000, 3);
        let c = o.counters;
        assert_eq!(c.corrupted, 5_000 * FRAGMENTS as u64, "{mode:?}");
        assert_eq!(c.rejected_corrupt, c.corrupted, "{mode:?}");
        assert_eq!(c.messages_delivered, 0, "{mode:?}");
        assert_eq!(o.caught + o.wrong, 0, "{mode:?}");
    }
}

#[test]
fn crc16_misses_of_long_bursts_and_even_errors_are_caught_by_the_frame_crc() {
    // About 2^-15 of these errors pass a CRC-16: 300,000 corrupted receptions each. Every
    // reception is corrupted, so a frame that completes carries an error the CRC-16 missed.
    for (mode, seed) in [(CorruptionMode::Burst(32), 1), (CorruptionMode::Bits(4), 2)] {
        assert!(!mode.always_detected());
        let o = through(mode, 300_000, seed);
        let c = o.counters;
        let missed = c.corrupted - c.rejected_corrupt;
        println!(
            "{mode:?}: {} corrupted, {missed} passed the CRC-16 ({:.1e}), {} frames completed, {} failed the CRC-32, {} delivered wrong",
            c.corrupted,
            missed as f64 / c.corrupted as f64,
            c.messages_delivered,
            o.caught,
            o.wrong
        );
        assert_eq!(c.corrupted, 300_000);
        assert!(missed > 0 && missed < 60, "{mode:?}: {missed} misses");
        assert!(
            c.messages_delivered > 0 && c.messages_delivered <= missed,
            "{c:?}"
        );
        assert_eq!(o.caught, c.messages_delivered, "{mode:?}");
        assert_eq!(o.wrong, 0, "{mode:?}");
    }
}

#[test]
fn the_corruption_keys_are_read_and_checked() {
    let with = |extra: &str| {
        let text = dss_host::scenario::QUICK_DEFAULT.replacen(
            "[bounds]",
            &format!("[radio]\ncorruption = 0.1\n{extra}\n\n[bounds]"),
            1,
        );
        Scenario::parse("corruption.toml", &text)
    };
    assert_eq!(
        with("").unwrap().radio.corruption_mode,
        CorruptionMode::SINGLE_BIT
    );
    assert_eq!(
        with("corruption_bits = 4").unwrap().radio.corruption_mode,
        CorruptionMode::Bits(4)
    );
    assert_eq!(
        with("corruption_burst = 24").unwrap().radio.corruption_mode,
        CorruptionMode::Burst(24)
    );
    let e = with("corruption_bits = 4\ncorruption_burst = 24").unwrap_err();
    assert_eq!(e.key, "radio.corruption_burst");
    assert!(e.to_string().contains("not both"), "{e}");
    let e = with("corruption_bits = 0").unwrap_err();
    assert_eq!(e.key, "radio.corruption_bits");
    let e = with("corruption_burst = 1").unwrap_err();
    assert_eq!(e.key, "radio.corruption_burst");
}
