//! The bond slot: the choices the paper leaves open about how a sintered
//! bond fails in shear and what a broken pair does next (docs/physics.md §8).
//!
//! Schwartz, Michel & Richardson (2013) §3.3 describe the bond in words, and
//! the words allow several readings. Each reading is a field here, so a scene
//! (or a sweep) can choose it and the evidence can pick the default. The
//! defaults are the reading sinter has always used.
//!
//! Scene syntax, per material (or per `pairs` entry):
//! ```ron
//! bond: (
//!     shear: Coulomb(normal: Spring, terms: Both),   // or Off, or Stress(tau: 1.59e6)
//!     after_break: ContactRadii,                     // or Release, or ContactRadiiLater
//!     rolling_twisting: true,
//! ),
//! ```

use serde::{Deserialize, Serialize};

/// How a bonded pair's bond fails in shear.
///
/// §3.3: "The shear strength of the bond we set to be the static frictional
/// force limit, such that the bond breaks when the tangential stress exceeds
/// the product of the coefficient of static friction and the normal force."
/// The sentence names neither which normal force nor which tangential terms,
/// and a "tangential stress" may also be read as a stress limit on A_eff.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub enum BondShear {
    /// The bond never fails in shear (only the tensile rule breaks it).
    Off,
    /// Coulomb on the trial tangential force: breaks when T > μ N.
    Coulomb {
        /// μ of the test. Default: the pair's contact μ_s (the paper's reading).
        #[serde(default)]
        mu: Option<f64>,
        /// What N is. Default `Spring` (k_n x).
        #[serde(default)]
        normal: ShearNormal,
        /// Which tangential terms T holds. Default `Both` (|k_t S + C_t u_t|).
        #[serde(default)]
        terms: ShearTerms,
    },
    /// A shear stress limit: breaks when T / A_eff > `tau` \[Pa\].
    Stress {
        tau: f64,
        /// Which tangential terms T holds. Default `Both`.
        #[serde(default)]
        terms: ShearTerms,
    },
}

impl Default for BondShear {
    fn default() -> Self {
        BondShear::Coulomb {
            mu: None,
            normal: ShearNormal::Spring,
            terms: ShearTerms::Both,
        }
    }
}

/// The "normal force" of the Coulomb shear test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
pub enum ShearNormal {
    /// The SSDEM spring force k_n x (≈ 28 N at rest for the paper's beads;
    /// the net normal force of a bond at rest is zero, so it cannot be that).
    #[default]
    Spring,
    /// The SSDEM normal force with its dashpot, |−k_n x + C_n u_n|.
    Contact,
    /// k_n x plus the magnitude of the bond's own force |Y A_eff ε + γ u_n|.
    SpringPlusBond,
}

/// Which tangential terms the shear test reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
pub enum ShearTerms {
    /// |k_t S + C_t u_t|: the whole trial force.
    #[default]
    Both,
    /// |k_t S|: the spring alone, a measure of accumulated shear strain.
    Spring,
    /// |C_t u_t|: the dashpot alone, a measure of shear rate — such a bond
    /// never fails under slow loading.
    Dashpot,
}

/// What a pair does after its bond breaks while the spheres still overlap.
///
/// §3.3: "Once their bond is broken, for the sake of future collisions, our
/// approach is to allow particle pairs with broken bonds to see each other as
/// spheres with contact radii equal to the distance from their respective
/// centers to the contact point at the time of tangential failure of their
/// bond." "For the sake of future collisions" may mean at once (the overlap
/// vanishes, no push) or only for later contacts (the current overlap acts
/// until the pair separates, releasing its stored energy).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
pub enum AfterBreak {
    /// Contact radii at failure, at once: the overlap vanishes, its stored
    /// energy is booked as released.
    #[default]
    ContactRadii,
    /// The real radii: the overlap's spring pushes the pair apart, turning
    /// its stored energy into motion.
    Release,
    /// The real radii until the pair separates, then contact radii at
    /// failure for every later contact.
    ContactRadiiLater,
}

/// The bond slot of a material (or material pair).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BondModel {
    /// Shear failure rule. Default `Coulomb(normal: Spring, terms: Both)`.
    #[serde(default)]
    pub shear: BondShear,
    /// What a break leaves. Default `ContactRadii`.
    #[serde(default)]
    pub after_break: AfterBreak,
    /// Rolling and twisting friction act on bonded pairs. Default true.
    ///
    /// §3.3 couples "translational and rotational degrees of freedom" through
    /// the neck, but says nothing of whether rolling and twisting friction act
    /// across an intact bond.
    #[serde(default = "yes")]
    pub rolling_twisting: bool,
}

fn yes() -> bool {
    true
}

impl Default for BondModel {
    fn default() -> Self {
        BondModel {
            shear: BondShear::default(),
            after_break: AfterBreak::default(),
            rolling_twisting: true,
        }
    }
}

/// What the contact kernel measures on a bonded pair for the shear test
/// (evaluated after the force stage, when the bond's own force is known).
#[derive(Debug, Default, Clone, Copy, PartialEq)]
pub struct BondedTrial {
    /// |k_t S| \[N\].
    pub spring: f64,
    /// |C_t u_t| \[N\].
    pub dashpot: f64,
    /// |k_t S + C_t u_t| \[N\].
    pub both: f64,
    /// |−k_n x + C_n u_n| \[N\].
    pub contact: f64,
    /// k_n x \[N\].
    pub kx: f64,
}

