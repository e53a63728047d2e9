//! The instruction sets the stochastic search is compiled for, chosen at run time.
//!
//! The search's rollouts are written once, lane-wise, and the compiler vectorises them for
//! whatever instruction set the function is compiled for. With the `host` feature on x86-64,
//! [`crate::ss::Solver::solve`] carries three copies of an iteration (SSE2, the x86-64
//! baseline; AVX2; AVX-512) and runs the widest the CPU has, detected once by `std` and cached,
//! so the same binary runs on any x86-64 and is fast where it can be. Without the feature (and
//! on other targets) there is one copy, compiled for the target's own features.
//!
//! Every copy computes the same bits: the kernels use plain multiplies and adds, which Rust never
//! fuses into multiply-adds (`fma` is not among the features enabled here either), integer
//! arithmetic and bit operations, and the same `libm` calls. A test runs every level the CPU has
//! and compares the plans bit for bit.
//!
//! Why hand-written wrappers and not the `multiversion` crate: the dispatched function is a
//! method generic over the number type, the rollout and five capacities, which the crate's macro
//! does not take as it is; and dss-core is `no_std` without the feature, where the crate could
//! only dispatch statically anyway. The wrappers are three small functions in `ss.rs`.

/// An instruction-set level that [`crate::ss::Solver`] has a compiled iteration for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Isa {
    /// The target's own features (SSE2 on a plain x86-64 build).
    Baseline,
    /// AVX2 (Haswell, Zen and later): 8 `f32` lanes per register.
    Avx2,
    /// AVX-512 F, BW, DQ and VL (Skylake-SP, Zen 4 and later): 16 `f32` lanes per register.
    Avx512,
}

impl Isa {
    /// Every level, narrowest first.
    pub const ALL: [Isa; 3] = [Isa::Baseline, Isa::Avx2, Isa::Avx512];

    /// Whether this build has an iteration compiled for the level and the CPU runs it.
    pub fn available(self) -> bool {
        match self {
            Isa::Baseline => true,
            #[cfg(all(feature = "host", target_arch = "x86_64"))]
            Isa::Avx2 => std::is_x86_feature_detected!("avx2"),
            #[cfg(all(feature = "host", target_arch = "x86_64"))]
            Isa::Avx512 => {
                std::is_x86_feature_detected!("avx512f")
                    && std::is_x86_feature_detected!("avx512bw")
                    && std::is_x86_feature_detected!("avx512dq")
                    && std::is_x86_feature_detected!("avx512vl")
            }
            #[cfg(not(all(feature = "host", target_arch = "x86_64")))]
            _ => false,
        }
    }

    /// The widest available level: the one [`crate::ss::Solver::solve`] runs.
    pub fn best() -> Isa {
        Isa::ALL
            .into_iter()
            .rev()
            .find(|isa| isa.available())
            .unwrap_or(Isa::Baseline)
    }
}

#[cfg(test)]
mod tests {
    use super::Isa;

    #[test]
    fn the_baseline_is_always_there_and_best_is_available() {
        assert!(Isa::Baseline.available());
        assert!(Isa::best().available());
        // The best is the widest: nothing wider is available.
        let best = Isa::ALL.iter().position(|&i| i == Isa::best()).unwrap();
        assert!(Isa::ALL[best + 1..].iter().all(|i| !i.available()));
    }
}
