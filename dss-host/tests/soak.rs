//! Soak: the quick swarm (4 unicycles, `scenarios/quick-swap-4.toml`, cut to 32 samples and 2
//! ADMM rounds) for many ticks under iid loss, duplication, reordering, corruption, the MAC, the
//! attacker, repeated reboots and a crash. Checked: no panic and no stall, no collision, memory
//! flat but for what the run records per tick (the resident set sampled from `/proc/self/statm`
//! a tenth into the run and at its end), and the counters consistent.
//!
//! `DSS_SOAK_TICKS` sets the length (default 3,000, the CI version); `scripts/soak.sh` runs
//! 100,000 ticks in release (docs/reliability.md, "Soak").

mod common;

use common::assert_finite;
use dss_host::faults::ATTACK;
use dss_host::metrics::RunResult;
use dss_host::radio::RadioConfig;
use dss_host::scenario::{Fault, FaultKind, Mode, PerOptimizer, Scenario};
use dss_host::series::{AgentTick, RoundResidual};
use dss_host::swarm::{run, RunOptions};
use std::mem::size_of;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// Resident set of this process, bytes (Linux).
fn resident() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").expect("/proc/self/statm");
    let pages: u64 = statm.split_whitespace().nth(1).unwrap().parse().unwrap();
    pages * 4096
}

/// Heap bytes of one allocation of `n` bytes (glibc: 8 bytes of header, 16-byte chunks, 32 at
/// least).
fn chunk(n: usize) -> u64 {
    if n == 0 {
        0
    } else {
        ((n + 8).div_ceil(16) * 16).max(32) as u64
    }
}

/// What the result holds per tick that it records (trajectories, the series, the per-agent
/// rows): the bytes memory may grow by over the run.
fn recorded(r: &RunResult) -> u64 {
    let s = &r.series;
    let trajectories: u64 = r
        .trajectories
        .iter()
        .map(|t| chunk(t.capacity() * 24))
        .sum();
    let per_tick = chunk(s.min_distance_m.capacity() * 8)
        + chunk(s.within_goal.capacity() * 4)
        + chunk(s.stage_cost.capacity() * 8)
        + chunk(s.tick_wall_s.capacity() * 8)
        + chunk(s.residuals.capacity() * size_of::<Vec<RoundResidual>>())
        + chunk(s.agents.capacity() * size_of::<Vec<AgentTick>>());
    let residuals: u64 = s
        .residuals
        .iter()
        .map(|t| chunk(t.capacity() * size_of::<RoundResidual>()))
        .sum();
    let agents: u64 = s
        .agents
        .iter()
        .map(|t| {
            chunk(t.capacity() * size_of::<AgentTick>())
                + t.iter()
                    .map(|a| chunk(a.state.capacity() * 4) + chunk(a.control.capacity() * 4))
                    .sum::<u64>()
        })
        .sum();
    trajectories + per_tick + residuals + agents
}

fn soak_scenario(ticks: u32) -> Scenario {
    let mut scn = Scenario::quick_default();
    scn.ticks = ticks;
    scn.samples = 32;
    scn.admm_rounds = PerOptimizer::all(2);
    scn.radio = RadioConfig {
        loss: 0.1,
        duplication: 0.05,
        reorder: true,
        corruption: 0.02,
        auth: true,
        attack: Some(ATTACK),
        ..RadioConfig::default()
    };
    // Agent 1 reboots every tenth of the run for 25 ticks; agent 3 crashes halfway.
    scn.faults = (1..10)
        .map(|k| Fault {
            agent: 1,
            kind: FaultKind::Reboot,
            tick: ticks / 10 * k,
            down_ticks: 25,
        })
        .chain([Fault {
            agent: 3,
            kind: FaultKind::Crash,
            tick: ticks / 2,
            down_ticks: 0,
        }])
        .collect();
    scn
}

