//! `ReplayGuard::admit` and `Agent::admit` (`dss-core/src/replay.rs`, `dss-core/src/wire.rs`)
//! against a reference model of the documented rule.
//!
//! The model keeps, per sender, the newest admitted tick `T`, the largest seq `S` admitted in
//! it and the *set* of seqs admitted in `T` within the window `S - 63 ..= S` (the guard keeps a
//! bitmap), in a table of at most 4 senders with the documented eviction (the entry whose
//! newest tick is the oldest, lowest index among ties, if older than the frame's tick) and
//! floor, then the farthest entry (the lowest index among ties) for a strictly nearer sender,
//! the displaced senders of the newest tick of a displacement (refused at that tick or earlier;
//! an exact set here: senders 0 to 5 fall on different bits of the guard's filter, so the filter
//! is exact for them), the jump cap (`MAX_SEQ_JUMP` per tick elapsed) and strangers
//! (`Agent::admit` of an agent with no neighbours: every sender is a stranger, recorded while
//! there is room, passed unrecorded when the table is full of this tick's senders). Every answer
//! of the guard (admitted, `Replayed`, `Duplicate`, `SeqJump`, `GuardFull`), its `newest`, `len`
//! and `evictions` must be the model's.
//!
//! The input is a list of records, an op byte then its operands:
//! `o % 8 < 6`: a frame to the guard: sender `(o >> 3) % 6`, tick offset (`i8`, from the last
//! tick), seq: with `o % 8 < 3` a small step (`i8`) from the sender's last seq, otherwise a raw
//! `u32` (wrap-around), then the sender's proximity (a byte `p`: 255 a stranger, 254
//! `FARTHEST`, else at a squared distance of `p / 16`); `o % 8 == 6`: `clear`; `o % 8 == 7`: the same frame through
//! `Agent::admit` of agent 0 at the tick of the last frame (its own id is `OwnId`, another tick
//! `Stale`, both before the guard).
//!
//! Seeds: `corpus/replay_guard/seed-*`.

#![no_main]

use dss_core::msg::Header;
use dss_core::replay::{Proximity, ReplayGuard, MAX_SEQ_JUMP, REPLAY_WINDOW};
use dss_core::{Agent, AgentConfig, InboxError, SsConfig, TrackingCost, Unicycle};
use libfuzzer_sys::fuzz_target;
use std::collections::BTreeSet;

const SENDERS: usize = 4;

#[derive(Clone, Debug)]
struct Entry {
    sender: u16,
    tick: u32,
    seq: u32,
    /// Seqs admitted in `tick` within the window below `seq`.
    seen: BTreeSet<u32>,
    /// The nearest it stood in `tick`.
    proximity: Proximity,
}

#[derive(Default)]
struct Model {
    entries: Vec<Entry>,
    floor: Option<u32>,
    /// The tick of the newest displacement and the senders displaced at it.
    displaced: Option<(u32, BTreeSet<u16>)>,
    evictions: u32,
}

impl Model {
    fn admit(&mut self, h: &Header, proximity: Proximity) -> Result<(), InboxError> {
        let (sender, tick, seq) = (h.sender, h.tick, h.seq);
        let fresh = Entry {
            sender,
            tick,
            seq,
            seen: BTreeSet::from([seq]),
            proximity,
        };
        let Some(e) = self.entries.iter_mut().find(|e| e.sender == sender) else {
            return self.insert(fresh);
        };
        let newest = e.tick;
        let result = Self::check(e, tick, seq, fresh);
        if result.is_ok() {
            e.proximity = if e.tick > newest {
                proximity
            } else {
                e.proximity.min(proximity)
            };
        }
        result
    }

    /// A sender not in the table.
    fn insert(&mut self, fresh: Entry) -> Result<(), InboxError> {
        let (sender, tick, seq) = (fresh.sender, fresh.tick, fresh.seq);
        if self.floor.is_some_and(|f| tick <= f) {
            return Err(InboxError::Replayed { sender, tick, seq });
        }
        if let Some((t, set)) = &self.displaced {
            if tick <= *t && set.contains(&sender) {
                return Err(InboxError::GuardFull { sender });
            }
        }
        if self.entries.len() < SENDERS {
            self.entries.push(fresh);
            return Ok(());
        }
        let oldest_tick = self.entries.iter().map(|e| e.tick).min().unwrap();
        let k = if oldest_tick < tick {
            self.floor = Some(self.floor.map_or(oldest_tick, |f| f.max(oldest_tick)));
            self.entries.iter().position(|e| e.tick == oldest_tick).unwrap()
        } else {
            let far = self.entries.iter().map(|e| e.proximity).max().unwrap();
            if fresh.proximity >= far {
                return if fresh.proximity.is_stranger() {
                    Ok(())
                } else {
                    Err(InboxError::GuardFull { sender })
                };
            }
            let k = self.entries.iter().position(|e| e.proximity == far).unwrap();
            if !far.is_stranger() {
                self.displace(self.entries[k].sender, self.entries[k].tick);
            }
            k
        };
        self.evictions = self.evictions.wrapping_add(1);
        self.entries[k] = fresh;
        Ok(())
    }

