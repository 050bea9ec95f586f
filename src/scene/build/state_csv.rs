//! `source: Csv("state.csv")`: a body's spheres from a CSV table, one row a
//! sphere, e.g. a `particles.csv` that sinter wrote. A state of 10⁵–10⁶
//! spheres as a RON `Spheres([...])` list costs ~30 bytes of scene text a
//! number and far more to parse with positions kept for error reports; a
//! CSV is read here as a stream, so loading it costs its bytes and the
//! spheres themselves.
//!
//! Columns, found by header name in any order: `x, y, z, radius` required;
//! `vx, vy, vz` and `wx, wy, wz` (velocity, spin; each trio all or none),
//! `mass` and `material` optional (an empty cell takes the default: zero
//! motion, density × volume, the body's material). Other columns (`id`,
//! `body`, `fragment`, … of sinter's own output) are ignored.

use std::path::Path;

use glam::DVec3;

use crate::engine::error::SceneIssue;
use crate::io::csv::{CsvError, Header, Options, column_of, stream};

/// One row, checked.
pub(super) struct CsvSphere {
    pub position: DVec3,
    pub velocity: DVec3,
    pub angular_velocity: DVec3,
    pub radius: f64,
    pub mass: Option<f64>,
    /// None: the body's material.
    pub material: Option<u16>,
}

/// At most this many bad cells are reported from one file.
const MAX_ISSUES: usize = 10;

/// Column indices of the header.
struct Cols {
    pos: [usize; 3],
    radius: usize,
    vel: Option<[usize; 3]>,
    spin: Option<[usize; 3]>,
    mass: Option<usize>,
    material: Option<usize>,
}

