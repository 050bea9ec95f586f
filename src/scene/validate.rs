//! Value checks that serde cannot express: ranges, finiteness, names that
//! must exist, effects that must go together. Each failure names the field
//! and the valid range; all are reported at once.

use super::Locator;
use super::schema::*;
use crate::engine::error::{SceneError, SceneIssue};
use crate::io::num::Num;

/// Largest length accepted anywhere \[m\]: r³ and r² of it stay finite.
pub const MAX_LENGTH: f64 = 1e100;

/// Collects problems as (path, message).
#[derive(Default)]
pub struct Checks {
    pub found: Vec<(String, String)>,
}

impl Checks {
    pub fn fail(&mut self, path: impl Into<String>, msg: impl Into<String>) {
        self.found.push((path.into(), msg.into()));
    }
    pub fn finite(&mut self, path: &str, v: f64) -> bool {
        if v.is_finite() {
            true
        } else {
            self.fail(path, format!("must be a finite number, got {}", Num(v)));
            false
        }
    }
    pub fn positive(&mut self, path: &str, v: f64, unit: &str) {
        if self.finite(path, v) && v <= 0.0 {
            self.fail(path, format!("must be > 0 {unit}, got {}", Num(v)));
        }
    }
    /// A length that also keeps areas, volumes and masses finite.
    pub fn length(&mut self, path: &str, v: f64) {
        self.positive(path, v, "m");
        if v.is_finite() && v > MAX_LENGTH {
            self.fail(path, format!("{} m is too large: lengths must be at most {MAX_LENGTH:e} m (its cube must stay finite)", Num(v)));
        }
    }
    pub fn non_negative(&mut self, path: &str, v: f64, unit: &str) {
        if self.finite(path, v) && v < 0.0 {
            self.fail(path, format!("must be ≥ 0 {unit}, got {}", Num(v)));
        }
    }
    pub fn in_range(&mut self, path: &str, v: f64, lo: f64, hi: f64, lo_open: bool) {
        if !self.finite(path, v) {
            return;
        }
        let ok = if lo_open { v > lo } else { v >= lo } && v <= hi;
        if !ok {
            let l = if lo_open { "(" } else { "[" };
            self.fail(
                path,
                format!("must be in {l}{}, {}], got {}", Num(lo), Num(hi), Num(v)),
            );
        }
    }
    pub fn vec(&mut self, path: &str, v: glam::DVec3) -> bool {
        if v.is_finite() {
            true
        } else {
            self.fail(
                path,
                format!(
                    "must be finite, got ({}, {}, {})",
                    Num(v.x),
                    Num(v.y),
                    Num(v.z)
                ),
            );
            false
        }
    }
    pub fn nonzero_vec(&mut self, path: &str, v: glam::DVec3) {
        if self.vec(path, v) {
            let l = v.length();
            if l == 0.0 {
                self.fail(path, "must be a non-zero vector");
            } else if !l.is_finite() {
                self.fail(path, "is too large: its length is not finite, so it cannot be normalised; give a direction with moderate components, e.g. (0, 0, 1)");
            }
        }
    }
    pub fn into_error(self, loc: &Locator) -> Result<(), SceneError> {
        if self.found.is_empty() {
            return Ok(());
        }
        Err(SceneError {
            issues: self
                .found
                .into_iter()
                .map(|(p, m)| loc.issue(&p, m))
                .collect::<Vec<SceneIssue>>(),
        })
    }
}

fn span(c: &mut Checks, path: &str, s: &Span) {
    match *s {
        Span::Time(t) => c.positive(path, t, "s"),
        Span::Steps(n) => {
            if n == 0 {
                c.fail(path, "must be at least 1 step");
            }
        }
    }
}

