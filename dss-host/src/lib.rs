//! # dss-host
//!
//! Host runs of the dss agent core: the swarm simulator ([`swarm`]), whose agents are joined
//! only by a seeded radio model ([`radio`]); scenario files ([`scenario`]); metrics and outputs
//! ([`metrics`], [`series`], [`plot`]); the single-agent MPC tasks ([`single`]); and the firmware swarm,
//! agents as QEMU instances joined to the same radio over loopback TCP ([`firmware`]); the
//! radio fault campaign ([`faults`]); the output files ([`outputs`]) with the telemetry
//! ([`telemetry`]) and the replay in the browser ([`replay`]); the `dss` command line ([`cli`]).
//!
//! The modules import one way: [`config`] at the bottom (settings shared by the layers),
//! [`scenario`] and [`radio`] on it, [`swarm`] (and [`firmware`], [`single`]) on those;
//! [`metrics`] (with [`clearance`] and [`series`]), [`plot`], [`replay`], [`telemetry`] and [`outputs`] read results; [`faults`] runs
//! campaigns and [`table`] the Table I runs on top; [`cli`] is the front end over them all.

/// `$to.field += $from.field` for each `field` named: a sum of counters, field by field.
macro_rules! add_fields {
    ($to:expr, $from:expr; $($field:ident),+ $(,)?) => {
        $($to.$field += $from.$field;)+
    };
}

pub mod clearance;
pub mod cli;
pub mod config;
pub mod faults;
pub mod firmware;
#[cfg(feature = "ipopt")]
pub mod ipopt;
pub mod metrics;
pub mod outputs;
pub mod plot;
pub mod radio;
pub mod replay;
pub mod scenario;
pub mod series;
pub mod single;
pub mod swarm;
pub mod table;
pub mod telemetry;
pub mod units;
