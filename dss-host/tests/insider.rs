//! The insider attacker (it holds the swarm key and seals its frames as the agents do), one
//! test per kind, on the quick formation with the MAC on: the run completes without a panic or
//! a stall, every counter adds up, its frames all pass the MAC, and what the defences promise
//! holds: no collision; impersonating states refused as implausible; the guard flood leaves
//! the genuine senders heard; a neighbour pushed out by fake ones still kept clear of. The
//! figures are printed (`-- --nocapture`) and in docs/reliability.md, "What an insider can
//! still do".

use dss_host::faults::{insider_name, run_row, FaultRow, INSIDERS};
use dss_host::radio::{Insider, RadioConfig};
use dss_host::scenario::{Mode, Scenario};
use dss_host::swarm::RunOptions;
use std::path::Path;

/// Ticks of each run: long enough for the formation to move and the attacks to repeat.
const TICKS: u32 = 40;

fn formation() -> Scenario {
    Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../scenarios")
            .join("quick-formation-8.toml"),
    )
    .unwrap()
}

/// The run with `insider` (or none) on the MAC-on radio of the campaign.
fn run_with(insider: Option<Insider>) -> FaultRow {
    let scn = formation();
    let radio = RadioConfig {
        auth: true,
        insider,
        ..scn.radio
    };
    let fault = dss_host::faults::Fault {
        name: insider.map_or("MAC on".into(), |i| insider_name(&i)),
        radio,
        agent_faults: Vec::new(),
    };
    let options = RunOptions::of(&scn, Mode::Distributed, 1);
    run_row(&scn, &options, Some(TICKS), fault, &[])
}

/// Smallest distance between two agents over the run, in metres.
fn min_separation(row: &FaultRow) -> f64 {
    let t = &row.result.trajectories;
    let mut best = f64::INFINITY;
    for a in 0..t.len() {
        for b in a + 1..t.len() {
            for (p, q) in t[a].iter().zip(&t[b]) {
                let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
                best = best.min(d);
            }
        }
    }
    best
}

/// The checks every insider run must pass; returns the row for the kind's own.
fn checked(insider: Insider) -> FaultRow {
    let row = run_with(Some(insider));
    let (c, i) = (&row.result.radio, row.inbox());
    eprintln!(
        "{}: completion {:.1} %, min separation {:.3} m, injected {}, {:?}",
        row.fault.name,
        row.result.completion_percent,
        min_separation(&row),
        c.injected_forged,
        i
    );
    assert!(row.problems().is_empty(), "{:?}", row.problems());
    assert!(row
        .result
        .trajectories
        .iter()
        .all(|t| t.len() == TICKS as usize + 1));
    // Every injected message reached every agent, and every message handed to an agent is
    // counted once.
    let agents = row.result.agents as u64;
    assert!(c.injected_forged > 0);
    assert_eq!(c.injected_delivered, c.injected_forged * agents);
    let counted = i.accepted
        + i.not_for_me
        + i.stale
        + i.rejected_auth
        + i.rejected_replay
        + i.rejected_duplicate
        + i.guard_full
        + i.rejected_crc
        + i.rejected_malformed
        + i.rejected_inbox;
    assert_eq!(counted, c.messages_delivered + c.injected_delivered);
    // Sealed with the swarm key: nothing refused for its MAC.
    assert_eq!(i.rejected_auth, 0);
    assert_eq!(row.result.inter_agent_collisions, 0);
    assert_eq!(row.result.obstacle_collisions, 0);
    row
}

#[test]
fn impersonation_states_are_refused_as_implausible() {
    let row = checked(INSIDERS[0]);
    let (c, i) = (&row.result.radio, row.inbox());
    // Each impersonation reaches its real sender, which refuses its own id: one refusal per
    // message. Beyond those, the states that put a sender 1 m from where it was heard are
    // refused by the plausibility check.
    assert!(
        i.rejected_inbox > c.injected_forged,
        "{} refused by the inbox, {} injected",
        i.rejected_inbox,
        c.injected_forged
    );
}

#[test]
fn a_guard_flood_does_not_shut_out_the_genuine_senders() {
    let row = checked(INSIDERS[1]);
    let i = row.inbox();
    // 160 fake ids, all 1.9 m from one victim: within its neighbour radius, so they concern
    // it and fill its 128-sender guard. A full guard gives up its farthest sender for a
    // nearer one and never the reverse: the fakes take room only from each other and from
    // genuine senders farther than 1.9 m; the rest is refused as `GuardFull`.
    let refused: Vec<u64> = row
        .result
        .per_agent
        .iter()
        .map(|a| a.heard.as_ref().expect("distributed").guard_full_by_others)
        .collect();
    eprintln!("genuine messages refused by a full guard, per agent: {refused:?}");
    assert!(
        i.guard_full > 0,
        "the flood fills the victim's guard: {i:?}"
    );
    assert!(
        refused.iter().all(|&r| r == 0),
        "a genuine sender refused for a fake one: {refused:?}"
    );
    assert_eq!(i.rejected_replay + i.rejected_duplicate, 0, "{i:?}");
}

#[test]
fn fake_neighbours_do_not_cause_collisions() {
    let row = checked(INSIDERS[2]);
    assert!(min_separation(&row) > 0.2);
}

#[test]
fn a_sequence_lockout_is_counted_as_replays() {
    let row = checked(INSIDERS[3]);
    let clean = run_with(None);
    // The genuine frames after the lockout frame are older than the moved window.
    assert!(row.inbox().rejected_replay > 0);
    assert!(row.inbox().accepted < clean.inbox().accepted);
}
