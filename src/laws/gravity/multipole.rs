//! The interactions a tree walk sums: particle–particle and
//! node–particle to quadrupole order, both with Plummer softening.
//!
//! A node is summarised about its centre of mass by its mass M and its
//! second moment S_ij = Σ m y_i y_j (y = source − centre of mass); the dipole
//! vanishes there. For the Green's function g(r) = 1/√(r² + ε²) the Taylor
//! expansion of Σ m g(r − y) to second order gives, with D = r² + ε² and
//! r = target − centre of mass,
//!
//! φ = −G [ M D^(−1/2) + (3/2) rᵀS r D^(−5/2) − ½ tr S D^(−3/2) ],
//! a = G [ −M r D^(−3/2) − (15/2) rᵀS r r D^(−7/2) + (3/2) tr S r D^(−5/2) + 3 S r D^(−5/2) ].
//!
//! With ε = 0 these are the usual traceless-quadrupole formulas; the full
//! (not traceless) S is kept because ∇²g ≠ 0 once ε > 0.

use glam::DVec3;

/// Symmetric second moment, (xx, yy, zz, xy, xz, yz).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Sym(pub [f64; 6]);

impl Sym {
    /// m y yᵀ.
    #[inline]
    pub fn outer(m: f64, y: DVec3) -> Sym {
        Sym([
            m * y.x * y.x,
            m * y.y * y.y,
            m * y.z * y.z,
            m * y.x * y.y,
            m * y.x * y.z,
            m * y.y * y.z,
        ])
    }
    #[inline]
    pub fn add(&mut self, o: &Sym) {
        for k in 0..6 {
            self.0[k] += o.0[k];
        }
    }
    #[inline]
    pub fn trace(&self) -> f64 {
        self.0[0] + self.0[1] + self.0[2]
    }
    #[inline]
    pub fn mul(&self, r: DVec3) -> DVec3 {
        let s = &self.0;
        DVec3::new(
            s[0] * r.x + s[3] * r.y + s[4] * r.z,
            s[3] * r.x + s[1] * r.y + s[5] * r.z,
            s[4] * r.x + s[5] * r.y + s[2] * r.z,
        )
    }
}

/// Σ m r D^(−3/2) and Σ m D^(−1/2) of one source at separation r = target −
/// source (G and the signs are applied once per target, not per pair).
#[inline(always)]
pub fn p2p(r: DVec3, m: f64, eps2: f64, acc: &mut DVec3, pot: &mut f64) {
    let d = r.length_squared() + eps2;
    let inv = 1.0 / d.sqrt();
    let m_inv = m * inv;
    *acc += r * (m_inv * inv * inv);
    *pot += m_inv;
}

/// The same sums for a node (mass `m`, second moment `s` about its centre of
/// mass) at separation r = target − centre of mass, to quadrupole order:
/// adds −a/G and −φ/G.
#[inline(always)]
pub fn m2p(r: DVec3, m: f64, s: &Sym, eps2: f64, acc: &mut DVec3, pot: &mut f64) {
    let d = r.length_squared() + eps2;
    let inv = 1.0 / d.sqrt();
    let inv2 = inv * inv;
    let inv3 = inv * inv2;
    let inv5 = inv3 * inv2;
    let inv7 = inv5 * inv2;
    let sr = s.mul(r);
    let rsr = r.dot(sr);
    let tr = s.trace();
    *acc += r * (m * inv3 + 7.5 * rsr * inv7 - 1.5 * tr * inv5) - sr * (3.0 * inv5);
    *pot += m * inv + 1.5 * rsr * inv5 - 0.5 * tr * inv3;
}

/// Independent partial sums per lane. Sources are dealt to the lanes in a
/// fixed pattern (source q of a run to lane q mod [`LANES`]) and the lanes
/// are added in a fixed order, so the sums are reproducible while the
/// compiler is free to run the lanes side by side in vector registers.
pub const LANES: usize = 4;

/// Lane sums of −a/G (x, y, z) and −φ/G.
#[derive(Debug, Clone, Copy, Default)]
pub struct Lanes {
    pub x: [f64; LANES],
    pub y: [f64; LANES],
    pub z: [f64; LANES],
    pub p: [f64; LANES],
}

