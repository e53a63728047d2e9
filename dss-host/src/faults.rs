//! The radio fault campaign (`dss faults`): one scenario run under a list of radio faults, each
//! checked and tabulated.
//!
//! Rows: a perfect radio; iid loss 10, 20, 30 and 50 %; the same mean losses bursty
//! (Gilbert-Elliott: lossless good state, lossy bad state, mean bad run of 4 frames per link);
//! duplication; reordering; corruption by single-bit, 4-bit and burst errors (with loss,
//! duplication and reordering around it); the MAC on, alone and under a foreign transmitter
//! injecting forged and replayed messages (and the same attack with the MAC off, to show what it
//! stops; replays alone with the MAC off); everything at once; an insider holding the swarm key
//! ([`INSIDERS`]: impersonation, a guard flood, fake neighbours, a sequence lockout), one row
//! each with the MAC on; an agent that crashes and one that reboots, under loss.
//!
//! Checks of every row ([`FaultRow::problems`]): the run reached its last tick (no panic, no
//! stall: every agent has a position for every tick), no collision between agents or with an
//! obstacle; every corrupted fragment reception of an error the CRC-16 always detects was
//! refused (`corrupted == rejected_corrupt`) and no message failed its frame CRC after
//! reassembly; for other errors every message refused for its frame CRC is one the CRC-16
//! missed (the misses are counted and tabulated); with the MAC on, every forged reception was
//! refused; and where nothing lets an injected message be the first copy of a genuine one
//! (no loss, no corruption, no latency, no range limit), the attacker's messages changed nothing:
//! the run accepted as many messages as the same run without the attacker and moved the same.
//! An insider's rows keep the checks above (no stall, no collision) and check that it ran and
//! that its frames passed the MAC; what it changes (completion, refusals) is tabulated, not
//! checked, since it holds the key.

use crate::config::{Attack, CorruptionMode, GilbertElliott, Insider, RadioConfig};
use crate::metrics::{InboxCounters, RunResult};
use crate::scenario::{self, FaultKind, Scenario};
use crate::swarm::{run, RunOptions};

/// The foreign transmitter of the attack rows: per exchange phase, 2 forged and 4 replayed
/// messages.
pub const ATTACK: Attack = Attack {
    forged: 2,
    replayed: 4,
};

/// The insider rows' attacks (each on the MAC-on radio, the attacker holding the swarm key):
/// 2 impersonations per phase, a flood of 160 fake ids around one victim (more than its
/// 128-sender replay guard holds) per discovery phase, 4 fake neighbours per agent (the quick formation's
/// `max_neighbours`), and 1 sequence lockout per phase.
pub const INSIDERS: [Insider; 4] = [
    Insider::Impersonation { per_phase: 2 },
    Insider::GuardFlood { ids: 160 },
    Insider::FakeNeighbours { per_agent: 4 },
    Insider::SeqLockout { per_phase: 1 },
];

/// The table's name of an insider row.
pub fn insider_name(insider: &Insider) -> String {
    match *insider {
        Insider::Impersonation { per_phase } => {
            format!("insider (swarm key): impersonation, {per_phase} per phase")
        }
        Insider::GuardFlood { ids } => {
            format!("insider (swarm key): guard flood, {ids} fake ids per tick")
        }
        Insider::FakeNeighbours { per_agent } => {
            format!("insider (swarm key): {per_agent} fake neighbours per agent per tick")
        }
        Insider::SeqLockout { per_phase } => {
            format!("insider (swarm key): sequence lockout, {per_phase} per phase")
        }
    }
}

/// One fault of the campaign.
#[derive(Clone, Debug)]
pub struct Fault {
    /// Short description (the table's first column).
    pub name: String,
    /// The radio of the run (the scenario's MTU, range and budget, faults replaced).
    pub radio: RadioConfig,
    /// Agent faults of the run (after the scenario's own).
    pub agent_faults: Vec<scenario::Fault>,
}

