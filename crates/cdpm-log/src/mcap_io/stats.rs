//! One pass over a file: per-channel counts and time ranges, and the first message of each
//! channel (so a caller can decode one sample without a second pass).

use std::collections::BTreeMap;

use mcap::records::Header;

use super::error::ReadError;
use super::read::{McapEvent, McapWalker};

/// What one channel holds.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelStats {
    pub id: u16,
    pub topic: String,
    /// Schema name, `None` for a schemaless channel.
    pub schema_name: Option<String>,
    pub schema_encoding: Option<String>,
    pub message_encoding: String,
    pub metadata: BTreeMap<String, String>,
    pub message_count: u64,
    /// Smallest and largest log time (ns) of its messages.
    pub first_log_time: Option<u64>,
    pub last_log_time: Option<u64>,
    /// How many messages have a log time before the previous one on the channel.
    pub out_of_order: u64,
    /// The payload of the channel's first message in file order.
    pub first_message: Option<Vec<u8>>,
}

impl ChannelStats {
    /// Mean message rate over the channel's time range (Hz); `None` with < 2 messages or a
    /// zero-length range.
    pub fn rate_hz(&self) -> Option<f64> {
        let (a, b) = (self.first_log_time?, self.last_log_time?);
        (self.message_count >= 2 && b > a)
            .then(|| (self.message_count - 1) as f64 / ((b - a) as f64 * 1e-9))
    }
}

/// What a file holds, as far as it could be read.
#[derive(Debug)]
pub struct FileStats {
    pub header: Option<Header>,
    /// By channel ID.
    pub channels: Vec<ChannelStats>,
    pub message_count: u64,
    pub first_log_time: Option<u64>,
    pub last_log_time: Option<u64>,
    /// Why reading stopped early, if it did. Everything above is what came before.
    pub error: Option<ReadError>,
}

/// Reads the whole file once (decompressing every chunk, copying only each channel's first
/// message) and gathers its statistics.
pub fn scan(bytes: &[u8]) -> FileStats {
    let mut header = None;
    let mut channels: BTreeMap<u16, ChannelStats> = BTreeMap::new();
    let mut error = None;
    // Log time of the previous message of each channel, in file order.
    let mut previous: BTreeMap<u16, u64> = BTreeMap::new();
    for event in McapWalker::new(bytes) {
        match event {
            Ok(McapEvent::Header(h)) => header = Some(h),
            Ok(McapEvent::Schema(_) | McapEvent::ChunkEnd(_) | McapEvent::Outer(_)) => {}
            Ok(McapEvent::Channel(c)) => {
                channels.insert(
                    c.id,
                    ChannelStats {
                        id: c.id,
                        topic: c.topic.clone(),
                        schema_name: c.schema.as_ref().map(|s| s.name.clone()),
                        schema_encoding: c.schema.as_ref().map(|s| s.encoding.clone()),
                        message_encoding: c.message_encoding.clone(),
                        metadata: c.metadata.clone(),
                        message_count: 0,
                        first_log_time: None,
                        last_log_time: None,
                        out_of_order: 0,
                        first_message: None,
                    },
                );
            }
            Ok(McapEvent::Message(m)) => {
                // The walker hands out a message only after its channel.
                let Some(stats) = channels.get_mut(&m.channel.id) else {
                    continue;
                };
                if stats.first_message.is_none() {
                    stats.first_message = Some(m.data.to_vec());
                }
                if let Some(prev) = previous.insert(m.channel.id, m.log_time)
                    && m.log_time < prev
                {
                    stats.out_of_order += 1;
                }
                stats.message_count += 1;
                stats.first_log_time = Some(
                    stats
                        .first_log_time
                        .map_or(m.log_time, |t| t.min(m.log_time)),
                );
                stats.last_log_time = Some(
                    stats
                        .last_log_time
                        .map_or(m.log_time, |t| t.max(m.log_time)),
                );
            }
            Err(e) => error = Some(e),
        }
    }
    let channels: Vec<ChannelStats> = channels.into_values().collect();
    FileStats {
        header,
        message_count: channels.iter().map(|c| c.message_count).sum(),
        first_log_time: channels.iter().filter_map(|c| c.first_log_time).min(),
        last_log_time: channels.iter().filter_map(|c| c.last_log_time).max(),
        channels,
        error,
    }
}
