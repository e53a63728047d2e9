//! Error types: one small enum per operation, each with `Display`.

use crate::scalar::Scalar;
use core::fmt;

/// A configuration value that the core refuses, naming the field and the reason.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ConfigError {
    /// The field must be strictly positive (counts: at least one).
    NotPositive {
        /// Field name.
        field: &'static str,
    },
    /// The field must not be negative.
    Negative {
        /// Field name.
        field: &'static str,
    },
    /// The field must be a finite number.
    NonFinite {
        /// Field name.
        field: &'static str,
    },
    /// A lower bound exceeds its upper bound.
    EmptyRange {
        /// Field name.
        field: &'static str,
    },
    /// The field lies outside its valid range.
    OutOfRange {
        /// Field name.
        field: &'static str,
        /// The valid range, as text.
        valid: &'static str,
    },
    /// A count exceeds the compile-time capacity.
    ExceedsCapacity {
        /// Field name.
        field: &'static str,
        /// The value given.
        value: usize,
        /// The capacity (a const generic).
        capacity: usize,
    },
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConfigError::NotPositive { field } => write!(f, "`{field}` must be positive"),
            ConfigError::Negative { field } => {
                write!(f, "`{field}` must be finite and not negative")
            }
            ConfigError::NonFinite { field } => write!(f, "`{field}` must be a finite number"),
            ConfigError::EmptyRange { field } => {
                write!(f, "`{field}`: lower bound exceeds upper bound")
            }
            ConfigError::OutOfRange { field, valid } => {
                write!(f, "`{field}` must lie in {valid}")
            }
            ConfigError::ExceedsCapacity {
                field,
                value,
                capacity,
            } => write!(f, "`{field}` = {value} exceeds the capacity {capacity}"),
        }
    }
}

/// `Ok` if `value` is finite and above zero, else [`ConfigError::NotPositive`] naming `field`.
pub(crate) fn require_positive<S: Scalar>(
    field: &'static str,
    value: S,
) -> Result<(), ConfigError> {
    if value.is_finite() && value > S::ZERO {
        Ok(())
    } else {
        Err(ConfigError::NotPositive { field })
    }
}

/// `Ok` if `value` is finite and not below zero, else [`ConfigError::Negative`] naming `field`.
pub(crate) fn require_non_negative<S: Scalar>(
    field: &'static str,
    value: S,
) -> Result<(), ConfigError> {
    if value.is_finite() && value >= S::ZERO {
        Ok(())
    } else {
        Err(ConfigError::Negative { field })
    }
}

/// A name that is not one of a fixed set (a [`ShapeKind`](crate::ShapeKind) or a
/// [`System`](crate::System) spelled wrong).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnknownName {
    /// The names accepted, as text.
    pub expected: &'static str,
}

impl fmt::Display for UnknownName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "unknown name, expected {}", self.expected)
    }
}

/// `Display` (the name) and `FromStr` (by name, else an [`UnknownName`] listing `$expected`)
/// for an enum of names with `ALL` (every variant) and `const fn name(self) -> &'static str`.
macro_rules! display_and_parse_by_name {
    ($t:ty, $expected:literal) => {
        impl core::fmt::Display for $t {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl core::str::FromStr for $t {
            type Err = $crate::error::UnknownName;

            fn from_str(s: &str) -> Result<Self, Self::Err> {
                <$t>::ALL
                    .into_iter()
                    .find(|k| k.name() == s)
                    .ok_or($crate::error::UnknownName {
                        expected: $expected,
                    })
            }
        }
    };
}
pub(crate) use display_and_parse_by_name;

impl core::error::Error for UnknownName {}

/// Why a solve did not run. Not converging is not an error: see [`crate::ss::SsStatus`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum SolveError {
    /// The initial state (or another input of the problem) holds NaN or infinity.
    NonFiniteInput,
    /// The problem uses no control block, or more than the workspace holds.
    BlockCount {
        /// Blocks requested.
        requested: usize,
        /// Workspace capacity.
        capacity: usize,
    },
    /// A joint problem given a different number of states than it has agents.
    StateCount {
        /// Agents of the problem.
        expected: usize,
        /// States given.
        got: usize,
    },
}

