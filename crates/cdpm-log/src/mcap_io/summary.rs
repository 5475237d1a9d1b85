//! The summary section of the chunked writer's files: the indexes gathered while writing,
//! and the summary records, offsets and footer written at the end.
//!
//! A long run writes a hundred thousand chunks and more (one per MiB of records: 10 hours of
//! 1 kHz CoGiRo log), so the chunk index records are not kept in memory: each is encoded as
//! its chunk is written and appended to an anonymous temporary file (deleted by the OS
//! however the process ends), which is copied into the summary at the end. The writer's
//! memory stays the same over any length of log.

use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};

use mcap::records::op;

use super::read::{OuterKind, OuterRecord};
use super::records::{
    SchemaDef, channel_record, close_record, open_record, put_str, schema_record,
};

/// The index records gathered while writing the data section.
pub(super) struct Indexes {
    /// Encoded chunk index records (see the module documentation).
    chunks: BufWriter<File>,
    chunk_count: u32,
    chunk_bytes: u64,
    /// Encoded attachment and metadata index records (as many as the input has).
    attachments: Vec<u8>,
    attachment_count: u32,
    metadata: Vec<u8>,
    metadata_count: u32,
}

/// What a chunk index record holds.
pub(super) struct ChunkEntry<'c> {
    pub start: u64,
    pub length: u64,
    pub bounds: (u64, u64),
    /// Per channel, where its message index starts (absolute offsets).
    pub message_indexes: &'c [(u16, u64)],
    pub message_index_length: u64,
    pub compression: &'c str,
    pub compressed_size: u64,
    pub uncompressed_size: u64,
}

impl Indexes {
    /// With the chunk index spill in `dir` (the output's folder, whose filesystem has room).
    pub(super) fn new(dir: &std::path::Path) -> std::io::Result<Self> {
        Ok(Indexes {
            chunks: BufWriter::with_capacity(1 << 16, tempfile::tempfile_in(dir)?),
            chunk_count: 0,
            chunk_bytes: 0,
            attachments: Vec::new(),
            attachment_count: 0,
            metadata: Vec::new(),
            metadata_count: 0,
        })
    }

    pub(super) fn chunk(&mut self, c: &ChunkEntry<'_>) -> std::io::Result<()> {
        let mut r = Vec::with_capacity(96 + 10 * c.message_indexes.len());
        let at = open_record(&mut r, op::CHUNK_INDEX);
        r.extend_from_slice(&c.bounds.0.to_le_bytes());
        r.extend_from_slice(&c.bounds.1.to_le_bytes());
        r.extend_from_slice(&c.start.to_le_bytes());
        r.extend_from_slice(&c.length.to_le_bytes());
        r.extend_from_slice(&((c.message_indexes.len() * 10) as u32).to_le_bytes());
        for (ch, off) in c.message_indexes {
            r.extend_from_slice(&ch.to_le_bytes());
            r.extend_from_slice(&off.to_le_bytes());
        }
        r.extend_from_slice(&c.message_index_length.to_le_bytes());
        put_str(&mut r, c.compression);
        r.extend_from_slice(&c.compressed_size.to_le_bytes());
        r.extend_from_slice(&c.uncompressed_size.to_le_bytes());
        close_record(&mut r, at);
        self.chunks.write_all(&r)?;
        self.chunk_count += 1;
        self.chunk_bytes += r.len() as u64;
        Ok(())
    }

    /// An attachment or metadata record written at `offset`.
    pub(super) fn outer(&mut self, offset: u64, rec: &OuterRecord<'_>) {
        let length = rec.record.len() as u64;
        match &rec.kind {
            OuterKind::Attachment {
                log_time,
                create_time,
                name,
                media_type,
                data_size,
            } => {
                let r = &mut self.attachments;
                let at = open_record(r, op::ATTACHMENT_INDEX);
                for v in [offset, length, *log_time, *create_time, *data_size] {
                    r.extend_from_slice(&v.to_le_bytes());
                }
                put_str(r, name);
                put_str(r, media_type);
                close_record(r, at);
                self.attachment_count += 1;
            }
            OuterKind::Metadata { name } => {
                let r = &mut self.metadata;
                let at = open_record(r, op::METADATA_INDEX);
                r.extend_from_slice(&offset.to_le_bytes());
                r.extend_from_slice(&length.to_le_bytes());
                put_str(r, name);
                close_record(r, at);
                self.metadata_count += 1;
            }
        }
    }
}

/// What the summary lists besides the indexes.
pub(super) struct Listing<'s> {
    pub schemas: &'s std::collections::BTreeMap<u16, SchemaDef>,
    pub channels: &'s std::collections::BTreeMap<u16, super::records::ChannelDef>,
    pub message_count: u64,
    pub bounds: (u64, u64),
    pub channel_message_counts: &'s std::collections::BTreeMap<u16, u64>,
}

