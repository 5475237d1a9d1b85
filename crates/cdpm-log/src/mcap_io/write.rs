//! A chunked MCAP writer built for throughput: `cdpm fuse` writes some 3 KB per sample.
//!
//! [`AtomicMcapWriter`](super::AtomicMcapWriter) (the mcap crate's writer) serialises each
//! record through a streaming compressor on the thread that writes. Here the producer appends
//! records to an open chunk as plain bytes ([`Chunker`]); each full chunk is compressed in one
//! call, which is cheaper than streaming, and, with [`with_chunk_writer`]'s `parallel`, on
//! worker threads, several chunks at once and alongside the producer. A file thread writes the
//! chunks in the order they were closed, each followed by its message indexes, and at the end
//! the summary (schemas, channels, statistics, chunk indexes, summary offsets) and the footer,
//! then moves the temporary file onto the output path, like `AtomicMcapWriter`: a failed or
//! interrupted write leaves no partial file under the output's name. The file does not
//! depend on the number of threads. Measured on the 1-hour log, it takes about half the CPU
//! time of the crate's writer at the same level, chunk size and threads, for a file of the same
//! size (docs/performance.md §MCAP reading and writing); `mcap_io/write_tests.rs` checks its
//! files with the crate's reader.
//!
//! The layout follows the mcap crate's (every message indexed, the summary repeating every
//! schema and channel), with two differences: schema and channel records are written outside
//! chunks, as they are added; and channels can be put in groups ([`Chunker::add_group`]),
//! each with its own open chunk and compression, so that messages that compress alike are
//! compressed together.

use std::borrow::Cow;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::sync::{Arc, Mutex};

use mcap::records::op;
use mcap::{Channel, MAGIC, Message};

use super::atomic::{Finished, WriteError, flushed, temp_file_for};
use super::read::{ChunkSpan, OuterRecord};
use super::records::{
    ChannelDef, SchemaDef, channel_record, close_record, message_indexes, open_record, put_str,
    schema_record,
};
use super::streaming::StreamingFile;
use super::summary::{self, ChunkEntry, Indexes, Listing};

/// The writer has stopped (on an error, which [`with_chunk_writer`] returns).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the output writer stopped")]
pub struct WriterStopped;

/// How chunks are compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChunkCompression {
    /// Uncompressed chunks.
    None,
    /// zstd at this level (negative levels are zstd's fast modes).
    Zstd(i32),
    /// lz4 frames, default (fast) level.
    Lz4,
}

impl ChunkCompression {
    /// The chunk record's compression name.
    fn name(self) -> &'static str {
        match self {
            ChunkCompression::None => "",
            ChunkCompression::Zstd(_) => "zstd",
            ChunkCompression::Lz4 => "lz4",
        }
    }
}

/// What goes into the file's header record, and how chunks are made.
#[derive(Debug, Clone, PartialEq)]
pub struct ChunkOptions {
    pub profile: String,
    pub library: String,
    pub compression: ChunkCompression,
    /// A chunk is closed (before the next message) once its uncompressed records reach this
    /// many bytes.
    pub chunk_size: usize,
}

impl Default for ChunkOptions {
    /// cdpm's output: profile `ros2`, zstd level 1, 1 MiB chunks (the mcap crate's default).
    fn default() -> Self {
        ChunkOptions {
            profile: "ros2".into(),
            library: concat!("cdpm/", env!("CARGO_PKG_VERSION")).into(),
            compression: ChunkCompression::Zstd(1),
            chunk_size: 1 << 20,
        }
    }
}

/// The records of a chunk, uncompressed, with what its header and message indexes need.
#[derive(Debug)]
pub struct ClosedChunk {
    compression: ChunkCompression,
    records: Vec<u8>,
    /// Smallest and largest message log time.
    bounds: Option<(u64, u64)>,
    /// Channel, log time and record offset of each message, in record order.
    index: Vec<(u16, u64, u64)>,
}

impl ClosedChunk {
    fn empty(compression: ChunkCompression, capacity: usize) -> Self {
        ClosedChunk {
            compression,
            records: Vec::with_capacity(capacity),
            bounds: None,
            index: Vec::new(),
        }
    }
}

/// A chunk of the input, copied unchanged: its record as stored, and the channel, log time
/// and record offset of each of its messages (for its message indexes).
#[derive(Debug)]
pub struct RawChunk<'a> {
    pub span: ChunkSpan<'a>,
    pub index: Vec<(u16, u64, u64)>,
}