impl Lanes {
    /// The lanes added pairwise, in a fixed order.
    #[inline]
    pub fn total(&self) -> (DVec3, f64) {
        let s = |a: &[f64; LANES]| (a[0] + a[1]) + (a[2] + a[3]);
        (DVec3::new(s(&self.x), s(&self.y), s(&self.z)), s(&self.p))
    }
}

/// Sources as structure-of-arrays (x, y, z, mass), for the lane kernels.
#[derive(Debug, Clone, Default)]
pub struct Points {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
    pub m: Vec<f64>,
}

impl Points {
    pub fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
        self.m.clear();
    }
    pub fn push(&mut self, p: DVec3, m: f64) {
        self.x.push(p.x);
        self.y.push(p.y);
        self.z.push(p.z);
        self.m.push(m);
    }
}

/// [`p2p`] over sources [a, b) of `src` at target `t`, into lanes.
#[inline(always)]
pub fn p2p_run(t: DVec3, src: &Points, a: usize, b: usize, eps2: f64, acc: &mut Lanes) {
    let (xs, ys, zs, ms) = (&src.x[a..b], &src.y[a..b], &src.z[a..b], &src.m[a..b]);
    let n = xs.len();
    let (ys, zs, ms) = (&ys[..n], &zs[..n], &ms[..n]);
    let one = |q: usize, l: usize, acc: &mut Lanes| {
        let (dx, dy, dz) = (t.x - xs[q], t.y - ys[q], t.z - zs[q]);
        let d = dx * dx + dy * dy + dz * dz + eps2;
        let inv = 1.0 / d.sqrt();
        let mi = ms[q] * inv;
        let mi3 = mi * inv * inv;
        acc.x[l] += dx * mi3;
        acc.y[l] += dy * mi3;
        acc.z[l] += dz * mi3;
        acc.p[l] += mi;
    };
    let mut q = 0;
    while q + LANES <= n {
        for l in 0..LANES {
            one(q + l, l, acc);
        }
        q += LANES;
    }
    for l in 0..n - q {
        one(q + l, l, acc);
    }
}

/// Accepted nodes, one packed record each: centre of mass (x, y, z), mass,
/// second moment (xx, yy, zz, xy, xz, yz). Packed records beat separate
/// arrays here: each cell's ten values are used together.
#[derive(Debug, Clone, Default)]
pub struct Cells(pub Vec<[f64; 10]>);

