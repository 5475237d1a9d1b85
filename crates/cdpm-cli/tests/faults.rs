//! Faults in the middle of `cdpm fuse`, on the real binary: asked to stop (SIGTERM, SIGINT),
//! killed (SIGKILL) at random moments, a full disk, and an input that cannot be read any more.
//! Whatever happens, the output path holds the previous file or the complete new one, and
//! no temporary is left (SIGKILL's, by the next run).

mod common;

use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use common::{cdpm_command, code, listing, partials, s, simulate, stderr, text};

const COGIRO: &str = "builtin:cogiro";

/// `cdpm fuse` with the fusion estimator only and small batches (the reader stays a few
/// batches ahead of the solver, so the run takes a while and reads as it goes).
fn spawn_fuse(input: &Path, output: &Path) -> Child {
    cdpm_command()
        .args(["fuse", s(input), "--robot", COGIRO, "-o", s(output)])
        .args(["--estimators", "fusion", "--batch", "64", "-q"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn signal(child: &Child, sig: &str) {
    let o = std::process::Command::new("kill")
        .args([sig, &child.id().to_string()])
        .output()
        .unwrap();
    assert!(o.status.success(), "kill {sig}: {o:?}");
}

/// Waits until a `.partial` file is in `dir` (the run has started writing).
fn wait_for_partial(dir: &Path) {
    let start = Instant::now();
    while partials(dir).is_empty() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no .partial appeared"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A complete MCAP file: every record readable up to the footer.
fn is_complete_mcap(path: &Path) -> bool {
    let Ok(file) = cdpm_cli::mcap_io::McapFile::open(path) else {
        return false;
    };
    file.walk().all(|e| e.is_ok())
}

fn log(dir: &Path, samples: &str) -> PathBuf {
    simulate(dir, "sim.mcap", COGIRO, &["--samples", samples])
}

#[test]
fn sigterm_and_sigint_remove_the_unfinished_output() {
    let dir = tempfile::tempdir().unwrap();
    let sim = log(dir.path(), "4000");
    let out_dir = dir.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    for (sig, number) in [("-TERM", 15), ("-INT", 2), ("-HUP", 1)] {
        let out = out_dir.join("fused.mcap");
        let child = spawn_fuse(&sim, &out);
        wait_for_partial(&out_dir);
        std::thread::sleep(Duration::from_millis(300));
        signal(&child, sig);
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.signal(), Some(number), "{}", text(&o));
        assert!(stderr(&o).contains("interrupted"), "{}", text(&o));
        assert!(
            listing(&out_dir).is_empty(),
            "{sig}: {:?}",
            listing(&out_dir)
        );
    }
}

/// Killed without a chance to clean up, at moments spread over the run: the output path
/// holds the previous file or the complete new one, never part of one; the temporaries
/// left are removed by the next run, which succeeds.
#[test]
fn sigkill_at_random_moments_never_leaves_a_partial_output() {
    let dir = tempfile::tempdir().unwrap();
    let sim = log(dir.path(), "3000");
    let out_dir = dir.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    let out = out_dir.join("fused.mcap");
    std::fs::write(&out, b"previous output").unwrap();
    // How long a whole run takes here, to spread the kills over it.
    let started = Instant::now();
    let o = spawn_fuse(&sim, &out_dir.join("timing.mcap"))
        .wait_with_output()
        .unwrap();
    code(&o, 0);
    let run = started.elapsed();
    std::fs::remove_file(out_dir.join("timing.mcap")).unwrap();
    let seed = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos() as u64;
    let mut state = seed;
    let mut left = 0;
    for k in 0..8 {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let fraction = (state >> 11) as f64 / (1u64 << 53) as f64;
        let delay = run.mul_f64(1.1 * fraction);
        println!("kill {k}: after {delay:?} of a {run:?} run (seed {seed})");
        let mut child = spawn_fuse(&sim, &out);
        std::thread::sleep(delay);
        let _ = child.kill();
        let status = child.wait().unwrap();
        let bytes = std::fs::read(&out).unwrap();
        if bytes != b"previous output" {
            // The run finished before the kill: then its output is whole.
            assert!(status.success(), "{status:?} with a changed output");
            assert!(is_complete_mcap(&out), "a partial output after kill {k}");
            std::fs::write(&out, b"previous output").unwrap();
        }
        // Each run removed the temporaries of the runs killed before it: at most the last
        // one's is left.
        left = partials(&out_dir).len();
        assert!(left <= 1, "{:?}", listing(&out_dir));
    }
    println!("{left} temporary left by the last kill");
    let o = spawn_fuse(&sim, &out).wait_with_output().unwrap();
    code(&o, 0);
    if left > 0 {
        assert!(
            stderr(&o).contains("left by an interrupted run"),
            "{}",
            text(&o)
        );
    }
    assert!(partials(&out_dir).is_empty(), "{:?}", listing(&out_dir));
    assert!(is_complete_mcap(&out));
}

/// A temporary another live run is writing is not taken for a stale one.
#[test]
fn a_live_runs_temporary_is_not_removed() {
    let dir = tempfile::tempdir().unwrap();
    let sim = log(dir.path(), "3000");
    let out_dir = dir.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    let out = out_dir.join("fused.mcap");
    let first = spawn_fuse(&sim, &out);
    wait_for_partial(&out_dir);
    let theirs = partials(&out_dir);
    // A second run to the same output while the first writes.
    let second = spawn_fuse(&sim, &out);
    std::thread::sleep(Duration::from_millis(500));
    for p in &theirs {
        assert!(out_dir.join(p).exists(), "the live run's {p} was removed");
    }
    for child in [first, second] {
        let o = child.wait_with_output().unwrap();
        code(&o, 0);
        assert!(
            !stderr(&o).contains("left by an interrupted run"),
            "{}",
            text(&o)
        );
    }
    assert!(is_complete_mcap(&out));
    assert!(partials(&out_dir).is_empty());
}

#[test]
fn a_full_disk_fails_cleanly_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let sim = log(dir.path(), "3000");
    let small = dir.path().join("small");
    let _mount = match common::Mount::tmpfs(&small, "256k", "") {
        Ok(m) => m,
        Err(why) => {
            println!("skipped: no small filesystem to fill: {why}");
            return;
        }
    };
    let out = small.join("fused.mcap");
    let o = spawn_fuse(&sim, &out).wait_with_output().unwrap();
    code(&o, 1);
    assert!(
        stderr(&o).contains("No space left on device"),
        "{}",
        text(&o)
    );
    assert!(listing(&small).is_empty(), "{:?}", listing(&small));
}

/// The input shrinks under the reader (as a disk's read error would, the mapped pages are
/// gone): the error names the input and where reading was, and nothing is left.
#[test]
fn an_input_that_cannot_be_read_mid_run_is_reported_with_where() {
    let dir = tempfile::tempdir().unwrap();
    let sim = log(dir.path(), "4000");
    let out_dir = dir.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    let out = out_dir.join("fused.mcap");
    let child = spawn_fuse(&sim, &out);
    wait_for_partial(&out_dir);
    let len = std::fs::metadata(&sim).unwrap().len();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&sim)
        .unwrap()
        .set_len(len / 3)
        .unwrap();
    let o = child.wait_with_output().unwrap();
    code(&o, 1);
    let e = stderr(&o);
    assert!(
        e.contains(&format!(
            "{}: the input could not be read near byte ",
            s(&sim)
        )),
        "{e}"
    );
    assert!(listing(&out_dir).is_empty(), "{:?}", listing(&out_dir));
}