/// What the producer hands on, in file order.
enum Job<'a> {
    /// A chunk to compress.
    Compress(ClosedChunk),
    /// A chunk to copy.
    Raw(RawChunk<'a>),
    /// Records to write as they are, outside chunks.
    Records(Vec<u8>),
    /// An input's attachment or metadata record to copy.
    Outer(OuterRecord<'a>),
}

/// A job done: what the file thread writes.
enum Ready<'a> {
    Chunk(ReadyChunk<'a>),
    Records(Vec<u8>),
    Outer(OuterRecord<'a>),
}

/// A chunk record, its message index records laid out, ready to write.
#[derive(Debug)]
struct ReadyChunk<'a> {
    /// The whole chunk record (opcode, length, header, compressed records).
    record: Cow<'a, [u8]>,
    bounds: (u64, u64),
    compression: String,
    compressed_size: u64,
    uncompressed_size: u64,
    /// The message index records, one per channel in channel order.
    indexes: Vec<u8>,
    /// Offset of each channel's message index within `indexes`.
    index_offsets: Vec<(u16, u64)>,
}

/// Per-thread compression state (a reused zstd context).
#[derive(Default)]
struct Compressors {
    zstd: Option<(i32, zstd::bulk::Compressor<'static>)>,
}

impl Compressors {
    fn compress(&mut self, compression: ChunkCompression, data: &[u8]) -> std::io::Result<Vec<u8>> {
        match compression {
            ChunkCompression::None => Ok(data.to_vec()),
            ChunkCompression::Zstd(level) => {
                let ctx = match &mut self.zstd {
                    Some((l, c)) if *l == level => c,
                    slot => &mut slot.insert((level, zstd::bulk::Compressor::new(level)?)).1,
                };
                ctx.compress(data)
            }
            ChunkCompression::Lz4 => {
                // As the mcap crate writes it: no block checksum (the chunk has a CRC), which
                // some MCAP tools do not check correctly.
                let mut enc = lz4::EncoderBuilder::new()
                    .block_checksum(lz4::liblz4::BlockChecksum::NoBlockChecksum)
                    .build(Vec::with_capacity(data.len() / 2))?;
                enc.write_all(data)?;
                let (out, result) = enc.finish();
                result.map(|()| out)
            }
        }
    }

    /// Does a job: compresses a chunk, lays out the message indexes.
    fn prepare<'a>(&mut self, job: Job<'a>) -> std::io::Result<Ready<'a>> {
        match job {
            Job::Records(r) => Ok(Ready::Records(r)),
            Job::Outer(r) => Ok(Ready::Outer(r)),
            Job::Raw(raw) => {
                let (indexes, index_offsets) = message_indexes(raw.index);
                let s = raw.span;
                Ok(Ready::Chunk(ReadyChunk {
                    record: Cow::Borrowed(s.record),
                    bounds: (s.message_start_time, s.message_end_time),
                    compression: s.compression,
                    compressed_size: s.compressed_size,
                    uncompressed_size: s.uncompressed_size,
                    indexes,
                    index_offsets,
                }))
            }
            Job::Compress(c) => {
                let data = self.compress(c.compression, &c.records)?;
                let bounds = c.bounds.unwrap_or((0, 0));
                let name = c.compression.name();
                let mut record = Vec::with_capacity(data.len() + 64);
                let at = open_record(&mut record, op::CHUNK);
                record.extend_from_slice(&bounds.0.to_le_bytes());
                record.extend_from_slice(&bounds.1.to_le_bytes());
                record.extend_from_slice(&(c.records.len() as u64).to_le_bytes());
                record.extend_from_slice(&crc32fast::hash(&c.records).to_le_bytes());
                put_str(&mut record, name);
                record.extend_from_slice(&(data.len() as u64).to_le_bytes());
                record.extend_from_slice(&data);
                close_record(&mut record, at);
                let (indexes, index_offsets) = message_indexes(c.index);
                Ok(Ready::Chunk(ReadyChunk {
                    record: Cow::Owned(record),
                    bounds,
                    compression: name.into(),
                    compressed_size: data.len() as u64,
                    uncompressed_size: c.records.len() as u64,
                    indexes,
                    index_offsets,
                }))
            }
        }
    }
}

