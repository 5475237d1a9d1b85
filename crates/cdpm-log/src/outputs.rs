//! Where the commands write: the checks every output path gets before any work, and small
//! outputs written atomically (through [`TempOutput`]).
//!
//! **Checks.** [`check_output`] refuses an output that is one of the command's inputs (the
//! same file, also through hard or symbolic links or another spelling of the path), a
//! directory, something other than a regular file, a path whose folder is missing, and a
//! folder that cannot be written — all before the command reads anything.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{LogError, OutputProblem};
use crate::temp_output::{TempOutput, folder_of};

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
pub(crate) fn same_file(a: &Path, b: &Path) -> bool {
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
pub fn check_output(path: &Path, inputs: &[(&str, &Path)]) -> Result<PathBuf, LogError> {
    let problem = |problem| LogError::OutputPath {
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
            return Err(LogError::OutputIsInput {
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
) -> Result<(), LogError> {
    if let Ok(m) = std::fs::metadata(dir)
        && !m.is_dir()
    {
        return Err(LogError::OutputPath {
            path: dir.to_path_buf(),
            problem: OutputProblem::FolderNotADirectory(dir.to_path_buf()),
        });
    }
    for name in names {
        let path = dir.join(name);
        for (role, input) in inputs {
            if same_file(&path, input) {
                return Err(LogError::OutputIsInput {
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

/// Writes a small output (a report, a robot file) through a [`TempOutput`]: complete or
/// not at all.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), LogError> {
    let err = |source| LogError::WriteFile {
        path: path.to_path_buf(),
        source,
    };
    let mut temp = TempOutput::new(path).map_err(err)?;
    temp.as_file_mut().write_all(bytes).map_err(err)?;
    temp.persist(path).map_err(err)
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
        let is = |r: Result<PathBuf, LogError>, what: &str| {
            let e = r.unwrap_err();
            assert!(e.to_string().contains(what), "{e}");
            assert!(e.is_usage(), "{e:?}");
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
}
