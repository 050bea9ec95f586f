#!/usr/bin/env python3
"""Make LAMMPS data files for the sinter-vs-LAMMPS comparison.

Standard library only (no numpy), so it runs on a bare machine.

Sub-commands
------------
csv2data   CSV (id,x,y,z,radius,mass,vx,vy,vz; header line) -> LAMMPS data file.
           Optional extra CSV columns: type, mol, wx, wy, wz.
           Optional --bonds CSV (id1,id2; header line) -> Bonds section
           (and atom_style bpm/sphere).
data2csv   the reverse, for a data file LAMMPS wrote (write_data), e.g. a
           settled bed, so sinter can start from the very same state.
tile       tile a periodic (e.g. settled) bed nx x ny times in x and y: a
           settled 10^5 bed from a settled 10^4 one without a long settle.
bed        Seeded test bed: random non-overlapping spheres in a box above a
           floor at z=0.  Writes the CSV (the shared initial state that sinter
           can read too) and, with --data, the LAMMPS data file.
agglomerate  Seeded bonded agglomerate (close-packed spheres inside a ball,
           bonded to touching neighbours) plus one projectile; writes the atoms
           CSV, the bonds CSV and a bpm/sphere data file.

Units are SI throughout (m, kg, s), to go with `units si` in the templates.

LAMMPS data-file conventions used here (see the read_data doc):
  atom_style sphere      Atoms: id type diameter density x y z
  atom_style bpm/sphere  Atoms: id mol type diameter density x y z
  Velocities (both):     id vx vy vz wx wy wz
`density` is mass / (4/3 pi r^3): LAMMPS recomputes the mass from it, so the
CSV `mass` column is honoured to round-off.
"""

from __future__ import annotations

import argparse
import csv
import math
import random
import sys

REQUIRED = ["id", "x", "y", "z", "radius", "mass", "vx", "vy", "vz"]


# ----------------------------------------------------------------- CSV I/O

def read_atoms_csv(path):
    with open(path, newline="") as fh:
        rd = csv.DictReader(fh)
        cols = [c.strip() for c in (rd.fieldnames or [])]
        missing = [c for c in REQUIRED if c not in cols]
        if missing:
            sys.exit(f"{path}: missing columns {missing}; have {cols}")
        atoms = []
        for row in rd:
            row = {k.strip(): v for k, v in row.items()}
            a = {
                "id": int(row["id"]),
                "type": int(row.get("type") or 1),
                "mol": int(row.get("mol") or 0),
            }
            for k in ("x", "y", "z", "radius", "mass", "vx", "vy", "vz"):
                a[k] = float(row[k])
            for k in ("wx", "wy", "wz"):
                a[k] = float(row.get(k) or 0.0)
            atoms.append(a)
    return atoms


def write_atoms_csv(path, atoms, extra=()):
    cols = REQUIRED + list(extra)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for a in atoms:
            w.writerow([a[c] if isinstance(a[c], int) else repr(a[c]) for c in cols])


def read_bonds_csv(path):
    with open(path, newline="") as fh:
        rd = csv.DictReader(fh)
        out = []
        for row in rd:
            row = {k.strip(): v for k, v in row.items()}
            out.append((int(row["id1"]), int(row["id2"]), int(row.get("type") or 1)))
    return out


def write_bonds_csv(path, bonds):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["id1", "id2"])
        for i, j, *_ in bonds:
            w.writerow([i, j])


# ------------------------------------------------------------ data writer

