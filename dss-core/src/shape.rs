//! Shape functions: how a sample's cost becomes its weight in the stochastic-search update.
//!
//! The search works on the *shifted* cost `dj = J - J_min >= 0` of each sample (the best sample
//! has `dj = 0`; see [`crate::ss`] for how collisions enter `dj`). Shapes that need a threshold
//! use `gamma`, the shifted cost of the `ceil(elite * M)`-th best valid sample (the elite
//! quantile). Every weight lies in `[0, 1]` and the best sample's weight is positive, so the
//! normalising sum is at least that weight and never zero:
//!
//! | shape | weight `w(dj)` |
//! |---|---|
//! | MPPI | `exp(-dj / eta)` |
//! | MPPI, ESS temperature (`interaction`) | `exp(-dj / eta)` with `eta` solved each iteration so that the weights' effective sample size is a set fraction of the samples ([`ess_temperature`]) |
//! | Tsallis | `(1 - dj / gamma)^(1 / (1 - q))` for `dj < gamma`, else 0, computed as `exp(ln(1 - dj/gamma) / (1 - q))` |
//! | CEM, hard | 1 for `dj <= gamma`, else 0: exactly the elite set when costs are distinct |
//! | CEM, soft | `1 / (1 + exp(k (dj - gamma) / gamma))`: the logistic with midpoint at the elite threshold |
//!
//! Tsallis is the paper's reparameterisation `eta = (1 - q) gamma` of the q-exponential
//! `exp_q(-J / eta)`; with `gamma = eta / (1 - q)` it tends to MPPI's `exp(-J / eta)` as `q -> 1`.
//! The soft-CEM steepness `k` is relative to `gamma` (the paper's logistic rate is `k / gamma`)
//! so that one value works across cost scales, the same reason the paper sets `gamma` by an
//! elite fraction. When `gamma = 0` (the elite samples all tie with the best) Tsallis and both
//! CEM shapes give weight 1 to the samples at `dj = 0` and 0 to the rest.

use crate::error::{display_and_parse_by_name, require_positive, ConfigError};
use crate::scalar::Scalar;
use postcard::experimental::max_size::MaxSize;
use serde::{Deserialize, Serialize};

/// A shape function by name, without its parameters: what a scenario file or a command line
/// picks. [`Shape::new`] gives it its parameters. Its name (`mppi`, `tsallis`, `cem`,
/// `cem-soft`) is what `Display`, `FromStr` and serde use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShapeKind {
    /// MPPI ([`Shape::Mppi`]).
    Mppi,
    /// Tsallis MPPI ([`Shape::Tsallis`]).
    Tsallis,
    /// CEM with the hard elite set ([`Shape::CemHard`]).
    Cem,
    /// CEM with the logistic threshold ([`Shape::CemSoft`]).
    CemSoft,
}

impl ShapeKind {
    /// All shapes.
    pub const ALL: [ShapeKind; 4] = [
        ShapeKind::Mppi,
        ShapeKind::Tsallis,
        ShapeKind::Cem,
        ShapeKind::CemSoft,
    ];

    /// Lower-case name.
    pub const fn name(self) -> &'static str {
        match self {
            ShapeKind::Mppi => "mppi",
            ShapeKind::Tsallis => "tsallis",
            ShapeKind::Cem => "cem",
            ShapeKind::CemSoft => "cem-soft",
        }
    }
}

display_and_parse_by_name!(ShapeKind, "mppi, tsallis, cem or cem-soft");

/// The parameters of every shape function; [`Shape::new`] takes those its kind uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeParams<S> {
    /// MPPI temperature (cost units).
    pub eta: S,
    /// Tsallis entropic index.
    pub q: S,
    /// Elite fraction of Tsallis and both CEM shapes.
    pub elite: S,
    /// Soft-CEM steepness relative to `gamma`.
    pub steepness: S,
}

impl<S: Scalar> ShapeParams<S> {
    /// MPPI temperature `eta`, and the defaults of the others: q = 0.5, 10 % elite, steepness 10
    /// (those of [`Shape::tsallis_default`] and [`Shape::cem_default`]).
    pub fn with_eta(eta: S) -> Self {
        Self {
            eta,
            q: S::from_f64(0.5),
            elite: S::from_f64(0.1),
            steepness: S::from_f64(10.0),
        }
    }
}

