//! Walks every message of an MCAP file, in file order, without loading it into memory.
//!
//! **Order.** Messages come in the order they are stored: chunk after chunk, and within a
//! chunk in write order. rosbag2 and the Foxglove tools write in arrival order, so this is
//! log-time order for their files up to the small reorderings of a multi-threaded recorder;
//! [`crate::mcap_io::scan`] counts how often the log time of a channel steps back.
//!
//! **Damage.** The walker reads the top-level records itself, so it knows the byte offset of
//! each. A truncated or corrupt file yields every message before the damage, then one
//! [`ReadError`] saying where (byte offset, last good log time) and what was wrong, then ends.
//! A file without footer (a recording killed mid-way) is reported as such after its last
//! complete record. The summary section is not needed and not trusted: indexes are skipped.
//!
//! **Why not the mcap crate's `LinearReader`.** On the 1-hour log it reads as fast as this
//! walker (docs/performance.md §MCAP reading and writing), but it yields either a chunk's raw
//! record or the records inside it, not both: `cdpm fuse` copies chunks into its output
//! compressed as they are while reading their messages ([`McapWalker::with_chunk_ends`]). Its
//! errors do not say where in the file they are, which the damage report above needs. Record
//! bodies are decoded by the crate's `parse_record`, after `parse.rs` checks their lengths.

use std::collections::HashMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::{self, Record, op};
use mcap::{Channel, MAGIC, Message, Schema};

use super::parse::parse_record;

use super::decompress::{decompress, split_record};
use super::error::{ReadError, ReadErrorKind, chain, opcode_name};

fn io_error(e: std::io::Error) -> ReadError {
    ReadError {
        offset: 0,
        kind: ReadErrorKind::Io(e),
        messages_read: 0,
        last_log_time: None,
        in_summary: false,
    }
}

/// An MCAP file mapped into memory (pages are read on demand by the OS).
pub struct McapFile {
    path: PathBuf,
    map: Option<memmap2::Mmap>,
}

impl McapFile {
    /// Opens and maps `path`. The file must not be modified while it is open.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, ReadError> {
        let path = path.as_ref().to_path_buf();
        let file = File::open(&path).map_err(io_error)?;
        crate::fault::watch(&path);
        Self::from_file(path, &file)
    }

    /// Maps an open file (e.g. an unnamed temporary one); `path` names it in messages.
    pub fn from_file(path: PathBuf, file: &File) -> Result<Self, ReadError> {
        let len = file.metadata().map_err(io_error)?.len();
        let map = if len == 0 {
            None
        } else {
            // SAFETY: the map is read-only and private to this process; like every mmap-based
            // reader (the official MCAP CLI included) we rely on the file not being truncated
            // while it is open.
            Some(unsafe { memmap2::Mmap::map(file) }.map_err(io_error)?)
        };
        Ok(Self { path, map })
    }

    /// The path it was opened from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The file's bytes.
    pub fn bytes(&self) -> &[u8] {
        self.map.as_deref().unwrap_or(&[])
    }

    /// Walks the file's records; see [`McapWalker`].
    pub fn walk(&self) -> McapWalker<'_> {
        McapWalker::new(self.bytes())
    }
}

/// The largest schema and channel IDs listed in the file's summary, if it has a readable
/// one. A hint only (the summary is not otherwise trusted): e.g. for numbering new channels
/// after the file's own.
pub fn summary_max_ids(bytes: &[u8]) -> Option<(u16, u16)> {
    let (start, footer) = summary_range(bytes)?;
    let (mut schemas, mut channels, mut pos) = (0u16, 0u16, start);
    while pos < footer {
        let (opcode, body, end) = split_record(&bytes[..footer], pos).ok()?;
        if let (op::SCHEMA | op::CHANNEL, [a, b, ..]) = (opcode, body) {
            let id = u16::from_le_bytes([*a, *b]);
            if opcode == op::SCHEMA {
                schemas = schemas.max(id);
            } else {
                channels = channels.max(id);
            }
        }
        pos = end;
    }
    Some((schemas, channels))
}

