//! The stages of `cdpm fuse` after reading — solving and output — and how they run: all on
//! one thread, or as a pipeline over the machine's cores.
//!
//! The reader cuts the log into [`Segment`]s: the input messages read since the previous
//! segment (to copy through), the samples they completed (one solver [`Batch`]) and the
//! ground truth they held. Each estimator is a warm-started sequence independent of the
//! others, so in the pipeline each one solves the batches in order on its own thread
//! ([`SolveStage`]), while the reader reads on. The [`OutputStage`] takes the segments in
//! order, waits for every estimator's results of that segment's batch, and appends the
//! copies, then the encoded estimates, to the output's open chunk; full chunks are compressed
//! and written on other threads ([`crate::mcap_io::with_chunk_writer`]). Threads are
//! connected by bounded channels, so memory stays bounded when one stage is slower (the
//! angles-only estimator usually is: it takes about four times the iterations of the others).
//!
//! Every stage sees the same data in the same order whichever way it runs, and nothing
//! depends on timing (the ground truth an evaluation sees is the truth read before its
//! segment ended, not whatever has been read by then), so the pipeline writes the same
//! file, byte for byte, and the same report as one thread; the tests check it.

mod encode;
mod output;
mod sink;
mod solve;
mod state;

use std::sync::Arc;
use std::sync::mpsc::sync_channel;

pub use output::{OutputStage, SceneChannels};
pub use sink::{MessageSink, Segment};
pub use solve::SolveStage;
pub use state::{CableFlags, EstimatorState};

use crate::batch::{Batch, Solved};
use crate::error::{LogError, Stage};
use crate::mcap_io::Chunker;

/// Segments (and batches, and results) in flight between two threads. A few, so that a
/// stage that is briefly slower does not stall the others; few, because each holds a batch
/// of samples and their input messages.
const DEPTH: usize = 4;

/// The probability of the χ² test of each estimate (`fits` in the diagnostics): the
/// core's, so that the CLI, Python and `SolveReport::consistent` agree.
pub use cdpm_core::FIT_PROBABILITY;

pub use crate::outliers::OUTLIER_THRESHOLD;

/// Hands a segment on; `false` when the stages after the reader have stopped (a write
/// error), and the reader should stop too.
pub(crate) type Submit<'s, 'a> = dyn FnMut(Segment<'a>) -> bool + 's;

/// Runs `read`, which reads the input and hands each segment to the `Submit` it is given,
/// and the solve and output stages on the segments; returns what `read` returned and the
/// stages' outcome (the first error of the output stage).
///
/// `parallel`: the reader on its own thread, each solve stage on its own, the output stage
/// on the caller's; otherwise every stage in turn on the caller's thread. The output is the
/// same either way.
pub fn run<'a, R: Send>(
    parallel: bool,
    solvers: Vec<SolveStage<'_>>,
    output: &mut OutputStage,
    w: &mut Chunker<'a>,
    read: impl FnOnce(&mut Submit<'_, 'a>) -> R + Send,
) -> (R, Result<(), LogError>) {
    if parallel {
        run_parallel(solvers, output, w, read)
    } else {
        run_sequential(solvers, output, w, read)
    }
}

fn run_sequential<'a, R>(
    mut solvers: Vec<SolveStage<'_>>,
    output: &mut OutputStage,
    w: &mut Chunker<'a>,
    read: impl FnOnce(&mut Submit<'_, 'a>) -> R,
) -> (R, Result<(), LogError>) {
    let mut result = Ok(());
    let r = read(&mut |seg: Segment<'a>| {
        let outs: Vec<Solved> = solvers.iter_mut().map(|s| s.solve(&seg.batch)).collect();
        match output.write(seg, &outs, w) {
            Ok(()) => true,
            Err(e) => {
                result = Err(e);
                false
            }
        }
    });
    (r, result)
}

