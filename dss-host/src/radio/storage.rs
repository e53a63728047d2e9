//! Storage of the channel: the fragments on the air (held once per broadcast), the receptions
//! in flight (small, copied per receiver), and the messages delivered to a receiver in a phase
//! (one buffer kept between phases).

/// The complete messages one receiver got in an exchange phase, in delivery order, one after
/// another in one buffer.
#[derive(Clone, Debug, Default)]
pub struct Delivered {
    bytes: Vec<u8>,
    /// End of each message in `bytes`.
    ends: Vec<usize>,
}

impl Delivered {
    /// Forgets the messages, keeps the buffers.
    pub fn clear(&mut self) {
        self.bytes.clear();
        self.ends.clear();
    }

    /// Appends a message.
    pub fn push(&mut self, frame: &[u8]) {
        self.bytes.extend_from_slice(frame);
        self.ends.push(self.bytes.len());
    }

    /// Number of messages.
    pub fn len(&self) -> usize {
        self.ends.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }

    /// The messages, in delivery order.
    pub fn iter(&self) -> impl Iterator<Item = &[u8]> + '_ {
        let starts = core::iter::once(0).chain(self.ends.iter().copied());
        starts
            .zip(self.ends.iter())
            .map(|(a, &b)| &self.bytes[a..b])
    }
}

/// A fragment on its way to one receiver (small and without a reference count: a swarm of 64
/// has about 20,000 of them in flight per exchange).
#[derive(Clone, Copy)]
pub(super) struct InFlight {
    /// Exchange phase at which it arrives.
    pub(super) due: u64,
    /// Place in the radio's sending order (the order [`RadioConfig::reorder`](crate::config::RadioConfig::reorder) shuffles).
    pub(super) order: u64,
    pub(super) to: u32,
    /// The fragment as sent, in [`OnAir`]: held once for every receiver of the broadcast.
    pub(super) fragment: u32,
    /// The bit the channel flipped on the way to this receiver, if any (a corrupted reception;
    /// the other bits of an error of several bits are flipped in its copy of `fragment`).
    pub(super) flipped_bit: Option<u32>,
}

/// The bytes of every fragment still in flight, one after another.
#[derive(Default)]
pub(super) struct OnAir {
    bytes: Vec<u8>,
    /// Start of each fragment in `bytes` (and its end: the next start, or the end of `bytes`).
    starts: Vec<usize>,
}

impl OnAir {
    /// Stores a fragment; returns its index.
    pub(super) fn push(&mut self, fragment: &[u8]) -> u32 {
        self.starts.push(self.bytes.len());
        self.bytes.extend_from_slice(fragment);
        (self.starts.len() - 1) as u32
    }

    pub(super) fn get(&self, index: u32) -> &[u8] {
        let i = index as usize;
        let end = self.starts.get(i + 1).copied().unwrap_or(self.bytes.len());
        &self.bytes[self.starts[i]..end]
    }

    /// Forgets the fragments stored before the first one a reception in `queues` or a foreign
    /// fragment in `foreign` (phase, index) still refers to (all of them when nothing is in
    /// flight) and renumbers the references.
    pub(super) fn keep_only(&mut self, queues: &mut [Vec<InFlight>], foreign: &mut [(u64, u32)]) {
        let genuine = queues.iter().flatten().map(|f| f.fragment);
        let Some(first) = genuine.chain(foreign.iter().map(|f| f.1)).min() else {
            self.bytes.clear();
            self.starts.clear();
            return;
        };
        let cut = self.starts[first as usize];
        self.bytes.drain(..cut);
        self.starts.drain(..first as usize);
        self.starts.iter_mut().for_each(|s| *s -= cut);
        queues
            .iter_mut()
            .flatten()
            .for_each(|f| f.fragment -= first);
        foreign.iter_mut().for_each(|f| f.1 -= first);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delivered_gives_back_its_messages_in_order() {
        let mut d = Delivered::default();
        assert!(d.is_empty() && d.iter().next().is_none());
        d.push(b"one");
        d.push(b"");
        d.push(b"three");
        assert_eq!(d.len(), 3);
        assert_eq!(d.iter().collect::<Vec<_>>(), [&b"one"[..], b"", b"three"]);
        d.clear();
        assert!(d.is_empty() && d.iter().next().is_none());
    }

    #[test]
    fn on_air_keeps_what_is_still_in_flight() {
        let mut air = OnAir::default();
        let ids: Vec<u32> = [&b"ab"[..], b"cde", b"f", b"ghij"]
            .iter()
            .map(|f| air.push(f))
            .collect();
        assert_eq!(ids, [0, 1, 2, 3]);
        assert_eq!(air.get(1), b"cde");
        assert_eq!(air.get(3), b"ghij");
        let late = |fragment| InFlight {
            due: 9,
            order: 0,
            to: 0,
            fragment,
            flipped_bit: None,
        };
        let mut queues = vec![vec![late(3)], vec![], vec![late(2)]];
        let mut foreign = [(0, 3)];
        air.keep_only(&mut queues, &mut foreign);
        // The two fragments before the first one in flight are gone; references renumbered.
        assert_eq!(
            queues
                .iter()
                .flatten()
                .map(|f| f.fragment)
                .collect::<Vec<_>>(),
            [1, 0]
        );
        assert_eq!(foreign, [(0, 1)]);
        assert_eq!(air.get(0), b"f");
        assert_eq!(air.get(1), b"ghij");
        assert_eq!(air.push(b"kl"), 2);
        air.keep_only(&mut [], &mut []);
        assert!(air.bytes.is_empty() && air.starts.is_empty());
    }
}
