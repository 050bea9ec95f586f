//! Paths a run reads and writes: I/O errors that name their file, one way to
//! open an input that refuses anything but a regular file, output names that
//! stay inside the run directory, and an up-front writability check.

use std::fs::File;
use std::io::Read;
use std::path::{Component, Path, PathBuf};

/// An I/O failure at a named path. Where a signature must stay
/// `std::io::Result`, it travels inside a `std::io::Error` (same kind; see
/// [`IoError::into_io`]), so the path reaches the message either way.
#[derive(Debug, thiserror::Error)]
#[error("{what} {}: {}", path.display(), describe(source))]
pub struct IoError {
    /// What was being done: "reading", "writing", "creating", …
    pub what: &'static str,
    pub path: PathBuf,
    #[source]
    pub source: std::io::Error,
}

impl IoError {
    pub fn new(what: &'static str, path: &Path, source: std::io::Error) -> IoError {
        IoError {
            what,
            path: path.to_path_buf(),
            source,
        }
    }
    /// As a `std::io::Error` of the same kind whose message names the path.
    pub fn into_io(self) -> std::io::Error {
        std::io::Error::new(self.source.kind(), self)
    }
}

/// A closure for `map_err`: wrap an io error with what was done to `path`.
pub fn at<'a>(
    what: &'static str,
    path: &'a Path,
) -> impl Fn(std::io::Error) -> std::io::Error + 'a {
    move |e| {
        // Already located (a nested helper named the file): keep that.
        if e.get_ref().is_some_and(|r| r.is::<IoError>()) {
            return e;
        }
        IoError::new(what, path, e).into_io()
    }
}

/// The OS message, with the likely cause for the errors users hit.
pub fn describe(e: &std::io::Error) -> String {
    let hint = match e.raw_os_error() {
        Some(libc::EFBIG) => {
            " — the file reached the size limit for this process (`ulimit -f`); raise it or write less (larger output intervals)"
        }
        Some(libc::ENOSPC) => " — the disk is full",
        Some(libc::EROFS) => " — the file system is mounted read-only",
        Some(libc::EACCES) | Some(libc::EPERM) => " — check the permissions",
        _ => "",
    };
    format!("{e}{hint}")
}

/// What a path is, for "expected a regular file" messages.
fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a named pipe (FIFO)"
    } else if t.is_socket() {
        "a socket"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else {
        "not a regular file"
    }
}

/// Why an input cannot be read: missing, not a regular file, unreadable.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error("file not found")]
    NotFound,
    #[error("is {0}; expected a regular file")]
    NotRegular(&'static str),
    #[error("is larger than {} MiB, the limit for this kind of file", .0 >> 20)]
    TooBig(u64),
    #[error("cannot read: {}", describe(.0))]
    Io(#[from] std::io::Error),
}

/// Open an input file, refusing anything that is not a regular file.
///
/// The check is on the opened descriptor (no window between a check and the
/// open), and the open itself is non-blocking: opening a FIFO for reading
/// otherwise waits for a writer forever, and no signal handler that only sets
/// a flag can end that wait.
pub fn open_regular(path: &Path) -> Result<File, InputError> {
    use std::os::unix::fs::OpenOptionsExt;
    let f = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => InputError::NotFound,
            _ => InputError::Io(e),
        })?;
    let meta = f.metadata()?;
    if !meta.is_file() {
        return Err(InputError::NotRegular(kind_of(&meta)));
    }
    Ok(f)
}

/// The whole content of a regular file of at most `max` bytes.
pub fn read_regular(path: &Path, max: u64) -> Result<Vec<u8>, InputError> {
    let f = open_regular(path)?;
    if f.metadata()?.len() > max {
        return Err(InputError::TooBig(max));
    }
    let mut bytes = Vec::new();
    f.take(max + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(InputError::TooBig(max));
    }
    Ok(bytes)
}

/// Why an output name in a scene is not acceptable.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum NameError {
    #[error("must not be empty")]
    Empty,
    #[error("must be a path relative to the run's output directory, not an absolute path")]
    Absolute,
    #[error("must stay inside the run's output directory (no `..`)")]
    Escapes,
    #[error(
        "would overwrite `{0}`, which the run writes itself; choose another name (e.g. \"target.body.ron\")"
    )]
    Reserved(String),
}

