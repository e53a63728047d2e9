//! The built-in robot models by name: what a scenario file or a command line picks.

use serde::{Deserialize, Serialize};

use crate::error::display_and_parse_by_name;

/// One of the built-in robot models: [`Unicycle`](super::Unicycle), [`Dubins`](super::Dubins)
/// or [`Quadcopter`](super::Quadcopter). Its name (`unicycle`, `dubins`, `quadcopter`) is what
/// `Display`, `FromStr` and serde use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum System {
    /// Kinematic unicycle (3 states, 2 controls).
    Unicycle,
    /// Dubins car with speed state (4, 2).
    Dubins,
    /// Sabatino quadcopter (12, 4).
    Quadcopter,
}

impl System {
    /// All systems.
    pub const ALL: [System; 3] = [System::Unicycle, System::Dubins, System::Quadcopter];

    /// Lower-case name.
    pub const fn name(self) -> &'static str {
        match self {
            System::Unicycle => "unicycle",
            System::Dubins => "dubins",
            System::Quadcopter => "quadcopter",
        }
    }

    /// (states, controls).
    pub const fn dims(self) -> (usize, usize) {
        match self {
            System::Unicycle => (3, 2),
            System::Dubins => (4, 2),
            System::Quadcopter => (12, 4),
        }
    }
}

display_and_parse_by_name!(System, "unicycle, dubins or quadcopter");
