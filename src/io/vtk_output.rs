//! VTK snapshots for ParaView, written by the output system's VTK hook
//! (`output: (vtk: true)`) at every snapshot.
//!
//! Per snapshot `k` (the output index, as in `particles-k.csv`):
//!
//! * `vtk/particles_{k:06}.vtp`: one point (and vertex cell) per particle in
//!   id order (whatever order the slots are in), so point `n` is row `n` of
//!   the snapshot CSV. Point data `radius`, `velocity`, `angular_velocity`, `fragment`
//!   (I64, -1 unless the labels describe this very step), `bonds` (I32,
//!   intact bonds), `material` (I32, index into the scene's material
//!   table), `id` (I64), `projectile` (I32 0/1). Every intact bond is a line
//!   cell between its two particle points, by the ids of its particles (as `bonds.csv`),
//!   with cell data `strain`.
//! * `vtk/walls_{k:06}.vtp` (only when the scene has walls): a finite wall
//!   (rectangle, disk, cylinder, cone, mesh) as its triangles where it
//!   stands, and a plane as one square, centred on the particles' bounding box projected onto the wall
//!   and 1.2 times the box's footprint on it across, because a wall is an
//!   infinite plane and its stored point may lie anywhere on it. Cell data
//!   `wall` (index, in the order of the walls' rows in `walls.csv`),
//!   `normal` (a primitive's axis or face normal), `force` and `torque`
//!   (about the wall's anchor; on the wall, from the particles), one tuple
//!   per polygon.
//!
//! Both carry field data `TimeValue` and `step`.
//!
//! `particles.pvd` and `walls.pvd` in the run directory are rewritten at every
//! snapshot and list snapshots `0..=k` with their simulated times. Earlier
//! times come from `snapshots.csv` (written just before the hook runs, cut
//! back on resume), not from memory, so a resumed run rewrites exactly the
//! collection an uninterrupted one would; the times there are printed in
//! shortest round-trip form, so they parse back to the same bits.
//!
//! Every file is written whole and renamed into place (`atomic_write`): a
//! crash never leaves a half-written frame for ParaView to choke on.

use std::io;
use std::path::Path;

use glam::DVec3;

use crate::engine::walls::WallShape;

use crate::engine::resources::Resources;
use crate::io::csv::{Csv, Options};
use crate::io::output::atomic_write;
use crate::io::vtk::{DataArray, PolyData, plane_quad, pvd_bytes, vtp_bytes};

/// Subdirectory of the run directory that holds the `.vtp` frames.
pub const VTK_DIR: &str = "vtk";

/// File name of snapshot `index`'s particle frame (inside [`VTK_DIR`]).
pub fn particles_file(index: u64) -> String {
    format!("particles_{index:06}.vtp")
}

/// File name of snapshot `index`'s wall frame (inside [`VTK_DIR`]).
pub fn walls_file(index: u64) -> String {
    format!("walls_{index:06}.vtp")
}

/// Write snapshot `index` of `res` under `dir` and refresh the collections.
pub fn write_snapshot(dir: &Path, res: &Resources, index: u64) -> io::Result<()> {
    let vdir = dir.join(VTK_DIR);
    std::fs::create_dir_all(&vdir)?;
    let bytes = vtp_bytes(&particles_polydata(res)).map_err(io::Error::other)?;
    atomic_write(&vdir.join(particles_file(index)), &bytes)?;
    let has_walls = !res.walls.is_empty();
    if has_walls {
        let bytes = vtp_bytes(&walls_polydata(res)).map_err(io::Error::other)?;
        atomic_write(&vdir.join(walls_file(index)), &bytes)?;
    }

    let times = snapshot_times(dir, index, res.clock.time);
    let entries = |name: fn(u64) -> String| -> Vec<(f64, String)> {
        times
            .iter()
            .map(|&(k, t)| (t, format!("{VTK_DIR}/{}", name(k))))
            .collect()
    };
    let pvd = pvd_bytes(&entries(particles_file)).map_err(io::Error::other)?;
    atomic_write(&dir.join("particles.pvd"), &pvd)?;
    if has_walls {
        let pvd = pvd_bytes(&entries(walls_file)).map_err(io::Error::other)?;
        atomic_write(&dir.join("walls.pvd"), &pvd)?;
    }
    Ok(())
}

