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
//! that survives a crash never names outputs that did not. Only on Linux
//! from 5.8 (when `syncfs` began to report write-back errors) and not on
//! FUSE (whose servers may not implement it); elsewhere nothing is deferred.

use std::cell::Cell;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::io::paths::IoError;

thread_local! {
    /// Depth of [`deferred`] scopes open on this thread.
    static DEFERRED: Cell<u32> = const { Cell::new(0) };
}

/// Whether writes on this thread may skip their flush (inside [`deferred`]).
pub fn deferring() -> bool {
    DEFERRED.with(|d| d.get() > 0)
}

/// Run `f` with this thread's flushes deferred, if one flush of the file
/// system holding `dir` can stand in for them. Whatever `f` writes is renamed
/// into place (atomic for readers) but reaches the disk only with the next
/// [`flush_filesystem`] or [`write_after_flush`] on that file system: a crash
/// before then may lose it, so only output that is redone whole when its
/// marker is missing (a sweep run) belongs here.
pub fn deferred<T>(dir: &Path, f: impl FnOnce() -> T) -> T {
    struct Depth;
    impl Drop for Depth {
        fn drop(&mut self) {
            DEFERRED.with(|d| d.set(d.get() - 1));
        }
    }
    if !whole_flush_reliable(dir) {
        return f();
    }
    DEFERRED.with(|d| d.set(d.get() + 1));
    let _depth = Depth;
    f()
}

#[cfg(target_os = "linux")]
fn whole_flush_reliable(dir: &Path) -> bool {
    use std::os::unix::ffi::OsStrExt;
    static KERNEL: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let recent = *KERNEL.get_or_init(|| {
        let release = std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default();
        let mut v = release
            .split(|c: char| !c.is_ascii_digit())
            .map(|x| x.parse::<u32>().unwrap_or(0));
        (v.next().unwrap_or(0), v.next().unwrap_or(0)) >= (5, 8)
    });
    const FUSE_SUPER_MAGIC: i64 = 0x6573_5546;
    let Ok(c) = std::ffi::CString::new(dir.as_os_str().as_bytes()) else {
        return false;
    };
    // SAFETY: `c` is a NUL-terminated path and `st` a writable statfs.
    let mut st: libc::statfs = unsafe { std::mem::zeroed() };
    let ok = unsafe { libc::statfs(c.as_ptr(), &mut st) } == 0;
    #[allow(clippy::unnecessary_cast)]
    let fuse = st.f_type as i64 == FUSE_SUPER_MAGIC;
    recent && ok && !fuse
}

#[cfg(not(target_os = "linux"))]
fn whole_flush_reliable(_: &Path) -> bool {
    false
}

/// `syncfs` on the file system holding the open file `f`.
#[cfg(target_os = "linux")]
fn syncfs(f: &File) -> std::io::Result<()> {
    use std::os::fd::AsRawFd;
    // SAFETY: `f` is an open descriptor for the call's whole duration.
    if unsafe { libc::syncfs(f.as_raw_fd()) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(())
}

/// Make everything written so far on the file system holding `dir` durable:
/// one `syncfs` (Linux). Elsewhere writes were flushed as they were made and
/// this does nothing.
pub fn flush_filesystem(dir: &Path) -> Result<(), IoError> {
    #[cfg(target_os = "linux")]
    File::open(dir)
        .and_then(|d| syncfs(&d))
        .map_err(|e| IoError::new("flushing", dir, e))?;
    #[cfg(not(target_os = "linux"))]
    let _ = dir;
    Ok(())
}

/// Write `path` atomically as the marker of what was written before it:
/// its bytes go to the temporary, the file system is flushed (that
/// temporary and every deferred write with it), and only then is it renamed.
/// The new name itself reaches the disk with the next flush. Outside
/// [`deferred`] this is [`write`].
pub fn write_after_flush(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    #[cfg(target_os = "linux")]
    if deferring() {
        let tmp = temp_name(path);
        let result = (|| {
            let mut f = File::create(&tmp)?;
            f.write_all(bytes)?;
            syncfs(&f)?;
            std::fs::rename(&tmp, path)
        })()
        .map_err(|e| IoError::new("writing", path, e));
        if result.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        return result;
    }
    write(path, bytes)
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
        let here = std::env::temp_dir();
        let on = whole_flush_reliable(&here);
        deferred(&here, || {
            assert_eq!(deferring(), on);
            // Another thread (a rayon worker running someone else's job)
            // keeps flushing its own writes.
            assert!(!std::thread::spawn(deferring).join().unwrap());
            deferred(&here, || assert_eq!(deferring(), on));
            assert_eq!(deferring(), on, "the inner scope's end keeps the outer");
        });
        assert!(!deferring());
        // A panic inside the scope still closes it.
        let _ = std::panic::catch_unwind(|| deferred(&here, || panic!("inside")));
        assert!(!deferring());
    }

    #[test]
    fn deferred_writes_and_the_marker_land_whole_with_no_temporary_left() {
        let d = scratch("deferred");
        deferred(&d, || {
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
        let e = deferred(&d, || write_after_flush(&d.join("summary.json"), b"{}")).unwrap_err();
        assert!(e.to_string().contains("summary.json"), "{e}");
        assert_eq!(names(&d), ["summary.json"], "the temporary is removed");
        assert!(flush_filesystem(&d.join("missing")).is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