    fn displace(&mut self, sender: u16, tick: u32) {
        match &mut self.displaced {
            Some((t, set)) if tick <= *t => {
                set.insert(sender);
            }
            Some((t, _)) => {
                let old = *t;
                self.floor = Some(self.floor.map_or(old, |f| f.max(old)));
                self.displaced = Some((tick, BTreeSet::from([sender])));
            }
            None => self.displaced = Some((tick, BTreeSet::from([sender]))),
        }
    }

    /// The rule for a sender in the table.
    fn check(e: &mut Entry, tick: u32, seq: u32, fresh: Entry) -> Result<(), InboxError> {
        let (sender, replayed) = (
            e.sender,
            Err(InboxError::Replayed {
                sender: e.sender,
                tick,
                seq,
            }),
        );
        let elapsed = u64::from(tick.saturating_sub(e.tick).max(1));
        let ahead = seq.wrapping_sub(e.seq);
        if ahead < 1 << 31 && u64::from(ahead) > u64::from(MAX_SEQ_JUMP) * elapsed {
            return Err(InboxError::SeqJump { sender, seq });
        }
        if tick > e.tick {
            *e = Entry {
                proximity: e.proximity,
                ..fresh
            };
            return Ok(());
        }
        if tick < e.tick {
            return replayed;
        }
        // Serial-number order: `seq` is ahead of `S` if it is less than half the circle ahead.
        if ahead != 0 && ahead < 1 << 31 {
            e.seq = seq;
            e.seen.insert(seq);
            let top = seq;
            e.seen.retain(|&q| top.wrapping_sub(q) < REPLAY_WINDOW);
            return Ok(());
        }
        if e.seen.contains(&seq) {
            return Err(InboxError::Duplicate { sender, seq });
        }
        if e.seq.wrapping_sub(seq) >= REPLAY_WINDOW {
            return replayed;
        }
        e.seen.insert(seq);
        Ok(())
    }

    fn newest(&self, sender: u16) -> Option<(u32, u32)> {
        self.entries
            .iter()
            .find(|e| e.sender == sender)
            .map(|e| (e.tick, e.seq))
    }
}

fn agent() -> Agent<f32, Unicycle, 3, 2, 1, 2, 2, 4> {
    let ss = SsConfig::new(4, 2, 1, [0.5, 0.5]);
    let cost = TrackingCost::new([1.0; 3], [1.0; 3], [0.1; 2], [1.0, 0.0, 0.0]);
    Agent::new(Unicycle, cost, AgentConfig::new(0, ss, 0.02)).expect("a valid agent")
}

fuzz_target!(|data: &[u8]| {
    let mut guard = ReplayGuard::<SENDERS>::new();
    let mut model = Model::default();
    let mut agent = agent();
    let mut last_seq = [0u32; 6];
    let mut tick = 1000u32;
    let mut input = data.iter().copied();
    while let Some(op) = input.next() {
        let mut byte = || input.next().unwrap_or(0);
        if op % 8 == 6 {
            guard.clear();
            // `clear` forgets the senders and the floor; the eviction count runs on.
            model = Model {
                evictions: model.evictions,
                ..Model::default()
            };
            continue;
        }
        let sender = ((op >> 3) % 6) as u16;
        tick = tick.wrapping_add(byte() as i8 as u32);
        let seq = if op % 8 < 3 {
            last_seq[sender as usize].wrapping_add(byte() as i8 as u32)
        } else {
            u32::from_le_bytes([byte(), byte(), byte(), byte()])
        };
        last_seq[sender as usize] = seq;
        let header = Header::new(sender, tick, 0, seq);
        let proximity = match byte() {
            255 => Proximity::STRANGER,
            254 => Proximity::FARTHEST,
            p => Proximity::at_distance_sq(f64::from(p) / 16.0),
        };
        let (got, want) = if op % 8 == 7 {
            let _ = agent.begin_tick(tick, &[0.0; 3]);
            let got = agent.admit(&header, &mut guard);
            let want = if sender == agent.id() {
                Err(InboxError::OwnId)
            } else if tick != agent.tick() {
                Err(InboxError::Stale { tick })
            } else {
                model.admit(&header, Proximity::STRANGER)
            };
            (got, want)
        } else {
            (
                guard.admit_at(&header, proximity),
                model.admit(&header, proximity),
            )
        };
        assert_eq!(got, want, "{header:?}");
        assert_eq!(guard.len(), model.entries.len());
        assert_eq!(guard.evictions(), model.evictions);
        for s in 0..6 {
            assert_eq!(guard.newest(s), model.newest(s), "sender {s}");
        }
    }
});
