//! Property tests of `TickSync`, the tick clock that a rebooted robot resynchronises with:
//! whatever headers it hears, a clock synced with the swarm moves on by exactly one tick a
//! period, an unsynced one runs nothing until it joins, and a quorum of the present always wins
//! over any number of replayed frames from the past.

use dss_core::msg::Header;
use dss_core::{SyncEvent, TickSync};
use proptest::prelude::*;

const SENDERS: usize = 8;

/// Periods of headers (sender, tick) from anywhere: other ticks, repeated senders, floods.
fn periods() -> impl Strategy<Value = Vec<Vec<(u16, u32)>>> {
    let header = (0u16..12, prop_oneof![0u32..50, any::<u32>()]);
    prop::collection::vec(prop::collection::vec(header, 0..20), 0..30)
}

fn hear(clock: &mut TickSync<SENDERS>, period: &[(u16, u32)]) {
    for &(sender, tick) in period {
        clock.hear(&Header::new(sender, tick, 0, 0));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn a_synced_clock_moves_on_by_one_a_period_whatever_it_hears(
        start in 0u32..1_000_000,
        quorum in 0u8..10,
        periods in periods(),
    ) {
        let mut clock = TickSync::<SENDERS>::synced(start, quorum, 5);
        for (k, period) in periods.iter().enumerate() {
            hear(&mut clock, period);
            prop_assert_eq!(clock.end_period(), SyncEvent::Ticked);
            prop_assert_eq!(clock.tick(), Some(start + k as u32 + 1));
        }
    }

    #[test]
    fn a_rebooted_clock_runs_nothing_until_it_joins_and_never_moves_back(
        quorum in 1u8..4,
        patience in 1u32..40,
        periods in periods(),
    ) {
        let mut clock = TickSync::<SENDERS>::rebooted(quorum, patience);
        let mut last: Option<u32> = None;
        for period in &periods {
            hear(&mut clock, period);
            let event = clock.end_period();
            match (event, clock.tick()) {
                (SyncEvent::Listening, None) => prop_assert!(last.is_none()),
                (SyncEvent::Listening, Some(_)) => prop_assert!(false, "listening but synced"),
                (_, None) => prop_assert!(false, "{:?} left it unsynced", event),
                (SyncEvent::Joined { heard } | SyncEvent::CaughtUp { heard }, Some(t)) => {
                    prop_assert_eq!(t, heard.saturating_add(1));
                    // The adopted tick was heard from at least `quorum` distinct senders (at it
                    // or later).
                    let mut senders: Vec<u16> = period
                        .iter()
                        .filter(|(_, tick)| *tick >= heard)
                        .map(|(s, _)| *s)
                        .collect();
                    senders.sort_unstable();
                    senders.dedup();
                    prop_assert!(senders.len() >= quorum as usize);
                }
                (SyncEvent::Ticked | SyncEvent::StartedAlone, Some(_)) => {}
            }
            if let (Some(before), Some(now)) = (last, clock.tick()) {
                prop_assert!(now > before || now == u32::MAX, "{} -> {}", before, now);
            }
            last = clock.tick().or(last);
        }
    }

    #[test]
    fn a_quorum_of_the_present_wins_over_replays_of_the_past(
        now in 1000u32..1_000_000,
        replays in prop::collection::vec((0u16..6, 0u32..1000), 0..40),
        order in any::<u64>(),
    ) {
        // Two genuine senders at tick `now`, among replayed frames of any earlier tick (from
        // other ids: the table holds every sender of the period).
        let mut heard: Vec<(u16, u32)> = replays;
        heard.push((100, now));
        heard.push((101, now));
        let k = (order % heard.len() as u64) as usize;
        heard.rotate_left(k);
        let mut clock = TickSync::<SENDERS>::rebooted(2, 10);
        hear(&mut clock, &heard);
        let distinct = {
            let mut s: Vec<u16> = heard.iter().map(|h| h.0).collect();
            s.sort_unstable();
            s.dedup();
            s.len()
        };
        prop_assert!(distinct <= SENDERS, "every sender of the period fits the table");
        prop_assert_eq!(clock.end_period(), SyncEvent::Joined { heard: now });
        prop_assert_eq!(clock.tick(), Some(now + 1));
    }
}
