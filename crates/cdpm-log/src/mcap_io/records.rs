//! The MCAP records cdpm's chunked writer writes itself, as bytes: schema, channel and
//! message index records, and their framing (opcode, length).

use std::collections::BTreeMap;

use mcap::records::op;

pub(super) fn put_str(buf: &mut Vec<u8>, s: &str) {
    buf.extend_from_slice(&(s.len() as u32).to_le_bytes());
    buf.extend_from_slice(s.as_bytes());
}

/// Opcode and a length to fill in later; returns where the length is.
pub(super) fn open_record(buf: &mut Vec<u8>, opcode: u8) -> usize {
    buf.push(opcode);
    buf.extend_from_slice(&[0; 8]);
    buf.len() - 8
}

pub(super) fn close_record(buf: &mut [u8], at: usize) {
    let len = (buf.len() - at - 8) as u64;
    buf[at..at + 8].copy_from_slice(&len.to_le_bytes());
}

pub(super) fn schema_record(buf: &mut Vec<u8>, id: u16, s: &SchemaDef) {
    let at = open_record(buf, op::SCHEMA);
    buf.extend_from_slice(&id.to_le_bytes());
    put_str(buf, &s.name);
    put_str(buf, &s.encoding);
    buf.extend_from_slice(&(s.data.len() as u32).to_le_bytes());
    buf.extend_from_slice(&s.data);
    close_record(buf, at);
}

pub(super) fn channel_record(buf: &mut Vec<u8>, id: u16, c: &ChannelDef) {
    let at = open_record(buf, op::CHANNEL);
    buf.extend_from_slice(&id.to_le_bytes());
    buf.extend_from_slice(&c.schema_id.to_le_bytes());
    put_str(buf, &c.topic);
    put_str(buf, &c.message_encoding);
    let mut map = Vec::new();
    for (k, v) in &c.metadata {
        put_str(&mut map, k);
        put_str(&mut map, v);
    }
    buf.extend_from_slice(&(map.len() as u32).to_le_bytes());
    buf.extend_from_slice(&map);
    close_record(buf, at);
}

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(super) struct SchemaDef {
    pub(super) name: String,
    pub(super) encoding: String,
    pub(super) data: Vec<u8>,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(super) struct ChannelDef {
    pub(super) schema_id: u16,
    pub(super) topic: String,
    pub(super) message_encoding: String,
    pub(super) metadata: BTreeMap<String, String>,
}

/// One message index record per channel, channels in ID order, entries in record order;
/// returns the records and where each channel's starts.
pub(super) fn message_indexes(mut index: Vec<(u16, u64, u64)>) -> (Vec<u8>, Vec<(u16, u64)>) {
    index.sort_by_key(|e| e.0);
    let mut indexes = Vec::with_capacity(index.len() * 16 + 64);
    let mut offsets = Vec::new();
    for group in index.chunk_by(|a, b| a.0 == b.0) {
        offsets.push((group[0].0, indexes.len() as u64));
        let at = open_record(&mut indexes, op::MESSAGE_INDEX);
        indexes.extend_from_slice(&group[0].0.to_le_bytes());
        indexes.extend_from_slice(&((group.len() * 16) as u32).to_le_bytes());
        for &(_, log_time, offset) in group {
            indexes.extend_from_slice(&log_time.to_le_bytes());
            indexes.extend_from_slice(&offset.to_le_bytes());
        }
        close_record(&mut indexes, at);
    }
    (indexes, offsets)
}
