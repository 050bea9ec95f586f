//! Whole-file writes that a crash cannot leave half done: a temporary file
//! in the same directory, fsynced, renamed over the target, the directory
//! fsynced (inside a deferred scope, some of those flushes wait for a
//! marker: below). The temporary is removed if anything fails, and every
//! error names the file that was being written.
//!
//! A sweep run writes about ten files, and flushing each (file and
//! directory) cost more wall time than its simulation on a small scene:
//! twenty device flushes a run. Inside [`deferred`] the writes on this
//! thread skip their flushes; the run then makes its summary — the file that
//! marks it finished — durable with [`write_after_flush`], which flushes the
//! whole file system once *before* the summary gets its name, so a summary
//! that survives a crash never names outputs that did not. A sweep run is
//! redone whole when its summary is missing, so nothing else needs a flush.
//!
//! `sinter run` is resumed from its checkpoints instead, so inside
//! [`deferred_resumable`] fewer writes skip their flush: only those that
//! create a new file (a snapshot, the final state), and only while little
//! unwritten data is about ([`little_dirty`]: a `syncfs` waits for every
//! other process's too). A file that replaces one (the snapshot index, the
//! manifest) is flushed before it is renamed, so a power cut cannot leave
//! it empty on a file system that does not order the rename after the data
//! (XFS); the manifest is always flushed with its folder. Each checkpoint
//! is a marker like a sweep's summary ([`write_checkpoint`]), and the
//! summary one whose name is made durable too ([`write_last`]).
//!
//! The flush goes through an *anchor*: a file opened before the deferred
//! writes began (the run's lock file). `syncfs` reports a write-back error
//! to every descriptor opened before it, even when another thread's flush
//! saw it first, so a run cannot miss the loss of its own outputs. Only on
//! Linux from 5.8 (when `syncfs` began to report such errors) and not on
//! FUSE or overlayfs (which may not pass them on); elsewhere nothing is
//! deferred.

use std::cell::Cell;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::io::paths::IoError;

/// What a deferred scope's output is redone from after a crash.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Redo {
    /// Nothing: the whole scope is redone unless its marker is there (a sweep run).
    Whole,
    /// Its last checkpoint (a `sinter run`).
    FromCheckpoint,
}

thread_local! {
    /// Depth of the deferred scopes open on this thread, and the outermost's kind.
    static DEFERRED: Cell<(u32, Redo)> = const { Cell::new((0, Redo::Whole)) };
    /// Whether a write skipped its flush since the last marker on this
    /// thread: a marker with nothing deferred before it needs no `syncfs`.
    static SKIPPED: Cell<bool> = const { Cell::new(false) };
    /// Tests force [`little_dirty`]'s answer, and deferral on any file system.
    static DIRTY_FOR_TESTS: Cell<Option<bool>> = const { Cell::new(None) };
    static RELIABLE_FOR_TESTS: Cell<bool> = const { Cell::new(false) };
}

/// Whether writes on this thread are inside a deferred scope.
pub fn deferring() -> bool {
    DEFERRED.with(|d| d.get().0 > 0)
}

fn resumable() -> bool {
    DEFERRED.with(|d| d.get().1 == Redo::FromCheckpoint)
}

/// How a write of `path` on this thread flushes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Flush {
    /// The file and then its folder (outside deferral; a manifest).
    Full,
    /// The file only: it replaces one, whose name is durable already or
    /// made so by the next marker (which flushes after any skipped write).
    File,
    /// Neither: the next marker covers it.
    Skip,
}

fn flush_for(path: &Path) -> Flush {
    if !deferring() {
        return Flush::Full;
    }
    if !resumable() {
        SKIPPED.with(|s| s.set(true));
        return Flush::Skip;
    }
    if path.exists() {
        Flush::File
    } else if little_dirty() {
        SKIPPED.with(|s| s.set(true));
        Flush::Skip
    } else {
        Flush::Full
    }
}

