//! SIGINT/SIGTERM: finish the current step, checkpoint, exit cleanly.
//! The handler only sets a flag; the step loop polls it between steps.

use std::sync::Arc;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// Install the handlers (idempotent). Without it `stop_requested` is always false.
pub fn install() {
    let flag = FLAG.get_or_init(|| Arc::new(AtomicBool::new(false)));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let _ = signal_hook::flag::register(sig, Arc::clone(flag));
    }
}

/// True once SIGINT or SIGTERM arrived.
pub fn stop_requested() -> bool {
    FLAG.get().is_some_and(|f| f.load(Ordering::Relaxed))
}

/// Ignore SIGXFSZ. By default a write past the file-size limit (`ulimit -f`)
/// kills the process silently (exit 153); ignored, the write fails with
/// EFBIG instead, which the writers report as an I/O error naming the file
/// (exit 4).
pub fn ignore_file_size_limit_signal() {
    // SAFETY: setting a signal's disposition to SIG_IGN installs no handler
    // code and is async-signal-safe; nothing else in sinter handles SIGXFSZ.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}