/// The file end: writes chunks in order and, at the end, the summary.
pub struct McapFileWriter {
    target: PathBuf,
    out: BufWriter<StreamingFile>,
    pos: u64,
    /// CRC of the data section so far (from the magic on).
    crc: crc32fast::Hasher,
    /// The summary's indexes (taken by `finish`).
    indexes: Option<Indexes>,
    /// Tests: writing fails past this many bytes, as on a full disk.
    #[cfg(test)]
    fail_after: Option<u64>,
}

impl McapFileWriter {
    /// Starts writing `path` (a temporary file next to it; [`with_chunk_writer`] finishes it).
    pub fn create(path: impl AsRef<Path>, options: &ChunkOptions) -> Result<Self, WriteError> {
        let target = path.as_ref().to_path_buf();
        let temp = temp_file_for(&target)?;
        let dir = temp.path().parent().unwrap_or(Path::new(".")).to_path_buf();
        let indexes =
            Indexes::new(&dir).map_err(|source| WriteError::CreateTemp { dir, source })?;
        let mut w = McapFileWriter {
            target,
            out: BufWriter::with_capacity(1 << 20, StreamingFile::new(temp)),
            pos: 0,
            crc: crc32fast::Hasher::new(),
            indexes: Some(indexes),
            #[cfg(test)]
            fail_after: None,
        };
        let mut head = MAGIC.to_vec();
        let at = open_record(&mut head, op::HEADER);
        put_str(&mut head, &options.profile);
        put_str(&mut head, &options.library);
        close_record(&mut head, at);
        w.put(&head)?;
        Ok(w)
    }

    fn put(&mut self, bytes: &[u8]) -> Result<(), WriteError> {
        #[cfg(test)]
        if self
            .fail_after
            .is_some_and(|limit| self.pos + bytes.len() as u64 > limit)
        {
            return Err(WriteError::Io {
                path: self.target.clone(),
                source: std::io::Error::other("no space left (test)"),
            });
        }
        self.crc.update(bytes);
        self.pos += bytes.len() as u64;
        self.out.write_all(bytes).map_err(|source| WriteError::Io {
            path: self.target.clone(),
            source,
        })
    }

    fn io(&self, source: std::io::Error) -> WriteError {
        WriteError::Io {
            path: self.target.clone(),
            source,
        }
    }

    fn write(&mut self, r: &Ready<'_>) -> Result<(), WriteError> {
        let c = match r {
            Ready::Records(bytes) => return self.put(bytes),
            Ready::Outer(rec) => {
                if let Some(ix) = &mut self.indexes {
                    ix.outer(self.pos, rec);
                }
                return self.put(rec.record);
            }
            Ready::Chunk(c) => c,
        };
        let start = self.pos;
        self.put(&c.record)?;
        let index_start = self.pos;
        self.put(&c.indexes)?;
        let offsets: Vec<(u16, u64)> = c
            .index_offsets
            .iter()
            .map(|&(ch, off)| (ch, index_start + off))
            .collect();
        let entry = ChunkEntry {
            start,
            length: c.record.len() as u64,
            bounds: c.bounds,
            message_indexes: &offsets,
            message_index_length: c.indexes.len() as u64,
            compression: &c.compression,
            compressed_size: c.compressed_size,
            uncompressed_size: c.uncompressed_size,
        };
        match &mut self.indexes {
            Some(ix) => ix.chunk(&entry).map_err(|e| self.io(e)),
            None => Err(WriteError::Stopped),
        }
    }

    /// Writes the data end, the summary and the footer; returns the complete file, to be
    /// persisted onto the output path (or dropped, which deletes it).
    fn finish(mut self, content: &SummaryContent) -> Result<Finished, WriteError> {
        let mut end = Vec::new();
        let at = open_record(&mut end, op::DATA_END);
        end.extend_from_slice(&self.crc.clone().finalize().to_le_bytes());
        close_record(&mut end, at);
        self.put(&end)?;
        let st = &content.stats;
        let listing = Listing {
            schemas: &content.schemas,
            channels: &content.channels,
            message_count: st.channel_message_counts.values().sum(),
            bounds: st.bounds.unwrap_or((0, 0)),
            channel_message_counts: &st.channel_message_counts,
        };
        let start = self.pos;
        let indexes = self.indexes.take().ok_or(WriteError::Stopped)?;
        let mut failure = None;
        let written = summary::write(start, &listing, indexes, &mut |b| {
            self.put(b).map_err(|e| {
                let io = std::io::Error::other(e.to_string());
                failure = Some(e);
                io
            })
        });
        if let Err(e) = written {
            return Err(failure.unwrap_or_else(|| self.io(e)));
        }
        flushed(self.out, &self.target)
    }
}