def write_data(path, atoms, box, style="sphere", bonds=None, ntypes=None,
               nbondtypes=1, extra_bond_per_atom=0, title=None):
    """Write a LAMMPS data file.  box = (xlo, xhi, ylo, yhi, zlo, zhi)."""
    if style not in ("sphere", "bpm/sphere"):
        sys.exit(f"unsupported atom style {style}")
    bonds = bonds or []
    if bonds and style != "bpm/sphere":
        sys.exit("bonds need --style bpm/sphere")
    ntypes = ntypes or max(a["type"] for a in atoms)
    xlo, xhi, ylo, yhi, zlo, zhi = box
    for a in atoms:
        if not (xlo <= a["x"] < xhi and ylo <= a["y"] < yhi and zlo <= a["z"] < zhi):
            sys.exit(f"atom {a['id']} at ({a['x']},{a['y']},{a['z']}) is outside the box {box}")
    with open(path, "w") as f:
        f.write((title or f"sinter comparison data ({style})") + "\n\n")
        f.write(f"{len(atoms)} atoms\n{ntypes} atom types\n")
        if style == "bpm/sphere":
            f.write(f"{len(bonds)} bonds\n{nbondtypes} bond types\n")
            if extra_bond_per_atom:
                f.write(f"{extra_bond_per_atom} extra bond per atom\n")
        f.write(f"\n{xlo!r} {xhi!r} xlo xhi\n{ylo!r} {yhi!r} ylo yhi\n{zlo!r} {zhi!r} zlo zhi\n")
        f.write(f"\nAtoms # {style}\n\n")
        for a in atoms:
            r = a["radius"]
            dens = a["mass"] / (4.0 / 3.0 * math.pi * r ** 3)
            if style == "sphere":
                f.write(f"{a['id']} {a['type']} {2*r!r} {dens!r} {a['x']!r} {a['y']!r} {a['z']!r}\n")
            else:
                f.write(f"{a['id']} {a['mol']} {a['type']} {2*r!r} {dens!r} "
                        f"{a['x']!r} {a['y']!r} {a['z']!r}\n")
        f.write("\nVelocities\n\n")
        for a in atoms:
            f.write(f"{a['id']} {a['vx']!r} {a['vy']!r} {a['vz']!r} "
                    f"{a['wx']!r} {a['wy']!r} {a['wz']!r}\n")
        if bonds:
            f.write("\nBonds\n\n")
            for k, (i, j, t) in enumerate(bonds, 1):
                f.write(f"{k} {t} {i} {j}\n")


# ------------------------------------------------------------------- bed