/// A slot's own parameter checks, located at `path.field`.
fn slot(c: &mut Checks, path: &str, problems: Vec<(&'static str, String)>) {
    for (field, msg) in problems {
        if field.is_empty() {
            c.fail(path.to_string(), msg);
        } else {
            c.fail(format!("{path}.{field}"), msg);
        }
    }
}

pub fn dist(c: &mut Checks, path: &str, d: &Dist, positive: bool) {
    match *d {
        Dist::Fixed(v) => {
            if positive {
                c.positive(path, v, "")
            } else {
                c.finite(path, v);
            }
        }
        Dist::Gaussian {
            mean,
            std,
            min,
            max,
        } => {
            c.finite(&format!("{path}.mean"), mean);
            c.non_negative(&format!("{path}.std"), std, "");
            c.finite(&format!("{path}.min"), min);
            c.finite(&format!("{path}.max"), max);
            if min > max {
                c.fail(
                    path,
                    format!("`min` ({}) must not exceed `max` ({})", Num(min), Num(max)),
                );
            } else if std > 0.0 && (min > mean + 5.0 * std || max < mean - 5.0 * std) {
                c.fail(
                    path,
                    "the truncation interval lies more than 5 σ from the mean: almost no draw would land in it",
                );
            } else if std == 0.0 && (mean < min || mean > max) {
                c.fail(path, "with std 0 the mean must lie within [min, max]");
            }
            if positive && min <= 0.0 {
                c.fail(
                    format!("{path}.min"),
                    format!("must be > 0 (this quantity is positive), got {}", Num(min)),
                );
            }
        }
    }
}

pub fn scene(s: &Scene, loc: &Locator) -> Result<(), SceneError> {
    let mut c = Checks::default();
    span(&mut c, "run.duration", &s.run.duration);
    match s.run.dt {
        DtSpec::Fixed(h) => c.positive("run.dt", h, "s"),
        DtSpec::Auto {
            steps_per_collision,
        }
        | DtSpec::Staged {
            steps_per_collision,
        } => c.in_range(
            "run.dt.steps_per_collision",
            steps_per_collision,
            1.0,
            1e9,
            false,
        ),
    }
    for (name, v) in [
        ("run.output_interval", &s.run.output_interval),
        ("run.log_interval", &s.run.log_interval),
        ("run.checkpoint_every", &s.run.checkpoint_every),
    ] {
        if let Some(v) = v {
            span(&mut c, name, v);
        }
    }
    if let Some(StopRule::WallForceDrop {
        wall,
        min_force,
        fraction,
    }) = &s.run.stop_when
    {
        c.positive("run.stop_when.min_force", *min_force, "N");
        c.in_range("run.stop_when.fraction", *fraction, 0.0, 1.0, true);
        let names: Vec<String> = s
            .walls
            .iter()
            .enumerate()
            .map(|(i, w)| w.name.clone().unwrap_or_else(|| format!("wall{i}")))
            .collect();
        if !names.contains(wall) {
            c.fail(
                "run.stop_when.wall",
                format!("no wall named \"{wall}\"; walls are: {}", names.join(", ")),
            );
        }
    }
    if let Some(StopRule::FragmentsSeparated { quiet, min_time }) = s.run.stop_when {
        c.positive("run.stop_when.quiet", quiet, "s");
        c.non_negative("run.stop_when.min_time", min_time, "s");
    }
    if s.materials.is_empty() {
        c.fail("materials", "at least one material is needed");
    }
    for (name, m) in &s.materials {
        let p = super::ron_cst::display_path(&[
            super::ron_cst::PathSeg::Field("materials".into()),
            super::ron_cst::PathSeg::Key(name.clone()),
        ]);
        c.positive(&format!("{p}.density"), m.density, "kg/m³");
        slot(&mut c, &format!("{p}.normal"), m.normal.problems());
        slot(&mut c, &format!("{p}.damping"), m.damping.problems());
        slot(&mut c, &format!("{p}.tangential"), m.tangential.problems());
        slot(&mut c, &format!("{p}.rolling"), m.rolling.problems());
        slot(&mut c, &format!("{p}.twisting"), m.twisting.problems());
        slot(&mut c, &format!("{p}.bond"), m.bond.problems());
    }
    for (i, o) in s.pairs.iter().enumerate() {
        let p = format!("pairs[{i}]");
        if let Some(n) = &o.normal {
            slot(&mut c, &format!("{p}.normal"), n.problems());
        }
        if let Some(d) = &o.damping {
            slot(&mut c, &format!("{p}.damping"), d.problems());
        }
        if let Some(t) = &o.tangential {
            slot(&mut c, &format!("{p}.tangential"), t.problems());
        }
        if let Some(r) = &o.rolling {
            slot(&mut c, &format!("{p}.rolling"), r.problems());
        }
        if let Some(t) = &o.twisting {
            slot(&mut c, &format!("{p}.twisting"), t.problems());
        }
        if let Some(b) = &o.bond {
            slot(&mut c, &format!("{p}.bond"), b.problems());
        }
        for (j, o2) in s.pairs.iter().enumerate().take(i) {
            let same = (o.materials.0 == o2.materials.0 && o.materials.1 == o2.materials.1)
                || (o.materials.0 == o2.materials.1 && o.materials.1 == o2.materials.0);
            if same {
                c.fail(
                    format!("{p}.materials"),
                    format!("this material pair is already given by pairs[{j}]"),
                );
            }
        }
    }
    c.in_range("neighbour.skin", s.neighbour.skin, 0.0, 10.0, true);
    let g = &s.guards;
    c.in_range("guards.warn", g.warn, 0.0, 10.0, true);
    c.in_range("guards.severe", g.severe, 0.0, 10.0, true);
    c.in_range("guards.stop", g.stop, 0.0, 10.0, true);
    if g.warn > g.severe || g.severe > g.stop {
        c.fail(
            "guards",
            format!(
                "need warn ≤ severe ≤ stop, got {} / {} / {}",
                g.warn, g.severe, g.stop
            ),
        );
    }
    // Every number an effect takes must be finite. Checked here, before the
    // time-step analysis, so `g: (0, 0, inf)` is blamed on `g`, not on `run.dt`.
    for (i, e) in s.effects.iter().enumerate() {
        for (path, v) in non_finite_numbers(e) {
            c.fail(
                format!("effects[{i}]{path}"),
                format!("must be a finite number, got {v}"),
            );
        }
    }
    output(&mut c, &s.output, loc);
    // Effects: each at most once; dependent data needs its effect.
    let mut seen: Vec<usize> = Vec::new();
    for (i, e) in s.effects.iter().enumerate() {
        let o = e.order();
        if seen.contains(&o) {
            c.fail(format!("effects[{i}]"), "this effect is already listed");
        }
        seen.push(o);
    }
    let has = |name: &str| {
        s.effects.iter().any(|e| {
            Effect::all_names()
                .get(e.order())
                .is_some_and(|n| *n == name)
        })
    };
    if !s.walls.is_empty() && !has("WallContact") {
        c.fail(
            "effects",
            "the scene defines walls but does not name `WallContact`: add it to `effects` (walls would have no effect)",
        );
    }
    let materials: Vec<&String> = s.materials.keys().collect();
    let known = |m: &str| s.materials.contains_key(m);
    let list = materials
        .iter()
        .map(|m| m.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    let mut names: Vec<String> = Vec::new();
    for (i, b) in s.bodies.iter().enumerate() {
        let p = format!("bodies[{i}]");
        let name = b.name.clone().unwrap_or_else(|| format!("body{i}"));
        if names.contains(&name) {
            c.fail(
                format!("{p}.name"),
                format!("body name \"{name}\" is used twice"),
            );
        }
        names.push(name);
        if let Some(m) = &b.material
            && !known(m)
        {
            c.fail(
                format!("{p}.material"),
                format!("unknown material \"{m}\"; materials are: {list}"),
            );
        }
        c.vec(&format!("{p}.offset"), b.offset);
        c.vec(&format!("{p}.velocity"), b.velocity);
        c.vec(&format!("{p}.angular_velocity"), b.angular_velocity);
        if let Some((axis, angle)) = b.rotate {
            c.nonzero_vec(&format!("{p}.rotate"), axis);
            c.finite(&format!("{p}.rotate"), angle);
        }
        c.in_range(&format!("{p}.contract"), b.contract, 0.0, 0.5, false);
        c.in_range(&format!("{p}.mass_scale"), b.mass_scale, 0.0, 1e12, true);
        match b.motion {
            MotionSpec::Prescribed { velocity, spin } => {
                c.vec(&format!("{p}.motion.velocity"), velocity);
                c.vec(&format!("{p}.motion.spin"), spin);
            }
            MotionSpec::Free | MotionSpec::Fixed { .. } => {}
        }
        let sp = format!("{p}.source");
        match &b.source {
            BodySource::Spheres(list_s) => {
                if list_s.is_empty() {
                    c.fail(&sp, "an empty body: give at least one sphere");
                }
                for (k, sph) in list_s.iter().enumerate() {
                    let q = format!("{sp}[{k}]");
                    c.vec(&format!("{q}.position"), sph.position);
                    c.length(&format!("{q}.radius"), sph.radius);
                    c.vec(&format!("{q}.velocity"), sph.velocity);
                    c.vec(&format!("{q}.angular_velocity"), sph.angular_velocity);
                    if let Some(m) = sph.mass {
                        c.positive(&format!("{q}.mass"), m, "kg");
                    }
                    match (&sph.material, &b.material) {
                        (Some(m), _) if !known(m) => c.fail(
                            format!("{q}.material"),
                            format!("unknown material \"{m}\"; materials are: {list}"),
                        ),
                        (None, None) => c.fail(
                            format!("{q}.material"),
                            "no material: give one here or on the body",
                        ),
                        _ => {}
                    }
                }
            }
            BodySource::Lattice(l) => {
                c.length(&format!("{sp}.radius"), l.radius);
                c.vec(&format!("{sp}.origin"), l.origin);
                if l.counts.0 == 0 || l.counts.1 == 0 || l.counts.2 == 0 {
                    c.fail(
                        format!("{sp}.counts"),
                        "every count must be at least 1 (an empty body)",
                    );
                }
                if let Some(sv) = l.spacing {
                    c.length(&format!("{sp}.spacing"), sv);
                }
                c.in_range(&format!("{sp}.jitter"), l.jitter, 0.0, 1.0, false);
                if b.material.is_none() {
                    c.fail(
                        format!("{p}.material"),
                        "a lattice needs the body's `material`",
                    );
                }
            }
            BodySource::RandomPacking(pk) => {
                if pk.count == 0 {
                    c.fail(format!("{sp}.count"), "must be at least 1 (an empty body)");
                }
                match pk.radius {
                    RadiusDist::Fixed(r) => c.length(&format!("{sp}.radius"), r),
                    RadiusDist::Uniform(a, bb) => {
                        c.length(&format!("{sp}.radius"), a);
                        c.length(&format!("{sp}.radius"), bb);
                        if a > bb {
                            c.fail(format!("{sp}.radius"), "Uniform(min, max) needs min ≤ max");
                        }
                    }
                }
                if c.vec(&format!("{sp}.min"), pk.min) && c.vec(&format!("{sp}.max"), pk.max) {
                    let d = pk.max - pk.min;
                    if !d.is_finite() {
                        c.fail(
                            format!("{sp}.max"),
                            "the box is too large: `max − min` is not finite",
                        );
                    } else if d.x <= 0.0 || d.y <= 0.0 || d.z <= 0.0 {
                        c.fail(
                            format!("{sp}.max"),
                            "every component of `max` must exceed `min`",
                        );
                    }
                }
                c.non_negative(&format!("{sp}.speed"), pk.speed, "m/s");
                if b.material.is_none() {
                    c.fail(
                        format!("{p}.material"),
                        "a packing needs the body's `material`",
                    );
                }
            }
            BodySource::File(f) => {
                if f.trim().is_empty() {
                    c.fail(&sp, "empty body file path");
                }
            }
            BodySource::Csv(f) => {
                if f.trim().is_empty() {
                    c.fail(&sp, "empty CSV file path");
                }
            }
        }
        if let Some(bs) = &b.bonds {
            let q = format!("{p}.bonds");
            if let BondRule::WithinGap(gv) = bs.rule {
                c.non_negative(&format!("{q}.rule"), gv, "m");
                if matches!(bs.limit, LimitSpec::DefaultStrain) && gv > 0.0 {
                    c.fail(
                        format!("{q}.limit"),
                        "bonds made across a gap start beyond the default strain limit (they would break at once): give an explicit `limit`",
                    );
                }
            }
            dist(&mut c, &format!("{q}.youngs"), &bs.youngs, true);
            match &bs.limit {
                LimitSpec::DefaultStrain => {}
                LimitSpec::Strain(d) => dist(&mut c, &format!("{q}.limit"), d, true),
                LimitSpec::Stress(d) => dist(&mut c, &format!("{q}.limit"), d, true),
            }
            match bs.damping {
                BondDampingSpec::Coefficient(g) => {
                    c.non_negative(&format!("{q}.damping"), g, "kg/s")
                }
                BondDampingSpec::CriticalFraction(f) => {
                    c.non_negative(&format!("{q}.damping"), f, "")
                }
            }
            if !has("Cohesion") {
                c.fail(&q, "bonds need the `Cohesion` effect: add it to `effects`");
            }
        }
    }
    for (i, w) in s.walls.iter().enumerate() {
        let p = format!("walls[{i}]");
        super::wall_shape::check(&mut c, &p, w);
        if !known(&w.material) {
            c.fail(
                format!("{p}.material"),
                format!("unknown material \"{}\"; materials are: {list}", w.material),
            );
        }
    }
    for (i, pr) in s.projectiles.iter().enumerate() {
        let p = format!("projectiles[{i}]");
        if !known(&pr.material) {
            c.fail(
                format!("{p}.material"),
                format!(
                    "unknown material \"{}\"; materials are: {list}",
                    pr.material
                ),
            );
        }
        c.length(&format!("{p}.radius"), pr.radius);
        if let Some(m) = pr.mass {
            c.positive(&format!("{p}.mass"), m, "kg");
        }
        c.non_negative(&format!("{p}.speed"), pr.speed, "m/s");
        c.nonzero_vec(&format!("{p}.direction"), pr.direction);
        c.nonzero_vec(&format!("{p}.x_axis"), pr.x_axis);
        c.finite(&format!("{p}.aim"), pr.aim.0);
        c.finite(&format!("{p}.aim"), pr.aim.1);
        if let Some(g) = pr.gap {
            c.non_negative(&format!("{p}.gap"), g, "m");
        }
        if !names.contains(&pr.target) {
            c.fail(
                format!("{p}.target"),
                format!(
                    "no body named \"{}\"; bodies are: {}",
                    pr.target,
                    names.join(", ")
                ),
            );
        }
    }
    c.into_error(loc)
}

/// Paths (relative to the value, e.g. `.g[2]`) and texts of the non-finite
/// numbers in a serialisable value: read from its RON form, so this holds
/// for every effect's parameters without knowing their types.
fn non_finite_numbers<T: serde::Serialize>(v: &T) -> Vec<(String, String)> {
    use super::ron_cst::{NodeKind, PathSeg, display_path, parse};
    let Ok(text) = ron::to_string(v) else {
        return Vec::new();
    };
    let Ok(root) = parse(&text) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut stack = vec![(&root, Vec::<PathSeg>::new())];
    while let Some((node, path)) = stack.pop() {
        match &node.kind {
            NodeKind::Number(t) => {
                let bad = t.contains("inf") || t.contains("NaN");
                if bad {
                    let p = display_path(&path);
                    let p = if p.starts_with('[') || p.is_empty() {
                        p
                    } else {
                        format!(".{p}")
                    };
                    out.push((p, t.clone()));
                }
            }
            NodeKind::Struct { fields, .. } => {
                for f in fields.iter().rev() {
                    let mut q = path.clone();
                    q.push(PathSeg::Field(f.name.clone()));
                    stack.push((&f.value, q));
                }
            }
            NodeKind::Tuple { items, .. } | NodeKind::List(items) => {
                // A one-item wrapper (`Some(x)`) is looked through by paths.
                let wrapper =
                    matches!(&node.kind, NodeKind::Tuple { name: Some(_), .. }) && items.len() == 1;
                for (k, it) in items.iter().enumerate().rev() {
                    let mut q = path.clone();
                    if !wrapper {
                        q.push(PathSeg::Index(k));
                    }
                    stack.push((it, q));
                }
            }
            _ => {}
        }
    }
    out
}

/// `output`: file names stay inside the run directory and clear of the
/// run's own files; an experiment file is a readable fragment table.
fn output(c: &mut Checks, o: &OutputSpec, loc: &Locator) {
    if let Some(name) = &o.body_file
        && let Err(e) = crate::io::paths::output_name(name)
    {
        c.fail("output.body_file", format!("\"{name}\" {e}"));
    }
    if let Some(exp) = &o.experiment {
        let path = crate::io::paths::scene_relative(&loc.file, exp);
        if let Err(e) = crate::io::paths::open_regular(&path) {
            c.fail(
                "output.experiment",
                format!(
                    "{}: {e} (the path is relative to the scene file)",
                    path.display()
                ),
            );
        } else if let Err(e) = crate::analysis::read_experiment_fragments(&path) {
            c.fail("output.experiment", e.to_string());
        }
    }
}
