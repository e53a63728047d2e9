//! The built-in scenarios: the defaults of the subcommands, in the binary so that they run
//! outside the repository.

use super::Scenario;

/// The built-in default: two pairs of unicycles swap ends head-on in two lanes, a disc between.
pub const QUICK_DEFAULT: &str = include_str!("../../../scenarios/quick-swap-4.toml");

/// The default of `dss faults`: eight unicycles in formation.
pub const QUICK_FORMATION: &str = include_str!("../../../scenarios/quick-formation-8.toml");

impl Scenario {
    /// The built-in quick default.
    pub fn quick_default() -> Self {
        Self::parse("scenarios/quick-swap-4.toml (built in)", QUICK_DEFAULT)
            .expect("the built-in scenario is valid")
    }
}
