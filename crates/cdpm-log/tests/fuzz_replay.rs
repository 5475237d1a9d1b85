//! The fuzz targets' inputs on the stable toolchain: every seed (`fuzz/seeds/<target>/`) and
//! every input that once made a target crash, hang or run out of memory
//! (`fuzz/regressions/<target>/`), through the same code as the `cargo fuzz` targets
//! (`fuzz/harness.rs`). A panic fails the test; each input must also finish quickly, and
//! no single allocation may exceed 512 MiB (libFuzzer's out-of-memory limit is 2 GiB of
//! memory in use; a damaged length field that asks for gigabytes is caught here by the
//! allocator below, which fails the allocation and so aborts the test).

#[path = "../../../fuzz/harness.rs"]
mod harness;

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The system allocator, failing any one allocation above [`MAX_ALLOCATION`].
struct Capped;

const MAX_ALLOCATION: usize = 512 << 20;

// SAFETY: forwards to the system allocator; a null return is an allowed failure.
unsafe impl GlobalAlloc for Capped {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > MAX_ALLOCATION {
            return std::ptr::null_mut();
        }
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > MAX_ALLOCATION {
            return std::ptr::null_mut();
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Capped = Capped;

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz")
}

fn inputs(kind: &str, target: &str) -> Vec<PathBuf> {
    let dir = fuzz_dir().join(kind).join(target);
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Vec::new();
    };
    let mut v: Vec<PathBuf> = entries.map(|e| e.unwrap().path()).collect();
    v.sort();
    v
}

/// Runs each input of `kind` through its target; the number of inputs run.
fn replay(kind: &str) -> usize {
    let mut n = 0;
    for (target, run) in harness::TARGETS {
        for path in inputs(kind, target) {
            let data = std::fs::read(&path).unwrap();
            let start = Instant::now();
            run(&data);
            // A debug build; libFuzzer's hang limit is far beyond this.
            assert!(
                start.elapsed() < Duration::from_secs(20),
                "{}: {:?}",
                path.display(),
                start.elapsed()
            );
            n += 1;
        }
    }
    n
}

#[test]
fn every_seed_runs_through_its_target() {
    for (target, _) in harness::TARGETS {
        assert!(
            !inputs("seeds", target).is_empty(),
            "no seeds for {target} in {}",
            fuzz_dir().display()
        );
    }
    assert!(replay("seeds") > 0);
}

#[test]
fn every_past_crash_input_is_handled() {
    replay("regressions");
}
