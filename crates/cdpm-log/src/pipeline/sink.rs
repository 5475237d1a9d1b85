//! What the stages pass on: the reader's [`Segment`]s, and the [`MessageSink`] the output
//! stage writes to.

use std::sync::Arc;

use crate::batch::Batch;
use crate::copy_through::Copy;
use crate::error::{LogError, Stage};
use crate::mcap_io::{Chunker, WriteError, WriterStopped};

/// What the reader hands on: see the module documentation.
pub struct Segment<'a> {
    /// The input to copy through, in read order (empty with `--no-copy`).
    pub copies: Vec<Copy<'a>>,
    pub batch: Arc<Batch>,
    /// Ground truth read since the previous segment, in read order.
    pub truth: Vec<(u64, [f64; 3])>,
    /// The end of the input: evaluate everything left.
    pub last: bool,
}

/// Where the [`OutputStage`](super::OutputStage) writes its encoded messages: the chunks of `cdpm fuse`'s MCAP
/// output, or `cdpm live`'s WebSocket server and recording.
pub trait MessageSink {
    /// Writes `data` on `channel` (an ID the sink gave when the channel was added) at
    /// `log_time` \[ns\].
    fn message(&mut self, channel: u16, log_time: u64, data: &[u8]) -> Result<(), LogError>;
}

impl MessageSink for Chunker<'_> {
    fn message(&mut self, channel: u16, log_time: u64, data: &[u8]) -> Result<(), LogError> {
        self.write_raw(channel, log_time, log_time, data)
            .map_err(stopped)
    }
}

/// Encoding into a `Vec` cannot run out of room, the only failure of protobuf encoding; kept
/// as an error all the same.
pub(crate) fn encode_error(e: impl std::error::Error + Send + Sync + 'static) -> LogError {
    LogError::Output(WriteError::Encode(Box::new(e)))
}

pub(crate) fn stopped(_: WriterStopped) -> LogError {
    LogError::Stopped(Stage::Writer)
}
