//! The time-step analysis (docs/physics.md §4): for every material pair
//! that can meet (and every bond), the collision time, the steps per
//! collision at the chosen step and the predicted maximum overlap against
//! the guards; plus the rows systems add (self-gravity's dynamical time).
//! `sinter check` prints it and `dt: Auto`/`Staged` resolve their step from
//! it. Not a scheduled system: like `assemble`, it reads the scene and asks
//! the systems, which the engine never does; the engine gets the result
//! ([`DtAnalysis`]) and the rung arithmetic stays in `engine::timestep`.

use crate::engine::schedule::Collides;
use crate::engine::timestep::{DtAnalysis, PairReport, RowKind};
use crate::scene::Built;
use crate::scene::schema::{DtSpec, Scene};

/// Analyse the scene and resolve its time step.
pub fn analyse(scene: &Scene, built: &Built) -> DtAnalysis {
    let rows = rows_for(scene, built);
    finish(scene, built, rows)
}

/// One row per material pair that can meet (and one for the stiffest bond).
fn rows_for(scene: &Scene, built: &Built) -> Vec<PairReport> {
    let m = &built.materials;
    let nm = m.len();
    let collides = |c: Collides| scene.effects.iter().any(|e| e.collides().contains(&c));
    let contact = collides(Collides::Particles);
    let walls = collides(Collides::Walls);
    let g = scene
        .effects
        .iter()
        .find_map(|e| match e {
            crate::scene::schema::Effect::Gravity(s) => Some(s.g.length()),
            _ => None,
        })
        .unwrap_or(0.0);
    // Per material: smallest mass and radius, fastest particle, and the height span for free fall.
    let mut min_mass = vec![f64::INFINITY; nm];
    let mut min_r = vec![f64::INFINITY; nm];
    let mut max_v = vec![0.0f64; nm];
    let mut present = vec![false; nm];
    let mut count = vec![0usize; nm];
    let (mut zlo, mut zhi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in &built.particles {
        let k = p.material as usize;
        present[k] = true;
        count[k] += 1;
        min_mass[k] = min_mass[k].min(p.mass);
        min_r[k] = min_r[k].min(p.radius);
        let v = match p.motion {
            crate::engine::components::Motion::Prescribed { velocity, .. } => velocity.length(),
            _ => p.velocity.length(),
        };
        max_v[k] = max_v[k].max(v);
        zlo = zlo.min(p.position.z - p.radius);
        zhi = zhi.max(p.position.z + p.radius);
    }
    let fall = if g > 0.0 && zhi > zlo {
        (2.0 * g * (zhi - zlo)).sqrt()
    } else {
        0.0
    };
    let layers = if zhi > zlo {
        let rmin = min_r.iter().copied().fold(f64::INFINITY, f64::min);
        ((zhi - zlo) / (2.0 * rmin)).ceil().max(1.0)
    } else {
        1.0
    };
    let max_mass = built.particles.iter().map(|p| p.mass).fold(0.0, f64::max);
    let mut rows = Vec::new();
    if contact {
        for a in 0..nm {
            for b in a..nm {
                // A like pair needs two particles of the material.
                if !present[a] || !present[b] || (a == b && count[a] < 2) {
                    continue;
                }
                let p = m.params(a as u16, b as u16);
                let mu = min_mass[a] * min_mass[b] / (min_mass[a] + min_mass[b]);
                let r = min_r[a] * min_r[b] / (min_r[a] + min_r[b]);
                let v = max_v[a] + max_v[b] + fall;
                let load = max_mass * g * layers;
                rows.push(row(
                    format!("{}–{}", m.names[a], m.names[b]),
                    p,
                    mu,
                    r,
                    v,
                    load,
                    min_r[a].min(min_r[b]),
                ));
            }
        }
    }
    if walls {
        for (wi, w) in built.walls.iter().enumerate() {
            let ws = scene.walls.get(wi);
            for a in 0..nm {
                if !present[a] {
                    continue;
                }
                let p = m.params(a as u16, w.material);
                let mu = min_mass[a];
                let v = max_v[a] + w.velocity.length() + fall;
                let load = ws.and_then(|s| s.load).unwrap_or(max_mass * g * layers);
                rows.push(row(
                    format!("{}–wall {}", m.names[a], w.name),
                    p,
                    mu,
                    min_r[a],
                    v,
                    load,
                    min_r[a],
                ));
            }
        }
    }
    if !built.bonds.is_empty() {
        let mass: std::collections::BTreeMap<u64, (f64, u16, f64)> = built
            .particles
            .iter()
            .map(|p| (p.id, (p.mass, p.material, p.radius)))
            .collect();
        let mut worst: Option<(f64, f64, f64, f64)> = None;
        for b in &built.bonds {
            let (ma, mata, ra) = mass[&b.a];
            let (mb, matb, rb) = mass[&b.b];
            // Near ρ₀ a bonded pair is the contact spring and the bond spring
            // in parallel (docs/physics.md §5).
            let x0 = ra + rb - b.rho0;
            let k_n = m
                .params(mata, matb)
                .stiffness(x0.max(0.0), ra * rb / (ra + rb));
            let k_eff = k_n + b.youngs * b.area / b.z;
            let mu = ma * mb / (ma + mb);
            let tau = std::f64::consts::PI * (mu / k_eff).sqrt();
            if worst.is_none_or(|w| tau < w.2) {
                worst = Some((k_eff, mu, tau, ra.min(rb)));
            }
        }
        if let Some((k, mu, tau, _r)) = worst {
            rows.push(PairReport {
                pair: "bonds (k_eff)".into(),
                k,
                mu,
                tau,
                steps_per_collision: 0.0,
                approach_speed: 0.0,
                overlap_kinetic: 0.0,
                load: 0.0,
                overlap_load: 0.0,
                overlap_fraction: 0.0,
                kind: RowKind::Collision,
            });
        }
    }
    rows.extend(crate::systems::self_gravity::dt_row(scene, built));
    rows
}

fn finish(scene: &Scene, built: &Built, mut rows: Vec<PairReport>) -> DtAnalysis {
    let tau_min = rows.iter().map(|r| r.tau).fold(f64::INFINITY, f64::min);
    let dt = match scene.run.dt {
        DtSpec::Fixed(h) => h,
        DtSpec::Auto {
            steps_per_collision,
        }
        | DtSpec::Staged {
            steps_per_collision,
        } => {
            if tau_min.is_finite() {
                tau_min / steps_per_collision
            } else {
                // Nothing can collide: any step resolves the motion; take one
                // thousandth of the run so outputs still have resolution.
                match scene.run.duration {
                    crate::scene::schema::Span::Time(t) => t / 1000.0,
                    crate::scene::schema::Span::Steps(_) => 1e-6,
                }
            }
        }
    };
    let mut warnings = Vec::new();
    let mut errors = Vec::new();
    for r in &mut rows {
        r.steps_per_collision = r.tau / dt;
        if r.kind == RowKind::Dynamical {
            // An orbit resolved coarsely drifts; it does not blow up like a stiff contact.
            if r.steps_per_collision < 20.0 {
                warnings.push(format!(
                    "{}: {:.1} steps per dynamical time (τ = {:.3e} s, dt = {:.3e} s); orbits and collapses want ≥ 20, 50 recommended",
                    r.pair, r.steps_per_collision, r.tau, dt
                ));
            }
            continue;
        }
        if r.steps_per_collision < 5.0 {
            let msg = format!(
                "{}: {:.2} steps per collision (τ = {:.3e} s, dt = {:.3e} s); at least 5 are needed, 50 recommended{}",
                r.pair,
                r.steps_per_collision,
                r.tau,
                dt,
                if r.steps_per_collision < std::f64::consts::FRAC_PI_2 {
                    " — above the leapfrog stability limit ω h = 2"
                } else {
                    ""
                }
            );
            if scene.run.allow_coarse_dt {
                warnings.push(msg + " (allowed by `run.allow_coarse_dt`)");
            } else {
                errors.push(msg + "; set `run.allow_coarse_dt: true` to run anyway");
            }
        } else if r.steps_per_collision < 20.0 {
            warnings.push(format!(
                "{}: only {:.1} steps per collision; 20 is the bare minimum for accuracy, 50 recommended",
                r.pair, r.steps_per_collision
            ));
        }
        let gd = &scene.guards;
        if !r.overlap_fraction.is_finite() {
            errors.push(format!(
                "{}: the predicted overlap is not finite (approach speed {:e} m/s, k = {:e} N/m): the stiffness is far too low for this speed",
                r.pair, r.approach_speed, r.k
            ));
        } else if r.overlap_fraction > gd.stop {
            warnings.push(format!(
                "{}: predicted overlap {:.0} % of the smaller radius exceeds the stop guard ({:.0} %): stiffen this pair",
                r.pair,
                100.0 * r.overlap_fraction,
                100.0 * gd.stop
            ));
        } else if r.overlap_fraction > gd.severe {
            warnings.push(format!(
                "{}: predicted overlap {:.1} % of the smaller radius exceeds {:.0} %",
                r.pair,
                100.0 * r.overlap_fraction,
                100.0 * gd.severe
            ));
        }
    }
    // The coarse step of a staged run: the same rule without the projectiles.
    let coarse_dt = match scene.run.dt {
        DtSpec::Staged {
            steps_per_collision,
        } => {
            let mut b = built.clone();
            b.particles.retain(|p| !p.projectile);
            let tau = rows_for(scene, &b)
                .iter()
                .map(|r| r.tau)
                .fold(f64::INFINITY, f64::min);
            Some(if tau.is_finite() {
                (tau / steps_per_collision).max(dt)
            } else {
                dt
            })
        }
        _ => None,
    };
    DtAnalysis {
        dt,
        coarse_dt,
        adaptive: crate::systems::self_gravity::adaptive_eta(scene),
        rows,
        warnings,
        errors,
    }
}

/// One contact pair's row: the law's collision time at the scene's
/// approach speed (or static load), its peak overlaps, and the stiffness at
/// the larger of them.
fn row(
    pair: String,
    p: &crate::laws::materials::PairParams,
    mu: f64,
    r: f64,
    v: f64,
    load: f64,
    rmin: f64,
) -> PairReport {
    let ok = p.normal.peak_overlap(mu, r, v);
    let ol = p.normal.load_overlap(load, r);
    PairReport {
        pair,
        k: p.stiffness(ok.max(ol), r),
        mu,
        tau: p.collision_time(mu, r, v, load),
        steps_per_collision: 0.0,
        approach_speed: v,
        overlap_kinetic: ok,
        load,
        overlap_load: ol,
        overlap_fraction: ok.max(ol) / rmin,
        kind: RowKind::Collision,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows_with(effects: &str) -> Vec<String> {
        let text = std::fs::read_to_string("scenes/two_beads.ron")
            .unwrap()
            .replace("effects: [Contact]", &format!("effects: [{effects}]"));
        let loaded =
            crate::scene::load_str(std::path::Path::new("two_beads.ron"), &text, &[]).unwrap();
        analyse(&loaded.scene, &loaded.built)
            .rows
            .into_iter()
            .map(|r| r.pair)
            .collect()
    }

    /// The pair rows come from the effects' declared collisions, not from
    /// any effect's name: an effect that declares none adds no row.
    #[test]
    fn only_effects_that_declare_particle_collisions_add_pair_rows() {
        use crate::scene::schema::Effect;
        assert_eq!(rows_with("Contact"), vec!["glass–glass"]);
        assert!(rows_with("Gravity(g: (0.0, 0.0, -9.81))").is_empty());
        let declaring: Vec<&str> = Effect::all_names()
            .iter()
            .copied()
            .filter(|n| {
                crate::scene::parse::<Effect>(std::path::Path::new("e.ron"), n)
                    .is_ok_and(|e| e.collides().contains(&Collides::Particles))
            })
            .collect();
        assert_eq!(declaring, vec!["Contact"]);
    }
}
