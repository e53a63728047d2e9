//! Bytes on the air of the ADMM messages of the three robots (H = 30), plain and quantised, and
//! the fragments they need on common radios. `cargo test -p dss-core --test msg_sizes --
//! --nocapture` prints the table.

use dss_core::msg::{
    fragment_count, max_cobs_len, wire_size, Body, Header, Message, Values, FRAGMENT_HEADER_LEN,
};

const N: usize = 360;
const H: usize = 30;
const MTUS: [usize; 3] = [32, 127, 251];

fn block(len: usize, quantised: bool) -> Values<N> {
    let v: Vec<f32> = (0..len).map(|i| (i as f32 * 0.37).sin() * 4.0).collect();
    if quantised {
        Values::quantised(&v).unwrap()
    } else {
        Values::plain(&v).unwrap()
    }
}

/// A typical header: sender 3, tick 1000, round 2, seq 77 (6 bytes; at most 17).
fn msg(body: Body<N>) -> Message<N> {
    Message {
        header: Header::new(3, 1000, 2, 77),
        body,
    }
}

/// (global, copy, state) sizes for a robot with `nx` states and `nu` controls.
fn sizes(nx: usize, nu: usize, q: bool) -> [usize; 3] {
    let global = msg(Body::Global {
        states: block(H * nx, q),
        controls: block(H * nu, q),
    });
    let copy = msg(Body::Copy {
        subject: 4,
        x0: block(nx, q),
        controls: block(H * nu, q),
    });
    let state = msg(Body::State {
        state: block(nx, q),
    });
    [wire_size(&global), wire_size(&copy), wire_size(&state)]
}

fn varint(n: usize) -> usize {
    if n < 128 {
        1
    } else if n < 16384 {
        2
    } else {
        3
    }
}

/// The closed form: header 6, body variant 1 (+1 for Copy's subject), per block
/// `1 + varint(len) + 4 len` (plain) or `5 + varint(len) + 2 len` (quantised), CRC 4.
fn formula(lens: &[usize], extra: usize, q: bool) -> usize {
    let blocks: usize = lens
        .iter()
        .map(|&l| {
            if q {
                5 + varint(l) + 2 * l
            } else {
                1 + varint(l) + 4 * l
            }
        })
        .sum();
    6 + 1 + extra + blocks + 4
}

#[test]
fn bytes_on_the_air() {
    let robots = [("unicycle", 3, 2), ("dubins", 4, 2), ("quadcopter", 12, 4)];
    println!(
        "{:<11} {:<7} {:<9} {:>6} {:>6} {:>7} {:>7} {:>7}",
        "robot", "message", "numbers", "plain", "quant", "@32 p/q", "@127", "@251"
    );
    for (name, nx, nu) in robots {
        let plain = sizes(nx, nu, false);
        let quant = sizes(nx, nu, true);
        let lens = [
            ("Global", vec![H * nx, H * nu], 0),
            ("Copy", vec![nx, H * nu], 1),
            ("State", vec![nx], 0),
        ];
        for (k, (kind, l, extra)) in lens.iter().enumerate() {
            assert_eq!(plain[k], formula(l, *extra, false), "{name} {kind}");
            assert_eq!(quant[k], formula(l, *extra, true), "{name} {kind}");
            let frags: Vec<String> = MTUS
                .iter()
                .map(|&m| {
                    format!(
                        "{}/{}",
                        fragment_count(plain[k], m).unwrap(),
                        fragment_count(quant[k], m).unwrap()
                    )
                })
                .collect();
            let numbers = l
                .iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join("+");
            println!(
                "{:<11} {:<7} {:<9} {:>6} {:>6} {:>7} {:>7} {:>7}",
                name, kind, numbers, plain[k], quant[k], frags[0], frags[1], frags[2]
            );
        }
    }
    // The unicycle's consensus plan, fixed here so that a size regression shows.
    assert_eq!(sizes(3, 2, false), [615, 268, 25]);
    assert_eq!(sizes(3, 2, true), [323, 150, 23]);
    // Fragment overhead: 10 bytes per fragment (8 of header, 2 of CRC-16), even split.
    assert_eq!(FRAGMENT_HEADER_LEN, 10);
    assert_eq!(
        fragment_count(615, 32),
        Ok(615usize.div_ceil(32 - FRAGMENT_HEADER_LEN))
    );
    // COBS adds at most 1 byte per 254 plus 1, and the 0x00 delimiter.
    assert_eq!(max_cobs_len(615) + 1, 615 + 2 + 2);
}
