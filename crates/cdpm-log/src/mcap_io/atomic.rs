//! An MCAP writer that never leaves a half-written file under the output name.
//!
//! It writes to a temporary file in the output's directory and, in [`AtomicMcapWriter::finish`],
//! flushes it, syncs it to disk and renames it onto the output path (an atomic replace on the
//! same filesystem). Dropping the writer without `finish` — an error, a panic, Ctrl-C handled by
//! unwinding — deletes the temporary file and leaves any previous output untouched.

use std::collections::{BTreeMap, HashMap};
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::MessageHeader;
use mcap::{Channel, McapError, Message, WriteOptions, Writer};

use super::streaming::StreamingFile;

use crate::temp_output::TempOutput;

/// Why writing failed.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("cannot create a temporary file in {dir}: {source}")]
    CreateTemp {
        dir: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write {path}: {source}")]
    Mcap { path: PathBuf, source: McapError },
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot move the finished file onto {path}: {source}")]
    Persist {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("channel ID {0} was not added to this writer")]
    UnknownChannel(u16),
    #[error("too many {0} for one MCAP file (at most 65535)")]
    TooMany(&'static str),
    #[error("the output writer stopped unexpectedly")]
    Stopped,
    #[error("{0} ID {1} is already used by another definition")]
    IdTaken(&'static str, u16),
    /// A message could not be encoded (the source names its type).
    #[error(transparent)]
    Encode(Box<dyn std::error::Error + Send + Sync>),
}

/// Writes an MCAP file atomically; see the module documentation.
pub struct AtomicMcapWriter {
    target: PathBuf,
    writer: Writer<BufWriter<StreamingFile>>,
    /// Input channel ID → output channel ID, for copied channels.
    copied: HashMap<u16, u16>,
    /// Next sequence number of each output channel.
    sequences: HashMap<u16, u32>,
}

impl AtomicMcapWriter {
    /// Starts writing `path` with cdpm's default options: zstd chunks, profile `ros2`
    /// (cdpm's output is read by ROS 2 tools as well as Foxglove).
    pub fn create(path: impl AsRef<Path>) -> Result<Self, WriteError> {
        Self::create_with_options(
            path,
            WriteOptions::new()
                .profile("ros2")
                .library(concat!("cdpm/", env!("CARGO_PKG_VERSION"))),
        )
    }

    /// Starts writing `path` with the given options.
    pub fn create_with_options(
        path: impl AsRef<Path>,
        options: WriteOptions,
    ) -> Result<Self, WriteError> {
        let target = path.as_ref().to_path_buf();
        let temp = temp_file_for(&target)?;
        let writer = options
            .create(BufWriter::new(StreamingFile::new(temp)))
            .map_err(|source| WriteError::Mcap {
                path: target.clone(),
                source,
            })?;
        Ok(Self {
            target,
            writer,
            copied: HashMap::new(),
            sequences: HashMap::new(),
        })
    }

    /// The final output path.
    pub fn target(&self) -> &Path {
        &self.target
    }

    fn mcap_err(&self, source: McapError) -> WriteError {
        WriteError::Mcap {
            path: self.target.clone(),
            source,
        }
    }

    /// Adds a channel with its schema (or none); returns the output channel ID.
    pub fn add_channel(
        &mut self,
        topic: &str,
        schema: Option<(&str, &str, &[u8])>,
        message_encoding: &str,
        metadata: &BTreeMap<String, String>,
    ) -> Result<u16, WriteError> {
        let schema_id = match schema {
            Some((name, encoding, data)) => self
                .writer
                .add_schema(name, encoding, data)
                .map_err(|e| self.mcap_err(e))?,
            None => 0,
        };
        self.writer
            .add_channel(schema_id, topic, message_encoding, metadata)
            .map_err(|e| self.mcap_err(e))
    }

    /// Adds (once) the output copy of an input channel and its schema; returns its output ID.
    pub fn copy_channel(&mut self, input: &Channel<'_>) -> Result<u16, WriteError> {
        if let Some(&id) = self.copied.get(&input.id) {
            return Ok(id);
        }
        let schema = input
            .schema
            .as_ref()
            .map(|s| (s.name.as_str(), s.encoding.as_str(), &s.data[..]));
        let id = self.add_channel(
            &input.topic,
            schema,
            &input.message_encoding,
            &input.metadata,
        )?;
        self.copied.insert(input.id, id);
        Ok(id)
    }

    /// Copies an input message through unchanged (times, sequence, payload).
    pub fn copy_message(&mut self, message: &Message<'_>) -> Result<(), WriteError> {
        let channel_id = self.copy_channel(&message.channel)?;
        let header = MessageHeader {
            channel_id,
            sequence: message.sequence,
            log_time: message.log_time,
            publish_time: message.publish_time,
        };
        self.writer
            .write_to_known_channel(&header, &message.data)
            .map_err(|e| self.mcap_err(e))
    }

    /// Writes raw payload bytes on an output channel; sequence numbers count up from 0.
    pub fn write_raw(
        &mut self,
        channel_id: u16,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), WriteError> {
        let seq = self.sequences.entry(channel_id).or_insert(0);
        let header = MessageHeader {
            channel_id,
            sequence: *seq,
            log_time,
            publish_time,
        };
        *seq = seq.wrapping_add(1);
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| match e {
                McapError::UnknownChannel(_, id) => WriteError::UnknownChannel(id),
                e => self.mcap_err(e),
            })
    }

    /// Finishes the file (summary, footer), syncs it and moves it onto the output path.
    /// Returns the output path.
    pub fn finish(mut self) -> Result<PathBuf, WriteError> {
        self.writer.finish().map_err(|e| self.mcap_err(e))?;
        persist(self.writer.into_inner(), &self.target)?;
        Ok(self.target)
    }
}

/// A temporary file next to `target` ([`TempOutput`]), to be [`persist`]ed onto it; deleted
/// if dropped.
pub(super) fn temp_file_for(target: &Path) -> Result<TempOutput, WriteError> {
    TempOutput::new(target).map_err(|source| WriteError::CreateTemp {
        dir: target
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf),
        source,
    })
}

/// A complete output in its temporary file, flushed: [`Finished::persist`] moves it onto
/// the output path, dropping it deletes it (a run that turns out to have failed writes
/// nothing).
#[derive(Debug)]
#[must_use = "dropping a finished output deletes it"]
pub struct Finished {
    temp: TempOutput,
    target: PathBuf,
}

impl Finished {
    /// The output path it goes to.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Syncs the file and moves it onto the output path; returns that path.
    pub fn persist(self) -> Result<PathBuf, WriteError> {
        let target = self.target;
        self.temp
            .persist(&target)
            .map_err(|source| WriteError::Persist {
                path: target.clone(),
                source,
            })?;
        Ok(target)
    }
}

/// Flushes a finished temporary file, ready to persist onto `target`.
pub(super) fn flushed(
    buffered: BufWriter<StreamingFile>,
    target: &Path,
) -> Result<Finished, WriteError> {
    let temp = buffered
        .into_inner()
        .map_err(|e| WriteError::Io {
            path: target.to_path_buf(),
            source: e.into_error(),
        })?
        .into_inner();
    Ok(Finished {
        temp,
        target: target.to_path_buf(),
    })
}

/// Flushes and syncs a finished temporary file, and moves it onto `target`.
pub(super) fn persist(buffered: BufWriter<StreamingFile>, target: &Path) -> Result<(), WriteError> {
    flushed(buffered, target)?.persist().map(drop)
}
