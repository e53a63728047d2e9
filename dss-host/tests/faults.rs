//! Radio fault campaign, shortened: the quick formation under every fault of `dss faults`, a
//! corruption sweep, forged and replayed frames against the MAC and the replay guard, and the
//! `dss faults` command. Full-length runs are the command's (docs/reliability.md, "Radio fault
//! campaign").

use dss_host::faults::{campaign, faults, run_row, FaultRow, ATTACK};
use dss_host::radio::{Attack, RadioConfig};
use dss_host::scenario::{Mode, PerOptimizer, Scenario};
use dss_host::swarm::{run, RunOptions};
use std::path::Path;
use std::process::Command;

fn scenario(name: &str) -> Scenario {
    Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../scenarios")
            .join(name),
    )
    .unwrap()
}

fn options(scn: &Scenario, seed: u64) -> RunOptions {
    RunOptions::of(scn, Mode::Distributed, seed)
}

/// The quick default, shortened: 12 ticks, 32 samples, 3 ADMM rounds.
fn short_quick_default() -> Scenario {
    let mut scn = Scenario::quick_default();
    scn.ticks = 12;
    scn.samples = 32;
    scn.admm_rounds = PerOptimizer::all(3);
    scn
}

fn row<'a>(rows: &'a [FaultRow], name: &str) -> &'a FaultRow {
    rows.iter()
        .find(|r| r.fault.name == name)
        .unwrap_or_else(|| panic!("no row {name}"))
}

#[test]
fn the_quick_formation_passes_every_check_of_the_campaign() {
    let scn = scenario("quick-formation-8.toml");
    let rows = campaign(&scn, &options(&scn, 1), Some(12), &|_| {});
    assert_eq!(rows.len(), faults(&scn.radio, 12, scn.agents.len()).len());
    for r in &rows {
        assert!(
            r.problems().is_empty(),
            "{}: {:?}",
            r.fault.name,
            r.problems()
        );
        assert_eq!(r.result.trajectories[0].len(), 13, "{}", r.fault.name);
    }
    let none = row(&rows, "none");
    assert_eq!(none.result.rejected_messages, 0);
    assert!(none.inbox().accepted > 0);
    // Duplicates are all dropped (by the reassembler, or the replay guard for a message that
    // slipped through) and change nothing.
    let dup = row(&rows, "duplication 20 %");
    let (c, i) = (&dup.result.radio, dup.inbox());
    assert!(c.duplicated > 0);
    assert_eq!(c.duplicate_fragments + i.rejected_duplicate, c.duplicated);
    assert_eq!(i.accepted, none.inbox().accepted);
    assert_eq!(dup.result.trajectories, none.result.trajectories);
    // The MAC costs bytes, not outcome.
    let mac = row(&rows, "MAC on");
    assert!(mac.result.radio.bytes_sent > none.result.radio.bytes_sent);
    assert_eq!(mac.result.trajectories, none.result.trajectories);
    // Corruption rows: every corrupted reception of an error the CRC-16 always detects is
    // refused, none reached an agent; the others are refused or caught by the frame CRC.
    let corrupting = rows.iter().filter(|r| r.fault.radio.corruption > 0.0);
    assert_eq!(corrupting.clone().count(), 7);
    for r in corrupting {
        let c = &r.result.radio;
        assert!(c.corrupted > 0, "{}", r.fault.name);
        if r.fault.radio.corruption_mode.always_detected() {
            assert_eq!(c.corrupted, c.rejected_corrupt, "{}", r.fault.name);
            assert_eq!(r.inbox().rejected_crc, 0, "{}", r.fault.name);
        } else {
            assert!(
                r.inbox().rejected_crc <= r.crc16_missed(),
                "{}",
                r.fault.name
            );
        }
    }
    // Replays alone, without the MAC: every one refused by the guard, the run unchanged.
    let replays = row(&rows, "MAC off, attacker: 4 replayed per phase");
    assert!(replays.result.radio.injected_replayed > 0);
    assert_eq!(replays.inbox().accepted, none.inbox().accepted);
    assert_eq!(replays.result.trajectories, none.result.trajectories);
    // The attacker under the MAC: every forged reception refused for its MAC, every replay
    // refused (the original was heard first: no loss), and the run is the run without it.
    let attacked = row(
        &rows,
        &format!(
            "MAC on, attacker: {} forged + {} replayed per phase",
            ATTACK.forged, ATTACK.replayed
        ),
    );
    let (c, i) = (&attacked.result.radio, attacked.inbox());
    let agents = attacked.result.agents as u64;
    assert!(c.injected_forged > 0 && c.injected_replayed > 0);
    assert_eq!(i.rejected_auth, c.injected_forged * agents);
    assert_eq!(
        i.rejected_replay + i.rejected_duplicate + i.stale + i.rejected_inbox,
        c.injected_replayed * agents,
        "{i:?}"
    );
    assert_eq!(i.accepted, mac.inbox().accepted);
    assert_eq!(attacked.result.trajectories, mac.result.trajectories);
    // The same attacker without the MAC gets forged plans in.
    let open = row(&rows, "MAC off, same attacker");
    assert_eq!(open.inbox().rejected_auth, 0);
    assert_ne!(open.inbox().accepted, none.inbox().accepted);
    assert!(open.inbox().rejected_replay > 0);
}

