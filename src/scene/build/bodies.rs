//! Body files: loading with includes, checking particles and bonds, and the
//! memory check every particle count passes through.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::super::body_file::BodyFile;
use super::super::memory;
use super::{BYTES_PER_PARTICLE, Locator};
use crate::engine::error::{SceneError, SceneIssue};

/// Refuse a particle count that cannot fit, before allocating anything.
pub(super) fn check_memory(count: u64, loc: &Locator, path: &str) -> Result<(), SceneError> {
    let need = count as u128 * BYTES_PER_PARTICLE as u128;
    let r = memory::fits(
        need,
        &format!("{count} particles ({BYTES_PER_PARTICLE} bytes per particle with its pairs)"),
    )
    .map_err(|e| e.to_string())
    .and_then(|()| {
        if count > (u32::MAX as u64) / 2 {
            Err(format!(
                "{count} particles are more than sinter indexes ({})",
                u32::MAX / 2
            ))
        } else {
            Ok(())
        }
    });
    r.map_err(|m| SceneError::single(loc.issue(path, m)))
}

/// What `sinter check` says about a body file.
#[derive(Debug, Clone, Copy)]
pub struct BodySummary {
    pub particles: usize,
    pub bonds: usize,
    pub intact: usize,
    /// The file and its includes.
    pub files: usize,
}

/// Load a body file with its includes and check every particle and bond
/// (materials are the loading scene's business and are not checked).
pub fn check_body_file(path: &Path) -> Result<BodySummary, SceneError> {
    let mut files = Vec::new();
    load_body_file(path, &mut Vec::new(), &mut files)?;
    let mut issues = Vec::new();
    let mut sum = BodySummary {
        particles: 0,
        bonds: 0,
        intact: 0,
        files: files.len(),
    };
    for (bf, bpath) in &files {
        let bloc = Locator::for_text(bpath, &super::super::read_text(bpath).unwrap_or_default());
        if bf.particles.is_empty() && bf.include.is_empty() {
            issues.push(bloc.issue("particles", "an empty body: no particles"));
        }
        issues.extend(body_issues(bf, &bloc));
        sum.particles += bf.particles.len();
        sum.bonds += bf.bonds.len();
        sum.intact += bf.bonds.iter().filter(|b| b.intact).count();
    }
    if issues.is_empty() {
        Ok(sum)
    } else {
        Err(SceneError { issues })
    }
}

/// Problems with a body file's particles and bonds: duplicate ids,
/// non-positive or non-finite sizes, bonds that do not join two of its particles.
pub(super) fn body_issues(bf: &BodyFile, bloc: &Locator) -> Vec<SceneIssue> {
    use crate::io::num::Num;
    let mut issues = Vec::new();
    let mut seen = BTreeMap::new();
    for (k, q) in bf.particles.iter().enumerate() {
        let qp = format!("particles[{k}]");
        if seen.insert(q.id, k).is_some() {
            issues.push(bloc.issue(
                &format!("{qp}.id"),
                format!("particle id {} appears twice", q.id),
            ));
        }
        if !(q.radius.is_finite() && q.radius > 0.0) {
            issues.push(bloc.issue(
                &format!("{qp}.radius"),
                format!("must be > 0 m, got {}", Num(q.radius)),
            ));
        }
        if !q.position.is_finite() || !q.velocity.is_finite() || !q.angular_velocity.is_finite() {
            issues.push(bloc.issue(
                &qp,
                "position, velocity and angular_velocity must be finite",
            ));
        }
        if let Some(m) = q.mass
            && !(m.is_finite() && m > 0.0)
        {
            issues.push(bloc.issue(
                &format!("{qp}.mass"),
                format!("must be > 0 kg, got {}", Num(m)),
            ));
        }
    }
    for (k, bb) in bf.bonds.iter().enumerate() {
        let qp = format!("bonds[{k}]");
        if !seen.contains_key(&bb.a) || !seen.contains_key(&bb.b) || bb.a == bb.b {
            issues.push(bloc.issue(
                &qp,
                format!(
                    "bond ({}, {}) must join two different particles of this file",
                    bb.a, bb.b
                ),
            ));
            continue;
        }
        let ok = [bb.z, bb.rho0, bb.youngs, bb.area]
            .iter()
            .all(|v| v.is_finite() && *v > 0.0)
            && bb.damping.is_finite()
            && bb.damping >= 0.0;
        if !ok {
            issues.push(bloc.issue(
                &qp,
                "z, rho0, youngs, area must be > 0 and damping ≥ 0 (all finite)",
            ));
        }
    }
    issues
}

