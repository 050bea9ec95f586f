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

#[cfg(test)]
mod tests {
    use super::*;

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