/// What the summary needs from the producer.
#[derive(Debug, Default)]
struct SummaryContent {
    schemas: BTreeMap<u16, SchemaDef>,
    channels: BTreeMap<u16, ChannelDef>,
    stats: Stats,
}

#[derive(Debug, Default)]
struct Stats {
    bounds: Option<(u64, u64)>,
    channel_message_counts: BTreeMap<u16, u64>,
}

/// Where the producer's jobs go, in file order.
trait ChunkSink<'a> {
    fn put(&mut self, job: Job<'a>) -> Result<(), WriterStopped>;
    /// The file, for a sink that writes it itself (or its error).
    fn into_file(self: Box<Self>) -> Option<Result<McapFileWriter, WriteError>>;
}

/// Compresses and writes on the producer's thread.
struct InlineSink {
    compressors: Compressors,
    file: Option<McapFileWriter>,
    error: Option<WriteError>,
}

impl<'a> ChunkSink<'a> for InlineSink {
    fn put(&mut self, job: Job<'a>) -> Result<(), WriterStopped> {
        let Some(file) = &mut self.file else {
            return Err(WriterStopped);
        };
        let done = self
            .compressors
            .prepare(job)
            .map_err(|source| WriteError::Io {
                path: file.target.clone(),
                source,
            })
            .and_then(|r| file.write(&r));
        if let Err(e) = done {
            self.error = Some(e);
            self.file = None;
            return Err(WriterStopped);
        }
        Ok(())
    }

    fn into_file(self: Box<Self>) -> Option<Result<McapFileWriter, WriteError>> {
        Some(match (self.error, self.file) {
            (Some(e), _) => Err(e),
            (None, Some(file)) => Ok(file),
            (None, None) => Err(WriteError::Stopped),
        })
    }
}

/// Hands jobs, numbered, to the compression threads.
struct ThreadSink<'a> {
    jobs: SyncSender<(u64, Job<'a>)>,
    next: u64,
}

impl<'a> ChunkSink<'a> for ThreadSink<'a> {
    fn put(&mut self, job: Job<'a>) -> Result<(), WriterStopped> {
        self.jobs
            .send((self.next, job))
            .map_err(|_| WriterStopped)?;
        self.next += 1;
        Ok(())
    }

    fn into_file(self: Box<Self>) -> Option<Result<McapFileWriter, WriteError>> {
        // Dropping the sender lets the workers, then the file thread, finish.
        None
    }
}

/// The producer's end: appends messages to the open chunk of their channel's group, hands
/// full chunks (and copied chunks) on, and keeps what the summary needs. Schema and channel
/// records are written outside chunks as they are added, ahead of any chunk that uses them
/// whichever group closes first. Channel IDs, schema IDs and sequence
/// numbers are assigned as the mcap crate's writer does (the first free ID from 1, or from
/// [`Chunker::first_ids`]; identical definitions shared), except for copies that keep their
/// input IDs ([`Chunker::copy_channel_as`]).
pub struct Chunker<'a> {
    chunk_size: usize,
    /// The open chunk of each group of channels, and the group's compression.
    groups: Vec<ClosedChunk>,
    /// Per output channel ID: its group, next sequence number and message count (a vector,
    /// not a map: several lookups per message).
    channels: Vec<ChannelState>,
    sink: Box<dyn ChunkSink<'a> + 'a>,
    schema_ids: HashMap<SchemaDef, u16>,
    channel_ids: HashMap<ChannelDef, u16>,
    next_schema: u16,
    next_channel: u16,
    summary: SummaryContent,
    /// Input channel ID → output channel ID (0: not copied yet).
    copied: Vec<u16>,
    /// Why writing stopped on the producer's side.
    error: Option<WriteError>,
}

impl<'a> Chunker<'a> {
    fn new(
        chunk_size: usize,
        compression: ChunkCompression,
        sink: Box<dyn ChunkSink<'a> + 'a>,
    ) -> Self {
        Chunker {
            chunk_size,
            groups: vec![ClosedChunk::empty(compression, 0)],
            channels: Vec::new(),
            sink,
            schema_ids: HashMap::new(),
            channel_ids: HashMap::new(),
            next_schema: 1,
            next_channel: 1,
            summary: SummaryContent::default(),
            copied: Vec::new(),
            error: None,
        }
    }

