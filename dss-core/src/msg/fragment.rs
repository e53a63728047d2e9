//! Layer 3: fragments for radios with a small MTU (32, 127 and 251 bytes are common).
//!
//! # Fragment layout
//!
//! Every fragment is an 8-byte header, a slice of the frame (the [`encode`](super::encode)
//! output, CRC included) and a 2-byte check that ends it, 10 bytes
//! ([`FRAGMENT_HEADER_LEN`]) on top of the payload:
//!
//! ```text
//! offset  size  field
//! 0       2     sender      u16 little-endian: the sending agent
//! 2       2     msg_id      u16 little-endian: the sender's message counter (wraps)
//! 4       1     index       u8: 0..count
//! 5       1     count       u8: fragments of this frame, 1..=255
//! 6       2     frame_len   u16 little-endian: length of the whole frame, 1..=65535
//! 8       ..    payload     frame[index * chunk .. min((index + 1) * chunk, frame_len)]
//! end - 2 2     check       u16 little-endian: CRC-16/IBM-SDLC of everything before it
//! ```
//!
//! with `chunk = ceil(frame_len / count)`. The sender picks the smallest `count` whose fragments
//! fit the MTU (`count = ceil(frame_len / (mtu - 10))`) and splits the frame evenly, so the
//! receiver can place and check every fragment from its header alone, in any order.
//!
//! **Every fragment is checked on arrival.** The `check` field is the CRC-16/IBM-SDLC (X.25,
//! HDLC: polynomial 0x1021 reflected, init and final XOR 0xFFFF) over the header and the
//! payload, and it comes last, as in HDLC: the fragment on the air is then one codeword, so a
//! burst anywhere in it, check field included, is a burst of the codeword (a check in the
//! middle, between header and payload, lets bursts that straddle it through).
//! [`Reassembler::push`] verifies it before it reads any other field,
//! so a corrupted fragment is refused at once with [`FragmentError::BadCrc`], whether or not
//! its frame would ever have completed, and never enters a slot. The CRC detects every error of
//! up to 3 bits and every burst of up to 16 bits in fragments of up to 4 KiB (Hamming distance 4
//! up to 32,751 bits); anything that still slipped through would meet the frame's own CRC-32
//! after reassembly. Checking each fragment, rather than leaving the payload to the frame's
//! CRC-32 alone, means that a corrupted fragment of a frame that never completes is still seen
//! and counted.

use super::codec::CheckTable;
use super::FragmentError;
use crc::{Crc, CRC_16_IBM_SDLC};

/// Bytes a fragment adds to its payload: the 8-byte header and the 2-byte check that ends it.
pub const FRAGMENT_HEADER_LEN: usize = HEADER_LEN + CHECK_LEN;

/// Bytes of the header before the payload.
const HEADER_LEN: usize = 8;

/// Bytes of the check at the end of a fragment.
const CHECK_LEN: usize = 2;

/// The CRC-16/IBM-SDLC (X.25) of every fragment (computed by sender and receiver alike, so it
/// takes the check tables).
const CRC16: Crc<u16, CheckTable> = Crc::<u16, CheckTable>::new(&CRC_16_IBM_SDLC);

/// The check of a fragment: CRC-16 over its header and payload (all but the check).
fn check_of(covered: &[u8]) -> u16 {
    CRC16.checksum(covered)
}

/// At most this many fragments per frame (the count is a `u8`).
pub const MAX_FRAGMENTS: usize = 255;

/// The parsed fragment header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct FragHeader {
    sender: u16,
    msg_id: u16,
    index: u8,
    count: u8,
    len: u16,
}

/// The byte range of fragment `index` of `count` in a frame of `len` bytes (`count >= 1`,
/// `len >= 1`).
fn range(len: usize, count: usize, index: usize) -> (usize, usize) {
    let chunk = len.div_ceil(count);
    let start = (index * chunk).min(len);
    let end = (start + chunk).min(len);
    (start, end)
}