/// Whether a streamed file's flush (`fdatasync`) may wait for the next
/// marker, which flushes the whole file system: inside a sweep run's
/// scope always, inside a resumable one while little unwritten data is
/// about (as for a new file).
pub fn stream_flush_deferred() -> bool {
    let skip = deferring() && (!resumable() || little_dirty());
    if skip {
        SKIPPED.with(|s| s.set(true));
    }
    skip
}

/// Closes a scope: its depth, and the enclosing scope's skipped writes
/// (a scope nested on the same thread, such as a sweep run a waiting
/// worker picked up, must not clear the outer one's).
struct Depth {
    outer_skipped: bool,
}
impl Drop for Depth {
    fn drop(&mut self) {
        DEFERRED.with(|d| {
            let (n, kind) = d.get();
            d.set((n - 1, kind));
        });
        let outer = self.outer_skipped;
        SKIPPED.with(|s| s.set(s.get() || outer));
    }
}

fn scope<T>(anchor: &File, kind: Redo, f: impl FnOnce() -> T) -> T {
    if !(whole_flush_reliable(anchor) || RELIABLE_FOR_TESTS.with(|r| r.get())) {
        return f();
    }
    DEFERRED.with(|d| {
        let (n, outer) = d.get();
        d.set((n + 1, if n == 0 { kind } else { outer }));
    });
    let _depth = Depth {
        outer_skipped: SKIPPED.with(|s| s.replace(false)),
    };
    f()
}

// Counts of the flushes this thread made, for tests: (file fsyncs,
// folder fsyncs, whole-file-system flushes).
#[cfg(test)]
thread_local! {
    static COUNTS: Cell<(u32, u32, u32)> = const { Cell::new((0, 0, 0)) };
}

fn counted(kind: usize) {
    #[cfg(test)]
    COUNTS.with(|c| {
        let mut v = c.get();
        match kind {
            0 => v.0 += 1,
            1 => v.1 += 1,
            _ => v.2 += 1,
        }
        c.set(v);
    });
    let _ = kind;
}

fn sync_file(f: &File) -> std::io::Result<()> {
    counted(0);
    f.sync_all()
}

fn sync_dir(dir: &Path) -> std::io::Result<()> {
    counted(1);
    File::open(dir)?.sync_all()
}

/// Run `f` with this thread's flushes deferred, if one flush through
/// `anchor` can stand in for them ([`whole_flush_reliable`]). `anchor` must
/// be open before `f` writes anything and be on the file system `f` writes
/// to. Whatever `f` writes is renamed into place (atomic for readers) but
/// reaches the disk only with the next flush there: a crash before then may
/// lose it, so only output that is redone whole when its marker is missing
/// (a sweep run) belongs here.
pub fn deferred<T>(anchor: &File, f: impl FnOnce() -> T) -> T {
    scope(anchor, Redo::Whole, f)
}

/// [`deferred`] for a run that is resumed from its checkpoints (`sinter
/// run`): see the module's documentation for which writes still flush.
pub fn deferred_resumable<T>(anchor: &File, f: impl FnOnce() -> T) -> T {
    scope(anchor, Redo::FromCheckpoint, f)
}

/// Unwritten (dirty or in-flight) page-cache data below 32 MB, from
/// `/proc/meminfo`; false where that cannot be read.
pub fn little_dirty() -> bool {
    if let Some(forced) = DIRTY_FOR_TESTS.with(|d| d.get()) {
        return forced;
    }
    let Ok(text) = std::fs::read_to_string("/proc/meminfo") else {
        return false;
    };
    dirty_kb(&text).is_some_and(|kb| kb < 32 * 1024)
}

/// `Dirty` + `Writeback` of a `/proc/meminfo` text, in kB.
fn dirty_kb(meminfo: &str) -> Option<u64> {
    let field = |name: &str| {
        meminfo.lines().find_map(|l| {
            let rest = l.strip_prefix(name)?.strip_prefix(':')?;
            rest.trim().strip_suffix("kB")?.trim().parse::<u64>().ok()
        })
    };
    Some(field("Dirty")? + field("Writeback")?)
}