impl fmt::Display for SolveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SolveError::NonFiniteInput => write!(f, "the problem's input is not finite"),
            SolveError::BlockCount {
                requested,
                capacity,
            } => write!(
                f,
                "{requested} control blocks requested, workspace holds 1 to {capacity}"
            ),
            SolveError::StateCount { expected, got } => {
                write!(f, "{got} states given for {expected} agents")
            }
        }
    }
}

/// Why a received value was refused by an agent (the agent's state is unchanged).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum InboxError {
    /// The sender claims this agent's own id.
    OwnId,
    /// The value holds NaN or infinity (or rolls out to it).
    NonFinite,
    /// A message from another tick (late, or from an agent whose clock is off).
    Stale {
        /// The message's tick.
        tick: u32,
    },
    /// A copy meant for another agent.
    NotForMe {
        /// The agent the copy is of.
        subject: u16,
    },
    /// A trajectory or state of the wrong length.
    WrongLength {
        /// Steps expected (the horizon).
        expected: usize,
        /// Steps received.
        got: usize,
    },
    /// Not newer than what the [`ReplayGuard`](crate::ReplayGuard) already admitted from this
    /// sender: an earlier tick, or a sequence number older than the guard's window (a replay).
    Replayed {
        /// The claimed sender.
        sender: u16,
        /// The frame's tick.
        tick: u32,
        /// The frame's sequence number.
        seq: u32,
    },
    /// The same tick and sequence number as a frame already admitted from this sender: a
    /// duplicate (or an immediate replay, which looks the same).
    Duplicate {
        /// The claimed sender.
        sender: u16,
        /// The frame's sequence number.
        seq: u32,
    },
    /// A trajectory that lies farther from its sender's (or, for a copy, this agent's) state
    /// than [`AgentConfig::max_deviation`](crate::AgentConfig::max_deviation) allows: a faulty
    /// or hostile sender.
    Implausible {
        /// The sender.
        sender: u16,
    },
    /// A sequence number further ahead of the sender's newest admitted one than
    /// [`MAX_SEQ_JUMP`](crate::replay::MAX_SEQ_JUMP) per tick allows: a forged frame meant to
    /// shut the sender out of the [`ReplayGuard`](crate::ReplayGuard).
    SeqJump {
        /// The claimed sender.
        sender: u16,
        /// The frame's sequence number.
        seq: u32,
    },
    /// The [`ReplayGuard`](crate::ReplayGuard)'s table is full of senders heard in this tick;
    /// this sender's frames are refused until a later tick frees an entry.
    GuardFull {
        /// The sender refused.
        sender: u16,
    },
}

impl fmt::Display for InboxError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InboxError::OwnId => write!(f, "the sender uses this agent's own id"),
            InboxError::NonFinite => write!(f, "the received value is not finite"),
            InboxError::Stale { tick } => write!(f, "message from tick {tick}, not this tick"),
            InboxError::NotForMe { subject } => {
                write!(f, "a copy of agent {subject}, not of this agent")
            }
            InboxError::WrongLength { expected, got } => {
                write!(f, "trajectory of {got} steps, expected {expected}")
            }
            InboxError::Replayed { sender, tick, seq } => write!(
                f,
                "replayed frame of agent {sender} (tick {tick}, seq {seq}): not newer than one admitted"
            ),
            InboxError::Duplicate { sender, seq } => {
                write!(f, "duplicate frame of agent {sender} (seq {seq})")
            }
            InboxError::Implausible { sender } => write!(
                f,
                "trajectory of agent {sender} lies beyond max_deviation of its state"
            ),
            InboxError::SeqJump { sender, seq } => write!(
                f,
                "frame of agent {sender} jumps to seq {seq}, beyond MAX_SEQ_JUMP"
            ),
            InboxError::GuardFull { sender } => write!(
                f,
                "replay guard full of senders heard this tick; agent {sender} refused"
            ),
        }
    }
}

impl core::error::Error for InboxError {}
impl core::error::Error for ConfigError {}
impl core::error::Error for SolveError {}
