//! # dss-host
//!
//! Host-side runs of the dss agent core. For now: the single-agent MPC tasks ([`single`]);
//! the swarm simulator with its radio model comes on top of the ADMM agent core.

pub mod single;