/// A shape function with its parameters. Serde and postcard's `MaxSize` so that a host can send
/// it to a firmware agent as it is (firmware-proto's `Init`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, MaxSize)]
pub enum Shape<S> {
    /// MPPI / variational optimisation, `exp(-dj / eta)`.
    Mppi {
        /// Temperature, in cost units (> 0). It must match the cost scale: too small and the
        /// update follows one noisy sample, too large and it averages everything.
        eta: S,
    },
    /// Tsallis MPPI (q-exponential with an elite threshold).
    Tsallis {
        /// Entropic index, `q < 1` (0.5 gives weights `(1 - dj/gamma)^2`).
        q: S,
        /// Elite fraction in `(0, 1]` that sets `gamma`.
        elite: S,
    },
    /// Cross-entropy method with the hard elite indicator.
    CemHard {
        /// Elite fraction in `(0, 1]`.
        elite: S,
    },
    /// Cross-entropy method with a logistic (soft) threshold at the elite quantile.
    CemSoft {
        /// Elite fraction in `(0, 1]`.
        elite: S,
        /// Steepness relative to `gamma` (> 0); 10 is close to the hard indicator.
        steepness: S,
    },
    /// MPPI with its temperature set each iteration from the costs: `exp(-dj / eta)` with `eta`
    /// such that the weights' effective sample size `(sum w)^2 / sum w^2` is `ess` times the
    /// number of samples at the best collision count (the others weigh 0); see
    /// [`ess_temperature`]. One `ess` works across cost scales, where an absolute `eta` must
    /// match each task's (the same reason the elite shapes set `gamma` by a fraction).
    ///
    /// The last variant, so that the others keep their serde index with and without the
    /// `interaction` feature: a host with it and a firmware without it encode the shapes they
    /// share alike (firmware-proto's `Init`).
    #[cfg(feature = "interaction")]
    MppiEss {
        /// Effective sample size as a fraction of the candidates, in `(0, 1]`.
        ess: S,
    },
}

impl<S: Scalar> Shape<S> {
    /// The shape `kind` with its parameters taken from `params`.
    pub fn new(kind: ShapeKind, params: &ShapeParams<S>) -> Self {
        match kind {
            ShapeKind::Mppi => Shape::Mppi { eta: params.eta },
            ShapeKind::Tsallis => Shape::Tsallis {
                q: params.q,
                elite: params.elite,
            },
            ShapeKind::Cem => Shape::CemHard {
                elite: params.elite,
            },
            ShapeKind::CemSoft => Shape::CemSoft {
                elite: params.elite,
                steepness: params.steepness,
            },
        }
    }

    /// Which shape this is.
    pub fn kind(&self) -> ShapeKind {
        match self {
            Shape::Mppi { .. } => ShapeKind::Mppi,
            #[cfg(feature = "interaction")]
            Shape::MppiEss { .. } => ShapeKind::Mppi,
            Shape::Tsallis { .. } => ShapeKind::Tsallis,
            Shape::CemHard { .. } => ShapeKind::Cem,
            Shape::CemSoft { .. } => ShapeKind::CemSoft,
        }
    }

    /// Tsallis with the parameters that worked in the reference NumPy study: q = 0.5, 10 % elite.
    pub fn tsallis_default() -> Self {
        Shape::Tsallis {
            q: S::from_f64(0.5),
            elite: S::from_f64(0.1),
        }
    }

    /// Hard CEM with a 10 % elite.
    pub fn cem_default() -> Self {
        Shape::CemHard {
            elite: S::from_f64(0.1),
        }
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let elite_ok = |e: S| e.is_finite() && e > S::ZERO && e <= S::ONE;
        match *self {
            Shape::Mppi { eta } => {
                require_positive("mppi.eta", eta)?;
            }
            #[cfg(feature = "interaction")]
            Shape::MppiEss { ess } => require_fraction("mppi.ess", ess)?,
            Shape::Tsallis { q, elite } => {
                if !q.is_finite() || q >= S::ONE {
                    return Err(ConfigError::OutOfRange {
                        field: "tsallis.q",
                        valid: "(-inf, 1)",
                    });
                }
                if !elite_ok(elite) {
                    return Err(ConfigError::OutOfRange {
                        field: "tsallis.elite",
                        valid: "(0, 1]",
                    });
                }
            }
            Shape::CemHard { elite } => {
                if !elite_ok(elite) {
                    return Err(ConfigError::OutOfRange {
                        field: "cem.elite",
                        valid: "(0, 1]",
                    });
                }
            }
            Shape::CemSoft { elite, steepness } => {
                if !elite_ok(elite) {
                    return Err(ConfigError::OutOfRange {
                        field: "cem.elite",
                        valid: "(0, 1]",
                    });
                }
                require_positive("cem.steepness", steepness)?;
            }
        }
        Ok(())
    }

