//! Read faults of the memory-mapped input.
//!
//! The reader maps its input into memory ([`crate::mcap_io::McapFile`]); a page that cannot be read —
//! a disk's I/O error, or a file that another process truncated while it was being read —
//! is not an error value but a SIGBUS. Unhandled, it kills the process without a word and
//! leaves the output's temporary behind. [`watch`] installs a handler that says which input
//! failed and near which byte (the start of the last top-level record the reader reached,
//! [`at`]), removes this process's unfinished outputs, and exits with status 1.
//!
//! The handler runs in signal context, so it only uses what is async-signal-safe: `write`,
//! `unlink` and `_exit` on data prepared beforehand (C strings made when the input was
//! opened and when each temporary was created).

#[cfg(unix)]
mod imp {
    use std::ffi::{CString, c_char};
    use std::path::Path;
    use std::sync::Once;
    use std::sync::atomic::{AtomicPtr, AtomicU64, Ordering};

    /// The input's path, as a leaked C string (set before the handler can run).
    static INPUT: AtomicPtr<c_char> = AtomicPtr::new(std::ptr::null_mut());
    /// Where the reader is.
    static POSITION: AtomicU64 = AtomicU64::new(0);
    /// This process's unfinished outputs: leaked C strings, null where free.
    const SLOTS: usize = 16;
    static TEMPS: [AtomicPtr<c_char>; SLOTS] =
        [const { AtomicPtr::new(std::ptr::null_mut()) }; SLOTS];
    static INSTALL: Once = Once::new();

    fn c_path(path: &Path) -> *mut c_char {
        use std::os::unix::ffi::OsStrExt;
        let bytes = path.as_os_str().as_bytes();
        let c = CString::new(bytes).unwrap_or_else(|_| CString::from(c"?"));
        // Leaked on purpose: the handler may read it at any time, so it is never freed.
        c.into_raw()
    }

    pub fn watch(path: &Path) {
        INPUT.store(c_path(path), Ordering::Release);
        POSITION.store(0, Ordering::Relaxed);
        INSTALL.call_once(|| {
            // SAFETY: the action only calls async-signal-safe functions on data prepared
            // beforehand (see the module documentation).
            let _ = unsafe { signal_hook::low_level::register(libc::SIGBUS, on_fault) };
        });
    }

    pub fn at(pos: u64) {
        POSITION.store(pos, Ordering::Relaxed);
    }

    /// Adds an unfinished output to remove on a fault; returns its slot.
    pub fn add_temp(path: &Path) -> Option<usize> {
        let p = c_path(path);
        for (i, slot) in TEMPS.iter().enumerate() {
            if slot
                .compare_exchange(std::ptr::null_mut(), p, Ordering::AcqRel, Ordering::Relaxed)
                .is_ok()
            {
                return Some(i);
            }
        }
        None
    }

    pub fn remove_temp(slot: usize) {
        if let Some(s) = TEMPS.get(slot) {
            s.store(std::ptr::null_mut(), Ordering::Release);
        }
    }

    fn put(bytes: &[u8]) {
        // SAFETY: write(2) on a valid buffer.
        unsafe {
            libc::write(2, bytes.as_ptr().cast(), bytes.len());
        }
    }

    /// The decimal digits of `v` into `buf`; returns them.
    fn digits(mut v: u64, buf: &mut [u8; 20]) -> &[u8] {
        let mut i = buf.len();
        loop {
            i -= 1;
            buf[i] = b'0' + (v % 10) as u8;
            v /= 10;
            if v == 0 {
                return &buf[i..];
            }
        }
    }

    fn on_fault() {
        for slot in &TEMPS {
            let p = slot.load(Ordering::Acquire);
            if !p.is_null() {
                // SAFETY: a NUL-terminated string that is never freed.
                unsafe {
                    libc::unlink(p);
                }
            }
        }
        put(b"cdpm: error: ");
        let input = INPUT.load(Ordering::Acquire);
        if !input.is_null() {
            // SAFETY: a NUL-terminated string that is never freed.
            put(unsafe { std::ffi::CStr::from_ptr(input) }.to_bytes());
        }
        put(b": the input could not be read near byte ");
        let mut buf = [0u8; 20];
        put(digits(POSITION.load(Ordering::Relaxed), &mut buf));
        put(b" (an I/O error, or the file was truncated while it was read); no output was written\n");
        // SAFETY: ends the process without running anything else.
        unsafe { libc::_exit(1) }
    }
}

#[cfg(not(unix))]
mod imp {
    use std::path::Path;
    pub fn watch(_: &Path) {}
    pub fn at(_: u64) {}
    pub fn add_temp(_: &Path) -> Option<usize> {
        None
    }
    pub fn remove_temp(_: usize) {}
}

pub use imp::{add_temp, at, remove_temp, watch};