/// `(index, time)` of snapshots `0..index` from `snapshots.csv`, then
/// `(index, now)`. Rows at or past `index` are left out: they belong to a
/// run that was cut short and are being redone.
fn snapshot_times(dir: &Path, index: u64, now: f64) -> Vec<(u64, f64)> {
    // Unreadable rows are skipped, not errors: a row cut short by a crash is
    // past the checkpoint and is being rewritten.
    let mut rows: Vec<(u64, f64)> = Csv::read_with(&dir.join("snapshots.csv"), Options::default())
        .map(|t| {
            let (ci, ct) = (t.col("index"), t.col("time"));
            (0..t.rows.len())
                .filter_map(|r| {
                    let k = t.u64(r, ci?).ok()?;
                    let time = t.f64(r, ct?).ok()?;
                    (k < index && time.is_finite()).then_some((k, time))
                })
                .collect()
        })
        .unwrap_or_default();
    rows.sort_by_key(|r| r.0);
    rows.dedup_by_key(|r| r.0);
    rows.push((index, now));
    rows
}

/// The particle frame: points, vertex cells, intact bonds as lines.
pub fn particles_polydata(res: &Resources) -> PolyData {
    let st = &res.state;
    let n = st.len();
    let counts = crate::engine::bonds::counts(res);
    let labels = res
        .fragments
        .as_ref()
        .filter(|f| f.step == res.clock.step && f.labels.len() == n)
        .map(|f| f.labels.as_slice());

    // Points in id order, as the rows of particles.csv; `row` maps a slot to its point.
    let order: Vec<usize> = st.id_order().collect();
    let mut row = vec![0u32; n];
    for (r, &s) in order.iter().enumerate() {
        row[s] = r as u32;
    }
    let mut points = Vec::with_capacity(n);
    let mut velocity = Vec::with_capacity(n * 3);
    let mut omega = Vec::with_capacity(n * 3);
    for &s in &order {
        let d = &st.dy[s];
        points.push(d.pos.to_array());
        velocity.extend_from_slice(&d.vel.to_array());
        omega.extend_from_slice(&d.omega.to_array());
    }
    let fragment = match labels {
        Some(l) => order.iter().map(|&s| l[s] as i64).collect(),
        None => vec![-1; n],
    };
    let point_data = vec![
        DataArray::scalars_f64("radius", order.iter().map(|&s| st.radius[s]).collect()),
        DataArray::F64 {
            name: "velocity".into(),
            components: 3,
            values: velocity,
        },
        DataArray::F64 {
            name: "angular_velocity".into(),
            components: 3,
            values: omega,
        },
        DataArray::scalars_i64("fragment", fragment),
        DataArray::scalars_i32("bonds", order.iter().map(|&s| counts[s] as i32).collect()),
        DataArray::scalars_i32(
            "material",
            order.iter().map(|&s| st.material[s] as i32).collect(),
        ),
        DataArray::scalars_i64("id", order.iter().map(|&s| st.id[s] as i64).collect()),
        DataArray::scalars_i32(
            "projectile",
            order.iter().map(|&s| i32::from(st.projectile[s])).collect(),
        ),
    ];

    let b = &res.bonds.table;
    let mut lines = Vec::new();
    let mut strain = Vec::new();
    // By the ids of their particles, as bonds.csv lists them.
    for (k, _, _) in crate::io::output::bonds_by_id(res) {
        if b.intact[k] {
            let (p, q) = (row[b.i[k] as usize], row[b.j[k] as usize]);
            lines.push([p.min(q), p.max(q)]);
            strain.push(b.strain[k]);
        }
    }
    PolyData {
        points,
        point_data,
        verts: true,
        lines,
        line_data: vec![DataArray::scalars_f64("strain", strain)],
        polys: Vec::new(),
        poly_data: Vec::new(),
        field_data: time_fields(res),
    }
}

