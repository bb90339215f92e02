//! The participant interface shared by both transports: bytes in, bytes out.
//!
//! A participant's `step` receives the payload bytes of its declared inputs for tick k (in
//! roster order; `None` where the roster says there is no sample, e.g. a delayed edge at k = 0)
//! and returns one payload per declared output topic. The shell of each service decodes,
//! calls its pure core and encodes; the transports only move bytes. Because both transports
//! hand a participant exactly the same bytes, their runs are bit-identical.

use floe_schemas::{encode, BusSample, CodecError};

use crate::StepError;

/// One output of one tick.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// Topic (must be one of the participant's declared outputs).
    pub topic: String,
    /// Schema type name (for Zenoh's encoding field and the bus log).
    pub type_name: &'static str,
    /// Encoded sample.
    pub payload: Vec<u8>,
    /// Envelope flags ([`floe_schemas::FLAG_END_OF_RUN`]).
    pub flags: u32,
}

impl Output {
    /// Encodes a sample for its declared topic.
    pub fn of<T: BusSample>(topic: &str, sample: &T, flags: u32) -> Result<Output, StepError> {
        Ok(Output {
            topic: topic.to_string(),
            type_name: T::NAME,
            payload: encode(sample).map_err(|e| StepError::Core(e.to_string()))?,
            flags,
        })
    }
}

/// The inputs of one tick, in roster order.
pub struct Inputs<'a> {
    pub specs: &'a [crate::InputSpec],
    pub payloads: &'a [Option<&'a [u8]>],
}

impl Inputs<'_> {
    /// Decodes input `i` as `T` (None when the roster says there is no sample this tick).
    pub fn get<T: BusSample>(&self, i: usize) -> Result<Option<T>, StepError> {
        let spec = &self.specs[i];
        match self.payloads[i] {
            None => Ok(None),
            Some(bytes) => {
                floe_schemas::decode::<T>(bytes, T::NAME)
                    .map(Some)
                    .map_err(|error: CodecError| StepError::BadInput {
                        from: spec.from.clone(),
                        topic: spec.topic.clone(),
                        error,
                    })
            }
        }
    }

    /// Decodes input `i`, which must be present.
    pub fn require<T: BusSample>(&self, i: usize) -> Result<T, StepError> {
        self.get(i)?.ok_or_else(|| StepError::MissingInput {
            from: self.specs[i].from.clone(),
            topic: self.specs[i].topic.clone(),
        })
    }
}

/// A lockstep participant.
pub trait Participant: Send {
    /// Computes tick `tick` (sim time `sim_time_ns`) from its inputs.
    fn step(
        &mut self,
        tick: u64,
        sim_time_ns: u64,
        inputs: &Inputs<'_>,
    ) -> Result<Vec<Output>, StepError>;
}