/// Whether one `syncfs` on the file system holding `anchor` makes earlier
/// writes durable and reports their errors: Linux ≥ 5.8, not FUSE (whose
/// servers need not implement it) or overlayfs (which may not pass on the
/// upper layer's errors).
#[cfg(target_os = "linux")]
pub fn whole_flush_reliable(anchor: &File) -> bool {
    use std::os::fd::AsRawFd;
    static KERNEL: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let recent = *KERNEL.get_or_init(|| {
        let release = std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default();
        kernel_at_least(&release, (5, 8))
    });
    const FUSE_SUPER_MAGIC: i64 = 0x6573_5546;
    const OVERLAYFS_SUPER_MAGIC: i64 = 0x794c_7630;
    // SAFETY: statfs is plain data, zero is a valid value of it, and the
    // descriptor is open for the call's duration.
    let mut st: libc::statfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::fstatfs(anchor.as_raw_fd(), &mut st) } != 0 {
        return false;
    }
    #[allow(clippy::unnecessary_cast)]
    let kind = st.f_type as i64;
    recent && kind != FUSE_SUPER_MAGIC && kind != OVERLAYFS_SUPER_MAGIC
}

#[cfg(not(target_os = "linux"))]
pub fn whole_flush_reliable(_: &File) -> bool {
    false
}

/// Whether a kernel release string (`6.18.44-fc`, `5.8.0`) is at least
/// `want`; an unreadable one is not.
#[cfg_attr(not(target_os = "linux"), allow(dead_code))]
fn kernel_at_least(release: &str, want: (u32, u32)) -> bool {
    let mut v = release.trim().split(['.', '-']);
    let mut num = || v.next().and_then(|x| x.parse::<u32>().ok());
    match (num(), num()) {
        (Some(major), Some(minor)) => (major, minor) >= want,
        _ => false,
    }
}

/// Flush the file system holding `anchor` (`syncfs`), reporting any
/// write-back error there since `anchor` was opened. Off Linux, a no-op:
/// nothing was deferred.
pub fn flush_through(anchor: &File) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        counted(2);
        // SAFETY: `anchor` is an open descriptor for the call's duration.
        if unsafe { libc::syncfs(anchor.as_raw_fd()) } != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = anchor;
    Ok(())
}

/// Write `path` atomically as the marker of what was written before it:
/// its bytes go to the temporary, the file system is flushed through
/// `anchor` (that temporary and every deferred write with it; only the
/// temporary when no write since the last marker skipped its flush), and
/// only then is it renamed. The new name itself reaches the disk with the next
/// flush. Outside [`deferred`] this is [`write`].
pub fn write_after_flush(path: &Path, bytes: &[u8], anchor: &File) -> Result<(), IoError> {
    marker(path, bytes, anchor, false)
}

/// A checkpoint: inside [`deferred_resumable`], a marker whose name is made
/// durable too (its folder flushed), so that a run resumes from the newest
/// one; inside [`deferred`] (a sweep run, redone whole) and outside, an
/// ordinary write.
/// Without an anchor nothing was deferred: an ordinary write.
pub fn write_checkpoint(path: &Path, bytes: &[u8], anchor: Option<&File>) -> Result<(), IoError> {
    match anchor {
        Some(a) if deferring() && resumable() => marker(path, bytes, a, true),
        _ => write(path, bytes),
    }
}

/// The last marker of a run that nothing would redo if a crash lost it (a
/// `sinter run`'s summary): [`write_after_flush`], then its folder flushed.
/// Without an anchor nothing was deferred: an ordinary write.
pub fn write_last(path: &Path, bytes: &[u8], anchor: Option<&File>) -> Result<(), IoError> {
    match anchor {
        Some(a) => marker(path, bytes, a, true),
        None => write(path, bytes),
    }
}

