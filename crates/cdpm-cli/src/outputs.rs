//! Where the commands write: the checks every output path gets before any work, and the
//! temporary files outputs are written to.
//!
//! **Checks.** [`check_output`] refuses an output that is one of the command's inputs (the
//! same file, also through hard or symbolic links or another spelling of the path), a
//! directory, something other than a regular file, a path whose folder is missing, and a
//! folder that cannot be written — all before the command reads anything.
//!
//! **Temporaries.** An output is written to `.<name>.cdpm-XXXXXX.partial` next to it and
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
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use tempfile::NamedTempFile;

use crate::error::CliError;

/// What is wrong with an output path.
#[derive(Debug, thiserror::Error)]
pub enum OutputProblem {
    #[error("is a directory; give a file name (e.g. {0})")]
    IsDirectory(String),
    #[error(
        "exists and is not a regular file (a device, FIFO or socket); outputs are replaced by renaming, so only regular files can be written"
    )]
    NotRegularFile,
    #[error("its folder {} does not exist", .0.display())]
    MissingFolder(PathBuf),
    #[error("{} is not a folder", .0.display())]
    FolderNotADirectory(PathBuf),
    #[error("cannot create files in {}: {source}", .dir.display())]
    NotWritable {
        dir: PathBuf,
        source: std::io::Error,
    },
}

/// The folder a path's file goes into (`.` for a bare file name).
fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// A path's identity for comparison: the canonical form of the file if it exists, else of
/// its folder joined with its name (`./x` and `x` compare equal, so do two spellings through
/// a symbolic link to a folder).
fn identity(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = std::fs::canonicalize(path) {
        return Some(p);
    }
    let name = path.file_name()?;
    Some(std::fs::canonicalize(folder_of(path)).ok()?.join(name))
}

/// Whether `a` and `b` are the same file: the same device and inode (hard links, symbolic
/// links) for existing files, else the same canonical path.
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return ma.dev() == mb.dev() && ma.ino() == mb.ino();
        }
    }
    matches!((identity(a), identity(b)), (Some(x), Some(y)) if x == y)
}

/// Checks an output path before any work (see the module documentation); `inputs` are the
/// command's inputs and other outputs, each with what it is (e.g. `"input"`, `"--robot
/// file"`), which the output must not be. Returns the path to write: `path` itself, or the
/// file a symbolic link at `path` points to (which is replaced, as `cp` would).
pub fn check_output(path: &Path, inputs: &[(&str, &Path)]) -> Result<PathBuf, CliError> {
    let problem = |problem| CliError::OutputPath {
        path: path.to_path_buf(),
        problem,
    };
    let trailing_slash = path.as_os_str().to_string_lossy().ends_with(['/', '\\']);
    if trailing_slash || path.file_name().is_none() {
        return Err(problem(OutputProblem::IsDirectory(suggest(path))));
    }
    let target = match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => {
            std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf())
        }
        _ => path.to_path_buf(),
    };
    if let Ok(m) = std::fs::metadata(&target) {
        if m.is_dir() {
            return Err(problem(OutputProblem::IsDirectory(suggest(path))));
        }
        if !m.is_file() {
            return Err(problem(OutputProblem::NotRegularFile));
        }
    }
    for (role, input) in inputs {
        if same_file(&target, input) {
            return Err(CliError::OutputIsInput {
                output: path.to_path_buf(),
                role: (*role).to_string(),
                other: input.to_path_buf(),
            });
        }
    }
    check_folder(&folder_of(&target)).map_err(problem)?;
    Ok(target)
}

/// Checks an output folder (created if missing) and the files a command writes into it
/// (`names`) against its inputs, before any work.
pub fn check_output_folder(
    dir: &Path,
    names: &[&str],
    inputs: &[(&str, &Path)],
) -> Result<(), CliError> {
    if let Ok(m) = std::fs::metadata(dir)
        && !m.is_dir()
    {
        return Err(CliError::OutputPath {
            path: dir.to_path_buf(),
            problem: OutputProblem::FolderNotADirectory(dir.to_path_buf()),
        });
    }
    for name in names {
        let path = dir.join(name);
        for (role, input) in inputs {
            if same_file(&path, input) {
                return Err(CliError::OutputIsInput {
                    output: path,
                    role: (*role).to_string(),
                    other: input.to_path_buf(),
                });
            }
        }
    }
    Ok(())
}

