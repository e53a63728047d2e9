//! Replay and duplicate protection with real agents: `Agent::receive_guarded` and a
//! `ReplayGuard`, including a sender that reboots (its state and sequence numbers reset).

mod common;

use common::{unicycle_cost, unicycle_ss};
use dss_core::msg::Message;
use dss_core::{Agent, AgentConfig, Encoding, InboxError, ReplayGuard, Unicycle};

const H: usize = 10;
const M: usize = 16;
const B: usize = 3;
const N: usize = 32;

type SmallAgent = Agent<f32, Unicycle, 3, 2, 0, B, H, M>;

fn agent(id: u16, goal: [f32; 2]) -> SmallAgent {
    let mut cost = unicycle_cost(goal);
    cost.agent_radius = 0.1;
    let mut config = AgentConfig::new(id, unicycle_ss(M, H, 1), 0.02);
    config.rounds = 2;
    config.seed = 1;
    Agent::new(Unicycle, cost, config).unwrap()
}

/// Delivers `ma` to `b` and `mb` to `a`, each through its agent's guard; both are admitted.
/// Returns `ma`.
fn exchange(
    a: &mut SmallAgent,
    b: &mut SmallAgent,
    ga: &mut ReplayGuard<4>,
    gb: &mut ReplayGuard<4>,
    [ma, mb]: [Message<N>; 2],
) -> Message<N> {
    assert_eq!(b.receive_guarded(&ma, gb), Ok(()));
    assert_eq!(a.receive_guarded(&mb, ga), Ok(()));
    ma
}

/// One tick of two agents: every message of `a` goes to `b` through the guard, and back.
/// Returns the messages `a` sent, in order.
fn tick(
    t: u32,
    a: &mut SmallAgent,
    b: &mut SmallAgent,
    ga: &mut ReplayGuard<4>,
    gb: &mut ReplayGuard<4>,
) -> Vec<Message<N>> {
    let mut sent = Vec::new();
    a.begin_tick(t, &[0.0, 0.0, 0.0]).unwrap();
    b.begin_tick(t, &[0.5, 0.0, 0.0]).unwrap();
    let states = [&mut *a, &mut *b].map(|x| x.state_message::<N>(Encoding::Plain).unwrap());
    sent.push(exchange(a, b, ga, gb, states));
    a.select_neighbours();
    b.select_neighbours();
    for round in 0..2u16 {
        let _ = a.local_update(round);
        let _ = b.local_update(round);
        let ca = a.copy_message::<N>(1, Encoding::Plain).unwrap().unwrap();
        let cb = b.copy_message::<N>(0, Encoding::Plain).unwrap().unwrap();
        sent.push(exchange(a, b, ga, gb, [ca, cb]));
        a.global_update();
        b.global_update();
        let globals = [&mut *a, &mut *b].map(|x| x.global_message::<N>(Encoding::Plain).unwrap());
        sent.push(exchange(a, b, ga, gb, globals));
        a.dual_update();
        b.dual_update();
    }
    sent
}

#[test]
fn duplicates_and_replays_are_refused_and_fresh_frames_admitted() {
    let (mut a, mut b) = (agent(0, [1.0, 0.0]), agent(1, [-1.0, 0.0]));
    let (mut ga, mut gb) = (ReplayGuard::<4>::new(), ReplayGuard::<4>::new());
    let first = tick(0, &mut a, &mut b, &mut ga, &mut gb);
    let second = tick(1, &mut a, &mut b, &mut ga, &mut gb);
    // Every message of this tick, again: duplicates.
    for m in &second {
        assert!(
            matches!(
                b.receive_guarded(m, &mut gb),
                Err(InboxError::Duplicate { sender: 0, .. })
            ),
            "{:?}",
            m.header
        );
    }
    // The previous tick's messages: stale before the guard is even asked ...
    for m in &first {
        assert!(matches!(
            b.receive_guarded(m, &mut gb),
            Err(InboxError::Stale { tick: 0 })
        ));
    }
    // ... and replays for the guard on its own.
    for m in &first {
        assert!(matches!(
            gb.admit(&m.header),
            Err(InboxError::Replayed { sender: 0, .. })
        ));
    }
    // Sequence numbers grow across the ticks.
    let seqs: Vec<u32> = first.iter().chain(&second).map(|m| m.header.seq).collect();
    assert!(seqs.windows(2).all(|w| w[0] < w[1]), "{seqs:?}");
}

