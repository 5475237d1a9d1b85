//! Errors of reading and writing logs and of the pipeline over them: [`LogError`], with the
//! argument errors [`UsageError`] and the output-path problems [`OutputProblem`]. The `cdpm`
//! command wraps them and maps them to exit codes; [`LogError::is_usage`] says which are the
//! caller's arguments rather than the data.

use std::path::PathBuf;

use crate::mcap_io::{ReadError, WriteError};

/// Why reading, estimating or writing failed.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The input file could not be read (entirely).
    #[error("{}: {source}", path.display())]
    Input {
        path: PathBuf,
        source: Box<ReadError>,
    },
    /// The output could not be written.
    #[error(transparent)]
    Output(#[from] WriteError),
    /// The robot file is unreadable or invalid (the message names the field and line).
    #[error(transparent)]
    Robot(cdpm_analysis::RobotFileError),
    /// The input was read but holds nothing cdpm can use, or was read only in part (the
    /// output holds what was read).
    #[error("{0}")]
    Data(String),
    /// A file other than the MCAP output could not be written.
    #[error("cannot write {path}: {source}")]
    WriteFile {
        path: PathBuf,
        source: std::io::Error,
    },
    /// An output is one of the command's inputs (or another of its outputs).
    #[error("{}: is the same file as the {role} {}; refusing to overwrite it", output.display(), other.display())]
    OutputIsInput {
        output: PathBuf,
        role: String,
        other: PathBuf,
    },
    /// An output path that cannot be written, found before any work.
    #[error("{}: {problem}", path.display())]
    OutputPath {
        path: PathBuf,
        problem: OutputProblem,
    },
    /// The log holds no measurement of the robot's cables; `holds` lists what it holds.
    #[error("{}: no cable measurement found: {reason}\n{holds}", input.display())]
    NoMeasurements {
        input: PathBuf,
        reason: String,
        holds: String,
    },
    /// Samples were read, but no estimator solved any of them.
    #[error("{}: no estimator solved any of the {samples} samples: {reason}", input.display())]
    NothingSolved {
        input: PathBuf,
        samples: u64,
        reason: String,
    },
    /// With `--strict`: the robot file probably does not describe the robot of the log.
    #[error("{}: the robot file probably does not match the log (--strict): {reason}", input.display())]
    RobotMismatch { input: PathBuf, reason: String },
    /// A CSV log that cannot be read (its header, or the file itself).
    #[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Csv {
        path: PathBuf,
        line: Option<u64>,
        message: String,
    },
    /// Arguments that clap accepts but that make no sense.
    #[error(transparent)]
    Usage(#[from] UsageError),
    /// A stage of the `fuse` pipeline stopped before the end (after an error it reports
    /// itself, or a panic).
    #[error("{0} stopped")]
    Stopped(Stage),
    /// The input is damaged after its first samples: what was read was processed and
    /// written, and this says where reading stopped.
    #[error("{}: {reason}; the output holds the {messages} messages read before that", input.display())]
    PartlyRead {
        input: PathBuf,
        reason: String,
        messages: u64,
    },
    /// The log holds no sample (in the time window, with `in_window`) to calibrate with.
    #[error("{}: no cable measurement found{} (see `cdpm info`)", input.display(), if *in_window { " in the window" } else { "" })]
    NoSamples { input: PathBuf, in_window: bool },
    /// A `--*-joint` name pattern is malformed.
    #[error(transparent)]
    JointPattern(#[from] crate::joint_names::BadPattern),
    /// Standard output is gone (other than a closed pipe, which is not an error).
    #[error("cannot write to standard output: {0}")]
    Stdout(std::io::Error),
}

impl LogError {
    /// Whether the caller's arguments are at fault (a flag's value, the robot file, an
    /// output path) rather than the data: the `cdpm` command exits 2 for these, 1 for the rest.
    pub fn is_usage(&self) -> bool {
        match self {
            LogError::Input { .. }
            | LogError::Csv { .. }
            | LogError::Output(_)
            | LogError::Stdout(_)
            | LogError::Data(_)
            | LogError::NoMeasurements { .. }
            | LogError::NothingSolved { .. }
            | LogError::RobotMismatch { .. }
            | LogError::WriteFile { .. }
            | LogError::Stopped(_)
            | LogError::PartlyRead { .. }
            | LogError::NoSamples { .. } => false,
            LogError::Usage(_)
            | LogError::JointPattern(_)
            | LogError::Robot(_)
            | LogError::OutputIsInput { .. }
            | LogError::OutputPath { .. } => true,
        }
    }
}

/// Arguments that clap accepts but that make no sense, by kind.
#[derive(Debug, thiserror::Error)]
pub enum UsageError {
    /// A flag's value is outside what the flag accepts.
    #[error("{flag} {value}: {accepts}")]
    Value {
        flag: String,
        value: String,
        accepts: String,
    },
    /// `--initial` with the wrong number of coordinates, or a value that is not finite.
    #[error("--initial: the {model} model has {n} coordinates, got {got} (finite values)")]
    InitialPose {
        model: &'static str,
        n: usize,
        got: usize,
    },
    /// A `builtin:` robot name that is not in the catalogue.
    #[error("unknown built-in robot `{name}` (there are `{}`)", known.join("`, `"))]
    UnknownBuiltin {
        name: String,
        known: &'static [&'static str],
    },
    /// A socket or stream named by a flag that cannot be opened.
    #[error("{flag} {target}: cannot {action}: {source}")]
    Endpoint {
        flag: &'static str,
        target: String,
        action: &'static str,
        source: std::io::Error,
    },
    /// A flag that does not go with the others given (or nothing left to do).
    #[error("{flag}: {why}")]
    Combination {
        flag: &'static str,
        why: &'static str,
    },
    /// Error-region options that the region computation refuses.
    #[error("error regions: {0}")]
    Regions(#[from] cdpm_analysis::regions::RegionError),
    /// Simulation parameters that the simulation refuses.
    #[error(transparent)]
    Simulation(#[from] cdpm_analysis::simulation::SimulationError),
}

impl UsageError {
    /// [`UsageError::Value`] as an error of the caller's type ([`LogError`], the command's).
    pub fn value<E: From<UsageError>>(
        flag: impl Into<String>,
        value: impl std::fmt::Display,
        accepts: impl Into<String>,
    ) -> E {
        E::from(UsageError::Value {
            flag: flag.into(),
            value: value.to_string(),
            accepts: accepts.into(),
        })
    }

    /// [`UsageError::Combination`] as an error of the caller's type.
    pub fn combination<E: From<UsageError>>(flag: &'static str, why: &'static str) -> E {
        E::from(UsageError::Combination { flag, why })
    }
}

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

/// The stages of `cdpm fuse` that can stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Writer,
    Solver,
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Stage::Writer => "the output writer",
            Stage::Solver => "a solver thread",
        })
    }
}

/// Writes `text` to stdout at once; a closed pipe (`cdpm info x | head`) is not an error.
pub fn print_stdout(text: &str) -> Result<(), LogError> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(LogError::Stdout(e)),
        _ => Ok(()),
    }
}
