#!/usr/bin/env python3
"""sinter's contact laws side by side with LAMMPS `pair granular` and the closed forms.

    python3 bench/laws/compare_laws.py [--work runs/laws] [--no-build] [--sinter PATH]
                                       [--only tsuji restitution oblique adhesion]
                                       [--steps-per-collision 200] [--results bench/laws/RESULTS.md]

Two glass-like beads (R = 1.5 mm, rho = 2500 kg/m^3, E = 6.3e10 Pa, nu = 0.2;
the real modulus: the step count is not prohibitive for two particles), no
gravity, from the same initial state in both codes (positions, velocities,
masses written once, to a sinter scene with explicit `Spheres` and a LAMMPS
data file), the same fixed step (tau_Hertz / --steps-per-collision at the
case's normal speed), one output frame per step (every 20 or 50 steps
for the long bound/settling adhesion runs):

  a. tsuji:       head-on Hertz + Tsuji dashpot at 0.1, 1, 10 m/s: restitution
                  and contact duration in each code vs the closed forms
                  (undamped Hertz tau; the Tsuji ODE, whose e depends on alpha only);
                  also undamped, which checks tau itself;
  b. restitution: sinter `Restitution(e)` beside LAMMPS `damping tsuji` given
                  the same e (LAMMPS converts e -> alpha with Marshall's fit);
  c. oblique:     Hertz-Mindlin, mu = 0.3, Tsuji damping, 30/60/75 degrees:
                  rebound normal/tangential velocity and spin (75 deg slides
                  throughout: rigid-body closed form);
  d. adhesion:    JKR (w = 0.1 J/m^2; LAMMPS gamma = w/2) above and below the
                  sticking speed, undamped and with a constant dashpot; DMT
                  likewise: pull-off force (1.5 pi w R*, 2 pi w R*), rebound
                  speed (energy lost at the neck's failure), equilibrium overlap.

Writes the tables to --results (RESULTS.md) and everything to WORK/results.json.
LAMMPS is installed by bench/lammps/install.sh (PyPI wheel) if missing.
"""

from __future__ import annotations

import argparse
import csv
import glob
import json
import math
import os
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
BENCH = os.path.dirname(HERE)
ROOT = os.path.dirname(BENCH)
sys.path.insert(0, os.path.join(BENCH, "lammps"))
sys.path.insert(0, HERE)
import closed_form as cf  # noqa: E402
from make_data import write_data  # noqa: E402  (bench/lammps/make_data.py)
from run_lammps import find_lammps  # noqa: E402  (bench/lammps/run_lammps.py)

SINTER = os.path.join(ROOT, "target", "release", "sinter")

# ------------------------------------------------------------ the beads
R = 1.5e-3
RHO = 2500.0
E = 6.3e10
NU = 0.2
MASS = RHO * 4.0 / 3.0 * math.pi * R ** 3
MSTAR = MASS / 2.0
RSTAR = R / 2.0
ESTAR = cf.e_star(E, NU)
MU_F = 0.3                 # friction (oblique case)
W_ADH = 0.1                # work of adhesion [J/m^2]; LAMMPS surface energy gamma = W_ADH / 2


def log(*a):
    print(*a, file=sys.stderr, flush=True)


# ============================================================ the two codes

def initial_state(v, theta_deg, gap):
    """Two beads along x, surfaces `gap` apart, relative velocity v at theta
    from the line of centres (bead 2 comes in from +x towards bead 1)."""
    th = math.radians(theta_deg)
    vx, vy = 0.5 * v * math.cos(th), 0.5 * v * math.sin(th)
    x = R + 0.5 * gap
    return [dict(id=1, x=-x, y=0.0, z=0.0, vx=vx, vy=vy, vz=0.0),
            dict(id=2, x=x, y=0.0, z=0.0, vx=-vx, vy=-vy, vz=0.0)]