fn marker(path: &Path, bytes: &[u8], anchor: &File, name_too: bool) -> Result<(), IoError> {
    if !deferring() {
        return write(path, bytes);
    }
    let tmp = temp_name(path);
    let dir = path.parent().unwrap_or(Path::new("."));
    let result = std::fs::write(&tmp, bytes)
        .map_err(|e| IoError::new("writing", path, e))
        .and_then(|()| {
            if SKIPPED.with(|s| s.replace(false)) {
                flush_through(anchor).map_err(|e| {
                    // Still to flush: a retry's marker must flush again.
                    SKIPPED.with(|s| s.set(true));
                    IoError::new("flushing the run's files to disk before writing", path, e)
                })
            } else {
                File::open(&tmp)
                    .and_then(|f| sync_file(&f))
                    .map_err(|e| IoError::new("writing", path, e))
            }
        })
        .and_then(|()| std::fs::rename(&tmp, path).map_err(|e| IoError::new("writing", path, e)));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
        return result;
    }
    if name_too {
        sync_dir(dir).map_err(|e| IoError::new("flushing the folder of", path, e))?;
    }
    Ok(())
}

/// Write `bytes` to `path` atomically and durably (the file, and its
/// folder for a new name) inside a [`deferred_resumable`] scope too: for a file a rerun
/// or a resume reads to decide what the folder holds (the manifest). Inside
/// [`deferred`] (a sweep run, redone whole) it is deferred like any other.
pub fn write_durable(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    if deferring() && resumable() && !path.exists() {
        write_flushed(path, |w| w.write_all(bytes), Flush::File)?;
        sync_dir(path.parent().unwrap_or(Path::new(".")))
            .map_err(|e| IoError::new("flushing the folder of", path, e))
    } else {
        // A replacement in a resumable scope flushes the file (its name is
        // durable already); in a sweep run's it is deferred.
        write(path, bytes)
    }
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
    write_flushed(path, fill, flush_for(path))
}

fn write_flushed(
    path: &Path,
    fill: impl FnOnce(&mut std::io::BufWriter<&mut File>) -> std::io::Result<()>,
    flush: Flush,
) -> Result<(), IoError> {
    let tmp = temp_name(path);
    let result = (|| {
        let mut f = File::create(&tmp)?;
        {
            let mut w = std::io::BufWriter::with_capacity(1 << 16, &mut f);
            fill(&mut w).and_then(|()| w.flush())?;
        }
        if flush != Flush::Skip {
            sync_file(&f)?;
        }
        std::fs::rename(&tmp, path)
    })()
    .map_err(|e| IoError::new("writing", path, e));
    settle(path, &tmp, result, flush)
}

/// [`write`] for writers that need a file name rather than bytes (an
/// encoder that streams to a path and picks the format from its extension):
/// `fill` fills a temporary sibling whose name ends in `path`'s own name,
/// which is then fsynced (unless deferred) and renamed into place. The temporary name also
/// carries a per-process counter, so two threads writing the same file never
/// share one. On failure the temporary file is removed and `path` is left
/// as it was.
pub fn write_via_path<E: From<std::io::Error>>(
    path: &Path,
    fill: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".tmp-{}-{n}.{name}", std::process::id()));
    let flush = flush_for(path);
    let result = fill(&tmp).and_then(|()| {
        if flush != Flush::Skip {
            sync_file(&File::open(&tmp)?)?;
        }
        Ok(std::fs::rename(&tmp, path)?)
    });
    settle(path, &tmp, result, flush)
}