def make_bed(n, radius, density, seed, lx=None, ly=None, fill=0.7,
             radius_spread=0.0, vel_sigma=0.0, gap=0.1, layers=None):
    """Random non-overlapping spheres above a floor at z = 0.

    Method (exact, O(n)): a simple-cubic lattice of pitch a = 2 r_max (1+gap);
    a fraction `fill` of its sites is chosen at random (seeded), and each
    chosen sphere is jittered uniformly by up to (a - 2 r_max)/2 per axis, so
    no two spheres can overlap.  Sides are square, lx = ly ~ (n/fill)^(1/3) a
    unless given.  Returns (atoms, box) with periodic-ready x/y extents.
    """
    rng = random.Random(seed)
    rmax = radius * (1.0 + radius_spread)
    a = 2.0 * rmax * (1.0 + gap)
    jit = 0.5 * (a - 2.0 * rmax)
    nsite = n / fill
    if lx is None and layers:
        nx = max(1, math.ceil(math.sqrt(nsite / layers)))
        ny = nx
    elif lx is None:
        nx = max(1, round(nsite ** (1.0 / 3.0)))
        ny = nx
    else:
        nx = max(1, int(lx // a))
        ny = max(1, int((ly or lx) // a))
    nz = math.ceil(nsite / (nx * ny))
    sites = [(i, j, k) for k in range(nz) for j in range(ny) for i in range(nx)]
    if len(sites) < n:
        nz = math.ceil(n / (nx * ny))
        sites = [(i, j, k) for k in range(nz) for j in range(ny) for i in range(nx)]
    chosen = rng.sample(sites, n)
    chosen.sort(key=lambda s: (s[2], s[1], s[0]))
    box_x = nx * a if lx is None else lx
    box_y = ny * a if lx is None else (ly or lx)
    atoms = []
    for pid, (i, j, k) in enumerate(chosen, 1):
        r = radius * (1.0 + radius_spread * (2.0 * rng.random() - 1.0)) if radius_spread else radius
        x = (i + 0.5) * a + jit * (2.0 * rng.random() - 1.0)
        y = (j + 0.5) * a + jit * (2.0 * rng.random() - 1.0)
        z = (k + 0.5) * a + jit * (2.0 * rng.random() - 1.0)
        m = density * 4.0 / 3.0 * math.pi * r ** 3
        v = [rng.gauss(0.0, vel_sigma) if vel_sigma else 0.0 for _ in range(3)]
        atoms.append({"id": pid, "type": 1, "mol": 0, "x": x, "y": y, "z": z,
                      "radius": r, "mass": m, "vx": v[0], "vy": v[1], "vz": v[2],
                      "wx": 0.0, "wy": 0.0, "wz": 0.0})
    ztop = nz * a
    # lower face a hair below the floor (the floor is fix wall/gran at z=0);
    # upper face with head-room: the bed only falls.
    box = (0.0, box_x, 0.0, box_y, -0.5 * a, ztop + 2.0 * a)
    return atoms, box


# ----------------------------------------------------------- agglomerate

def make_agglomerate(n_target, radius, density, seed, proj_radius, proj_speed,
                     proj_density=None, standoff=None, bond_tol=1e-3, jitter=0.0):
    """FCC close packing (touching spheres, pitch 2r) clipped to a ball chosen
    so that about n_target spheres are inside; bonds between every pair whose
    centre distance is <= 2r (1 + bond_tol); one projectile (type 2, mol 2)
    on the -x side moving at +proj_speed along x.
    """
    rng = random.Random(seed)
    d = 2.0 * radius
    c = d * math.sqrt(2.0)  # FCC cubic cell edge for nearest distance d
    basis = [(0, 0, 0), (0.5, 0.5, 0), (0.5, 0, 0.5), (0, 0.5, 0.5)]
    # ball radius for ~n_target: packing 0.7405
    R = radius * (n_target / 0.7405) ** (1.0 / 3.0)
    m = math.ceil(R / c) + 1
    pts = []
    for i in range(-m, m + 1):
        for j in range(-m, m + 1):
            for k in range(-m, m + 1):
                for bx, by, bz in basis:
                    x, y, z = (i + bx) * c, (j + by) * c, (k + bz) * c
                    pts.append((x * x + y * y + z * z, x, y, z))
    pts.sort()
    pts = pts[:n_target]  # the n_target sites nearest the centre: a ball
    # small random rotation-free offset so the lattice is not axis-perfect
    off = [rng.uniform(-0.1, 0.1) * radius for _ in range(3)]
    atoms = []
    mass = density * 4.0 / 3.0 * math.pi * radius ** 3
    for pid, (_, x, y, z) in enumerate(pts, 1):
        if jitter:
            x += rng.uniform(-jitter, jitter) * radius
            y += rng.uniform(-jitter, jitter) * radius
            z += rng.uniform(-jitter, jitter) * radius
        atoms.append({"id": pid, "type": 1, "mol": 1, "x": x + off[0], "y": y + off[1],
                      "z": z + off[2], "radius": radius, "mass": mass,
                      "vx": 0.0, "vy": 0.0, "vz": 0.0, "wx": 0.0, "wy": 0.0, "wz": 0.0})
    # bonds via a cell grid
    cell = d * (1.0 + bond_tol)
    grid = {}
    for a in atoms:
        key = (math.floor(a["x"] / cell), math.floor(a["y"] / cell), math.floor(a["z"] / cell))
        grid.setdefault(key, []).append(a)
    bonds = []
    lim2 = (d * (1.0 + bond_tol)) ** 2
    for a in atoms:
        kx, ky, kz = (math.floor(a["x"] / cell), math.floor(a["y"] / cell), math.floor(a["z"] / cell))
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dz in (-1, 0, 1):
                    for b in grid.get((kx + dx, ky + dy, kz + dz), ()):
                        if b["id"] <= a["id"]:
                            continue
                        r2 = (a["x"] - b["x"]) ** 2 + (a["y"] - b["y"]) ** 2 + (a["z"] - b["z"]) ** 2
                        if r2 <= lim2:
                            bonds.append((a["id"], b["id"], 1))
    bonds.sort()
    xs = [a["x"] for a in atoms]
    ys = [a["y"] for a in atoms]
    zs = [a["z"] for a in atoms]
    extent = max(max(map(abs, xs)), max(map(abs, ys)), max(map(abs, zs))) + radius
    pr = proj_radius
    standoff = standoff if standoff is not None else 0.5 * radius
    px = min(xs) - radius - standoff - pr
    pmass = (proj_density or density) * 4.0 / 3.0 * math.pi * pr ** 3
    atoms.append({"id": len(atoms) + 1, "type": 2, "mol": 2, "x": px, "y": 0.0, "z": 0.0,
                  "radius": pr, "mass": pmass, "vx": proj_speed, "vy": 0.0, "vz": 0.0,
                  "wx": 0.0, "wy": 0.0, "wz": 0.0})
    L = max(extent, abs(px) + pr) * 2.0 + 4.0 * max(pr, radius)
    box = (-L, L, -L, L, -L, L)
    return atoms, bonds, box


# ------------------------------------------------------------ data reader

def read_data_sphere(path):
    """Read a LAMMPS data file written by write_data (atom_style sphere or
    bpm/sphere) back into atoms (+ box, bonds).  Positions are as stored
    (wrapped into the box); image flags are ignored."""
    with open(path) as fh:
        lines = fh.read().splitlines()
    box = [0.0] * 6
    style = "sphere"
    atoms, vel, bonds = {}, {}, []
    section = None
    for raw in lines[1:]:
        line = raw.split("#", 1)[0].strip()
        head = raw.strip()
        if not line and not head.startswith(("Atoms", "Velocities", "Bonds")):
            continue
        for key, lo in (("xlo xhi", 0), ("ylo yhi", 2), ("zlo zhi", 4)):
            if line.endswith(key):
                v = line.split()
                box[lo], box[lo + 1] = float(v[0]), float(v[1])
        if head.startswith("Atoms"):
            section = "atoms"
            if "bpm/sphere" in head:
                style = "bpm/sphere"
            continue
        if head.split() and head.split()[0] in ("Velocities", "Bonds", "Masses", "Pair", "Bond"):
            section = head.split()[0].lower()
            continue
        if not line:
            continue
        v = line.split()
        if section == "atoms":
            if style == "sphere":
                pid, typ, dia, dens, x, y, z = v[:7]
                mol = 0
            else:
                pid, mol, typ, dia, dens, x, y, z = v[:8]
            r = float(dia) / 2.0
            atoms[int(pid)] = {"id": int(pid), "type": int(typ), "mol": int(mol),
                               "x": float(x), "y": float(y), "z": float(z), "radius": r,
                               "mass": float(dens) * 4.0 / 3.0 * math.pi * r ** 3,
                               "vx": 0.0, "vy": 0.0, "vz": 0.0, "wx": 0.0, "wy": 0.0, "wz": 0.0}
        elif section == "velocities":
            vel[int(v[0])] = [float(t) for t in v[1:7]]
        elif section == "bonds":
            bonds.append((int(v[2]), int(v[3]), int(v[1])))
    for pid, vv in vel.items():
        a = atoms[pid]
        a["vx"], a["vy"], a["vz"], a["wx"], a["wy"], a["wz"] = vv
    return [atoms[k] for k in sorted(atoms)], tuple(box), bonds, style


# ------------------------------------------------------------------- CLI

def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)

    c = sub.add_parser("csv2data", help="CSV -> LAMMPS data file")
    c.add_argument("csv")
    c.add_argument("data")
    c.add_argument("--box", nargs=6, type=float, required=True,
                   metavar=("XLO", "XHI", "YLO", "YHI", "ZLO", "ZHI"))
    c.add_argument("--style", default="sphere", choices=["sphere", "bpm/sphere"])
    c.add_argument("--bonds", help="bonds CSV (id1,id2[,type])")
    c.add_argument("--ntypes", type=int)
    c.add_argument("--extra-bond-per-atom", type=int, default=0)

    d = sub.add_parser("data2csv", help="LAMMPS data file (write_data) -> CSV, e.g. a settled bed")
    d.add_argument("data")
    d.add_argument("csv")
    d.add_argument("--box-out")
    d.add_argument("--bonds-csv")

    t = sub.add_parser("tile", help="tile a periodic bed (data file) nx x ny times in x,y")
    t.add_argument("data")
    t.add_argument("--nx", type=int, required=True)
    t.add_argument("--ny", type=int, required=True)
    t.add_argument("--csv", required=True)
    t.add_argument("--data-out", required=True)
    t.add_argument("--box-out")

    b = sub.add_parser("bed", help="seeded random non-overlapping bed")
    b.add_argument("--n", type=int, required=True)
    b.add_argument("--radius", type=float, default=2.4e-3)
    b.add_argument("--density", type=float, default=2500.0)
    b.add_argument("--seed", type=int, default=1)
    b.add_argument("--lx", type=float, help="side length in x (default: ~cubic lattice)")
    b.add_argument("--ly", type=float)
    b.add_argument("--layers", type=int, help="choose lx=ly so the lattice has ~this many layers")
    b.add_argument("--fill", type=float, default=0.7, help="fraction of lattice sites occupied")
    b.add_argument("--gap", type=float, default=0.1, help="lattice pitch = 2 r_max (1+gap)")
    b.add_argument("--radius-spread", type=float, default=0.0, help="uniform +-fraction")
    b.add_argument("--vel-sigma", type=float, default=0.0, help="Gaussian initial velocity [m/s]")
    b.add_argument("--csv", required=True)
    b.add_argument("--data")
    b.add_argument("--box-out", help="write the box (6 numbers) to this file")

    g = sub.add_parser("agglomerate", help="bonded agglomerate + projectile")
    g.add_argument("--n", type=int, required=True, help="agglomerate particles (projectile extra)")
    g.add_argument("--radius", type=float, default=2.4e-3)
    g.add_argument("--density", type=float, default=2500.0)
    g.add_argument("--seed", type=int, default=1)
    g.add_argument("--proj-radius", type=float, default=None, help="default: 2 x radius")
    g.add_argument("--proj-speed", type=float, default=5.0)
    g.add_argument("--proj-density", type=float)
    g.add_argument("--standoff", type=float, help="surface gap projectile-agglomerate [m]")
    g.add_argument("--csv", required=True)
    g.add_argument("--bonds-csv", required=True)
    g.add_argument("--data")
    g.add_argument("--box-out")

    a = p.parse_args(argv)
    if a.cmd == "csv2data":
        atoms = read_atoms_csv(a.csv)
        bonds = read_bonds_csv(a.bonds) if a.bonds else None
        style = "bpm/sphere" if bonds else a.style
        write_data(a.data, atoms, tuple(a.box), style=style, bonds=bonds, ntypes=a.ntypes,
                   extra_bond_per_atom=a.extra_bond_per_atom)
        print(f"{a.data}: {len(atoms)} atoms, {len(bonds or [])} bonds")
    elif a.cmd == "data2csv":
        atoms, box, bonds, style = read_data_sphere(a.data)
        write_atoms_csv(a.csv, atoms, extra=("wx", "wy", "wz") + (("type", "mol") if style != "sphere" else ()))
        if a.box_out:
            with open(a.box_out, "w") as fh:
                fh.write(" ".join(repr(v) for v in box) + "\n")
        if a.bonds_csv:
            write_bonds_csv(a.bonds_csv, bonds)
        print(f"{a.csv}: {len(atoms)} atoms, box {' '.join(f'{v:.6g}' for v in box)}")
    elif a.cmd == "tile":
        src, box, _, _ = read_data_sphere(a.data)
        xlo, xhi, ylo, yhi, zlo, zhi = box
        lx, ly = xhi - xlo, yhi - ylo
        atoms = []
        for j in range(a.ny):
            for i in range(a.nx):
                for s0 in src:
                    c = dict(s0)
                    c["id"] = len(atoms) + 1
                    c["x"] = xlo + ((s0["x"] - xlo) % lx) + i * lx
                    c["y"] = ylo + ((s0["y"] - ylo) % ly) + j * ly
                    atoms.append(c)
        nbox = (xlo, xlo + a.nx * lx, ylo, ylo + a.ny * ly, zlo, zhi)
        write_atoms_csv(a.csv, atoms, extra=("wx", "wy", "wz"))
        write_data(a.data_out, atoms, nbox, title=f"tiled {a.nx}x{a.ny} from {a.data}")
        if a.box_out:
            with open(a.box_out, "w") as fh:
                fh.write(" ".join(repr(v) for v in nbox) + "\n")
        print(f"tile: {len(atoms)} atoms, box {' '.join(f'{v:.6g}' for v in nbox)}")
    elif a.cmd == "bed":
        atoms, box = make_bed(a.n, a.radius, a.density, a.seed, a.lx, a.ly, a.fill,
                              a.radius_spread, a.vel_sigma, a.gap, a.layers)
        write_atoms_csv(a.csv, atoms)
        if a.data:
            write_data(a.data, atoms, box, title=f"sinter bed n={a.n} seed={a.seed}")
        if a.box_out:
            with open(a.box_out, "w") as fh:
                fh.write(" ".join(repr(v) for v in box) + "\n")
        print(f"bed: {len(atoms)} atoms, box {' '.join(f'{v:.6g}' for v in box)}")
    elif a.cmd == "agglomerate":
        pr = a.proj_radius if a.proj_radius else 2.0 * a.radius
        atoms, bonds, box = make_agglomerate(a.n, a.radius, a.density, a.seed, pr,
                                             a.proj_speed, a.proj_density, a.standoff)
        write_atoms_csv(a.csv, atoms, extra=("type", "mol"))
        write_bonds_csv(a.bonds_csv, bonds)
        if a.data:
            write_data(a.data, atoms, box, style="bpm/sphere", bonds=bonds, ntypes=2,
                       title=f"sinter agglomerate n={a.n} seed={a.seed}")
        if a.box_out:
            with open(a.box_out, "w") as fh:
                fh.write(" ".join(repr(v) for v in box) + "\n")
        nb = len(bonds)
        print(f"agglomerate: {len(atoms)-1} + 1 projectile, {nb} bonds "
              f"({2*nb/(len(atoms)-1):.2f} per particle), box +-{box[1]:.6g}")


if __name__ == "__main__":
    main()
