//! Materials and the per-material-pair law table.
//!
//! Contact parameters belong to a *pair* of materials (bead–bead,
//! bead–projectile, bead–wall …). Each material names one law per slot; an
//! unlike pair mixes them by each law's own rule (in the law's file), and
//! any slot can be replaced by an explicit `pairs` entry. The table is
//! resolved once at load, so the contact kernel only indexes it.
//!
//! Slots resolve in the order the laws depend on each other: normal, then
//! damping (its constant reads the normal law's stiffness), tangential (a
//! spring's default k_t is 2/7 of the normal one, Mindlin reads the moduli),
//! rolling, twisting (β twisting scales with the tangential law), bond. A
//! law that cannot mix (two different laws, `Spring` without k_t on a Hertz
//! pair, …) names the slot, and the scene loader locates the error at the
//! material's (or the `pairs` entry's) line:column.

use crate::laws::bond_model::BondModel;
use crate::laws::damping::{Damping, DampingSpec};
use crate::laws::normal::{Normal, NormalSpec};
use crate::laws::rolling::{Rolling, RollingSpec};
use crate::laws::slot::MixCtx;
use crate::laws::tangential::{Tangential, TangentialSpec};
use crate::laws::twisting::{Twisting, TwistingSpec};
use serde::{Deserialize, Serialize};

/// A material: one variant per contact-model slot (normal, damping,
/// tangential, rolling, twisting) plus its density.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Density \[kg/m³\].
    pub density: f64,
    /// Normal elastic law.
    pub normal: NormalSpec,
    /// Normal dashpot. Default `Undamped`.
    #[serde(default)]
    pub damping: DampingSpec,
    /// Tangential law. Default `Frictionless`.
    #[serde(default)]
    pub tangential: TangentialSpec,
    /// Rolling resistance. Default `None`.
    #[serde(default)]
    pub rolling: RollingSpec,
    /// Twisting resistance. Default `None`.
    #[serde(default)]
    pub twisting: TwistingSpec,
    /// How bonds between particles of this material fail in shear and what
    /// a break leaves (`crate::laws::bond_model`). Default: the paper's
    /// reading as sinter has always used it.
    #[serde(default)]
    pub bond: BondModel,
}

/// Parameters for one material pair; each given slot replaces the mixed one.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PairOverride {
    /// The two material names (order does not matter).
    pub materials: (String, String),
    #[serde(default)]
    pub normal: Option<NormalSpec>,
    #[serde(default)]
    pub damping: Option<DampingSpec>,
    #[serde(default)]
    pub tangential: Option<TangentialSpec>,
    #[serde(default)]
    pub rolling: Option<RollingSpec>,
    #[serde(default)]
    pub twisting: Option<TwistingSpec>,
    #[serde(default)]
    pub bond: Option<BondModel>,
}

/// Everything the contact kernel needs for one material pair: one law per slot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairParams {
    pub normal: Normal,
    /// None: undamped.
    pub damping: Option<Damping>,
    /// None: frictionless.
    pub tangential: Option<Tangential>,
    pub rolling: Option<Rolling>,
    pub twisting: Option<Twisting>,
    /// The bond slot: shear rule, what a break leaves, friction across bonds.
    pub bond: BondModel,
    /// η = c_n × the contact's damping scale (stiffness-proportional damping
    /// on a law whose stiffness changes); otherwise η = c_n.
    pub eta_scales: bool,
}

impl PairParams {
    /// The damping constant c_n of a pair of reduced mass `mu` (its η for
    /// laws of constant stiffness) \[kg/s\].
    pub fn c_n(&self, mu: f64) -> f64 {
        self.damping.map_or(0.0, |d| d.prefactor(&self.normal, mu))
    }

    /// The dashpot η at a contact whose normal law reported `damping_scale`.
    #[inline(always)]
    pub fn eta(&self, c_n: f64, damping_scale: f64) -> f64 {
        if self.eta_scales {
            c_n * damping_scale
        } else {
            c_n
        }
    }

    /// Collision time τ \[s\] of a pair of reduced mass `mu` and radius `r`
    /// meeting at `v` (or resting under `load` \[N\]): the time scale a step
    /// must resolve (docs/physics.md §4). The dashpot enters at the peak
    /// overlap.
    pub fn collision_time(&self, mu: f64, r: f64, v: f64, load: f64) -> f64 {
        let x = self
            .normal
            .peak_overlap(mu, r, v)
            .max(self.normal.load_overlap(load, r));
        let scale = if x > 0.0 {
            (self.normal.stiffness_at(x, r) / self.normal.stiffness_ref()).sqrt()
        } else {
            1.0
        };
        let eta = self.eta(self.c_n(mu), scale);
        self.normal.collision_time(mu, r, v, eta, load)
    }

    /// Closed-form restitution of a head-on collision for the unclamped
    /// linear law (None for other laws, or overdamped).
    pub fn restitution(&self, mu: f64) -> Option<f64> {
        let Normal::Linear(l) = self.normal else {
            return None;
        };
        let alpha = self.c_n(mu) / (2.0 * mu);
        let w2 = l.k_n / mu - alpha * alpha;
        (w2 > 0.0).then(|| (-std::f64::consts::PI * alpha / w2.sqrt()).exp())
    }

