//! A crowd of distant senders must not make a robot deaf to the ones near it: 128 idle agents
//! parked 30 m away and a head-on pair behind them in agent-id order. Every receiver's replay
//! guard holds 128 senders and the radio range is unlimited, so the parked agents' frames
//! reach the pair first in every phase. Were they all given room, they would fill the pair's
//! guards and the pair's frames would be refused (`guard_full`): over 150 ticks that was 83,200
//! refusals and a collision (minimum separation 0.036 m). The test runs 20 ticks, where the
//! refusals start in the first.

use dss_host::scenario::{AgentSpec, Mode, PerOptimizer, Scenario};
use dss_host::swarm::{run, RunOptions, GUARD_SENDERS};

fn crowd_and_pair(ticks: u32) -> Scenario {
    let mut scn = Scenario::quick_default();
    scn.obstacles.clear();
    scn.ticks = ticks;
    scn.samples = 32;
    scn.admm_rounds = PerOptimizer::all(3);
    let parked = (0..GUARD_SENDERS).map(|k| {
        let p = vec![30.0 + (k % 16) as f64 * 0.5, (k / 16) as f64 * 0.5, 0.0];
        AgentSpec {
            start: p.clone(),
            goal: p,
        }
    });
    let pair = [
        ([-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        (
            [1.0, 0.0, std::f64::consts::PI],
            [-1.0, 0.0, std::f64::consts::PI],
        ),
    ]
    .map(|(start, goal)| AgentSpec {
        start: start.to_vec(),
        goal: goal.to_vec(),
    });
    scn.agents = parked.chain(pair).collect();
    scn
}

#[test]
fn a_parked_crowd_does_not_fill_the_guards_of_a_head_on_pair() {
    let scn = crowd_and_pair(20);
    assert!(
        scn.radio.range.is_infinite(),
        "every agent hears every other"
    );
    let options = RunOptions::of(&scn, Mode::Distributed, 1);
    let r = run(&scn, &options, &|_, _| {});
    let inbox = r.inbox.unwrap();
    assert_eq!(inbox.guard_full, 0, "{inbox:?}");
    assert_eq!(
        inbox.rejected_replay + inbox.rejected_duplicate,
        0,
        "{inbox:?}"
    );
}