/// Load a body file and its includes (depth-first, cycle-checked).
pub(super) fn load_body_file(
    path: &Path,
    stack: &mut Vec<PathBuf>,
    out: &mut Vec<(BodyFile, PathBuf)>,
) -> Result<(), SceneError> {
    let mut seen = Vec::new();
    let mut total = 0u64;
    load_body_tree(path, stack, &mut seen, &mut total, out)
}

/// Body files of at most this many bytes are kept parsed for the life of
/// the process. A sweep loads the same body file for each of its runs
/// twice (once to check every run before any starts, once to run it), and
/// parsing it was over half the cost of loading the paper's impact scene:
/// 30 ms of a 130 ms run. Larger files (explicit states of 10⁵ spheres) are
/// parsed each time, so the cache never holds a large state's memory.
const CACHED_BODY_BYTES: usize = 1 << 20;

/// `text` (the file at `canon`) parsed as a body file; a small file whose
/// text is the same as when it was last parsed is not parsed again.
fn parse_cached(path: &Path, canon: &Path, text: &str) -> Result<BodyFile, SceneError> {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    type Cache = Mutex<HashMap<PathBuf, (String, BodyFile)>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    if text.len() > CACHED_BODY_BYTES {
        return super::super::parse(path, text);
    }
    let cache = CACHE.get_or_init(Default::default);
    // A poisoned lock only means another run panicked mid-insert; the map
    // still holds whole entries.
    let hit = |c: &HashMap<PathBuf, (String, BodyFile)>| {
        c.get(canon)
            .filter(|(t, _)| *t == text)
            .map(|(_, b)| b.clone())
    };
    if let Some(b) = hit(&cache.lock().unwrap_or_else(|e| e.into_inner())) {
        return Ok(b);
    }
    // Parsed outside the lock, so threads loading different files do not wait.
    let body: BodyFile = super::super::parse(path, text)?;
    cache
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .insert(canon.to_path_buf(), (text.to_string(), body.clone()));
    Ok(body)
}

/// The include tree of a body file: each file at most once (so an include
/// "bomb" of repeated files cannot multiply), cycles named, and the
/// particle total checked against memory as it grows.
fn load_body_tree(
    path: &Path,
    stack: &mut Vec<PathBuf>,
    seen: &mut Vec<PathBuf>,
    total: &mut u64,
    out: &mut Vec<(BodyFile, PathBuf)>,
) -> Result<(), SceneError> {
    let canon = std::fs::canonicalize(path).map_err(|e| {
        SceneError::plain(
            path,
            if e.kind() == std::io::ErrorKind::NotFound {
                "body file not found".to_string()
            } else {
                format!("cannot open body file: {e}")
            },
        )
    })?;
    if stack.contains(&canon) {
        let chain = stack
            .iter()
            .chain(std::iter::once(&canon))
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(" → ");
        return Err(SceneError::plain(
            path,
            format!("body files include each other in a cycle: {chain}"),
        ));
    }
    if stack.len() >= 16 {
        return Err(SceneError::plain(path, "body files nest more than 16 deep"));
    }
    if seen.contains(&canon) {
        return Err(SceneError::plain(
            path,
            "this body file is included more than once in the same body; include each file once (use a body `offset` in the scene to place copies)",
        ));
    }
    seen.push(canon.clone());
    let text = super::super::read_text(path)?;
    let body = parse_cached(path, &canon, &text)?;
    *total += body.particles.len() as u64;
    let loc = Locator::for_text(path, &text);
    check_memory(*total, &loc, "particles")?;
    stack.push(canon);
    let dir = path.parent().unwrap_or(Path::new("."));
    for inc in &body.include {
        load_body_tree(&dir.join(inc), stack, seen, total, out)?;
    }
    stack.pop();
    out.push((body, path.to_path_buf()));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body_text(radius: f64) -> String {
        format!(
            "Body(name: \"b\", particles: [(id: 0, position: (0.0, 0.0, 0.0), radius: {radius:e}, material: \"m\")])"
        )
    }

    #[test]
    fn a_cached_body_file_is_parsed_again_when_its_text_changes() {
        let dir = std::env::temp_dir().join(format!("sinter-body-cache-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("one.body.ron");
        let load = || {
            let mut out = Vec::new();
            load_body_file(&path, &mut Vec::new(), &mut out).map(|()| out[0].0.particles[0].radius)
        };
        std::fs::write(&path, body_text(1e-3)).unwrap();
        assert_eq!(load().unwrap(), 1e-3);
        // A hit returns the same body.
        assert_eq!(load().unwrap(), 1e-3);
        // An edited file is read as it is now, not as it was cached.
        std::fs::write(&path, body_text(2e-3)).unwrap();
        assert_eq!(load().unwrap(), 2e-3);
        // A broken edit is an error, not the last good parse.
        std::fs::write(&path, "Body(particles: [(id: 0,").unwrap();
        assert!(load().is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