    fn fail(&mut self, e: WriteError) -> WriterStopped {
        self.error.get_or_insert(e);
        WriterStopped
    }

    /// Hands on group `g`'s open chunk, if it holds anything.
    fn close(&mut self, g: usize) -> Result<(), WriterStopped> {
        let open = &self.groups[g];
        if open.records.is_empty() {
            return Ok(());
        }
        let next = ClosedChunk::empty(open.compression, self.chunk_size + self.chunk_size / 8);
        let full = std::mem::replace(&mut self.groups[g], next);
        self.sink.put(Job::Compress(full))
    }

    fn close_all(&mut self) -> Result<(), WriterStopped> {
        (0..self.groups.len()).try_for_each(|g| self.close(g))
    }

    /// A new group of channels whose chunks are compressed with `compression` (the first
    /// group, of every channel not put elsewhere, has the [`ChunkOptions`]' compression).
    /// Messages that compress alike are better compressed together: e.g. poses with
    /// covariances (mostly incompressible doubles) apart from JSON text, at a faster setting.
    pub fn add_group(&mut self, compression: ChunkCompression) -> usize {
        self.groups.push(ClosedChunk::empty(compression, 0));
        self.groups.len() - 1
    }

    /// Puts a channel's messages into group `group` (from [`Chunker::add_group`]).
    pub fn set_group(&mut self, channel_id: u16, group: usize) {
        if group < self.groups.len() {
            self.state(channel_id).group = group;
        }
    }

    fn state(&mut self, channel_id: u16) -> &mut ChannelState {
        let i = usize::from(channel_id);
        if i >= self.channels.len() {
            self.channels.resize(i + 1, ChannelState::default());
        }
        &mut self.channels[i]
    }

    /// The output ID of a copied input channel.
    fn copied_as(&self, input: u16) -> Option<u16> {
        self.copied
            .get(usize::from(input))
            .copied()
            .filter(|&id| id != 0)
    }

    fn set_copied(&mut self, input: u16, id: u16) {
        let i = usize::from(input);
        if i >= self.copied.len() {
            self.copied.resize(i + 1, 0);
        }
        self.copied[i] = id;
    }

    /// Writes records outside chunks, next in file order.
    fn records(&mut self, records: Vec<u8>) -> Result<(), WriterStopped> {
        if records.is_empty() {
            return Ok(());
        }
        self.sink.put(Job::Records(records))
    }

    /// Where automatic IDs start (both at least 1): above a copied input's own IDs, so that
    /// they can be kept.
    pub fn first_ids(&mut self, schema: u16, channel: u16) {
        self.next_schema = schema.max(1);
        self.next_channel = channel.max(1);
    }

    /// The schema and channel IDs in use.
    pub fn ids(&self) -> (BTreeSet<u16>, BTreeSet<u16>) {
        (
            self.summary.schemas.keys().copied().collect(),
            self.summary.channels.keys().copied().collect(),
        )
    }

    /// The first free ID from `next` on.
    fn free_id<T>(next: &mut u16, taken: &BTreeMap<u16, T>) -> Option<u16> {
        while taken.contains_key(next) {
            *next = next.checked_add(1)?;
        }
        let id = *next;
        *next = next.saturating_add(1);
        Some(id)
    }

    /// Adds a schema (or returns the ID of an identical one).
    pub fn add_schema(
        &mut self,
        name: &str,
        encoding: &str,
        data: &[u8],
    ) -> Result<u16, WriterStopped> {
        let def = SchemaDef {
            name: name.into(),
            encoding: encoding.into(),
            data: data.into(),
        };
        if let Some(&id) = self.schema_ids.get(&def) {
            return Ok(id);
        }
        let Some(id) = Self::free_id(&mut self.next_schema, &self.summary.schemas) else {
            return Err(self.fail(WriteError::TooMany("schemas")));
        };
        let mut records = Vec::new();
        schema_record(&mut records, id, &def);
        self.schema_ids.insert(def.clone(), id);
        self.summary.schemas.insert(id, def);
        self.records(records)?;
        Ok(id)
    }