#[test]
fn a_rebooted_sender_is_heard_again_and_its_old_frames_stay_refused() {
    let (mut a, mut b) = (agent(0, [1.0, 0.0]), agent(1, [-1.0, 0.0]));
    let (mut ga, mut gb) = (ReplayGuard::<4>::new(), ReplayGuard::<4>::new());
    let mut before = Vec::new();
    for t in 0..5 {
        before.extend(tick(t, &mut a, &mut b, &mut ga, &mut gb));
    }
    let last_seq = before.last().unwrap().header.seq;
    assert!(last_seq > 20);
    // Agent 0 reboots: a new agent, sequence numbers from 0, time from the host (tick 5).
    let mut a = agent(0, [1.0, 0.0]);
    let mut ga = ReplayGuard::<4>::new();
    let after = tick(5, &mut a, &mut b, &mut ga, &mut gb);
    assert_eq!(after[0].header.seq, 0);
    assert_eq!(gb.newest(0), Some((5, after.last().unwrap().header.seq)));
    // The old frames, replayed at tick 5, are refused: by tick (stale) in the agent, and by
    // the guard on its own even though their seqs are above the new ones.
    for m in &before {
        assert!(matches!(
            b.receive_guarded(m, &mut gb),
            Err(InboxError::Stale { .. })
        ));
        assert!(matches!(
            gb.admit(&m.header),
            Err(InboxError::Replayed { .. })
        ));
    }
    // A reboot within a tick: agent 0 restarts at tick 5 again (its seq at 0); refused as a
    // replay for the rest of tick 5, heard again at tick 6.
    let mut a = agent(0, [1.0, 0.0]);
    a.begin_tick(5, &[0.0, 0.0, 0.0]).unwrap();
    let again = a.state_message::<N>(Encoding::Plain).unwrap();
    assert_eq!(again.header.seq, 0);
    // (seq 0 of tick 5 was admitted from the first life: a duplicate to the guard.)
    assert!(matches!(
        b.receive_guarded(&again, &mut gb),
        Err(InboxError::Duplicate { .. } | InboxError::Replayed { .. })
    ));
    let older = Message {
        header: dss_core::msg::Header::new(0, 5, 0, 3),
        ..again.clone()
    };
    assert!(b.receive_guarded(&older, &mut gb).is_err());
    let mut ga = ReplayGuard::<4>::new();
    let next = tick(6, &mut a, &mut b, &mut ga, &mut gb);
    assert_eq!(next[0].header.seq, 1);
}

/// Agent 9 at the origin in tick 3 with a guard of two senders, and agents 0 to 2 at `(x, 0)`
/// (their goal) in tick 3 too.
fn receiver_and_three_senders(x: f32) -> (SmallAgent, ReplayGuard<2>, Vec<SmallAgent>) {
    let mut b = agent(9, [0.0, 0.0]);
    b.begin_tick(3, &[0.0, 0.0, 0.0]).unwrap();
    let mut senders: Vec<SmallAgent> = (0..3).map(|i| agent(i, [x, 0.0])).collect();
    for s in senders.iter_mut() {
        s.begin_tick(3, &[x, 0.0, 0.0]).unwrap();
    }
    (b, ReplayGuard::new(), senders)
}

/// Agent `id` in tick 3 at `(x, 0)`, its goal.
fn sender_at(id: u16, x: f32) -> SmallAgent {
    let mut s = agent(id, [x, 0.0]);
    s.begin_tick(3, &[x, 0.0, 0.0]).unwrap();
    s
}

#[test]
fn a_full_guard_gives_up_the_farthest_never_the_nearest() {
    let (mut b, mut gb, _) = receiver_and_three_senders(1.0);
    let state = |s: &mut SmallAgent| s.state_message::<N>(Encoding::Plain).unwrap();
    let (mut far, mut near) = (sender_at(0, 1.8), sender_at(1, 0.5));
    assert_eq!(b.receive_guarded(&state(&mut far), &mut gb), Ok(()));
    assert_eq!(b.receive_guarded(&state(&mut near), &mut gb), Ok(()));
    // A crowd farther away than both (forged states 1.9 m out, say) takes no room.
    for id in 20..30 {
        let m = state(&mut sender_at(id, 1.9));
        assert_eq!(
            b.receive_guarded(&m, &mut gb),
            Err(InboxError::GuardFull { sender: id })
        );
    }
    assert_eq!(gb.evictions(), 0);
    // A sender nearer than the farthest takes its entry; the nearest keeps its own.
    let mut mid = sender_at(2, 1.0);
    assert_eq!(b.receive_guarded(&state(&mut mid), &mut gb), Ok(()));
    assert_eq!(gb.newest(far.id()), None);
    assert!(gb.newest(near.id()).is_some());
    // The sender given up is refused for the rest of the tick (its window is lost, so its
    // frames of the tick cannot be told from replays); the others are still heard.
    assert_eq!(
        b.receive_guarded(&state(&mut far), &mut gb),
        Err(InboxError::GuardFull { sender: 0 })
    );
    assert_eq!(b.receive_guarded(&state(&mut near), &mut gb), Ok(()));
    assert_eq!(b.receive_guarded(&state(&mut mid), &mut gb), Ok(()));
    // Next tick it is heard again.
    b.begin_tick(4, &[0.0, 0.0, 0.0]).unwrap();
    far.begin_tick(4, &[1.8, 0.0, 0.0]).unwrap();
    assert_eq!(b.receive_guarded(&state(&mut far), &mut gb), Ok(()));
}