/// Fragments needed for a frame of `len` bytes at `mtu`.
///
/// Errors: `mtu <= 10` ([`FragmentError::MtuTooSmall`]), an empty frame, a frame over 65535
/// bytes, or more than 255 fragments.
pub fn fragment_count(len: usize, mtu: usize) -> Result<usize, FragmentError> {
    if mtu <= FRAGMENT_HEADER_LEN {
        return Err(FragmentError::MtuTooSmall {
            mtu,
            min: FRAGMENT_HEADER_LEN + 1,
        });
    }
    if len == 0 {
        return Err(FragmentError::EmptyFrame);
    }
    if len > u16::MAX as usize {
        return Err(FragmentError::FrameTooLong { len });
    }
    let needed = len.div_ceil(mtu - FRAGMENT_HEADER_LEN);
    if needed > MAX_FRAGMENTS {
        return Err(FragmentError::TooManyFragments { needed });
    }
    Ok(needed)
}

/// Writes fragment `index` of `frame` (cut for `mtu`) into `out`; returns its length, at most
/// `mtu`. See the [module documentation](self) for the layout.
pub fn fragment(
    frame: &[u8],
    sender: u16,
    msg_id: u16,
    mtu: usize,
    index: usize,
    out: &mut [u8],
) -> Result<usize, FragmentError> {
    let count = fragment_count(frame.len(), mtu)?;
    if index >= count {
        return Err(FragmentError::IndexOutOfRange);
    }
    let (start, end) = range(frame.len(), count, index);
    let n = FRAGMENT_HEADER_LEN + (end - start);
    let Some(out) = out.get_mut(..n) else {
        return Err(FragmentError::BufferTooSmall);
    };
    out[0..2].copy_from_slice(&sender.to_le_bytes());
    out[2..4].copy_from_slice(&msg_id.to_le_bytes());
    out[4] = index as u8;
    out[5] = count as u8;
    out[6..8].copy_from_slice(&(frame.len() as u16).to_le_bytes());
    out[HEADER_LEN..n - CHECK_LEN].copy_from_slice(&frame[start..end]);
    let check = check_of(&out[..n - CHECK_LEN]);
    out[n - CHECK_LEN..].copy_from_slice(&check.to_le_bytes());
    Ok(n)
}

/// Cuts one frame into fragments, one at a time, into caller buffers.
#[derive(Clone, Debug)]
pub struct Fragmenter<'a> {
    frame: &'a [u8],
    sender: u16,
    msg_id: u16,
    mtu: usize,
    count: usize,
    next: usize,
}

impl<'a> Fragmenter<'a> {
    /// A fragmenter of `frame` for `mtu` (errors as [`fragment_count`]).
    pub fn new(
        frame: &'a [u8],
        sender: u16,
        msg_id: u16,
        mtu: usize,
    ) -> Result<Self, FragmentError> {
        let count = fragment_count(frame.len(), mtu)?;
        Ok(Fragmenter {
            frame,
            sender,
            msg_id,
            mtu,
            count,
            next: 0,
        })
    }

    /// Number of fragments.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Writes fragment `index` into `out` (see [`fragment`]).
    pub fn write(&self, index: usize, out: &mut [u8]) -> Result<usize, FragmentError> {
        fragment(self.frame, self.sender, self.msg_id, self.mtu, index, out)
    }

    /// Writes the next fragment into `out`; `None` once all are written. On an error the
    /// fragment is not consumed (retry with a larger buffer).
    pub fn next_fragment(&mut self, out: &mut [u8]) -> Option<Result<usize, FragmentError>> {
        if self.next >= self.count {
            return None;
        }
        let r = self.write(self.next, out);
        if r.is_ok() {
            self.next += 1;
        }
        Some(r)
    }
}

