//! Replay and duplicate protection: a fixed-capacity table of the newest frame accepted from
//! each sender.
//!
//! Every [`Header`] carries the sender's tick, ADMM round and per-sender sequence number `seq`
//! (one per message, incremented by [`Agent::next_seq`](crate::Agent::next_seq)). A
//! [`ReplayGuard`] admits a frame only if its `(tick, seq)` was not admitted before from that
//! sender: it orders frames by tick first (the host or the firmware loop passes time in), then
//! by `seq`. The round needs no place in the key: within a tick a sender's rounds only grow with
//! its `seq`.
//!
//! # Rule, per sender
//!
//! The guard keeps the newest admitted tick `T`, the largest `seq` `S` admitted in it, and a
//! bitmap of the [`REPLAY_WINDOW`] sequence numbers `S - 63 ..= S` admitted in tick `T`. A frame
//! `(t, q)` is
//!
//! - admitted if `t > T`: a later tick. The window restarts at `q`, whatever `q` is, so a sender
//!   that **rebooted** (its state reset, its `seq` back at 0) is heard again from its next tick
//!   on: its new frames carry the tick the host or firmware gives it, later than its old ones;
//! - [`InboxError::Replayed`] if `t < T`;
//! - in tick `T`: admitted if `q > S` (serial-number order, so `seq` may wrap) or if `q` is in
//!   the window and not yet admitted (the radio may reorder frames); [`InboxError::Duplicate`]
//!   if `q` is in the window and was admitted; [`InboxError::Replayed`] if it is older than the
//!   window.
//!
//! A rebooted sender that transmits again *within the tick it rebooted in* restarts below `S`
//! and is refused ([`InboxError::Replayed`]) until its next tick: the guard cannot tell its new
//! frames from replays of its old ones there (there is no session id on the wire), and it errs
//! on the side of refusing.
//!
//! **Jumps.** A frame whose `seq` is more than [`MAX_SEQ_JUMP`] ahead of `S` per tick elapsed
//! (in tick `T` itself: more than `MAX_SEQ_JUMP` ahead) is [`InboxError::SeqJump`], refused and
//! not recorded. A sender sends at most `1 + rounds * (neighbours + 1)` messages a tick, far
//! fewer than the cap, so an honest sender never jumps that far; a frame that does would move
//! the window past the sender's genuine frames of the tick, which would then be refused as
//! replays: one forged frame at `seq + 2^20` (by a holder of the swarm key) would make the sender
//! mute for the rest of the tick. Backwards across ticks stays admitted (a rebooted sender).
//!
//! A duplicate and an immediate replay of a frame look the same on the air: both are
//! [`InboxError::Duplicate`]. A replay of anything older is [`InboxError::Replayed`] (or, for a
//! frame of an earlier tick handed to [`Agent::receive_guarded`](crate::Agent::receive_guarded),
//! already [`InboxError::Stale`]).
//!
//! # Capacity and eviction
//!
//! The table holds `SENDERS` senders, each with its [`Proximity`] to the receiver (how near it
//! stands in the frame's tick: a neighbour, a robot at a distance within the neighbour radius,
//! or a stranger beyond it). A frame of a sender not in a full table:
//!
//! 1. evicts the entry whose newest tick is the oldest (the lowest index among ties), if that
//!    tick is older than the frame's;
//! 2. otherwise (every entry was heard in the frame's tick or later) evicts the **farthest**
//!    entry (the lowest index among ties) if the frame's sender is strictly nearer: the guard
//!    keeps the nearest senders and never gives up a nearer one for a farther one;
//! 3. otherwise is refused with [`InboxError::GuardFull`] (a stranger's frame passes
//!    unrecorded instead, below), and the table is unchanged.
//!
//! Safety is never traded for room:
//!
//! - The guard keeps a *floor*: the newest tick of any entry evicted by rule 1. A frame of a
//!   sender not in the table is admitted only if its tick is above the floor. An evicted
//!   sender's admitted frames all have ticks at or below the floor, so none of them can be
//!   replayed; its fresh frames (a later tick, since it was evicted for being older than the
//!   frame that took its place) are admitted and give it a new entry.
//! - A sender evicted by rule 2 was heard in the current tick, so its window there is lost. Its
//!   id goes into a small set of *displaced* senders (a 128-bit Bloom filter with one hash,
//!   kept for the newest tick of a displacement): its frames of that tick or earlier are
//!   refused with [`InboxError::GuardFull`], so that none of its frames of the tick can be
//!   replayed; from its next tick on it is heard again. A sender that only shares a bit with a
//!   displaced one is refused too: the filter errs on the side of refusing. When a later tick
//!   displaces a sender, the set's old tick becomes the floor and the set starts afresh.
//! - A sender is displaced only by a strictly nearer one, so a robot within reach is refused
//!   only when the table is full of senders at least as near, all heard in this tick.
//!
//! Size `SENDERS` to the number of distinct senders a receiver hears in one tick (all agents in
//! radio range): a table smaller than that refuses the farthest senders' frames until the next
//! tick ([`InboxError::GuardFull`], counted by the caller), which degrades the plan like a lost
//! message but never admits a replay.
//!
//! # Strangers
//!
//! A *stranger* ([`Proximity::STRANGER`]: a robot beyond the neighbour radius, see
//! [`Agent::proximity`](crate::Agent::proximity)) is recorded while there is room, so its
//! replays are refused and counted like any other. But its frames change nothing a replay
//! could undo (its state is beyond the radius, its copies and globals are for others), so it is
//! the farthest of all and never takes room from a sender that concerns the receiver:
//!
//! - in a table full of this tick's senders, a stranger's frame passes unrecorded instead of
//!   being refused;
//! - a sender that concerns the receiver takes the entry of a stranger first, without
//!   displacing it: the stranger's frames of this tick may then pass again, harmlessly.
//!
//! A crowd of distant senders therefore cannot make a robot deaf to the robots near it, and a
//! crowd within the radius (or forged states placed there by a holder of the swarm key) can
//! take room only from senders farther away than itself.
//!
//! # Use
//!
//! Admit only frames that passed every check of their bytes (CRC, and the MAC when the swarm
//! authenticates its frames: without a MAC anyone can forge a fresh header, and a forged frame
//! with a far-future tick would shut a sender out). [`Agent::receive_guarded`] also refuses
//! frames of another tick ([`InboxError::Stale`]) before it asks the guard, so that the guard
//! only ever records ticks the receiver has reached.
//!
//! [`Agent::receive_guarded`]: crate::Agent::receive_guarded

