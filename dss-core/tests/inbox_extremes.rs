//! Received numbers at the edge of `f32`: finite, so valid on the wire, but large enough to
//! overflow the agent's arithmetic. Found with the `agent_receive` fuzz target (`fuzz/`, seed
//! `seed-huge-copies`): two copies near `f32::MAX` made the global's mean infinite, and the
//! agent's next global message could not be encoded. By default such copies are refused as
//! implausible (`AgentConfig::max_deviation`, `tests/poisoned_consensus.rs`); these tests switch
//! that check off to reach the overflow fallback behind it.

mod common;

use common::unicycle_cost;
use dss_core::msg::{decode, encode, max_encoded_len};
use dss_core::{Agent, AgentConfig, Encoding, SsConfig, Unicycle};

const H: usize = 5;
const N: usize = 16;
type Small = Agent<f32, Unicycle, 3, 2, 0, 4, H, 8>;

fn agent(id: u16) -> Small {
    let ss = SsConfig::new(8, H, 1, [0.8, 0.8]);
    let mut cost = unicycle_cost([1.0, 0.0]);
    cost.agent_radius = 0.1;
    let config = AgentConfig {
        seed: 1,
        max_deviation: f32::MAX,
        ..AgentConfig::new(id, ss, 0.02)
    };
    Small::new(Unicycle, cost, config).unwrap()
}

#[test]
fn copies_near_f32_max_give_a_finite_global_that_encodes() {
    let mut a = agent(0);
    a.begin_tick(0, &[0.0, 0.0, 0.0]).unwrap();
    let rest = [[0.0f32; 2]; H];
    for holder in [1, 2] {
        a.hear_copy(holder, &[2e38, 0.0, 0.0], &rest).unwrap();
    }
    let (global, copies) = a.global_update();
    assert_eq!(copies, 2, "both copies enter the mean");
    assert!(global.x.iter().flatten().all(|v| v.is_finite()));
    // The mean of 0, 2e38 and 2e38 (plus the step of each roll-out).
    let x = global.x[0][0] as f64;
    assert!((x / (4e38 / 3.0) - 1.0).abs() < 1e-6, "{x}");
    let msg = a.global_message::<N>(Encoding::Plain).unwrap();
    let mut buf = [0u8; max_encoded_len(N)];
    let n = encode(&msg, &mut buf).expect("the global encodes");
    assert_eq!(decode::<N>(&buf[..n]).unwrap(), msg);
    // The rest of the round runs and the plan stays finite.
    a.select_neighbours();
    a.local_update(0).unwrap();
    let _ = a.dual_update();
    assert!(a.plan().iter().flatten().all(|u| u.is_finite()));
}

#[test]
fn ordinary_copies_keep_the_plain_mean() {
    // The overflow fallback changes nothing for copies whose sum is finite.
    let mut a = agent(0);
    a.begin_tick(0, &[0.0, 0.0, 0.0]).unwrap();
    let u = [[0.5f32, 0.1]; H];
    a.hear_copy(1, &[0.1, 0.0, 0.0], &u).unwrap();
    a.hear_copy(2, &[0.3, 0.0, 0.0], &u).unwrap();
    let own = a.own_trajectory();
    let (global, _) = a.global_update();
    let c1 = dss_core::Trajectory::<f32, 3, 2, H>::rollout(&Unicycle, 0.02, &[0.1, 0.0, 0.0], &u);
    let c2 = dss_core::Trajectory::<f32, 3, 2, H>::rollout(&Unicycle, 0.02, &[0.3, 0.0, 0.0], &u);
    let third = 1.0f32 / 3.0;
    for t in 0..H {
        for k in 0..3 {
            let want = (own.x[t][k] + c1.x[t][k] + c2.x[t][k]) * third;
            assert_eq!(global.x[t][k].to_bits(), want.to_bits(), "x[{t}][{k}]");
        }
    }
}
