//! Errors of the `cdpm` command and their exit codes: the library's [`LogError`] wrapped,
//! and the errors of the commands' own files and checks.

use cdpm_analysis::calibration::CalibrationError;

pub use cdpm_log::error::{LogError, OutputProblem, Stage, UsageError};
use cdpm_log::mcap_io::WriteError;

/// Exit code: success.
pub const EXIT_OK: u8 = 0;
/// Exit code: input unreadable or corrupt, or output not written.
pub const EXIT_DATA: u8 = 1;
/// Exit code: usage error (clap uses it too).
pub const EXIT_USAGE: u8 = 2;

/// Why a command failed.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Reading or writing a log, or the estimation over it, failed.
    #[error(transparent)]
    Log(#[from] LogError),
    /// Calibration was refused (an option) or could not estimate (the data).
    #[error(transparent)]
    Calibration(cdpm_analysis::calibration::CalibrationError),
}

impl From<WriteError> for CliError {
    fn from(e: WriteError) -> Self {
        CliError::Log(e.into())
    }
}

impl From<UsageError> for CliError {
    fn from(e: UsageError) -> Self {
        CliError::Log(e.into())
    }
}

impl CliError {
    /// The process exit code for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Log(e) if e.is_usage() => EXIT_USAGE,
            CliError::Log(_) => EXIT_DATA,
            CliError::Calibration(e) => match e {
                CalibrationError::Robot(_)
                | CalibrationError::InvalidOption { .. }
                | CalibrationError::NothingToEstimate(_) => EXIT_USAGE,
                CalibrationError::Unobservable(_)
                | CalibrationError::TooFewReadings { .. }
                | CalibrationError::Shape(_)
                | CalibrationError::Numerical(_)
                | CalibrationError::Reference(_) => EXIT_DATA,
            },
        }
    }
}

impl From<CalibrationError> for CliError {
    /// A robot the calibration could not build is a robot-file error, like any other.
    fn from(e: CalibrationError) -> Self {
        match e {
            CalibrationError::Robot(e) => LogError::Robot(e).into(),
            e => CliError::Calibration(e),
        }
    }
}

/// Writes `text` to stdout at once; a closed pipe (`cdpm info x | head`) is not an error.
pub fn print_stdout(text: &str) -> Result<(), CliError> {
    Ok(cdpm_log::error::print_stdout(text)?)
}

impl From<cdpm_log::joint_names::BadPattern> for CliError {
    fn from(e: cdpm_log::joint_names::BadPattern) -> Self {
        CliError::Log(e.into())
    }
}