fn run_parallel<'a, R: Send>(
    solvers: Vec<SolveStage<'_>>,
    output: &mut OutputStage,
    w: &mut Chunker<'a>,
    read: impl FnOnce(&mut Submit<'_, 'a>) -> R + Send,
) -> (R, Result<(), LogError>) {
    std::thread::scope(|scope| {
        let (seg_tx, seg_rx) = sync_channel::<Segment<'a>>(DEPTH);
        let mut batch_txs = Vec::new();
        let mut out_rxs = Vec::new();
        for mut s in solvers {
            let (batch_tx, batch_rx) = sync_channel::<Arc<Batch>>(DEPTH);
            let (out_tx, out_rx) = sync_channel::<Solved>(DEPTH);
            // Ends when the reader is done (its sender dropped) or the output stage has
            // stopped (its receiver dropped).
            scope.spawn(move || {
                for b in batch_rx {
                    if out_tx.send(s.solve(&b)).is_err() {
                        break;
                    }
                }
            });
            batch_txs.push(batch_tx);
            out_rxs.push(out_rx);
        }
        let reader = scope.spawn(move || {
            let mut submit = |seg: Segment<'a>| {
                batch_txs
                    .iter()
                    .all(|tx| tx.send(seg.batch.clone()).is_ok())
                    && seg_tx.send(seg).is_ok()
            };
            read(&mut submit)
            // The senders drop here: the solve stages and the loop below end.
        });
        let mut result = Ok(());
        'segments: for seg in seg_rx.iter() {
            let mut outs = Vec::with_capacity(out_rxs.len());
            for rx in &out_rxs {
                match rx.recv() {
                    Ok(o) => outs.push(o),
                    // A solve stage ends early only by panicking, which the scope re-raises.
                    Err(_) => {
                        result = Err(LogError::Stopped(Stage::Solver));
                        break 'segments;
                    }
                }
            }
            if let Err(e) = output.write(seg, &outs, w) {
                result = Err(e);
                break;
            }
        }
        // On an error, the reader and solvers see their channels close and stop.
        drop(seg_rx);
        drop(out_rxs);
        let r = match reader.join() {
            Ok(r) => r,
            Err(panic) => std::panic::resume_unwind(panic),
        };
        (r, result)
    })
}

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    use cdpm_core::Method;

    use crate::estimator::Estimator;
    use crate::fuse::{FuseArgs, FuseReport, fuse};
    use crate::robot;
    use crate::simulate::{SimulateArgs, Trajectory, simulate};

    fn simulated(dir: &Path, spec: &str, samples: u64, split: bool) -> PathBuf {
        let robot = robot::load(Path::new(spec)).unwrap();
        let path = dir.join(format!("sim-{samples}-{split}.mcap"));
        let args = SimulateArgs {
            trajectory: Trajectory::Steps,
            seed: 11,
            rate: 200.0,
            samples,
            period: 10.0,
            split_topics: split,
            ..SimulateArgs::new(spec, path.clone())
        };
        simulate(&args, &robot).unwrap();
        path
    }

    /// The report without what differs between two runs of the same input (time, paths).
    fn comparable(r: &FuseReport) -> String {
        let mut v = serde_json::to_value(r).unwrap();
        v["seconds"] = 0.into();
        v["output"] = "".into();
        v.to_string()
    }

    /// Fuses `input` sequentially and in parallel; asserts both wrote the same bytes and the
    /// same report, and returns the report.
    fn same_both_ways(spec: &str, input: &Path, change: impl Fn(&mut FuseArgs)) -> FuseReport {
        let robot = robot::load(Path::new(spec)).unwrap();
        let dir = input.parent().unwrap();
        let mut runs = Vec::new();
        for sequential in [true, false] {
            let out = dir.join(format!("out-{sequential}.mcap"));
            let mut a = FuseArgs::new(input.to_path_buf(), spec.into(), out.clone());
            // Small batches: many segments in flight, each estimator's warm start crossing
            // many batch boundaries.
            a.batch = 37;
            a.sequential = sequential;
            change(&mut a);
            let r = fuse(&a, &robot).unwrap();
            runs.push((std::fs::read(&out).unwrap(), r));
        }
        let (par, seq) = (runs.pop().unwrap(), runs.pop().unwrap());
        assert!(seq.1.input_counts.samples > 0);
        assert!(par.0 == seq.0, "the parallel run wrote different bytes");
        assert_eq!(comparable(&par.1), comparable(&seq.1));
        par.1
    }

    #[test]
    fn parallel_writes_what_sequential_writes() {
        let dir = tempfile::tempdir().unwrap();
        let spec = "builtin:cogiro";
        let sim = simulated(dir.path(), spec, 250, false);
        let r = same_both_ways(spec, &sim, |_| {});
        assert_eq!(r.ground_truth_matched, r.input_counts.samples);
        assert!(r.estimators.iter().all(|e| e.converged > 200));
        // Without copying, and with only two estimators.
        same_both_ways(spec, &sim, |a| {
            a.no_copy = true;
            a.estimators = vec![Method::Fusion.into(), Method::Lengths.into()];
        });
    }

    #[test]
    fn parallel_writes_what_sequential_writes_with_filter_and_smoother() {
        let dir = tempfile::tempdir().unwrap();
        let spec = "builtin:cogiro";
        let sim = simulated(dir.path(), spec, 250, false);
        let r = same_both_ways(spec, &sim, |a| {
            a.estimators = vec![
                Estimator::Smoother,
                Method::Fusion.into(),
                Estimator::Filter,
            ];
        });
        let names: Vec<&str> = r.estimators.iter().map(|e| e.estimator.name()).collect();
        assert_eq!(names, ["fusion", "filter", "smoother"]);
        // Every sample estimated, none failed: the batches of 37 samples are handed out in
        // step with the samples.
        for e in &r.estimators[1..] {
            assert_eq!((e.converged, e.failed), (250, 0), "{}", e.estimator.name());
        }
    }

    #[test]
    fn gauss_newton_reaches_the_same_poses_in_more_iterations() {
        let dir = tempfile::tempdir().unwrap();
        let spec = "builtin:cogiro";
        let sim = simulated(dir.path(), spec, 300, false);
        let newton = same_both_ways(spec, &sim, |a| a.estimators = vec![Method::Angles.into()]);
        let plain = same_both_ways(spec, &sim, |a| {
            a.estimators = vec![Method::Angles.into()];
            a.gauss_newton = true;
        });
        let (n, g) = (&newton.estimators[0], &plain.estimators[0]);
        assert_eq!((n.converged, g.converged), (300, 300));
        assert!(
            n.mean_iterations * 1.5 < g.mean_iterations,
            "{} vs {}",
            n.mean_iterations,
            g.mean_iterations
        );
        // The same estimates: the error tables agree to a micrometre (1e-4 cm).
        let (en, eg) = (n.errors.as_ref().unwrap(), g.errors.as_ref().unwrap());
        assert_eq!(en.raw.samples, eg.raw.samples);
        for (a, b) in [
            (en.raw.rms_cm, eg.raw.rms_cm),
            (en.raw.max_cm, eg.raw.max_cm),
            (en.aligned.rms_cm, eg.aligned.rms_cm),
        ] {
            assert!((a - b).abs() < 1e-4, "{a} vs {b}");
        }
    }

    #[test]
    fn parallel_matches_sequential_on_split_and_damaged_logs() {
        let dir = tempfile::tempdir().unwrap();
        let spec = "builtin:paper_planar";
        let sim = simulated(dir.path(), spec, 700, true);
        let topics = vec![
            "/joint_states/lengths".into(),
            "/joint_states/angles".into(),
        ];
        let r = same_both_ways(spec, &sim, |a| a.log.topic = topics.clone());
        assert!(r.input_counts.paired_messages > 600);
        // Cut: what was read is processed the same way, and the damage reported.
        let bytes = std::fs::read(&sim).unwrap();
        let cut = dir.path().join("cut.mcap");
        std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
        let r = same_both_ways(spec, &cut, |a| a.log.topic = topics.clone());
        assert!(r.read_error.is_some());
        assert!(r.input_counts.samples > 100 && r.input_counts.samples < 700);
    }
}