/// A channel as the file's summary lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SummaryChannel {
    pub id: u16,
    pub topic: String,
    /// The schema's name (empty for none).
    pub schema: String,
    pub message_encoding: String,
}

/// The channels listed in the file's summary, if it has a readable one (a hint, like
/// [`summary_max_ids`]: e.g. to know every topic of the file before reading it).
pub fn summary_channels(bytes: &[u8]) -> Option<Vec<SummaryChannel>> {
    let (start, footer) = summary_range(bytes)?;
    let mut schemas = HashMap::new();
    let mut channels = Vec::new();
    let mut pos = start;
    while pos < footer {
        let (opcode, body, end) = split_record(&bytes[..footer], pos).ok()?;
        match parse_record(opcode, body) {
            Ok(Record::Schema { header, .. }) => {
                schemas.insert(header.id, header.name);
            }
            Ok(Record::Channel(c)) => channels.push(SummaryChannel {
                id: c.id,
                topic: c.topic,
                schema: schemas.get(&c.schema_id).cloned().unwrap_or_default(),
                message_encoding: c.message_encoding,
            }),
            _ => {}
        }
        pos = end;
    }
    Some(channels)
}

/// Where the summary section starts and the footer record starts, if the file ends with a
/// footer and its closing magic.
fn summary_range(bytes: &[u8]) -> Option<(usize, usize)> {
    // The footer: opcode, length, summary start, summary offset start, CRC; then the magic.
    const FOOTER: usize = 1 + 8 + 8 + 8 + 4;
    let n = bytes.len();
    if n < 2 * MAGIC.len() + FOOTER || !bytes.ends_with(MAGIC) {
        return None;
    }
    let footer = n - MAGIC.len() - FOOTER;
    if bytes[footer] != op::FOOTER {
        return None;
    }
    let start = u64::from_le_bytes(bytes[footer + 9..footer + 17].try_into().ok()?);
    let start = usize::try_from(start)
        .ok()
        .filter(|&s| s >= MAGIC.len() && s < footer)?;
    Some((start, footer))
}

