//! A swarm run split over several processes (ranks): each steps the cores of one block of
//! agents, and the radio is the same seeded model on every rank (docs/mpi.md).
//!
//! Partition: static blocks of consecutive agent ids ([`block`]); rank `r` of `P` steps agents
//! `r * N / P` to `(r + 1) * N / P - 1`. The channel draws its randomness from one stream in
//! sending order (channel.rs), so no rank can draw for its own senders alone without changing
//! the single-process result. Instead every rank runs the whole channel: in each exchange the
//! ranks swap the frames their agents sent ([`Group::all_gather`]), and every rank hands all of
//! them to its copy of the radio in agent order, exactly as one process does. The copies draw
//! the same numbers in the same order, so the run is the one-process run whatever the number
//! of ranks; each rank then reassembles only its own receivers and drops what is due to the
//! others ([`Transport::skip`]), and the counts its receivers make are summed over the ranks.

use super::{Delivered, RadioCounters, Transport};
use std::ops::Range;

/// The processes a run is split over. Every method that exchanges data is collective: every
/// rank calls it at the same point of the run.
pub trait Group: Sync {
    /// This process's rank, `0..size()`.
    fn rank(&self) -> usize;
    /// Number of ranks.
    fn size(&self) -> usize;
    /// Every rank's `bytes`, in rank order (collective).
    fn all_gather(&self, bytes: &[u8]) -> Vec<Vec<u8>>;
}

/// The agents rank `rank` of `size` steps: the `rank`-th of `size` blocks of consecutive ids,
/// as equal as they can be (the first `agents % size` blocks hold one more).
pub fn block(agents: usize, rank: usize, size: usize) -> Range<usize> {
    let start = |r: usize| r * (agents / size) + r.min(agents % size);
    start(rank)..start(rank + 1)
}

/// Little-endian fields one after another, for what the ranks swap.
#[derive(Default)]
pub struct Writer(pub Vec<u8>);

impl Writer {
    /// Appends a `u32`.
    pub fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    /// Appends a `u64`.
    pub fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    /// Appends an `f32`, bit for bit.
    pub fn f32(&mut self, v: f32) {
        self.u32(v.to_bits());
    }
    /// Appends an `f64`, bit for bit.
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    /// Appends a length-prefixed byte string.
    pub fn bytes(&mut self, v: &[u8]) {
        self.u32(v.len() as u32);
        self.0.extend_from_slice(v);
    }
}

/// Reads what a [`Writer`] wrote, in the same order. The bytes come from another rank of the
/// same program, so a short read is a bug and panics.
pub struct Reader<'a>(&'a [u8]);

impl<'a> Reader<'a> {
    /// A reader of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Reader(bytes)
    }
    /// Whether everything was read.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
    fn take(&mut self, n: usize) -> &'a [u8] {
        let (head, tail) = self.0.split_at(n);
        self.0 = tail;
        head
    }
    /// Reads a `u32`.
    pub fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take(4).try_into().expect("4 bytes"))
    }
    /// Reads a `u64`.
    pub fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take(8).try_into().expect("8 bytes"))
    }
    /// Reads an `f32`.
    pub fn f32(&mut self) -> f32 {
        f32::from_bits(self.u32())
    }
    /// Reads an `f64`.
    pub fn f64(&mut self) -> f64 {
        f64::from_bits(self.u64())
    }
    /// Reads a length-prefixed byte string.
    pub fn bytes(&mut self) -> &'a [u8] {
        let n = self.u32() as usize;
        self.take(n)
    }
}

/// Every rank's `local` items gathered in rank order: each rank writes its own with `write`,
/// and every rank reads them all back with `read` (agent order, for blocks of [`block`]).
pub fn gather<T>(
    group: &dyn Group,
    local: &[T],
    write: impl Fn(&mut Writer, &T),
    read: impl Fn(&mut Reader) -> T,
) -> Vec<T> {
    let mut w = Writer::default();
    for item in local {
        write(&mut w, item);
    }
    let mut all = Vec::new();
    for part in group.all_gather(&w.0) {
        let mut r = Reader::new(&part);
        while !r.is_empty() {
            all.push(read(&mut r));
        }
    }
    all
}

/// The counters a receiver's reassembly keeps (the rest are the senders' side, the same on
/// every rank), as `u64`s in a fixed order.
fn reception_fields(c: &RadioCounters) -> [u64; 7] {
    [
        c.delivered,
        c.corrupted,
        c.injected_delivered,
        c.messages_delivered,
        c.duplicate_fragments,
        c.rejected_corrupt,
        c.rejected_fragments,
    ]
}

