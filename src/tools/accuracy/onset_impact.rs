//! Part 1c: does the contact-onset scheme change what the 78 m/s impact
//! does? `Step` against `Exact` over aim ensembles of the size of a real
//! aiming error (±0.1 mm), for the scene's own bond reading and for a
//! reading that shatters the target. Impact outcomes are chaotic, so the
//! schemes are compared by their distributions, not run by run.

use std::fmt::Write as _;

use serde_json::json;

use super::impact::{Case, delta_se, ensemble_facts, ensemble_tables_at, fmt_delta};
use super::*;

/// Half-width of the aim jitter per axis [m]: the scale of a real aiming
/// error, large enough that the outcome spreads where the target breaks.
const AIM_SPREAD: f64 = 1e-4;

/// How far apart two ensemble means may be, in standard errors of their
/// difference, and still count as the same: for normally distributed means
/// |z| > 3 happens by chance in 0.3 % of comparisons of one quantity.
pub(super) const SAME_WITHIN_SE: f64 = 3.0;

pub(super) fn part_onset_impact(ctx: &mut Ctx) -> Res<PartOut> {
    let readings: [(&str, Option<(&str, &str)>); 2] = [
        ("the scene's bond reading", None),
        (
            "`after_break: ContactRadiiLater` (on the shipped impact it shatters the target)",
            Some(("materials.glass.bond", "(after_break: ContactRadiiLater)")),
        ),
    ];
    let mut md = String::new();
    let _ = writeln!(
        md,
        "`Step` (the old default) against `Exact` (the default) on `{}` as shipped, \
         and with a broken pair's contact radii applied only after it separates (which shatters the shipped target and so spreads the outcome). \
         The aim is jittered by ±{} on each axis, the same draws for both schemes. \
         The schemes count as the same when every mean (M_lr/M_t, fragments, A) differs by at most {SAME_WITHIN_SE} standard errors of the difference.\n",
        ctx.imp.path.display(),
        super::impact::length_text(AIM_SPREAD),
    );
    let mut facts = Vec::new();
    for (label, edit) in readings {
        let base = match edit {
            None => ctx.imp.text.clone(),
            Some((path, value)) => match ctx.imp.variant(&[(path, value.to_string())]) {
                Ok(t) => t,
                // A user's scene without the material: the scene's own reading still runs.
                Err(e) => {
                    let _ = writeln!(md, "*{label}: not run ({e}).*\n");
                    continue;
                }
            },
        };
        let mut cases = Vec::new();
        for scheme in ["Step", "Exact"] {
            // Named explicitly, so the comparison does not depend on the default.
            let text = super::runs::set_path(&base, "run.contact_onset", scheme)?;
            let runs = ctx.ensemble_jittered(&text, AIM_SPREAD)?;
            cases.push(Case::new(format!("`{scheme}`"), runs));
        }
        let (s, e) = (&cases[0].stats, &cases[1].stats);
        let z = [
            ("M_lr/M_t", delta_se(e.lr, e.n, s.lr, s.n)),
            ("fragments", delta_se(e.count, e.n, s.count, s.n)),
            ("A", delta_se(e.a, e.n, s.a, s.n)),
        ];
        let same = z.iter().all(|(_, z)| z.abs() <= SAME_WITHIN_SE);
        let _ = writeln!(md, "### {label}\n");
        md.push_str(&ensemble_tables_at(&cases, 0, &ctx.imp, AIM_SPREAD));
        let _ = writeln!(
            md,
            "\n`Exact` − `Step` in standard errors of the difference: {}. {}\n",
            z.iter()
                .map(|(n, z)| format!("{n} {}", fmt_delta(*z)))
                .collect::<Vec<_>>()
                .join(", "),
            if same {
                "The distributions agree within their errors."
            } else {
                "**The distributions differ.**"
            }
        );
        facts.push(json!({
            "reading": label,
            "same": same,
            "z": z.iter().map(|(n, z)| json!({ "quantity": n, "z": if z.is_finite() { json!(z) } else { json!(null) } })).collect::<Vec<_>>(),
            "cases": ensemble_facts(&cases, 0),
            "cost_ratio": e.cost_ms / s.cost_ms,
        }));
    }
    Ok(PartOut {
        markdown: md,
        facts: json!({ "jitter": AIM_SPREAD, "readings": facts }),
    })
}