    /// Adds a channel (or returns the ID of an identical one); `schema_id` 0 for none.
    pub fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        message_encoding: &str,
        metadata: &BTreeMap<String, String>,
    ) -> Result<u16, WriterStopped> {
        let def = ChannelDef {
            schema_id,
            topic: topic.into(),
            message_encoding: message_encoding.into(),
            metadata: metadata.clone(),
        };
        if let Some(&id) = self.channel_ids.get(&def) {
            return Ok(id);
        }
        let Some(id) = Self::free_id(&mut self.next_channel, &self.summary.channels) else {
            return Err(self.fail(WriteError::TooMany("channels")));
        };
        let mut records = Vec::new();
        channel_record(&mut records, id, &def);
        self.channel_ids.insert(def.clone(), id);
        self.summary.channels.insert(id, def);
        self.state(id).defined = true;
        self.records(records)?;
        Ok(id)
    }

    /// Adds (once) the output copy of an input channel and its schema, with new IDs; returns
    /// its output ID.
    pub fn copy_channel(&mut self, input: &Channel<'_>) -> Result<u16, WriterStopped> {
        if let Some(id) = self.copied_as(input.id) {
            return Ok(id);
        }
        let schema_id = match &input.schema {
            Some(s) => self.add_schema(&s.name, &s.encoding, &s.data)?,
            None => 0,
        };
        let id = self.add_channel(
            schema_id,
            &input.topic,
            &input.message_encoding,
            &input.metadata,
        )?;
        self.set_copied(input.id, id);
        Ok(id)
    }

    /// Adds the output copy of an input channel as channel `id` with schema `schema_id` (IDs
    /// from a [`CopyIds`]), its records written ahead of anything that uses them. Adding it
    /// again is a no-op; an ID already used otherwise is an error.
    pub fn copy_channel_as(
        &mut self,
        input: &Channel<'_>,
        id: u16,
        schema_id: u16,
    ) -> Result<(), WriterStopped> {
        let mut records = Vec::new();
        let schema = input.schema.as_ref().filter(|_| schema_id != 0);
        if let Some(s) = schema {
            let def = SchemaDef {
                name: s.name.clone(),
                encoding: s.encoding.clone(),
                data: s.data.to_vec(),
            };
            match self.summary.schemas.get(&schema_id) {
                Some(known) if *known == def => {}
                Some(_) => return Err(self.fail(WriteError::IdTaken("schema", schema_id))),
                None => {
                    schema_record(&mut records, schema_id, &def);
                    self.summary.schemas.insert(schema_id, def);
                }
            }
        }
        let def = ChannelDef {
            schema_id: if schema.is_some() { schema_id } else { 0 },
            topic: input.topic.clone(),
            message_encoding: input.message_encoding.clone(),
            metadata: input.metadata.clone(),
        };
        match self.summary.channels.get(&id) {
            Some(known) if *known == def => {}
            Some(_) => return Err(self.fail(WriteError::IdTaken("channel", id))),
            None => {
                channel_record(&mut records, id, &def);
                self.summary.channels.insert(id, def);
                self.state(id).defined = true;
            }
        }
        self.set_copied(input.id, id);
        self.records(records)
    }

    fn message(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), WriterStopped> {
        // Closed before a message, as the mcap crate does: every chunk holds messages (a
        // chunk without any has no message index, which some readers take for damage).
        let state = self.state(channel_id);
        state.messages += 1;
        let g = state.group;
        if self.groups[g].records.len() >= self.chunk_size {
            self.close(g)?;
        }
        let open = &mut self.groups[g];
        let offset = open.records.len() as u64;
        open.records.push(op::MESSAGE);
        open.records
            .extend_from_slice(&(22 + data.len() as u64).to_le_bytes());
        open.records.extend_from_slice(&channel_id.to_le_bytes());
        open.records.extend_from_slice(&sequence.to_le_bytes());
        open.records.extend_from_slice(&log_time.to_le_bytes());
        open.records.extend_from_slice(&publish_time.to_le_bytes());
        open.records.extend_from_slice(data);
        open.index.push((channel_id, log_time, offset));
        open.bounds = Some(widen(open.bounds, log_time, log_time));
        self.summary.stats.bounds = Some(widen(self.summary.stats.bounds, log_time, log_time));
        Ok(())
    }

    /// Copies an input message through unchanged (times, sequence, payload).
    pub fn copy_message(&mut self, m: &Message<'_>) -> Result<(), WriterStopped> {
        let id = self.copy_channel(&m.channel)?;
        self.message(id, m.sequence, m.log_time, m.publish_time, &m.data)
    }

    /// Copies an attachment or metadata record of the input unchanged (outside chunks, next
    /// in file order).
    pub fn copy_record(&mut self, r: OuterRecord<'a>) -> Result<(), WriterStopped> {
        self.sink.put(Job::Outer(r))
    }

    /// Copies a chunk of the input unchanged. Its channels must have been added with their
    /// input IDs ([`Chunker::copy_channel_as`]).
    pub fn copy_chunk(&mut self, raw: RawChunk<'a>) -> Result<(), WriterStopped> {
        for &(channel, log_time, _) in &raw.index {
            if self.copied_as(channel) != Some(channel) {
                return Err(self.fail(WriteError::UnknownChannel(channel)));
            }
            self.state(channel).messages += 1;
            self.summary.stats.bounds = Some(widen(self.summary.stats.bounds, log_time, log_time));
        }
        self.sink.put(Job::Raw(raw))
    }

    /// Writes raw payload bytes on an output channel; sequence numbers count up from 0.
    pub fn write_raw(
        &mut self,
        channel_id: u16,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), WriterStopped> {
        let defined = self
            .channels
            .get(usize::from(channel_id))
            .is_some_and(|c| c.defined);
        if !defined {
            return Err(self.fail(WriteError::UnknownChannel(channel_id)));
        }
        let state = self.state(channel_id);
        let sequence = state.sequence;
        state.sequence = sequence.wrapping_add(1);
        self.message(channel_id, sequence, log_time, publish_time, data)
    }

    /// The summary's content, once everything is written.
    fn finish_summary(&mut self) -> SummaryContent {
        let mut s = std::mem::take(&mut self.summary);
        s.stats.channel_message_counts = self
            .channels
            .iter()
            .enumerate()
            .filter(|(_, c)| c.messages > 0)
            .map(|(id, c)| (id as u16, c.messages))
            .collect();
        s
    }
}