use crate::error::InboxError;
use crate::msg::Header;

/// Sequence numbers per sender remembered below the newest one (the window of reordering that
/// is still admitted).
pub const REPLAY_WINDOW: u32 = 64;

/// How far a sender's `seq` may move ahead of the newest one admitted from it, per tick
/// elapsed (see the [module documentation](self)): 4096, above the messages of 50 ADMM rounds
/// with 80 neighbours.
pub const MAX_SEQ_JUMP: u32 = 4096;

/// How near a sender stands to the receiver, for the guard's room (see
/// [Capacity and eviction](self#capacity-and-eviction)): ordered, a smaller value is nearer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Proximity(u32);

impl Proximity {
    /// Concerns the receiver and is never given up for another sender (a neighbour of this
    /// tick; what [`ReplayGuard::admit`] assumes).
    pub const NEAREST: Self = Proximity(0);
    /// Concerns the receiver, but gives way to any sender at a known distance (a state that
    /// does not decode, which the inbox then refuses).
    pub const FARTHEST: Self = Proximity(u32::MAX - 1);
    /// A stranger (see [Strangers](self#strangers)): farther than any sender that concerns the
    /// receiver.
    pub const STRANGER: Self = Proximity(u32::MAX);

    /// A sender that concerns the receiver at squared distance `distance_sq` (square metres):
    /// rounded to `f32`, whose bits order like the values for positive numbers. Zero is
    /// [`Proximity::NEAREST`]; a NaN is [`Proximity::FARTHEST`].
    pub fn at_distance_sq(distance_sq: f64) -> Self {
        let d = distance_sq as f32;
        if d > 0.0 {
            // +inf is 0x7f80_0000, below FARTHEST.
            Proximity(d.to_bits())
        } else if d.is_nan() {
            Self::FARTHEST
        } else {
            Self::NEAREST
        }
    }

    /// True for [`Proximity::STRANGER`].
    pub const fn is_stranger(self) -> bool {
        self.0 == u32::MAX
    }
}

/// Senders evicted in `tick` for nearer ones (rule 2 of the
/// [eviction](self#capacity-and-eviction)): a Bloom filter of one hash over 128 bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Displaced {
    tick: u32,
    bits: u128,
}

