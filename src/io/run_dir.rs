//! A run's output directory: who may write it, and which files are whose.
//!
//! - **Lock.** A run holds an OS advisory lock on `DIR/.sinter.lock` for as
//!   long as it writes there, so a second `sinter run` or `resume` into the
//!   same directory is refused instead of interleaving rows with the first.
//!   The kernel drops the lock when the process dies, however it dies, so a
//!   killed run never leaves a stale lock behind.
//! - **Manifest.** `DIR/manifest.json` names the run (a random id, the scene's
//!   absolute path and hash) and the files it wrote with their lengths. It is
//!   rewritten at the start, at every checkpoint and at the end.
//! - **Reuse.** A new run of the *same scene file* into a directory cleans
//!   the files the previous run's manifest lists, then starts; a directory
//!   whose manifest belongs to another scene is refused (exit 2), because
//!   mixing two scenes' files is never what was meant. Files no manifest
//!   lists are left alone.
//! - **Resume.** The checkpoint must belong to the run whose manifest is in
//!   the directory (same id), and every streamed file must still begin with
//!   exactly the bytes the checkpoint saw (a SHA-256 of each prefix): a stale
//!   or foreign checkpoint is refused before anything is touched.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::io::paths::IoError;

pub const MANIFEST: &str = "manifest.json";
pub const LOCK: &str = ".sinter.lock";
/// Format of `manifest.json`.
pub const MANIFEST_FORMAT: u32 = 1;

/// Names the run directory machinery keeps for itself.
pub fn is_own_file(name: &str) -> bool {
    name == MANIFEST || name == LOCK
}

/// Which run a directory holds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SceneId {
    /// Absolute (canonical) path of the scene file.
    pub scene: PathBuf,
    /// SHA-256 of the scene text the run used (after `--set`).
    pub scene_sha256: String,
}

impl SceneId {
    pub fn of(src: &crate::scene::SceneSource) -> SceneId {
        SceneId {
            scene: crate::io::paths::absolute(&src.path),
            scene_sha256: crate::io::summary::content_hash(&src.text),
        }
    }
}

/// `manifest.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    pub format: u32,
    pub run_id: String,
    #[serde(flatten)]
    pub scene: SceneId,
    /// "running", "checkpoint" (at step `step`), or the run's final status.
    pub state: String,
    pub step: u64,
    /// Every file the run wrote (relative to the directory) and its length in bytes.
    pub files: BTreeMap<String, u64>,
}

impl Manifest {
    pub fn read(dir: &Path) -> Result<Option<Manifest>, RunDirError> {
        let path = dir.join(MANIFEST);
        if !path.exists() {
            return Ok(None);
        }
        let bytes = crate::io::paths::read_regular(&path, 64 << 20).map_err(|e| {
            RunDirError::BadManifest {
                path: path.clone(),
                why: e.to_string(),
            }
        })?;
        serde_json::from_slice(&bytes)
            .map(Some)
            .map_err(|e| RunDirError::BadManifest {
                path,
                why: e.to_string(),
            })
    }
    pub fn write(&self, dir: &Path) -> Result<(), IoError> {
        let text = serde_json::to_string_pretty(self).expect("a manifest serialises");
        // A rerun or a resume reads it to decide what the folder holds.
        crate::io::atomic::write_durable(&dir.join(MANIFEST), text.as_bytes())
    }
}

/// A fresh run id: unique per run start, so a checkpoint can be matched to
/// the directory it came from.
pub fn new_run_id(scene: &SceneId, dir: &Path) -> String {
    let mut h = Sha256::new();
    h.update(scene.scene_sha256.as_bytes());
    h.update(dir.as_os_str().as_encoded_bytes());
    h.update(std::process::id().to_le_bytes());
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    h.update(now.as_nanos().to_le_bytes());
    h.finalize()[..8]
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    #[error(
        "{}: another sinter process is writing to this directory (it holds {LOCK}); wait for it to finish or use another --out",
        dir.display()
    )]
    Busy { dir: PathBuf },
    #[error(
        "{}: holds the outputs of another scene ({}, see {MANIFEST}); use another --out, or delete the directory to reuse it",
        dir.display(), other.display()
    )]
    Foreign { dir: PathBuf, other: PathBuf },
    #[error("{}: cannot be read as a run manifest ({why}); delete it or use another --out", path.display())]
    BadManifest { path: PathBuf, why: String },
    #[error("{0}")]
    Mismatch(String),
    #[error("{0}")]
    Io(#[from] IoError),
}

