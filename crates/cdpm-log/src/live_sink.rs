//! Where `cdpm live`'s messages go: the Foxglove SDK's WebSocket server (each channel a
//! `RawChannel` carrying the bytes the output stage encoded, with the same schema as in an
//! MCAP file), and optionally an MCAP recording through cdpm's atomic writer.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::Arc;

use ::foxglove::{
    Context, PartialMetadata, RawChannel, Schema, WebSocketServer, WebSocketServerHandle,
};

use crate::channels::AddChannel;
use crate::error::{LogError, UsageError};
use crate::mcap_io::{AtomicMcapWriter, WriteError};
use crate::pipeline::MessageSink;

/// The server's channels, by the IDs the output stage holds, and the recording's.
pub struct LiveSink {
    context: Arc<Context>,
    channels: Vec<Arc<RawChannel>>,
    /// The recording and each channel's ID in it (in `channels` order).
    recording: Option<(AtomicMcapWriter, Vec<u16>)>,
}

impl LiveSink {
    /// A sink on a context of its own (no other sink of the process sees its channels),
    /// recording into `recording` when given.
    pub fn new(recording: Option<AtomicMcapWriter>) -> Self {
        LiveSink {
            context: Context::new(),
            channels: Vec::new(),
            recording: recording.map(|w| (w, Vec::new())),
        }
    }

    /// Starts the WebSocket server on `bind` (port 0: any free port); returns it with the
    /// address it listens on.
    pub fn serve(&self, bind: SocketAddr) -> Result<(WebSocketServerHandle, SocketAddr), LogError> {
        let handle = WebSocketServer::new()
            .name(concat!("cdpm ", env!("CARGO_PKG_VERSION")))
            .context(&self.context)
            .bind(bind.ip().to_string(), bind.port())
            .start_blocking()
            .map_err(|source| {
                LogError::Usage(UsageError::Endpoint {
                    flag: "--bind",
                    target: bind.to_string(),
                    action: "serve",
                    source: std::io::Error::other(source),
                })
            })?;
        let addr = SocketAddr::new(bind.ip(), handle.port());
        Ok((handle, addr))
    }

    /// Finishes the recording (when there is one) and moves it onto its path; returns the
    /// path.
    pub fn finish(self) -> Result<Option<std::path::PathBuf>, LogError> {
        for c in &self.channels {
            c.close();
        }
        match self.recording {
            Some((w, _)) => Ok(Some(w.finish()?)),
            None => Ok(None),
        }
    }
}

impl AddChannel for LiveSink {
    type Error = LogError;
    fn add_schema_channel(
        &mut self,
        topic: &str,
        (name, encoding, data): (&str, &str, &[u8]),
        message_encoding: &str,
    ) -> Result<u16, LogError> {
        let id = u16::try_from(self.channels.len())
            .map_err(|_| LogError::Output(WriteError::TooMany("channels")))?;
        let channel = self
            .context
            .channel_builder(topic)
            .schema(Schema::new(name, encoding, data.to_vec()))
            .message_encoding(message_encoding)
            .build_raw()
            .map_err(|e| LogError::Data(format!("cannot add the live channel {topic}: {e}")))?;
        if let Some((w, ids)) = &mut self.recording {
            ids.push(w.add_channel(
                topic,
                Some((name, encoding, data)),
                message_encoding,
                &BTreeMap::new(),
            )?);
        }
        self.channels.push(channel);
        Ok(id)
    }
}

impl MessageSink for LiveSink {
    fn message(&mut self, channel: u16, log_time: u64, data: &[u8]) -> Result<(), LogError> {
        let c = self
            .channels
            .get(usize::from(channel))
            .ok_or(LogError::Output(WriteError::UnknownChannel(channel)))?;
        c.log_with_meta(
            data,
            PartialMetadata {
                log_time: Some(log_time),
            },
        );
        if let Some((w, ids)) = &mut self.recording {
            w.write_raw(ids[usize::from(channel)], log_time, log_time, data)?;
        }
        Ok(())
    }
}