impl Fault {
    fn radio(name: String, radio: RadioConfig) -> Fault {
        Fault {
            name,
            radio,
            agent_faults: Vec::new(),
        }
    }

    /// Whether the attacker of this fault must leave the run exactly as it is without it:
    /// every injected message refused (its MAC, or a replay with the MAC off), and no way for
    /// a replay to be the first copy of a genuine message a receiver hears (no loss, no
    /// corruption, no latency, no range limit).
    pub fn attacker_changes_nothing(&self) -> bool {
        let r = &self.radio;
        r.attack.is_some_and(|a| r.auth || a.forged == 0)
            && r.loss == 0.0
            && r.burst.is_none()
            && r.corruption == 0.0
            && r.latency == 0
            && r.range.is_infinite()
    }
}

/// Gilbert-Elliott loss with mean `mean`: no loss in the good state, all lost in the bad one,
/// bad runs of 4 frames on average.
pub fn bursty(mean: f64) -> GilbertElliott {
    GilbertElliott::bursts(mean, 4.0)
}

/// The campaign's faults on top of `base` (the scenario's radio, with its faults cleared), for
/// a run of `ticks` ticks of `agents` agents (the crash and reboot rows need two).
pub fn faults(base: &RadioConfig, ticks: u32, agents: usize) -> Vec<Fault> {
    let clean = RadioConfig {
        loss: 0.0,
        burst: None,
        latency: 0,
        duplication: 0.0,
        reorder: false,
        corruption: 0.0,
        corruption_mode: CorruptionMode::SINGLE_BIT,
        auth: false,
        attack: None,
        ..*base
    };
    let mut out = vec![Fault::radio("none".into(), clean)];
    let pct = |p: f64| (p * 100.0).round() as u32;
    for p in [0.1, 0.2, 0.3, 0.5] {
        let radio = RadioConfig { loss: p, ..clean };
        out.push(Fault::radio(format!("loss {} % iid", pct(p)), radio));
    }
    for p in [0.1, 0.2, 0.3, 0.5] {
        let radio = RadioConfig {
            burst: Some(bursty(p)),
            ..clean
        };
        out.push(Fault::radio(format!("loss {} % bursty", pct(p)), radio));
    }
    let radio = RadioConfig {
        duplication: 0.2,
        ..clean
    };
    out.push(Fault::radio("duplication 20 %".into(), radio));
    let radio = RadioConfig {
        reorder: true,
        ..clean
    };
    out.push(Fault::radio("reordering".into(), radio));
    out.extend(corruption_rows(clean));
    let mac = RadioConfig {
        auth: true,
        ..clean
    };
    out.extend(mac_rows(clean));
    for insider in INSIDERS {
        let radio = RadioConfig {
            insider: Some(insider),
            ..mac
        };
        out.push(Fault::radio(insider_name(&insider), radio));
    }
    if agents >= 2 {
        out.extend(agent_faults(RadioConfig { loss: 0.1, ..clean }, ticks));
    }
    out
}

/// The corruption rows on `clean`: single-bit errors at 1, 10 and 50 % of frames, and 4-bit
/// errors, 16- and 32-bit bursts at 50 %, each with 10 % loss, 10 % duplication and reordering.
fn corruption_rows(clean: RadioConfig) -> Vec<Fault> {
    let pct = |p: f64| (p * 100.0).round() as u32;
    let mut out = Vec::new();
    let around = RadioConfig {
        loss: 0.1,
        duplication: 0.1,
        reorder: true,
        ..clean
    };
    let errors = [0.01, 0.1, 0.5]
        .map(|p| (p, CorruptionMode::SINGLE_BIT))
        .into_iter()
        .chain([
            (0.5, CorruptionMode::Bits(4)),
            (0.5, CorruptionMode::Burst(16)),
            (0.5, CorruptionMode::Burst(32)),
        ]);
    for (p, mode) in errors {
        let what = match mode {
            CorruptionMode::Bits(1) => "corruption".to_string(),
            CorruptionMode::Bits(k) => format!("{k}-bit errors"),
            CorruptionMode::Burst(b) => format!("{b}-bit bursts"),
        };
        let radio = RadioConfig {
            corruption: p,
            corruption_mode: mode,
            ..around
        };
        let name = format!("{what} {} % + loss 10 %, dup. 10 %, reorder", pct(p));
        out.push(Fault::radio(name, radio));
    }
    out
}

