//! Temporary output files. An output is written to `.<name>.cdpm-XXXXXX.partial` next to it and
//! renamed onto it when complete, so the output path holds either the previous file or the
//! new one, complete. The writing process holds an advisory lock (`flock`) on its temporary
//! for as long as it runs. SIGINT, SIGTERM and SIGHUP remove the temporaries of the running
//! process before it ends ([`install_signal_cleanup`]). A process killed with SIGKILL (or a
//! machine that lost power) leaves its temporary behind, unlocked: the next command that
//! writes the same output finds it, takes the lock — which succeeds only when no live process
//! holds it — and removes it ([`remove_stale`]). A temporary that another live run is writing
//! stays locked and is never touched.

use std::ffi::OsString;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use tempfile::NamedTempFile;

/// The folder a path's file goes into (`.` for a bare file name).
pub(crate) fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// The temporaries of this process that a signal must remove.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    // A panic while holding the lock leaves the list as valid as before.
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// The name prefix of `target`'s temporaries.
fn temp_prefix(target: &Path) -> OsString {
    let mut p = OsString::from(".");
    p.push(target.file_name().unwrap_or_else(|| "output".as_ref()));
    p.push(".cdpm-");
    p
}

const TEMP_SUFFIX: &str = ".partial";

/// A temporary output file next to its target: locked, removed by a signal, deleted when
/// dropped, and moved onto the target by [`TempOutput::persist`].
#[derive(Debug)]
pub struct TempOutput {
    // Dropped in this order: the file is removed, then it leaves the signal handler's list.
    file: NamedTempFile,
    _registered: Registered,
}

/// A path in the signal handlers' lists, for as long as this lives.
#[derive(Debug)]
struct Registered(PathBuf, Option<usize>);

impl Registered {
    fn new(path: &Path) -> Self {
        live().push(path.to_path_buf());
        Registered(path.to_path_buf(), crate::fault::add_temp(path))
    }
}

impl Drop for Registered {
    fn drop(&mut self) {
        live().retain(|p| *p != self.0);
        if let Some(slot) = self.1 {
            crate::fault::remove_temp(slot);
        }
    }
}

impl TempOutput {
    /// Creates the temporary of `target` (after removing stale ones, see [`remove_stale`]).
    pub fn new(target: &Path) -> std::io::Result<Self> {
        remove_stale(target);
        let dir = folder_of(target);
        let mut builder = tempfile::Builder::new();
        let prefix = temp_prefix(target);
        builder.prefix(&prefix).suffix(TEMP_SUFFIX);
        // The output is an ordinary file: rw for everyone the umask allows, not tempfile's
        // owner-only default.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(std::fs::Permissions::from_mode(0o666));
        }
        for _ in 0..4 {
            let file = builder.tempfile_in(&dir)?;
            file.as_file().lock()?;
            // Between creating and locking, another run's `remove_stale` may have taken it for
            // stale and removed it: then the path is no longer this file, and we start over.
            if is_same_open_file(file.as_file(), file.path()) {
                let registered = Registered::new(file.path());
                return Ok(TempOutput {
                    file,
                    _registered: registered,
                });
            }
        }
        Err(std::io::Error::other(
            "the temporary file kept disappearing (another process removes files in this folder)",
        ))
    }

    pub fn path(&self) -> &Path {
        self.file.path()
    }

    pub(crate) fn as_file(&self) -> &File {
        self.file.as_file()
    }

    pub(crate) fn as_file_mut(&mut self) -> &mut File {
        self.file.as_file_mut()
    }

    /// Syncs the file and moves it onto `target` (an atomic replace on one filesystem).
    pub fn persist(self, target: &Path) -> std::io::Result<()> {
        self.file.as_file().sync_all()?;
        let TempOutput { file, _registered } = self;
        // Under the lock: a signal now either removes the temporary before the rename or
        // finds the output complete.
        let mut live = live();
        let result = file.persist(target);
        live.retain(|p| *p != _registered.0);
        drop(live);
        // Leaves the (already updated) list; a failed persist's file is removed here.
        drop(_registered);
        result.map(drop).map_err(|e| e.error)
    }
}