/// A transport on every rank of a [`Group`]: it sends the frames of this rank's agents
/// (`mine`) to every rank at the end of each exchange phase, puts every rank's frames on its
/// copy of the radio `inner` in agent order, and reads only this rank's receivers.
pub struct Ranked<'g> {
    inner: Box<dyn Transport + Send>,
    group: &'g dyn Group,
    mine: Range<usize>,
    agents: usize,
    /// The agents' true positions for this tick's sends ([`Transport::at_positions`], which
    /// the swarm calls every tick: a rank with no sender in a phase still puts the others'
    /// frames on its radio).
    positions: Vec<[f64; 3]>,
    /// This rank's agents' frames of the phase: sender, then the frame.
    outbox: Writer,
    /// What this rank exchanged: calls, and bytes it sent to the group.
    exchanges: u64,
    bytes_out: u64,
}

impl<'g> Ranked<'g> {
    /// The transport of this rank's agents `mine` (of `agents`) over `inner`.
    pub fn new(
        inner: Box<dyn Transport + Send>,
        group: &'g dyn Group,
        mine: Range<usize>,
        agents: usize,
    ) -> Self {
        Ranked {
            inner,
            group,
            mine,
            agents,
            positions: Vec::new(),
            outbox: Writer::default(),
            exchanges: 0,
            bytes_out: 0,
        }
    }

    /// Exchange phases so far and the frame bytes this rank sent to the group in them.
    pub fn traffic(&self) -> (u64, u64) {
        (self.exchanges, self.bytes_out)
    }
}

impl Transport for Ranked<'_> {
    /// Holds the frame for the end of the phase, when every rank's frames go on the air with
    /// the positions of [`Transport::at_positions`].
    fn send(&mut self, from: usize, frame: &[u8], _positions: &[[f64; 3]]) {
        assert!(
            self.mine.contains(&from),
            "agent {from} is not on this rank"
        );
        self.outbox.u32(from as u32);
        self.outbox.bytes(frame);
    }

    fn at_positions(&mut self, positions: &[[f64; 3]]) {
        self.positions.clear();
        self.positions.extend_from_slice(positions);
    }

    fn end_phase(&mut self) {
        let out = std::mem::take(&mut self.outbox.0);
        self.exchanges += 1;
        self.bytes_out += out.len() as u64;
        for part in self.group.all_gather(&out) {
            let mut r = Reader::new(&part);
            while !r.is_empty() {
                let from = r.u32() as usize;
                let frame = r.bytes();
                self.inner.send(from, frame, &self.positions);
            }
        }
        self.inner.end_phase();
        self.inner.skip(0..self.mine.start);
        self.inner.skip(self.mine.end..self.agents);
    }

    fn receive(&mut self, receivers: Range<usize>) -> &[Delivered] {
        assert!(
            self.mine.start <= receivers.start && receivers.end <= self.mine.end,
            "receivers {receivers:?} are not on this rank"
        );
        self.inner.receive(receivers)
    }

    fn skip(&mut self, receivers: Range<usize>) {
        self.inner.skip(receivers);
    }

    /// The radio's counters, the receivers' counts summed over the ranks (collective).
    fn counters(&self) -> RadioCounters {
        let mine = self.inner.counters();
        let all = gather(
            self.group,
            &[reception_fields(&mine)],
            |w, f| f.iter().for_each(|&v| w.u64(v)),
            |r| core::array::from_fn::<u64, 7, _>(|_| r.u64()),
        );
        let mut sum = [0u64; 7];
        for f in &all {
            for (s, v) in sum.iter_mut().zip(f) {
                *s += v;
            }
        }
        let [delivered, corrupted, injected_delivered, messages_delivered, duplicate_fragments, rejected_corrupt, rejected_fragments] =
            sum;
        RadioCounters {
            delivered,
            corrupted,
            injected_delivered,
            messages_delivered,
            duplicate_fragments,
            rejected_corrupt,
            rejected_fragments,
            ..mine
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_cover_the_agents_in_order() {
        for agents in [1, 4, 7, 1024, 10_000] {
            for size in 1..=5 {
                let blocks: Vec<_> = (0..size).map(|r| block(agents, r, size)).collect();
                assert_eq!(blocks[0].start, 0);
                assert_eq!(blocks[size - 1].end, agents);
                for w in blocks.windows(2) {
                    assert_eq!(w[0].end, w[1].start);
                    assert!(w[0].len() >= w[1].len() && w[0].len() - w[1].len() <= 1);
                }
            }
        }
    }

    #[test]
    fn what_a_writer_writes_reads_back_bit_for_bit() {
        let mut w = Writer::default();
        w.u32(7);
        w.f32(-0.0);
        w.f64(f64::from_bits(0x7ff8_0000_0000_1234));
        w.bytes(b"frame");
        w.u64(u64::MAX);
        let mut r = Reader::new(&w.0);
        assert_eq!(r.u32(), 7);
        assert_eq!(r.f32().to_bits(), (-0.0f32).to_bits());
        assert_eq!(r.f64().to_bits(), 0x7ff8_0000_0000_1234);
        assert_eq!(r.bytes(), b"frame");
        assert_eq!(r.u64(), u64::MAX);
        assert!(r.is_empty());
    }
}
