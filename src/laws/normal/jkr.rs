//! `Jkr(youngs: Pa, poisson, work_of_adhesion: J/m²)`: Johnson–Kendall–
//! Roberts adhesion (docs/physics.md §9). The contact radius a and the
//! overlap δ are tied by δ = a²/R* − √(2π w a/E*), the force is
//! F = 4E* a³/(3R*) − √(8π w E* a³), and the contact, once made, holds past
//! touching until the neck fails at δ_c = −3 a_c²/R*,
//! a_c = (π w R*²/(8E*))^{1/3}. Under load control it pulls off at
//! 1.5 π w R*. LAMMPS's `jkr` takes a surface energy γ = w/2 (3πγR).
//!
//! Stored energy is measured from first touch (δ = 0, where the contact
//! snaps to a₀ = (2π w R*²/E*)^{1/3}): E(δ) = ∫₀^δ F dδ. What the neck held
//! when it fails, E(δ_c) > 0, is lost (booked as dissipated at snap-off).

use super::dmt::Spec as DmtSpec;
use super::hertz::{hertz_load_overlap, hertz_peak_overlap, hertz_time};
use super::{NormalForce, NormalModel};
use crate::laws::contact::Geom;
use crate::laws::slot::MixCtx;

/// One material's parameters: the same as DMT's.
pub type Spec = DmtSpec;

/// A pair's law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law {
    pub e_star: f64,
    pub w: f64,
}

pub fn mix(a: &Spec, b: &Spec, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    let l = super::dmt::mix(a, b, ctx)?;
    Ok(Law {
        e_star: l.e_star,
        w: l.w,
    })
}

pub fn pair(s: &Spec, ctx: &MixCtx) -> Result<Law, crate::laws::slot::MixError> {
    mix(s, s, ctx)
}

pub fn problems(s: &Spec) -> Vec<(&'static str, String)> {
    super::dmt::problems(s)
}

impl Law {
    /// √(2π w/E*): δ = a²/R − c √a.
    fn c(&self) -> f64 {
        (2.0 * std::f64::consts::PI * self.w / self.e_star).sqrt()
    }

    /// Contact radius at overlap δ on the stable branch (the largest root of
    /// b⁴ − c R b − R δ = 0, b = √a), by Newton's method from above: the
    /// quartic is convex, so the iterates fall monotonically onto the root.
    /// Below δ_c there is none, and the contact radius of δ_c is returned.
    pub fn contact_radius(&self, x: f64, r: f64) -> f64 {
        let c = self.c();
        let cr = c * r;
        let bc = (0.25 * cr).cbrt();
        if x <= -self.reach(r) {
            return bc * bc;
        }
        let mut b = (2.0 * cr).cbrt().max((2.0 * r * x.max(0.0)).sqrt().sqrt());
        for _ in 0..60 {
            let f = b * b * b * b - cr * b - r * x;
            let df = 4.0 * b * b * b - cr;
            if df <= 0.0 {
                break;
            }
            let nb = b - f / df;
            if nb >= b || nb.is_nan() || nb < bc {
                b = nb.max(bc);
                break;
            }
            b = nb;
        }
        b * b
    }

    /// F(a) \[N\], push positive.
    fn force_of(&self, a: f64, r: f64) -> f64 {
        4.0 * self.e_star * a * a * a / (3.0 * r)
            - (8.0 * std::f64::consts::PI * self.w * self.e_star * a * a * a).sqrt()
    }

    /// E(a) = ∫ F dδ up to a constant.
    fn energy_of(&self, a: f64, r: f64) -> f64 {
        let k = (2.0 * std::f64::consts::PI * self.w * self.e_star).sqrt();
        8.0 * self.e_star * a.powi(5) / (15.0 * r * r) - 4.0 * k * a.powf(3.5) / (3.0 * r)
            + std::f64::consts::PI * self.w * a * a
    }

    /// a₀, the contact radius at first touch (δ = 0).
    fn a0(&self, r: f64) -> f64 {
        let cr = self.c() * r;
        (cr * cr).cbrt()
    }

    /// Pull-off force under load control, 1.5 π w R* \[N\].
    pub fn pull_off(&self, r: f64) -> f64 {
        1.5 * std::f64::consts::PI * self.w * r
    }

    /// Energy the neck holds when it fails (booked as dissipated) \[J\].
    pub fn snap_off_energy(&self, r: f64) -> f64 {
        let ac = self.contact_radius(-self.reach(r), r);
        self.energy_of(ac, r) - self.energy_of(self.a0(r), r)
    }
}