/// The MAC rows on `clean`: the MAC alone, with the attacker, the attacker without the MAC,
/// replays alone without it, and every fault at once.
fn mac_rows(clean: RadioConfig) -> Vec<Fault> {
    let mut out = Vec::new();
    let mac = RadioConfig {
        auth: true,
        ..clean
    };
    out.push(Fault::radio("MAC on".into(), mac));
    let name = format!(
        "MAC on, attacker: {} forged + {} replayed per phase",
        ATTACK.forged, ATTACK.replayed
    );
    let radio = RadioConfig {
        attack: Some(ATTACK),
        ..mac
    };
    out.push(Fault::radio(name, radio));
    let radio = RadioConfig {
        attack: Some(ATTACK),
        ..clean
    };
    out.push(Fault::radio("MAC off, same attacker".into(), radio));
    let replays = Attack {
        forged: 0,
        ..ATTACK
    };
    let radio = RadioConfig {
        attack: Some(replays),
        ..clean
    };
    let name = format!("MAC off, attacker: {} replayed per phase", replays.replayed);
    out.push(Fault::radio(name, radio));
    let radio = RadioConfig {
        burst: Some(bursty(0.2)),
        duplication: 0.1,
        reorder: true,
        corruption: 0.05,
        attack: Some(ATTACK),
        ..mac
    };
    let name = "all: bursty 20 %, dup. 10 %, reorder, corruption 5 %, MAC, attacker";
    out.push(Fault::radio(name.into(), radio));
    out
}

/// The crash and reboot rows on `radio`: agent 0 crashes a third into the run; agent 1
/// reboots a quarter into it and stays down a fifth of it.
fn agent_faults(radio: RadioConfig, ticks: u32) -> [Fault; 2] {
    let crash = scenario::Fault {
        agent: 0,
        kind: FaultKind::Crash,
        tick: (ticks / 3).max(1),
        down_ticks: 0,
    };
    let reboot = scenario::Fault {
        agent: 1,
        kind: FaultKind::Reboot,
        tick: (ticks / 4).max(1),
        down_ticks: (ticks / 5).max(1),
    };
    [
        Fault {
            name: format!("crash: agent 0 at tick {}, loss 10 %", crash.tick),
            radio,
            agent_faults: vec![crash],
        },
        Fault {
            name: format!(
                "reboot: agent 1 at tick {}, down {} ticks, loss 10 %",
                reboot.tick, reboot.down_ticks
            ),
            radio,
            agent_faults: vec![reboot],
        },
    ]
}

/// What a run without the attacker gave: what an attacker that must change nothing is
/// measured against ([`Fault::attacker_changes_nothing`]).
#[derive(Clone, Debug)]
pub struct Unattacked {
    /// Messages accepted.
    pub accepted: u64,
    /// Executed positions per agent per tick.
    pub trajectories: Vec<Vec<[f64; 3]>>,
}

impl Unattacked {
    fn of(result: &RunResult) -> Unattacked {
        Unattacked {
            accepted: result.inbox.unwrap_or_default().accepted,
            trajectories: result.trajectories.clone(),
        }
    }
}

/// One run of the campaign.
#[derive(Clone, Debug)]
pub struct FaultRow {
    /// The fault.
    pub fault: Fault,
    /// The run.
    pub result: RunResult,
    /// Ticks of the run (the scenario's, or the shortened count).
    pub ticks: u32,
    /// The same run without the attacker, when the attacker must change nothing.
    pub unattacked: Option<Unattacked>,
}

impl FaultRow {
    /// What became of the messages (the thread swarm always reports it).
    pub fn inbox(&self) -> InboxCounters {
        self.result.inbox.unwrap_or_default()
    }