#[test]
fn corruption_sweep_every_corrupted_fragment_is_rejected_and_none_delivered() {
    let mut scn = short_quick_default();
    let mut checked = 0;
    for (k, corruption) in [0.01, 0.05, 0.2, 0.5].into_iter().enumerate() {
        for seed in 1..=2u64 {
            let bursty = (k + seed as usize).is_multiple_of(2);
            scn.radio = RadioConfig {
                loss: if bursty { 0.0 } else { 0.1 },
                burst: bursty.then(|| dss_host::faults::bursty(0.2)),
                duplication: 0.1,
                reorder: true,
                corruption,
                mtu: if seed == 1 { 32 } else { 127 },
                auth: !k.is_multiple_of(2),
                ..RadioConfig::default()
            };
            let r = run(&scn, &options(&scn, seed), &|_, _| {});
            let c = &r.radio;
            let i = r.inbox.unwrap();
            assert!(c.corrupted > 0 && c.lost > 0 && c.duplicated > 0, "{c:?}");
            assert_eq!(
                c.corrupted, c.rejected_corrupt,
                "{corruption} {seed}: {c:?}"
            );
            assert_eq!(i.rejected_crc + i.rejected_malformed, 0, "{i:?}");
            assert_eq!(i.rejected_auth, 0, "{i:?}");
            assert!(r.trajectories.iter().all(|t| t.len() == 13));
            checked += 1;
        }
    }
    assert_eq!(checked, 8);
}

#[test]
fn replays_of_any_age_and_forgeries_are_refused_through_loss_and_reordering() {
    // With loss a replay may be the first copy a receiver hears of a genuine frame: then it is
    // admitted (it is genuine and fresh) and counted nowhere else. Everything else is refused.
    let mut scn = short_quick_default();
    scn.radio = RadioConfig {
        loss: 0.2,
        reorder: true,
        mtu: 64,
        auth: true,
        attack: Some(Attack {
            forged: 3,
            replayed: 6,
        }),
        ..RadioConfig::default()
    };
    let r = run(&scn, &options(&scn, 5), &|_, _| {});
    let (c, i) = (&r.radio, r.inbox.unwrap());
    let agents = r.agents as u64;
    assert_eq!(i.rejected_auth, c.injected_forged * agents);
    let refused = i.rejected_replay + i.rejected_duplicate + i.stale + i.rejected_inbox;
    assert!(refused <= c.injected_replayed * agents);
    assert!(
        refused >= c.injected_replayed * agents * 9 / 10,
        "{i:?} {c:?}"
    );
    assert_eq!(i.rejected_crc + i.rejected_malformed + i.guard_full, 0);
}

#[test]
fn dss_faults_prints_the_table() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/quick-swap-4.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_dss"))
        .args(["faults", path.to_str().unwrap(), "--ticks", "2"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}");
    let rows = text.lines().filter(|l| l.starts_with("| ")).count();
    assert_eq!(
        rows,
        1 + faults(&RadioConfig::default(), 2, 4).len(),
        "{text}"
    );
    assert!(text.contains("| loss 20 % bursty |"), "{text}");
    assert!(text
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| radio fault"))
        .all(|l| l.ends_with("| ok |")));
}

#[test]
fn crash_and_reboot_rows_pass_on_several_seeds_and_two_layouts() {
    // The rows of `dss faults` with an agent fault (loss 10 %), 40 ticks: the crash a third
    // in, the reboot a quarter in, down for 8 ticks.
    let mut checked = 0;
    for name in ["quick-swap-4.toml", "quick-formation-8.toml"] {
        let mut scn = scenario(name);
        scn.samples = 64;
        scn.admm_rounds = PerOptimizer::all(3);
        let rows = faults(&scn.radio, 40, scn.agents.len());
        let agent_rows: Vec<_> = rows
            .into_iter()
            .filter(|f| !f.agent_faults.is_empty())
            .collect();
        assert_eq!(agent_rows.len(), 2);
        for seed in 1..=3 {
            for fault in agent_rows.clone() {
                let kind = fault.agent_faults[0];
                let r = run_row(&scn, &options(&scn, seed), Some(40), fault, &[]);
                assert!(
                    r.problems().is_empty(),
                    "{name} {seed} {}: {:?}",
                    r.fault.name,
                    r.problems()
                );
                let moved = &r.result.trajectories[kind.agent];
                let at = kind.tick as usize;
                let down = if kind.down_ticks == 0 {
                    40
                } else {
                    at + kind.down_ticks as usize
                };
                // Down from its fault's tick: it stands still (a crash for good).
                assert!(
                    moved[at..=down].iter().all(|p| *p == moved[at]),
                    "{name} {seed}"
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 12);
}
