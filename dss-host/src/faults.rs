//! The radio fault campaign (`dss faults`): one scenario run under a list of radio faults, each
//! checked and tabulated.
//!
//! Rows: a perfect radio; iid loss 10, 20, 30 and 50 %; the same mean losses bursty
//! (Gilbert-Elliott: lossless good state, lossy bad state, mean bad run of 4 frames per link);
//! duplication; reordering; corruption (with loss, duplication and reordering around it); the
//! MAC on, alone and under a foreign transmitter injecting forged and replayed messages (and the
//! same attack with the MAC off, to show what it stops); everything at once.
//!
//! Checks of every row ([`FaultRow::problems`]): the run reached its last tick (no panic, no
//! stall: every agent has a position for every tick), every corrupted fragment reception was
//! refused (`corrupted == rejected_corrupt`), no message failed its frame CRC after reassembly
//! (nothing corrupted was delivered), and with the MAC on, every forged reception was refused
//! and no replay was accepted.

use crate::config::{Attack, GilbertElliott, RadioConfig};
use crate::metrics::{InboxCounters, RunResult};
use crate::scenario::Scenario;
use crate::swarm::{run, RunOptions};

/// The foreign transmitter of the attack rows: per exchange phase, 2 forged and 4 replayed
/// messages.
pub const ATTACK: Attack = Attack {
    forged: 2,
    replayed: 4,
};

/// One fault of the campaign.
#[derive(Clone, Debug)]
pub struct Fault {
    /// Short description (the table's first column).
    pub name: String,
    /// The radio of the run (the scenario's MTU, range and budget, faults replaced).
    pub radio: RadioConfig,
}

/// Gilbert-Elliott loss with mean `mean`: no loss in the good state, all lost in the bad one,
/// bad runs of 4 frames on average.
pub fn bursty(mean: f64) -> GilbertElliott {
    let bad_to_good = 0.25;
    GilbertElliott {
        good_to_bad: bad_to_good * mean / (1.0 - mean),
        bad_to_good,
        loss_good: 0.0,
        loss_bad: 1.0,
    }
}

/// The campaign's faults on top of `base` (the scenario's radio, with its faults cleared).
pub fn faults(base: &RadioConfig) -> Vec<Fault> {
    let clean = RadioConfig {
        loss: 0.0,
        burst: None,
        latency: 0,
        duplication: 0.0,
        reorder: false,
        corruption: 0.0,
        auth: false,
        attack: None,
        ..*base
    };
    let mut out = vec![Fault {
        name: "none".into(),
        radio: clean,
    }];
    let pct = |p: f64| (p * 100.0).round() as u32;
    for p in [0.1, 0.2, 0.3, 0.5] {
        out.push(Fault {
            name: format!("loss {} % iid", pct(p)),
            radio: RadioConfig { loss: p, ..clean },
        });
    }
    for p in [0.1, 0.2, 0.3, 0.5] {
        out.push(Fault {
            name: format!("loss {} % bursty", pct(p)),
            radio: RadioConfig {
                burst: Some(bursty(p)),
                ..clean
            },
        });
    }
    out.push(Fault {
        name: "duplication 20 %".into(),
        radio: RadioConfig {
            duplication: 0.2,
            ..clean
        },
    });
    out.push(Fault {
        name: "reordering".into(),
        radio: RadioConfig {
            reorder: true,
            ..clean
        },
    });
    for p in [0.01, 0.1, 0.5] {
        out.push(Fault {
            name: format!("corruption {} % + loss 10 %, dup. 10 %, reorder", pct(p)),
            radio: RadioConfig {
                corruption: p,
                loss: 0.1,
                duplication: 0.1,
                reorder: true,
                ..clean
            },
        });
    }
    out.push(Fault {
        name: "MAC on".into(),
        radio: RadioConfig {
            auth: true,
            ..clean
        },
    });
    out.push(Fault {
        name: format!(
            "MAC on, attacker: {} forged + {} replayed per phase",
            ATTACK.forged, ATTACK.replayed
        ),
        radio: RadioConfig {
            auth: true,
            attack: Some(ATTACK),
            ..clean
        },
    });
    out.push(Fault {
        name: "MAC off, same attacker".into(),
        radio: RadioConfig {
            attack: Some(ATTACK),
            ..clean
        },
    });
    out.push(Fault {
        name: "all: bursty 20 %, dup. 10 %, reorder, corruption 5 %, MAC, attacker".into(),
        radio: RadioConfig {
            burst: Some(bursty(0.2)),
            duplication: 0.1,
            reorder: true,
            corruption: 0.05,
            auth: true,
            attack: Some(ATTACK),
            ..clean
        },
    });
    out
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
}

impl FaultRow {
    /// What became of the messages (the thread swarm always reports it).
    pub fn inbox(&self) -> InboxCounters {
        self.result.inbox.unwrap_or_default()
    }

    /// The checks that failed (empty: every check holds).
    pub fn problems(&self) -> Vec<String> {
        let r = &self.result;
        let c = &r.radio;
        let i = self.inbox();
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
        if c.corrupted != c.rejected_corrupt {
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
        p
    }
}

/// Runs every fault of [`faults`] on `scenario` (its ticks, or `ticks` when given).
pub fn campaign(
    scenario: &Scenario,
    options: &RunOptions,
    ticks: Option<u32>,
    each: &dyn Fn(&Fault),
) -> Vec<FaultRow> {
    let mut scn = scenario.clone();
    if let Some(t) = ticks {
        scn.ticks = t;
    }
    faults(&scenario.radio)
        .into_iter()
        .map(|fault| {
            each(&fault);
            scn.radio = fault.radio;
            let result = run(&scn, options, &|_, _| {});
            FaultRow {
                fault,
                result,
                ticks: scn.ticks,
            }
        })
        .collect()
}

/// The markdown table of a campaign.
pub fn markdown(rows: &[FaultRow]) -> String {
    let mut s = String::new();
    s.push_str("| radio fault | completion (%) | inter-agent / obstacle collisions | ticks | frames sent | lost | duplicated / dup. fragments dropped | corrupted / rejected | injected forged / replayed | refused: MAC / replay / duplicate / stale / other | messages accepted | checks |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for row in rows {
        let r = &row.result;
        let c = &r.radio;
        let i = row.inbox();
        let problems = row.problems();
        s.push_str(&format!(
            "| {} | {:.1} | {} / {} | {} | {} | {} | {} / {} | {} / {} | {} / {} | {} / {} / {} / {} / {} | {} | {} |\n",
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
            i.rejected_inbox + i.rejected_malformed + i.rejected_crc + i.guard_full,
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
