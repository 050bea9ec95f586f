//! Materials and the per-material-pair parameter table.
//!
//! Contact parameters belong to a *pair* of materials (bead–bead,
//! bead–projectile, bead–wall …). Each material names one variant per slot;
//! an unlike pair mixes them by documented rules and any slot can be replaced
//! by an explicit `pairs` entry. The table is resolved once at load, so the
//! contact kernel only indexes it.
//!
//! Mixing rules (unlike materials a, b):
//! - stiffnesses k_n, k_t: harmonic mean 2 k_a k_b / (k_a + k_b) (two half-contacts in series);
//! - restitution: geometric mean; damping coefficients: arithmetic mean;
//! - friction coefficients μ_s, μ_r, μ_t: geometric mean (so a frictionless
//!   side makes the pair frictionless); β and the slip reset b: arithmetic mean;
//! - slots whose variants differ (say `Linear` and `LinearClamped`, or
//!   `Restitution` and `Coefficient`) do not mix: the pair needs an explicit
//!   override, and loading says so.

use crate::scene::schema::{
    DampingSpec, FrameMethod, MaterialSpec, NormalSpec, PairOverride, RollingSpec, TangentialSpec,
    TwistingSpec,
};

/// Which normal law a pair uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NormalLaw {
    Linear,
    LinearClamped,
}

/// How C_n is obtained for a particular pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Damping {
    /// C_n \[kg/s\].
    Coefficient(f64),
    /// C_n = f sqrt(k_n μ) with f = −2 ln ε / sqrt(π² + ln² ε), from restitution ε.
    Restitution { e: f64, factor: f64 },
}

/// Tangential parameters of a pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tangential {
    pub k_t: f64,
    /// None: use the pair's C_n.
    pub c_t: Option<f64>,
    pub mu_s: f64,
    pub slip_reset: f64,
    pub frame: FrameMethod,
}

/// Rolling law of a pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rolling {
    None,
    ConstantTorque { mu_r: f64 },
    Beta { mu_r: f64, beta: f64 },
}

/// Twisting law of a pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Twisting {
    None,
    ConstantTorque { mu_t: f64 },
    Beta { mu_t: f64, beta: f64 },
}

/// Everything the contact kernel needs for one material pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairParams {
    pub normal: NormalLaw,
    pub k_n: f64,
    pub damping: Damping,
    pub tangential: Option<Tangential>,
    pub rolling: Rolling,
    pub twisting: Twisting,
    /// The bond slot: shear rule, what a break leaves, friction across bonds.
    pub bond: crate::laws::bond_model::BondModel,
}

impl PairParams {
    /// C_n \[kg/s\] for a pair of reduced mass `mu` \[kg\].
    pub fn c_n(&self, mu: f64) -> f64 {
        match self.damping {
            Damping::Coefficient(c) => c,
            Damping::Restitution { factor, .. } => factor * (self.k_n * mu).sqrt(),
        }
    }

    /// C_t \[kg/s\] for a pair of reduced mass `mu`.
    pub fn c_t(&self, mu: f64) -> f64 {
        match self.tangential {
            Some(t) => t.c_t.unwrap_or_else(|| self.c_n(mu)),
            None => 0.0,
        }
    }

    /// Collision time τ \[s\] of a two-body collision with reduced mass `mu`
    /// (docs/physics.md §4). For an overdamped pair the undamped half-period is
    /// returned: it is still the time scale the step must resolve.
    pub fn collision_time(&self, mu: f64) -> f64 {
        let c = self.c_n(mu);
        let alpha = c / (2.0 * mu);
        let w2 = self.k_n / mu - alpha * alpha;
        if w2 > 0.0 {
            std::f64::consts::PI / w2.sqrt()
        } else {
            std::f64::consts::PI * (mu / self.k_n).sqrt()
        }
    }

    /// Closed-form normal restitution of a two-body collision with reduced
    /// mass `mu` for the unclamped linear law (None when overdamped).
    pub fn restitution(&self, mu: f64) -> Option<f64> {
        let c = self.c_n(mu);
        let alpha = c / (2.0 * mu);
        let w2 = self.k_n / mu - alpha * alpha;
        (w2 > 0.0).then(|| (-std::f64::consts::PI * alpha / w2.sqrt()).exp())
    }

