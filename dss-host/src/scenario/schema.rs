//! The file as read: the serde layout of a scenario file, every number with its span, so
//! that `validation` can name the line of a bad value.

use super::{FaultKind, ShapeKind, Solver, System};
use serde::de::{self, IntoDeserializer, Visitor};
use serde::Deserialize;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct File {
    pub(super) name: String,
    #[serde(default)]
    pub(super) description: String,
    pub(super) system: System,
    pub(super) ticks: Spanned<i64>,
    pub(super) dt: Spanned<f64>,
    pub(super) horizon: Spanned<i64>,
    pub(super) samples: Spanned<i64>,
    pub(super) agent_radius: Spanned<f64>,
    pub(super) goal_tolerance: Spanned<f64>,
    pub(super) neighbour_radius: Spanned<f64>,
    pub(super) max_neighbours: Spanned<i64>,
    #[serde(default = "default_margin")]
    pub(super) safety_margin: Spanned<f64>,
    pub(super) cost: CostFile,
    pub(super) search: SearchFile,
    pub(super) bounds: BoundsFile,
    pub(super) agents: Vec<AgentFile>,
    #[serde(default)]
    pub(super) obstacles: Vec<ObstacleFile>,
    #[serde(default)]
    pub(super) radio: RadioFile,
    #[serde(default)]
    pub(super) silent_hold: Option<Spanned<i64>>,
    #[serde(default)]
    pub(super) faults: Vec<FaultFile>,
    #[serde(default)]
    pub(super) plan_dt: Option<Spanned<f64>>,
    #[serde(default)]
    pub(super) approach_radius: Option<Spanned<f64>>,
    #[serde(default)]
    pub(super) avoid_globals: bool,
    #[serde(default)]
    pub(super) escape_contacts: bool,
    #[serde(default)]
    pub(super) interaction: Option<InteractionFile>,
    #[serde(default)]
    pub(super) ipopt: Option<IpoptFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct IpoptFile {
    #[serde(default)]
    pub(super) time_limit: Option<Spanned<f64>>,
    #[serde(default)]
    pub(super) max_iterations: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct InteractionFile {
    pub(super) proximity: Spanned<f64>,
    pub(super) rotation: Spanned<f64>,
    pub(super) band: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FaultFile {
    pub(super) agent: Spanned<i64>,
    pub(super) kind: FaultKind,
    pub(super) tick: Spanned<i64>,
    #[serde(default)]
    pub(super) down_ticks: Option<Spanned<i64>>,
}

pub(super) fn default_margin() -> Spanned<f64> {
    Spanned::new(0..0, 0.05)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CostFile {
    pub(super) q: Spanned<Vec<f64>>,
    pub(super) qf: Spanned<Vec<f64>>,
    pub(super) r: Spanned<Vec<f64>>,
    #[serde(default)]
    pub(super) u_ref: Option<Spanned<Vec<f64>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SearchFile {
    pub(super) optimizer: ShapeKind,
    #[serde(default)]
    pub(super) solver: Solver,
    pub(super) sigma: Spanned<Vec<f64>>,
    pub(super) ss_iterations: Spanned<i64>,
    pub(super) admm_rounds: Spanned<ByOptimizer<i64>>,
    pub(super) rho: Spanned<ByOptimizer<f64>>,
    #[serde(default)]
    pub(super) mu: Option<Spanned<f64>>,
    pub(super) mppi_eta: Spanned<f64>,
    #[serde(default)]
    pub(super) mppi_ess: Option<Spanned<f64>>,
    pub(super) elite: Spanned<f64>,
    pub(super) tsallis_q: Spanned<f64>,
    pub(super) centralized_iterations: Spanned<ByOptimizer<i64>>,
}

/// A search setting given once for every optimizer (`admm_rounds = 40`), or per optimizer as
/// a table (`admm_rounds = { tsallis = 40, cem = 40, mppi = 50 }`, every key required).
pub(super) enum ByOptimizer<T> {
    /// One value for every optimizer (its span is the key's).
    One(T),
    /// A value per optimizer, each with its span.
    Each(EachOptimizer<T>),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct EachOptimizer<T> {
    pub(super) tsallis: Spanned<T>,
    pub(super) cem: Spanned<T>,
    pub(super) mppi: Spanned<T>,
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for ByOptimizer<T> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ByOptimizerVisitor(std::marker::PhantomData))
    }
}

/// Reads a number as `T` itself, a table as [`EachOptimizer`] (from the file's own map, so
/// that each entry keeps its span).
struct ByOptimizerVisitor<T>(std::marker::PhantomData<T>);

impl<'de, T: Deserialize<'de>> Visitor<'de> for ByOptimizerVisitor<T> {
    type Value = ByOptimizer<T>;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a number, or a table { tsallis = .., cem = .., mppi = .. }")
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        T::deserialize(v.into_deserializer()).map(ByOptimizer::One)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        T::deserialize(v.into_deserializer()).map(ByOptimizer::One)
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        T::deserialize(v.into_deserializer()).map(ByOptimizer::One)
    }

    fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
        EachOptimizer::deserialize(de::value::MapAccessDeserializer::new(map))
            .map(ByOptimizer::Each)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BoundsFile {
    pub(super) lower: Spanned<Vec<f64>>,
    pub(super) upper: Spanned<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct AgentFile {
    pub(super) start: Spanned<Vec<f64>>,
    pub(super) goal: Spanned<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ObstacleFile {
    pub(super) center: Spanned<Vec<f64>>,
    pub(super) radius: Spanned<f64>,
    #[serde(default)]
    pub(super) z: Option<Spanned<Vec<f64>>>,
}

#[derive(Deserialize, Default)]
// Every key may be left out: the radio model's default.
#[serde(deny_unknown_fields, default)]
pub(super) struct RadioFile {
    pub(super) loss: Option<Spanned<f64>>,
    pub(super) burst: Option<BurstFile>,
    pub(super) range: Option<Spanned<f64>>,
    pub(super) latency: Option<Spanned<i64>>,
    pub(super) duplication: Option<Spanned<f64>>,
    pub(super) reorder: Option<bool>,
    pub(super) corruption: Option<Spanned<f64>>,
    pub(super) corruption_bits: Option<Spanned<i64>>,
    pub(super) corruption_burst: Option<Spanned<i64>>,
    pub(super) mtu: Option<Spanned<i64>>,
    pub(super) bandwidth: Option<Spanned<i64>>,
    pub(super) quantised: Option<bool>,
    pub(super) auth: Option<bool>,
    pub(super) key: Option<Spanned<String>>,
    pub(super) attack: Option<AttackFile>,
}

#[derive(Deserialize, Default)]
// Every key may be left out: none of those frames.
#[serde(deny_unknown_fields, default)]
pub(super) struct AttackFile {
    pub(super) forged: Option<Spanned<i64>>,
    pub(super) replayed: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BurstFile {
    pub(super) good_to_bad: Spanned<f64>,
    pub(super) bad_to_good: Spanned<f64>,
    pub(super) loss_good: Spanned<f64>,
    pub(super) loss_bad: Spanned<f64>,
}
