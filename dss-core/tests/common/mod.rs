//! Helpers shared by dss-core's integration tests (`mod common;`); each test uses a part.
#![allow(dead_code)]

use dss_core::{Scalar, Shape};

/// One shape of each kind: MPPI at temperature `eta`, Tsallis and hard CEM at their defaults,
/// soft CEM with elite fraction `soft_elite` and steepness 10.
pub fn every_shape<S: Scalar>(eta: f64, soft_elite: f64) -> [Shape<S>; 4] {
    [
        Shape::Mppi {
            eta: S::from_f64(eta),
        },
        Shape::tsallis_default(),
        Shape::cem_default(),
        Shape::CemSoft {
            elite: S::from_f64(soft_elite),
            steepness: S::from_f64(10.0),
        },
    ]
}
