//! `cdpm fuse`'s reading stage: the log's messages into samples, handed on in segments,
//! with the input copied through as it is read.

use std::io::IsTerminal;
use std::sync::Arc;

use crate::batch::Batch;
use crate::copy_through::CopyThrough;
use crate::input::Partial;
use crate::log_input::LogInput;
use crate::mcap_io::{McapEvent, McapFile, ReadError};
use crate::pipeline::{Segment, Submit};
use crate::report::CopyCounts;

/// What reading left: the reader (its counts), where reading stopped if the input is
/// damaged, and how the input was copied.
pub(crate) struct ReadOutcome {
    pub input: LogInput,
    pub error: Option<ReadError>,
    pub copied: Option<CopyCounts>,
}

/// Reads the log, handing on a [`Segment`] each time `batch` samples are complete, and a last
/// one at the end (or where reading stopped). `copy`: how to copy the input through (none
/// with `--no-copy`).
pub(crate) fn read_segments<'a>(
    file: &'a McapFile,
    mut input: LogInput,
    batch: usize,
    mut copy: Option<CopyThrough<'a>>,
    progress: &indicatif::ProgressBar,
    submit: &mut Submit<'_, 'a>,
) -> ReadOutcome {
    let mut walker = match copy {
        Some(_) => file.walk().with_chunk_ends(),
        None => file.walk(),
    };
    let mut error = None;
    let mut ready: Vec<Partial> = Vec::new();
    let mut samples = Batch::default();
    let mut k = 0u64;
    let counts = |c: &Option<CopyThrough<'_>>| {
        c.as_ref().map(|c| CopyCounts {
            chunks_copied_whole: c.chunks,
            messages_copied_one_by_one: c.messages,
            attachments_and_metadata: c.records,
        })
    };
    loop {
        let ev = match walker.next() {
            None => break,
            Some(Err(e)) => {
                error = Some(e);
                break;
            }
            Some(Ok(ev)) => ev,
        };
        let msg = match ev {
            McapEvent::Channel(c) => {
                input.channel(&c);
                if let Some(cp) = &mut copy {
                    cp.channel(&c);
                }
                continue;
            }
            McapEvent::ChunkEnd(span) => {
                if let Some(cp) = &mut copy {
                    cp.chunk_end(span);
                }
                continue;
            }
            McapEvent::Outer(r) => {
                if let Some(cp) = &mut copy {
                    cp.record(r);
                }
                continue;
            }
            McapEvent::Message(msg) => msg,
            _ => continue,
        };
        k += 1;
        if k.is_multiple_of(8192) {
            progress.set_position(walker.position());
        }
        input.message(&msg, &mut ready);
        if let Some(cp) = &mut copy {
            cp.message(msg, walker.record_offset());
        }
        if !ready.is_empty() {
            for p in ready.drain(..) {
                samples.push(&p);
            }
            if samples.len() >= batch {
                let seg = Segment {
                    copies: copy.as_mut().map(|c| c.take()).unwrap_or_default(),
                    batch: Arc::new(std::mem::take(&mut samples)),
                    truth: input.take_truth(),
                    last: false,
                };
                if !submit(seg) {
                    // The writer failed: it reports the error.
                    let copied = counts(&copy);
                    return ReadOutcome {
                        input,
                        error,
                        copied,
                    };
                }
            }
        }
    }
    // What was read of a damaged chunk is copied message by message.
    if let Some(cp) = &mut copy {
        cp.interrupted();
    }
    // The truth first: finishing sorts what is left of it.
    let truth = input.take_truth();
    input.finish(&mut ready);
    for p in ready.drain(..) {
        samples.push(&p);
    }
    submit(Segment {
        copies: copy.as_mut().map(|c| c.take()).unwrap_or_default(),
        batch: Arc::new(samples),
        truth,
        last: true,
    });
    let copied = counts(&copy);
    ReadOutcome {
        input,
        error,
        copied,
    }
}

pub(crate) fn progress_bar(len: u64) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(len);
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} fusing [{bar:40}] {bytes}/{total_bytes} ({eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    pb
}