    /// The elite fraction, for the shapes that use a threshold.
    pub fn elite(&self) -> Option<S> {
        match *self {
            Shape::Mppi { .. } => None,
            #[cfg(feature = "interaction")]
            Shape::MppiEss { .. } => None,
            Shape::Tsallis { elite, .. }
            | Shape::CemHard { elite }
            | Shape::CemSoft { elite, .. } => Some(elite),
        }
    }

    /// The weight of a sample with shifted cost `dj >= 0` under threshold `gamma`
    /// (ignored by MPPI; the solved temperature for [`Shape::MppiEss`]). Always in `[0, 1]`,
    /// and finite for any non-negative `dj`.
    #[inline]
    pub fn weight(&self, dj: S, gamma: S) -> S {
        match *self {
            Shape::Mppi { eta } => (-dj / eta).exp(),
            #[cfg(feature = "interaction")]
            Shape::MppiEss { .. } => {
                if gamma <= S::ZERO {
                    tie_weight(dj)
                } else {
                    // Saturated as for soft CEM: beyond 80 the weight is below 1e-34.
                    (-(dj / gamma).min(S::from_f64(80.0))).exp()
                }
            }
            Shape::Tsallis { q, .. } => {
                if gamma <= S::ZERO {
                    tie_weight(dj)
                } else if dj < gamma {
                    ((S::ONE - dj / gamma).ln() / (S::ONE - q)).exp()
                } else {
                    S::ZERO
                }
            }
            Shape::CemHard { .. } => {
                if dj <= gamma {
                    S::ONE
                } else {
                    S::ZERO
                }
            }
            Shape::CemSoft { steepness, .. } => {
                if gamma <= S::ZERO {
                    tie_weight(dj)
                } else {
                    // Saturate the exponent: beyond 80 the weight is below 1e-34 anyway, and a
                    // bounded argument keeps narrow number types from overflowing.
                    let z = (steepness * (dj / gamma - S::ONE)).min(S::from_f64(80.0));
                    S::ONE / (S::ONE + z.exp())
                }
            }
        }
    }
}

/// `Ok` if `value` is in `(0, 1]`, else the out-of-range error naming `field`.
#[cfg(feature = "interaction")]
fn require_fraction<S: Scalar>(field: &'static str, value: S) -> Result<(), ConfigError> {
    if value.is_finite() && value > S::ZERO && value <= S::ONE {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            field,
            valid: "(0, 1]",
        })
    }
}

/// Bisection steps of [`ess_temperature`] on `ln eta`: over the 12 decades of costs that
/// differ by a factor of 1e6, the temperature to a relative 4e-4, far below the noise of the
/// samples it weighs.
#[cfg(feature = "interaction")]
const ESS_STEPS: usize = 16;

