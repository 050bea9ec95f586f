#!/usr/bin/env python3
"""Writes the stage scenes of the 90-bead target recipe (docs/target.md).

Run from anywhere: `python3 scenes/target/design.py`. It only writes the
`0*.ron` stage scenes next to itself; `recipe.ron` lists them. Every number
below is the design: the layer pattern, where each group of beads is placed
or dropped, the press plate's path, and the building parameters. Nothing here
reads a simulation result, so the scenes follow from this file alone.
"""
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))

D = 4.8e-3  # bead diameter [m] (docs/physics.md §7)
R = D / 2
CLEAR = 0.02e-3  # smallest surface gap inside a layer pattern [m]

# Building aids (see docs/target.md, "Building parameters").
TETHER = dict(stiffness=10.0, damping=0.02)  # N/m, kg/s
RING_LIFT = 0.1e-3  # ring beads start this far above touching [m] (< m g / k: they do touch)
DROP = 0.3e-3  # inner beads fall from this far above touching [m]
PLATE_SPEED = 0.1  # m/s
PLATE_CLEAR = 0.05e-3  # the plate stops this far above the designed top of the layer [m]
PRESS_TIME = 0.03  # s: the plate starts PLATE_SPEED × PRESS_TIME above its final height
SETTLE_TIME = 0.05  # s


def ring_radius_outside(inner_r, dtheta_deg, dist):
    """Radius R > inner_r at which a point at angle dtheta from a point at
    radius inner_r is `dist` away."""
    c = math.cos(math.radians(dtheta_deg))
    return inner_r * c + math.sqrt(dist * dist - (inner_r * math.sin(math.radians(dtheta_deg))) ** 2)


# The layer pattern: a ring of 16, a ring of 10, a square of 4, all
# concentric. Radii: the square's side is D + CLEAR; the ring of 10 sits so
# a square bead and its nearest ring-10 bead (9° apart) are D + CLEAR apart;
# the ring of 16 so the closest ring-16/ring-10 pair (2.25° apart) is too.
R_SQUARE = (D + CLEAR) / math.sqrt(2)
R_TEN = ring_radius_outside(R_SQUARE, 9.0, D + CLEAR)
R_RIM = ring_radius_outside(R_TEN, 2.25, D + CLEAR)
RIM_ANGLES = [22.5 * k for k in range(16)]
TEN_ANGLES = [2.25 + 36.0 * j for j in range(10)]
SQUARE_ANGLES = [11.25 + 90.0 * m for m in range(4)]


def polar(radius, angles, turn=0.0):
    return [
        (radius * math.cos(math.radians(a + turn)), radius * math.sin(math.radians(a + turn)))
        for a in angles
    ]


def touching_height(xy, below, lift):
    """Centre height at which a bead at `xy` rests on the highest of `below`, plus `lift`."""
    zs = [
        p[2] + math.sqrt(D * D - (xy[0] - p[0]) ** 2 - (xy[1] - p[1]) ** 2)
        for p in below
        if (xy[0] - p[0]) ** 2 + (xy[1] - p[1]) ** 2 < D * D
    ]
    return max(zs) + lift


def at(xys, below, lift):
    return [(x, y, touching_height((x, y), below, lift)) for x, y in xys]


# Layer 1 (and 3): the pattern as is. Layer 2: the rim turned by half its
# pitch (11.25°, each bead over a gap of the rim below), the ring of 10 by
# half its pitch (18°), the square by 37.5° — the turn that lets the square
# rest lowest without touching the ring of 10 (a scan in 0.25° steps).
layer1 = [(x, y, R) for x, y in polar(R_RIM, RIM_ANGLES) + polar(R_TEN, TEN_ANGLES) + polar(R_SQUARE, SQUARE_ANGLES)]
rim2 = at(polar(R_RIM, RIM_ANGLES, 11.25), layer1, 0.0)
inner2_xy = polar(R_TEN, TEN_ANGLES, 18.0) + polar(R_SQUARE, SQUARE_ANGLES, 37.5)
inner2_rest = at(inner2_xy, layer1 + rim2, 0.0)
layer2 = rim2 + inner2_rest
rim3 = at(polar(R_RIM, RIM_ANGLES), layer2, 0.0)
inner3_xy = polar(R_TEN, TEN_ANGLES) + polar(R_SQUARE, SQUARE_ANGLES)
inner3_rest = at(inner3_xy, layer2 + rim3, 0.0)


