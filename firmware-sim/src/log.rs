//! Logging through defmt: with feature `defmt` on a bare target the macros here are
//! `defmt::info!` and `defmt::error!` (the firmware binary provides the global logger); anywhere
//! else (no feature, or a host build, which has no defmt logger) they are nothing.

/// `defmt::info!` with feature `defmt` on a bare target; nothing otherwise.
macro_rules! info {
    ($($arg:tt)*) => {
        #[cfg(all(feature = "defmt", target_os = "none"))]
        {
            defmt::info!($($arg)*);
        }
    };
}

/// `defmt::error!` with feature `defmt` on a bare target; nothing otherwise.
macro_rules! error {
    ($($arg:tt)*) => {
        #[cfg(all(feature = "defmt", target_os = "none"))]
        {
            defmt::error!($($arg)*);
        }
    };
}

pub(crate) use {error, info};