/// An example file name inside a directory the user gave as output.
fn suggest(dir: &Path) -> String {
    dir.join("out.mcap").display().to_string()
}

/// The folder exists, is one, and a file can be created in it (tried: permissions, ACLs,
/// read-only mounts and quotas all show).
fn check_folder(dir: &Path) -> Result<(), OutputProblem> {
    match std::fs::metadata(dir) {
        Err(_) => return Err(OutputProblem::MissingFolder(dir.to_path_buf())),
        Ok(m) if !m.is_dir() => return Err(OutputProblem::FolderNotADirectory(dir.to_path_buf())),
        Ok(_) => {}
    }
    tempfile::Builder::new()
        .prefix(".cdpm-write-check.")
        .tempfile_in(dir)
        .map(drop)
        .map_err(|source| OutputProblem::NotWritable {
            dir: dir.to_path_buf(),
            source,
        })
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
        Registered(path.to_path_buf(), crate::mcap_io::fault::add_temp(path))
    }
}

impl Drop for Registered {
    fn drop(&mut self) {
        live().retain(|p| *p != self.0);
        if let Some(slot) = self.1 {
            crate::mcap_io::fault::remove_temp(slot);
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

    pub fn as_file(&self) -> &File {
        self.file.as_file()
    }

    pub fn as_file_mut(&mut self) -> &mut File {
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

/// Writes a small output (a report, a robot file) through a [`TempOutput`]: complete or
/// not at all.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    let err = |source| CliError::WriteFile {
        path: path.to_path_buf(),
        source,
    };
    let mut temp = TempOutput::new(path).map_err(err)?;
    temp.as_file_mut().write_all(bytes).map_err(err)?;
    temp.persist(path).map_err(err)
}

/// Removes this process's temporaries when it is asked to stop (SIGINT, SIGTERM, SIGHUP),
/// then ends it by that signal as it would have ended without the handler. On platforms
/// without Unix signals, nothing.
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
                if let Some(sig) = signals.forever().next() {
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
    fn links_and_spellings_are_the_same_file() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.mcap");
        std::fs::write(&a, b"x").unwrap();
        let hard = dir.path().join("hard.mcap");
        std::fs::hard_link(&a, &hard).unwrap();
        let dotted = dir.path().join(".").join("a.mcap");
        assert!(same_file(&a, &hard));
        assert!(same_file(&a, &dotted));
        #[cfg(unix)]
        {
            let soft = dir.path().join("soft.mcap");
            std::os::unix::fs::symlink(&a, &soft).unwrap();
            assert!(same_file(&a, &soft));
        }
        let other = dir.path().join("b.mcap");
        std::fs::write(&other, b"x").unwrap();
        assert!(!same_file(&a, &other));
        // Not existing yet: compared by path.
        let new = dir.path().join("new.mcap");
        assert!(same_file(&new, &dir.path().join(".").join("new.mcap")));
        assert!(!same_file(&new, &a));
    }

    #[test]
    fn output_checks() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.mcap");
        std::fs::write(&input, b"x").unwrap();
        let inputs = [("input", input.as_path())];
        let is = |r: Result<PathBuf, CliError>, what: &str| {
            let e = r.unwrap_err();
            assert!(e.to_string().contains(what), "{e}");
            assert_eq!(e.exit_code(), crate::error::EXIT_USAGE);
        };
        is(check_output(&input, &inputs), "same file");
        is(check_output(dir.path(), &inputs), "is a directory");
        is(
            check_output(&dir.path().join("no/such/out.mcap"), &inputs),
            "does not exist",
        );
        is(
            check_output(&input.join("out.mcap"), &inputs),
            "is not a folder",
        );
        let ok = dir.path().join("out.mcap");
        assert_eq!(check_output(&ok, &inputs).unwrap(), ok);
    }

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
