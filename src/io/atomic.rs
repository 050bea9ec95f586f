//! Whole-file writes that a crash cannot leave half done: a temporary file
//! in the same directory, fsynced, renamed over the target, the directory
//! fsynced. The temporary is removed if anything fails, and every error
//! names the file that was being written.
//!
//! A sweep run writes about ten files, and flushing each (file and
//! directory) cost more wall time than its simulation on a small scene:
//! twenty device flushes a run. Inside [`deferred`] the writes on this
//! thread skip their flushes; the run then makes its summary — the file that
//! marks it finished — durable with [`write_after_flush`], which flushes the
//! whole file system once *before* the summary gets its name, so a summary
//! that survives a crash never names outputs that did not. Linux only
//! (`syncfs`); elsewhere nothing is deferred.

use std::cell::Cell;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::io::paths::IoError;

thread_local! {
    /// Depth of [`deferred`] scopes open on this thread.
    static DEFERRED: Cell<u32> = const { Cell::new(0) };
}

/// Whether writes on this thread may skip their flush (inside [`deferred`],
/// on Linux).
pub fn deferring() -> bool {
    cfg!(target_os = "linux") && DEFERRED.with(|d| d.get() > 0)
}

/// Run `f` with this thread's flushes deferred. Whatever `f` writes is
/// renamed into place (atomic for readers) but reaches the disk only with the
/// next [`flush_filesystem`] or [`write_after_flush`] on the same file system:
/// a crash before then may lose it, so only output that is redone whole when
/// its marker is missing (a sweep run) belongs here.
pub fn deferred<T>(f: impl FnOnce() -> T) -> T {
    struct Depth;
    impl Drop for Depth {
        fn drop(&mut self) {
            DEFERRED.with(|d| d.set(d.get() - 1));
        }
    }
    DEFERRED.with(|d| d.set(d.get() + 1));
    let _depth = Depth;
    f()
}

/// Make everything written so far on the file system holding `dir` durable:
/// one `syncfs` (Linux). Elsewhere writes were flushed as they were made and
/// this does nothing.
pub fn flush_filesystem(dir: &Path) -> Result<(), IoError> {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        let d = File::open(dir).map_err(|e| IoError::new("flushing", dir, e))?;
        // SAFETY: `d` is an open descriptor for the call's whole duration.
        if unsafe { libc::syncfs(d.as_raw_fd()) } != 0 {
            return Err(IoError::new(
                "flushing",
                dir,
                std::io::Error::last_os_error(),
            ));
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = dir;
    Ok(())
}

/// Write `path` atomically as the marker of what was written before it:
/// its bytes go to the temporary, the file system is flushed (that
/// temporary and every deferred write with it), and only then is it renamed.
/// Outside [`deferred`] (or off Linux) this is [`write`].
pub fn write_after_flush(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    if !deferring() {
        return write(path, bytes);
    }
    let tmp = temp_name(path);
    let dir = path.parent().unwrap_or(Path::new("."));
    let result = std::fs::write(&tmp, bytes)
        .map_err(|e| IoError::new("writing", path, e))
        .and_then(|()| flush_filesystem(dir))
        .and_then(|()| std::fs::rename(&tmp, path).map_err(|e| IoError::new("writing", path, e)));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// The temporary name `path` is written under first (hidden, per process).
pub fn temp_name(path: &Path) -> PathBuf {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    dir.join(format!(".{name}.{}.tmp", std::process::id()))
}

/// Write `bytes` to `path` atomically.
pub fn write(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    write_with(path, |w| w.write_all(bytes))
}

/// Write `path` atomically from what `fill` writes, buffered: a large file
/// (the final state of 10⁶ particles) need not exist in memory whole.
pub fn write_with(
    path: &Path,
    fill: impl FnOnce(&mut std::io::BufWriter<&mut File>) -> std::io::Result<()>,
) -> Result<(), IoError> {
    let tmp = temp_name(path);
    let result = (|| {
        let mut f = File::create(&tmp).map_err(|e| IoError::new("writing", path, e))?;
        {
            let mut w = std::io::BufWriter::with_capacity(1 << 16, &mut f);
            fill(&mut w)
                .and_then(|()| w.flush())
                .map_err(|e| IoError::new("writing", path, e))?;
        }
        if !deferring() {
            f.sync_all().map_err(|e| IoError::new("writing", path, e))?;
        }
        std::fs::rename(&tmp, path).map_err(|e| IoError::new("writing", path, e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
        return result;
    }
    if !deferring()
        && let Ok(d) = File::open(path.parent().unwrap_or(Path::new(".")))
    {
        let _ = d.sync_all();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("sinter-atomic-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn deferral_is_scoped_to_its_thread_and_nests() {
        assert!(!deferring());
        deferred(|| {
            assert_eq!(deferring(), cfg!(target_os = "linux"));
            // Another thread (a rayon worker running someone else's job)
            // keeps flushing its own writes.
            assert!(!std::thread::spawn(deferring).join().unwrap());
            deferred(|| assert_eq!(deferring(), cfg!(target_os = "linux")));
            assert_eq!(
                deferring(),
                cfg!(target_os = "linux"),
                "the inner scope's end keeps the outer"
            );
        });
        assert!(!deferring());
        // A panic inside the scope still closes it.
        let _ = std::panic::catch_unwind(|| deferred(|| panic!("inside")));
        assert!(!deferring());
    }

    #[test]
    fn deferred_writes_and_the_marker_land_whole_with_no_temporary_left() {
        let d = scratch("deferred");
        deferred(|| {
            write(&d.join("particles.csv"), b"x,y\n1,2\n").unwrap();
            write(&d.join("particles.csv"), b"x,y\n3,4\n").unwrap();
            write_after_flush(&d.join("summary.json"), b"{}").unwrap();
        });
        assert_eq!(
            std::fs::read(d.join("particles.csv")).unwrap(),
            b"x,y\n3,4\n"
        );
        assert_eq!(std::fs::read(d.join("summary.json")).unwrap(), b"{}");
        assert_eq!(names(&d), ["particles.csv", "summary.json"]);
        // Outside a scope the marker is an ordinary atomic write.
        write_after_flush(&d.join("summary.json"), b"{\"a\":1}").unwrap();
        assert_eq!(std::fs::read(d.join("summary.json")).unwrap(), b"{\"a\":1}");
        flush_filesystem(&d).unwrap();
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_marker_that_cannot_be_written_leaves_nothing_behind() {
        let d = scratch("marker-fail");
        std::fs::create_dir(d.join("summary.json")).unwrap();
        let e = deferred(|| write_after_flush(&d.join("summary.json"), b"{}")).unwrap_err();
        assert!(e.to_string().contains("summary.json"), "{e}");
        assert_eq!(names(&d), ["summary.json"], "the temporary is removed");
        assert!(flush_filesystem(&d.join("missing")).is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
