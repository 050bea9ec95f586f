//! Whole-file writes that a crash cannot leave half done: a temporary file
//! in the same directory, fsynced, renamed over the target, the directory
//! fsynced. The temporary is removed if anything fails, and every error
//! names the file that was being written.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::io::paths::IoError;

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
        f.sync_all().map_err(|e| IoError::new("writing", path, e))?;
        std::fs::rename(&tmp, path).map_err(|e| IoError::new("writing", path, e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
        return result;
    }
    if let Ok(d) = File::open(path.parent().unwrap_or(Path::new("."))) {
        let _ = d.sync_all();
    }
    Ok(())
}