def sinter_scene(case, state):
    beads = ",\n".join(
        f"        (position: ({b['x']!r}, {b['y']!r}, {b['z']!r}), radius: {R!r}, mass: {MASS!r}, "
        f"velocity: ({b['vx']!r}, {b['vy']!r}, {b['vz']!r}))" for b in state)
    mat = f"density: {RHO!r}, normal: {case['sinter_normal']}, damping: {case['sinter_damping']}"
    if case.get("sinter_tangential"):
        mat += f", tangential: {case['sinter_tangential']}"
    return f"""// written by bench/laws/compare_laws.py: case {case['name']}
(
    name: "{case['name']}",
    run: (
        duration: Steps({case['steps']}),
        dt: Fixed({case['dt']!r}),
        output_interval: Steps({case['stride']}),
        log_interval: Steps({case['steps']}),
        energy_ledger: false,
    ),
    materials: {{ "glass": ({mat}) }},
    effects: [Contact],
    bodies: [(name: "pair", material: "glass", source: Spheres([
{beads},
    ]))],
)
"""


def run_sinter(case, state, d):
    scene = os.path.join(d, "scene.ron")
    with open(scene, "w") as fh:
        fh.write(sinter_scene(case, state))
    out = os.path.join(d, "sinter")
    if os.path.isdir(out):
        shutil.rmtree(out)
    cmd = [SINTER, "run", scene, "--out", out, "--quiet", "--threads", "1"]
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if p.returncode != 0:
        sys.exit(f"sinter failed ({p.returncode}): {' '.join(cmd)}\n{p.stdout[-3000:]}")
    with open(os.path.join(out, "snapshots.csv"), newline="") as fh:
        snaps = {int(r["index"]): int(r["step"]) for r in csv.DictReader(fh)}
    frames = []
    for path in sorted(glob.glob(os.path.join(out, "particles-*.csv"))):
        idx = int(os.path.basename(path)[len("particles-"):-len(".csv")])
        with open(path, newline="") as fh:
            rows = sorted(csv.DictReader(fh), key=lambda r: int(r["id"]))
        frames.append((snaps[idx], [[float(r[k]) for k in ("x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz")]
                                    for r in rows]))
    frames.sort()
    return frames, " ".join(cmd[1:])