fn is_same_open_file(file: &File, path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (file.metadata(), std::fs::metadata(path)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = file;
        path.exists()
    }
}

/// Removes the temporaries of `target` that no live process holds: those a killed run left
/// (see the module documentation); says so on stderr. Returns how many it removed.
pub fn remove_stale(target: &Path) -> usize {
    let dir = folder_of(target);
    let prefix = temp_prefix(target);
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return 0;
    };
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let (n, p) = (name.as_encoded_bytes(), prefix.as_encoded_bytes());
        if !(n.starts_with(p) && n.ends_with(TEMP_SUFFIX.as_bytes())) {
            continue;
        }
        let path = entry.path();
        let Ok(file) = File::open(&path) else {
            continue;
        };
        // Fails while the run that writes it is alive (its lock ends only with it).
        if file.try_lock().is_ok()
            && is_same_open_file(&file, &path)
            && std::fs::remove_file(&path).is_ok()
        {
            eprintln!(
                "cdpm: removed {}, left by an interrupted run",
                path.display()
            );
            removed += 1;
        }
    }
    removed
}

/// Set by the first stop signal instead of ending the process, while a command that
/// finishes its outputs on a stop ([`stop_gracefully`]) runs.
static GRACEFUL: Mutex<Option<Arc<AtomicBool>>> = Mutex::new(None);

/// Until the guard drops, the first SIGINT, SIGTERM or SIGHUP sets `stop` (the command
/// finishes its outputs and returns) instead of ending the process; a second one ends it as
/// usual. For commands that run until they are stopped (`cdpm live`).
pub fn stop_gracefully(stop: Arc<AtomicBool>) -> GracefulStop {
    *GRACEFUL.lock().unwrap_or_else(|e| e.into_inner()) = Some(stop);
    GracefulStop(())
}

/// See [`stop_gracefully`].
#[derive(Debug)]
pub struct GracefulStop(());

impl Drop for GracefulStop {
    fn drop(&mut self) {
        *GRACEFUL.lock().unwrap_or_else(|e| e.into_inner()) = None;
    }
}

/// Whether a signal was taken as a graceful stop (it was the first one).
fn graceful_stop() -> bool {
    match &*GRACEFUL.lock().unwrap_or_else(|e| e.into_inner()) {
        Some(flag) => !flag.swap(true, Ordering::SeqCst),
        None => false,
    }
}

/// Removes this process's temporaries when it is asked to stop (SIGINT, SIGTERM, SIGHUP),
/// then ends it by that signal as it would have ended without the handler (unless a command
/// asked for a graceful stop, [`stop_gracefully`]). On platforms without Unix signals,
/// nothing.
pub fn install_signal_cleanup() {
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
            return;
        };
        let spawned = std::thread::Builder::new()
            .name("cdpm-signals".into())
            .spawn(move || {
                for sig in signals.forever() {
                    if graceful_stop() {
                        continue;
                    }
                    let live = live();
                    for p in live.iter() {
                        let _ = std::fs::remove_file(p);
                    }
                    if !live.is_empty() {
                        eprintln!("cdpm: interrupted; the unfinished output was removed");
                    }
                    // Held until the process ends: no rename can start after the cleanup.
                    let _ = signal_hook::low_level::emulate_default_handler(sig);
                    std::process::exit(128 + sig);
                }
            });
        drop(spawned);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stale_temporaries_go_live_ones_stay() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.mcap");
        let live_one = TempOutput::new(&target).unwrap();
        // One left by a killed run: same naming, nobody holds its lock.
        let mut name = temp_prefix(&target);
        name.push("dead00.partial");
        let stale = dir.path().join(name);
        std::fs::write(&stale, b"half").unwrap();
        assert_eq!(remove_stale(&target), 1);
        assert!(!stale.exists());
        assert!(live_one.path().exists(), "a live run's temporary is kept");
        let path = live_one.path().to_path_buf();
        drop(live_one);
        assert!(!path.exists());
    }
}
