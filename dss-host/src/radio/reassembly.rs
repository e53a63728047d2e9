//! Reassembly at one receiver: the fragments arriving in a phase go through its [`Receiver`]
//! (each fragment's CRC-16 checked), complete messages into its [`Delivered`]; the counts of
//! what happened are returned. A receiver's frame buffers are allocated when a frame starts and
//! reused ([`Pooled`]), so it holds about as many as it has frames in flight, not one per slot.

use super::storage::{Delivered, InFlight, OnAir};
use super::{check_frame, RadioCounters, MAX_FRAME, SLOTS};
use dss_core::msg::{FragmentError, FrameStore, Reassembler, SwarmKey};

/// One receiver's reassembler.
pub(super) type Receiver = Reassembler<SLOTS, MAX_FRAME, Pooled>;

/// Frame buffers on demand: a slot holds one from the start of its frame until the frame is
/// handed out or forgotten, then the buffer waits in a free list for the next frame. Each
/// buffer is as long as the longest frame it held.
#[derive(Clone, Debug, Default)]
pub(super) struct Pooled {
    /// Per slot, its buffer while it has one.
    slots: Vec<Option<Vec<u8>>>,
    free: Vec<Vec<u8>>,
}

#[cfg(test)]
impl Pooled {
    /// Buffers allocated (held by slots or free): the most frames this receiver had in flight
    /// at once, plus the one last handed out.
    pub(super) fn allocated(&self) -> usize {
        self.slots.iter().flatten().count() + self.free.len()
    }

    /// Bytes of all its buffers.
    pub(super) fn bytes(&self) -> usize {
        let held = self
            .slots
            .iter()
            .flatten()
            .map(Vec::capacity)
            .sum::<usize>();
        held + self.free.iter().map(Vec::capacity).sum::<usize>()
    }
}

impl FrameStore for Pooled {
    fn open(&mut self, slot: usize, len: usize) {
        if self.slots.len() <= slot {
            self.slots.resize(slot + 1, None);
        }
        let buf = self.slots[slot].get_or_insert_with(|| self.free.pop().unwrap_or_default());
        buf.clear();
        buf.resize(len, 0);
    }

    fn buffer(&mut self, slot: usize) -> &mut [u8] {
        match self.slots.get_mut(slot) {
            Some(Some(buf)) => buf,
            _ => &mut [],
        }
    }

    fn release(&mut self, slot: usize) {
        if let Some(buf) = self.slots.get_mut(slot).and_then(Option::take) {
            self.free.push(buf);
        }
    }
}

/// Feeds one receiver's arrivals of a phase to its reassembler `rx`: the channel's `genuine`
/// receptions in order, then the foreign transmitter's fragments `foreign` (indices in
/// `on_air`, heard by every agent). `delivered` is cleared first and gets the complete
/// messages, bad ones included (the agent refuses and counts those); a frame that fails
/// [`check_frame`] under `key` is also given back to `rx`, which frees its slot.
pub(super) fn receive(
    rx: &mut Receiver,
    genuine: &[InFlight],
    foreign: &[u32],
    on_air: &OnAir,
    key: Option<&SwarmKey>,
    delivered: &mut Delivered,
) -> RadioCounters {
    let mut c = RadioCounters::default();
    let mut flipped = Vec::new();
    delivered.clear();
    let arrivals = genuine
        .iter()
        .map(|f| (false, f.fragment, f.flipped_bit))
        .chain(foreign.iter().map(|&f| (true, f, None)));
    for (injected, fragment, flipped_bit) in arrivals {
        if !injected {
            c.delivered += 1;
            c.corrupted += flipped_bit.is_some() as u64;
        }
        let sent = on_air.get(fragment);
        let bytes: &[u8] = match flipped_bit {
            None => sent,
            Some(bit) => {
                flipped.clear();
                flipped.extend_from_slice(sent);
                flipped[bit as usize / 8] ^= 1 << (bit % 8);
                &flipped
            }
        };
        let duplicates = rx.duplicates();
        match rx.push(bytes) {
            Ok(Some(frame)) => {
                if injected {
                    c.injected_delivered += 1;
                } else {
                    c.messages_delivered += 1;
                }
                let intact = check_frame(frame, key).is_ok();
                delivered.push(frame);
                if !intact {
                    rx.reject();
                }
            }
            Ok(None) => {
                c.duplicate_fragments += rx.duplicates().wrapping_sub(duplicates) as u64;
            }
            Err(FragmentError::BadCrc) => c.rejected_corrupt += 1,
            Err(_) => c.rejected_fragments += 1,
        }
    }
    c
}