impl RunDirError {
    /// 2 for a directory that must not be used, 4 for one that cannot be.
    pub fn exit_code(&self) -> u8 {
        match self {
            RunDirError::Io(_) => 4,
            _ => 2,
        }
    }
}

/// A locked run directory; the lock is released when this is dropped.
#[derive(Debug)]
pub struct RunDir {
    pub path: PathBuf,
    _lock: File,
}

fn lock(dir: &Path) -> Result<Option<File>, IoError> {
    let path = dir.join(LOCK);
    let f = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| IoError::new("creating", &path, e))?;
    match f.try_lock() {
        Ok(()) => Ok(Some(f)),
        Err(std::fs::TryLockError::WouldBlock) => Ok(None),
        Err(std::fs::TryLockError::Error(e)) => Err(IoError::new("locking", &path, e)),
    }
}

fn create(dir: &Path) -> Result<(), IoError> {
    std::fs::create_dir_all(dir).map_err(|e| IoError::new("creating", dir, e))
}

/// Remove `name` under `dir` if it is a regular file (a directory where a
/// file was is left for the write to report).
fn remove_listed(dir: &Path, name: &str) -> Result<(), IoError> {
    let p = dir.join(name);
    match std::fs::symlink_metadata(&p) {
        Ok(m) if m.is_file() => {
            std::fs::remove_file(&p).map_err(|e| IoError::new("removing", &p, e))
        }
        _ => Ok(()),
    }
}

impl RunDir {
    /// Claim `dir` for a new run of `scene`: create it, lock it, and clean
    /// what an earlier run of the same scene left (per its manifest).
    pub fn fresh(dir: &Path, scene: &SceneId) -> Result<RunDir, RunDirError> {
        create(dir)?;
        let Some(lock) = lock(dir)? else {
            return Err(RunDirError::Busy {
                dir: dir.to_path_buf(),
            });
        };
        if let Some(old) = Manifest::read(dir)? {
            if old.scene.scene != scene.scene {
                return Err(RunDirError::Foreign {
                    dir: dir.to_path_buf(),
                    other: old.scene.scene,
                });
            }
            for name in old.files.keys() {
                remove_listed(dir, name)?;
            }
            remove_listed(dir, MANIFEST)?;
            // An emptied `vtk/` folder goes too; one holding anything else stays.
            let _ = std::fs::remove_dir(dir.join(crate::io::vtk_output::VTK_DIR));
        }
        Ok(RunDir {
            path: dir.to_path_buf(),
            _lock: lock,
        })
    }

    /// Lock `dir` to resume run `run_id` there; its manifest must be that run's.
    pub fn resume(dir: &Path, run_id: &str, checkpoint: &Path) -> Result<RunDir, RunDirError> {
        if !dir.is_dir() {
            return Err(RunDirError::Mismatch(format!(
                "{}: no such directory; resume in the directory of the run that wrote {}",
                dir.display(),
                checkpoint.display()
            )));
        }
        let Some(lock) = lock(dir)? else {
            return Err(RunDirError::Busy {
                dir: dir.to_path_buf(),
            });
        };
        match Manifest::read(dir)? {
            None => Err(RunDirError::Mismatch(format!(
                "{}: holds no {MANIFEST}, so it is not the directory of the run that wrote {}; resume there (--out DIR)",
                dir.display(),
                checkpoint.display()
            ))),
            Some(m) if m.run_id != run_id => Err(RunDirError::Mismatch(format!(
                "{} belongs to run {run_id}, but {} holds run {} (scene {}); resuming would mix two runs' files. Resume in the checkpoint's own run directory",
                checkpoint.display(),
                dir.display(),
                m.run_id,
                m.scene.scene.display()
            ))),
            Some(_) => Ok(RunDir {
                path: dir.to_path_buf(),
                _lock: lock,
            }),
        }
    }