def f(x):
    s = "%.9g" % x
    if "e" not in s and "." not in s:
        s += ".0"
    return s


def spheres(name, pts):
    rows = "".join(
        "            (position: (%s, %s, %s), radius: %s),\n" % (f(x), f(y), f(z), f(R)) for x, y, z in pts
    )
    return '        (name: "%s", material: "glass", source: Spheres([\n%s        ])),\n' % (name, rows)


def from_file(name, path):
    return '        (name: "%s", material: "glass", source: File("%s")),\n' % (name, path)


FLOOR = '        (name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass"),\n'


def plate(final_z):
    z0 = final_z + PLATE_SPEED * PRESS_TIME
    return (
        '        (name: "plate", point: (0.0, 0.0, %s), normal: (0.0, 0.0, -1.0), velocity: (0.0, 0.0, %s), material: "glass"),\n'
        % (f(z0), f(-PLATE_SPEED))
    )


BUILD_GLASS = """        // Building glass: the paper's k_n, C_n, k_t, C_t; friction chosen to
        // build (see docs/target.md), not to match any experiment.
        "glass": (
            density: 2500.0,
            normal: Linear(k_n: 5.91e4),
            damping: Coefficient(1.16),
            tangential: Spring(mu_s: 0.5, k_t: 1.69e4, c_t: 1.30, slip_reset: 0.9),
            rolling: ConstantTorque(mu_r: 0.3),
            twisting: ConstantTorque(mu_t: 0.1),
        ),
"""

PAPER_GLASS = """        // The paper's glass (docs/physics.md §7); friction of its impact 1 best fit.
        "glass": (
            density: 2500.0,
            normal: Linear(k_n: 5.91e4),
            damping: Coefficient(1.16),
            tangential: Spring(mu_s: 0.144, k_t: 1.69e4, c_t: 1.30),
            rolling: ConstantTorque(mu_r: 0.1),
            twisting: ConstantTorque(mu_t: 0.02),
        ),
"""

GRAVITY = "Gravity(g: (0.0, 0.0, -9.81))"


def tether(names):
    return "Tether(stiffness: %s, damping: %s, bodies: [%s])" % (
        f(TETHER["stiffness"]),
        f(TETHER["damping"]),
        ", ".join('"%s"' % n for n in names),
    )


def scene(fname, comment, title, duration, effects, bodies, walls, product, glass=BUILD_GLASS, extra_run=""):
    text = "".join("// %s\n" % line if line else "//\n" for line in comment.strip("\n").split("\n"))
    text += "// Written by design.py; edit that and re-run it rather than this file.\n"
    text += "(\n"
    text += '    name: "%s",\n' % title
    text += "    // contact_onset: Step — the shipped body files were made with it; Exact (the\n"
    text += "    // default since 2026-12-21) would pack them a little differently.\n"
    text += "    run: (contact_onset: Step, duration: %s, dt: Auto(steps_per_collision: 50)%s),\n" % (duration, extra_run)
    text += "    materials: {\n%s    },\n" % glass
    text += "    effects: [%s],\n" % ", ".join(effects)
    text += "    bodies: [\n%s    ],\n" % "".join(bodies)
    if walls:
        text += "    walls: [\n%s    ],\n" % "".join(walls)
    text += '    output: (body_file: "%s"),\n' % product
    text += ")\n"
    with open(os.path.join(HERE, fname), "w") as fh:
        fh.write(text)


def top(pts):
    return max(p[2] for p in pts) + R


scene(
    "01_layer1.ron",
    """Target stage 1/6: the bottom layer, 30 beads on a horizontal plane.
16 on a rim, 10 on an inner ring, 4 in a square (docs/target.md). They are
placed touching the floor and not each other, so settling under gravity
only loads the floor contacts.""",
    "target 1/6: layer 1",
    "Time(0.005)",
    ["Contact", "WallContact", GRAVITY],
    [spheres("layer1", layer1)],
    [FLOOR],
    "layer1.body.ron",
)