/// What the chunker tracks per output channel.
#[derive(Debug, Clone, Copy, Default)]
struct ChannelState {
    defined: bool,
    group: usize,
    sequence: u32,
    messages: u64,
}

fn widen(b: Option<(u64, u64)>, lo: u64, hi: u64) -> (u64, u64) {
    match b {
        None => (lo, hi),
        Some((a, b)) => (a.min(lo), b.max(hi)),
    }
}

/// Output IDs for the channels and schemas of a copied input: each keeps its input ID where
/// that is free (so that the input's chunks can be copied unchanged), else takes the next
/// free one. Decided once per input ID, in the order the reader meets them, on the reader's
/// side, so that it knows which chunks it may hand on whole.
#[derive(Debug, Clone)]
pub struct CopyIds {
    taken_schemas: BTreeSet<u16>,
    taken_channels: BTreeSet<u16>,
    schemas: HashMap<u16, u16>,
    channels: HashMap<u16, (u16, u16)>,
}

impl CopyIds {
    /// Around the IDs of a [`Chunker`]'s own channels ([`Chunker::ids`]).
    pub fn new(ids: (BTreeSet<u16>, BTreeSet<u16>)) -> Self {
        CopyIds {
            taken_schemas: ids.0,
            taken_channels: ids.1,
            schemas: HashMap::new(),
            channels: HashMap::new(),
        }
    }

    fn pick(taken: &mut BTreeSet<u16>, want: u16) -> Option<u16> {
        let id = if taken.contains(&want) {
            (1..=u16::MAX).find(|i| !taken.contains(i))?
        } else {
            want
        };
        taken.insert(id);
        Some(id)
    }

    /// The output IDs (channel, schema; 0 for none) of an input channel; `None` when every
    /// ID is taken.
    pub fn channel(&mut self, c: &Channel<'_>) -> Option<(u16, u16)> {
        if let Some(&ids) = self.channels.get(&c.id) {
            return Some(ids);
        }
        let schema = match &c.schema {
            None => 0,
            Some(s) => match self.schemas.get(&s.id) {
                Some(&id) => id,
                None => {
                    let id = Self::pick(&mut self.taken_schemas, s.id)?;
                    self.schemas.insert(s.id, id);
                    id
                }
            },
        };
        let id = Self::pick(&mut self.taken_channels, c.id)?;
        self.channels.insert(c.id, (id, schema));
        Some((id, schema))
    }

    /// Whether the input's channel `id` was given its own ID (and so was its schema).
    pub fn kept_channel(&self, id: u16) -> bool {
        self.channels.get(&id).is_some_and(|&(out, _)| out == id)
    }

