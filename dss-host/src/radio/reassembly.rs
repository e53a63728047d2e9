//! Reassembly at one receiver: the fragments arriving in a phase go through its
//! [`Reassembler`] (each fragment's CRC-16 checked), complete messages into its
//! [`Delivered`]; the counts of what happened are returned.

use super::storage::{Delivered, InFlight, OnAir};
use super::{RadioCounters, MAX_FRAME, SLOTS};
use dss_core::msg::{FragmentError, Reassembler};

/// Feeds one receiver's `arrivals` of a phase (flagged `true` when the attacker sent them), in
/// order, to its reassembler `rx`; `delivered` is cleared first and gets the complete messages.
pub(super) fn receive(
    rx: &mut Reassembler<SLOTS, MAX_FRAME>,
    arrivals: &[(bool, InFlight)],
    on_air: &OnAir,
    delivered: &mut Delivered,
) -> RadioCounters {
    let mut c = RadioCounters::default();
    let mut flipped = Vec::new();
    delivered.clear();
    for (injected, f) in arrivals {
        if !injected {
            c.delivered += 1;
            c.corrupted += f.flipped_bit.is_some() as u64;
        }
        let sent = on_air.get(f.fragment);
        let bytes: &[u8] = match f.flipped_bit {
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
                if *injected {
                    c.injected_delivered += 1;
                } else {
                    c.messages_delivered += 1;
                }
                delivered.push(frame);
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