    /// Corrupted fragment receptions that passed their CRC-16.
    pub fn crc16_missed(&self) -> u64 {
        let c = &self.result.radio;
        c.corrupted.saturating_sub(c.rejected_corrupt)
    }

    /// The checks that failed (empty: every check holds).
    pub fn problems(&self) -> Vec<String> {
        let r = &self.result;
        let mut p = Vec::new();
        let samples = self.ticks as usize + 1;
        if r.trajectories.iter().any(|t| t.len() != samples) {
            p.push(format!(
                "stalled: not every agent reached tick {}",
                self.ticks
            ));
        }
        if r.trajectories
            .iter()
            .flatten()
            .flatten()
            .any(|v| !v.is_finite())
        {
            p.push("a position is not finite".into());
        }
        if r.inter_agent_collisions + r.obstacle_collisions > 0 {
            p.push(format!(
                "{} inter-agent and {} obstacle collisions",
                r.inter_agent_collisions, r.obstacle_collisions
            ));
        }
        self.corruption_problems(&mut p);
        self.attack_problems(&mut p);
        self.insider_problems(&mut p);
        p
    }

    /// An insider's row: it ran (it sent frames), and its frames, sealed with the swarm key
    /// as the agents seal theirs, passed the MAC (on a radio without corruption nothing is
    /// refused for its MAC). What it does to the plans is tabulated, not checked: it holds the
    /// key; the collision check above still applies.
    fn insider_problems(&self, p: &mut Vec<String>) {
        let radio = &self.fault.radio;
        if radio.insider.is_none() {
            return;
        }
        let c = &self.result.radio;
        let i = self.inbox();
        if c.injected_forged == 0 && self.ticks > 0 {
            p.push("the insider sent nothing".into());
        }
        if radio.auth && radio.corruption == 0.0 && radio.attack.is_none() && i.rejected_auth != 0 {
            p.push(format!(
                "{} of the insider's receptions refused for their MAC (it holds the swarm key)",
                i.rejected_auth
            ));
        }
    }

    fn corruption_problems(&self, p: &mut Vec<String>) {
        let c = &self.result.radio;
        let i = self.inbox();
        let missed = self.crc16_missed();
        if c.rejected_corrupt > c.corrupted {
            p.push(format!(
                "{} corrupted receptions but {} rejected for their CRC-16",
                c.corrupted, c.rejected_corrupt
            ));
        }
        if self.fault.radio.corruption_mode.always_detected() {
            if missed != 0 {
                p.push(format!(
                    "{} corrupted receptions but {} rejected",
                    c.corrupted, c.rejected_corrupt
                ));
            }
            if i.rejected_crc != 0 {
                p.push(format!(
                    "{} messages failed their frame CRC after reassembly",
                    i.rejected_crc
                ));
            }
        } else if i.rejected_crc > missed {
            p.push(format!(
                "{} messages failed their frame CRC after reassembly, more than the {missed} corrupted receptions the CRC-16 missed",
                i.rejected_crc
            ));
        }
    }

    fn attack_problems(&self, p: &mut Vec<String>) {
        let r = &self.result;
        let c = &r.radio;
        let i = self.inbox();
        if self.fault.radio.auth && self.fault.radio.attack.is_some() {
            let agents = r.agents as u64;
            if i.rejected_auth != c.injected_forged * agents {
                p.push(format!(
                    "{} forged receptions but {} refused for their MAC",
                    c.injected_forged * agents,
                    i.rejected_auth
                ));
            }
        }
        if let Some(u) = &self.unattacked {
            if i.accepted != u.accepted {
                p.push(format!(
                    "the attacker's messages were accepted: {} messages accepted, {} without the attacker",
                    i.accepted, u.accepted
                ));
            }
            if r.trajectories != u.trajectories {
                p.push("the attacker's messages changed the agents' moves".into());
            }
        }
    }
}

