//! Reading and writing MCAP files: a damage-tolerant reader over memory-mapped files, one-pass
//! statistics, an atomic writer (the mcap crate's), and a chunked one for large outputs.

mod chunk;
pub(crate) mod chunked;
mod error;
mod reader;
mod stats;
mod streaming;
mod summary;
mod writer;

pub use chunk::MAX_CHUNK_SIZE;
pub use chunked::{
    ChunkCompression, ChunkOptions, Chunker, CopyIds, McapFileWriter, RawChunk, WriterStopped,
    with_chunk_writer,
};
pub use error::{ReadError, ReadErrorKind, opcode_name};
pub use reader::{
    ChunkSpan, McapEvent, McapFile, McapWalker, OuterKind, OuterRecord, SummaryChannel,
    summary_channels, summary_max_ids,
};
pub use stats::{ChannelStats, FileStats, scan};
pub use writer::{AtomicMcapWriter, Finished, WriteError};

#[cfg(test)]
mod tests;