    /// The normal force on i along n̂ (positive pulls) at overlap `x` and
    /// normal relative speed `un`, dashpot and the law's limit included;
    /// zero when the spheres do not overlap.
    pub fn normal_force_at(&self, c_n: f64, x: f64, r: f64, un: f64) -> f64 {
        if x <= 0.0 {
            return 0.0;
        }
        let scale = if self.eta_scales {
            (self.normal.stiffness_at(x, r) / self.normal.stiffness_ref()).sqrt()
        } else {
            1.0
        };
        self.normal
            .clamp(-self.normal.elastic(x, r) + self.eta(c_n, scale) * un)
    }

    /// A representative normal stiffness at overlap `x` \[N/m\] (k_n for the linear laws).
    pub fn stiffness(&self, x: f64, r: f64) -> f64 {
        self.normal.stiffness_at(x, r)
    }

    pub fn has_rolling(&self) -> bool {
        self.rolling.is_some()
    }
    pub fn has_twisting(&self) -> bool {
        self.twisting.is_some()
    }
    /// Whether a constant-torque rolling or twisting law needs the post-kick impulse pass.
    pub fn needs_impulses(&self) -> bool {
        self.rolling.is_some_and(|r| r.impulse()) || self.twisting.is_some_and(|t| t.impulse())
    }
    /// μ_s of the pair (0 when frictionless).
    pub fn mu_s(&self) -> f64 {
        self.tangential.map_or(0.0, |t| t.mu_s())
    }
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
    /// The longest reach past touching of any pair's normal law at reduced
    /// radius `r` \[m\] (0 without JKR): how far beyond s_i + s_j the
    /// neighbour lists must look so a held contact stays listed. JKR's reach
    /// grows with R* (as R*^{1/3}), so `r` = the largest contact radius
    /// bounds every pair's, walls' (R* = s) included.
    pub fn max_reach(&self, r: f64) -> f64 {
        self.pairs
            .iter()
            .filter(|p| p.normal.holds())
            .map(|p| p.normal.reach(r))
            .fold(0.0, f64::max)
    }
    /// True if any pair satisfies `f`.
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

type SlotError = (&'static str, crate::laws::slot::MixError);

fn mix(
    a: &MaterialSpec,
    b: &MaterialSpec,
    ov: Option<&PairOverride>,
) -> Result<PairParams, SlotError> {
    let normal_specs = match ov.and_then(|o| o.normal.as_ref()) {
        Some(n) => (n, n),
        None => (&a.normal, &b.normal),
    };
    let mut ctx = MixCtx {
        a,
        b,
        normal_specs,
        normal: None,
        tangential: None,
    };
    let normal = match ov.and_then(|o| o.normal.as_ref()) {
        Some(s) => s.pair(&ctx),
        None => NormalSpec::mix(&a.normal, &b.normal, &ctx),
    }
    .map_err(|m| ("normal", m))?
    .expect("the normal slot has no law-less variant");
    ctx.normal = Some(&normal);
    let damping: Option<Damping> = match ov.and_then(|o| o.damping.as_ref()) {
        Some(s) => s.pair(&ctx),
        None => DampingSpec::mix(&a.damping, &b.damping, &ctx),
    }
    .map_err(|m| ("damping", m))?;
    let tangential: Option<Tangential> = match ov.and_then(|o| o.tangential.as_ref()) {
        Some(s) => s.pair(&ctx),
        None => TangentialSpec::mix(&a.tangential, &b.tangential, &ctx),
    }
    .map_err(|m| ("tangential", m))?;
    ctx.tangential = tangential.as_ref();
    let rolling: Option<Rolling> = match ov.and_then(|o| o.rolling.as_ref()) {
        Some(s) => s.pair(&ctx),
        None => RollingSpec::mix(&a.rolling, &b.rolling, &ctx),
    }
    .map_err(|m| ("rolling", m))?;
    let twisting: Option<Twisting> = match ov.and_then(|o| o.twisting.as_ref()) {
        Some(s) => s.pair(&ctx),
        None => TwistingSpec::mix(&a.twisting, &b.twisting, &ctx),
    }
    .map_err(|m| ("twisting", m))?;
    let bond = match ov.and_then(|o| o.bond) {
        Some(b) => b,
        None => BondModel::mix(&a.bond, &b.bond).map_err(|m| ("bond", m))?,
    };
    let eta_scales =
        damping.is_some_and(|d| d.scales_with_stiffness()) && normal.constant_stiffness().is_none();
    Ok(PairParams {
        normal,
        damping,
        tangential,
        rolling,
        twisting,
        bond,
        eta_scales,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn restitution_factor_gives_paper_damping() {
        // Paper beads: k_n = 5.91e4, μ = m/2, C_n = 1.16 ⇒ ε ≈ 0.40.
        let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 2.4e-3f64.powi(3);
        let table = |damping: &str| {
            let text =
                format!("(density: 2500.0, normal: Linear(k_n: 5.91e4), damping: {damping})");
            let spec: MaterialSpec = crate::scene::ron_options().from_str(&text).unwrap();
            MaterialTable::resolve(&[("glass".into(), spec)], &[]).unwrap()
        };
        let p = *table("Coefficient(1.16)").params(0, 0);
        let e = p.restitution(m / 2.0).unwrap();
        assert!((e - 0.40).abs() < 0.005, "{e}");
        // And the inverse: C_n from ε reproduces ε.
        let q = *table(&format!("Restitution({e:?})")).params(0, 0);
        assert!((q.c_n(m / 2.0) - 1.16).abs() < 1e-12);
    }
}
