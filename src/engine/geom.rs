//! Load-time geometry helpers (not on the step path).

use glam::DVec3;

/// All pairs (i < j) with |x_i − x_j| < r_i + r_j + gap, sorted by (i, j).
/// A sorted-cell sweep: O(N log N) and no memory proportional to volume.
pub fn pairs_within(pos: &[DVec3], radius: &[f64], gap: f64) -> Vec<(usize, usize)> {
    let n = pos.len();
    if n < 2 {
        return Vec::new();
    }
    let r_max = radius.iter().copied().fold(0.0, f64::max);
    let cell = (2.0 * r_max + gap).max(1e-12);
    let key = |p: DVec3| -> (i64, i64, i64) {
        let c = (p / cell).floor();
        (c.x as i64, c.y as i64, c.z as i64)
    };
    let mut order: Vec<(i64, i64, i64, usize)> = (0..n)
        .map(|i| {
            let (a, b, c) = key(pos[i]);
            (a, b, c, i)
        })
        .collect();
    order.sort_unstable();
    let mut out = Vec::new();
    for i in 0..n {
        let (cx, cy, cz) = key(pos[i]);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let k = (cx + dx, cy + dy, cz + dz);
                    let lo = order.partition_point(|e| (e.0, e.1, e.2) < k);
                    for e in &order[lo..] {
                        if (e.0, e.1, e.2) != k {
                            break;
                        }
                        let j = e.3;
                        if j <= i {
                            continue;
                        }
                        let cut = radius[i] + radius[j] + gap;
                        if (pos[j] - pos[i]).length_squared() < cut * cut {
                            out.push((i, j));
                        }
                    }
                }
            }
        }
    }
    out.sort_unstable();
    out
}

/// The projectile's aim frame: unit flight direction d and the in-plane axes
/// (ex, ey) of the aim offsets (X, Y). ex is `x_axis` made normal to d; if
/// `x_axis` is along d, +y is used instead, so the frame always exists.
pub fn aim_frame(direction: DVec3, x_axis: DVec3) -> (DVec3, DVec3, DVec3) {
    let d = direction.normalize();
    let mut ex = x_axis - x_axis.dot(d) * d;
    if ex.length() < 1e-9 {
        ex = DVec3::Y - DVec3::Y.dot(d) * d;
    }
    let ex = ex.normalize();
    (ex, ex.cross(d), d)
}

/// Mass-weighted centre.
pub fn centre_of_mass(pos: &[DVec3], mass: &[f64]) -> DVec3 {
    let m: f64 = mass.iter().sum();
    if m <= 0.0 {
        return DVec3::ZERO;
    }
    pos.iter().zip(mass).map(|(p, m)| *p * *m).sum::<DVec3>() / m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_exactly_the_close_pairs() {
        let pos: Vec<DVec3> = (0..50)
            .map(|i| DVec3::new((i % 5) as f64, ((i / 5) % 5) as f64, (i / 25) as f64) * 0.9)
            .collect();
        let r = vec![0.5; pos.len()];
        let got = pairs_within(&pos, &r, 0.0);
        let mut want = Vec::new();
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                if (pos[i] - pos[j]).length() < 1.0 {
                    want.push((i, j));
                }
            }
        }
        assert_eq!(got, want);
    }
}