impl NormalModel for Law {
    const HOLDS: bool = true;
    // Called, not inlined, into the kernel: the linear laws' kernel stays small.
    #[inline]
    fn force(&self, g: &Geom) -> NormalForce {
        let r = g.r_star();
        let a = self.contact_radius(g.x, r);
        NormalForce {
            f: self.force_of(a, r),
            energy: self.energy_of(a, r) - self.energy_of(self.a0(r), r),
            // The Hertz-equivalent stiffness 2E*a: the true dF/dδ diverges at
            // the neck's failure, which would make stiffness-proportional
            // damping diverge with it.
            stiffness: 2.0 * self.e_star * a,
            damping_scale: a.sqrt(),
            contact_radius: a,
        }
    }
    fn elastic(&self, x: f64, r: f64) -> f64 {
        self.force_of(self.contact_radius(x, r), r)
    }
    fn energy(&self, x: f64, r: f64) -> f64 {
        self.energy_of(self.contact_radius(x, r), r) - self.energy_of(self.a0(r), r)
    }
    fn stiffness_at(&self, x: f64, r: f64) -> f64 {
        2.0 * self.e_star * self.contact_radius(x, r)
    }
    fn constant_stiffness(&self) -> Option<f64> {
        None
    }
    fn stiffness_ref(&self) -> f64 {
        2.0 * self.e_star
    }
    fn restitution_beta(&self, e: f64) -> f64 {
        super::hertz::beta_for(e)
    }
    #[inline(always)]
    fn clamp(&self, f: f64) -> f64 {
        f
    }
    /// Friction reads |F_ne + 2 F_po| (positive down to the pull-off load).
    #[inline(always)]
    fn cap_force(&self, f: f64, g: &Geom) -> f64 {
        (-f + 2.0 * self.pull_off(g.r_star())).abs()
    }
    /// −δ_c = 3 a_c²/R*.
    fn reach(&self, r: f64) -> f64 {
        let ac = (std::f64::consts::PI * self.w * r * r / (8.0 * self.e_star)).cbrt();
        3.0 * ac * ac / r
    }
    fn collision_time(&self, mu: f64, r: f64, v: f64, _: f64, load: f64) -> f64 {
        hertz_time(self.e_star, mu, r, v, load)
    }
    fn peak_overlap(&self, mu: f64, r: f64, v: f64) -> f64 {
        hertz_peak_overlap(self.e_star, mu, r, v)
    }
    fn load_overlap(&self, f: f64, r: f64) -> f64 {
        hertz_load_overlap(self.e_star, f, r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> Law {
        Law { e_star: 3.3e7, w: 0.06 }
    }

    #[test]
    fn the_contact_radius_solves_the_jkr_relation_and_the_force_minimum_is_the_pull_off() {
        let l = law();
        let r = 1.2e-3;
        let c = l.c();
        for x in [-0.9 * l.reach(r), -1e-7, 0.0, 1e-6, 3e-5] {
            let a = l.contact_radius(x, r);
            let back = a * a / r - c * a.sqrt();
            assert!((back - x).abs() < 1e-12 + 1e-9 * x.abs(), "{x}: {back}");
        }
        // The minimum of F over the stable branch is −1.5 π w R (load control).
        let reach = l.reach(r);
        let min = (0..=20000)
            .map(|k| -reach + (reach + 1e-5) * k as f64 / 20000.0)
            .map(|x| l.elastic(x, r))
            .fold(f64::INFINITY, f64::min);
        let po = l.pull_off(r);
        assert!((min + po).abs() < 1e-4 * po, "{min} vs {}", -po);
        // At the neck's failure the force is −(5/9) of it (displacement control).
        let fc = l.elastic(-reach, r);
        assert!((fc + 5.0 / 9.0 * po).abs() < 1e-6 * po, "{fc}");
        // Energy is ∫ F dδ: check its derivative.
        let (x, d) = (2e-6, 1e-10);
        let de = (l.energy(x + d, r) - l.energy(x - d, r)) / (2.0 * d);
        assert!((de - l.elastic(x, r)).abs() < 1e-5 * l.elastic(x, r).abs().max(po));
        assert!(l.energy(0.0, r).abs() < 1e-18);
        assert!(l.snap_off_energy(r) > 0.0);
    }
}
