//! `sinter analyze RUN_DIR`: recompute fragments, the largest remnant and
//! the fidelity parameter A from a finished run's files (`particles.csv`,
//! `bonds.csv`), without re-running, and draw the cumulative mass
//! distribution against an experimental fragment list (like the paper's Fig. 6).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::json;

use crate::analysis::{self, Fragment, FragmentSummary, UnionFind};

/// Columns of a CSV file by header name.
struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn read(path: &Path) -> Result<Table, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut lines = text
            .lines()
            .filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
        let header: Vec<String> = lines
            .next()
            .ok_or_else(|| format!("{}: empty file", path.display()))?
            .split(',')
            .map(|s| s.trim().to_string())
            .collect();
        let rows = lines
            .map(|l| l.split(',').map(|s| s.trim().to_string()).collect())
            .collect();
        Ok(Table { header, rows })
    }
    fn col(&self, name: &str, path: &Path) -> Result<usize, String> {
        self.header.iter().position(|h| h == name).ok_or_else(|| {
            format!(
                "{}: no column `{name}` (columns: {})",
                path.display(),
                self.header.join(", ")
            )
        })
    }
    fn f64s(&self, name: &str, path: &Path) -> Result<Vec<f64>, String> {
        let c = self.col(name, path)?;
        self.rows
            .iter()
            .enumerate()
            .map(|(k, r)| {
                r.get(c).and_then(|v| v.parse::<f64>().ok()).ok_or_else(|| {
                    format!(
                        "{}: row {}: `{name}` is not a number",
                        path.display(),
                        k + 2
                    )
                })
            })
            .collect()
    }
}

/// The result of an analysis.
pub struct Analysis {
    pub fragments: Vec<Fragment>,
    pub summary: FragmentSummary,
    pub fidelity: Option<f64>,
    pub experiment: Option<Vec<f64>>,
}

/// Fragments of the state in `dir` (bonds only, or also touching within `touching` × (s_i + s_j)).
pub fn fragments_of(dir: &Path, touching: Option<f64>) -> Result<Vec<Fragment>, String> {
    let pp = dir.join("particles.csv");
    let pt = Table::read(&pp)?;
    let ids: Vec<u64> = pt.f64s("id", &pp)?.into_iter().map(|v| v as u64).collect();
    let mass = pt.f64s("mass", &pp)?;
    let proj = pt.f64s("projectile", &pp)?;
    let (x, y, z) = (pt.f64s("x", &pp)?, pt.f64s("y", &pp)?, pt.f64s("z", &pp)?);
    let (vx, vy, vz) = (
        pt.f64s("vx", &pp)?,
        pt.f64s("vy", &pp)?,
        pt.f64s("vz", &pp)?,
    );
    let radius = pt.f64s("radius", &pp)?;
    let index: BTreeMap<u64, usize> = ids.iter().enumerate().map(|(k, id)| (*id, k)).collect();
    let mut uf = UnionFind::new(ids.clone());
    let bp = dir.join("bonds.csv");
    if bp.exists() {
        let bt = Table::read(&bp)?;
        let (a, b, intact) = (
            bt.f64s("a", &bp)?,
            bt.f64s("b", &bp)?,
            bt.f64s("intact", &bp)?,
        );
        for k in 0..a.len() {
            if intact[k] != 0.0 {
                let (ia, ib) = (index.get(&(a[k] as u64)), index.get(&(b[k] as u64)));
                match (ia, ib) {
                    (Some(&ia), Some(&ib)) => {
                        let _ = uf.union(ia, ib);
                    }
                    _ => {
                        return Err(format!(
                            "{}: row {}: bond to a particle not in particles.csv",
                            bp.display(),
                            k + 2
                        ));
                    }
                }
            }
        }
    }
    let pos: Vec<[f64; 3]> = (0..ids.len()).map(|k| [x[k], y[k], z[k]]).collect();
    if let Some(l) = touching {
        let p: Vec<glam::DVec3> = pos.iter().map(|a| glam::DVec3::from_array(*a)).collect();
        let scaled: Vec<f64> = radius.iter().map(|r| r * l).collect();
        for (i, j) in crate::engine::geom::pairs_within(&p, &scaled, 0.0) {
            if proj[i] == 0.0 && proj[j] == 0.0 {
                let _ = uf.union(i, j);
            }
        }
    }
    let labels = uf.labels();
    let vel: Vec<[f64; 3]> = (0..ids.len()).map(|k| [vx[k], vy[k], vz[k]]).collect();
    let include: Vec<bool> = proj.iter().map(|p| *p == 0.0).collect();
    analysis::fragments_from_labels(&labels, &mass, &pos, &vel, &include).map_err(|e| e.to_string())
}

/// Analyse `dir`, writing `fragments.csv`, `analysis.json` and (with an
/// experiment) `cumulative.png` / `cumulative.svg` into it.
pub fn analyze(
    dir: &Path,
    experiment: Option<&Path>,
    touching: Option<f64>,
) -> Result<Analysis, String> {
    let fragments = fragments_of(dir, touching)?;
    let summary = FragmentSummary::from_fragments(&fragments);
    let sim = analysis::mass_fractions(&fragments);
    let exp = match experiment {
        Some(p) => Some(analysis::read_experiment_fragments(p).map_err(|e| e.to_string())?),
        None => None,
    };
    let fidelity = match &exp {
        Some(e) => Some(analysis::fidelity(&sim, e).map_err(|e| e.to_string())?),
        None => None,
    };
    crate::io::output::atomic_write(
        &dir.join("fragments.csv"),
        crate::io::output::fragments_csv(&fragments).as_bytes(),
    )
    .map_err(|e| e.to_string())?;
    if let Some(e) = &exp {
        crate::tools::plot::plot_cumulative(
            &dir.join("cumulative"),
            "Cumulative mass distribution of fragments",
            &sim,
            e,
            "simulation",
            "experiment",
            fidelity,
        )
        .map_err(|e| e.to_string())?;
    }
    let doc = json!({
        "fragments": summary.fragment_count,
        "largest_remnant_fraction": summary.largest_fraction,
        "single_particle_fragments": summary.single_particle_count,
        "multi_particle_fragments": fragments.iter().filter(|f| f.count > 1).count(),
        "sum_squared_fractions": summary.sum_squared_fractions,
        "fidelity_A": fidelity,
        "experiment": experiment.map(|p| p.display().to_string()),
        "link": match touching { Some(l) => format!("bonds and touching (L = {l})"), None => "bonds".into() },
    });
    crate::io::output::atomic_write(
        &dir.join("analysis.json"),
        serde_json::to_string_pretty(&doc).expect("json").as_bytes(),
    )
    .map_err(|e| e.to_string())?;
    Ok(Analysis {
        fragments,
        summary,
        fidelity,
        experiment: exp,
    })
}

/// Resolve an experiment path given in a scene (relative to the scene file).
pub fn scene_relative(scene: &Path, file: &str) -> PathBuf {
    scene.parent().unwrap_or(Path::new(".")).join(file)
}