scene(
    "02_layer2.ron",
    """Target stage 2/6: the middle layer, by the paper's process (§4.1).
Its 16 rim beads are placed on the rim of layer 1, each over a gap between
two rim beads there; springs tie all 46 beads to where they start
(`Tether`); the 14 inner beads drop in from %.1f mm above where they would
touch; a plate coming down at %g m/s pushes anything left high into place
and stops %.2f mm above the designed top of the layer."""
    % (DROP * 1e3, PLATE_SPEED, PLATE_CLEAR * 1e3),
    "target 2/6: layer 2",
    "Time(%s)" % f(PRESS_TIME),
    ["Contact", "WallContact", tether(["layer1", "rim2"]), GRAVITY],
    [
        from_file("layer1", "layer1.body.ron"),
        spheres("rim2", rim2),
        spheres("inner2", at(inner2_xy, layer1 + rim2, DROP)),
    ],
    [FLOOR, plate(top(layer2) + PLATE_CLEAR)],
    "layer2.body.ron",
)

scene(
    "03_layer3.ron",
    """Target stage 3/6: the top layer, in the pattern of layer 1 (same x, y).
As for layer 2: its rim is placed %.1f mm above touching the designed layer 2
(less than the tether's sag m g / k = %.2f mm, so the beads do come to
rest on it); all 76 beads are tethered; the 14 inner beads drop in; the
plate presses."""
    % (RING_LIFT * 1e3, 2500 * math.pi / 6 * D**3 * 9.81 / TETHER["stiffness"] * 1e3),
    "target 3/6: layer 3",
    "Time(%s)" % f(PRESS_TIME),
    ["Contact", "WallContact", tether(["layers12", "rim3"]), GRAVITY],
    [
        from_file("layers12", "layer2.body.ron"),
        spheres("rim3", at(polar(R_RIM, RIM_ANGLES), layer2, RING_LIFT)),
        spheres("inner3", [(x, y, max(p[2] for p in inner3_rest) + DROP) for x, y in inner3_xy]),
    ],
    [FLOOR, plate(top(rim3 + inner3_rest) + PLATE_CLEAR)],
    "layer3.body.ron",
)

scene(
    "04_settle.ron",
    """Target stage 4/6: springs and plate gone, the 90 beads settle under
gravity on the floor.""",
    "target 4/6: settle",
    "Time(%s)" % f(SETTLE_TIME),
    ["Contact", "WallContact", GRAVITY],
    [from_file("target", "layer3.body.ron")],
    [FLOOR],
    "settled.body.ron",
)

BOND = """            bonds: (
                // Y ~ 4 ± 1 MPa, truncated at ±2σ (docs/physics.md §5: the paper gives no bounds).
                youngs: Gaussian(mean: 4.0e6, std: 1.0e6, min: 2.0e6, max: 6.0e6),
                limit: %s,
            ),
"""


def bonded(name, limit):
    return (
        '        (\n            name: "%s",\n            material: "glass",\n            source: File("settled.body.ron"),\n'
        "            // Every centre 10 %% closer to the centroid, then every overlapping pair bonded.\n"
        "            contract: 0.1,\n%s        ),\n" % (name, BOND % limit)
    )


for fname, product, limit, what in [
    (
        "05_bond.ron",
        "target.body.ron",
        "DefaultStrain",
        "the default tensile limit: a bond breaks when its spheres stop touching",
    ),
    (
        "06_bond_stress.ron",
        "target_stress.body.ron",
        "Stress(Gaussian(mean: 1.59e6, std: 0.06e6, min: 1.47e6, max: 1.71e6))",
        "the paper's stress limit, 1.59 ± 0.06 MPa truncated at ±2σ, on the net tensile force over A_eff",
    ),
]:
    scene(
        fname,
        """Target stage %s/6: gravity and floor gone, the settled beads move 10 %% closer
to their centroid and every overlapping pair is bonded, at equilibrium
(z from docs/physics.md §5), with %s.
A short run without gravity checks that the bonded target stays at rest."""
        % (fname[1], what),
        "target %s/6: bond (%s)" % (fname[1], "stress limit" if "stress" in fname else "strain limit"),
        "Time(0.002)",
        ["Contact", "Cohesion"],
        [bonded("target", limit)],
        [],
        product,
        glass=PAPER_GLASS,
        extra_run=", seed: 2013",
    )

print("R_square = %.4f mm, R_ten = %.4f mm, R_rim = %.4f mm" % (R_SQUARE * 1e3, R_TEN * 1e3, R_RIM * 1e3))
print("designed tops: layer 1 %.4f, layer 2 %.4f, layer 3 %.4f mm" % (2 * R * 1e3, top(layer2) * 1e3, top(rim3 + inner3_rest) * 1e3))