/// Checks the CRC first (a corrupted fragment is [`FragmentError::BadCrc`], whatever field the
/// damage hit), then the header's consistency.
fn parse_header(fragment: &[u8]) -> Result<(FragHeader, &[u8]), FragmentError> {
    if fragment.len() < FRAGMENT_HEADER_LEN {
        return Err(FragmentError::Malformed);
    }
    let (covered, check) = fragment.split_at(fragment.len() - CHECK_LEN);
    if check_of(covered) != u16::from_le_bytes([check[0], check[1]]) {
        return Err(FragmentError::BadCrc);
    }
    let (h, payload) = covered.split_at(HEADER_LEN);
    let header = FragHeader {
        sender: u16::from_le_bytes([h[0], h[1]]),
        msg_id: u16::from_le_bytes([h[2], h[3]]),
        index: h[4],
        count: h[5],
        len: u16::from_le_bytes([h[6], h[7]]),
    };
    let (count, len, index) = (
        header.count as usize,
        header.len as usize,
        header.index as usize,
    );
    if count == 0 || len == 0 || index >= count {
        return Err(FragmentError::Malformed);
    }
    // Every fragment of an even split must hold at least one byte.
    if (count - 1) * len.div_ceil(count) >= len {
        return Err(FragmentError::Malformed);
    }
    let (start, end) = range(len, count, index);
    if payload.len() != end - start {
        return Err(FragmentError::Malformed);
    }
    Ok((header, payload))
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum SlotState {
    Free,
    Partial,
    /// Complete and handed out; kept so that late duplicates are recognised and ignored.
    Done,
}

#[derive(Clone, Debug)]
struct Slot {
    state: SlotState,
    sender: u16,
    msg_id: u16,
    count: u8,
    len: u16,
    received: u16,
    have: [u32; 8],
    /// The reassembler's clock when the frame started.
    stamp: u32,
    /// The reassembler's clock at the frame's latest accepted fragment.
    last: u32,
}

impl Slot {
    const EMPTY: Self = Slot {
        state: SlotState::Free,
        sender: 0,
        msg_id: 0,
        count: 0,
        len: 0,
        received: 0,
        have: [0; 8],
        stamp: 0,
        last: 0,
    };

    fn has(&self, index: u8) -> bool {
        self.have[(index / 32) as usize] & (1 << (index % 32)) != 0
    }
}

/// Where a [`Reassembler`] keeps the bytes of its frames: a buffer for each slot that holds an
/// incomplete frame. The reassembler opens a slot's buffer when the slot starts a frame and
/// releases it once the slot's completed frame has been handed out (at the next
/// [`Reassembler::push`]) or forgotten ([`Reassembler::clear`]), so a store that allocates on
/// demand holds about as many buffers as there are frames in flight.
pub trait FrameStore {
    /// Gives `slot` a buffer of at least `len` bytes for a new frame (`len` at most the
    /// reassembler's `MAX`); a buffer it still holds may be reused.
    fn open(&mut self, slot: usize, len: usize);
    /// The buffer of `slot` (empty if it has none).
    fn buffer(&mut self, slot: usize) -> &mut [u8];
    /// `slot` no longer needs its buffer.
    fn release(&mut self, slot: usize);
}

/// Fixed buffers, `MAX` bytes for each of the `SLOTS` slots, without allocation.
impl<const SLOTS: usize, const MAX: usize> FrameStore for [[u8; MAX]; SLOTS] {
    fn open(&mut self, _slot: usize, _len: usize) {}

    fn buffer(&mut self, slot: usize) -> &mut [u8] {
        self.get_mut(slot).map_or(&mut [], |b| &mut b[..])
    }

    fn release(&mut self, _slot: usize) {}
}

/// Reassembles frames from fragments: up to `SLOTS` frames in flight at once, each of at most
/// `MAX` bytes (`MAX = max_encoded_len(N)` takes any `Message<N>`), their bytes in a
/// [`FrameStore`] `B` (by default fixed buffers in the reassembler itself).
///
/// Fragments of different senders and message ids interleave and arrive in any order. Every
/// fragment's CRC-16 is checked first: a corrupted one is [`FragmentError::BadCrc`] and changes
/// nothing. A fragment already held with the same bytes is a duplicate, ignored (and counted,
/// [`Reassembler::duplicates`]), also after its frame is complete (a completed frame's slot
/// remembers its sender and id until the slot is reused). One malformed is
/// [`FragmentError::Malformed`]; one announcing more than `MAX` bytes is
/// [`FragmentError::TooLarge`].
///
/// # Spoofed fragments
///
/// The fragment header is not authenticated (the frame's CRC-32 and MAC are, after
/// reassembly), so anyone on the air can send a fragment under a genuine sender's id and its
/// next message id. The reassembler keeps such a fragment from silencing the genuine frame:
///
/// - A fragment that disagrees with what its slot holds (its count or frame length, or other
///   bytes at an index already held) is [`FragmentError::Conflict`], refused and counted
///   ([`Reassembler::conflicts`]), never taken for a duplicate: the first arrival is kept.
/// - A completed frame that fails a later check (its CRC-32, or its MAC) is given back with
///   [`Reassembler::reject`]: its slot is freed, so the genuine frame with the same sender and
///   id starts afresh instead of being dropped as a duplicate of the garbage.
/// - **Eviction**: a fragment of a new frame takes a free slot, else the oldest completed one,
///   else it evicts an incomplete frame (which is lost; [`Reassembler::evictions`] counts
///   these): a *stale* one if there is one (no fragment for [`Reassembler::STALE`] accepted
///   fragments; the one idle longest), else the one with the fewest fragments received, the
///   most recently started among ties. A burst of spoofed first fragments then evicts its own
///   kind and frames just begun, not frames that are arriving; on a lossy radio a frame whose
///   last fragment was lost goes stale and is evicted, so eviction, not refusal, keeps the
///   reassembler live.
///
/// Memory is about `SLOTS * 56` bytes plus the store's: `SLOTS * MAX` bytes for the fixed
/// buffers.
#[derive(Clone, Debug)]
pub struct Reassembler<const SLOTS: usize, const MAX: usize, B: FrameStore = [[u8; MAX]; SLOTS]> {
    /// What each slot holds, apart from its bytes: the search for a fragment's slot reads
    /// these only (52 bytes a slot, not the frame buffers).
    slots: [Slot; SLOTS],
    /// The bytes of each slot's frame.
    bufs: B,
    /// The slot whose completed frame the last push handed out: its buffer is released at the
    /// next push.
    handed_out: Option<usize>,
    /// Fragments accepted so far (wraps): the time of [`Reassembler::STALE`].
    clock: u32,
    evictions: u32,
    duplicates: u32,
    conflicts: u32,
}

impl<const SLOTS: usize, const MAX: usize> Default for Reassembler<SLOTS, MAX> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const SLOTS: usize, const MAX: usize> Reassembler<SLOTS, MAX> {
    /// An empty reassembler with fixed buffers.
    pub const fn new() -> Self {
        Self::with_store([[0; MAX]; SLOTS])
    }
}

impl<const SLOTS: usize, const MAX: usize, B: FrameStore> Reassembler<SLOTS, MAX, B> {
    /// An incomplete frame that has had no fragment while the reassembler accepted this many
    /// (four for each slot) is stale: the first to be evicted.
    pub const STALE: u32 = 4 * SLOTS as u32;

    /// An empty reassembler keeping its frames' bytes in `bufs`.
    pub const fn with_store(bufs: B) -> Self {
        Reassembler {
            slots: [Slot::EMPTY; SLOTS],
            bufs,
            handed_out: None,
            clock: 0,
            evictions: 0,
            duplicates: 0,
            conflicts: 0,
        }
    }

    /// The store of the frames' bytes.
    pub fn store(&self) -> &B {
        &self.bufs
    }

    /// Incomplete frames evicted so far to make room for new ones.
    pub fn evictions(&self) -> u32 {
        self.evictions
    }

    /// Duplicate fragments ignored so far (of a frame in flight, or of one already complete
    /// whose slot was not yet reused); wraps.
    pub fn duplicates(&self) -> u32 {
        self.duplicates
    }

    /// Fragments refused as [`FragmentError::Conflict`] so far (spoofed, or of a sender that
    /// reused a message id); wraps.
    pub fn conflicts(&self) -> u32 {
        self.conflicts
    }

    /// The frame handed out by the last [`Reassembler::push`] failed a later check (its
    /// CRC-32, or its MAC): its slot is freed, so that a fragment of the same sender and id
    /// starts a new frame rather than being ignored as a duplicate. Returns whether there was
    /// such a frame (nothing else was pushed since).
    pub fn reject(&mut self) -> bool {
        let Some(i) = self.handed_out.take() else {
            return false;
        };
        self.slots[i].state = SlotState::Free;
        self.bufs.release(i);
        true
    }

    /// Incomplete frames currently held.
    pub fn in_flight(&self) -> usize {
        self.slots
            .iter()
            .filter(|s| s.state == SlotState::Partial)
            .count()
    }

    /// Forgets every frame (the eviction and duplicate counts are kept).
    pub fn clear(&mut self) {
        self.handed_out = None;
        for (i, s) in self.slots.iter_mut().enumerate() {
            s.state = SlotState::Free;
            self.bufs.release(i);
        }
    }

    /// Takes one fragment; returns the complete frame when this fragment was the last one
    /// missing, `Ok(None)` otherwise (also for a duplicate). A fragment whose CRC-16 fails is
    /// [`FragmentError::BadCrc`] and leaves every slot as it was.
    pub fn push(&mut self, fragment: &[u8]) -> Result<Option<&[u8]>, FragmentError> {
        if SLOTS == 0 {
            return Err(FragmentError::NoSlots);
        }
        if let Some(i) = self.handed_out.take() {
            self.bufs.release(i);
        }
        let (h, payload) = parse_header(fragment)?;
        if h.len as usize > MAX {
            return Err(FragmentError::TooLarge {
                len: h.len as usize,
                capacity: MAX,
            });
        }
        let i = match self.slot_of(&h) {
            Ok(Some(i)) => i,
            Ok(None) => return Ok(None),
            Err(e) => {
                self.conflicts = self.conflicts.wrapping_add(1);
                return Err(e);
            }
        };
        let (start, end) = range(h.len as usize, h.count as usize, h.index as usize);
        let buf = self.bufs.buffer(i);
        let Some(place) = buf.get_mut(start..end) else {
            return Err(FragmentError::TooLarge {
                len: h.len as usize,
                capacity: buf.len(),
            });
        };
        let s = &mut self.slots[i];
        if s.has(h.index) {
            if place != payload {
                self.conflicts = self.conflicts.wrapping_add(1);
                return Err(FragmentError::Conflict);
            }
            self.duplicates = self.duplicates.wrapping_add(1);
            return Ok(None);
        }
        place.copy_from_slice(payload);
        self.clock = self.clock.wrapping_add(1);
        s.last = self.clock;
        s.have[(h.index / 32) as usize] |= 1 << (h.index % 32);
        s.received += 1;
        if s.received == s.count as u16 {
            s.state = SlotState::Done;
            self.handed_out = Some(i);
            return Ok(self.bufs.buffer(i).get(..s.len as usize));
        }
        Ok(None)
    }

    /// The slot of the fragment with header `h`: the one holding its frame, or a new one.
    /// `Ok(None)` for a duplicate of a completed frame; [`FragmentError::Conflict`] if its count
    /// or length disagrees with its incomplete frame.
    fn slot_of(&mut self, h: &FragHeader) -> Result<Option<usize>, FragmentError> {
        let found = self.slots.iter().position(|s| {
            s.state != SlotState::Free && s.sender == h.sender && s.msg_id == h.msg_id
        });
        let Some(i) = found else {
            let i = self.pick_slot();
            return Ok(Some(self.start(i, h)));
        };
        let s = &self.slots[i];
        let same = s.count == h.count && s.len == h.len;
        match (s.state, same) {
            (SlotState::Partial, false) => Err(FragmentError::Conflict),
            (SlotState::Done, true) => {
                self.duplicates = self.duplicates.wrapping_add(1);
                Ok(None)
            }
            (SlotState::Partial, true) => Ok(Some(i)),
            // A new frame reusing the id of a completed one.
            _ => Ok(Some(self.start(i, h))),
        }
    }

    /// Resets slot `i` for the frame of `h`; returns `i`.
    fn start(&mut self, i: usize, h: &FragHeader) -> usize {
        let stamp = self.clock;
        let s = &mut self.slots[i];
        s.state = SlotState::Partial;
        s.sender = h.sender;
        s.msg_id = h.msg_id;
        s.count = h.count;
        s.len = h.len;
        s.received = 0;
        s.have = [0; 8];
        s.stamp = stamp;
        s.last = stamp;
        self.bufs.open(i, h.len as usize);
        i
    }

    /// A free slot, else the oldest completed one, else an incomplete one by the eviction rule
    /// of [`Reassembler`] (counted as an eviction). `SLOTS >= 1`.
    fn pick_slot(&mut self) -> usize {
        if let Some(i) = self.slots.iter().position(|s| s.state == SlotState::Free) {
            return i;
        }
        let clock = self.clock;
        let done = self
            .slots
            .iter()
            .enumerate()
            .filter(|(_, s)| s.state == SlotState::Done);
        if let Some((i, _)) = done.max_by_key(|(_, s)| clock.wrapping_sub(s.stamp)) {
            return i;
        }
        self.evictions = self.evictions.wrapping_add(1);
        let idle = |s: &Slot| clock.wrapping_sub(s.last);
        let stale = self
            .slots
            .iter()
            .enumerate()
            .filter(|(_, s)| idle(s) >= Self::STALE);
        if let Some((i, _)) = stale.max_by_key(|(_, s)| idle(s)) {
            return i;
        }
        // Fewest fragments first; among those, the youngest (the smallest age).
        self.slots
            .iter()
            .enumerate()
            .min_by_key(|(_, s)| (s.received, clock.wrapping_sub(s.stamp)))
            .map_or(0, |(i, _)| i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_burst_of_up_to_16_bits_anywhere_in_a_fragment_is_refused() {
        // A burst of b bits flips its first and last bit and any of those between. With the
        // check last the fragment on the air is one codeword, so the CRC-16 catches every burst
        // up to 16 bits, also across the boundaries of header, payload and check: every pattern
        // at every start within the first 12 bytes (where a check between header and payload
        // let some through), three patterns at every other start.
        let frame: [u8; 30] = core::array::from_fn(|i| (i as u8).wrapping_mul(29) ^ 0xA5);
        let mut out = [0u8; 64];
        let n = fragment(&frame, 7, 3, 64, 0, &mut out).unwrap();
        let mut r = Reassembler::<1, 64>::new();
        let mut refused = |start: usize, pattern: u32| {
            let mut f = out;
            for k in 0..32 {
                if pattern >> k & 1 == 1 {
                    let bit = start + k;
                    f[bit / 8] ^= 1 << (bit % 8);
                }
            }
            assert_eq!(
                r.push(&f[..n]),
                Err(FragmentError::BadCrc),
                "pattern {pattern:#x} at bit {start}"
            );
        };
        // Under Miri, which interprets every CRC: no exhaustive window, every 17th start.
        let (window, stride) = if cfg!(miri) { (0, 17) } else { (12 * 8, 1) };
        for b in 1..=16usize {
            let ends = if b == 1 { 1 } else { 1 | 1 << (b - 1) };
            let inner = if b > 2 { (1u32 << (b - 2)) - 1 } else { 0 };
            for start in (0..=n * 8 - b).step_by(stride) {
                if start < window {
                    for middle in 0..=inner {
                        refused(start, ends | middle << 1);
                    }
                } else {
                    for fill in [0, u32::MAX, 0x5555_5555] {
                        refused(start, ends | (fill & inner) << 1);
                    }
                }
            }
        }
    }

    #[test]
    fn even_split_covers_the_frame() {
        // Every 37th length under Miri (it interprets every split).
        for len in (1..600usize).step_by(if cfg!(miri) { 37 } else { 1 }) {
            for mtu in [11usize, 12, 16, 32, 127, 251] {
                let Ok(count) = fragment_count(len, mtu) else {
                    continue;
                };
                let mut next = 0;
                for i in 0..count {
                    let (s, e) = range(len, count, i);
                    assert_eq!(s, next);
                    assert!(e > s, "empty fragment len {len} mtu {mtu}");
                    assert!(e - s + FRAGMENT_HEADER_LEN <= mtu);
                    next = e;
                }
                assert_eq!(next, len);
            }
        }
    }

    #[test]
    fn eviction_takes_the_youngest_of_the_least_advanced() {
        let frame = [7u8; 40];
        let mut r = Reassembler::<2, 64>::new();
        let mut out = [0u8; 32];
        // Three messages in flight with one fragment each, two slots: the third evicts the
        // second (none is stale; among the least advanced, the youngest goes).
        for id in 0..3u16 {
            let n = fragment(&frame, 1, id, 32, 0, &mut out).unwrap();
            assert_eq!(r.push(&out[..n]), Ok(None));
        }
        assert_eq!(r.evictions(), 1);
        assert_eq!(r.in_flight(), 2);
        // Completing id 2 and id 0 works; id 1 restarts (and evicts nothing: a slot is done).
        for id in [2u16, 0] {
            let n = fragment(&frame, 1, id, 32, 1, &mut out).unwrap();
            assert_eq!(r.push(&out[..n]).unwrap(), Some(&frame[..]));
        }
        let n = fragment(&frame, 1, 1, 32, 1, &mut out).unwrap();
        assert_eq!(r.push(&out[..n]), Ok(None));
        assert_eq!(r.evictions(), 1);
    }

    #[test]
    fn every_single_bit_flip_is_refused_on_arrival() {
        let frame: [u8; 50] = core::array::from_fn(|i| (i * 37 + 5) as u8);
        let mut out = [0u8; 32];
        let mut r = Reassembler::<2, 64>::new();
        let count = fragment_count(frame.len(), 32).unwrap();
        for index in 0..count {
            let n = fragment(&frame, 3, 9, 32, index, &mut out).unwrap();
            for bit in 0..n * 8 {
                let mut f = out;
                f[bit / 8] ^= 1 << (bit % 8);
                assert_eq!(r.push(&f[..n]), Err(FragmentError::BadCrc), "bit {bit}");
            }
            // Nothing of the corrupted copies entered a slot.
            assert_eq!(r.in_flight(), 0);
        }
        assert_eq!(r.duplicates(), 0);
        // The genuine fragments still reassemble the frame.
        let mut done = None;
        for index in 0..count {
            let n = fragment(&frame, 3, 9, 32, index, &mut out).unwrap();
            if let Some(f) = r.push(&out[..n]).unwrap() {
                done = Some(f.len());
            }
        }
        assert_eq!(done, Some(frame.len()));
    }

    #[test]
    fn duplicates_are_counted() {
        let frame = [7u8; 40];
        let mut r = Reassembler::<2, 64>::new();
        let mut out = [0u8; 32];
        let n = fragment(&frame, 1, 0, 32, 0, &mut out).unwrap();
        assert_eq!(r.push(&out[..n]), Ok(None));
        assert_eq!(r.push(&out[..n]), Ok(None));
        assert_eq!(r.duplicates(), 1);
        let n = fragment(&frame, 1, 0, 32, 1, &mut out).unwrap();
        assert!(r.push(&out[..n]).unwrap().is_some());
        assert_eq!(r.push(&out[..n]), Ok(None));
        assert_eq!(r.duplicates(), 2);
    }
}
