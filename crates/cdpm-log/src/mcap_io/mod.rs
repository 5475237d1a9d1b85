//! Reading and writing MCAP files, knowing no message type: the read side (`read.rs`: a
//! damage-tolerant reader over memory-mapped files; `decompress.rs`: chunk decompression
//! with every size checked; `parse.rs`: the crate's record parser behind length checks; `stats.rs`: one-pass statistics) and the write side (`write.rs`:
//! the chunked writer of large outputs, with `records.rs` and `summary.rs`; `atomic.rs`:
//! the mcap crate's writer behind a temporary file; `streaming.rs`: the output file).

mod atomic;
mod decompress;
mod error;
mod parse;
mod read;
mod records;
mod stats;
mod streaming;
mod summary;
pub(crate) mod write;

pub use atomic::{AtomicMcapWriter, Finished, WriteError};
pub use decompress::MAX_CHUNK_SIZE;
pub use error::{ReadError, ReadErrorKind, opcode_name};
pub use read::{
    ChunkSpan, McapEvent, McapFile, McapWalker, OuterKind, OuterRecord, SummaryChannel,
    summary_channels, summary_max_ids,
};
pub use stats::{ChannelStats, FileStats, scan};
pub use write::{
    ChunkCompression, ChunkOptions, Chunker, CopyIds, McapFileWriter, RawChunk, WriterStopped,
    with_chunk_writer,
};

#[cfg(test)]
mod tests;
