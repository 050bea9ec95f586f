//! `sinter analyze RUN_DIR`: recompute fragments, the largest remnant and
//! the fidelity parameter A from a finished run's files (`particles.csv`,
//! `bonds.csv`), without re-running, and draw the cumulative mass
//! distribution against an experimental fragment list (like the paper's Fig. 6).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::json;

use crate::analysis::{
    self, ExperimentError, FractionError, Fragment, FragmentError, FragmentSummary, UnionFind,
};
use crate::io::csv::{Csv, CsvError, Options};
use crate::tools::plot::PlotError;

/// Why a run could not be analysed. Input problems name the file and, where
/// there is one, the line.
#[derive(Debug, thiserror::Error)]
pub enum AnalyzeError {
    #[error(transparent)]
    Csv(#[from] CsvError),
    #[error("{}:{line}: bond to a particle not in particles.csv", path.display())]
    BondToNowhere { path: PathBuf, line: usize },
    #[error(transparent)]
    Fragments(#[from] FragmentError),
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    #[error(transparent)]
    Fidelity(#[from] FractionError),
    #[error("writing {}: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Plot(#[from] PlotError),
}

/// As its message: a sweep records a run's failed analysis in the run's
/// summary (`analysis_error`).
impl serde::Serialize for AnalyzeError {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), AnalyzeError> {
    crate::io::output::atomic_write(path, bytes).map_err(|source| AnalyzeError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// The result of an analysis.
pub struct Analysis {
    pub fragments: Vec<Fragment>,
    pub summary: FragmentSummary,
    pub fidelity: Option<f64>,
    pub experiment: Option<Vec<f64>>,
}

/// Fragments of the state in `dir` (bonds only, or also touching within `touching` × (s_i + s_j)).
pub fn fragments_of(dir: &Path, touching: Option<f64>) -> Result<Vec<Fragment>, AnalyzeError> {
    let pt = Csv::read_with(&dir.join("particles.csv"), Options::LENIENT)?;
    let cid = pt.require("id")?;
    let ids = (0..pt.rows.len())
        .map(|r| pt.u64(r, cid))
        .collect::<Result<Vec<u64>, _>>()?;
    let f = |name: &str| pt.f64_column(name);
    let (mass, proj, radius) = (f("mass")?, f("projectile")?, f("radius")?);
    let (x, y, z) = (f("x")?, f("y")?, f("z")?);
    let (vx, vy, vz) = (f("vx")?, f("vy")?, f("vz")?);
    let index: BTreeMap<u64, usize> = ids.iter().enumerate().map(|(k, id)| (*id, k)).collect();
    let mut uf = UnionFind::new(ids.clone());
    let bp = dir.join("bonds.csv");
    if bp.exists() {
        let bt = Csv::read_with(&bp, Options::LENIENT)?;
        let (ca, cb) = (bt.require("a")?, bt.require("b")?);
        let intact = bt.f64_column("intact")?;
        for (k, &on) in intact.iter().enumerate() {
            if on != 0.0 {
                let (a, b) = (bt.u64(k, ca)?, bt.u64(k, cb)?);
                match (index.get(&a), index.get(&b)) {
                    (Some(&ia), Some(&ib)) => {
                        let _ = uf.union(ia, ib);
                    }
                    _ => {
                        return Err(AnalyzeError::BondToNowhere {
                            path: bp,
                            line: bt.line(k),
                        });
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
    Ok(analysis::fragments_from_labels(
        &labels, &mass, &pos, &vel, &include,
    )?)
}

/// Analyse `dir`, writing `fragments.csv`, `analysis.json` and (with an
/// experiment) `cumulative.png` / `cumulative.svg` into it.
pub fn analyze(
    dir: &Path,
    experiment: Option<&Path>,
    touching: Option<f64>,
    plots: bool,
) -> Result<Analysis, AnalyzeError> {
    let fragments = fragments_of(dir, touching)?;
    let summary = FragmentSummary::from_fragments(&fragments);
    let sim = analysis::mass_fractions(&fragments);
    let exp = match experiment {
        Some(p) => Some(analysis::read_experiment_fragments(p)?),
        None => None,
    };
    let fidelity = match &exp {
        Some(e) => Some(analysis::fidelity(&sim, e)?),
        None => None,
    };
    write(
        &dir.join("fragments.csv"),
        crate::io::output::fragments_csv(&fragments).as_bytes(),
    )?;
    if let Some(e) = exp.as_ref().filter(|_| plots) {
        crate::tools::plot::plot_cumulative(
            &dir.join("cumulative"),
            "Cumulative mass distribution of fragments",
            &sim,
            e,
            "simulation",
            "experiment",
            fidelity,
        )?;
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
    write(
        &dir.join("analysis.json"),
        serde_json::to_string_pretty(&doc).expect("json").as_bytes(),
    )?;
    Ok(Analysis {
        fragments,
        summary,
        fidelity,
        experiment: exp,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Errors name the file's real line (comments and blank lines count),
    /// and a sweep records them as their message.
    #[test]
    fn errors_name_the_real_line_and_serialise_as_text() {
        let dir = std::env::temp_dir().join(format!("sinter-analyze-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let head = "id,x,y,z,vx,vy,vz,radius,mass,projectile";
        let row = |id: u32, mass: &str| format!("{id},0,0,0,0,0,0,1e-3,{mass},0");
        let text = format!(
            "# written by hand\n{head}\n{}\n\n{}\n",
            row(0, "1e-6"),
            row(1, "heavy")
        );
        std::fs::write(dir.join("particles.csv"), text).unwrap();
        let e = fragments_of(&dir, None).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.ends_with("particles.csv:5: `mass` = `heavy` is not a number"),
            "{msg}"
        );
        assert_eq!(serde_json::to_value(&e).unwrap(), serde_json::json!(msg));

        let text = format!("{head}\n{}\n{}\n", row(0, "1e-6"), row(1, "1e-6"));
        std::fs::write(dir.join("particles.csv"), text).unwrap();
        std::fs::write(dir.join("bonds.csv"), "a,b,intact\n0,1,1\n0,7,1\n").unwrap();
        let e = fragments_of(&dir, None).unwrap_err().to_string();
        assert!(
            e.ends_with("bonds.csv:3: bond to a particle not in particles.csv"),
            "{e}"
        );
        std::fs::remove_file(dir.join("bonds.csv")).unwrap();
        let f = fragments_of(&dir, None).unwrap();
        assert_eq!(f.len(), 2, "unbonded particles are fragments of their own");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
