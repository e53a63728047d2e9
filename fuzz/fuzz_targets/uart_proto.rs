//! The firmware's UART protocol (`firmware-proto`): a byte stream split into COBS frames by a
//! `CobsAccumulator`, each frame read as a `Command` (what the firmware decodes) and as a
//! `Reply` (what the host decodes).
//!
//! The first input byte sets the chunk size the stream is fed in (1..=64 bytes). Checked
//! besides "never panics": a value that decodes re-encodes into one delimited frame of at most
//! `MAX_FRAME` bytes, which decodes to a value that encodes to the same bytes; an
//! `Init` configures the firmware's `SwarmAgent` as the firmware does (`reset` with
//! `Init::cost()` and `Init::agent_config()`: a refusal is a `ConfigError`, never a panic), and
//! a `Tick` then begins a tick of it.
//!
//! Seeds: `corpus/uart_proto/seed-*` (every command and reply, stuffed and delimited).

#![no_main]

use dss_core::msg::{CobsAccumulator, CobsFeed};
use dss_core::Unicycle;
use firmware_proto::{decode, encode, Command, Reply, SwarmAgent, MAX_FRAME};
use libfuzzer_sys::fuzz_target;
use serde::Serialize;
use std::sync::Mutex;

/// The firmware keeps its agent in a `static` too (it is too large for a stack).
static AGENT: Mutex<SwarmAgent> = Mutex::new(SwarmAgent::unconfigured(Unicycle));

/// `value` encoded and split off a stream again: its un-stuffed frame, checked to be one
/// delimited frame of at most `MAX_FRAME` bytes.
fn reencode<T: Serialize>(value: &T) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(value, &mut buf).expect("a decoded value fits a frame");
    assert_eq!(buf[n - 1], 0, "delimited");
    let mut acc = CobsAccumulator::<MAX_FRAME>::new();
    let CobsFeed::Frame { frame, remaining } = acc.feed(&buf[..n]) else {
        panic!("one whole frame");
    };
    assert!(remaining.is_empty());
    frame.to_vec()
}

fn command(cmd: &Command) {
    let mut agent = AGENT.lock().unwrap();
    match cmd {
        Command::Init(init) => {
            let _ = agent.reset(init.cost(), init.agent_config());
        }
        Command::Tick { tick, state } => {
            let _ = agent.begin_tick(*tick, state);
        }
        _ => {}
    }
}

fn frame(bytes: &[u8]) {
    if let Ok(cmd) = decode::<Command>(bytes) {
        command(&cmd);
        let first = reencode(&cmd);
        let again: Command = decode(&first).expect("an encoded command decodes");
        assert_eq!(reencode(&again), first);
    }
    if let Ok(reply) = decode::<Reply>(bytes) {
        let first = reencode(&reply);
        let again: Reply = decode(&first).expect("an encoded reply decodes");
        assert_eq!(reencode(&again), first);
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&chunk, stream)) = data.split_first() else {
        return;
    };
    let chunk = 1 + chunk as usize % 64;
    let mut acc = CobsAccumulator::<MAX_FRAME>::new();
    for mut piece in stream.chunks(chunk) {
        while !piece.is_empty() {
            piece = match acc.feed(piece) {
                CobsFeed::Frame {
                    frame: f,
                    remaining,
                } => {
                    frame(&f.to_vec());
                    remaining
                }
                CobsFeed::Consumed => &[],
                CobsFeed::Error { remaining, .. } => remaining,
            };
        }
    }
});