    /// Create and lock a sweep run's folder. None: another process holds it.
    pub fn claim(dir: &Path) -> Result<Option<RunDir>, IoError> {
        create(dir)?;
        Ok(lock(dir)?.map(|lock| RunDir {
            path: dir.to_path_buf(),
            _lock: lock,
        }))
    }

    /// The lock file, open since the claim: what a sweep run flushes its
    /// deferred writes through (`crate::io::atomic::deferred`).
    pub fn anchor(&self) -> &File {
        &self._lock
    }

    /// Empty the (locked) folder but for its lock: everything in a sweep
    /// run's folder is the sweep's, and one without a finished summary is redone.
    pub fn clear(&self) -> Result<(), IoError> {
        let dir = &self.path;
        let entries = std::fs::read_dir(dir).map_err(|e| IoError::new("reading", dir, e))?;
        for e in entries.flatten() {
            if e.file_name() == LOCK {
                continue;
            }
            let p = e.path();
            let r = if e.file_type().is_ok_and(|t| t.is_dir()) {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
            match r {
                // Gone already: another process's write probe, removed by its owner.
                Err(err) if err.kind() == std::io::ErrorKind::NotFound => {}
                r => r.map_err(|err| IoError::new("removing", &p, err))?,
            }
        }
        Ok(())
    }

    /// Add files written after the run (the analysis) to the manifest.
    /// `coming`: files about to be written, with their lengths.
    pub fn record(
        &self,
        names: &[&str],
        coming: &[(&str, u64)],
        state: &str,
    ) -> Result<(), IoError> {
        let Ok(Some(mut m)) = Manifest::read(&self.path) else {
            return Ok(());
        };
        for n in names {
            if let Ok(meta) = std::fs::metadata(self.path.join(n)) {
                m.files.insert((*n).to_string(), meta.len());
            }
        }
        for (n, len) in coming {
            m.files.insert((*n).to_string(), *len);
        }
        m.state = state.to_string();
        m.write(&self.path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(p: &str) -> SceneId {
        SceneId {
            scene: PathBuf::from(p),
            scene_sha256: "0".into(),
        }
    }

    #[test]
    fn a_locked_directory_is_refused_and_freed_on_drop() {
        let d = std::env::temp_dir().join(format!("sinter-rundir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        let a = RunDir::fresh(&d, &scene("/s.ron")).unwrap();
        assert!(matches!(
            RunDir::fresh(&d, &scene("/s.ron")),
            Err(RunDirError::Busy { .. })
        ));
        drop(a);
        let m = Manifest {
            format: MANIFEST_FORMAT,
            run_id: "r1".into(),
            scene: scene("/s.ron"),
            state: "completed".into(),
            step: 1,
            files: [("particles-000007.csv".to_string(), 3)].into(),
        };
        m.write(&d).unwrap();
        std::fs::write(d.join("particles-000007.csv"), "abc").unwrap();
        std::fs::write(d.join("notes.txt"), "mine").unwrap();
        let e = RunDir::fresh(&d, &scene("/other.ron")).unwrap_err();
        assert!(matches!(e, RunDirError::Foreign { .. }), "{e}");
        assert_eq!(e.exit_code(), 2);
        let _b = RunDir::fresh(&d, &scene("/s.ron")).unwrap();
        assert!(!d.join("particles-000007.csv").exists());
        assert!(d.join("notes.txt").exists(), "files of no run stay");
        let _ = std::fs::remove_dir_all(&d);
    }
}