    /// Whether the input's schema `id` was given its own ID.
    pub fn kept_schema(&self, id: u16) -> bool {
        self.schemas.get(&id) == Some(&id)
    }
}

/// Runs `f` with a [`Chunker`] writing into `file`, then finishes the file. Returns the
/// file's outcome (the complete file, not yet moved onto the output path, or the first
/// write error) and `f`'s. When writing fails,
/// the chunker's calls fail with [`WriterStopped`] from then on.
///
/// `parallel`: chunks are compressed on `threads` worker threads and written on another,
/// while `f` runs; otherwise all on the caller's thread. The file is the same either way.
pub fn with_chunk_writer<'a, R>(
    file: McapFileWriter,
    options: &ChunkOptions,
    parallel: bool,
    threads: usize,
    f: impl FnOnce(&mut Chunker<'a>) -> R,
) -> (Result<Finished, WriteError>, R) {
    let compression = options.compression;
    let chunk_size = options.chunk_size.max(1);
    // Runs `f`, flushes the open chunk; returns f's result, the summary, the first error on
    // the producer's side, and the file if the sink wrote it itself.
    let run = |sink: Box<dyn ChunkSink<'a> + 'a>| {
        let mut c = Chunker::new(chunk_size, compression, sink);
        let r = f(&mut c);
        let _ = c.close_all();
        let summary = c.finish_summary();
        let error = c.error.take();
        (r, summary, error, c.sink.into_file())
    };
    let finish =
        |error: Option<WriteError>, file: Result<McapFileWriter, WriteError>, summary| match (
            error, file,
        ) {
            (Some(e), _) | (None, Err(e)) => Err(e),
            (None, Ok(file)) => file.finish(&summary),
        };
    if !parallel {
        let sink = InlineSink {
            compressors: Compressors::default(),
            file: Some(file),
            error: None,
        };
        let (r, summary, error, file) = run(Box::new(sink));
        let file = file.unwrap_or(Err(WriteError::Stopped));
        return (finish(error, file, summary), r);
    }
    std::thread::scope(|scope| {
        let threads = threads.max(1);
        let (job_tx, job_rx) = sync_channel::<(u64, Job<'a>)>(2 * threads);
        let job_rx = Arc::new(Mutex::new(job_rx));
        let (done_tx, done_rx) = sync_channel::<Done<'a>>(2 * threads);
        for _ in 0..threads {
            let jobs = Arc::clone(&job_rx);
            let done = done_tx.clone();
            scope.spawn(move || compress_worker(&jobs, &done));
        }
        // Only the workers hold the job queue: when they stop (the file thread failed), the
        // chunker's sends fail instead of waiting for room forever.
        drop(job_rx);
        drop(done_tx);
        let writer = scope.spawn(move || write_in_order(file, done_rx));
        let sink = ThreadSink {
            jobs: job_tx,
            next: 0,
        };
        let (r, summary, error, _) = run(Box::new(sink));
        let file = match writer.join() {
            Ok(w) => w,
            Err(panic) => std::panic::resume_unwind(panic),
        };
        (finish(error, file, summary), r)
    })
}

type Done<'a> = (u64, std::io::Result<Ready<'a>>);

fn compress_worker<'a>(jobs: &Mutex<Receiver<(u64, Job<'a>)>>, done: &SyncSender<Done<'a>>) {
    let mut compressors = Compressors::default();
    loop {
        let job = match jobs.lock() {
            Ok(rx) => rx.recv(),
            Err(_) => return,
        };
        let Ok((seq, job)) = job else { return };
        if done.send((seq, compressors.prepare(job))).is_err() {
            return;
        }
    }
}

/// Writes the jobs' results in their order; returns the file for its summary.
fn write_in_order(
    mut file: McapFileWriter,
    done: Receiver<Done<'_>>,
) -> Result<McapFileWriter, WriteError> {
    let mut next = 0u64;
    let mut waiting = BTreeMap::new();
    for (seq, ready) in done {
        let ready = ready.map_err(|source| WriteError::Io {
            path: file.target.clone(),
            source,
        })?;
        waiting.insert(seq, ready);
        while let Some(r) = waiting.remove(&next) {
            file.write(&r)?;
            next += 1;
        }
    }
    if !waiting.is_empty() {
        // A worker stopped without its job: only by panicking, which the scope re-raises.
        return Err(WriteError::Stopped);
    }
    Ok(file)
}

#[cfg(test)]
#[path = "write_tests.rs"]
pub(crate) mod tests;