    pub fn has_rolling(&self) -> bool {
        !matches!(self.rolling, Rolling::None)
    }
    pub fn has_twisting(&self) -> bool {
        !matches!(self.twisting, Twisting::None)
    }
}

/// f(ε) = −2 ln ε / sqrt(π² + ln² ε), so that C_n = f sqrt(k_n μ).
pub fn restitution_factor(e: f64) -> f64 {
    let l = e.ln();
    -2.0 * l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// The resolved table: `names[i]` is material i; `params(a, b)` is symmetric.
#[derive(Debug, Clone)]
pub struct MaterialTable {
    pub names: Vec<String>,
    pub density: Vec<f64>,
    pairs: Vec<PairParams>,
}

impl MaterialTable {
    pub fn len(&self) -> usize {
        self.names.len()
    }
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
    pub fn id(&self, name: &str) -> Option<u16> {
        self.names.iter().position(|n| n == name).map(|i| i as u16)
    }
    #[inline]
    pub fn params(&self, a: u16, b: u16) -> &PairParams {
        &self.pairs[a as usize * self.names.len() + b as usize]
    }
    pub fn pair_index(&self, a: u16, b: u16) -> usize {
        a as usize * self.names.len() + b as usize
    }
    pub fn by_index(&self, idx: usize) -> &PairParams {
        &self.pairs[idx]
    }
    /// True if any pair uses a rolling / twisting law of the given kind.
    pub fn any(&self, f: impl Fn(&PairParams) -> bool) -> bool {
        self.pairs.iter().any(f)
    }

    /// Build the table. Errors are `(path, message)` so the loader can locate them.
    pub fn resolve(
        materials: &[(String, MaterialSpec)],
        overrides: &[PairOverride],
    ) -> Result<MaterialTable, Vec<(String, String)>> {
        let n = materials.len();
        let mut errors = Vec::new();
        let mut pairs = vec![None; n * n];
        for a in 0..n {
            for b in a..n {
                let (na, ma) = &materials[a];
                let (nb, mb) = &materials[b];
                let ov = overrides.iter().enumerate().find(|(_, o)| {
                    (o.materials.0 == *na && o.materials.1 == *nb)
                        || (o.materials.0 == *nb && o.materials.1 == *na)
                });
                match mix(ma, mb, ov.map(|(_, o)| o)) {
                    Ok(p) => {
                        pairs[a * n + b] = Some(p);
                        pairs[b * n + a] = Some(p);
                    }
                    Err((slot, msg)) => {
                        let path = match ov {
                            Some((i, _)) => format!("pairs[{i}]"),
                            None => crate::scene::ron_cst::display_path(&[
                                crate::scene::ron_cst::PathSeg::Field("materials".into()),
                                crate::scene::ron_cst::PathSeg::Key(na.clone()),
                                crate::scene::ron_cst::PathSeg::Field(slot.into()),
                            ]),
                        };
                        errors.push((
                            path,
                            format!("material pair ({na}, {nb}), slot `{slot}`: {msg}"),
                        ));
                    }
                }
            }
        }
        for (i, o) in overrides.iter().enumerate() {
            for m in [&o.materials.0, &o.materials.1] {
                if !materials.iter().any(|(n, _)| n == m) {
                    errors.push((
                        format!("pairs[{i}].materials"),
                        format!(
                            "unknown material \"{m}\"; materials are: {}",
                            materials
                                .iter()
                                .map(|(n, _)| n.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    ));
                }
            }
        }
        if !errors.is_empty() {
            return Err(errors);
        }
        Ok(MaterialTable {
            names: materials.iter().map(|(n, _)| n.clone()).collect(),
            density: materials.iter().map(|(_, m)| m.density).collect(),
            pairs: pairs.into_iter().map(|p| p.expect("filled")).collect(),
        })
    }
}

fn harmonic(a: f64, b: f64) -> f64 {
    if a == b { a } else { 2.0 * a * b / (a + b) }
}
fn geometric(a: f64, b: f64) -> f64 {
    if a == b { a } else { (a * b).sqrt() }
}
fn arithmetic(a: f64, b: f64) -> f64 {
    if a == b { a } else { 0.5 * (a + b) }
}

type SlotError = (&'static str, String);

fn mix(
    a: &MaterialSpec,
    b: &MaterialSpec,
    ov: Option<&PairOverride>,
) -> Result<PairParams, SlotError> {
    let normal_spec = match ov.and_then(|o| o.normal) {
        Some(n) => n,
        None => match (a.normal, b.normal) {
            (NormalSpec::Linear { k_n: x }, NormalSpec::Linear { k_n: y }) => NormalSpec::Linear {
                k_n: harmonic(x, y),
            },
            (NormalSpec::LinearClamped { k_n: x }, NormalSpec::LinearClamped { k_n: y }) => {
                NormalSpec::LinearClamped {
                    k_n: harmonic(x, y),
                }
            }
            _ => return Err((
                "normal",
                "the two materials use different normal laws; add a `pairs` entry with `normal`"
                    .into(),
            )),
        },
    };
    let (normal, k_n) = match normal_spec {
        NormalSpec::Linear { k_n } => (NormalLaw::Linear, k_n),
        NormalSpec::LinearClamped { k_n } => (NormalLaw::LinearClamped, k_n),
    };
    let damping_spec = match ov.and_then(|o| o.damping) {
        Some(d) => d,
        None => match (a.damping, b.damping) {
            (DampingSpec::Undamped, DampingSpec::Undamped) => DampingSpec::Undamped,
            (DampingSpec::Coefficient(x), DampingSpec::Coefficient(y)) => {
                DampingSpec::Coefficient(arithmetic(x, y))
            }
            (DampingSpec::Restitution(x), DampingSpec::Restitution(y)) => {
                DampingSpec::Restitution(geometric(x, y))
            }
            _ => {
                return Err((
                    "damping",
                    "the two materials give damping in different forms; add a `pairs` entry with `damping`".into(),
                ));
            }
        },
    };
    let damping = match damping_spec {
        DampingSpec::Undamped => Damping::Coefficient(0.0),
        DampingSpec::Coefficient(c) => Damping::Coefficient(c),
        DampingSpec::Restitution(e) => Damping::Restitution {
            e,
            factor: restitution_factor(e),
        },
    };
    let tangential_spec = match ov.and_then(|o| o.tangential) {
        Some(t) => t,
        None => {
            match (a.tangential, b.tangential) {
                (
                    TangentialSpec::Spring {
                        mu_s: m1,
                        k_t: k1,
                        c_t: c1,
                        slip_reset: b1,
                        frame: f1,
                    },
                    TangentialSpec::Spring {
                        mu_s: m2,
                        k_t: k2,
                        c_t: c2,
                        slip_reset: b2,
                        frame: f2,
                    },
                ) => {
                    if f1 != f2 {
                        return Err(("tangential", "the two materials keep the tangential spring in the tangent plane differently (`frame`); add a `pairs` entry".into()));
                    }
                    let kt1 = k1.unwrap_or(2.0 / 7.0 * a.normal.k_n());
                    let kt2 = k2.unwrap_or(2.0 / 7.0 * b.normal.k_n());
                    TangentialSpec::Spring {
                    mu_s: geometric(m1, m2),
                    k_t: Some(harmonic(kt1, kt2)),
                    c_t: match (c1, c2) {
                        (Some(x), Some(y)) => Some(arithmetic(x, y)),
                        (None, None) => None,
                        _ => return Err(("tangential", "one material gives c_t and the other does not; add a `pairs` entry".into())),
                    },
                    slip_reset: arithmetic(b1, b2),
                    frame: f1,
                }
                }
                _ => TangentialSpec::Frictionless,
            }
        }
    };
    let tangential = match tangential_spec {
        TangentialSpec::Frictionless => None,
        TangentialSpec::Spring {
            mu_s,
            k_t,
            c_t,
            slip_reset,
            frame,
        } => Some(Tangential {
            k_t: k_t.unwrap_or(2.0 / 7.0 * k_n),
            c_t,
            mu_s,
            slip_reset,
            frame,
        }),
    };
    let rolling_spec = match ov.and_then(|o| o.rolling) {
        Some(r) => r,
        None => match (a.rolling, b.rolling) {
            (RollingSpec::None, _) | (_, RollingSpec::None) => RollingSpec::None,
            (RollingSpec::ConstantTorque { mu_r: x }, RollingSpec::ConstantTorque { mu_r: y }) => {
                RollingSpec::ConstantTorque {
                    mu_r: geometric(x, y),
                }
            }
            (RollingSpec::Beta { mu_r: x, beta: b1 }, RollingSpec::Beta { mu_r: y, beta: b2 }) => {
                RollingSpec::Beta {
                    mu_r: geometric(x, y),
                    beta: arithmetic(b1, b2),
                }
            }
            _ => return Err((
                "rolling",
                "the two materials use different rolling laws; add a `pairs` entry with `rolling`"
                    .into(),
            )),
        },
    };
    let rolling = match rolling_spec {
        RollingSpec::None => Rolling::None,
        RollingSpec::ConstantTorque { mu_r } => Rolling::ConstantTorque { mu_r },
        RollingSpec::Beta { mu_r, beta } => Rolling::Beta { mu_r, beta },
    };
    let twisting_spec = match ov.and_then(|o| o.twisting) {
        Some(t) => t,
        None => match (a.twisting, b.twisting) {
            (TwistingSpec::None, _) | (_, TwistingSpec::None) => TwistingSpec::None,
            (TwistingSpec::ConstantTorque { mu_t: x }, TwistingSpec::ConstantTorque { mu_t: y }) => {
                TwistingSpec::ConstantTorque { mu_t: geometric(x, y) }
            }
            (TwistingSpec::Beta { mu_t: x, beta: b1 }, TwistingSpec::Beta { mu_t: y, beta: b2 }) => {
                TwistingSpec::Beta { mu_t: geometric(x, y), beta: arithmetic(b1, b2) }
            }
            _ => return Err(("twisting", "the two materials use different twisting laws; add a `pairs` entry with `twisting`".into())),
        },
    };
    let twisting = match twisting_spec {
        TwistingSpec::None => Twisting::None,
        TwistingSpec::ConstantTorque { mu_t } => Twisting::ConstantTorque { mu_t },
        TwistingSpec::Beta { mu_t, beta } => Twisting::Beta { mu_t, beta },
    };
    if matches!(twisting, Twisting::Beta { .. }) && tangential.is_none() {
        return Err((
            "twisting",
            "the β twisting law scales with k_t, C_t and μ_s, so it needs a `Spring` tangential law (this pair is frictionless)".into(),
        ));
    }
    let bond = match ov.and_then(|o| o.bond) {
        Some(b) => b,
        None => {
            crate::laws::bond_model::BondModel::mix(&a.bond, &b.bond).map_err(|m| ("bond", m))?
        }
    };
    Ok(PairParams {
        normal,
        k_n,
        damping,
        tangential,
        rolling,
        twisting,
        bond,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn restitution_factor_gives_paper_damping() {
        // Paper beads: k_n = 5.91e4, μ = m/2, C_n = 1.16 ⇒ ε ≈ 0.40.
        let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 2.4e-3f64.powi(3);
        let p = PairParams {
            normal: NormalLaw::Linear,
            k_n: 5.91e4,
            damping: Damping::Coefficient(1.16),
            tangential: None,
            rolling: Rolling::None,
            twisting: Twisting::None,
            bond: Default::default(),
        };
        let e = p.restitution(m / 2.0).unwrap();
        assert!((e - 0.40).abs() < 0.005, "{e}");
        // And the inverse: C_n from ε reproduces ε.
        let q = PairParams {
            damping: Damping::Restitution {
                e,
                factor: restitution_factor(e),
            },
            ..p
        };
        assert!((q.c_n(m / 2.0) - 1.16).abs() < 1e-12);
    }
}
