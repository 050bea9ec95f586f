#!/usr/bin/env python3
"""Writes the recipe and stage scenes of the random 90-bead targets
(docs/target.md, "Random targets").

Run from anywhere: `python3 scenes/target/random/design.py [OUT_DIR]
[--mould-diameter M] [--pours 30,30,30] [--friction build|paper]`. With no
arguments it writes the shipped design next to itself; the options exist to
measure alternatives (docs/target.md lists what they gave). Every number
below is the design; nothing here reads a simulation result.
"""
import argparse
import os

HERE = os.path.dirname(os.path.abspath(__file__))

D = 4.8e-3  # bead diameter [m] (docs/physics.md §7)
R = D / 2
# Inner diameter of the mould [m]. After the 10 % contraction a bead that
# touched the mould wall has its centre at 0.9 (D_m/2 − R) from the mould's
# axis, so the bonded target spans 0.9 (D_m − d) + d across that axis, and
# about 0.4 mm more across the axis through its centre of mass (which a
# random pile misses by a few tenths of a millimetre). 27.2 mm makes that
# D ≈ 25.3 mm, the paper's d/D = 0.19. docs/target.md lists the moulds tried
# (25.3 to 30 mm) and what each gave.
MOULD_D = 27.2e-3
K_MOULD = 5.91e4  # N/m: the beads' own k_n, so the wall is as hard as a bead
POURS = [30, 30, 30]  # beads per pour: "three layers of 30", each settled before the next
POUR_TIME = 0.3  # s per pour: the fall (≤ 70 ms from the top of the region) and settling
SEED = 1

# Glass while pouring (docs/target.md, "Random targets"). `pour`, the
# shipped choice: the paper's sliding friction μ_s = 0.144 (its impact-1
# fit) with little rolling and twisting resistance (0.02), as for smooth
# beads poured into a mould; `build` is the designed target's building
# friction, `paper` the paper's impact-1 values, `none` frictionless: the
# alternatives measured. The last stage ("settle") always uses `build`, to
# stop a bead still rolling on the top of the pile where it is.
FRICTION = {
    "build": "tangential: Spring(mu_s: 0.5, k_t: 1.69e4, c_t: 1.30, slip_reset: 0.9),\n"
    "            rolling: ConstantTorque(mu_r: 0.3),\n"
    "            twisting: ConstantTorque(mu_t: 0.1),",
    "none": "tangential: Frictionless,",
    "pour": "tangential: Spring(mu_s: 0.144, k_t: 1.69e4, c_t: 1.30),\n"
    "            rolling: ConstantTorque(mu_r: 0.02),\n"
    "            twisting: ConstantTorque(mu_t: 0.02),",
    "paper": "tangential: Spring(mu_s: 0.144, k_t: 1.69e4, c_t: 1.30),\n"
    "            rolling: ConstantTorque(mu_r: 0.1),\n"
    "            twisting: ConstantTorque(mu_t: 0.02),",
}
BOND_FRICTION = FRICTION["paper"]


def fill_height(count, mould_d):
    """Length of the region a pour is scattered in: its beads at a loose
    15 % of the cylinder's volume, so random sequential addition places
    them in a few draws each, plus a diameter."""
    import math

    area = math.pi * (mould_d / 2) ** 2
    return round(count * (4 / 3) * math.pi * R**3 / (0.15 * area) + D, 4)


def glass(friction):
    return f"""        "glass": (
            density: 2500.0,
            normal: Linear(k_n: 5.91e4),
            damping: Coefficient(1.16),
            {friction}
        ),"""


def pour_scene(k, n_pours, mould_d, friction, count):
    loads = "" if k == 1 else f'        (name: "pile", material: "glass", source: File("pile{k - 1}.body.ron")),\n'
    onto = "the floor" if k == 1 else f"the pile of pour {k - 1}"
    return f"""// Random target, pour {k}/{n_pours}: {count} beads scattered by the recipe's fill
// above {onto} fall into the mould under gravity and settle.
// Written by design.py; edit that and re-run it rather than this file.
(
    name: "random target: pour {k}/{n_pours}",
    // contact_onset: Step — the shipped body files were made with it; Exact (the
    // default since 2026-12-21) would pack them a little differently.
    run: (contact_onset: Step, duration: Time({POUR_TIME}), dt: Auto(steps_per_collision: 50)),
    materials: {{
{glass(friction)}
    }},
    effects: [
        Contact,
        WallContact,
        // The mould wall (docs/target.md): frictionless, as hard as a bead.
        Mould(radius: {mould_d / 2!r}, k_n: {K_MOULD}, axis: (0.0, 0.0, 1.0), centre: (0.0, 0.0, 0.0)),
        Gravity(g: (0.0, 0.0, -9.81)),
    ],
    bodies: [
{loads}        (name: "fill", material: "glass", source: File("fill{k}.body.ron")),
    ],
    walls: [
        (name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass"),
    ],
    output: (body_file: "pile{k}.body.ron"),
)
"""


SETTLE_TIME = 0.1  # s