/// Runs one fault of the campaign on `scenario` (its ticks, or `ticks` when given).
pub fn run_fault(
    scenario: &Scenario,
    options: &RunOptions,
    ticks: Option<u32>,
    fault: &Fault,
) -> RunResult {
    let mut scn = scenario.clone();
    if let Some(t) = ticks {
        scn.ticks = t;
    }
    scn.radio = fault.radio;
    scn.faults.extend_from_slice(&fault.agent_faults);
    run(&scn, options, &|_, _| {})
}

/// Runs `fault` as a row of the campaign on `scenario`; `earlier` are rows already run, whose
/// run without the attacker is reused when it is one of them.
pub fn run_row(
    scenario: &Scenario,
    options: &RunOptions,
    ticks: Option<u32>,
    fault: Fault,
    earlier: &[FaultRow],
) -> FaultRow {
    let result = run_fault(scenario, options, ticks, &fault);
    let unattacked = fault.attacker_changes_nothing().then(|| {
        let bare = Fault {
            radio: RadioConfig {
                attack: None,
                ..fault.radio
            },
            ..fault.clone()
        };
        match earlier
            .iter()
            .find(|r| r.fault.radio == bare.radio && r.fault.agent_faults == bare.agent_faults)
        {
            Some(r) => Unattacked::of(&r.result),
            None => Unattacked::of(&run_fault(scenario, options, ticks, &bare)),
        }
    });
    FaultRow {
        fault,
        result,
        ticks: ticks.unwrap_or(scenario.ticks),
        unattacked,
    }
}

/// Runs every fault of [`faults`] on `scenario` (its ticks, or `ticks` when given).
pub fn campaign(
    scenario: &Scenario,
    options: &RunOptions,
    ticks: Option<u32>,
    each: &dyn Fn(&Fault),
) -> Vec<FaultRow> {
    let t = ticks.unwrap_or(scenario.ticks);
    let mut rows: Vec<FaultRow> = Vec::new();
    for fault in faults(&scenario.radio, t, scenario.agents.len()) {
        each(&fault);
        let row = run_row(scenario, options, ticks, fault, &rows);
        rows.push(row);
    }
    rows
}