impl BondModel {
    /// The shear test: Some(T) (the tested force) when the bond breaks.
    /// `mu_s` is the pair's contact friction, `f_bond` the bond's own force
    /// magnitude and `area` its A_eff.
    pub fn shear_breaks(&self, t: &BondedTrial, mu_s: f64, f_bond: f64, area: f64) -> Option<f64> {
        let pick = |terms: ShearTerms| match terms {
            ShearTerms::Both => t.both,
            ShearTerms::Spring => t.spring,
            ShearTerms::Dashpot => t.dashpot,
        };
        match self.shear {
            BondShear::Off => None,
            BondShear::Coulomb { mu, normal, terms } => {
                let n = match normal {
                    ShearNormal::Spring => t.kx,
                    ShearNormal::Contact => t.contact,
                    ShearNormal::SpringPlusBond => t.kx + f_bond.abs(),
                };
                let tt = pick(terms);
                (tt > mu.unwrap_or(mu_s) * n).then_some(tt)
            }
            BondShear::Stress { tau, terms } => {
                let tt = pick(terms);
                (tt > tau * area).then_some(tt)
            }
        }
    }

    /// Field-relative problems with the parameters: (field, message).
    pub fn problems(&self) -> Vec<(&'static str, String)> {
        let mut v = Vec::new();
        match self.shear {
            BondShear::Coulomb { mu: Some(m), .. } if !(m.is_finite() && m >= 0.0) => {
                v.push(("shear.mu", format!("must be a finite number ≥ 0, got {m}")))
            }
            BondShear::Stress { tau, .. } if !(tau.is_finite() && tau > 0.0) => v.push((
                "shear.tau",
                format!("must be a finite stress > 0 Pa, got {tau}"),
            )),
            _ => {}
        }
        v
    }

    /// The bond slot of an unlike pair: equal slots agree; a default slot
    /// yields to the other (a projectile material never bonds, so its
    /// default must not veto the target's reading); two different non-default
    /// slots need an explicit `pairs` entry.
    pub fn mix(a: &BondModel, b: &BondModel) -> Result<BondModel, crate::laws::slot::MixError> {
        let d = BondModel::default();
        if a == b || *b == d {
            Ok(*a)
        } else if *a == d {
            Ok(*b)
        } else {
            Err(
                "the two materials give different `bond` slots; add a `pairs` entry with `bond`"
                    .into(),
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial() -> BondedTrial {
        BondedTrial {
            spring: 2.0,
            dashpot: 1.0,
            both: 2.5,
            contact: 20.0,
            kx: 28.0,
        }
    }

    #[test]
    fn each_reading_tests_its_own_force_against_its_own_limit() {
        let t = trial();
        let m = |shear| BondModel {
            shear,
            ..Default::default()
        };
        // Default: |k_t S + C_t u_t| = 2.5 against μ_s k_n x = 0.1 × 28 = 2.8.
        assert_eq!(
            m(BondShear::default()).shear_breaks(&t, 0.1, 5.0, 1e-5),
            None
        );
        assert_eq!(
            m(BondShear::default()).shear_breaks(&t, 0.08, 5.0, 1e-5),
            Some(2.5)
        );
        let c = |normal, terms| {
            m(BondShear::Coulomb {
                mu: Some(0.1),
                normal,
                terms,
            })
        };
        // |F_N| = 20: 2.5 > 2.0 breaks.
        assert_eq!(
            c(ShearNormal::Contact, ShearTerms::Both).shear_breaks(&t, 9.0, 5.0, 1e-5),
            Some(2.5)
        );
        // k_n x + |F_bond| = 28 + 5 (sign ignored): 2.5 < 3.3.
        assert_eq!(
            c(ShearNormal::SpringPlusBond, ShearTerms::Both).shear_breaks(&t, 9.0, -5.0, 1e-5),
            None
        );
        // Dashpot alone: 1.0 > 0.1 × 0.5 only with a small enough normal force.
        assert_eq!(
            c(ShearNormal::Spring, ShearTerms::Dashpot).shear_breaks(&t, 9.0, 0.0, 1e-5),
            None
        );
        let mut t2 = t;
        t2.kx = 5.0;
        assert_eq!(
            c(ShearNormal::Spring, ShearTerms::Dashpot).shear_breaks(&t2, 9.0, 0.0, 1e-5),
            Some(1.0)
        );
        assert_eq!(
            c(ShearNormal::Spring, ShearTerms::Spring).shear_breaks(&t2, 9.0, 0.0, 1e-5),
            Some(2.0)
        );
        // Stress: 2.5 N over 1e-5 m² = 2.5e5 Pa.
        let s = |tau| {
            m(BondShear::Stress {
                tau,
                terms: ShearTerms::Both,
            })
        };
        assert_eq!(s(3e5).shear_breaks(&t, 9.0, 0.0, 1e-5), None);
        assert_eq!(s(2e5).shear_breaks(&t, 9.0, 0.0, 1e-5), Some(2.5));
        assert_eq!(m(BondShear::Off).shear_breaks(&t, 0.0, 0.0, 1e-5), None);
    }

    #[test]
    fn a_default_slot_yields_to_the_other_and_two_readings_conflict() {
        let d = BondModel::default();
        let r = BondModel {
            after_break: AfterBreak::Release,
            ..d
        };
        let o = BondModel {
            shear: BondShear::Off,
            ..d
        };
        assert_eq!(BondModel::mix(&d, &r), Ok(r));
        assert_eq!(BondModel::mix(&r, &d), Ok(r));
        assert_eq!(BondModel::mix(&r, &r), Ok(r));
        assert!(
            BondModel::mix(&r, &o)
                .unwrap_err()
                .to_string()
                .contains("pairs")
        );
    }
}