def settle_scene(n_pours, mould_d):
    return f"""// Random target, settle: the poured beads, still in the mould on the floor,
// come to rest under the building friction (rolling resistance stops a bead
// that would otherwise roll on the top for ever).
// Written by design.py; edit that and re-run it rather than this file.
(
    name: "random target: settle",
    // contact_onset: Step — the shipped body files were made with it; Exact (the
    // default since 2026-12-21) would pack them a little differently.
    run: (contact_onset: Step, duration: Time({SETTLE_TIME}), dt: Auto(steps_per_collision: 50)),
    materials: {{
{glass(FRICTION["build"])}
    }},
    effects: [
        Contact,
        WallContact,
        Mould(radius: {mould_d / 2!r}, k_n: {K_MOULD}, axis: (0.0, 0.0, 1.0), centre: (0.0, 0.0, 0.0)),
        Gravity(g: (0.0, 0.0, -9.81)),
    ],
    bodies: [
        (name: "pile", material: "glass", source: File("pile{n_pours}.body.ron")),
    ],
    walls: [
        (name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass"),
    ],
    output: (body_file: "settled.body.ron"),
)
"""


def bond_scene(n_pours, stress, settle):
    limit = (
        "Stress(Gaussian(mean: 1.59e6, std: 0.06e6, min: 1.47e6, max: 1.71e6))"
        if stress
        else "DefaultStrain"
    )
    what = (
        "the paper's stress limit, 1.59 ± 0.06 MPa truncated at ±2σ"
        if stress
        else "the default strain limit: a bond breaks when its spheres stop touching"
    )
    product = "target_stress.body.ron" if stress else "target.body.ron"
    return f"""// Random target, bond ({"stress" if stress else "strain"} limit): mould, floor and gravity gone, the
// settled beads move 10 % closer to their centroid and every overlapping pair
// is bonded at equilibrium (docs/physics.md §5), with {what}.
// A short run without gravity checks that the bonded target stays at rest.
// Written by design.py; edit that and re-run it rather than this file.
(
    name: "random target: bond ({"stress" if stress else "strain"} limit)",
    // contact_onset: Step — the shipped body files were made with it; Exact (the
    // default since 2026-12-21) would pack them a little differently.
    run: (contact_onset: Step, duration: Time(0.002), dt: Auto(steps_per_collision: 50), seed: 2013),
    materials: {{
        // The paper's glass; friction of its impact-1 best fit (irrelevant at rest).
{glass(BOND_FRICTION)}
    }},
    effects: [Contact, Cohesion],
    bodies: [
        (
            name: "target",
            material: "glass",
            source: File("{'settled' if settle else f'pile{n_pours}'}.body.ron"),
            contract: 0.1,
            bonds: (
                // Y ~ 4 ± 1 MPa, truncated at ±2σ (docs/target.md, "Truncation bounds").
                youngs: Gaussian(mean: 4.0e6, std: 1.0e6, min: 2.0e6, max: 6.0e6),
                limit: {limit},
            ),
        ),
    ],
    output: (body_file: "{product}"),
)
"""


def recipe(pours, mould_d, stress, settle):
    lines = []
    for k, n in enumerate(pours, 1):
        lines.append(
            f'        (scene: "0{k}_pour{k}.ron", fill: (count: {n}, radius: {R}, height: {fill_height(n, mould_d)}, file: "fill{k}.body.ron")),'
        )
    b = len(pours) + 1
    if settle:
        lines.append(f'        (scene: "0{b}_settle.ron"),')
        b += 1
    lines.append(f'        (scene: "0{b}_bond.ron", centre: true, result: true),')
    if stress:
        lines.append(f'        (scene: "0{b + 1}_bond_stress.ron", centre: true, result: true),')
    body = "\n".join(lines)
    return f"""// Random 90-bead targets (docs/target.md, "Random targets"): beads poured
// into a {mould_d * 1e3:.1f} mm mould in {len(pours)} pour(s) of {"/".join(map(str, pours))}, each settled, then
// contracted by 10 % and bonded. One recipe, one target per seed:
//   sinter build-target scenes/target/random/recipe.ron --set seed=3 --out runs/random/03
// Written by design.py; edit that and re-run it rather than this file.
Recipe(
    name: "random 90-bead target poured into a mould",
    seed: {SEED},
    stages: [
{body}
    ],
)
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out", nargs="?", default=HERE)
    ap.add_argument("--mould-diameter", type=float, default=MOULD_D)
    ap.add_argument("--pours", default=",".join(map(str, POURS)))
    ap.add_argument("--friction", choices=sorted(FRICTION), default="pour")
    ap.add_argument("--no-settle", action="store_true")
    ap.add_argument("--no-stress", action="store_true", help="leave out the stress-limit variant")
    a = ap.parse_args()
    pours = [int(x) for x in a.pours.split(",")]
    assert sum(pours) == 90, "the target has 90 beads"
    os.makedirs(a.out, exist_ok=True)

    def write(name, text):
        with open(os.path.join(a.out, name), "w") as fh:
            fh.write(text)

    for k, n in enumerate(pours, 1):
        write(f"0{k}_pour{k}.ron", pour_scene(k, len(pours), a.mould_diameter, FRICTION[a.friction], n))
    b = len(pours) + 1
    settle = not a.no_settle
    if settle:
        write(f"0{b}_settle.ron", settle_scene(len(pours), a.mould_diameter))
        b += 1
    write(f"0{b}_bond.ron", bond_scene(len(pours), False, settle))
    if not a.no_stress:
        write(f"0{b + 1}_bond_stress.ron", bond_scene(len(pours), True, settle))
    write("recipe.ron", recipe(pours, a.mould_diameter, not a.no_stress, settle))


if __name__ == "__main__":
    main()