/// A trio of columns (vx, vy, vz or wx, wy, wz) given in part.
#[derive(Debug, thiserror::Error)]
#[error("columns {} come together: this header has only {}", .names.join(", "), .present.join(", "))]
struct PartialTrio {
    names: [&'static str; 3],
    present: Vec<&'static str>,
}

fn trio(h: &Header, names: [&'static str; 3]) -> Result<Option<[usize; 3]>, PartialTrio> {
    let found = names.map(|n| h.col(n));
    match found {
        [Some(a), Some(b), Some(c)] => Ok(Some([a, b, c])),
        [None, None, None] => Ok(None),
        _ => Err(PartialTrio {
            names,
            present: names
                .iter()
                .zip(found)
                .filter(|(_, f)| f.is_some())
                .map(|(n, _)| *n)
                .collect(),
        }),
    }
}

/// Read the spheres of `path`. `material` maps a name to its id (None:
/// unknown); `materials` lists the valid names for messages. `has_default`:
/// the body gives a material, so the column may be absent or empty.
pub(super) fn read(
    path: &Path,
    material: &dyn Fn(&str) -> Option<u16>,
    materials: &str,
    has_default: bool,
) -> Result<Vec<CsvSphere>, Vec<SceneIssue>> {
    let bytes = std::fs::read(path).map_err(|e| {
        vec![SceneIssue {
            file: path.to_path_buf(),
            at: None,
            field: None,
            message: if e.kind() == std::io::ErrorKind::NotFound {
                "file not found (a `Csv` source is relative to the scene file)".to_string()
            } else {
                e.to_string()
            },
        }]
    })?;
    let issue = |line: usize, field: usize, column: &str, message: String| SceneIssue {
        file: path.to_path_buf(),
        at: Some((line, column_of(&bytes, line, field))),
        field: Some(column.to_string()),
        message,
    };
    // Set by the header closure, read by the row closure.
    let cols: std::cell::OnceCell<Cols> = std::cell::OnceCell::new();
    let mut header_issue: Option<SceneIssue> = None;
    let mut issues: Vec<SceneIssue> = Vec::new();
    let mut out = Vec::new();
    let read = stream(
        path,
        &bytes,
        Options::LENIENT,
        |h| {
            let missing: Vec<&str> = ["x", "y", "z", "radius"]
                .into_iter()
                .filter(|n| h.col(n).is_none())
                .collect();
            let problem = if !missing.is_empty() {
                Some(format!(
                    "no column {}: a `Csv` source needs x, y, z and radius (optional: vx, vy, vz, wx, wy, wz, mass, material); this header has {}",
                    missing.join(", "),
                    h.names.join(", ")
                ))
            } else {
                match (trio(h, ["vx", "vy", "vz"]), trio(h, ["wx", "wy", "wz"])) {
                    (Ok(vel), Ok(spin)) => {
                        if h.col("material").is_none() && !has_default {
                            Some("no `material` column and the body gives no `material`: give one of them".to_string())
                        } else {
                            let c = |n: &str| h.col(n).expect("checked above");
                            let _ = cols.set(Cols {
                                pos: [c("x"), c("y"), c("z")],
                                radius: c("radius"),
                                vel,
                                spin,
                                mass: h.col("mass"),
                                material: h.col("material"),
                            });
                            None
                        }
                    }
                    (Err(m), _) | (_, Err(m)) => Some(m.to_string()),
                }
            };
            if let Some(m) = problem {
                header_issue = Some(SceneIssue {
                    file: h.path.clone(),
                    at: Some((h.line, 1)),
                    field: None,
                    message: m,
                });
            }
            Ok(())
        },
        |h, line, rec| {
            let Some(c) = cols.get() else {
                return Ok(());
            };
            if issues.len() >= MAX_ISSUES {
                return Ok(());
            }
            // (field, message) of this row's bad cells.
            let mut bad: Vec<(usize, String)> = Vec::new();
            let mut num = |k: usize, positive: bool| -> Option<f64> {
                let text = rec.get(k).unwrap_or("");
                if text.is_empty() {
                    return None;
                }
                match text.parse::<f64>() {
                    Ok(v) if v.is_finite() && (!positive || v > 0.0) => Some(v),
                    _ => {
                        let what = if positive {
                            "a positive, finite number"
                        } else {
                            "a finite number"
                        };
                        bad.push((k, format!("`{text}` is not {what}")));
                        None
                    }
                }
            };
            // (value, the field of a missing component when the trio is incomplete)
            let vec3 = |ks: [usize; 3],
                        required: bool,
                        num: &mut dyn FnMut(usize, bool) -> Option<f64>| {
                let v = ks.map(|k| num(k, false));
                let whole =
                    v.iter().all(Option::is_some) || (!required && v.iter().all(Option::is_none));
                let gap = (!whole).then(|| ks[v.iter().position(Option::is_none).unwrap_or(0)]);
                (
                    DVec3::new(
                        v[0].unwrap_or(0.0),
                        v[1].unwrap_or(0.0),
                        v[2].unwrap_or(0.0),
                    ),
                    gap,
                )
            };
            let (position, pos_gap) = vec3(c.pos, true, &mut num);
            let (velocity, vel_gap) = c
                .vel
                .map_or((DVec3::ZERO, None), |ks| vec3(ks, false, &mut num));
            let (angular_velocity, spin_gap) = c
                .spin
                .map_or((DVec3::ZERO, None), |ks| vec3(ks, false, &mut num));
            let radius = num(c.radius, true);
            let mass = c.mass.and_then(|k| num(k, true));
            let mut mat = None;
            if let Some(k) = c.material {
                let name = rec.get(k).unwrap_or("");
                if name.is_empty() {
                    if !has_default {
                        bad.push((k, "empty, and the body gives no `material`".to_string()));
                    }
                } else {
                    match material(name) {
                        Some(m) => mat = Some(m),
                        None => bad.push((
                            k,
                            format!("unknown material \"{name}\"; the scene's materials are: {materials}"),
                        )),
                    }
                }
            }
            if bad.is_empty() {
                for (gap, what) in [
                    (pos_gap, "empty: x, y and z must all be given"),
                    (vel_gap, "empty: vx, vy and vz are given all three or none"),
                    (spin_gap, "empty: wx, wy and wz are given all three or none"),
                ] {
                    if let Some(k) = gap {
                        bad.push((k, what.to_string()));
                    }
                }
                if radius.is_none() {
                    bad.push((
                        c.radius,
                        "empty: every sphere needs a radius [m]".to_string(),
                    ));
                }
            }
            match (bad.is_empty(), radius) {
                (true, Some(radius)) => out.push(CsvSphere {
                    position,
                    velocity,
                    angular_velocity,
                    radius,
                    mass,
                    material: mat,
                }),
                _ => issues.extend(bad.into_iter().map(|(k, m)| issue(line, k, &h.names[k], m))),
            }
            Ok(())
        },
    );
    if let Err(e) = read {
        let line = e.line();
        return Err(vec![SceneIssue {
            file: path.to_path_buf(),
            at: line.map(|l| (l, 1)),
            field: None,
            message: match e {
                CsvError::Empty { .. } => "empty file: no header line".to_string(),
                other => other.to_string(),
            },
        }]);
    }
    if let Some(i) = header_issue {
        return Err(vec![i]);
    }
    if !issues.is_empty() {
        return Err(issues);
    }
    if out.is_empty() {
        return Err(vec![SceneIssue {
            file: path.to_path_buf(),
            at: None,
            field: None,
            message: "an empty body: the table has a header but no spheres".to_string(),
        }]);
    }
    Ok(out)
}