/// What the walker hands out.
#[derive(Debug)]
pub enum McapEvent<'a> {
    /// The file's header record (profile, library).
    Header(records::Header),
    /// A schema, the first time its ID is seen.
    Schema(Arc<Schema<'a>>),
    /// A channel, the first time its ID is seen.
    Channel(Arc<Channel<'a>>),
    /// A message, linked to its channel (and the channel to its schema).
    Message(Message<'a>),
    /// The end of a chunk whose every record was read (only with
    /// [`McapWalker::with_chunk_ends`]).
    ChunkEnd(ChunkSpan<'a>),
    /// An attachment or metadata record of the data section, as stored.
    Outer(OuterRecord<'a>),
}

/// An attachment or metadata record, as stored (for copying it unchanged), with what its
/// summary index needs.
#[derive(Debug, Clone, PartialEq)]
pub struct OuterRecord<'a> {
    /// The whole record: opcode, length and body (its CRC included, for an attachment).
    pub record: &'a [u8],
    pub kind: OuterKind,
}

/// What an [`OuterRecord`] is.
#[derive(Debug, Clone, PartialEq)]
pub enum OuterKind {
    Attachment {
        log_time: u64,
        create_time: u64,
        name: String,
        media_type: String,
        data_size: u64,
    },
    Metadata {
        name: String,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Start,
    Data,
    Summary,
    Done,
}

struct ChunkCursor<'a> {
    data: Vec<u8>,
    pos: usize,
    offset: usize,
    compression: String,
    records: u64,
    /// Where the last record handed out starts in `data`.
    last_record: usize,
    /// The chunk as stored, and what a copy of it needs (with chunk ends reported).
    span: Option<ChunkSpan<'a>>,
}

/// A chunk read to its end without damage ([`McapWalker::with_chunk_ends`]): its record as
/// stored (for copying it unchanged) and its header, and the IDs of the schema and channel
/// records inside it, repeats included.
#[derive(Debug, Clone, PartialEq)]
pub struct ChunkSpan<'a> {
    /// The whole chunk record: opcode, length, header and compressed records.
    pub record: &'a [u8],
    pub message_start_time: u64,
    pub message_end_time: u64,
    pub compression: String,
    pub compressed_size: u64,
    pub uncompressed_size: u64,
    pub schema_ids: Vec<u16>,
    pub channel_ids: Vec<u16>,
}

/// An iterator over the schemas, channels and messages of MCAP bytes, in file order.
///
/// After an `Err` it yields `None`.
pub struct McapWalker<'a> {
    buf: &'a [u8],
    pos: usize,
    records: u64,
    phase: Phase,
    chunk: Option<ChunkCursor<'a>>,
    chunk_ends: bool,
    schemas: HashMap<u16, Arc<Schema<'a>>>,
    channels: HashMap<u16, Arc<Channel<'a>>>,
    messages_read: u64,
    last_log_time: Option<u64>,
}

impl<'a> McapWalker<'a> {
    /// A walker over a whole MCAP file's bytes.
    pub fn new(buf: &'a [u8]) -> Self {
        Self {
            buf,
            pos: 0,
            records: 0,
            phase: Phase::Start,
            chunk: None,
            chunk_ends: false,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            messages_read: 0,
            last_log_time: None,
        }
    }

    /// Also hands out a [`McapEvent::ChunkEnd`] after the last record of each chunk.
    pub fn with_chunk_ends(mut self) -> Self {
        self.chunk_ends = true;
        self
    }

    /// Where the last record handed out starts within the uncompressed records of its
    /// chunk; `None` for a record outside chunks.
    pub fn record_offset(&self) -> Option<u64> {
        self.chunk.as_ref().map(|c| c.last_record as u64)
    }

    /// Offset of the next top-level record to read.
    pub fn position(&self) -> u64 {
        self.pos as u64
    }

    /// Messages handed out so far.
    pub fn messages_read(&self) -> u64 {
        self.messages_read
    }

    /// The channels seen so far, by ID.
    pub fn channels(&self) -> &HashMap<u16, Arc<Channel<'a>>> {
        &self.channels
    }

    fn fail(
        &mut self,
        offset: usize,
        kind: ReadErrorKind,
    ) -> Option<Result<McapEvent<'a>, ReadError>> {
        let in_summary = self.phase == Phase::Summary;
        self.phase = Phase::Done;
        self.chunk = None;
        Some(Err(ReadError {
            offset: offset as u64,
            kind,
            messages_read: self.messages_read,
            last_log_time: self.last_log_time,
            in_summary,
        }))
    }

    /// Links a schema, channel or message record; `Ok(None)` for records that hand out
    /// nothing (repeats, indexes, attachments...).
    fn link(&mut self, record: Record<'a>) -> Result<Option<McapEvent<'a>>, ReadErrorKind> {
        match record {
            Record::Schema { header, data } => {
                if header.id == 0 {
                    return Err(ReadErrorKind::Inconsistent(format!(
                        "schema `{}` has ID 0, which is reserved for \"no schema\"",
                        header.name
                    )));
                }
                if let Some(known) = self.schemas.get(&header.id) {
                    if known.name == header.name
                        && known.encoding == header.encoding
                        && known.data == data
                    {
                        return Ok(None);
                    }
                    return Err(ReadErrorKind::Inconsistent(format!(
                        "schema ID {} is defined twice, differently (`{}` then `{}`)",
                        header.id, known.name, header.name
                    )));
                }
                let schema = Arc::new(Schema {
                    id: header.id,
                    name: header.name,
                    encoding: header.encoding,
                    data,
                });
                self.schemas.insert(schema.id, schema.clone());
                Ok(Some(McapEvent::Schema(schema)))
            }
            Record::Channel(c) => {
                let schema = match c.schema_id {
                    0 => None,
                    id => Some(self.schemas.get(&id).cloned().ok_or_else(|| {
                        ReadErrorKind::Inconsistent(format!(
                            "channel {} (`{}`) refers to schema ID {id}, not defined before it",
                            c.id, c.topic
                        ))
                    })?),
                };
                if let Some(known) = self.channels.get(&c.id) {
                    let same_schema =
                        known.schema.as_ref().map(|s| s.id) == schema.as_ref().map(|s| s.id);
                    if known.topic == c.topic
                        && known.message_encoding == c.message_encoding
                        && known.metadata == c.metadata
                        && same_schema
                    {
                        return Ok(None);
                    }
                    return Err(ReadErrorKind::Inconsistent(format!(
                        "channel ID {} is defined twice, differently (`{}` then `{}`)",
                        c.id, known.topic, c.topic
                    )));
                }
                let channel = Arc::new(Channel {
                    id: c.id,
                    topic: c.topic,
                    schema,
                    message_encoding: c.message_encoding,
                    metadata: c.metadata,
                });
                self.channels.insert(channel.id, channel.clone());
                Ok(Some(McapEvent::Channel(channel)))
            }
            Record::Message { header, data } => {
                let channel = self
                    .channels
                    .get(&header.channel_id)
                    .cloned()
                    .ok_or_else(|| {
                        ReadErrorKind::Inconsistent(format!(
                            "a message refers to channel ID {}, not defined before it",
                            header.channel_id
                        ))
                    })?;
                self.messages_read += 1;
                self.last_log_time = Some(header.log_time);
                Ok(Some(McapEvent::Message(Message {
                    channel,
                    sequence: header.sequence,
                    log_time: header.log_time,
                    publish_time: header.publish_time,
                    data,
                })))
            }
            _ => Ok(None),
        }
    }

    /// The next item from the open chunk, if any: `Some(None)` for a record that hands out
    /// nothing or the end of the chunk.
    fn next_in_chunk(&mut self) -> Option<Option<Result<McapEvent<'a>, ReadError>>> {
        let chunk = self.chunk.as_mut()?;
        let at = chunk.pos;
        if at >= chunk.data.len() {
            let span = chunk.span.take();
            self.chunk = None;
            return Some(span.map(|s| Ok(McapEvent::ChunkEnd(s))));
        }
        let in_chunk = |chunk: &ChunkCursor<'_>, what: String| ReadErrorKind::InChunk {
            compression: display_compression(&chunk.compression),
            records_in_chunk: chunk.records,
            detail: format!(
                "at byte {at} of its {} uncompressed bytes: {what}",
                chunk.data.len()
            ),
        };
        let offset = chunk.offset;
        let record = match split_record(&chunk.data, at) {
            Ok((opcode, body, end)) => {
                let record = parse_record(opcode, body)
                    .map(Record::into_owned)
                    .map_err(|e| {
                        format!("malformed {} record: {}", opcode_name(opcode), chain(&e))
                    });
                chunk.pos = end;
                record
            }
            Err(what) => Err(what),
        };
        let record = match record {
            Ok(r) => r,
            Err(what) => {
                let kind = in_chunk(chunk, what);
                return Some(self.fail(offset, kind));
            }
        };
        chunk.records += 1;
        chunk.last_record = at;
        if let Some(span) = &mut chunk.span {
            match &record {
                Record::Schema { header, .. } => span.schema_ids.push(header.id),
                Record::Channel(c) => span.channel_ids.push(c.id),
                _ => {}
            }
        }
        match self.link(record) {
            Ok(Some(event)) => Some(Some(Ok(event))),
            Ok(None) => Some(None),
            Err(kind) => Some(self.fail(offset, kind)),
        }
    }

    fn start(&mut self) -> Result<(), ReadErrorKind> {
        let buf = self.buf;
        if buf.is_empty() {
            return Err(ReadErrorKind::Empty);
        }
        if buf.len() < MAGIC.len() && MAGIC.starts_with(buf) {
            return Err(ReadErrorKind::Truncated {
                what: format!(
                    "the file is {} bytes, shorter than the 8-byte magic",
                    buf.len()
                ),
            });
        }
        if !buf.starts_with(MAGIC) {
            let found = buf[..buf.len().min(MAGIC.len())].to_vec();
            return Err(ReadErrorKind::BadMagic { found });
        }
        self.pos = MAGIC.len();
        self.phase = Phase::Data;
        Ok(())
    }
}

