//! `CheckedFrame::front()`, the path the host takes for every frame it hears (it reads the
//! header and the copy's subject, and decodes the rest only for itself), against the full
//! `decode`.
//!
//! The input is a frame: taken as it is, and with a valid CRC-32 appended (so that the parser
//! sees it). Checked besides "never panics": whenever the whole message decodes, `front()`
//! succeeds and gives its header and, for a copy, its subject (`None` for the other bodies);
//! `decode` and `CheckedFrame::check(..).decode()` agree.
//!
//! Seeds: `corpus/frame_front/seed-*` (frames of every message type, as `frame_decode`'s).

#![no_main]

use dss_core::msg::{decode, Body, CheckedFrame};
use libfuzzer_sys::fuzz_target;

const N: usize = 64;
const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

fn check(frame: &[u8]) {
    let whole = decode::<N>(frame);
    let Ok(checked) = CheckedFrame::check(frame) else {
        assert!(whole.is_err());
        return;
    };
    assert_eq!(checked.decode::<N>(), whole);
    let front = checked.front();
    if let Ok(msg) = whole {
        let front = front.expect("a frame that decodes has a front");
        assert_eq!(front.header, msg.header);
        let subject = match msg.body {
            Body::Copy { subject, .. } => Some(subject),
            Body::State { .. } | Body::Global { .. } => None,
        };
        assert_eq!(front.subject, subject);
    }
}

fuzz_target!(|data: &[u8]| {
    check(data);
    let mut sealed = data.to_vec();
    sealed.extend_from_slice(&CRC.checksum(data).to_le_bytes());
    check(&sealed);
});
