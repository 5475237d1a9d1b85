//! ROS 2 and Foxglove channels on cdpm's MCAP writers: the schema and encodings of each
//! message type, so that `mcap_io` stays a container format that knows no message type.

use std::collections::BTreeMap;

use crate::foxglove;
use crate::mcap_io::{AtomicMcapWriter, Chunker, WriteError, WriterStopped};
use crate::ros2::{self, Ros2Message};

/// The MCAP schema encoding of cdpm's JSON channels (diagnostics, cable samples).
pub const JSON_SCHEMA_ENCODING: &str = "jsonschema";
/// The MCAP message encoding of cdpm's JSON channels.
pub const JSON_MESSAGE_ENCODING: &str = "json";

/// A writer that can add a channel with its schema.
pub trait AddChannel {
    type Error;
    /// Adds (or finds) the schema `name` (`encoding`, `data`) and a channel of it on
    /// `topic`; returns the channel ID.
    fn add_schema_channel(
        &mut self,
        topic: &str,
        schema: (&str, &str, &[u8]),
        message_encoding: &str,
    ) -> Result<u16, Self::Error>;
}

impl AddChannel for AtomicMcapWriter {
    type Error = WriteError;
    fn add_schema_channel(
        &mut self,
        topic: &str,
        schema: (&str, &str, &[u8]),
        message_encoding: &str,
    ) -> Result<u16, WriteError> {
        self.add_channel(topic, Some(schema), message_encoding, &BTreeMap::new())
    }
}

impl AddChannel for Chunker<'_> {
    type Error = WriterStopped;
    fn add_schema_channel(
        &mut self,
        topic: &str,
        (name, encoding, data): (&str, &str, &[u8]),
        message_encoding: &str,
    ) -> Result<u16, WriterStopped> {
        let schema = self.add_schema(name, encoding, data)?;
        self.add_channel(schema, topic, message_encoding, &BTreeMap::new())
    }
}

/// The message channels cdpm writes, on any [`AddChannel`] writer.
pub trait MessageChannels: AddChannel {
    /// Adds a ROS 2 channel (`ros2msg` schema of `T`, `cdr` messages).
    fn add_ros2_channel<T: Ros2Message>(&mut self, topic: &str) -> Result<u16, Self::Error> {
        let text = ros2::schema_text::<T>();
        self.add_schema_channel(
            topic,
            (T::TYPE_NAME, ros2::SCHEMA_ENCODING, text.as_bytes()),
            ros2::MESSAGE_ENCODING,
        )
    }

    /// Adds a JSON channel with a JSON Schema (`jsonschema` schema, `json` messages).
    fn add_json_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        json_schema: &str,
    ) -> Result<u16, Self::Error> {
        self.add_schema_channel(
            topic,
            (schema_name, JSON_SCHEMA_ENCODING, json_schema.as_bytes()),
            JSON_MESSAGE_ENCODING,
        )
    }

    /// Adds a channel of the Foxglove SDK's message type `T` (`protobuf` schema and
    /// messages), e.g. `foxglove.PoseInFrame`.
    fn add_foxglove_channel<T: foxglove::Encode>(
        &mut self,
        topic: &str,
    ) -> Result<u16, Self::Error> {
        let (name, encoding, data) = foxglove::schema::<T>();
        self.add_schema_channel(topic, (&name, &encoding, &data), foxglove::MESSAGE_ENCODING)
    }
}

impl<W: AddChannel> MessageChannels for W {}

/// Writing encoded messages with [`AtomicMcapWriter`] (publish time = log time).
pub trait WriteMessages {
    /// Encodes and writes a ROS 2 message.
    fn write_ros2<T: Ros2Message>(
        &mut self,
        channel_id: u16,
        log_time: u64,
        msg: &T,
    ) -> Result<(), WriteError>;
    /// Encodes and writes a message of the Foxglove SDK's type `T`.
    fn write_foxglove<T: foxglove::Encode>(
        &mut self,
        channel_id: u16,
        log_time: u64,
        msg: &T,
    ) -> Result<(), WriteError>
    where
        T::Error: Send + Sync + 'static;
}

impl WriteMessages for AtomicMcapWriter {
    fn write_ros2<T: Ros2Message>(
        &mut self,
        channel_id: u16,
        log_time: u64,
        msg: &T,
    ) -> Result<(), WriteError> {
        let data = ros2::encode(msg).map_err(|e| WriteError::Encode(Box::new(e)))?;
        self.write_raw(channel_id, log_time, log_time, &data)
    }

    fn write_foxglove<T: foxglove::Encode>(
        &mut self,
        channel_id: u16,
        log_time: u64,
        msg: &T,
    ) -> Result<(), WriteError>
    where
        T::Error: Send + Sync + 'static,
    {
        let mut data = Vec::new();
        foxglove::encode(msg, &mut data).map_err(|e| WriteError::Encode(Box::new(e)))?;
        self.write_raw(channel_id, log_time, log_time, &data)
    }
}
