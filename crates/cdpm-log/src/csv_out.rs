//! CSV output of `cdpm fuse -o out.csv`: one row per sample, the estimators' poses side by
//! side. Written to a temporary file beside the output and moved onto it when the run
//! succeeds, as the MCAP output is (complete or not at all). Columns: docs/conventions.md
//! §CSV logs.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::estimator::Estimator;

use crate::error::LogError;
use crate::temp_output::TempOutput;

/// The columns of one estimator, after its name and `_`.
pub const COLUMNS: [&str; 16] = [
    "x",
    "y",
    "z",
    "qx",
    "qy",
    "qz",
    "qw",
    "sd_x",
    "sd_y",
    "sd_z",
    "sd_rx",
    "sd_ry",
    "sd_rz",
    "converged",
    "fits",
    "error",
];

/// One estimator's estimate of a sample.
#[derive(Debug, Clone, Copy)]
pub struct CsvEstimate<'a> {
    pub position: [f64; 3],
    /// x, y, z, w.
    pub quaternion: [f64; 4],
    /// The ROS 6 × 6 covariance (x, y, z, rotation about X, Y, Z); `[0] = -1`: unknown.
    pub covariance: &'a [f64; 36],
    pub converged: bool,
    pub fits: bool,
}

/// The CSV output being written.
pub struct CsvOut {
    w: csv::Writer<BufWriter<std::fs::File>>,
    temp: TempOutput,
    target: PathBuf,
    estimators: usize,
    record: Vec<String>,
}

impl CsvOut {
    /// Starts the CSV for `estimators` (in the order of the rows' entries) and writes its header.
    pub fn create(target: &Path, estimators: &[Estimator]) -> Result<Self, LogError> {
        let err = |source| LogError::WriteFile {
            path: target.to_path_buf(),
            source,
        };
        let temp = TempOutput::new(target).map_err(err)?;
        let file = temp.as_file().try_clone().map_err(err)?;
        let mut w = csv::Writer::from_writer(BufWriter::with_capacity(1 << 20, file));
        let mut header = vec!["time".to_string()];
        for m in estimators {
            header.extend(COLUMNS.iter().map(|c| format!("{}_{c}", m.name())));
        }
        w.write_record(&header).map_err(|e| csv_err(target, e))?;
        Ok(CsvOut {
            w,
            temp,
            target: target.to_path_buf(),
            estimators: estimators.len(),
            record: header,
        })
    }

    /// Writes the row of a sample at `t_ns`: per estimator, its estimate, or why there is none
    /// (empty pose cells).
    pub fn row(
        &mut self,
        t_ns: u64,
        entries: &[Result<CsvEstimate<'_>, String>],
    ) -> Result<(), LogError> {
        debug_assert_eq!(entries.len(), self.estimators);
        let r = &mut self.record;
        r.clear();
        r.push(format!(
            "{}.{:09}",
            t_ns / 1_000_000_000,
            t_ns % 1_000_000_000
        ));
        for e in entries {
            match e {
                Ok(e) => {
                    r.extend(
                        e.position
                            .iter()
                            .chain(&e.quaternion)
                            .map(|v| v.to_string()),
                    );
                    let known = e.covariance[0] >= 0.0;
                    for i in 0..6 {
                        let v = e.covariance[7 * i];
                        r.push(if known {
                            v.max(0.0).sqrt().to_string()
                        } else {
                            String::new()
                        });
                    }
                    r.push(u8::from(e.converged).to_string());
                    r.push(u8::from(e.fits).to_string());
                    r.push(String::new());
                }
                Err(why) => {
                    r.extend(std::iter::repeat_n(String::new(), 13));
                    r.push("0".into());
                    r.push(String::new());
                    r.push(why.clone());
                }
            }
        }
        self.w
            .write_record(&*r)
            .map_err(|e| csv_err(&self.target, e))
    }

    /// Flushes the CSV and moves it onto its path.
    pub fn finish(self) -> Result<PathBuf, LogError> {
        let CsvOut {
            w, temp, target, ..
        } = self;
        let err = |source| LogError::WriteFile {
            path: target.clone(),
            source,
        };
        let mut buf = w.into_inner().map_err(|e| err(e.into_error()))?;
        buf.flush().map_err(err)?;
        drop(buf);
        temp.persist(&target).map_err(err)?;
        Ok(target)
    }
}

/// Whether `path` names a CSV output.
pub fn is_csv(path: &Path) -> bool {
    crate::csv_log::is_csv(path)
}

fn csv_err(path: &Path, e: csv::Error) -> LogError {
    LogError::WriteFile {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    }
}
