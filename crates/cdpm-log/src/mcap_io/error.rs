//! What went wrong reading an MCAP file, and where.

use std::fmt;

/// A read that stopped early. Everything before `offset` was read and handed out.
#[derive(Debug, thiserror::Error)]
pub struct ReadError {
    /// Byte offset in the file of the record (or chunk) that could not be read.
    pub offset: u64,
    /// What was wrong there.
    pub kind: ReadErrorKind,
    /// Messages successfully read before the error.
    pub messages_read: u64,
    /// Log time (ns) of the last message successfully read, if any.
    pub last_log_time: Option<u64>,
    /// The damage is after the data section's end: every message was read, only the summary
    /// (indexes, statistics) is lost.
    pub in_summary: bool,
}

impl ReadError {
    /// Whether the file simply ends early (an interrupted recording) rather than holding bad
    /// bytes.
    pub fn is_truncation(&self) -> bool {
        matches!(
            self.kind,
            ReadErrorKind::Truncated { .. } | ReadErrorKind::NoFooter { .. }
        )
    }
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.kind {
            ReadErrorKind::Io(_) | ReadErrorKind::Empty => return write!(f, "{}", self.kind),
            _ => write!(f, "at byte {}: {}", self.offset, self.kind)?,
        }
        if self.in_summary {
            return write!(
                f,
                " (in the summary section: all {} messages were read)",
                self.messages_read
            );
        }
        match self.last_log_time {
            Some(t) => write!(
                f,
                " ({} messages read before it, the last logged at {} ns)",
                self.messages_read, t
            ),
            None if self.offset > 0 => write!(f, " (no message read before it)"),
            None => Ok(()),
        }
    }
}

/// The kinds of [`ReadError`].
#[derive(Debug, thiserror::Error)]
pub enum ReadErrorKind {
    /// The file could not be opened or mapped.
    #[error("cannot read the file: {0}")]
    Io(#[from] std::io::Error),
    /// Zero bytes.
    #[error("the file is empty")]
    Empty,
    /// Not an MCAP file (or not version 0).
    #[error(
        "not an MCAP file: it does not start with the MCAP magic bytes (found `{}`)",
        found.escape_ascii()
    )]
    BadMagic { found: Vec<u8> },
    /// A record runs past the end of the file.
    #[error("file truncated: {what}")]
    Truncated { what: String },
    /// The data ends without the footer that closes every complete MCAP file.
    #[error(
        "file ends after {records} records with no footer (the recording was probably \
         interrupted); the messages before this point were read"
    )]
    NoFooter { records: u64 },
    /// A record whose bytes do not parse.
    #[error("malformed {record} record: {}", chain(source))]
    Malformed {
        record: &'static str,
        source: mcap::McapError,
    },
    /// A chunk that could not be decompressed, or a record inside it that could not be read.
    #[error(
        "in the {compression} chunk starting here, after {records_in_chunk} of its records: {detail}"
    )]
    InChunk {
        compression: String,
        records_in_chunk: u64,
        detail: String,
    },
    /// Records that contradict each other or refer to what was never defined.
    #[error("inconsistent file: {0}")]
    Inconsistent(String),
    /// The first record is not a header.
    #[error("the first record is a {found} record, not a Header")]
    NoHeader { found: &'static str },
}

/// The name of a record opcode, for messages.
pub fn opcode_name(op: u8) -> &'static str {
    use mcap::records::op;
    match op {
        op::HEADER => "Header",
        op::FOOTER => "Footer",
        op::SCHEMA => "Schema",
        op::CHANNEL => "Channel",
        op::MESSAGE => "Message",
        op::CHUNK => "Chunk",
        op::MESSAGE_INDEX => "MessageIndex",
        op::CHUNK_INDEX => "ChunkIndex",
        op::ATTACHMENT => "Attachment",
        op::ATTACHMENT_INDEX => "AttachmentIndex",
        op::STATISTICS => "Statistics",
        op::METADATA => "Metadata",
        op::METADATA_INDEX => "MetadataIndex",
        op::SUMMARY_OFFSET => "SummaryOffset",
        op::DATA_END => "DataEnd",
        0x80.. => "private",
        _ => "unknown",
    }
}

/// An error and its sources, `a: b: c` (the MCAP crate's parse errors say little alone).
pub(super) fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cur = e.source();
    while let Some(inner) = cur {
        let text = inner.to_string();
        if !s.contains(&text) {
            s.push_str(": ");
            s.push_str(&text);
        }
        cur = inner.source();
    }
    s
}
