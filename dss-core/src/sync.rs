//! Tick synchronisation: a robot's local tick clock, and how a robot that rebooted (its clock
//! back at 0) finds the swarm's tick again.
//!
//! Every message names its sender's tick, and a receiver takes only messages of its own tick
//! ([`InboxError::Stale`](crate::InboxError::Stale)), so a robot whose clock disagrees with its
//! neighbours' hears nobody and is heard by nobody. The host and the firmware of a swarm that
//! starts together give every robot the same tick; a robot that reboots starts over at 0.
//! A [`TickSync`] is that robot's clock:
//!
//! - it counts control periods ([`TickSync::end_period`] once a period);
//! - it takes the header of every frame that passed its checks (CRC, and the MAC where frames
//!   are authenticated; never an unchecked frame) through [`TickSync::hear`];
//! - **unsynced** (after [`TickSync::rebooted`]) it runs no tick and sends nothing: it listens.
//!   At the end of a period in which at least `quorum` distinct senders were heard at a tick
//!   `T` or later, it adopts the `quorum`-th highest tick heard and joins at the next period,
//!   as tick `T + 1`: it sits out the rest of the period it learnt the tick in, since it missed
//!   that tick's discovery;
//! - **synced**, it runs tick [`TickSync::tick`] and moves on by one each period. A clock that
//!   started on its own (no quorum within `patience`) jumps forward to a quorum's later tick
//!   when it hears one, once; a clock synced with the swarm never jumps (a holder of the swarm
//!   key could otherwise move the ticks of everyone in its range). No clock moves back: a frame
//!   of an earlier tick is a late or a replayed one.
//!
//! Why the `quorum`-th highest tick: frames replayed from the past (a genuine frame recorded
//! and sent again carries its old tick, and passes the MAC; a rebooted robot's replay guard is
//! empty) can only claim older ticks, so with `quorum` genuine senders in range the adopted
//! tick is the swarm's. A quorum of 2 needs two robots in range; `quorum` 1 trusts any single
//! sender, which a holder of the swarm key can then move. A robot that hears no quorum for
//! `patience` periods starts on its own at its period count (a robot alone still drives), and
//! catches up when it meets a quorum.
//!
//! It holds the newest tick of at most `SENDERS` distinct senders per period; senders beyond
//! that in one period are not counted (the quorum is small, so a few suffice).

use crate::msg::Header;

/// What a period's end did to the clock ([`TickSync::end_period`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SyncEvent {
    /// Synced: the next tick is the one after the last.
    Ticked,
    /// Unsynced: no quorum heard yet.
    Listening,
    /// Joined the swarm's tick (a quorum heard at `heard`): the next tick is `heard + 1`.
    Joined {
        /// The tick the quorum was heard at.
        heard: u32,
    },
    /// Started alone and behind: a quorum was heard at `heard`, later than the clock's tick;
    /// the next tick is `heard + 1`.
    CaughtUp {
        /// The tick the quorum was heard at.
        heard: u32,
    },
    /// No quorum within `patience` periods: started on its own at its period count.
    StartedAlone,
}

/// A robot's tick clock (see the [module](self)): synced, or listening for a quorum of
/// `quorum` distinct senders after a reboot.
#[derive(Clone, Debug)]
pub struct TickSync<const SENDERS: usize> {
    /// The tick of the current period (synced), or the periods counted since power-on.
    tick: u32,
    synced: bool,
    /// Synced by starting on its own: it may still catch up with a quorum.
    alone: bool,
    quorum: u8,
    patience: u32,
    /// Periods listened without a quorum.
    waited: u32,
    /// This period: the newest tick heard from each sender.
    heard: heapless::Vec<(u16, u32), SENDERS>,
}

impl<const SENDERS: usize> TickSync<SENDERS> {
    const CAPACITY_OK: () = assert!(SENDERS > 0, "a TickSync must hold at least one sender");

    /// A clock at `tick`, synced (a swarm that starts together). `quorum` is clamped to
    /// `1..=SENDERS`.
    pub const fn synced(tick: u32, quorum: u8, patience: u32) -> Self {
        #[allow(clippy::let_unit_value)]
        let () = Self::CAPACITY_OK;
        TickSync {
            tick,
            synced: true,
            alone: false,
            quorum: clamp_quorum(quorum, SENDERS),
            patience,
            waited: 0,
            heard: heapless::Vec::new(),
        }
    }

    /// A clock just after power-on: unsynced, listening for a quorum.
    pub const fn rebooted(quorum: u8, patience: u32) -> Self {
        let mut clock = Self::synced(0, quorum, patience);
        clock.synced = false;
        clock
    }

    /// The tick to run this period; `None` while unsynced (listen, send nothing).
    pub const fn tick(&self) -> Option<u32> {
        if self.synced {
            Some(self.tick)
        } else {
            None
        }
    }

    /// Whether the clock runs ticks.
    pub const fn is_synced(&self) -> bool {
        self.synced
    }

    /// The quorum of distinct senders it adopts a tick from.
    pub const fn quorum(&self) -> u8 {
        self.quorum
    }

    /// Takes the header of a frame heard this period that passed its checks.
    pub fn hear(&mut self, header: &Header) {
        if let Some(entry) = self.heard.iter_mut().find(|(s, _)| *s == header.sender) {
            entry.1 = entry.1.max(header.tick);
        } else {
            // Full: the sender is not counted this period (see the module docs).
            let _ = self.heard.push((header.sender, header.tick));
        }
    }

