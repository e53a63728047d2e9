//! The seed corpus of the fuzz targets (`fuzz/`, cargo-fuzz): `fuzz/corpus/<target>/seed-*`.
//!
//! The test checks that the checked-in seeds are the ones generated here (the message seeds
//! byte for byte; every shipped scenario has a seed that still parses). To write them again
//! after a wire-format or scenario change:
//!
//! ```sh
//! DSS_WRITE_FUZZ_SEEDS=1 cargo test -p dss-tests --test fuzz_seeds
//! ```
//!
//! Each target's input format is documented at the top of its `fuzz/fuzz_targets/<target>.rs`;
//! the seeds below spell those formats.

use dss_core::msg::{
    decode, encode, encode_cobs, fragment, fragment_count, max_encoded_cobs_len, max_encoded_len,
    Body, Header, Message, Values,
};
use dss_host::scenario::{Scenario, QUICK_DEFAULT};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Capacity used to build the seed messages (the targets decode with 16 or 64).
const N: usize = 16;
/// The agent_receive target's horizon, state and control sizes.
const H: usize = 4;
const NX: usize = 3;
const NU: usize = 2;
const MTU: usize = 32;

type Seeds = BTreeMap<String, Vec<u8>>;

fn ramp(n: usize, scale: f32) -> Vec<f32> {
    (0..n)
        .map(|i| scale * (i as f32 - n as f32 / 3.0))
        .collect()
}

fn values(v: &[f32], quantised: bool) -> Values<N> {
    if quantised {
        Values::quantised(v).unwrap()
    } else {
        Values::plain(v).unwrap()
    }
}

/// One message of each type, from agent 1 to agent 0 at tick 0, sized for the agent_receive
/// target (H = 4 unicycle steps).
fn messages() -> Vec<(String, Message<N>)> {
    let mut out = Vec::new();
    for q in [false, true] {
        let enc = if q { "quantised" } else { "plain" };
        let header = Header::new(1, 0, 0, 7);
        out.push((
            format!("state-{enc}"),
            Message {
                header,
                body: Body::State {
                    state: values(&[0.5, 0.25, 3.0], q),
                },
            },
        ));
        out.push((
            format!("copy-{enc}"),
            Message {
                header,
                body: Body::Copy {
                    subject: 0,
                    x0: values(&[-0.5, 0.0, 0.0], q),
                    controls: values(&ramp(H * NU, 0.3), q),
                },
            },
        ));
        out.push((
            format!("global-{enc}"),
            Message {
                header,
                body: Body::Global {
                    states: values(&ramp(H * NX, 0.1), q),
                    controls: values(&ramp(H * NU, 0.2), q),
                },
            },
        ));
    }
    out
}

fn frame(msg: &Message<N>) -> Vec<u8> {
    let mut buf = [0u8; max_encoded_len(N)];
    let n = encode(msg, &mut buf).unwrap();
    buf[..n].to_vec()
}

fn cobs(msg: &Message<N>) -> Vec<u8> {
    let mut buf = [0u8; max_encoded_cobs_len(N)];
    let n = encode_cobs(msg, &mut buf).unwrap();
    buf[..n].to_vec()
}

fn fragments(frame: &[u8], sender: u16, id: u16) -> Vec<Vec<u8>> {
    let count = fragment_count(frame.len(), MTU).unwrap();
    (0..count)
        .map(|i| {
            let mut out = [0u8; MTU];
            let n = fragment(frame, sender, id, MTU, i, &mut out).unwrap();
            out[..n].to_vec()
        })
        .collect()
}

fn frame_decode() -> Seeds {
    let mut s = Seeds::new();
    let mut stream = Vec::new();
    for (name, msg) in messages() {
        s.insert(format!("seed-frame-{name}"), frame(&msg));
        let c = cobs(&msg);
        s.insert(format!("seed-cobs-{name}"), c.clone());
        stream.extend_from_slice(&c);
        // Noise between frames: an empty frame and a bad COBS block.
        stream.extend_from_slice(&[0, 0x05, 0x01, 0]);
    }
    s.insert("seed-cobs-stream".into(), stream);
    // Runs longer than the target's accumulator (max_encoded_cobs_len(64)): one delimited, then
    // a frame, then one left open (reported as it overflows, before any delimiter).
    let long = vec![0x85u8; max_encoded_cobs_len(64) + 1];
    let mut overlong = long.clone();
    overlong.push(0);
    overlong.extend_from_slice(&cobs(&messages()[0].1));
    overlong.extend_from_slice(&long);
    s.insert("seed-cobs-overlong".into(), overlong);
    s
}