#[test]
fn a_long_run_under_every_fault_stays_flat_and_consistent() {
    let ticks: u32 = std::env::var("DSS_SOAK_TICKS")
        .ok()
        .map(|t| t.parse().expect("DSS_SOAK_TICKS: a tick count"))
        .unwrap_or(3_000);
    assert!(ticks >= 100, "a soak of at least 100 ticks");
    let scn = soak_scenario(ticks);
    let options = RunOptions {
        mode: Mode::Distributed,
        optimizer: scn.optimizer,
        seed: 7,
        threads: 2,
    };
    let warm = ticks / 10;
    let at_warm = AtomicU64::new(0);
    let started = Instant::now();
    let r = run(&scn, &options, &|tick, _| {
        if tick == warm {
            at_warm.store(resident(), Ordering::Relaxed);
        }
    });
    let (start, end) = (at_warm.load(Ordering::Relaxed), resident());
    let elapsed = started.elapsed().as_secs_f64();
    let kept = recorded(&r);
    let grown = end.saturating_sub(start);
    let (c, i) = (r.radio, r.inbox.unwrap());
    println!(
        "soak: {ticks} ticks in {elapsed:.1} s ({:.2} ms/tick); resident {:.1} MB at tick {warm}, {:.1} MB at the end (+{:.1} MB; the run records {:.1} MB, {:.0} B per tick)",
        elapsed * 1e3 / ticks as f64,
        start as f64 / 1e6,
        end as f64 / 1e6,
        grown as f64 / 1e6,
        kept as f64 / 1e6,
        kept as f64 / ticks as f64
    );
    println!("soak: {c:?}");
    println!("soak: {i:?}");
    assert!(start > 0, "no sample at tick {warm}");
    // No stall, nothing non-finite, no collision.
    assert!(r.trajectories.iter().all(|t| t.len() == ticks as usize + 1));
    assert_finite(&r);
    assert_eq!(r.inter_agent_collisions + r.obstacle_collisions, 0);
    // Memory: the growth after the warm-up is at most what the run records in that time
    // (nine tenths of it), with room for the vectors' doubling, and 16 MB besides.
    assert!(
        grown <= kept * 9 / 10 * 2 + (16 << 20),
        "resident set grew {grown} B, the run records {kept} B"
    );
    // Counters: every reception is delivered, lost or duplicated (no range limit, no
    // latency: nothing is in flight at the end); every corrupted one refused.
    let receptions = c.frames_sent * (r.agents as u64 - 1);
    assert_eq!(c.delivered, receptions - c.lost + c.duplicated, "{c:?}");
    assert_eq!(c.out_of_range + c.frames_over_budget, 0);
    assert!(c.corrupted > 0 && c.lost > 0 && c.duplicated > 0, "{c:?}");
    assert_eq!(c.corrupted, c.rejected_corrupt);
    // The attacker injects the same number of messages every phase it captured something to
    // forge from (all but a few in 100,000 ticks), heard by every agent; an agent that is down
    // hears nothing (and counts nothing). So the forgeries refused for their MAC are those of
    // the receiver-ticks the agents were up (within 0.1 %), and the messages counted by the
    // receivers are the injected ones of those and the genuine ones delivered to agents that
    // were up (the share of the receiver-ticks they were up, within 3 %).
    let down: u64 = scn
        .faults
        .iter()
        .map(|f| match f.kind {
            FaultKind::Crash => (ticks - f.tick) as u64,
            FaultKind::Reboot => f.down_ticks as u64,
        })
        .sum();
    let all = r.agents as u64 * ticks as u64;
    let up_share = (all - down) as f64 / all as f64;
    let near = |got: u64, want: f64, within: f64| (got as f64 - want).abs() <= within * want;
    let forged_heard = c.injected_forged as f64 * r.agents as f64 * up_share;
    assert!(
        near(i.rejected_auth, forged_heard, 1e-3),
        "{forged_heard:.0}: {i:?}"
    );
    let counted = i.accepted + i.not_for_me + i.stale + i.rejected();
    let genuine_heard = counted as f64 - c.injected_delivered as f64 * up_share;
    let expected = c.messages_delivered as f64 * up_share;
    assert!(
        near(genuine_heard.round() as u64, expected, 0.03),
        "{genuine_heard:.0} genuine messages counted, {expected:.0} expected: {i:?} {c:?}"
    );
    assert!(c.injected_forged > 0 && c.injected_replayed > 0);
    assert_eq!(
        i.rejected_crc + i.rejected_malformed + i.guard_full,
        0,
        "{i:?}"
    );
    assert!(i.accepted > 0);
}
