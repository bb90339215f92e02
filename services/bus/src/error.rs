//! Errors of the bus layer. Each fatal error names the participant, the tick and the reason.

use floe_schemas::CodecError;

/// A fatal bus error: the run ends with it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BusError {
    #[error("invalid roster: {0}")]
    Roster(String),
    #[error("join timeout after {timeout_s:.1} s: missing participant(s): {}{}", missing.join(", "),
        if waiting.is_empty() { String::new() } else { format!(" (present but not ready: {})", waiting.join(", ")) })]
    JoinTimeout {
        missing: Vec<String>,
        waiting: Vec<String>,
        timeout_s: f64,
    },
    #[error(
        "participant `{participant}` lost liveliness at tick {tick} (process exited or was killed)"
    )]
    LostLiveliness { participant: String, tick: u64 },
    #[error("participant `{participant}` exited at tick {tick}: {status}")]
    Exited {
        participant: String,
        tick: u64,
        status: String,
    },
    #[error("participant `{participant}` did not answer tick {tick} within {timeout_s:.1} s (tick timeout){}{}",
        if detail.is_empty() { String::new() } else { format!(": {detail}") },
        if waiting.is_empty() { String::new() } else { format!("; also waiting on it: {}", waiting.join(", ")) })]
    TickTimeout {
        participant: String,
        tick: u64,
        timeout_s: f64,
        /// What its status query said (or that it did not answer one).
        detail: String,
        waiting: Vec<String>,
    },
    #[error("bad sample from `{sender}` on topic `{topic}` at tick {tick}: {error}")]
    BadSample {
        sender: String,
        topic: String,
        tick: u64,
        error: CodecError,
    },
    #[error("conflicting samples from `{sender}` on topic `{topic}` for tick {tick}: two different payloads")]
    Conflict {
        sender: String,
        topic: String,
        tick: u64,
    },
    #[error("participant `{participant}` failed at tick {tick}: {reason}")]
    ParticipantFailed {
        participant: String,
        tick: u64,
        reason: String,
    },
    #[error("participant `{participant}`: missing output `{topic}` at tick {tick}")]
    MissingOutput {
        participant: String,
        topic: String,
        tick: u64,
    },
    #[error("the clock ended the run: {0}")]
    ClockFailed(String),
    /// The run was stopped from outside (a signal): the same words as [`BusError::ClockFailed`],
    /// with the tick the run's complete ticks end at.
    #[error("the clock ended the run: {reason} at tick {tick}")]
    Interrupted { reason: String, tick: u64 },
    #[error("the clock disappeared at tick {tick}")]
    ClockLost { tick: u64 },
    #[error("zenoh: {0}")]
    Zenoh(String),
}

impl BusError {
    /// The participant this error names, if any.
    pub fn participant(&self) -> Option<&str> {
        match self {
            BusError::LostLiveliness { participant, .. }
            | BusError::Exited { participant, .. }
            | BusError::TickTimeout { participant, .. }
            | BusError::ParticipantFailed { participant, .. }
            | BusError::MissingOutput { participant, .. } => Some(participant),
            BusError::BadSample { sender, .. } | BusError::Conflict { sender, .. } => Some(sender),
            _ => None,
        }
    }
}

/// What a participant's `step` can fail with (a typed error from its core, or an input that
/// did not decode). The runtime adds the participant name and tick.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    #[error("input `{from}/{topic}` does not decode: {error}")]
    BadInput {
        from: String,
        topic: String,
        error: CodecError,
    },
    #[error("input `{from}/{topic}` is missing")]
    MissingInput { from: String, topic: String },
    #[error("{0}")]
    Core(String),
}