fn fragment_reassembly() -> Seeds {
    let mut s = Seeds::new();
    let msgs = messages();
    for (i, (name, msg)) in msgs.iter().enumerate() {
        let f = frame(msg);
        // Raw: `[0] ([len] [fragment])*`, last fragment first.
        let mut raw = vec![0u8];
        for frag in fragments(&f, 1, i as u16).iter().rev() {
            raw.push(frag.len() as u8);
            raw.extend_from_slice(frag);
        }
        s.insert(format!("seed-raw-{name}"), raw);
        // Round trip: `[1] [mtu - 9] [seed: 8] [flags] [frame]`, two senders, duplicates.
        let mut rt = vec![1u8, (MTU - 9) as u8];
        rt.extend_from_slice(&(i as u64 + 1).to_le_bytes());
        rt.push(3);
        rt.extend_from_slice(&f);
        s.insert(format!("seed-roundtrip-{name}"), rt);
    }
    // Two messages of two senders, interleaved.
    let a = fragments(&frame(&msgs[2].1), 1, 9);
    let b = fragments(&frame(&msgs[5].1), 2, 9);
    let mut raw = vec![0u8];
    for k in 0..a.len().max(b.len()) {
        for frag in [a.get(k), b.get(k)].into_iter().flatten() {
            raw.push(frag.len() as u8);
            raw.extend_from_slice(frag);
        }
    }
    s.insert("seed-raw-interleaved".into(), raw);
    s
}

/// The agent_receive records (see fuzz/fuzz_targets/agent_receive.rs).
mod rec {
    pub fn begin(out: &mut Vec<u8>, delta: u8, states: [[i8; 3]; 3]) {
        out.extend_from_slice(&[0, delta]);
        out.extend(states.iter().flatten().map(|v| *v as u8));
    }
    pub fn op(out: &mut Vec<u8>, kind: u8, agent: u8, flag: bool) {
        out.push(kind | (flag as u8) << 3 | agent << 4);
    }
    pub fn frame(out: &mut Vec<u8>, agent: u8, frame: &[u8]) {
        op(out, 5, agent, false);
        out.extend_from_slice(&(frame.len() as u16).to_le_bytes());
        out.extend_from_slice(frame);
    }
}

fn agent_receive() -> Seeds {
    let mut s = Seeds::new();
    // Two ADMM ticks of the three agents with two rounds each, plain then quantised messages.
    // States are eighths: agent 0 at (-0.5, 0), agent 1 at (0.5, 0.25) heading 3, agent 2 at
    // (0, -0.5).
    let mut admm = Vec::new();
    for (tick, quantised) in [(0u8, false), (1, true)] {
        let step = tick as i8;
        rec::begin(
            &mut admm,
            tick.min(1),
            [[-4 + step, 0, 0], [4 - step, 2, 24], [0, -4 + step, 8]],
        );
        for k in 0..3 {
            rec::op(&mut admm, 7, k, quantised);
            admm.push(0);
        }
        for k in 0..3 {
            rec::op(&mut admm, 1, k, false);
        }
        for round in 0..2u8 {
            for k in 0..3 {
                rec::op(&mut admm, 2, k, false);
                admm.push(round);
            }
            for (kind, t) in [(7, Some(1)), (3, None), (7, Some(2)), (4, None)] {
                for k in 0..3 {
                    rec::op(&mut admm, kind, k, quantised);
                    if let Some(t) = t {
                        admm.push(t);
                    }
                }
            }
        }
    }
    s.insert("seed-admm-ticks".into(), admm);
    // Frames of every message type from agent 1 to agent 0, between agent 0's phases.
    let msgs = messages();
    for q in 0..2 {
        let [state, copy, global] = [0, 1, 2].map(|i| frame(&msgs[3 * q + i].1));
        let mut r = Vec::new();
        rec::begin(&mut r, 0, [[-4, 0, 0], [4, 2, 24], [0, -4, 8]]);
        rec::frame(&mut r, 0, &state);
        rec::op(&mut r, 1, 0, false);
        rec::op(&mut r, 2, 0, false);
        r.push(0);
        rec::frame(&mut r, 0, &copy);
        rec::op(&mut r, 3, 0, false);
        rec::frame(&mut r, 0, &global);
        rec::op(&mut r, 4, 0, false);
        let enc = if q == 0 { "plain" } else { "quantised" };
        s.insert(format!("seed-frames-{enc}"), r);
    }
    // Messages built field by field (kind 6): a state, a copy with a NaN, a global of the
    // wrong length with a zero scale.
    let mut b = Vec::new();
    rec::begin(&mut b, 0, [[-4, 0, 0], [4, 2, 24], [0, -4, 8]]);
    let f = |v: f32| v.to_le_bytes();
    rec::op(&mut b, 6, 0, false);
    b.extend_from_slice(&[1, 1, 0, 0, 3, 0]);
    [0.5f32, 0.25, 3.0].iter().for_each(|v| b.extend(f(*v)));
    rec::op(&mut b, 1, 0, false);
    rec::op(&mut b, 6, 0, false);
    b.extend_from_slice(&[1, 1, 1, 0, 3, 0]);
    [0.5f32, f32::NAN, 0.0].iter().for_each(|v| b.extend(f(*v)));
    b.extend_from_slice(&[8, 0]);
    (0..8).for_each(|i| b.extend(f(i as f32 * 0.1)));
    rec::op(&mut b, 6, 0, false);
    b.extend_from_slice(&[1, 1, 2, 0, 11, 1]);
    b.extend(f(0.0));
    (0..11i16).for_each(|i| b.extend(i.to_le_bytes()));
    b.extend_from_slice(&[8, 1]);
    b.extend(f(1e-3));
    (0..8i16).for_each(|i| b.extend((i * 100).to_le_bytes()));
    s.insert("seed-built".into(), b);
    // Two copies of agent 0 near f32::MAX (finite, so valid on the wire), then agent 0's global
    // update and global message: the plain mean of the copies overflows to inf, so the agent
    // must fall back to its scaled mean.
    let mut h = Vec::new();
    rec::begin(&mut h, 0, [[-4, 0, 0], [4, 2, 24], [0, -4, 8]]);
    for sender in [1u8, 3] {
        rec::op(&mut h, 6, 0, false);
        h.extend_from_slice(&[sender, 1, 1, 0, 3, 0]);
        [2e38f32, 0.0, 0.0].iter().for_each(|v| h.extend(f(*v)));
        h.extend_from_slice(&[8, 0]);
        (0..8).for_each(|_| h.extend(f(0.0)));
    }
    rec::op(&mut h, 3, 0, false);
    rec::op(&mut h, 7, 0, false);
    h.push(2);
    s.insert("seed-huge-copies".into(), h);
    s
}