fn display_compression(c: &str) -> String {
    if c.is_empty() {
        "uncompressed".into()
    } else {
        c.into()
    }
}

impl<'a> Iterator for McapWalker<'a> {
    type Item = Result<McapEvent<'a>, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            match self.next_in_chunk() {
                Some(Some(item)) => return Some(item),
                Some(None) => continue,
                None => {}
            }
            match self.phase {
                Phase::Done => return None,
                Phase::Start => {
                    if let Err(kind) = self.start() {
                        return self.fail(0, kind);
                    }
                    continue;
                }
                Phase::Data | Phase::Summary => {}
            }
            let buf = self.buf;
            let at = self.pos;
            crate::fault::at(at as u64);
            if at == buf.len() {
                let records = self.records;
                return self.fail(at, ReadErrorKind::NoFooter { records });
            }
            let (opcode, body, end) = match split_record(buf, at) {
                Ok(r) => r,
                Err(what) => return self.fail(at, ReadErrorKind::Truncated { what }),
            };
            self.pos = end;
            self.records += 1;
            if self.records == 1 && opcode != op::HEADER {
                let found = opcode_name(opcode);
                return self.fail(at, ReadErrorKind::NoHeader { found });
            }
            let record = match parse_record(opcode, body) {
                Ok(r) => r,
                Err(source) => {
                    let record = opcode_name(opcode);
                    return self.fail(at, ReadErrorKind::Malformed { record, source });
                }
            };
            match record {
                Record::Header(h) => return Some(Ok(McapEvent::Header(h))),
                Record::Chunk { header, data } => match decompress(&header, &data) {
                    Ok(data) => {
                        let span = self.chunk_ends.then(|| ChunkSpan {
                            record: &buf[at..end],
                            message_start_time: header.message_start_time,
                            message_end_time: header.message_end_time,
                            compression: header.compression.clone(),
                            compressed_size: header.compressed_size,
                            uncompressed_size: header.uncompressed_size,
                            schema_ids: Vec::new(),
                            channel_ids: Vec::new(),
                        });
                        self.chunk = Some(ChunkCursor {
                            data,
                            pos: 0,
                            offset: at,
                            compression: header.compression,
                            records: 0,
                            last_record: 0,
                            span,
                        })
                    }
                    Err(detail) => {
                        let kind = ReadErrorKind::InChunk {
                            compression: display_compression(&header.compression),
                            records_in_chunk: 0,
                            detail,
                        };
                        return self.fail(at, kind);
                    }
                },
                Record::DataEnd(_) => self.phase = Phase::Summary,
                Record::Attachment { header, data, .. } if self.phase == Phase::Data => {
                    let kind = OuterKind::Attachment {
                        log_time: header.log_time,
                        create_time: header.create_time,
                        name: header.name,
                        media_type: header.media_type,
                        data_size: data.len() as u64,
                    };
                    let record = &buf[at..end];
                    return Some(Ok(McapEvent::Outer(OuterRecord { record, kind })));
                }
                Record::Metadata(m) if self.phase == Phase::Data => {
                    let kind = OuterKind::Metadata { name: m.name };
                    let record = &buf[at..end];
                    return Some(Ok(McapEvent::Outer(OuterRecord { record, kind })));
                }
                Record::Footer(_) => {
                    let tail = &buf[self.pos..];
                    if tail.len() < MAGIC.len() && MAGIC.starts_with(tail) {
                        let what = "the file ends inside its closing magic bytes".to_string();
                        return self.fail(self.pos, ReadErrorKind::Truncated { what });
                    }
                    if !tail.starts_with(MAGIC) {
                        let kind = ReadErrorKind::Inconsistent(
                            "the footer is not followed by the closing magic bytes".into(),
                        );
                        return self.fail(self.pos, kind);
                    }
                    self.phase = Phase::Done;
                    return None;
                }
                other => match self.link(other) {
                    Ok(Some(event)) => return Some(Ok(event)),
                    Ok(None) => {}
                    Err(kind) => return self.fail(at, kind),
                },
            }
        }
    }
}