/// The temperature of [`Shape::MppiEss`]: the `eta` at which the weights `exp(-dj / eta)` of
/// the entries of `dj` (each `>= 0`; an entry equal to `S::MAX` is left out) have the Kish
/// effective sample size `(sum w)^2 / sum w^2` of `ess` times their count, found by bisection
/// on `ln eta` between `1e-3` times the smallest positive entry and `1e3` times the largest
/// (the effective size grows with the temperature, from the count of entries at 0 to all of
/// them). Zero when every entry is 0 or left out: the weights are then the ties' (1 at
/// `dj = 0`).
#[cfg(feature = "interaction")]
pub fn ess_temperature<S: Scalar>(dj: &[S], ess: S) -> S {
    let mut count = 0u32;
    let (mut smallest, mut largest) = (S::MAX, S::ZERO);
    for &d in dj.iter().filter(|&&d| d != S::MAX) {
        count += 1;
        largest = largest.max(d);
        if d > S::ZERO {
            smallest = smallest.min(d);
        }
    }
    if largest <= S::ZERO {
        return S::ZERO;
    }
    let target = ess * S::from_u32(count);
    let reaches = |eta: S| {
        let (mut sum, mut squares) = (S::ZERO, S::ZERO);
        for &d in dj.iter().filter(|&&d| d != S::MAX) {
            let w = (-(d / eta).min(S::from_f64(80.0))).exp();
            sum += w;
            squares += w * w;
        }
        sum * sum >= target * squares
    };
    let (mut lo, mut hi) = (smallest * S::from_f64(1e-3), largest * S::from_f64(1e3));
    if reaches(lo) {
        return lo;
    }
    for _ in 0..ESS_STEPS {
        let mid = lo.sqrt() * hi.sqrt();
        if reaches(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

#[inline]
fn tie_weight<S: Scalar>(dj: S) -> S {
    if dj <= S::ZERO {
        S::ONE
    } else {
        S::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_kind_is_named_parsed_and_built_back() {
        use std::string::ToString;
        for kind in ShapeKind::ALL {
            assert_eq!(kind.name().parse::<ShapeKind>(), Ok(kind));
            assert_eq!(kind.to_string(), kind.name());
            assert_eq!(
                Shape::new(kind, &ShapeParams::with_eta(2.0f32)).kind(),
                kind
            );
        }
        assert!("cem-hard".parse::<ShapeKind>().is_err());
        assert_eq!(
            Shape::new(ShapeKind::Tsallis, &ShapeParams::with_eta(1.0f32)),
            Shape::tsallis_default()
        );
    }

    #[test]
    fn tsallis_tends_to_mppi_as_q_goes_to_one() {
        let eta = 2.0f64;
        let mppi = Shape::Mppi { eta };
        let mut previous_error = f64::INFINITY;
        for &q in &[0.5, 0.9, 0.99, 0.999, 0.9999] {
            let tsallis = Shape::Tsallis { q, elite: 0.1 };
            let gamma = eta / (1.0 - q); // the paper's eta = (1 - q) gamma
            let error = (0..200)
                .map(|i| i as f64 * 0.05)
                .map(|dj| (tsallis.weight(dj, gamma) - mppi.weight(dj, 0.0)).abs())
                .fold(0.0, f64::max);
            assert!(
                error < previous_error,
                "q = {q}: {error} >= {previous_error}"
            );
            previous_error = error;
        }
        assert!(previous_error < 1e-4, "{previous_error}");
    }

    #[test]
    fn weights_stay_in_unit_interval() {
        let shapes = [
            Shape::Mppi { eta: 1e-3f32 },
            Shape::Tsallis { q: 0.5, elite: 0.1 },
            Shape::Tsallis {
                q: -3.0,
                elite: 0.1,
            },
            Shape::CemHard { elite: 0.1 },
            Shape::CemSoft {
                elite: 0.1,
                steepness: 50.0,
            },
        ];
        for shape in shapes {
            for &gamma in &[0.0f32, 1e-6, 1.0, 1e12] {
                for &dj in &[0.0f32, 1e-6, 0.5, 1.0, 1e6, 1e12, f32::MAX] {
                    let w = shape.weight(dj, gamma);
                    assert!(
                        w.is_finite() && (0.0..=1.0).contains(&w),
                        "{shape:?} {dj} {gamma}: {w}"
                    );
                }
                assert!(
                    shape.weight(0.0, gamma) > 0.0,
                    "{shape:?}: best sample weight"
                );
            }
        }
    }

    #[test]
    fn validation_names_the_field() {
        assert_eq!(
            Shape::Tsallis {
                q: 1.0f32,
                elite: 0.1
            }
            .validate(),
            Err(ConfigError::OutOfRange {
                field: "tsallis.q",
                valid: "(-inf, 1)"
            })
        );
        assert!(Shape::CemHard { elite: 0.0f32 }.validate().is_err());
        assert!(Shape::CemHard { elite: 1.5f32 }.validate().is_err());
        assert!(Shape::Mppi { eta: f32::NAN }.validate().is_err());
        assert!(Shape::CemSoft {
            elite: 0.5f32,
            steepness: 0.0
        }
        .validate()
        .is_err());
        assert!(Shape::<f32>::tsallis_default().validate().is_ok());
    }

    /// The first byte of `shape` in postcard: its variant index.
    fn wire_index(shape: Shape<f32>) -> u8 {
        let mut buf = [0u8; 16];
        postcard::to_slice(&shape, &mut buf).expect("fits")[0]
    }

    #[test]
    fn the_shapes_keep_their_wire_index_with_every_feature() {
        // firmware-proto's Init carries a Shape from a host built with `interaction` to a
        // firmware built without it: the shapes both know must encode alike.
        assert_eq!(wire_index(Shape::Mppi { eta: 1.0 }), 0);
        assert_eq!(wire_index(Shape::tsallis_default()), 1);
        assert_eq!(wire_index(Shape::cem_default()), 2);
        let soft = Shape::CemSoft {
            elite: 0.1,
            steepness: 10.0,
        };
        assert_eq!(wire_index(soft), 3);
        #[cfg(feature = "interaction")]
        assert_eq!(wire_index(Shape::MppiEss { ess: 0.1 }), 4);
    }

    /// Kish's effective sample size of the weights `exp(-dj / eta)`, in f64.
    #[cfg(feature = "interaction")]
    fn ess(dj: &[f64], eta: f64) -> f64 {
        let w: Vec<f64> = dj.iter().map(|d| (-d / eta).exp()).collect();
        w.iter().sum::<f64>().powi(2) / w.iter().map(|w| w * w).sum::<f64>()
    }

    #[cfg(feature = "interaction")]
    #[test]
    fn the_ess_temperature_weighs_the_fraction_asked_for() {
        // Costs over four decades, as a swarm's shifted costs spread.
        let dj: Vec<f64> = (0..1000).map(|k| (k as f64 * 0.013).exp() - 1.0).collect();
        let dj32: Vec<f32> = dj.iter().map(|&d| d as f32).collect();
        for fraction in [0.01, 0.1, 0.5] {
            let eta = ess_temperature(&dj32, fraction as f32) as f64;
            let size = ess(&dj, eta) / dj.len() as f64;
            assert!((size / fraction - 1.0).abs() < 0.01, "{fraction}: {size}");
            // Scaling every cost scales the temperature: no cost unit enters.
            let scaled: Vec<f32> = dj32.iter().map(|d| d * 1000.0).collect();
            let ratio = ess_temperature(&scaled, fraction as f32) as f64 / eta;
            assert!((ratio / 1000.0 - 1.0).abs() < 1e-3, "{ratio}");
        }
    }

    #[cfg(feature = "interaction")]
    #[test]
    fn the_ess_temperature_leaves_out_excluded_samples_and_handles_ties() {
        let mut dj = [0.0f32, 1.0, 2.0, 3.0, f32::MAX, f32::MAX];
        let eta = ess_temperature(&dj, 0.5) as f64;
        assert!((ess(&[0.0, 1.0, 2.0, 3.0], eta) / 4.0 - 0.5).abs() < 0.01);
        dj[1..4].fill(0.0);
        assert_eq!(ess_temperature(&dj, 0.5), 0.0);
        assert_eq!(Shape::MppiEss { ess: 0.5f32 }.weight(0.0, 0.0), 1.0);
        assert_eq!(Shape::MppiEss { ess: 0.5f32 }.weight(1.0, 0.0), 0.0);
        assert_eq!(ess_temperature::<f32>(&[f32::MAX; 3], 0.5), 0.0);
        assert!(Shape::MppiEss { ess: 0.0f32 }.validate().is_err());
        assert!(Shape::MppiEss { ess: 1.5f32 }.validate().is_err());
        assert!(Shape::MppiEss { ess: 1.0f32 }.validate().is_ok());
        // One sample left: every temperature gives it the whole weight.
        let eta = ess_temperature(&[0.0f32, 5.0], 0.5);
        assert!(eta > 0.0 && Shape::MppiEss { ess: 0.5f32 }.weight(0.0, eta) == 1.0);
    }
}
