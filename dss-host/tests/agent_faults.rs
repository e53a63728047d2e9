//! Agent faults: a robot whose controller crashes mid-run, another that reboots and rejoins.

use dss_host::scenario::{FaultKind, Mode, Scenario, QUICK_DEFAULT};
use dss_host::swarm::{run, RunOptions};

/// The quick head-on swap (two lanes, two agents per lane) with faults appended. Agent 0 crashes
/// at tick 60, mid-lane and right in front of agent 1, which comes the other way in the same
/// lane; agent 2 reboots at tick 50 and is down for 25 ticks.
const FAULTS: &str = r#"
[[faults]]
agent = 0
kind = "crash"
tick = 60

[[faults]]
agent = 2
kind = "reboot"
tick = 50
down_ticks = 25
"#;

fn faulty() -> Scenario {
    Scenario::parse("quick-swap-4 + faults", &format!("{QUICK_DEFAULT}{FAULTS}")).unwrap()
}

#[test]
fn the_others_go_on_around_a_crashed_agent_and_a_rebooted_one_rejoins() {
    let scn = faulty();
    assert_eq!(scn.faults.len(), 2);
    assert_eq!(scn.faults[1].kind, FaultKind::Reboot);
    let options = RunOptions::of(&scn, Mode::Distributed, 1);
    let r = run(&scn, &options, &|_, _| {});
    assert_eq!(
        r.inter_agent_collisions, 0,
        "nobody collides (silent agent)"
    );
    assert_eq!(r.obstacle_collisions, 0);
    // The crashed agent stands where it stopped (tick 60 onwards), mid-lane.
    let crashed = &r.trajectories[0];
    let stop = crashed[60];
    assert!(
        crashed[60..].iter().all(|p| *p == stop),
        "crashed agent moved"
    );
    assert!(stop[0].abs() < 1.0, "it crashed mid-lane: {stop:?}");
    assert!(!r.per_agent[0].arrived);
    // The rebooted agent stood still while down (ticks 50-74) and while its fresh clock
    // listened for the swarm's tick (tick 75), ran again from tick 76, and reached its goal.
    let rebooted = &r.trajectories[2];
    assert!(rebooted[50..=76].iter().all(|p| *p == rebooted[50]));
    assert_ne!(
        rebooted[77], rebooted[76],
        "it moves again after the reboot"
    );
    let heard = |i: usize| r.per_agent[i].heard.clone().expect("distributed");
    assert_eq!(heard(2).rejoined_at, vec![76], "its clock adopted tick 75");
    // The others hear it again: its messages were accepted long after it rejoined (a clock
    // left at 0 after the reboot would be stale to everyone, and nobody would accept it).
    let last = heard(2).last_accepted_tick.expect("heard");
    assert!(last >= 76 + 30, "last accepted at tick {last}");
    // Nobody accepts a crashed agent's messages after its crash.
    assert!(heard(0).last_accepted_tick.is_some_and(|t| t < 60));
    for i in [1, 3] {
        assert!(heard(i).rejoined_at.is_empty());
        assert!(heard(i).accepted_by_others > heard(0).accepted_by_others);
    }
    let inbox = r.inbox.as_ref().expect("distributed");
    assert!(inbox.listened > 0, "the rebooted agent listened: {inbox:?}");
    assert!(
        inbox.while_down > 0,
        "frames reached the down agents: {inbox:?}"
    );
    for i in 1..4 {
        assert!(
            r.per_agent[i].arrived,
            "agent {i} ends {:.3} m from its goal",
            r.per_agent[i].final_error
        );
    }
    assert_eq!(r.faults, scn.faults, "the faults are in results.json");
}

#[test]
fn bad_fault_entries_are_refused_with_the_key_and_line() {
    let cases = [
        ("[[faults]]\nagent = 4\nkind = \"crash\"\ntick = 1\n", "faults[0].agent"),
        ("[[faults]]\nagent = 0\nkind = \"reboot\"\ntick = 1\n", "faults[0].down_ticks"),
        ("[[faults]]\nagent = 0\nkind = \"crash\"\ntick = 1\ndown_ticks = 3\n", "faults[0].down_ticks"),
        ("[[faults]]\nagent = 0\nkind = \"crash\"\ntick = 300\n", "faults[0].tick"),
        ("[[faults]]\nagent = 0\nkind = \"melt\"\ntick = 1\n", "faults[0].kind"),
        (
            "[[faults]]\nagent = 0\nkind = \"crash\"\ntick = 1\n[[faults]]\nagent = 0\nkind = \"crash\"\ntick = 2\n",
            "faults[1].agent",
        ),
    ];
    let base_lines = QUICK_DEFAULT.lines().count();
    for (extra, key) in cases {
        let err = Scenario::parse("f.toml", &format!("{QUICK_DEFAULT}\n{extra}")).unwrap_err();
        assert_eq!(err.key, key, "{extra}: {err}");
        let line = err.line.expect("a line");
        assert!(
            line > base_lines,
            "{extra}: line {line} points into the fault entry"
        );
    }
}