/// Where the summary goes: its CRC, its position in the file, and its groups of records.
struct Out<'p> {
    put: &'p mut dyn FnMut(&[u8]) -> std::io::Result<()>,
    crc: crc32fast::Hasher,
    pos: u64,
    /// (opcode, start, length) of each group, for the summary offsets.
    groups: Vec<(u8, u64, u64)>,
}

impl Out<'_> {
    fn emit(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.crc.update(bytes);
        self.pos += bytes.len() as u64;
        (self.put)(bytes)
    }

    fn group(&mut self, opcode: u8, bytes: &[u8]) -> std::io::Result<()> {
        if !bytes.is_empty() {
            self.groups.push((opcode, self.pos, bytes.len() as u64));
            self.emit(bytes)?;
        }
        Ok(())
    }
}

/// Writes the summary section and the footer through `put`, from file offset `start`.
pub(super) fn write(
    start: u64,
    listing: &Listing<'_>,
    idx: Indexes,
    put: &mut dyn FnMut(&[u8]) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let mut out = Out {
        put,
        crc: crc32fast::Hasher::new(),
        pos: start,
        groups: Vec::new(),
    };
    let mut s = Vec::new();
    for (&id, def) in listing.schemas {
        schema_record(&mut s, id, def);
    }
    out.group(op::SCHEMA, &s)?;
    s.clear();
    for (&id, def) in listing.channels {
        channel_record(&mut s, id, def);
    }
    out.group(op::CHANNEL, &s)?;
    if idx.chunk_count > 0 {
        out.groups.push((op::CHUNK_INDEX, out.pos, idx.chunk_bytes));
        copy_spill(idx.chunks, &mut out)?;
    }
    out.group(op::ATTACHMENT_INDEX, &idx.attachments)?;
    out.group(op::METADATA_INDEX, &idx.metadata)?;
    s.clear();
    let counts = [idx.chunk_count, idx.attachment_count, idx.metadata_count];
    statistics(&mut s, listing, counts);
    out.group(op::STATISTICS, &s)?;
    let offsets_start = out.pos;
    s.clear();
    for &(opcode, at, len) in &out.groups {
        let r = open_record(&mut s, op::SUMMARY_OFFSET);
        s.push(opcode);
        s.extend_from_slice(&at.to_le_bytes());
        s.extend_from_slice(&len.to_le_bytes());
        close_record(&mut s, r);
    }
    // Written out, not closed later: the CRC below covers its length.
    s.push(op::FOOTER);
    s.extend_from_slice(&20u64.to_le_bytes());
    s.extend_from_slice(&start.to_le_bytes());
    s.extend_from_slice(&offsets_start.to_le_bytes());
    out.emit(&s)?;
    // The summary CRC covers the summary section and the footer up to this field.
    let mut end = out.crc.clone().finalize().to_le_bytes().to_vec();
    end.extend_from_slice(mcap::MAGIC);
    (out.put)(&end)
}

/// The statistics record; `counts`: chunks, attachments, metadata records.
fn statistics(s: &mut Vec<u8>, l: &Listing<'_>, counts: [u32; 3]) {
    let [chunks, attachments, metadata] = counts;
    let at = open_record(s, op::STATISTICS);
    s.extend_from_slice(&l.message_count.to_le_bytes());
    s.extend_from_slice(&(l.schemas.len() as u16).to_le_bytes());
    s.extend_from_slice(&(l.channels.len() as u32).to_le_bytes());
    s.extend_from_slice(&attachments.to_le_bytes());
    s.extend_from_slice(&metadata.to_le_bytes());
    s.extend_from_slice(&chunks.to_le_bytes());
    s.extend_from_slice(&l.bounds.0.to_le_bytes());
    s.extend_from_slice(&l.bounds.1.to_le_bytes());
    s.extend_from_slice(&((l.channel_message_counts.len() * 10) as u32).to_le_bytes());
    for (k, v) in l.channel_message_counts {
        s.extend_from_slice(&k.to_le_bytes());
        s.extend_from_slice(&v.to_le_bytes());
    }
    close_record(s, at);
}

/// Streams the spilled chunk index records out.
fn copy_spill(spill: BufWriter<File>, out: &mut Out<'_>) -> std::io::Result<()> {
    let mut file = spill.into_inner().map_err(|e| e.into_error())?;
    file.seek(SeekFrom::Start(0))?;
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = file.read(&mut buf)?;
        if n == 0 {
            return Ok(());
        }
        out.emit(&buf[..n])?;
    }
}
