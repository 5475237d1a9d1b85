//! The input's messages in `fuse`'s output: whole chunks where possible.
//!
//! Copying a message means writing it again and compressing it again, about a quarter of
//! `fuse`'s output bytes. An input chunk whose channels and schemas keep their IDs in the
//! output can instead be written as it is stored, still compressed (and checked: the reader
//! has decompressed it and verified its CRC). [`CopyThrough`] decides, chunk by chunk, as the
//! reader reads: the input's channels get output IDs from a [`CopyIds`] (their own where
//! free), the messages of the open chunk wait, and at the chunk's end they go on as the
//! chunk, or one by one when some channel or schema in it had to be renumbered, or when
//! reading stopped inside it.

use std::sync::Arc;

use mcap::{Channel, Message};

use crate::mcap_io::{ChunkSpan, CopyIds, OuterRecord, RawChunk};

/// One step of the copy, in output order.
#[derive(Debug)]
pub enum Copy<'a> {
    /// An input channel, with its output channel and schema IDs: add it before what follows.
    Channel {
        channel: Arc<Channel<'a>>,
        id: u16,
        schema_id: u16,
    },
    /// A message to write again.
    Message(Message<'a>),
    /// A chunk to write as it is.
    Chunk(RawChunk<'a>),
    /// An attachment or metadata record to write as it is.
    Record(OuterRecord<'a>),
}

/// Turns what the reader reads into [`enum@Copy`] steps; see the module documentation.
pub struct CopyThrough<'a> {
    ids: CopyIds,
    /// The open chunk's messages, and their index entries (channel, log time, offset).
    pending: Vec<Message<'a>>,
    index: Vec<(u16, u64, u64)>,
    /// Every channel and schema met in the open chunk kept its ID.
    whole: bool,
    out: Vec<Copy<'a>>,
    /// Chunks copied whole, messages copied one by one, attachment and metadata records.
    pub chunks: u64,
    pub messages: u64,
    pub records: u64,
}

impl<'a> CopyThrough<'a> {
    pub fn new(ids: CopyIds) -> Self {
        CopyThrough {
            ids,
            pending: Vec::new(),
            index: Vec::new(),
            whole: true,
            out: Vec::new(),
            chunks: 0,
            messages: 0,
            records: 0,
        }
    }

    /// A channel, the first time the reader meets it.
    pub fn channel(&mut self, c: &Arc<Channel<'a>>) {
        // `None`: every ID is taken; the message path then renumbers (and fails alike).
        if let Some((id, schema_id)) = self.ids.channel(c) {
            self.out.push(Copy::Channel {
                channel: Arc::clone(c),
                id,
                schema_id,
            });
        }
    }

    /// A message, at `record_offset` in its chunk's records (`None` outside chunks).
    pub fn message(&mut self, m: Message<'a>, record_offset: Option<u64>) {
        match record_offset {
            Some(offset) => {
                self.whole &= self.ids.kept_channel(m.channel.id);
                self.index.push((m.channel.id, m.log_time, offset));
                self.pending.push(m);
            }
            None => {
                self.messages += 1;
                self.out.push(Copy::Message(m));
            }
        }
    }

    /// An attachment or metadata record (never inside a chunk: the open chunk, if any, has
    /// ended).
    pub fn record(&mut self, r: OuterRecord<'a>) {
        self.records += 1;
        self.out.push(Copy::Record(r));
    }

    /// The end of a chunk read without damage.
    pub fn chunk_end(&mut self, span: ChunkSpan<'a>) {
        let ids = &self.ids;
        let whole = self.whole
            && !self.pending.is_empty()
            && span.schema_ids.iter().all(|&s| ids.kept_schema(s))
            && span.channel_ids.iter().all(|&c| ids.kept_channel(c));
        if whole {
            self.chunks += 1;
            self.pending.clear();
            let index = std::mem::take(&mut self.index);
            self.out.push(Copy::Chunk(RawChunk { span, index }));
        } else {
            self.interrupted();
        }
        self.whole = true;
    }

    /// Reading stopped (or the open chunk cannot go whole): its messages go one by one.
    pub fn interrupted(&mut self) {
        self.messages += self.pending.len() as u64;
        self.out.extend(self.pending.drain(..).map(Copy::Message));
        self.index.clear();
        self.whole = true;
    }

    /// The steps decided so far.
    pub fn take(&mut self) -> Vec<Copy<'a>> {
        std::mem::take(&mut self.out)
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use crate::fuse::{FuseArgs, fuse};
    use crate::mcap_io::write::tests::{Seen, check_structure, seen};
    use crate::robot;
    use crate::simulate::{SimulateArgs, Trajectory, simulate};

    /// The input's messages in `output`, and the structure of `output` checked.
    fn copied(output: &[u8], topics: &[&str]) -> Vec<Seen> {
        let all = seen(output);
        check_structure(output, &all);
        let mut v: Vec<Seen> = all
            .into_iter()
            .filter(|m| topics.contains(&m.0.as_str()))
            .collect();
        v.sort();
        v
    }

    #[test]
    fn chunks_go_whole_when_ids_are_free_else_message_by_message() {
        let dir = tempfile::tempdir().unwrap();
        let spec = "builtin:paper_planar";
        let robot = robot::load(Path::new(spec)).unwrap();
        let sim = dir.path().join("sim.mcap");
        let args = SimulateArgs {
            trajectory: Trajectory::Circle,
            seed: 5,
            samples: 12_000,
            period: 10.0,
            ..SimulateArgs::new(spec, sim.clone())
        };
        simulate(&args, &robot).unwrap();
        let input = std::fs::read(&sim).unwrap();
        let topics = ["/joint_states", "/ground_truth"];
        let mut expected = seen(&input);
        expected.sort();

        // A complete log: its summary lists its channels, ours are numbered after them, and
        // every chunk is copied as stored.
        let out = dir.path().join("out.mcap");
        let r = fuse(
            &FuseArgs::new(sim.clone(), spec.into(), out.clone()),
            &robot,
        )
        .unwrap();
        let c = r.copied.as_ref().unwrap();
        assert!(c.chunks_copied_whole >= 2, "{c:?}");
        assert_eq!(c.messages_copied_one_by_one, 0);
        let output = std::fs::read(&out).unwrap();
        assert_eq!(copied(&output, &topics), expected);
        // Byte for byte: the input's second chunk record is in the output.
        let chunk = crate::mcap_io::McapWalker::new(&input)
            .with_chunk_ends()
            .filter_map(|e| match e {
                Ok(crate::mcap_io::McapEvent::ChunkEnd(s)) => Some(s.record.to_vec()),
                _ => None,
            })
            .nth(1)
            .unwrap();
        assert!(output.windows(chunk.len()).any(|w| w == chunk));

        // A cut log has no summary: ours take IDs 1.., the input's channels are renumbered and
        // copied message by message; what was read is all there.
        let cut = dir.path().join("cut.mcap");
        std::fs::write(&cut, &input[..input.len() * 3 / 4]).unwrap();
        let out = dir.path().join("out-cut.mcap");
        let r = fuse(&FuseArgs::new(cut, spec.into(), out.clone()), &robot).unwrap();
        assert!(r.read_error.is_some());
        let c = r.copied.as_ref().unwrap();
        assert_eq!(c.chunks_copied_whole, 0);
        assert_eq!(c.messages_copied_one_by_one, r.input_counts.messages);
        let got = copied(&std::fs::read(&out).unwrap(), &topics);
        assert_eq!(got.len() as u64, r.input_counts.messages);
        assert!(got.iter().all(|m| expected.binary_search(m).is_ok()));
    }
}