/// The markdown table of a campaign.
pub fn markdown(rows: &[FaultRow]) -> String {
    let mut s = String::new();
    s.push_str("| radio fault | completion (%) | inter-agent / obstacle collisions | ticks | frames sent | lost | duplicated / dup. fragments dropped | corrupted / rejected / CRC-16 missed (rate) | injected forged / replayed | refused: MAC / replay / duplicate / stale / frame CRC / other | messages accepted | checks |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for row in rows {
        let r = &row.result;
        let c = &r.radio;
        let i = row.inbox();
        let problems = row.problems();
        let missed = row.crc16_missed();
        let rate = if c.corrupted == 0 {
            "-".to_string()
        } else {
            format!("{:.1e}", missed as f64 / c.corrupted as f64)
        };
        s.push_str(&format!(
            "| {} | {:.1} | {} / {} | {} | {} | {} | {} / {} | {} / {} / {missed} ({rate}) | {} / {} | {} / {} / {} / {} / {} / {} | {} | {} |\n",
            row.fault.name,
            r.completion_percent,
            r.inter_agent_collisions,
            r.obstacle_collisions,
            r.trajectories.first().map_or(0, |t| t.len().saturating_sub(1)),
            c.frames_sent,
            c.lost,
            c.duplicated,
            c.duplicate_fragments,
            c.corrupted,
            c.rejected_corrupt,
            c.injected_forged,
            c.injected_replayed,
            i.rejected_auth,
            i.rejected_replay,
            i.rejected_duplicate,
            i.stale,
            i.rejected_crc,
            i.rejected_inbox + i.rejected_malformed + i.guard_full,
            i.accepted,
            if problems.is_empty() {
                "ok".to_string()
            } else {
                problems.join("; ")
            }
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Mode, PerOptimizer};

    /// The perfect radio's row of a short quick run.
    fn clean_row() -> FaultRow {
        let mut scn = Scenario::quick_default();
        scn.samples = 16;
        scn.admm_rounds = PerOptimizer::all(2);
        let options = RunOptions {
            mode: Mode::Distributed,
            optimizer: scn.optimizer,
            seed: 1,
            threads: 1,
        };
        let fault = faults(&scn.radio, 3, scn.agents.len()).remove(0);
        run_row(&scn, &options, Some(3), fault, &[])
    }

    #[test]
    fn a_collision_or_an_accepted_replay_fails_the_row() {
        let row = clean_row();
        assert!(row.problems().is_empty(), "{:?}", row.problems());
        let mut hit = row.clone();
        hit.result.inter_agent_collisions = 1;
        assert!(hit.problems().iter().any(|p| p.contains("collision")));
        let mut hit = row.clone();
        hit.result.obstacle_collisions = 2;
        assert!(hit
            .problems()
            .iter()
            .any(|p| p.contains("2 obstacle collisions")));
        // One message more accepted than without the attacker: a replay got in.
        let mut replayed = row.clone();
        replayed.unattacked = Some(Unattacked {
            accepted: row.inbox().accepted - 1,
            trajectories: row.result.trajectories.clone(),
        });
        assert!(replayed.problems().iter().any(|p| p.contains("accepted")));
        let mut moved = row.clone();
        let mut trajectories = row.result.trajectories.clone();
        trajectories[0][1][0] += 1e-9;
        moved.unattacked = Some(Unattacked {
            accepted: row.inbox().accepted,
            trajectories,
        });
        assert_eq!(moved.problems().len(), 1, "{:?}", moved.problems());
    }

    #[test]
    fn frame_crc_refusals_must_be_explained_by_crc16_misses() {
        let mut row = clean_row();
        row.fault.radio.corruption = 0.5;
        row.result.radio.corrupted = 10;
        row.result.radio.rejected_corrupt = 9;
        // A single-bit error always fails the CRC-16: one miss is a problem.
        assert_eq!(row.problems().len(), 1, "{:?}", row.problems());
        // A 32-bit burst may pass it; the frame CRC caught the miss.
        row.fault.radio.corruption_mode = CorruptionMode::Burst(32);
        let mut inbox = row.inbox();
        inbox.rejected_crc = 1;
        row.result.inbox = Some(inbox);
        assert!(row.problems().is_empty(), "{:?}", row.problems());
        inbox.rejected_crc = 2;
        row.result.inbox = Some(inbox);
        assert!(row.problems()[0].contains("more than the 1"));
    }

    #[test]
    fn an_insider_row_checks_that_it_ran_and_passed_the_mac() {
        let mut row = clean_row();
        row.fault.radio.auth = true;
        row.fault.radio.insider = Some(INSIDERS[0]);
        // The run had no insider: nothing was injected.
        assert!(row.problems().iter().any(|p| p.contains("sent nothing")));
        row.result.radio.injected_forged = 5;
        assert!(row.problems().is_empty(), "{:?}", row.problems());
        let mut inbox = row.inbox();
        inbox.rejected_auth = 3;
        row.result.inbox = Some(inbox);
        assert!(row.problems().iter().any(|p| p.contains("MAC")));
    }

    #[test]
    fn the_attackers_that_must_change_nothing() {
        let rows = faults(&RadioConfig::default(), 300, 8);
        let strict: Vec<&str> = rows
            .iter()
            .filter(|f| f.attacker_changes_nothing())
            .map(|f| f.name.as_str())
            .collect();
        assert_eq!(
            strict,
            [
                "MAC on, attacker: 2 forged + 4 replayed per phase",
                "MAC off, attacker: 4 replayed per phase"
            ]
        );
        let crash = rows.iter().find(|f| f.name.starts_with("crash")).unwrap();
        assert_eq!(crash.agent_faults[0].tick, 100);
        assert!(faults(&RadioConfig::default(), 300, 1)
            .iter()
            .all(|f| f.agent_faults.is_empty()));
    }
}
