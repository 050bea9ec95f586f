//! Random sequential packing.

use glam::DVec3;
use rand::RngExt;

use super::super::schema::{PackingSpec, RadiusDist};
use super::keyed_rng;

pub fn sphere_mass(density: f64, r: f64) -> f64 {
    density * 4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

/// Why a random packing could not be placed.
#[derive(Debug, thiserror::Error)]
pub enum PackError {
    #[error("the box is smaller than one sphere")]
    BoxTooSmall,
    #[error(
        "{count} spheres fill {percent:.0} % of the box; random sequential placement cannot exceed ~35 %: enlarge the box or place fewer"
    )]
    TooDense { count: usize, percent: f64 },
    #[error("placed only {placed} of {count} spheres: the box is too crowded")]
    Crowded { placed: usize, count: usize },
}

/// Sequential random placement with rejection on a cell grid. Positions are
/// generated in cell order afterwards so ids start spatially coherent.
pub(super) fn pack(
    pk: &PackingSpec,
    seed: u64,
    body: u64,
) -> Result<Vec<(DVec3, f64, DVec3)>, PackError> {
    let mut rng = keyed_rng(seed, 2, body);
    let n = pk.count as usize;
    let (rmin, rmax) = match pk.radius {
        RadiusDist::Fixed(r) => (r, r),
        RadiusDist::Uniform(a, b) => (a, b),
    };
    let lo = pk.min + DVec3::splat(rmax);
    let hi = pk.max - DVec3::splat(rmax);
    if lo.x > hi.x || lo.y > hi.y || lo.z > hi.z {
        return Err(PackError::BoxTooSmall);
    }
    let vol = (pk.max - pk.min).element_product();
    let sphere_vol = 4.0 / 3.0 * std::f64::consts::PI * ((rmin + rmax) / 2.0).powi(3) * n as f64;
    if sphere_vol > 0.5 * vol {
        return Err(PackError::TooDense {
            count: n,
            percent: 100.0 * sphere_vol / vol,
        });
    }
    // Occupied cells only (a sparse map): a tiny sphere in a huge box must
    // not allocate a cell per unit of volume.
    let cell = 2.0 * rmax;
    let key = |p: DVec3| -> (i64, i64, i64) {
        let c = ((p - pk.min) / cell).floor();
        (c.x as i64, c.y as i64, c.z as i64)
    };
    let mut grid: std::collections::HashMap<(i64, i64, i64), Vec<u32>> =
        std::collections::HashMap::new();
    let mut out: Vec<(DVec3, f64, DVec3)> = Vec::with_capacity(n);
    let max_tries = 200 * n + 10_000;
    let mut tries = 0;
    while out.len() < n {
        tries += 1;
        if tries > max_tries {
            return Err(PackError::Crowded {
                placed: out.len(),
                count: n,
            });
        }
        let r = if rmax > rmin {
            rng.random_range(rmin..=rmax)
        } else {
            rmin
        };
        let p = DVec3::new(
            rng.random_range(pk.min.x + r..=pk.max.x - r),
            rng.random_range(pk.min.y + r..=pk.max.y - r),
            rng.random_range(pk.min.z + r..=pk.max.z - r),
        );
        let (cx, cy, cz) = key(p);
        let mut ok = true;
        'scan: for z in cz - 1..=cz + 1 {
            for y in cy - 1..=cy + 1 {
                for x in cx - 1..=cx + 1 {
                    for &q in grid.get(&(x, y, z)).map(|v| v.as_slice()).unwrap_or(&[]) {
                        let (qp, qr, _) = out[q as usize];
                        if (qp - p).length_squared() < (qr + r) * (qr + r) {
                            ok = false;
                            break 'scan;
                        }
                    }
                }
            }
        }
        if ok {
            let v = if pk.speed > 0.0 {
                loop {
                    let v = DVec3::new(
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                    );
                    if v.length_squared() <= 1.0 {
                        break v * pk.speed;
                    }
                }
            } else {
                DVec3::ZERO
            };
            grid.entry((cx, cy, cz)).or_default().push(out.len() as u32);
            out.push((p, r, v));
        }
    }
    // Cell order (z, y, x, then placement order) gives spatially coherent ids.
    let mut keyed: Vec<((i64, i64, i64), usize)> = out
        .iter()
        .enumerate()
        .map(|(k, (p, _, _))| {
            let (x, y, z) = key(*p);
            ((z, y, x), k)
        })
        .collect();
    keyed.sort_unstable();
    Ok(keyed.into_iter().map(|(_, k)| out[k]).collect())
}