#[test]
fn guard_full_refuses_newcomers_of_the_same_tick_only() {
    let (mut b, mut gb, mut senders) = receiver_and_three_senders(1.0);
    let msgs: Vec<Message<N>> = senders
        .iter_mut()
        .map(|s| s.state_message::<N>(Encoding::Plain).unwrap())
        .collect();
    assert_eq!(b.receive_guarded(&msgs[0], &mut gb), Ok(()));
    assert_eq!(b.receive_guarded(&msgs[1], &mut gb), Ok(()));
    assert_eq!(
        b.receive_guarded(&msgs[2], &mut gb),
        Err(InboxError::GuardFull { sender: 2 })
    );
    // Next tick the oldest entry makes room.
    b.begin_tick(4, &[0.0, 0.0, 0.0]).unwrap();
    senders[2].begin_tick(4, &[1.0, 0.0, 0.0]).unwrap();
    let m = senders[2].state_message::<N>(Encoding::Plain).unwrap();
    assert_eq!(b.receive_guarded(&m, &mut gb), Ok(()));
    assert_eq!(gb.evictions(), 1);
    // The evicted sender's tick-3 frame stays refused by the guard (floor 3).
    assert!(matches!(
        gb.admit(&msgs[0].header),
        Err(InboxError::Replayed { .. })
    ));
}

#[test]
fn distant_strangers_do_not_fill_the_guard() {
    // Strangers (states from beyond the neighbour radius, globals of senders that are not
    // neighbours or candidates) never take room from senders that concern the agent, so a
    // crowd of distant senders cannot make it deaf (128 idle agents parked 30 m away would
    // otherwise fill a 128-sender guard before a head-on pair near each other is heard).
    let (mut b, mut gb, mut far) = receiver_and_three_senders(30.0);
    for s in far.iter_mut() {
        let m = s.state_message::<N>(Encoding::Plain).unwrap();
        assert!(b.proximity(&m).is_stranger(), "a state from 30 m away");
        assert_eq!(b.receive_guarded(&m, &mut gb), Ok(()), "heard, ignored");
        let g = s.global_message::<N>(Encoding::Plain).unwrap();
        assert!(b.proximity(&g).is_stranger(), "a stranger's global");
        assert_eq!(b.receive_guarded(&g, &mut gb), Ok(()));
    }
    // The first two strangers hold the table (their replays are refused while they do); the
    // third passed unrecorded.
    assert_eq!(gb.len(), 2);
    assert_eq!(gb.newest(far[2].id()), None);
    let mut near = [agent(5, [1.0, 0.0]), agent(6, [1.0, 0.0])];
    for s in near.iter_mut() {
        s.begin_tick(3, &[0.5, 0.0, 0.0]).unwrap();
        let m = s.state_message::<N>(Encoding::Plain).unwrap();
        assert!(!b.proximity(&m).is_stranger());
        assert_eq!(b.receive_guarded(&m, &mut gb), Ok(()));
        // A replay of a near sender's frame is still refused.
        assert_eq!(
            b.receive_guarded(&m, &mut gb),
            Err(InboxError::Duplicate {
                sender: s.id(),
                seq: m.header.seq
            })
        );
    }
    b.select_neighbours();
    assert_eq!(b.neighbours().collect::<Vec<_>>(), [5, 6]);
    // A neighbour's copy for another agent is checked (its sender is in the guard), not
    // taken.
    near[0].select_neighbours();
    let _ = near[0].local_update(0);
    let stranger_copy = Message::<N> {
        header: near[0].state_message::<N>(Encoding::Plain).unwrap().header,
        body: dss_core::msg::Body::Copy {
            subject: 6,
            x0: dss_core::msg::Values::Plain(heapless::Vec::from_slice(&[0.5, 0.0, 0.0]).unwrap()),
            controls: dss_core::msg::Values::Plain(heapless::Vec::new()),
        },
    };
    assert!(!b.proximity(&stranger_copy).is_stranger());
    assert_eq!(
        b.receive_guarded(&stranger_copy, &mut gb),
        Err(InboxError::NotForMe { subject: 6 })
    );
    assert!(matches!(
        b.receive_guarded(&stranger_copy, &mut gb),
        Err(InboxError::Duplicate { sender: 5, .. })
    ));
    assert_eq!(gb.len(), 2, "only the two near senders");
}
