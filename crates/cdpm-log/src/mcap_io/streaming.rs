//! The output file: written once, front to back, and not kept in the page cache.
//!
//! `fuse` writes gigabytes that nobody reads back during the run. Left to the kernel, those
//! pages pile up in the page cache until writeback throttles the writer, which then spends
//! many times more system time than when every 64 MiB written is synced and dropped from the
//! cache (measured with a plain `write` loop and with `cdpm fuse` over a 1-hour log:
//! `docs/performance.md`, "Output write-back"). So every [`WINDOW`] bytes the file is synced
//! (`fdatasync`, which the final `fsync` before the rename would do anyway) and, where the
//! platform has `posix_fadvise`, the synced range is declared not needed.
//!
//! Seeking back (the mcap crate's writer patches chunk headers) stays correct: a dropped
//! page is read back from disk when it is written again.

use std::io::{self, Seek, SeekFrom, Write};

use crate::temp_output::TempOutput;

/// Bytes between two write-backs.
const WINDOW: u64 = 64 << 20;

/// A temporary output file that writes its data back every `window` bytes.
pub(crate) struct StreamingFile {
    file: TempOutput,
    window: u64,
    /// Current position, and the furthest any write reached.
    pos: u64,
    end: u64,
    /// Everything before this offset has been synced (and dropped from the cache).
    synced: u64,
}

impl StreamingFile {
    pub(super) fn new(file: TempOutput) -> Self {
        Self::with_window(file, WINDOW)
    }

    /// With a small window, for tests.
    pub(super) fn with_window(file: TempOutput, window: u64) -> Self {
        StreamingFile {
            file,
            window: window.max(1),
            pos: 0,
            end: 0,
            synced: 0,
        }
    }

    /// The temporary file, for the final sync and rename.
    pub(super) fn into_inner(self) -> TempOutput {
        self.file
    }

    fn write_back(&mut self) -> io::Result<()> {
        self.file.as_file().sync_data()?;
        #[cfg(any(target_os = "linux", target_os = "android", target_os = "freebsd"))]
        if let Some(len) = std::num::NonZeroU64::new(self.end - self.synced) {
            // Advice only: a kernel that ignores it loses speed, not data.
            let _ = rustix::fs::fadvise(
                self.file.as_file(),
                self.synced,
                Some(len),
                rustix::fs::Advice::DontNeed,
            );
        }
        self.synced = self.end;
        Ok(())
    }
}

impl Write for StreamingFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.file.as_file_mut().write(buf)?;
        self.pos += n as u64;
        self.end = self.end.max(self.pos);
        if self.end - self.synced >= self.window {
            self.write_back()?;
        }
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file.as_file_mut().flush()
    }
}

impl Seek for StreamingFile {
    fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
        self.pos = self.file.as_file_mut().seek(to)?;
        Ok(self.pos)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Written through many small windows, with seeks back into ranges already written
    /// back, the file holds exactly what was written.
    #[test]
    fn writes_back_without_changing_the_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let temp = TempOutput::new(&dir.path().join("out.bin")).unwrap();
        let path = temp.path().to_path_buf();
        let mut f = StreamingFile::with_window(temp, 4096);
        let mut expected = Vec::new();
        for k in 0..200u32 {
            let block: Vec<u8> = (0..1000u32).map(|i| (i * 7 + k) as u8).collect();
            f.write_all(&block).unwrap();
            expected.extend_from_slice(&block);
        }
        assert!(f.synced >= 4096 * 48, "write-backs happened: {}", f.synced);
        // Patch bytes in the first, long written-back window and in the last one.
        for at in [10u64, expected.len() as u64 - 50] {
            f.seek(SeekFrom::Start(at)).unwrap();
            f.write_all(b"patched").unwrap();
            expected[at as usize..at as usize + 7].copy_from_slice(b"patched");
        }
        f.seek(SeekFrom::End(0)).unwrap();
        f.write_all(b"tail").unwrap();
        expected.extend_from_slice(b"tail");
        f.flush().unwrap();
        let temp = f.into_inner();
        temp.as_file().sync_all().unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), expected);
    }
}