impl Cells {
    pub fn clear(&mut self) {
        self.0.clear();
    }
    pub fn push(&mut self, com: DVec3, m: f64, s: &Sym) {
        let q = s.0;
        self.0
            .push([com.x, com.y, com.z, m, q[0], q[1], q[2], q[3], q[4], q[5]]);
    }
    pub fn len(&self) -> usize {
        self.0.len()
    }
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// [`m2p`] over every cell of `c` at target `t`, into lanes.
#[inline(always)]
pub fn m2p_run(t: DVec3, c: &Cells, eps2: f64, acc: &mut Lanes) {
    let one = |c: &[f64; 10], l: usize, acc: &mut Lanes| {
        let (rx, ry, rz) = (t.x - c[0], t.y - c[1], t.z - c[2]);
        let d = rx * rx + ry * ry + rz * rz + eps2;
        let inv = 1.0 / d.sqrt();
        let inv2 = inv * inv;
        let inv3 = inv * inv2;
        let inv5 = inv3 * inv2;
        let inv7 = inv5 * inv2;
        let sx = c[4] * rx + c[7] * ry + c[8] * rz;
        let sy = c[7] * rx + c[5] * ry + c[9] * rz;
        let sz = c[8] * rx + c[9] * ry + c[6] * rz;
        let rsr = rx * sx + ry * sy + rz * sz;
        let tr = c[4] + c[5] + c[6];
        let m = c[3];
        let radial = m * inv3 + 7.5 * rsr * inv7 - 1.5 * tr * inv5;
        let tang = 3.0 * inv5;
        acc.x[l] += rx * radial - sx * tang;
        acc.y[l] += ry * radial - sy * tang;
        acc.z[l] += rz * radial - sz * tang;
        acc.p[l] += m * inv + 1.5 * rsr * inv5 - 0.5 * tr * inv3;
    };
    let mut runs = c.0.chunks_exact(LANES);
    for q in &mut runs {
        for (l, x) in q.iter().enumerate() {
            one(x, l, acc);
        }
    }
    for (l, x) in runs.remainder().iter().enumerate() {
        one(x, l, acc);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lane_kernels_sum_what_the_scalar_ones_do() {
        let mut pts = Points::default();
        let mut cells = Cells::default();
        let (mut ea, mut ep) = (DVec3::ZERO, 0.0);
        let (mut ca, mut cp) = (DVec3::ZERO, 0.0);
        let t = DVec3::new(3.0, -2.0, 1.5);
        for q in 0..11 {
            let p = DVec3::new(q as f64 * 0.3, (q as f64).sin(), 0.1 * q as f64);
            let m = 1.0 + q as f64;
            pts.push(p, m);
            p2p(t - p, m, 0.01, &mut ea, &mut ep);
            let s = Sym::outer(0.5 * m, DVec3::new(0.1, -0.2, 0.05 * q as f64));
            cells.push(p, m, &s);
            m2p(t - p, m, &s, 0.01, &mut ca, &mut cp);
        }
        let mut l = Lanes::default();
        p2p_run(t, &pts, 0, 11, 0.01, &mut l);
        let (a, p) = l.total();
        assert!((a - ea).length() < 1e-14 * ea.length() && (p - ep).abs() < 1e-14 * ep);
        let mut l = Lanes::default();
        m2p_run(t, &cells, 0.01, &mut l);
        let (a, p) = l.total();
        assert!((a - ca).length() < 1e-14 * ca.length() && (p - cp).abs() < 1e-14 * cp);
    }

    /// A handful of masses around the origin and a far target: the
    /// quadrupole expansion beats the monopole by the expected order.
    #[test]
    fn the_quadrupole_expansion_converges_as_the_third_power_of_size_over_distance() {
        let src = [
            (DVec3::new(0.3, -0.1, 0.2), 1.0),
            (DVec3::new(-0.2, 0.25, -0.1), 2.0),
            (DVec3::new(0.05, -0.3, 0.15), 0.5),
            (DVec3::new(-0.1, 0.1, -0.3), 1.5),
        ];
        let m: f64 = src.iter().map(|s| s.1).sum();
        let com = src.iter().map(|s| s.0 * s.1).sum::<DVec3>() / m;
        let mut s = Sym::default();
        for (p, mi) in src {
            s.add(&Sym::outer(mi, p - com));
        }
        for eps2 in [0.0, 0.01] {
            let mut last = f64::INFINITY;
            for dist in [4.0, 8.0, 16.0] {
                let t = DVec3::new(0.6, -0.48, 0.64).normalize() * dist;
                let (mut ea, mut ep) = (DVec3::ZERO, 0.0);
                for (p, mi) in src {
                    p2p(t - p, mi, eps2, &mut ea, &mut ep);
                }
                let (mut qa, mut qp) = (DVec3::ZERO, 0.0);
                m2p(t - com, m, &s, eps2, &mut qa, &mut qp);
                let (mut ma, mut mp) = (DVec3::ZERO, 0.0);
                p2p(t - com, m, eps2, &mut ma, &mut mp);
                let err_q = (qa - ea).length() / ea.length();
                let err_m = (ma - ea).length() / ea.length();
                assert!(
                    err_q < 0.2 * err_m,
                    "quadrupole {err_q:e} vs monopole {err_m:e}"
                );
                assert!((qp - ep).abs() / ep < 1e-2 / dist.powi(3) * 64.0);
                // Octupole-order residual: ×8 smaller per doubling of distance (within slack).
                if last.is_finite() {
                    assert!(err_q < last / 5.0, "{err_q:e} after {last:e}");
                }
                last = err_q;
            }
        }
    }
}