/// The wall frame: one square per wall framing the particles.
pub fn walls_polydata(res: &Resources) -> PolyData {
    let frame = particle_box(res);
    let w = &res.walls;
    let mut pd = PolyData {
        field_data: time_fields(res),
        ..PolyData::default()
    };
    let (mut index, mut normals, mut forces, mut torques) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for k in 0..w.len() {
        let n = w.normal[k];
        let mut cells = 0;
        if matches!(w.shape[k], WallShape::Plane) {
            let (point, half) = wall_square(w.point[k], n, frame);
            let first = pd.points.len() as u32;
            pd.points
                .extend(plane_quad(point.to_array(), n.to_array(), half));
            pd.polys.push((first..first + 4).collect());
            cells = 1;
        } else {
            // A primitive as its triangles, one polygon each, every one
            // carrying the wall's row.
            for t in crate::engine::walls::draw::triangles(&w.shape[k]) {
                let first = pd.points.len() as u32;
                pd.points.extend(t.map(|q| w.to_world(k, q).to_array()));
                pd.polys.push(vec![first, first + 1, first + 2]);
                cells += 1;
            }
        }
        for _ in 0..cells {
            index.push(k as i32);
            normals.push(n.to_array());
            forces.push(w.force[k].to_array());
            torques.push(w.torque[k].to_array());
        }
    }
    pd.poly_data = vec![
        DataArray::scalars_i32("wall", index),
        DataArray::vectors_f64("normal", &normals),
        DataArray::vectors_f64("force", &forces),
        DataArray::vectors_f64("torque", &torques),
    ];
    pd
}

/// Centre and half side of a wall's square: centred where the particles'
/// box centre projects onto the plane, and 1.2 times the box's footprint
/// across, measured along the square's own edges, so the square frames the
/// particles from every side whatever way the wall is turned. Without
/// particles, a 1 m square at the wall's point: nothing to frame, and the
/// wall still shows where it is.
fn wall_square(point: DVec3, normal: DVec3, frame: Option<(DVec3, DVec3)>) -> (DVec3, f64) {
    let Some((lo, hi)) = frame else {
        return (point, 0.5);
    };
    let unit = normal.normalize_or_zero();
    let centre = (lo + hi) * 0.5;
    let foot = centre - unit * unit.dot(centre - point);
    // plane_quad's edge directions: a unit square's corners are ±u ± v.
    let q = plane_quad(foot.to_array(), normal.to_array(), 1.0).map(DVec3::from_array);
    let (u, v) = ((q[1] - q[0]) * 0.5, (q[3] - q[0]) * 0.5);
    let e = hi - lo;
    let width = |a: DVec3| e.dot(a.abs());
    let half = 0.6 * width(u).max(width(v));
    (foot, if half > 0.0 { half } else { 0.5 })
}

/// The particles' bounding box, spheres included.
fn particle_box(res: &Resources) -> Option<(DVec3, DVec3)> {
    let st = &res.state;
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for (d, &r) in st.dy.iter().zip(&st.radius) {
        if d.pos.is_finite() && r.is_finite() {
            lo = lo.min(d.pos - DVec3::splat(r));
            hi = hi.max(d.pos + DVec3::splat(r));
        }
    }
    (lo.x <= hi.x).then_some((lo, hi))
}

fn time_fields(res: &Resources) -> Vec<(String, f64)> {
    vec![
        ("TimeValue".to_string(), res.clock.time),
        // Exact as f64 for any step count sinter allows (at most 1e12).
        ("step".to_string(), res.clock.step as f64),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snapshot_times_keep_earlier_rows_exactly_and_skip_cut_ones() {
        let dir = std::env::temp_dir().join(format!("sinter-vtk-times-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let t1 = 0.1 + 0.2;
        // Out of order, a duplicate, a row past the snapshot being written
        // and one cut short by a crash.
        let text =
            format!("index,step,time\n1,500,{t1}\n0,0,0\n1,500,{t1}\n3,1500,3e-4\n2,1000,\n");
        std::fs::write(dir.join("snapshots.csv"), text).unwrap();
        let rows = snapshot_times(&dir, 3, 4.5e-4);
        assert_eq!(rows, vec![(0, 0.0), (1, t1), (3, 4.5e-4)]);
        assert_eq!(rows[1].1.to_bits(), t1.to_bits());
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(
            snapshot_times(&dir, 0, 1.0),
            vec![(0, 1.0)],
            "no file: just now"
        );
    }
}