/// After a write to `tmp` renamed (or not) to `path`: remove the temporary
/// on failure; on success make the rename durable when `flush` says so.
fn settle<E>(path: &Path, tmp: &Path, result: Result<(), E>, flush: Flush) -> Result<(), E> {
    if result.is_err() {
        let _ = std::fs::remove_file(tmp);
        return result;
    }
    if flush == Flush::Full {
        let _ = sync_dir(path.parent().unwrap_or(Path::new(".")));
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

    fn anchor(dir: &Path) -> File {
        std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(dir.join(".lock"))
            .unwrap()
    }

    #[test]
    fn unwritten_data_is_read_from_meminfo() {
        let text = "MemFree:  100 kB\nDirty:            5120 kB\nWriteback:          12 kB\nWritebackTmp: 7 kB\n";
        assert_eq!(dirty_kb(text), Some(5132));
        assert_eq!(dirty_kb("Dirty: 5 kB\n"), None, "no Writeback line");
        assert_eq!(dirty_kb("Dirty: x kB\nWriteback: 0 kB\n"), None);
    }

    #[test]
    fn kernel_releases_are_read_as_major_minor() {
        assert!(kernel_at_least("6.18.44-fc-v4990\n", (5, 8)));
        assert!(kernel_at_least("5.8.0", (5, 8)));
        assert!(kernel_at_least("5.10", (5, 8)));
        assert!(!kernel_at_least("5.4.0-150-generic", (5, 8)));
        assert!(!kernel_at_least("4.19.0-foo", (5, 8)));
        assert!(!kernel_at_least("", (5, 8)));
        assert!(!kernel_at_least("garbled", (5, 8)));
    }

    #[test]
    fn deferral_is_scoped_to_its_thread_and_nests() {
        let d = scratch("scope");
        let a = anchor(&d);
        let on = whole_flush_reliable(&a);
        assert!(!deferring());
        deferred(&a, || {
            assert_eq!(deferring(), on);
            // Another thread (a rayon worker running someone else's job)
            // keeps flushing its own writes.
            assert!(!std::thread::spawn(deferring).join().unwrap());
            deferred(&a, || assert_eq!(deferring(), on));
            assert_eq!(deferring(), on, "the inner scope's end keeps the outer");
        });
        assert!(!deferring());
        // A panic inside the scope still closes it.
        let _ = std::panic::catch_unwind(|| deferred(&a, || panic!("inside")));
        assert!(!deferring());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn deferred_writes_and_the_marker_land_whole_with_no_temporary_left() {
        let d = scratch("deferred");
        let a = anchor(&d);
        deferred(&a, || {
            write(&d.join("particles.csv"), b"x,y\n1,2\n").unwrap();
            write(&d.join("particles.csv"), b"x,y\n3,4\n").unwrap();
            write_after_flush(&d.join("summary.json"), b"{}", &a).unwrap();
        });
        assert_eq!(
            std::fs::read(d.join("particles.csv")).unwrap(),
            b"x,y\n3,4\n"
        );
        assert_eq!(std::fs::read(d.join("summary.json")).unwrap(), b"{}");
        assert_eq!(names(&d), [".lock", "particles.csv", "summary.json"]);
        // Outside a scope the marker is an ordinary atomic write.
        write_after_flush(&d.join("summary.json"), b"{\"a\":1}", &a).unwrap();
        assert_eq!(std::fs::read(d.join("summary.json")).unwrap(), b"{\"a\":1}");
        flush_through(&a).unwrap();
        std::fs::remove_dir_all(&d).unwrap();
    }

    /// The flushes `f` makes on this thread: (file fsyncs, folder fsyncs, syncfs).
    fn flushes(f: impl FnOnce()) -> (u32, u32, u32) {
        COUNTS.with(|c| c.set((0, 0, 0)));
        f();
        COUNTS.with(|c| c.get())
    }

    #[test]
    fn a_resumable_scope_defers_only_new_files_and_only_while_little_is_unwritten() {
        let d = scratch("resumable");
        let a = anchor(&d);
        // On any file system (overlayfs in a container included).
        RELIABLE_FOR_TESTS.with(|r| r.set(true));
        let (old, new) = (d.join("snapshots.csv"), d.join("particles-000001.csv"));
        assert_eq!(
            flushes(|| write(&old, b"a\n").unwrap()),
            (1, 1, 0),
            "outside any scope"
        );
        deferred_resumable(&a, || {
            DIRTY_FOR_TESTS.with(|t| t.set(Some(true)));
            let n = flushes(|| write(&old, b"b\n").unwrap());
            assert_eq!(n, (1, 0, 0), "a replacement flushes itself, not its folder");
            assert!(!SKIPPED.with(|s| s.get()));
            assert_eq!(flushes(|| write(&new, b"x\n").unwrap()), (0, 0, 0));
            assert!(SKIPPED.with(|s| s.get()));
            // The checkpoint flushes what was skipped, then names itself durably.
            let n =
                flushes(|| write_checkpoint(&d.join("checkpoint.bin"), b"c", Some(&a)).unwrap());
            assert_eq!(n, (0, 1, 1));
            // With nothing skipped since, the next flushes only its own bytes.
            let n =
                flushes(|| write_checkpoint(&d.join("checkpoint.bin"), b"c2", Some(&a)).unwrap());
            assert_eq!(n, (1, 1, 0));
            // A new manifest is flushed with its folder, a replaced one alone.
            let m = d.join("manifest.json");
            assert_eq!(flushes(|| write_durable(&m, b"{}").unwrap()), (1, 1, 0));
            assert_eq!(flushes(|| write_durable(&m, b"{ }").unwrap()), (1, 0, 0));
            // Much unwritten data: no deferral, for files and streams alike.
            DIRTY_FOR_TESTS.with(|t| t.set(Some(false)));
            assert_eq!(
                flushes(|| write(&d.join("new.csv"), b"n\n").unwrap()),
                (1, 1, 0)
            );
            assert!(!stream_flush_deferred());
            DIRTY_FOR_TESTS.with(|t| t.set(Some(true)));
            assert!(
                stream_flush_deferred(),
                "a stream's rows wait for the marker"
            );
            // A scope nested on this thread neither clears nor loses the outer's skips.
            deferred(&a, || {
                assert!(!SKIPPED.with(|s| s.get()));
                write_after_flush(&d.join("inner.json"), b"{}", &a).unwrap();
            });
            assert!(
                SKIPPED.with(|s| s.get()),
                "the stream's skip survives the inner scope"
            );
            let n = flushes(|| write_last(&d.join("summary.json"), b"{}", Some(&a)).unwrap());
            assert_eq!(n, (0, 1, 1));
            DIRTY_FOR_TESTS.with(|t| t.set(None));
        });
        deferred(&a, || {
            let n = flushes(|| write(&old, b"c\n").unwrap());
            assert_eq!(n, (0, 0, 0), "a sweep run defers even a replacement");
            // Its checkpoints are plain (deferred) writes, not markers.
            let n =
                flushes(|| write_checkpoint(&d.join("checkpoint.bin"), b"d", Some(&a)).unwrap());
            assert_eq!(n, (0, 0, 0));
            let n = flushes(|| write_after_flush(&d.join("summary.json"), b"{}", &a).unwrap());
            assert_eq!(n, (0, 0, 1));
        });
        RELIABLE_FOR_TESTS.with(|r| r.set(false));
        assert_eq!(std::fs::read(d.join("checkpoint.bin")).unwrap(), b"d");
        assert_eq!(
            names(&d),
            [
                ".lock",
                "checkpoint.bin",
                "inner.json",
                "manifest.json",
                "new.csv",
                "particles-000001.csv",
                "snapshots.csv",
                "summary.json"
            ]
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_marker_that_cannot_be_written_leaves_nothing_behind() {
        let d = scratch("marker-fail");
        let a = anchor(&d);
        std::fs::create_dir(d.join("summary.json")).unwrap();
        let e = deferred(&a, || write_after_flush(&d.join("summary.json"), b"{}", &a)).unwrap_err();
        assert!(e.to_string().contains("summary.json"), "{e}");
        assert_eq!(
            names(&d),
            [".lock", "summary.json"],
            "the temporary is removed"
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn replaces_whole_or_not_at_all() {
        let dir = std::env::temp_dir().join(format!("sinter-atomic-with-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("fig.v2.png");
        write_via_path(&path, |tmp: &Path| {
            // The encoder sees the real name's ending.
            assert!(tmp.to_string_lossy().ends_with("fig.v2.png"), "{tmp:?}");
            std::fs::write(tmp, b"first")
        })
        .unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"first");
        let err = write_via_path(&path, |tmp: &Path| {
            std::fs::write(tmp, b"half")?;
            Err(std::io::Error::other("encoder failed"))
        })
        .unwrap_err();
        assert_eq!(err.to_string(), "encoder failed");
        assert_eq!(std::fs::read(&path).unwrap(), b"first", "old file kept");
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(
            names,
            vec![std::ffi::OsString::from("fig.v2.png")],
            "no temporary left"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
