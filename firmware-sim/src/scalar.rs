//! The number types the firmware runs in, and the one of this build.

use dss_core::{Fix32, Scalar};

/// A number type the firmware runs in: what the firmware prints of it, besides [`Scalar`].
pub trait FwScalar: Scalar {
    /// Name printed in the banner and the measurements.
    const NAME: &'static str;
    /// The value's 4 bytes, little-endian (f32: IEEE-754 bits; [`Fix32`]: the raw Q16.16
    /// integer): what [`write_plan_hex`] prints.
    fn le_bytes(self) -> [u8; 4];
    /// The value as sent on the wire (`f32`, as `dss_core::wire` converts it).
    fn to_f32(self) -> f32;
    /// The value times 1e4, rounded half away from zero; `None` if not finite.
    fn ten_thousandths(self) -> Option<i64>;
}

impl FwScalar for f32 {
    const NAME: &'static str = "f32";
    fn le_bytes(self) -> [u8; 4] {
        self.to_le_bytes()
    }
    fn to_f32(self) -> f32 {
        self
    }
    fn ten_thousandths(self) -> Option<i64> {
        if !self.is_finite() {
            return None;
        }
        // The f32 product, as the firmware always printed it.
        let scaled = self * 10000.0;
        Some(if scaled >= 0.0 {
            (scaled + 0.5) as i64
        } else {
            (scaled - 0.5) as i64
        })
    }
}

impl FwScalar for Fix32 {
    const NAME: &'static str = "Fix32";
    fn le_bytes(self) -> [u8; 4] {
        self.to_bits().to_le_bytes()
    }
    fn to_f32(self) -> f32 {
        self.to_f64() as f32
    }
    fn ten_thousandths(self) -> Option<i64> {
        // Exact: bits * 1e4 / 2^16, in integers.
        let n = self.to_bits() as i64 * 10000;
        let half = 1i64 << (Fix32::FRAC_BITS - 1);
        Some(if n >= 0 {
            (n + half) >> Fix32::FRAC_BITS
        } else {
            -((half - n) >> Fix32::FRAC_BITS)
        })
    }
}

/// The number type of this firmware build (see the crate docs): [`Fix32`] on the Cortex-M0,
/// or anywhere with feature `fixed-point`.
#[cfg(fw_scalar = "fix32")]
pub type FirmwareScalar = Fix32;
/// The number type of this firmware build (see the crate docs): `f32` on the Cortex-M4F, on
/// RISC-V, on the host, and on the Cortex-M0 with feature `float`.
#[cfg(not(fw_scalar = "fix32"))]
pub type FirmwareScalar = f32;

/// A configuration constant in `S` (rounded to nearest; for `f32` the same bits as the literal).
pub(crate) fn c<S: Scalar>(v: f64) -> S {
    S::from_f64(v)
}