fn scenarios_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
}

fn shipped_scenarios() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(scenarios_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

fn scenario_parse() -> Seeds {
    let mut s = Seeds::new();
    for p in shipped_scenarios() {
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        s.insert(format!("seed-{name}"), std::fs::read(&p).unwrap());
    }
    for (name, from, to) in [
        ("unknown-key", "ticks = ", "tics = "),
        ("wrong-type", "samples = 256", "samples = \"many\""),
        ("negative", "samples = 256", "samples = -3"),
        ("nan", "dt = 0.02", "dt = nan"),
        ("syntax", "[search]", "[search"),
    ] {
        assert!(QUICK_DEFAULT.contains(from), "{from}");
        s.insert(
            format!("seed-bad-{name}.toml"),
            QUICK_DEFAULT.replacen(from, to, 1).into_bytes(),
        );
    }
    s
}

fn corpus(target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../fuzz/corpus")
        .join(target)
}

fn on_disk(target: &str) -> Seeds {
    let mut s = Seeds::new();
    if let Ok(dir) = std::fs::read_dir(corpus(target)) {
        for e in dir {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            if name.starts_with("seed-") {
                s.insert(name, std::fs::read(&p).unwrap());
            }
        }
    }
    s
}

fn write(target: &str, seeds: &Seeds) {
    let dir = corpus(target);
    std::fs::create_dir_all(&dir).unwrap();
    for name in on_disk(target).keys() {
        std::fs::remove_file(dir.join(name)).unwrap();
    }
    for (name, bytes) in seeds {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
}

const FIX: &str = "DSS_WRITE_FUZZ_SEEDS=1 cargo test -p dss-tests --test fuzz_seeds";

#[test]
fn the_seed_messages_are_valid_frames() {
    for (name, msg) in messages() {
        assert_eq!(decode::<N>(&frame(&msg)).as_ref(), Ok(&msg), "{name}");
    }
}

#[test]
fn fuzz_seed_corpus_is_current() {
    let writing = std::env::var_os("DSS_WRITE_FUZZ_SEEDS").is_some();
    for (target, seeds) in [
        ("frame_decode", frame_decode()),
        ("fragment_reassembly", fragment_reassembly()),
        ("agent_receive", agent_receive()),
    ] {
        if writing {
            write(target, &seeds);
        }
        let disk = on_disk(target);
        assert!(
            disk == seeds,
            "fuzz/corpus/{target}: seeds differ from the generated ones ({:?} on disk, {:?} \
             generated); run `{FIX}`",
            disk.keys().collect::<Vec<_>>(),
            seeds.keys().collect::<Vec<_>>(),
        );
    }
    // Scenario seeds: every shipped scenario has one, and every seed parses or fails as meant
    // (a scenario edited since the seeds were written is still a good seed while it parses).
    let seeds = scenario_parse();
    if writing {
        write("scenario_parse", &seeds);
    }
    let disk = on_disk("scenario_parse");
    assert!(
        seeds.keys().all(|k| disk.contains_key(k)) && disk.keys().all(|k| seeds.contains_key(k)),
        "fuzz/corpus/scenario_parse: seed files differ from scenarios/*.toml; run `{FIX}`"
    );
    for (name, text) in &disk {
        let parsed = Scenario::parse(name, std::str::from_utf8(text).unwrap());
        assert_eq!(
            parsed.is_ok(),
            !name.starts_with("seed-bad-"),
            "fuzz/corpus/scenario_parse/{name}: {parsed:?}; run `{FIX}`"
        );
    }
}