def run_lammps(case, state, d):
    data = os.path.join(d, "pair.data")
    atoms = [dict(b, type=1, mol=0, radius=R, mass=MASS, wx=0.0, wy=0.0, wz=0.0) for b in state]
    L = 0.02
    write_data(data, atoms, (-L, L, -L, L, -L, L))
    traj = os.path.join(d, "lammps.dump")
    lmp, env_add, _ = find_lammps()
    env = dict(os.environ, OMP_NUM_THREADS="1")
    if env_add.get("LD_LIBRARY_PATH"):
        env["LD_LIBRARY_PATH"] = env_add["LD_LIBRARY_PATH"] + ":" + env.get("LD_LIBRARY_PATH", "")
    cmd = lmp + ["-nocite", "-log", os.path.join(d, "log.lammps"), "-screen", "none",
                 "-in", os.path.join(HERE, "pair.in"), "-var", "data", data, "-var", "model", case["lammps"],
                 "-var", "dt", repr(case["dt"]), "-var", "nsteps", str(case["steps"]),
                 "-var", "every", str(case["stride"]), "-var", "out", traj]
    p = subprocess.run(cmd, cwd=d, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if p.returncode != 0:
        with open(os.path.join(d, "log.lammps")) as fh:
            tail = fh.read()[-3000:]
        sys.exit(f"lmp failed ({p.returncode}):\n{tail}")
    frames = []
    with open(traj) as fh:
        lines = fh.read().splitlines()
    k = 0
    while k < len(lines):
        if lines[k].startswith("ITEM: TIMESTEP"):
            step = int(lines[k + 1])
            n = int(lines[k + 3])
            rows = [[float(x) for x in lines[k + 9 + q].split()[1:]] for q in range(n)]
            frames.append((step, rows))
            k += 9 + n
        else:
            k += 1
    return frames, "lmp -in bench/laws/pair.in -var model \"" + case["lammps"] + "\""


# ============================================================== analysis

def vec(a, b, c):
    return (a, b, c)


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def norm(a):
    return math.sqrt(dot(a, a))


def analyse(frames, h, stride):
    """Contact onset/end (overlap crossing zero, linear interpolation), the
    largest tensile force (from the step-to-step velocity change of bead 2
    along the line of centres), and the final state."""
    t_on = t_off = None
    prev = None
    f_tensile = 0.0
    max_overlap = -1.0
    min_overlap_after = None
    for (step, rows), nxt in zip(frames, frames[1:] + [None]):
        p1, p2 = rows[0][0:3], rows[1][0:3]
        dvec = sub(p2, p1)
        dist = norm(dvec)
        delta = 2.0 * R - dist
        t = step * h
        if prev is not None:
            (tp, dp) = prev
            if t_on is None and dp <= 0.0 < delta:
                t_on = tp + (t - tp) * (0.0 - dp) / (delta - dp)
            elif t_on is not None and t_off is None and dp > 0.0 >= delta:
                t_off = tp + (t - tp) * (0.0 - dp) / (delta - dp)
        prev = (t, delta)
        max_overlap = max(max_overlap, delta)
        if nxt is not None and stride == 1:
            n = tuple(x / dist for x in dvec)
            dv = sub(nxt[1][1][3:6], rows[1][3:6])
            f_on_2 = MASS * dot(dv, n) / h      # positive: pushed away from bead 1
            f_tensile = max(f_tensile, -f_on_2)
    step, rows = frames[-1]
    p1, p2 = rows[0][0:3], rows[1][0:3]
    dvec = sub(p2, p1)
    dist = norm(dvec)
    n = tuple(x / dist for x in dvec)
    u = sub(rows[1][3:6], rows[0][3:6])
    tdir = sub(u, tuple(dot(u, n) * x for x in n))
    return {"t_on": t_on, "t_off": t_off, "duration": (t_off - t_on) if (t_on is not None and t_off is not None) else None,
            "max_overlap": max_overlap, "f_tensile": f_tensile,
            "final_overlap": 2.0 * R - dist, "final_un": dot(u, n), "final_ut": norm(tdir),
            "final": rows, "final_step": step}


def compare_final(a, b):
    """Relative differences of the final states: velocities against the
    initial speed scale, positions against the displacement since the start."""
    return {
        "dv": max(abs(x - y) for ra, rb in zip(a["final"], b["final"]) for x, y in zip(ra[3:6], rb[3:6])),
        "dw": max(abs(x - y) for ra, rb in zip(a["final"], b["final"]) for x, y in zip(ra[6:9], rb[6:9])),
        "dx": max(abs(x - y) for ra, rb in zip(a["final"], b["final"]) for x, y in zip(ra[0:3], rb[0:3])),
    }


# ================================================================= cases

def hertz_dt(v_n, spc):
    return cf.hertz_time(MSTAR, RSTAR, ESTAR, v_n) / spc


def hertz_case(name, v, theta, spc, sinter_damping, lammps_damp, lammps_e, tangential=None, extra=None):
    """A Hertz collision case: dt from the undamped Hertz time at the normal speed."""
    v_n = v * math.cos(math.radians(theta))
    dt = hertz_dt(v_n, spc)
    tau = cf.hertz_time(MSTAR, RSTAR, ESTAR, v_n)
    gap = 5.37 * dt * v_n                         # contact starts 5.37 steps in
    steps = int(math.ceil((gap / v_n + 1.6 * tau) / dt)) + 20
    c = {"name": name, "v": v, "theta": theta, "dt": dt, "steps": steps, "stride": 1, "gap": gap,
         "sinter_normal": f"Hertz(youngs: {E!r}, poisson: {NU!r})", "sinter_damping": sinter_damping,
         "lammps": f"hertz/material {E!r} {lammps_e!r} {NU!r} damping {lammps_damp} "
                   + (f"tangential mindlin NULL 1.0 {MU_F!r}" if tangential else "tangential linear_nohistory 0.0 0.0"),
         "tau_hertz": tau}
    if tangential:
        c["sinter_tangential"] = tangential
    c.update(extra or {})
    return c


def cases_tsuji(spc):
    out = []
    e_in = 0.9
    alpha = cf.marshall_alpha(e_in)          # what LAMMPS 2025.7.22 uses (no sqrt 2: see RESULTS.md)
    for v in (0.1, 1.0, 10.0):
        out.append(hertz_case(f"hertz undamped v={v}", v, 0.0, spc, "Undamped", "velocity", 0.0,
                              extra={"group": "tsuji", "alpha": 0.0}))
        out.append(hertz_case(f"hertz tsuji v={v}", v, 0.0, spc, f"Tsuji({alpha!r})", "tsuji", e_in,
                              extra={"group": "tsuji", "alpha": alpha, "e_in": e_in}))
    return out


def cases_restitution(spc):
    out = []
    for e in (0.9, 0.5):
        for v in (0.1, 1.0, 10.0):
            c = hertz_case(f"restitution e={e} v={v}", v, 0.0, spc, f"Restitution({e!r})", "tsuji", e,
                           extra={"group": "restitution", "e_in": e})
            # the same e through LAMMPS's other e -> alpha map
            c["lammps_extra"] = {"coeff_restitution": c["lammps"].replace("damping tsuji", "damping coeff_restitution")}
            out.append(c)
    return out


def cases_oblique(spc):
    out = []
    e_in = 0.9
    alpha = cf.marshall_alpha(e_in)
    # slip_reset 1: after a slip the spring holds the cap, as LAMMPS's does;
    # LAMMPS also subtracts the tangential dashpot's part (see RESULTS.md), so
    # the second variant switches the tangential dashpot off in both codes
    # (c_t: 0, x_gamma 0) where the two rules coincide; the third is sinter's
    # default slip_reset 0 (pkdgrav: the spring restarts at zero).
    variants = (("", f"Mindlin(mu_s: {MU_F!r}, slip_reset: 1.0)", 1.0),
                (", no tangential dashpot", f"Mindlin(mu_s: {MU_F!r}, slip_reset: 1.0, c_t: 0.0)", 0.0),
                (", sinter slip_reset 0", f"Mindlin(mu_s: {MU_F!r})", 1.0))
    for label, tang, xg in variants:
        for th in (30.0, 60.0, 75.0):
            c = hertz_case(f"oblique {th:g} deg{label}", 1.0, th, spc, f"Tsuji({alpha!r})", "tsuji", e_in,
                           tangential=tang, extra={"group": "oblique", "alpha": alpha})
            c["lammps"] = c["lammps"].replace("mindlin NULL 1.0", f"mindlin NULL {xg!r}")
            out.append(c)
    return out


def adhesive_case(name, law, v, c_n, steps_time, stride, dt):
    gap = 5.37 * dt * v
    steps = int(math.ceil((gap / v + steps_time) / dt))
    sn = f"{'Jkr' if law == 'jkr' else 'Dmt'}(youngs: {E!r}, poisson: {NU!r}, work_of_adhesion: {W_ADH!r})"
    return {"name": name, "group": "adhesion", "law": law, "v": v, "theta": 0.0, "dt": dt, "steps": steps,
            "stride": stride, "gap": gap, "c_n": c_n,
            "sinter_normal": sn, "sinter_damping": f"Coefficient({c_n!r})" if c_n > 0 else "Undamped",
            "lammps": f"{law} {E!r} {c_n!r} {NU!r} {W_ADH / 2.0!r} damping velocity tangential linear_nohistory 0.0 0.0"}


def cases_adhesion(spc):
    e_snap = cf.jkr_snap_energy(RSTAR, ESTAR, W_ADH)
    v_stick = math.sqrt(2.0 * e_snap / MSTAR)
    out = []
    # the slow Hertz time sets the step; the neck's own dynamics are slower still
    # the neck stretches the contact well past the Hertz time: 5 tau to be sure it is over
    for mult, stride, span in ((3.0, 1, 5.0), (0.5, 20, 40.0)):
        v = mult * v_stick
        dt = hertz_dt(v, spc)
        tau = cf.hertz_time(MSTAR, RSTAR, ESTAR, v)
        out.append(adhesive_case(f"jkr undamped v={mult:g} v_stick", "jkr", v, 0.0, span * tau, stride, dt))
    v = 0.5 * v_stick
    dt = hertz_dt(v, spc)
    out.append(adhesive_case("jkr damped v=0.5 v_stick", "jkr", v, 0.35, 3e-3, 50, dt))
    vd = 1e-3
    dt = hertz_dt(vd, spc)
    tau = cf.hertz_time(MSTAR, RSTAR, ESTAR, vd)
    out.append(adhesive_case(f"dmt undamped v={vd:g}", "dmt", vd, 0.0, 1.6 * tau, 1, dt))
    # DMT has no barrier at touching: a pair sticks only if the dashpot takes
    # its whole approach energy in the first contact, so slower
    vd = 1e-4
    dt = hertz_dt(vd, spc)
    out.append(adhesive_case(f"dmt damped v={vd:g}", "dmt", vd, 0.35, 3e-3, 50, dt))
    for c in out:
        c.update({"e_snap": e_snap, "v_stick": v_stick})
    return out


GROUPS = {"tsuji": cases_tsuji, "restitution": cases_restitution, "oblique": cases_oblique,
          "adhesion": cases_adhesion}


def run_case(case, work):
    case["steps"] = -(-case["steps"] // case["stride"]) * case["stride"]
    d = os.path.join(work, case["name"].replace(" ", "_").replace("=", "").replace("/", ""))
    os.makedirs(d, exist_ok=True)
    state = initial_state(case["v"], case["theta"], case["gap"])
    t0 = time.perf_counter()
    sf, scmd = run_sinter(case, state, d)
    t1 = time.perf_counter()
    lf, lcmd = run_lammps(case, state, d)
    t2 = time.perf_counter()
    s = analyse(sf, case["dt"], case["stride"])
    m = analyse(lf, case["dt"], case["stride"])
    extra = {}
    for label, model in case.get("lammps_extra", {}).items():
        sub_d = os.path.join(d, label)
        os.makedirs(sub_d, exist_ok=True)
        ef, _ = run_lammps(dict(case, lammps=model), state, sub_d)
        extra[label] = analyse(ef, case["dt"], case["stride"])
    if sf[-1][0] != lf[-1][0]:
        sys.exit(f"{case['name']}: last frames at different steps ({sf[-1][0]} vs {lf[-1][0]})")
    log(f"{case['name']}: sinter {t1 - t0:.1f} s, lammps {t2 - t1:.1f} s, {case['steps']} steps")
    v_n0 = case["v"] * math.cos(math.radians(case["theta"]))
    for r in [s, m] + list(extra.values()):
        r["e"] = r["final_un"] / v_n0
    return {"case": dict(case), "sinter": s, "lammps": m, "lammps_extra": extra,
            "diff": compare_final(s, m), "sinter_command": scmd, "lammps_command": lcmd}


# ================================================================ report

def rel(a, b):
    return a / b - 1.0 if b else float("nan")


def pct(x, p=3):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:+.{p}f}%"


def g(x, p=5):
    return "n/a" if x is None else f"{x:.{p}g}"


def table_tsuji(rs):
    lines = ["| case | dt [s] | tau closed form [s] | tau sinter | tau LAMMPS | e closed form | e sinter | e LAMMPS |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rs:
        c, s, m = r["case"], r["sinter"], r["lammps"]
        e_ode, t_ode = cf.tsuji_collision(c["alpha"])
        tau = t_ode * cf.tsuji_time_unit(MSTAR, RSTAR, ESTAR, c["v"])
        lines.append(f"| {c['name']} | {c['dt']:.3e} | {tau:.5e} | {s['duration']:.5e} ({pct(rel(s['duration'], tau))}) "
                     f"| {m['duration']:.5e} ({pct(rel(m['duration'], tau))}) | {e_ode:.5f} "
                     f"| {s['e']:.5f} ({pct(rel(s['e'], e_ode))}) | {m['e']:.5f} ({pct(rel(m['e'], e_ode))}) |")
    return lines


def table_restitution(rs):
    lines = ["| case | e asked | sinter `Restitution(e)` | LAMMPS `tsuji` (e) | its alpha = Marshall(e) | e of that alpha (ODE) "
             "| LAMMPS `coeff_restitution` (e) | dv sinter − coeff_restitution [m/s] |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rs:
        c, s, m = r["case"], r["sinter"], r["lammps"]
        x = r["lammps_extra"]["coeff_restitution"]
        a = cf.marshall_alpha(c["e_in"])
        dv = compare_final(s, x)["dv"]
        lines.append(f"| {c['name']} | {c['e_in']} | {s['e']:.5f} ({pct(rel(s['e'], c['e_in']))}) "
                     f"| {m['e']:.5f} ({pct(rel(m['e'], c['e_in']))}) | {a:.5f} | {cf.tsuji_collision(a)[0]:.5f} "
                     f"| {x['e']:.5f} ({pct(rel(x['e'], c['e_in']))}) | {dv:.2e} |")
    return lines


def table_oblique(rs):
    lines = ["| case | code | e_n | u_t after / before | v_y bead 2 [m/s] | omega_z bead 1 [rad/s] | omega_z bead 2 | rigid-body, sliding throughout |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rs:
        c = r["case"]
        v_t0 = c["v"] * math.sin(math.radians(c["theta"]))
        v_n0 = c["v"] * math.cos(math.radians(c["theta"]))
        for code in ("sinter", "lammps"):
            x = r[code]
            f = x["final"]
            note = ""
            if c["theta"] > math.degrees(math.atan(cf.gross_slip_tangent(MU_F, x["e"]))):
                # sliding throughout: J_t = mu J_n, J_n = m* (1 + e) v_n
                jn = MSTAR * (v_n0 + x["final_un"])
                dvy = MU_F * jn / MASS                    # |change| of each bead's v_y
                w = 2.5 * MU_F * jn / (MASS * R)
                vy2 = -0.5 * v_t0 + dvy
                note = (f"v_y {vy2:.5f} ({pct(rel(f[1][4], vy2))}), |omega| {w:.3f} "
                        f"({pct(rel(abs(f[0][8]), w))})")
            lines.append(f"| {c['name']} | {code} | {x['e']:.5f} | {x['final_ut'] / v_t0:.5f} | {f[1][4]:.6f} "
                         f"| {f[0][8]:.4f} | {f[1][8]:.4f} | {note} |")
        d = r["diff"]
        lines.append(f"| | sinter − LAMMPS | | | max dv {d['dv']:.2e} m/s | max dω {d['dw']:.2e} rad/s | | |")
    return lines


def table_adhesion(rs):
    lines = ["| case | quantity | closed form | sinter | LAMMPS |", "| --- | --- | --- | --- | --- |"]
    for r in rs:
        c, s, m = r["case"], r["sinter"], r["lammps"]
        v = c["v"]
        if c["law"] == "jkr":
            po = cf.jkr_pull_off(RSTAR, W_ADH)
            eq = cf.jkr_equilibrium_overlap(RSTAR, ESTAR, W_ADH)
        else:
            po = cf.dmt_pull_off(RSTAR, W_ADH)
            eq = cf.dmt_equilibrium_overlap(RSTAR, ESTAR, W_ADH)
        rows = []
        if c["stride"] == 1:
            rows.append(("largest tensile force [N]", po, s["f_tensile"], m["f_tensile"]))
            if c["law"] == "jkr":
                vout = math.sqrt(max(0.0, v * v - c["v_stick"] ** 2))
                rows.append(("rebound speed [m/s], neck fails at delta_c (JKR)", vout, s["final_un"], m["final_un"]))
                e_po = cf.jkr_snap_energy(RSTAR, ESTAR, W_ADH, a_end=cf.jkr_pull_off_radius(RSTAR, ESTAR, W_ADH))
                vpo = math.sqrt(max(0.0, v * v - 2.0 * e_po / MSTAR))
                rows.append(("rebound speed [m/s], released at the pull-off point", vpo, s["final_un"], m["final_un"]))
                rows.append(("rebound speed [m/s], released at touching (no neck)", v, s["final_un"], m["final_un"]))
            else:
                rows.append(("rebound speed [m/s]", v, s["final_un"], m["final_un"]))
        else:
            if c["c_n"] > 0:
                rows.append(("final overlap [m]", eq, s["final_overlap"], m["final_overlap"]))
            else:
                delta_c = 3.0 * cf.jkr_radii(RSTAR, ESTAR, W_ADH)[0] ** 2 / RSTAR
                rows.append(("final overlap [m] (bound: stays above -delta_c)", f"> {-delta_c:.4g}",
                             s["final_overlap"], m["final_overlap"]))
                rows.append(("largest overlap [m]", None, s["max_overlap"], m["max_overlap"]))
            rows.append(("final relative normal speed [m/s]", 0.0 if c["c_n"] > 0 else None, s["final_un"], m["final_un"]))
        for q, cfv, sv, mv in rows:
            def w(x):
                return f"{x:.5g}" + (f" ({pct(rel(x, cfv))})" if isinstance(cfv, float) and cfv else "")
            cft = cfv if isinstance(cfv, str) else g(cfv)
            lines.append(f"| {c['name']} | {q} | {cft} | {w(sv)} | {w(mv)} |")
        d = r["diff"]
        lines.append(f"| | sinter − LAMMPS final state | | max dv {d['dv']:.2e} m/s, dx {d['dx']:.2e} m | |")
    return lines


def table_final(results):
    lines = ["| case | steps | dt [s] | max abs dv [m/s] | dv / v | max abs dx [m] | dx / R |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in results:
        c, d = r["case"], r["diff"]
        lines.append(f"| {c['name']} | {c['steps']} | {c['dt']:.3e} | {d['dv']:.2e} | {d['dv'] / c['v']:.2e} "
                     f"| {d['dx']:.2e} | {d['dx'] / R:.2e} |")
    return lines


def main():
    global SINTER
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", default=os.path.join(ROOT, "runs", "laws"))
    ap.add_argument("--no-build", action="store_true")
    ap.add_argument("--sinter", default=SINTER)
    ap.add_argument("--only", nargs="*", choices=sorted(GROUPS), default=None)
    ap.add_argument("--steps-per-collision", type=float, default=200.0)
    ap.add_argument("--results", default=os.path.join(HERE, "RESULTS.md"),
                    help="tables go here ('-' for stdout only)")
    a = ap.parse_args()
    out = subprocess.run(["bash", os.path.join(BENCH, "lammps", "install.sh")], check=True,
                         stdout=subprocess.PIPE, text=True).stdout.strip().splitlines()
    log("LAMMPS:", out[-1] if out else "?")
    if not a.no_build:
        subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=ROOT, check=True)
    SINTER = os.path.abspath(a.sinter)
    work = os.path.abspath(a.work)
    os.makedirs(work, exist_ok=True)
    groups = a.only or list(GROUPS)
    results = {}
    for gname in groups:
        results[gname] = [run_case(c, work) for c in GROUPS[gname](a.steps_per_collision)]
    with open(os.path.join(work, "results.json"), "w") as fh:
        json.dump(results, fh, indent=1)
    text = tables(results, a)
    print(text)
    if a.results != "-":
        write_results(a.results, text)


def tables(results, a):
    out = []
    makers = {"tsuji": table_tsuji, "restitution": table_restitution, "oblique": table_oblique,
              "adhesion": table_adhesion}
    titles = {"tsuji": "a. Head-on Hertz, undamped and Tsuji dashpot",
              "restitution": "b. sinter `Restitution(e)` beside LAMMPS `damping tsuji` given e",
              "oblique": "c. Oblique Hertz–Mindlin, μ = 0.3, Tsuji dashpot (e = 0.9 mapping)",
              "adhesion": "d. JKR and DMT (w = 0.1 J/m², LAMMPS γ = 0.05 J/m²)"}
    for gname, rs in results.items():
        out.append(f"### {titles[gname]}\n")
        out += makers[gname](rs)
        out.append("")
    out.append("### Final-state agreement, sinter − LAMMPS (all cases)\n")
    out += table_final([r for rs in results.values() for r in rs])
    out.append("")
    return "\n".join(out)


def write_results(path, text):
    """Replace the generated block of RESULTS.md (between the markers), keep the prose."""
    begin, end = "<!-- BEGIN GENERATED -->", "<!-- END GENERATED -->"
    old = open(path).read() if os.path.exists(path) else f"{begin}\n{end}\n"
    if begin not in old:
        old += f"\n{begin}\n{end}\n"
    head, rest = old.split(begin, 1)
    tail = rest.split(end, 1)[1] if end in rest else ""
    with open(path, "w") as fh:
        fh.write(f"{head}{begin}\n\n{text}\n{end}{tail}")


if __name__ == "__main__":
    main()