/// Files and folders a run writes itself; a scene's output name must not be one.
pub fn reserved(name: &str) -> bool {
    const FIXED: [&str; 14] = [
        "particles.csv",
        "bonds.csv",
        "fragments.csv",
        "energy.csv",
        "walls.csv",
        "bonds_broken.csv",
        "snapshots.csv",
        "summary.json",
        "analysis.json",
        "checkpoint.bin",
        "cumulative.png",
        "cumulative.svg",
        "particles.pvd",
        "walls.pvd",
    ];
    let numbered = |stem: &str, ext: &str| {
        name.strip_prefix(stem)
            .and_then(|r| r.strip_suffix(ext))
            .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
    };
    FIXED.contains(&name)
        || name == "vtk"
        || name.starts_with("vtk/")
        || name.starts_with('.')
        || crate::io::run_dir::is_own_file(name)
        || numbered("particles-", ".csv")
        || numbered("bonds-", ".csv")
        || numbered("fragments-", ".csv")
}

/// Check an output file name from a scene: relative, inside the run
/// directory, and not one of the run's own files. Returns it normalised
/// (`./a/b` → `a/b`).
pub fn output_name(name: &str) -> Result<String, NameError> {
    if name.trim().is_empty() {
        return Err(NameError::Empty);
    }
    let p = Path::new(name);
    let mut parts = Vec::new();
    for c in p.components() {
        match c {
            Component::Normal(s) => parts.push(s.to_string_lossy().into_owned()),
            Component::CurDir => {}
            Component::ParentDir => return Err(NameError::Escapes),
            Component::RootDir | Component::Prefix(_) => return Err(NameError::Absolute),
        }
    }
    if parts.is_empty() {
        return Err(NameError::Empty);
    }
    let norm = parts.join("/");
    if reserved(&norm) || parts.iter().any(|s| s.starts_with('.')) {
        return Err(NameError::Reserved(norm));
    }
    Ok(norm)
}

/// The name [`check_writable`]'s probe file starts with: it exists for a
/// moment in the folder another process may be inspecting.
pub const WRITE_PROBE: &str = ".sinter-write-test.";

/// Whether `name` is some process's [`check_writable`] probe, gone a moment
/// later: a folder holding one is not thereby non-empty (two sweep shards
/// started at once each probe the `--out` the other is setting up).
pub fn is_write_probe(name: &std::ffi::OsStr) -> bool {
    name.to_str().is_some_and(|n| n.starts_with(WRITE_PROBE))
}

/// Fail early, naming the directory, when `dir` (or the first existing
/// folder above it, which the run would create it in) cannot be written.
pub fn check_writable(dir: &Path) -> Result<(), IoError> {
    let mut probe_in = dir;
    while !probe_in.exists() {
        match probe_in.parent() {
            Some(p) if !p.as_os_str().is_empty() => probe_in = p,
            _ => {
                probe_in = Path::new(".");
                break;
            }
        }
    }
    let probe = probe_in.join(format!("{WRITE_PROBE}{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(IoError::new(
            "cannot write into the output directory",
            probe_in,
            e,
        )),
    }
}

/// `path` made absolute without touching the file system beyond the
/// current directory (canonical when it exists, so symlinks resolve).
pub fn absolute(path: &Path) -> PathBuf {
    std::fs::canonicalize(path)
        .or_else(|_| std::path::absolute(path))
        .unwrap_or_else(|_| path.to_path_buf())
}

/// A path given inside a scene (or sweep, or recipe), which is relative to
/// that file's folder rather than to the current directory.
pub fn scene_relative(scene: &Path, file: &str) -> PathBuf {
    scene.parent().unwrap_or(Path::new(".")).join(file)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_names_stay_inside_and_do_not_clobber() {
        assert_eq!(output_name("target.body.ron"), Ok("target.body.ron".into()));
        assert_eq!(output_name("./out/t.ron"), Ok("out/t.ron".into()));
        assert_eq!(output_name("../../x"), Err(NameError::Escapes));
        assert_eq!(output_name("a/../../x"), Err(NameError::Escapes));
        assert_eq!(output_name("/tmp/x"), Err(NameError::Absolute));
        assert_eq!(output_name(""), Err(NameError::Empty));
        for own in [
            "particles.csv",
            "summary.json",
            "particles-000003.csv",
            "vtk/particles_000001.vtp",
            ".hidden",
            "checkpoint.bin",
        ] {
            assert!(
                matches!(output_name(own), Err(NameError::Reserved(_))),
                "{own}"
            );
        }
        assert!(output_name("particles-final.csv").is_ok());
    }

    #[test]
    fn special_files_are_refused_without_blocking() {
        let dir = std::env::temp_dir().join(format!("sinter-paths-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("pipe");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        let made = unsafe { libc::mkfifo(c.as_ptr(), 0o600) } == 0;
        if made {
            assert!(matches!(
                open_regular(&fifo),
                Err(InputError::NotRegular("a named pipe (FIFO)"))
            ));
        }
        assert!(matches!(
            open_regular(&dir),
            Err(InputError::NotRegular("a directory"))
        ));
        assert!(matches!(
            open_regular(&dir.join("none")),
            Err(InputError::NotFound)
        ));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