    /// The highest tick at least `quorum` of this period's senders were heard at or after.
    fn quorum_tick(&mut self) -> Option<u32> {
        let q = self.quorum as usize;
        if self.heard.len() < q {
            return None;
        }
        self.heard
            .sort_unstable_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        Some(self.heard[q - 1].1)
    }

    /// Ends a control period: adopts a quorum's tick where the rules (see the
    /// [module](self)) say so, moves the clock on by one period, and forgets the period's
    /// senders.
    pub fn end_period(&mut self) -> SyncEvent {
        let quorum = self.quorum_tick();
        self.heard.clear();
        let event = match (self.synced, quorum) {
            (true, Some(heard)) if self.alone && heard > self.tick => SyncEvent::CaughtUp { heard },
            (true, _) => SyncEvent::Ticked,
            (false, Some(heard)) => SyncEvent::Joined { heard },
            (false, None) if self.waited + 1 >= self.patience => SyncEvent::StartedAlone,
            (false, None) => SyncEvent::Listening,
        };
        match event {
            SyncEvent::CaughtUp { heard } | SyncEvent::Joined { heard } => {
                self.tick = heard.saturating_add(1);
                self.synced = true;
                self.alone = false;
                self.waited = 0;
            }
            SyncEvent::Ticked => self.tick = self.tick.saturating_add(1),
            SyncEvent::StartedAlone => {
                self.tick = self.tick.saturating_add(1);
                self.synced = true;
                self.alone = true;
                self.waited = 0;
            }
            SyncEvent::Listening => {
                self.tick = self.tick.saturating_add(1);
                self.waited += 1;
            }
        }
        event
    }
}

const fn clamp_quorum(quorum: u8, senders: usize) -> u8 {
    let max = if senders > u8::MAX as usize {
        u8::MAX
    } else {
        senders as u8
    };
    if quorum == 0 {
        1
    } else if quorum > max {
        max
    } else {
        quorum
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use SyncEvent::{CaughtUp, Joined, Listening, StartedAlone, Ticked};

    /// One period of a script: the frames heard as (sender, tick), what its end does, and the
    /// clock's tick after it.
    type Period<'a> = (&'a [(u16, u32)], SyncEvent, Option<u32>);

    /// Runs `clock` through `periods`.
    fn script<const C: usize>(mut clock: TickSync<C>, periods: &[Period]) {
        for (k, &(heard, event, tick)) in periods.iter().enumerate() {
            for &(sender, t) in heard {
                clock.hear(&Header::new(sender, t, 0, 0));
            }
            assert_eq!(clock.end_period(), event, "period {k}");
            assert_eq!(clock.tick(), tick, "period {k}");
        }
    }

    #[test]
    fn synced_clock_counts_periods() {
        assert_eq!(TickSync::<4>::synced(7, 2, 10).tick(), Some(7));
        script(
            TickSync::<4>::synced(7, 2, 10),
            &[(&[(1, 7), (2, 7)], Ticked, Some(8))],
        );
    }

    #[test]
    fn rebooted_clock_joins_after_a_quorum_and_sits_out_that_period() {
        assert_eq!(TickSync::<4>::rebooted(2, 10).tick(), None);
        script(
            TickSync::<4>::rebooted(2, 10),
            &[
                // One sender, twice, is not a quorum.
                (&[(1, 40), (1, 40)], Listening, None),
                (&[(1, 41), (3, 41)], Joined { heard: 41 }, Some(42)),
            ],
        );
    }

    #[test]
    fn replayed_old_ticks_neither_win_over_the_present_nor_move_a_synced_clock() {
        script(
            TickSync::<8>::rebooted(2, 10),
            &[
                // Two replayed frames of tick 5 and a late one, then the swarm at tick 90.
                (
                    &[(4, 5), (5, 5), (6, 89), (1, 90), (2, 90)],
                    Joined { heard: 90 },
                    Some(91),
                ),
                // Synced: an earlier tick never moves the clock back, nor a later one forward.
                (&[(4, 5), (5, 5)], Ticked, Some(92)),
                (&[(4, 500), (5, 500)], Ticked, Some(93)),
            ],
        );
    }

    #[test]
    fn alone_it_starts_on_its_own_and_catches_up_once() {
        script(
            TickSync::<4>::rebooted(2, 3),
            &[
                (&[], Listening, None),
                (&[], Listening, None),
                (&[], StartedAlone, Some(3)),
                (&[(1, 200), (2, 201)], CaughtUp { heard: 200 }, Some(201)),
                // Caught up, it is synced with the swarm and never jumps again.
                (&[(1, 900), (2, 900)], Ticked, Some(202)),
            ],
        );
    }

    #[test]
    fn quorum_is_clamped_and_a_full_table_counts_the_first_senders() {
        assert_eq!(TickSync::<2>::rebooted(9, 1).quorum(), 2);
        assert_eq!(TickSync::<2>::rebooted(0, 1).quorum(), 1);
        let heard: &[(u16, u32)] = &[(1, 10), (2, 11), (3, 12)];
        script(
            TickSync::<2>::rebooted(2, 10),
            &[(heard, Joined { heard: 10 }, Some(11))],
        );
    }

    #[test]
    fn ticks_saturate() {
        let max = u32::MAX;
        script(
            TickSync::<2>::rebooted(1, 10),
            &[
                (&[(1, max)], Joined { heard: max }, Some(max)),
                (&[], Ticked, Some(max)),
            ],
        );
    }
}