impl Displaced {
    /// The bit of `sender` (Fibonacci hashing: consecutive ids fall on different bits).
    const fn bit(sender: u16) -> u128 {
        1 << ((sender as u32).wrapping_mul(0x9E37_79B1) >> 25)
    }

    /// Whether a frame of `sender` at `tick` may be of a sender displaced at this set's tick.
    const fn holds(&self, sender: u16, tick: u32) -> bool {
        tick <= self.tick && self.bits & Self::bit(sender) != 0
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Entry {
    sender: u16,
    /// Newest tick admitted.
    tick: u32,
    /// Largest seq admitted in `tick`.
    seq: u32,
    /// Bit `k`: `seq - k` was admitted in `tick`.
    window: u64,
    /// The nearest the sender stood in `tick`: the farthest entry gives way when the table is
    /// full.
    proximity: Proximity,
}

impl Entry {
    const EMPTY: Self = Entry {
        sender: 0,
        tick: 0,
        seq: 0,
        window: 0,
        proximity: Proximity::STRANGER,
    };

    /// Admits `(tick, seq)` of this entry's sender and records it, or refuses it (the rule
    /// of the [module documentation](self)).
    fn check(&mut self, tick: u32, seq: u32) -> Result<(), InboxError> {
        let sender = self.sender;
        let ahead = seq.wrapping_sub(self.seq);
        let allowed = MAX_SEQ_JUMP.saturating_mul(tick.saturating_sub(self.tick).max(1));
        if ahead < 1 << 31 && ahead > allowed {
            return Err(InboxError::SeqJump { sender, seq });
        }
        if tick > self.tick {
            // A later tick (also a rebooted sender whose seq restarted): the window restarts.
            (self.tick, self.seq, self.window) = (tick, seq, 1);
            return Ok(());
        }
        if tick < self.tick {
            return Err(InboxError::Replayed { sender, tick, seq });
        }
        if ahead == 0 {
            return Err(InboxError::Duplicate { sender, seq });
        }
        if ahead < 1 << 31 {
            self.window = if ahead >= REPLAY_WINDOW {
                1
            } else {
                (self.window << ahead) | 1
            };
            self.seq = seq;
            return Ok(());
        }
        let behind = self.seq.wrapping_sub(seq);
        if behind >= REPLAY_WINDOW {
            return Err(InboxError::Replayed { sender, tick, seq });
        }
        let bit = 1u64 << behind;
        if self.window & bit != 0 {
            return Err(InboxError::Duplicate { sender, seq });
        }
        self.window |= bit;
        Ok(())
    }
}

/// Per-sender replay and duplicate protection with a fixed table of `SENDERS` senders (about
/// 24 bytes each); see the [module documentation](self) for the rule and the eviction.
#[derive(Clone, Debug)]
pub struct ReplayGuard<const SENDERS: usize> {
    entries: [Entry; SENDERS],
    len: usize,
    /// Frames of senders not in the table must have a tick above this (the newest tick of any
    /// evicted entry), `None` before the first eviction.
    floor: Option<u32>,
    /// Senders displaced for nearer ones, `None` before the first.
    displaced: Option<Displaced>,
    evictions: u32,
}

impl<const SENDERS: usize> Default for ReplayGuard<SENDERS> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const SENDERS: usize> ReplayGuard<SENDERS> {
    /// An empty guard.
    pub const fn new() -> Self {
        const { assert!(SENDERS >= 1, "a replay guard needs room for one sender") };
        ReplayGuard {
            entries: [Entry::EMPTY; SENDERS],
            len: 0,
            floor: None,
            displaced: None,
            evictions: 0,
        }
    }

    /// Admits the frame of `header` and records it, or refuses it with
    /// [`InboxError::Replayed`], [`InboxError::Duplicate`], [`InboxError::SeqJump`] or
    /// [`InboxError::GuardFull`] (nothing is recorded then). The sender counts as
    /// [`Proximity::NEAREST`] ([`ReplayGuard::admit_at`]).
    pub fn admit(&mut self, header: &Header) -> Result<(), InboxError> {
        self.admit_at(header, Proximity::NEAREST)
    }

    /// [`ReplayGuard::admit`] for a sender at `proximity` to the receiver: when the table is
    /// full of this tick's senders, the farthest gives way to a nearer one, and a stranger's
    /// frame passes unrecorded (see [Capacity and eviction](self#capacity-and-eviction)).
    pub fn admit_at(&mut self, header: &Header, proximity: Proximity) -> Result<(), InboxError> {
        let (sender, tick, seq) = (header.sender, header.tick, header.seq);
        let found = self.entries[..self.len]
            .iter()
            .position(|e| e.sender == sender);
        let Some(i) = found else {
            return self.insert(sender, tick, seq, proximity);
        };
        let e = &mut self.entries[i];
        let newest = e.tick;
        e.check(tick, seq)?;
        // The standing of the entry's newest tick: refreshed when a later tick restarts it.
        e.proximity = if e.tick > newest {
            proximity
        } else {
            e.proximity.min(proximity)
        };
        Ok(())
    }

    /// A sender not in the table: checked against the floor and the displaced senders, then
    /// given an entry (a free one, the oldest-tick one if older than this frame, or the
    /// farthest one if this sender is nearer).
    fn insert(
        &mut self,
        sender: u16,
        tick: u32,
        seq: u32,
        proximity: Proximity,
    ) -> Result<(), InboxError> {
        if self.floor.is_some_and(|floor| tick <= floor) {
            return Err(InboxError::Replayed { sender, tick, seq });
        }
        if self.displaced.is_some_and(|d| d.holds(sender, tick)) {
            return Err(InboxError::GuardFull { sender });
        }
        let entry = Entry {
            sender,
            tick,
            seq,
            window: 1,
            proximity,
        };
        if self.len < SENDERS {
            self.entries[self.len] = entry;
            self.len += 1;
            return Ok(());
        }
        match self.room_for(&entry) {
            Ok(k) => {
                self.evictions = self.evictions.wrapping_add(1);
                self.entries[k] = entry;
                Ok(())
            }
            // A stranger's frame changes nothing a replay could undo: it passes unrecorded.
            Err(_) if proximity.is_stranger() => Ok(()),
            Err(e) => Err(e),
        }
    }

    /// The entry of a full table that `entry` takes (rules 1 and 2), recording what the
    /// eviction leaves behind (the floor, a displaced sender), or [`InboxError::GuardFull`]
    /// (rule 3).
    fn room_for(&mut self, entry: &Entry) -> Result<usize, InboxError> {
        let oldest = (0..SENDERS)
            .min_by_key(|&k| (self.entries[k].tick, k))
            .unwrap_or(0);
        let evicted = self.entries[oldest].tick;
        if evicted < entry.tick {
            self.floor = Some(self.floor.map_or(evicted, |f| f.max(evicted)));
            return Ok(oldest);
        }
        let farthest = (0..SENDERS)
            .max_by_key(|&k| (self.entries[k].proximity, core::cmp::Reverse(k)))
            .unwrap_or(0);
        let far = self.entries[farthest];
        if entry.proximity >= far.proximity {
            return Err(InboxError::GuardFull {
                sender: entry.sender,
            });
        }
        if !far.proximity.is_stranger() {
            self.displace(far.sender, far.tick);
        }
        Ok(farthest)
    }

    /// Records `sender`, evicted while heard in `tick`, among the displaced senders.
    fn displace(&mut self, sender: u16, tick: u32) {
        let bit = Displaced::bit(sender);
        self.displaced = Some(match self.displaced {
            Some(d) if tick > d.tick => {
                // The old set's senders are covered by the floor from now on.
                self.floor = Some(self.floor.map_or(d.tick, |f| f.max(d.tick)));
                Displaced { tick, bits: bit }
            }
            Some(d) => Displaced {
                tick: d.tick,
                bits: d.bits | bit,
            },
            None => Displaced { tick, bits: bit },
        });
    }

    /// The newest `(tick, seq)` admitted from `sender`, if it is in the table.
    pub fn newest(&self, sender: u16) -> Option<(u32, u32)> {
        self.entries[..self.len]
            .iter()
            .find(|e| e.sender == sender)
            .map(|e| (e.tick, e.seq))
    }

    /// Senders in the table.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when no sender is in the table.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Entries evicted so far to make room (wraps).
    pub fn evictions(&self) -> u32 {
        self.evictions
    }

    /// Forgets every sender and the floor (a receiver that reboots starts from this state; it
    /// may then admit again a frame of the current tick that it admitted before the reboot,
    /// which its reset inbox has not seen either).
    pub fn clear(&mut self) {
        self.len = 0;
        self.floor = None;
        self.displaced = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn h(sender: u16, tick: u32, seq: u32) -> Header {
        Header::new(sender, tick, 0, seq)
    }

    #[test]
    fn in_order_reordered_duplicate_and_replayed() {
        let mut g = ReplayGuard::<4>::new();
        for seq in 0..10 {
            assert_eq!(g.admit(&h(1, 5, seq)), Ok(()));
        }
        assert_eq!(
            g.admit(&h(1, 5, 9)),
            Err(InboxError::Duplicate { sender: 1, seq: 9 })
        );
        assert_eq!(
            g.admit(&h(1, 5, 3)),
            Err(InboxError::Duplicate { sender: 1, seq: 3 })
        );
        // Reordered: 12 before 11, both admitted once.
        assert_eq!(g.admit(&h(1, 5, 12)), Ok(()));
        assert_eq!(g.admit(&h(1, 5, 11)), Ok(()));
        assert!(g.admit(&h(1, 5, 11)).is_err());
        // Older than the window.
        assert_eq!(g.admit(&h(1, 5, 12 + REPLAY_WINDOW)), Ok(()));
        assert_eq!(
            g.admit(&h(1, 5, 12)),
            Err(InboxError::Replayed {
                sender: 1,
                tick: 5,
                seq: 12
            })
        );
        // An earlier tick, whatever its seq.
        assert_eq!(
            g.admit(&h(1, 4, 1000)),
            Err(InboxError::Replayed {
                sender: 1,
                tick: 4,
                seq: 1000
            })
        );
        // Other senders are independent.
        assert_eq!(g.admit(&h(2, 5, 3)), Ok(()));
        assert_eq!(g.newest(1), Some((5, 12 + REPLAY_WINDOW)));
    }

    #[test]
    fn a_rebooted_sender_is_heard_from_its_next_tick() {
        let mut g = ReplayGuard::<2>::new();
        for seq in 100..110 {
            assert_eq!(g.admit(&h(7, 20, seq)), Ok(()));
        }
        // Rebooted within tick 20: seq 0 again, refused until tick 21.
        assert!(matches!(
            g.admit(&h(7, 20, 0)),
            Err(InboxError::Replayed { .. })
        ));
        assert_eq!(g.admit(&h(7, 21, 0)), Ok(()));
        assert_eq!(g.admit(&h(7, 21, 1)), Ok(()));
        // Its frames from before the reboot are replays now.
        assert!(matches!(
            g.admit(&h(7, 20, 109)),
            Err(InboxError::Replayed { .. })
        ));
        assert!(matches!(
            g.admit(&h(7, 21, 1)),
            Err(InboxError::Duplicate { .. })
        ));
    }

    #[test]
    fn a_far_jump_is_refused_and_does_not_move_the_window() {
        let mut g = ReplayGuard::<4>::new();
        g.admit(&h(1, 5, 10)).unwrap();
        let far = 10 + (1 << 20);
        assert_eq!(
            g.admit(&h(1, 5, far)),
            Err(InboxError::SeqJump {
                sender: 1,
                seq: far
            })
        );
        // The genuine next frames are still admitted, up to the cap ahead.
        assert_eq!(g.admit(&h(1, 5, 11)), Ok(()));
        assert_eq!(g.admit(&h(1, 5, 11 + MAX_SEQ_JUMP)), Ok(()));
        // Later ticks: the cap per tick elapsed; backwards (a reboot) is admitted.
        let s = 11 + MAX_SEQ_JUMP;
        assert!(matches!(
            g.admit(&h(1, 6, s + 2 * MAX_SEQ_JUMP)),
            Err(InboxError::SeqJump { .. })
        ));
        assert_eq!(g.admit(&h(1, 7, s + 2 * MAX_SEQ_JUMP)), Ok(()));
        assert_eq!(g.admit(&h(1, 8, 0)), Ok(()));
    }

    #[test]
    fn strangers_give_way_and_pass_unrecorded_when_full() {
        let mut g = ReplayGuard::<2>::new();
        // Two strangers fill the table; they are checked while they hold their entries.
        assert_eq!(g.admit_at(&h(10, 3, 0), Proximity::STRANGER), Ok(()));
        assert_eq!(g.admit_at(&h(11, 3, 0), Proximity::STRANGER), Ok(()));
        assert!(matches!(
            g.admit_at(&h(10, 3, 0), Proximity::STRANGER),
            Err(InboxError::Duplicate { .. })
        ));
        // A third stranger of the same tick passes unrecorded (no GuardFull).
        assert_eq!(g.admit_at(&h(12, 3, 0), Proximity::STRANGER), Ok(()));
        assert_eq!(g.newest(12), None);
        // Senders that concern the receiver take the strangers' entries, without a floor.
        assert_eq!(g.admit_at(&h(1, 3, 0), Proximity::NEAREST), Ok(()));
        assert_eq!(g.admit_at(&h(2, 3, 0), Proximity::NEAREST), Ok(()));
        assert_eq!((g.newest(1), g.newest(2)), (Some((3, 0)), Some((3, 0))));
        assert_eq!(g.evictions(), 2);
        // Now full of senders that concern it: a third one is refused, a stranger passes.
        assert_eq!(
            g.admit_at(&h(3, 3, 0), Proximity::NEAREST),
            Err(InboxError::GuardFull { sender: 3 })
        );
        assert_eq!(g.admit_at(&h(13, 3, 0), Proximity::STRANGER), Ok(()));
        // A stranger that turns out to concern the receiver is no longer one.
        let mut g = ReplayGuard::<1>::new();
        assert_eq!(g.admit_at(&h(10, 3, 0), Proximity::STRANGER), Ok(()));
        assert_eq!(g.admit_at(&h(10, 3, 1), Proximity::NEAREST), Ok(()));
        assert_eq!(
            g.admit_at(&h(1, 3, 0), Proximity::NEAREST),
            Err(InboxError::GuardFull { sender: 1 })
        );
    }

    #[test]
    fn the_farthest_gives_way_and_is_displaced_for_the_tick() {
        let at = |d: f64| Proximity::at_distance_sq(d * d);
        let mut g = ReplayGuard::<2>::new();
        assert_eq!(g.admit_at(&h(1, 3, 0), at(1.5)), Ok(()));
        assert_eq!(g.admit_at(&h(2, 3, 0), at(0.5)), Ok(()));
        // As far as the farthest: refused, nobody evicted.
        assert_eq!(
            g.admit_at(&h(3, 3, 0), at(1.5)),
            Err(InboxError::GuardFull { sender: 3 })
        );
        // Nearer: sender 1 (1.5 m) gives way, never sender 2 (0.5 m).
        assert_eq!(g.admit_at(&h(3, 3, 0), at(1.0)), Ok(()));
        assert_eq!((g.newest(1), g.newest(2)), (None, Some((3, 0))));
        assert_eq!(g.evictions(), 1);
        // The displaced sender's frames of this tick are refused, old and new alike, so its
        // lost window cannot be replayed into; the frame that was admitted stays a replay.
        assert_eq!(
            g.admit_at(&h(1, 3, 0), at(0.1)),
            Err(InboxError::GuardFull { sender: 1 })
        );
        assert_eq!(
            g.admit_at(&h(1, 3, 7), at(0.1)),
            Err(InboxError::GuardFull { sender: 1 })
        );
        // A stranger never displaces anyone; it passes unrecorded.
        assert_eq!(g.admit_at(&h(9, 3, 0), Proximity::STRANGER), Ok(()));
        assert_eq!(g.newest(9), None);
        // Next tick: sender 1 is heard again (taking the oldest entry; the floor becomes 3).
        assert_eq!(g.admit_at(&h(1, 4, 8), at(1.5)), Ok(()));
        assert!(matches!(
            g.admit_at(&h(1, 3, 0), at(1.5)),
            Err(InboxError::Replayed { .. })
        ));
        // A later displacement starts a new set; the old one is covered by the floor.
        assert_eq!(g.admit_at(&h(2, 4, 1), at(0.5)), Ok(()));
        assert_eq!(g.admit_at(&h(4, 4, 0), at(0.2)), Ok(()));
        assert_eq!(g.newest(1), None);
        assert_eq!(
            g.admit_at(&h(1, 4, 9), at(0.1)),
            Err(InboxError::GuardFull { sender: 1 })
        );
        assert_eq!(g.admit_at(&h(3, 5, 0), at(0.1)), Ok(()));
    }

    #[test]
    fn the_standing_of_an_entry_is_its_nearest_in_its_newest_tick() {
        let at = |d: f64| Proximity::at_distance_sq(d * d);
        let mut g = ReplayGuard::<2>::new();
        // Heard first as a stranger, then at 0.5 m in the same tick: it holds its place.
        assert_eq!(g.admit_at(&h(1, 3, 0), Proximity::STRANGER), Ok(()));
        assert_eq!(g.admit_at(&h(1, 3, 1), at(0.5)), Ok(()));
        assert_eq!(g.admit_at(&h(2, 3, 0), at(1.0)), Ok(()));
        assert_eq!(g.admit_at(&h(3, 3, 0), at(0.7)), Ok(()));
        assert_eq!((g.newest(1), g.newest(2)), (Some((3, 1)), None));
        // A later tick restarts its standing: as a stranger it gives way to anyone near.
        assert_eq!(g.admit_at(&h(1, 4, 2), Proximity::STRANGER), Ok(()));
        assert_eq!(g.admit_at(&h(3, 4, 1), at(0.7)), Ok(()));
        assert_eq!(g.admit_at(&h(5, 4, 0), at(1.9)), Ok(()));
        assert_eq!(g.newest(1), None);
    }

    #[test]
    fn proximity_orders_like_distance() {
        let p = |d: f64| Proximity::at_distance_sq(d);
        assert!(p(0.0) == Proximity::NEAREST && p(-0.0) == Proximity::NEAREST);
        assert!(p(1e-30) < p(0.25) && p(0.25) < p(4.0) && p(4.0) < p(f64::INFINITY));
        assert!(p(f64::INFINITY) < Proximity::FARTHEST);
        assert_eq!(p(f64::NAN), Proximity::FARTHEST);
        assert!(Proximity::FARTHEST < Proximity::STRANGER);
        assert!(Proximity::STRANGER.is_stranger() && !Proximity::FARTHEST.is_stranger());
    }

    #[test]
    fn seq_may_wrap_within_a_tick() {
        let mut g = ReplayGuard::<1>::new();
        assert_eq!(g.admit(&h(1, 0, u32::MAX - 1)), Ok(()));
        assert_eq!(g.admit(&h(1, 0, u32::MAX)), Ok(()));
        assert_eq!(g.admit(&h(1, 0, 0)), Ok(()));
        assert_eq!(g.admit(&h(1, 0, 1)), Ok(()));
        assert!(g.admit(&h(1, 0, u32::MAX)).is_err());
        assert_eq!(g.newest(1), Some((0, 1)));
    }

    #[test]
    fn a_full_table_never_admits_a_replay() {
        let mut g = ReplayGuard::<2>::new();
        assert_eq!(g.admit(&h(1, 10, 0)), Ok(()));
        assert_eq!(g.admit(&h(2, 11, 0)), Ok(()));
        // Sender 3 at tick 11: sender 1 (tick 10) is evicted, the floor becomes 10.
        assert_eq!(g.admit(&h(3, 11, 0)), Ok(()));
        assert_eq!(g.evictions(), 1);
        assert_eq!(g.newest(1), None);
        // Sender 1's old frame cannot come back in.
        assert!(matches!(
            g.admit(&h(1, 10, 0)),
            Err(InboxError::Replayed { .. })
        ));
        // Sender 4 at tick 11: both entries were heard in tick 11, nobody is evicted.
        assert_eq!(
            g.admit(&h(4, 11, 0)),
            Err(InboxError::GuardFull { sender: 4 })
        );
        assert_eq!(g.evictions(), 1);
        // Replays of the senders kept are still caught.
        assert!(g.admit(&h(2, 11, 0)).is_err());
        assert!(g.admit(&h(3, 11, 0)).is_err());
        // Next tick: sender 1 is heard again (evicting sender 2 or 3, tick 11: floor 11).
        assert_eq!(g.admit(&h(1, 12, 5)), Ok(()));
        assert!(g.admit(&h(1, 12, 5)).is_err());
        assert_eq!(g.evictions(), 2);
    }

    #[test]
    fn clear_forgets_everything() {
        let mut g = ReplayGuard::<1>::new();
        assert_eq!(g.admit(&h(1, 3, 0)), Ok(()));
        assert_eq!(g.admit(&h(2, 4, 0)), Ok(()));
        assert_eq!(g.len(), 1);
        g.clear();
        assert!(g.is_empty());
        assert_eq!(g.admit(&h(1, 3, 0)), Ok(()));
    }
}
