#!/usr/bin/env python3
"""Side-by-side speed comparison: sinter vs LAMMPS.  Results: docs/performance.md.

    python3 bench/compare.py [--quick] [--only beds rolling impact sweep]
                             [--sizes 1000 10000 100000] [--repeat 2]
                             [--min-seconds 5] [--work runs/compare]
                             [--no-build] [--sinter PATH] [--prep-only]
                             [--max-busy 0.15] [--max-wait 300] [--tables-only]
                             [--plots-only]

One command does everything:

  0. installs LAMMPS if missing (bench/lammps/install.sh: the PyPI wheel with
     GRANULAR, BPM, OPENMP, and the PyPI MPICH) and builds sinter in release
     (`cargo build --release`, a no-op when up to date; --no-build skips it).
     The sinter binary (target/release/sinter or --sinter) is copied to
     WORK/bin/sinter and that copy is what runs, so a rebuild during the
     measurements cannot change the code under test; its sha256 is recorded;
  1. beds: for N = 10^3, 10^4, 10^5 glass beads (r = 2.4 mm, rho = 2500,
     k_n = 5.91e4 N/m, C_n = 1.16 kg/s, k_t = 2/7 k_n, C_t = 1.16 kg/s,
     mu_s = 0.5, gravity, floor + 4 side walls) it settles a RandomPacking with
     sinter once (PREP_STEPS steps at dt = tau/50; cached in WORK/bedN/prep;
     --prep-only does just this), takes that run's particles.csv as THE
     initial state, writes it as a sinter scene with explicit `Spheres`
     (position, velocity, spin, radius, mass) and as a LAMMPS data file, and
     runs both codes from it for the same number of steps with the same dt and
     skin: sinter --threads 1/2, LAMMPS `pair gran/hooke/history` on 1 rank,
     2 ranks and 1 rank x 2 OpenMP threads, and LAMMPS `pair granular` (exact
     damping mapping) on 1 and 2 ranks.  10^4 also from the falling state
     (t = 0.05 s of the settling run).  After the runs it compares the final
     states (translational and rotational KE, overlapping pairs; LAMMPS's
     from its last thermo row) so that "same physics" is checked, not assumed;
  2. rolling: the 10^4 state with sinter's Beta rolling and twisting laws vs
     LAMMPS `pair granular ... rolling sds ... twisting sds` (mapped);
  3. impact (scenes/impact78.ron, 90 bonded beads + projectile; LAMMPS
     bpm/spring and bpm/rotational from sinter's own initial state):
       a. the staged run as shipped (`sinter run scenes/impact78.ron`, outputs,
          stop rule and fragment analysis on), --threads 1 and 2: runs/minute;
       b. both codes at the staged run's fine dt (Auto 50) for the simulated
          time the staged run covers: steps/s and runs/minute;
       c. both codes on sinter's staged schedule (its fine steps, then its
          coarse steps at the coarse dt, as recorded by run a; sinter's
          outputs and stop rule off);
  4. sweep: `sinter sweep scenes/paper_sweep.ron --threads 1` and `--threads 2`
     (1008 runs; --quick runs a 72-run subset).

Every timed run is repeated (--repeat, interleaved across configurations; at
least 5 for the short impact runs) and the best is kept; for the beds the
step count is chosen from a calibration run so that the fastest configuration
still takes >= --min-seconds of loop time.  Throughput is particles x steps /
loop time, where the loop time is LAMMPS's own "Loop time" (summed over the
`run`s of one input) and sinter's summary.json `wall_seconds` (the step loop
with its priming; scene loading and final outputs excluded in both).
runs/minute is 60 / the wall time of the whole process (start-up, input
reading and final outputs included).  Peak RSS comes from /usr/bin/time -v.
Before each timed run the script waits (at most --max-wait s) until other
processes use less than --max-busy cores, and records the cores other
processes used during the run ("others_cores").

Results: WORK/results.json (everything, merged across invocations),
WORK/tables.md (the tables printed at the end) and the plots of the settled
beds, WORK/cost_vs_n.svg and WORK/cost_vs_threads.svg (bench/plots.py;
matplotlib from bench/requirements.txt).  --tables-only / --plots-only redo
the tables / plots from WORK/results.json without running anything.
--quick: 10^3 and 10^4 only, >= 2 s runs, the sweep subset.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
LMPDIR = os.path.join(HERE, "lammps")
sys.path.insert(0, LMPDIR)
import make_data  # noqa: E402  (bench/lammps/make_data.py)
import run_lammps  # noqa: E402  (bench/lammps/run_lammps.py)

SINTER = os.path.join(ROOT, "target", "release", "sinter")
TIME = "/usr/bin/time"

# ------------------------------------------------------------ the glass beads
R = 2.4e-3
RHO = 2500.0
KN = 5.91e4
CN = 1.16
KT = 2.0 / 7.0 * KN
CT = 1.16
MU_S = 0.5
G = 9.81
MASS = RHO * 4.0 / 3.0 * math.pi * R ** 3
MU_PP = MASS / 2.0
TAU = math.pi / math.sqrt(KN / MU_PP - (CN / (2.0 * MU_PP)) ** 2)
DT = TAU / 50.0                 # sinter Auto(steps_per_collision: 50) gives the same
SKIN_SINTER = 0.2               # x smallest radius  -> 0.48 mm
SKIN_LAMMPS = 0.1               # x 2 rad (bed templates) -> 0.48 mm
# rolling workload: sinter Beta(mu_r: 0.1, beta: 0.5), Beta(mu_t: 0.1, beta: 0.5)
MU_R, MU_T, BETA = 0.1, 0.1, 0.5
RSTAR = R / 2.0                 # R* of two equal beads

PREP_STEPS = 65500              # 0.150 s of settling at dt = tau/50
PREP_SNAP = 21830               # snapshot every 0.050 s (particles-000001.csv = t 0.05 s)

LAMMPS_BED_VARS = {"walls": "1", "dt": repr(DT), "skin": repr(SKIN_LAMMPS),
                   "kn": repr(KN), "cn": repr(CN), "mu": repr(MU_S), "rad": repr(R), "rho": repr(RHO)}


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def sh(cmd, **kw):
    log("+", " ".join(cmd))
    return subprocess.run(cmd, check=True, **kw)


# ======================================================================= setup

def ensure_tools(build=True, sinter=None, work=None):
    """Install LAMMPS if missing, build sinter (unless --no-build) and pin the binary.

    The binary is copied to WORK/bin/sinter so that a rebuild of target/release by
    someone else during the measurements cannot change the code under test."""
    global SINTER
    out = subprocess.run(["bash", os.path.join(LMPDIR, "install.sh")], check=True,
                         stdout=subprocess.PIPE, text=True).stdout.strip().splitlines()
    log("LAMMPS:", out[-1] if out else "?")
    ensure_plotting()
    if build:
        sh(["cargo", "build", "--release", "--quiet"], cwd=ROOT)
    src = os.path.abspath(sinter or SINTER)
    if not os.access(src, os.X_OK):
        sys.exit(f"no sinter binary at {src}")
    if work:
        os.makedirs(os.path.join(work, "bin"), exist_ok=True)
        dst = os.path.join(work, "bin", "sinter")
        shutil.copy2(src, dst + ".tmp")
        os.replace(dst + ".tmp", dst)      # a rename: fine even while an older copy is running
        SINTER = dst
    else:
        SINTER = src
    log(f"sinter: {src} -> {SINTER} (sha256 {sha256(SINTER)[:16]})")
    if not os.access(TIME, os.X_OK):
        sys.exit("needs /usr/bin/time (GNU time) for peak RSS: apt-get install time")


def ensure_plotting():
    """matplotlib for the plots at the end (bench/requirements.txt), installed now so a
    missing one does not surface only after hours of measurements."""
    import importlib.util
    if importlib.util.find_spec("matplotlib") is None:
        sh([sys.executable, "-m", "pip", "install", "--disable-pip-version-check", "-q",
            "-r", os.path.join(HERE, "requirements.txt")])


def sha256(path):
    import hashlib
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def machine():
    info = {"uname": " ".join(platform.uname()), "python": sys.version.split()[0]}
    try:
        txt = subprocess.run(["lscpu"], stdout=subprocess.PIPE, text=True).stdout
        keep = ("Architecture", "CPU(s)", "Model name", "Thread(s) per core", "Core(s) per socket",
                "Socket(s)", "L1d cache", "L2 cache", "L3 cache", "Hypervisor vendor", "NUMA node(s)")
        info["lscpu"] = {k.strip(): v.strip() for k, v in (ln.split(":", 1) for ln in txt.splitlines() if ":" in ln)
                         if k.strip() in keep}
    except OSError:
        pass
    try:
        with open("/proc/meminfo") as fh:
            info["mem_total"] = fh.readline().split(":", 1)[1].strip()
    except OSError:
        pass
    info["rustc"] = subprocess.run(["rustc", "--version"], stdout=subprocess.PIPE, text=True).stdout.strip()
    info["sinter"] = subprocess.run([SINTER, "--version"], stdout=subprocess.PIPE, text=True).stdout.strip()
    info["sinter_sha256"] = sha256(SINTER)
    info["sinter_binary"] = SINTER
    try:
        info["git_head"] = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, stdout=subprocess.PIPE,
                                          text=True).stdout.strip()
        info["git_dirty"] = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                                           stdout=subprocess.PIPE, text=True).stdout.strip().splitlines()
    except OSError:
        pass
    return info


def loadavg():
    return round(os.getloadavg()[0], 2)


HZ = os.sysconf("SC_CLK_TCK")
NCPU = os.cpu_count() or 1
IDLE = {"max_busy": 0.15, "max_wait": 300.0}     # set from the command line


def cpu_busy():
    """Busy CPU-seconds of the whole machine so far (all cores, /proc/stat)."""
    with open("/proc/stat") as fh:
        v = [int(x) for x in fh.readline().split()[1:]]
    idle = v[3] + v[4]
    return (sum(v[:8]) - idle) / HZ


def wait_idle():
    """Wait until the machine is idle (busy < max_busy cores over a 0.5 s window, at most max_wait s);
    returns (seconds waited, busy cores in the last window)."""
    t0 = time.time()
    while True:
        b0 = cpu_busy()
        time.sleep(0.5)
        busy = (cpu_busy() - b0) / 0.5
        waited = time.time() - t0
        if busy < IDLE["max_busy"] or waited > IDLE["max_wait"]:
            if waited > 10:
                log(f"  (waited {waited:.0f} s for other jobs; busy {busy:.2f} cores)")
            return round(waited, 1), round(busy, 3)
        time.sleep(2.0)


def others(b0, b1, wall, t):
    """Cores used by other processes during a run: machine busy time minus our own user+sys."""
    ours = (t.get("user_s") or 0.0) + (t.get("sys_s") or 0.0)
    return round(max(0.0, (b1 - b0) - ours) / wall, 3) if wall > 0 else None


# ========================================================= timing wrappers

TIME_RE = {
    "rss_kb": re.compile(r"Maximum resident set size \(kbytes\): (\d+)"),
    "cpu_pct": re.compile(r"Percent of CPU this job got: (\d+)%"),
    "elapsed": re.compile(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)"),
    "user_s": re.compile(r"User time \(seconds\): ([0-9.]+)"),
    "sys_s": re.compile(r"System time \(seconds\): ([0-9.]+)"),
}


def parse_time(path):
    out = {}
    try:
        txt = open(path).read()
    except OSError:
        return out
    for k, rx in TIME_RE.items():
        m = rx.search(txt)
        if m:
            v = m.group(1)
            if k in ("user_s", "sys_s"):
                out[k] = float(v)
            elif k == "elapsed":
                parts = [float(p) for p in v.split(":")]
                sec = 0.0
                for p in parts:
                    sec = sec * 60 + p
                out[k] = sec
            else:
                out[k] = int(v)
    return out


def run_sinter(scene, out, threads, sets=(), cwd=ROOT, timed=True):
    """One `sinter run`; returns summary numbers + /usr/bin/time numbers."""
    if os.path.isdir(out):
        shutil.rmtree(out)
    os.makedirs(out)
    tf = os.path.join(out, "time.txt")
    cmd = [TIME, "-v", "-o", tf, SINTER, "run", scene, "--out", out, "--quiet"]
    if threads:
        cmd += ["--threads", str(threads)]
    for s in sets:
        cmd += ["--set", s]
    waited, busy = wait_idle() if timed else (None, None)
    la = loadavg()
    b0 = cpu_busy()
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.perf_counter() - t0
    b1 = cpu_busy()
    if p.returncode != 0:
        sys.exit(f"sinter failed ({p.returncode}): {' '.join(cmd)}\n{p.stdout[-3000:]}")
    with open(os.path.join(out, "summary.json")) as fh:
        s = json.load(fh)
    t = parse_time(tf)
    return {"code": "sinter", "threads": threads, "loop": s["wall_seconds"], "steps": s["steps"],
            "particles": s["particles"], "systems": {d["name"]: d["seconds"] for d in s["systems"]},
            "neighbour_rebuilds": s.get("neighbour_rebuilds"), "bonds": s.get("bonds"),
            "fine_steps": s.get("fine_steps"), "coarse_steps": s.get("coarse_steps"),
            "dt": s["provenance"]["dt"], "coarse_dt": (s.get("time_step") or {}).get("coarse_dt"),
            "git_commit": s["provenance"].get("git_commit"),
            "simulated_time": s.get("simulated_time"), "status": s.get("status"),
            "process_wall": wall, "rss_kb": t.get("rss_kb"), "cpu_pct": t.get("cpu_pct"),
            "load_before": la, "busy_before": busy, "waited": waited, "others_cores": others(b0, b1, wall, t),
            "user_s": t.get("user_s"), "sys_s": t.get("sys_s"), "command": " ".join(cmd[4:])}


LMP_EXTRA = {
    "mem_mb": re.compile(r"Per MPI rank memory allocation \(min/avg/max\) = [0-9.eE+-]+ \| ([0-9.eE+-]+) \| ([0-9.eE+-]+) Mbytes"),
    "neigh_builds": re.compile(r"Neighbor list builds = (\d+)"),
    "neighbors": re.compile(r"Total # of neighbors = (\d+)"),
}
THERMO_NAMES = {"Step": "step", "Atoms": "atoms", "KinEng": "ke", "c_erot": "ke_rot", "v_pairs": "pairs",
                "Bonds": "bonds"}


def last_thermo(text):
    """The last thermo row of the last run (before its "Loop time"), keyed by THERMO_NAMES."""
    end = text.rfind("Loop time of")
    head = text.rfind("\n", 0, text.rfind("   Step ", 0, end)) + 1
    lines = text[head:end].splitlines()
    if not lines:
        return None
    names = lines[0].split()
    row = None
    for ln in lines[1:]:
        v = ln.split()
        if len(v) == len(names):
            try:
                row = [float(x) for x in v]
            except ValueError:
                pass
    if row is None:
        return None
    out = {THERMO_NAMES.get(n, n): x for n, x in zip(names, row)}
    for k in ("step", "atoms", "bonds", "pairs"):
        if k in out:
            out[k] = int(round(out[k]))
    return out


def run_lmp(template, data, steps, np=1, omp=0, variables=None, logdir=None):
    lmp, env_add, mpiexec = run_lammps.find_lammps()
    env = dict(os.environ)
    if env_add.get("LD_LIBRARY_PATH"):
        old = env.get("LD_LIBRARY_PATH")
        env["LD_LIBRARY_PATH"] = env_add["LD_LIBRARY_PATH"] + (":" + old if old else "")
    env["OMP_NUM_THREADS"] = str(max(1, omp))
    os.makedirs(logdir, exist_ok=True)
    logfile = os.path.join(logdir, "log.lammps")
    screen = os.path.join(logdir, "screen.txt")
    tf = os.path.join(logdir, "time.txt")
    for f in (logfile, screen, tf):
        if os.path.exists(f):
            os.remove(f)
    cmd = [TIME, "-v", "-o", tf]
    if np > 1:
        cmd += [mpiexec, "-n", str(np)]
    cmd += lmp
    if omp > 0:
        cmd += ["-sf", "omp", "-pk", "omp", str(omp)]
    cmd += ["-nocite", "-in", template, "-log", logfile, "-screen", screen,
            "-var", "data", data, "-var", "nsteps", str(steps)]
    for k, v in (variables or {}).items():
        cmd += ["-var", k, str(v)]
    waited, busy = wait_idle()
    la = loadavg()
    b0 = cpu_busy()
    r = run_lammps.run_once(cmd, env, logdir, logfile, screen)
    b1 = cpu_busy()
    text = open(logfile).read()
    # several `run`s (impact78.in's staged schedule): add up their loops
    loops = run_lammps.LOOP_RE.findall(text)
    if len(loops) > 1:
        r["loop_time"] = sum(float(x[0]) for x in loops)
        r["steps"] = sum(int(x[2]) for x in loops)
    last = text[text.rfind("Loop time of"):]
    extra = {}
    for k, rx in LMP_EXTRA.items():
        m = rx.findall(text)
        if m:
            extra[k] = [float(x) for x in m[-1]] if isinstance(m[-1], tuple) else int(m[-1])
    thermo = last_thermo(text)
    t = parse_time(tf)
    return {"code": "lammps", "np": np, "omp": omp, "loop": r["loop_time"], "steps": r["steps"],
            "particles": r["atoms"], "breakdown": r["breakdown"], "lmp_cpu_pct": r["cpu_percent"],
            "version": r["version"], "rss_kb": t.get("rss_kb"), "cpu_pct": t.get("cpu_pct"),
            "load_before": la, "busy_before": busy, "waited": waited,
            "others_cores": others(b0, b1, r["wall"], parse_time(tf)), "user_s": parse_time(tf).get("user_s"),
            "final": thermo, "last_loop_text": last[:200],
            "process_wall": r["wall"], "command": " ".join(cmd[4:]), **extra}


# ================================================================= the beds

def bed_geometry(n):
    """Same box as `sinter bench` (src/tools/bench.rs bed_scene)."""
    vol = n * 4.0 / 3.0 * math.pi * R ** 3
    side = max(math.sqrt(vol / (0.6 * 10.0 * 2.0 * R)), 8.0 * R)
    height = vol / (0.25 * side * side)
    return side, height


def material_text(rolling):
    roll = (f"rolling: Beta(mu_r: {MU_R}, beta: {BETA}), twisting: Beta(mu_t: {MU_T}, beta: {BETA}),"
            if rolling else "")
    return (f'"glass": (density: {RHO}, normal: Linear(k_n: {KN}), damping: Coefficient({CN}),\n'
            f'                  tangential: Spring(mu_s: {MU_S}, k_t: {KT!r}, c_t: {CT}), {roll})')


def sxy(side):
    """side is one number (square footprint) or (x, y) (the tiled 10^5 bed)."""
    return (side, side) if isinstance(side, (int, float)) else tuple(side)


def walls_text(side):
    sx, sy = (repr(v) for v in sxy(side))
    return f"""    walls: [
        (name: "floor", point: (0.0, 0.0, 0.0), normal: (0.0, 0.0, 1.0), material: "glass"),
        (name: "x0", point: (0.0, 0.0, 0.0), normal: (1.0, 0.0, 0.0), material: "glass"),
        (name: "x1", point: ({sx}, 0.0, 0.0), normal: (-1.0, 0.0, 0.0), material: "glass"),
        (name: "y0", point: (0.0, 0.0, 0.0), normal: (0.0, 1.0, 0.0), material: "glass"),
        (name: "y1", point: (0.0, {sy}, 0.0), normal: (0.0, -1.0, 0.0), material: "glass"),
    ],"""


def scene_text(name, steps, source, side, rolling=False, ledger=False, snap=None):
    out = f"output_interval: Steps({snap}), " if snap else ""
    return f"""// generated by bench/compare.py
(
    name: "{name}",
    run: (duration: Steps({steps}), dt: Fixed({DT!r}), seed: 1, energy_ledger: {str(ledger).lower()},
          {out}log_interval: Steps({steps})),
    materials: {{
        {material_text(rolling)},
    }},
    effects: [Contact, WallContact, Gravity(g: (0.0, 0.0, -{G}))],
    neighbour: (skin: {SKIN_SINTER}),
    bodies: [(name: "bed", material: "glass", source: {source})],
{walls_text(side)}
)
"""


def read_particles(path):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = []
    for r in rows:
        out.append({k: (float(r[k]) if k not in ("id", "material", "body", "projectile", "bonds", "fragment")
                        else r[k]) for k in r})
    return out


def csv_source(parts, path):
    """Write the state as a CSV table and return the scene's `Csv(...)` source: read as a stream, it
    loads 10^5 spheres in a fraction of the memory a `Spheres([...])` list takes (docs/performance.md)."""
    with open(path, "w") as fh:
        fh.write("x,y,z,vx,vy,vz,wx,wy,wz,radius,mass\n")
        for p in parts:
            fh.write(",".join(repr(p[k]) for k in ("x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz",
                                                  "radius", "mass")) + "\n")
    return f'Csv("{os.path.basename(path)}")'


def lammps_atoms(parts, ptype=None):
    atoms = []
    for k, p in enumerate(parts):
        atoms.append({"id": k + 1, "type": ptype[k] if ptype else 1, "mol": 0,
                      "x": p["x"], "y": p["y"], "z": p["z"], "radius": p["radius"], "mass": p["mass"],
                      "vx": p["vx"], "vy": p["vy"], "vz": p["vz"], "wx": p["wx"], "wy": p["wy"], "wz": p["wz"]})
    return atoms


def count_contacts(parts, side=None):
    """Overlapping particle pairs (grid search) and particle-wall contacts."""
    cell = 2.0 * max(p["radius"] for p in parts)
    grid = {}
    for k, p in enumerate(parts):
        grid.setdefault((int(p["x"] // cell), int(p["y"] // cell), int(p["z"] // cell)), []).append(k)
    pairs = 0
    for (cx, cy, cz), members in grid.items():
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dz in (-1, 0, 1):
                    other = grid.get((cx + dx, cy + dy, cz + dz))
                    if not other:
                        continue
                    for i in members:
                        pi = parts[i]
                        for j in other:
                            if j <= i:
                                continue
                            pj = parts[j]
                            d2 = (pi["x"] - pj["x"]) ** 2 + (pi["y"] - pj["y"]) ** 2 + (pi["z"] - pj["z"]) ** 2
                            s = pi["radius"] + pj["radius"]
                            if d2 < s * s:
                                pairs += 1
    walls = 0
    if side is not None:
        sx, sy = sxy(side)
        for p in parts:
            r = p["radius"]
            walls += (p["z"] < r) + (p["x"] < r) + (sx - p["x"] < r) + (p["y"] < r) + (sy - p["y"] < r)
    return pairs, walls


def state_physics(parts, side=None):
    """Translational and rotational KE and contact counts of a sinter state (LAMMPS: thermo ke, c_erot, v_pairs)."""
    ke = sum(0.5 * p["mass"] * (p["vx"] ** 2 + p["vy"] ** 2 + p["vz"] ** 2) for p in parts)
    kr = sum(0.5 * 0.4 * p["mass"] * p["radius"] ** 2 * (p["wx"] ** 2 + p["wy"] ** 2 + p["wz"] ** 2) for p in parts)
    pairs, walls = count_contacts(parts, side)
    return {"ke": ke, "ke_rot": kr, "pairs": pairs, "wall_contacts": walls}


def physics_check(res, outroot, side):
    """Final state of every configuration after the same steps from the same state."""
    out = {}
    for name, r in res["configs"].items():
        if r["code"] == "sinter":
            fin = os.path.join(outroot, slug(name), "0", "particles.csv")
            if os.path.exists(fin):
                out[name] = state_physics(read_particles(fin), side)
        elif r.get("final"):
            out[name] = {k: r["final"].get(k) for k in ("ke", "ke_rot", "pairs")}
    ref = out.get("sinter 1t")
    if ref:
        for name, v in out.items():
            v["ke_vs_sinter"] = v["ke"] / ref["ke"] - 1.0 if ref["ke"] and v.get("ke") is not None else None
            v["pairs_vs_sinter"] = (v["pairs"] - ref["pairs"]) if v.get("pairs") is not None else None
    for name, v in out.items():
        log(f"    physics {name:38s} KE {v['ke']:.5e} J  KE_rot {v.get('ke_rot') or 0:.3e} J  "
            f"pairs {v.get('pairs')}  (KE vs sinter {100 * (v.get('ke_vs_sinter') or 0):+.2f} %)")
    return out


TILE = {"nx": 5, "ny": 2}       # --tile100k: the 10^5 bed = the settled 10^4 bed x 5 x 2
TILES = {100000: (5, 2), 1000000: (10, 10)}   # ... and the 10^6 bed = the 10^4 bed x 10 x 10


def prepare_tiled(work, n):
    """The settled 10^4 bed tiled TILE nx x ny in x and y (walls only at the outer faces): a nearly
    settled 10^5 bed without a 10^5 settling run (which takes > 30 min on a busy 2-core machine)."""
    nx, ny = TILES.get(n, (TILE["nx"], TILE["ny"]))
    base = n // (nx * ny)
    bd, bside, bheight, bstates = prepare_bed(work, base)
    d = os.path.join(work, f"bed{n}")
    prep = os.path.join(d, "prep_tiled")
    os.makedirs(prep, exist_ok=True)
    path = os.path.join(prep, "particles.csv")
    if not os.path.exists(path):
        with open(bstates["settled"], newline="") as fh:
            rd = csv.DictReader(fh)
            cols = rd.fieldnames
            rows = list(rd)
        rows.sort(key=lambda r: int(r["id"]))
        with open(path + ".tmp", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=cols)
            w.writeheader()
            k = 0
            for j in range(ny):
                for i in range(nx):
                    for r in rows:
                        c = dict(r)
                        c["id"] = str(k)
                        c["x"] = repr(float(r["x"]) + i * bside)
                        c["y"] = repr(float(r["y"]) + j * bside)
                        w.writerow(c)
                        k += 1
        os.replace(path + ".tmp", path)
        log(f"[bed {n}] tiled the settled {base} bed {nx} x {ny}: {path}")
    return d, (nx * bside, ny * bside), bheight, {"settled": path}


def prepare_bed(work, n, threads=2):
    """Settle a RandomPacking with sinter once; returns the state CSV paths."""
    if n >= 100000 and TILE.get("on"):
        return prepare_tiled(work, n)
    d = os.path.join(work, f"bed{n}")
    prep = os.path.join(d, "prep")
    os.makedirs(d, exist_ok=True)
    side, height = bed_geometry(n)
    done = os.path.join(prep, "summary.json")
    ok = False
    if os.path.exists(done):
        with open(done) as fh:
            s = json.load(fh)
        ok = s.get("status") == "completed" and s.get("steps") == PREP_STEPS
    if not ok:
        src = (f"RandomPacking(count: {n}, radius: Fixed({R}), min: (0.0, 0.0, 0.0), "
               f"max: ({side!r}, {side!r}, {height!r}), speed: 0.05)")
        scene = os.path.join(d, "prep.ron")
        with open(scene, "w") as fh:
            fh.write(scene_text(f"prep bed {n}", PREP_STEPS, src, side, ledger=True, snap=PREP_SNAP))
        log(f"[bed {n}] settling a RandomPacking for {PREP_STEPS} steps ({PREP_STEPS*DT:.3f} s) with sinter ...")
        r = run_sinter(scene, prep, threads, timed=False)
        log(f"[bed {n}] prep took {r['loop']:.1f} s")
    states = {"settled": os.path.join(prep, "particles.csv"),
              "falling": os.path.join(prep, "particles-000001.csv")}
    return d, side, height, states


def generated_rss(d, n, side, height):
    """Peak RSS of sinter for the same N from a generated RandomPacking (no state file to read): a
    100-step run, beside the bed scenes' (whose state loads from a CSV table)."""
    sx, sy = sxy(side)
    src = (f"RandomPacking(count: {n}, radius: Fixed({R}), min: (0.0, 0.0, 0.0), "
           f"max: ({sx!r}, {sy!r}, {height!r}), speed: 0.05)")
    scene = os.path.join(d, "rss_generated.ron")
    with open(scene, "w") as fh:
        fh.write(scene_text(f"rss bed {n}", 100, src, side))
    r = run_sinter(scene, os.path.join(d, "rss_generated"), 1, timed=False)
    return r.get("rss_kb")


def write_bed_inputs(d, tag, state_csv, n, side, height, steps):
    """The sinter scene (Spheres) and the LAMMPS data file for one state."""
    parts = read_particles(state_csv)
    parts.sort(key=lambda p: int(p["id"]))
    assert len(parts) == n, (len(parts), n)
    data = os.path.join(d, f"{tag}.data")
    if not os.path.exists(data):
        sx, sy = sxy(side)
        box = (0.0, sx, 0.0, sy, -0.5 * R, max(1.5 * height, max(p["z"] for p in parts) + 10 * R))
        make_data.write_data(data, lammps_atoms(parts), box, title=f"sinter {tag} state, {n} beads")
    scenes = {}
    for rolling in (False, True):
        path = os.path.join(d, f"{tag}{'_rolling' if rolling else ''}.ron")
        src = csv_source(parts, os.path.join(d, f"{tag}.csv"))
        txt = scene_text(f"bed {n} {tag}{' rolling' if rolling else ''}", steps, src, side, rolling=rolling)
        with open(path, "w") as fh:
            fh.write(txt)
        scenes[rolling] = path
    # the same particles in cell order (z, y, x cells of one diameter): sinter keeps the input order for
    # the whole run, LAMMPS sorts its atoms spatially every 1000 steps (atom_modify sort default)
    c = 2.0 * R
    order = sorted(parts, key=lambda p: (int(p["z"] // c), int(p["y"] // c), int(p["x"] // c)))
    path = os.path.join(d, f"{tag}_sorted.ron")
    with open(path, "w") as fh:
        fh.write(scene_text(f"bed {n} {tag} sorted", steps, csv_source(order, os.path.join(d, f"{tag}_sorted.csv")),
                            side))
    scenes["sorted"] = path
    return parts, data, scenes


ROLL_VARS = {
    # sinter Beta rolling: k_r = k_n (beta R*)^2 [N m/rad], C_r = C_n (beta R*)^2, cap mu_r beta R* |F_N|
    # LAMMPS rolling sds: torque = R_eff x F_roll, F_roll = -k_roll xi - gamma_roll v_roll, xi ~ R_eff theta,
    #   cap |F_roll| <= mu_roll F_n  =>  k_roll = k_n beta^2, gamma_roll = C_n beta^2, mu_roll = mu_r beta
    "rolling": "1", "kroll": repr(KN * BETA ** 2), "groll": repr(CN * BETA ** 2), "muroll": repr(MU_R * BETA),
    # sinter Beta twisting: k_q = 2 k_t r^2, C_q = 2 C_t r^2, cap mu_t r mu_s |F_N|, r = beta R*
    # LAMMPS twisting sds: k_twist [N m/rad], gamma_twist [N m s/rad], cap mu_twist F_n  (absolute values:
    #   computed for R* = R/2, the bead-bead contacts)
    "twist": "sds", "ktw": repr(2 * KT * (BETA * RSTAR) ** 2), "gtw": repr(2 * CT * (BETA * RSTAR) ** 2),
    "mutw": repr(MU_T * BETA * RSTAR * MU_S),
}


def bed_configs(workload):
    tpl_h = os.path.join(LMPDIR, "bed.in")
    tpl_g = os.path.join(LMPDIR, "bed_granular.in")
    if workload == "beds":
        plain = dict(LAMMPS_BED_VARS, rolling="0", twist="none")
        return [
            ("sinter 1t", {"threads": 1}),
            ("sinter 2t", {"threads": 2}),
            ("sinter 1t sorted input", {"threads": 1}),
            ("LAMMPS gran/hooke/history 1x1", {"tpl": tpl_h, "np": 1, "omp": 0, "vars": LAMMPS_BED_VARS}),
            ("LAMMPS gran/hooke/history 2x1", {"tpl": tpl_h, "np": 2, "omp": 0, "vars": LAMMPS_BED_VARS}),
            ("LAMMPS gran/hooke/history 1x2omp", {"tpl": tpl_h, "np": 1, "omp": 2, "vars": LAMMPS_BED_VARS}),
            ("LAMMPS granular 1x1", {"tpl": tpl_g, "np": 1, "omp": 0, "vars": plain}),
            ("LAMMPS granular 2x1", {"tpl": tpl_g, "np": 2, "omp": 0, "vars": plain}),
        ]
    roll = dict(LAMMPS_BED_VARS, **ROLL_VARS)
    return [
        ("sinter 1t", {"threads": 1}),
        ("sinter 2t", {"threads": 2}),
        ("LAMMPS granular+rolling+twisting 1x1", {"tpl": tpl_g, "np": 1, "omp": 0, "vars": roll}),
        ("LAMMPS granular+rolling+twisting 2x1", {"tpl": tpl_g, "np": 2, "omp": 0, "vars": roll}),
    ]


def run_config(name, cfg, scene, data, steps, outdir, sets=()):
    steps = cfg.get("nsteps", steps)
    sets = cfg.get("sets", sets)
    if "threads" in cfg:
        return run_sinter(scene, outdir, cfg["threads"],
                          sets=[f"run.duration=Steps({steps})", f"run.log_interval=Steps({steps})", *sets])
    return run_lmp(cfg["tpl"], data, steps, np=cfg["np"], omp=cfg["omp"], variables=cfg["vars"], logdir=outdir)


def nice_steps(x):
    """Round up to 2 significant figures."""
    if x <= 100:
        return 100
    e = 10 ** (int(math.log10(x)) - 1)
    return int(math.ceil(x / e) * e)


def measure(label, configs, scene_for, data, n_particles, outroot, min_seconds, repeat, fixed_steps=None,
            cal_steps=None, sets=()):
    """Calibrate the step count, then run every config `repeat` times (interleaved), keep the best."""
    res = {"configs": {}}
    if fixed_steps:
        steps = fixed_steps
    else:
        cal = cal_steps or max(100, int(1.5e7 / n_particles))
        best_rate = 0.0
        res["calibration"] = {}
        for name, cfg in configs:
            r = run_config(name, cfg, scene_for(name), data, cal, os.path.join(outroot, "cal", slug(name)), sets)
            rate = r["steps"] / r["loop"]
            res["calibration"][name] = {"steps": r["steps"], "loop": r["loop"], "steps_per_s": rate,
                                        "others_cores": r.get("others_cores"), "bonds": r.get("bonds"),
                                        "final": r.get("final"), "systems": r.get("systems"),
                                        "breakdown": r.get("breakdown")}
            log(f"[{label}] calibrate {name}: {cal} steps in {r['loop']:.3f} s ({rate:.0f} steps/s)")
            best_rate = max(best_rate, rate)
        steps = nice_steps(min_seconds * 1.3 * best_rate)
    res["steps"] = steps
    log(f"[{label}] {steps} steps per run, {repeat} repeats")
    runs = {name: [] for name, _ in configs}
    for k in range(repeat):
        for name, cfg in configs:
            r = run_config(name, cfg, scene_for(name), data, steps, os.path.join(outroot, slug(name), str(k)), sets)
            r["particle_steps_per_s"] = r["particles"] * r["steps"] / r["loop"]
            r["steps_per_s"] = r["steps"] / r["loop"]
            log(f"[{label}] {name} #{k}: loop {r['loop']:.2f} s, {r['particle_steps_per_s']:.3e} particle-steps/s, "
                f"RSS {(r.get('rss_kb') or 0)/1024:.0f} MB, CPU {r.get('cpu_pct')}%, others {r.get('others_cores')} cores")
            runs[name].append(r)
    for name, rs in runs.items():
        best = min(rs, key=lambda r: r["loop"])
        best["all_loops"] = [r["loop"] for r in rs]
        best["short"] = best["loop"] < min_seconds
        res["configs"][name] = best
    return res


def slug(s):
    return re.sub(r"[^A-Za-z0-9]+", "_", s).strip("_")


CONFIG_FILTER = []      # --configs: rerun only these configurations (name substrings)


def filtered(configs, prev):
    """With --configs: the matching configurations, and the earlier result to merge into (same steps)."""
    if not CONFIG_FILTER:
        return configs, None
    if not (prev and prev.get("configs")):
        return configs, None                 # nothing to merge into: run everything
    return [(n, c) for n, c in configs if any(f in n for f in CONFIG_FILTER)], prev


def merged(prev, r):
    if not prev:
        return r
    prev["configs"].update(r["configs"])
    prev.setdefault("reran", []).append({"configs": sorted(r["configs"]), "filter": list(CONFIG_FILTER),
                                         "time": time.strftime("%Y-%m-%d %H:%M:%S")})
    return prev


def workload_beds(work, sizes, min_seconds, repeat, results):
    out = results.setdefault("beds", {})
    for n in sizes:
        d, side, height, states = prepare_bed(work, n)
        for tag in ("settled",) + (("falling",) if n == 10000 and not TILE.get("no_falling") else ()):
            parts, data, scenes = write_bed_inputs(d, tag, states[tag], n, side, height, 1000)
            pairs, wallc = count_contacts(parts, side)
            log(f"[bed {n} {tag}] initial state: {pairs} contacts ({2*pairs/n:.2f} per particle), {wallc} wall contacts")
            configs, prev = filtered(bed_configs("beds"), out.get(f"{n}_{tag}"))
            r = measure(f"bed {n} {tag}", configs, lambda name: scenes["sorted" if "sorted" in name else False], data, n,
                        os.path.join(d, f"run_{tag}"), min_seconds, repeat, fixed_steps=prev and prev["steps"])
            r = merged(prev, r)
            # the final state of each code after the same steps: KE, KE_rot, contacts
            phys = physics_check(r, os.path.join(d, f"run_{tag}"), side)
            pe = phys.get("sinter 1t", {}).get("pairs")
            we = phys.get("sinter 1t", {}).get("wall_contacts")
            r.update({"n": n, "state": tag, "contacts_initial": pairs, "wall_contacts_initial": wallc,
                      "contacts_final": pe, "wall_contacts_final": we, "dt": DT, "side": side,
                      "physics": phys, "initial": state_physics(parts, side),
                      "prep_rss_kb": generated_rss(d, n, side, height),
                      "initial_state": states[tag]})
            out[f"{n}_{tag}"] = r
            save(work, results)


def workload_rolling_only(work, min_seconds, repeat, results):
    n = 10000
    d, side, height, states = prepare_bed(work, n)
    parts, data, scenes = write_bed_inputs(d, "settled", states["settled"], n, side, height, 1000)
    pairs, _ = count_contacts(parts, side)
    configs, prev = filtered(bed_configs("rolling"), results.get("rolling"))
    rr = measure("bed 10000 rolling", configs, lambda name: scenes[True], data, n,
                 os.path.join(d, "run_rolling"), min_seconds, repeat, fixed_steps=prev and prev["steps"])
    rr = merged(prev, rr)
    phys = physics_check(rr, os.path.join(d, "run_rolling"), side)
    pe = phys.get("sinter 1t", {}).get("pairs")
    we = phys.get("sinter 1t", {}).get("wall_contacts")
    rr.update({"n": n, "state": "settled", "contacts_initial": pairs, "contacts_final": pe,
               "wall_contacts_final": we, "lammps_vars": ROLL_VARS, "physics": phys})
    results["rolling"] = rr
    save(work, results)


# =============================================================== the impact

IMPACT_SCENE = os.path.join(ROOT, "scenes", "impact78.ron")
# impact78.ron's contact parameters (materials glass / projectile, pairs entry)
GL = {"kn": 5.91e4, "cn": 1.16, "kt": 1.69e4, "ct": 1.30, "mu": 0.141, "mu_r": 0.1, "mu_t": 0.05}
PROJ_KN, PROJ_EPS = 3.5e6, 0.4
IMPACT_FIXED = ["run.dt=Auto(steps_per_collision: 50)", "run.stop_when=None", "run.output_interval=None",
                "run.energy_ledger=false"]


def restitution_cn(k, mu, eps):
    le = math.log(eps)
    return -2.0 * le * math.sqrt(k * mu / (math.pi ** 2 + le ** 2))


def prepare_impact(work):
    d = os.path.join(work, "impact")
    init = os.path.join(d, "init")
    run_sinter(IMPACT_SCENE, init, 1, timed=False, sets=["run.duration=Steps(1)", "run.output_interval=Steps(1)",
                                            "run.dt=Auto(steps_per_collision: 50)", "run.stop_when=None"])
    parts = read_particles(os.path.join(init, "particles-000000.csv"))
    parts.sort(key=lambda p: int(p["id"]))
    with open(os.path.join(init, "bonds-000000.csv"), newline="") as fh:
        bonds = list(csv.DictReader(fh))
    with open(os.path.join(init, "summary.json")) as fh:
        s = json.load(fh)
    dt = s["provenance"]["dt"]
    ptype = [2 if p["projectile"] == "1" else 1 for p in parts]
    atoms = lammps_atoms(parts, ptype)
    for a, p in zip(atoms, parts):
        a["mol"] = 2 if p["projectile"] == "1" else 1
    xs = [a["x"] for a in atoms] + [a["y"] for a in atoms] + [a["z"] for a in atoms]
    L = max(abs(v) for v in xs) + 0.02
    box = (-L, L, -L, L, -L, L)
    lb = []
    geo = []
    for k, b in enumerate(bonds):
        i, j = int(b["a"]), int(b["b"])
        pi, pj = parts[i], parts[j]
        r0 = math.dist((pi["x"], pi["y"], pi["z"]), (pj["x"], pj["y"], pj["z"]))
        z, youngs, area = float(b["z"]), float(b["youngs"]), float(b["area"])
        kb = youngs * area / z
        keff = KN_GL() + kb
        s_sum = pi["radius"] + pj["radius"]
        if b["limit_kind"] == "strain":
            # sinter: break when |rho|/z - 1 > eps_max  <=>  |rho| > z (1 + eps_max)
            r_break = z * (1.0 + float(b["limit"]))
        else:
            # stress on the net normal force ~ k_eff (rho - rho0) over A_eff
            r_break = r0 + float(b["limit"]) * area / keff
        eps_c = (r_break - r0) / r0
        lb.append((i + 1, j + 1, k + 1))
        geo.append({"k_b": kb, "k_eff": keff, "r0": r0, "z": z, "eps_c": eps_c, "x0": s_sum - r0,
                    "damping": float(b["damping"])})
    data = os.path.join(d, "impact78.data")
    make_data.write_data(data, atoms, box, style="bpm/sphere", bonds=lb, ntypes=2, nbondtypes=len(lb),
                         title="sinter impact78 initial state (90 beads + projectile)")
    mb = parts[0]["mass"]
    mp = [p for p in parts if p["projectile"] == "1"][0]
    mu_bp = mb * mp["mass"] / (mb + mp["mass"])
    cn_bp = restitution_cn(PROJ_KN, mu_bp, PROJ_EPS)
    rb, rp = parts[0]["radius"], mp["radius"]
    reff_bb, reff_bp = rb / 2.0, rb * rp / (rb + rp)
    models = {}
    for style in ("spring", "rotational"):
        path = os.path.join(d, f"model_{style}.in")
        with open(path, "w") as fh:
            fh.write(impact_model(style, geo, cn_bp, reff_bb, reff_bp, rb, rp))
        models[style] = path
    skin = 0.3 * min(p["radius"] for p in parts)     # sinter's default neighbour skin
    return {"dir": d, "data": data, "models": models, "dt": dt, "skin": skin, "bonds": len(lb),
            "particles": len(parts), "cn_bead_projectile": cn_bp, "mu_bead_projectile": mu_bp,
            "eps_c": [g["eps_c"] for g in geo], "k_eff": [g["k_eff"] for g in geo]}


def KN_GL():
    return GL["kn"]


def impact_model(style, geo, cn_bp, reff_bb, reff_bp, rb, rp):
    """pair/bond coefficients for impact78.in (see docs/performance.md for the mapping)."""
    # rolling: sinter ConstantTorque(mu_r) = torque mu_r min(l_i, l_j) |F_N| (an impulse that cannot reverse);
    # LAMMPS rolling sds: torque cap R_eff mu_roll F_n -> mu_roll = mu_r min(l)/R_eff, with l ~ the smaller radius
    # and a stiff spring (k_roll = k_t, gamma_roll = C_t) standing in for the impulse.
    mur_bb = GL["mu_r"] * rb / reff_bb
    mur_bp = GL["mu_r"] * min(rb, rp) / reff_bp
    # twisting: sinter ConstantTorque(mu_t) = mu_t r_c |F_N|; LAMMPS `twisting marshall` (cap 2/3 a mu_s F_n,
    # k = 0.5 k_t a^2, both from the contact radius a) is the only law with the r_c scaling.
    L = [f"# generated by bench/compare.py: LAMMPS model for scenes/impact78.ron ({style} bonds)",
         "pair_style granular"]

    def coeff(kn, cn, mur):
        return (f"hooke {kn!r} {cn!r} damping velocity tangential linear_history {GL['kt']!r} "
                f"{GL['ct'] / cn!r} {GL['mu']!r} rolling sds {GL['kt']!r} {GL['ct']!r} {mur!r} twisting marshall")
    L.append(f"pair_coeff 1 1 {coeff(GL['kn'], GL['cn'], mur_bb)}")
    L.append(f"pair_coeff 1 2 {coeff(PROJ_KN, cn_bp, mur_bp)}")
    L.append(f"pair_coeff 2 2 {coeff(PROJ_KN, cn_bp, mur_bp)}")
    if style == "spring":
        # F = k (r - r0) + gamma (r^ . v_rel); k = k_n + Y A/z (sinter's bonded pair near rest: the SSDEM
        # spring and the bond in parallel), gamma = C_n (sinter's SSDEM dashpot acts on bonded pairs;
        # the bonds' own damping is 0), eps_c from sinter's limit.
        L.append("bond_style bpm/spring smooth no overlay/pair no")
        for k, g in enumerate(geo, 1):
            L.append(f"bond_coeff {k} {g['k_eff']!r} {g['eps_c']!r} {GL['cn'] + g['damping']!r}")
        L.append("fix integ all nve/sphere")
    else:
        # bpm/rotational: k_r = k_eff, k_s = k_t (sinter's uncapped tangential spring on bonded pairs),
        # k_t(twist) and k_b(bend) ~ sinter's beta-law stiffnesses (beta = 0.5, R* = r/2);
        # f_r,c = k_eff eps_c r0 (tension), f_s,c = mu_s k_n x0 (sinter's shear failure at rest), torques never break.
        rstar = 0.5 * reff_bb
        L.append("bond_style bpm/rotational smooth no overlay/pair no")
        for k, g in enumerate(geo, 1):
            frc = g["k_eff"] * g["eps_c"] * g["r0"]
            fsc = GL["mu"] * GL["kn"] * max(g["x0"], 1e-9)
            ktw = 2 * GL["kt"] * rstar ** 2
            kbend = GL["kn"] * rstar ** 2
            L.append(f"bond_coeff {k} {g['k_eff']!r} {GL['kt']!r} {ktw!r} {kbend!r} {frc!r} {fsc!r} 1e10 1e10 "
                     f"{GL['cn']!r} {GL['ct']!r} 0.0 0.0")
        L.append("fix integ all nve/bpm/sphere")
    return "\n".join(L) + "\n"


def workload_impact(work, min_seconds, repeat, results):
    """The staged run as shipped, then both codes at sinter's fine dt for the same simulated time."""
    imp = prepare_impact(work)
    d = imp["dir"]
    nrep = max(5, repeat)        # short runs: more repeats

    # 1. the staged run, as shipped (default outputs, stop rule, fragment analysis)
    staged = {}
    for threads in (1, 2):
        rs = []
        for k in range(nrep):
            rs.append(run_sinter(IMPACT_SCENE, os.path.join(d, "staged", f"t{threads}", str(k)), threads))
        best = min(rs, key=lambda x: x["process_wall"])
        best["all_process_walls"] = [x["process_wall"] for x in rs]
        best["all_loops"] = [x["loop"] for x in rs]
        best["runs_per_minute"] = 60.0 / best["process_wall"]
        staged[f"threads={threads}"] = best
        log(f"[impact staged] threads={threads}: process {best['process_wall']:.3f} s, loop "
            f"{best['loop']:.3f} s, {best['steps']} steps, {best['runs_per_minute']:.0f} runs/min")
    results["impact_staged"] = staged
    save(work, results)

    # 2. fixed dt = the staged run's fine step, for the simulated time the staged run covers
    sim_t = staged["threads=1"]["simulated_time"]
    steps = int(math.ceil(sim_t / imp["dt"]))
    tpl = os.path.join(LMPDIR, "impact78.in")
    lv = lambda style: {"model": imp["models"][style], "dt": repr(imp["dt"]), "skin": repr(imp["skin"])}
    configs = [
        ("sinter 1t", {"threads": 1}),
        ("sinter 2t", {"threads": 2}),
        ("LAMMPS bpm/spring 1x1", {"tpl": tpl, "np": 1, "omp": 0, "vars": lv("spring")}),
        ("LAMMPS bpm/rotational 1x1", {"tpl": tpl, "np": 1, "omp": 0, "vars": lv("rotational")}),
        ("LAMMPS bpm/spring 2x1", {"tpl": tpl, "np": 2, "omp": 0, "vars": lv("spring")}),
    ]
    r = measure("impact fixed dt", configs, lambda name: IMPACT_SCENE, imp["data"], imp["particles"],
                os.path.join(d, "fixed"), min_seconds, nrep, fixed_steps=steps, sets=IMPACT_FIXED)
    for name, c in r["configs"].items():
        c["runs_per_minute"] = 60.0 / c["process_wall"]
        c["runs_per_minute_loop"] = 60.0 / c["loop"]
    r["simulated_time"] = steps * imp["dt"]

    # 3. sinter's staged schedule in both codes (fine steps, then coarse ones, as the staged run took them),
    #    outputs and stop rule off in sinter as in 2.
    st1 = staged["threads=1"]
    nf, nc, cdt = st1["fine_steps"], st1["coarse_steps"], st1["coarse_dt"]
    sched = lambda style: dict(lv(style), ncoarse=str(nc), dtcoarse=repr(cdt))
    ssets = ["run.stop_when=None", "run.output_interval=None", "run.energy_ledger=false"]
    sconfigs = [
        ("sinter 1t", {"threads": 1, "nsteps": nf + nc, "sets": ssets}),
        ("sinter 2t", {"threads": 2, "nsteps": nf + nc, "sets": ssets}),
        ("LAMMPS bpm/spring 1x1", {"tpl": tpl, "np": 1, "omp": 0, "nsteps": nf, "vars": sched("spring")}),
        ("LAMMPS bpm/rotational 1x1", {"tpl": tpl, "np": 1, "omp": 0, "nsteps": nf, "vars": sched("rotational")}),
    ]
    rs = measure("impact staged schedule", sconfigs, lambda name: IMPACT_SCENE, imp["data"], imp["particles"],
                 os.path.join(d, "schedule"), min_seconds, nrep, fixed_steps=nf + nc)
    for name, c in rs["configs"].items():
        c["runs_per_minute"] = 60.0 / c["process_wall"]
    rs.update({"fine_steps": nf, "coarse_steps": nc, "dt": imp["dt"], "coarse_dt": cdt,
               "simulated_time": st1["simulated_time"], "particles": imp["particles"], "bonds": imp["bonds"]})
    results["impact_schedule"] = rs
    r.update({k: v for k, v in imp.items() if k not in ("models",)})
    r["eps_c_range"] = [min(imp["eps_c"]), max(imp["eps_c"])]
    r["k_eff_range"] = [min(imp["k_eff"]), max(imp["k_eff"])]
    del r["eps_c"], r["k_eff"]
    results["impact_fixed"] = r
    save(work, results)


# =============================================================== the sweep

def subset_sweep(work):
    """A 72-run slice of scenes/paper_sweep.ron (its first 2 impact points), for --quick."""
    src = open(os.path.join(ROOT, "scenes", "paper_sweep.ron")).read()
    tuples = re.findall(r"\(\s*-?[0-9.]+e-3,\s*-?[0-9.]+e-3\s*\)", src)
    body = src[src.index("Sweep("):]
    block = body[body.index('Param(path: "projectiles[0].aim"'):]
    block = block[:block.index("]),") + 3]
    new_block = f'Param(path: "projectiles[0].aim", values: [{", ".join(tuples[:2])}]),'
    body = body.replace(block, new_block)
    body = body.replace('base: "impact78.ron"', f'base: "{os.path.join(ROOT, "scenes", "impact78.ron")}"')
    body = body.replace('experiment: "../data/experiment1_fragments.csv"',
                        f'experiment: "{os.path.join(ROOT, "data", "experiment1_fragments.csv")}"')
    path = os.path.join(work, "sweep", "paper_sweep_subset.ron")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as fh:
        fh.write("// generated by bench/compare.py: the first 2 impact points of scenes/paper_sweep.ron\n" + body)
    return path


def workload_sweep(work, quick, results):
    sweep_file = subset_sweep(work) if quick else os.path.join(ROOT, "scenes", "paper_sweep.ron")
    out = results.setdefault("sweep_quick" if quick else "sweep", {})
    for threads in (1, 2):
        od = os.path.join(work, "sweep", f"{'subset' if quick else 'full'}_t{threads}")
        if os.path.isdir(od):
            shutil.rmtree(od)      # a leftover folder would be resumed, not rerun
        os.makedirs(os.path.dirname(od), exist_ok=True)
        tf = od + ".time.txt"
        cmd = [TIME, "-v", "-o", tf, SINTER, "sweep", sweep_file, "--out", od, "--threads", str(threads), "--quiet"]
        waited, busy = wait_idle()
        la = loadavg()
        b0 = cpu_busy()
        t0 = time.perf_counter()
        p = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        wall = time.perf_counter() - t0
        b1 = cpu_busy()
        if p.returncode != 0:
            sys.exit(f"sweep failed ({p.returncode}):\n{p.stdout[-3000:]}")
        with open(os.path.join(od, "sweep.csv"), newline="") as fh:
            rows = list(csv.DictReader(fh))
        done = [r for r in rows if r["status"] in ("completed", "stopped")]
        per = sorted(float(r["wall_seconds"]) for r in done)
        t = parse_time(tf)
        r = {"threads": threads, "runs": len(done), "wall": wall, "runs_per_minute": 60.0 * len(done) / wall,
             "median_run_seconds": per[len(per) // 2] if per else None, "rss_kb": t.get("rss_kb"),
             "cpu_pct": t.get("cpu_pct"), "load_before": la, "busy_before": busy, "waited": waited,
             "others_cores": others(b0, b1, wall, t), "closing_line": p.stdout.strip().splitlines()[-1:],
             "command": " ".join(cmd[4:])}
        out[f"t{threads}"] = r
        log(f"[sweep] threads={threads}: {len(done)} runs in {wall:.1f} s = {r['runs_per_minute']:.0f} runs/min")
        save(work, results)


# ========================================================= sinter's own bench

def workload_bench(work, quick, results):
    """`sinter bench` (src/tools/bench.rs: freshly generated RandomPacking beds, 1 and 2 threads)."""
    js = os.path.join(work, "sinter_bench.json")
    tf = os.path.join(work, "sinter_bench.time.txt")
    cmd = [TIME, "-v", "-o", tf, SINTER, "bench", "--json", js] + (["--quick"] if quick else [])
    waited, busy = wait_idle()
    la = loadavg()
    b0 = cpu_busy()
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.perf_counter() - t0
    b1 = cpu_busy()
    if p.returncode != 0:
        sys.exit(f"sinter bench failed ({p.returncode}):\n{p.stdout[-3000:]}")
    log(p.stdout)
    with open(js) as fh:
        rows = json.load(fh)["results"]
    t = parse_time(tf)
    results["sinter_bench"] = {"quick": quick, "rows": rows, "wall": wall, "rss_kb": t.get("rss_kb"),
                               "load_before": la, "busy_before": busy, "waited": waited,
                               "others_cores": others(b0, b1, wall, t), "stdout": p.stdout,
                               "command": " ".join(cmd[4:])}
    save(work, results)


# ================================================================= reports

def save(work, results):
    path = os.path.join(work, "results.json")
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        json.dump({k: v for k, v in results.items() if not k.startswith("_")}, fh, indent=1, default=str)
    os.replace(tmp, path)


def fmt(x, p=3):
    return "—" if x is None else f"{x:.{p}g}" if isinstance(x, float) else str(x)


def e3(x):
    return "—" if x is None else f"{x:.3e}"


def conditions(results):
    """Other processes' CPU use during the timed runs (cores; the machine has NCPU)."""
    rows = []

    def add(label, runs):
        oc = [r.get("others_cores") for r in runs if r.get("others_cores") is not None]
        la = [r.get("load_before") for r in runs if r.get("load_before") is not None]
        if oc:
            rows.append(f"| {label} | {len(oc)} | {sum(oc) / len(oc):.2f} | {max(oc):.2f} | "
                        f"{min(la):.2f} – {max(la):.2f} |")
    for key, b in sorted((results.get("beds") or {}).items()):
        add(f"bed {key}", list(b["configs"].values()))
    if results.get("rolling"):
        add("rolling", list(results["rolling"]["configs"].values()))
    for key in ("impact_staged", "impact_fixed", "impact_schedule"):
        v = results.get(key)
        if v:
            add(key, list(v.get("configs", v).values()))
    for key in ("sweep", "sweep_quick"):
        if results.get(key):
            add(key, list(results[key].values()))
    if results.get("sinter_bench"):
        add("sinter bench", [results["sinter_bench"]])
    if not rows:
        return []
    return ["### Conditions: CPU used by other processes during the kept (best) runs\n",
            "| workload | runs | mean other cores | max other cores | 1-min load average before runs |",
            "|---|---|---|---|---|", *rows, ""]


def tables(results):
    L = []
    beds = results.get("beds", {})
    if beds:
        L.append("### Beds (gran/hooke/history): particle-steps/s, best of the repeats\n")
        L.append("| N | state | contacts (start → end) | steps | sinter 1t | sinter 2t | LAMMPS 1 rank | LAMMPS 2 ranks "
                 "| LAMMPS 1×2 OMP | sinter 1t / LAMMPS 1 | sinter 2t / best LAMMPS 2-core | sinter 2t/1t | LAMMPS 2r/1r "
                 "| LAMMPS granular 1 / 2 ranks | sinter 1t, cell-sorted input |")
        L.append("|" + "---|" * 16)
        for key in sorted(beds, key=lambda k: (beds[k]["n"], beds[k]["state"] != "settled")):
            b = beds[key]
            c = b["configs"]
            g = lambda name: c.get(name, {}).get("particle_steps_per_s")
            s1, s2 = g("sinter 1t"), g("sinter 2t")
            l1, l2, lo = (g("LAMMPS gran/hooke/history 1x1"), g("LAMMPS gran/hooke/history 2x1"),
                          g("LAMMPS gran/hooke/history 1x2omp"))
            gr1, gr2 = g("LAMMPS granular 1x1"), g("LAMMPS granular 2x1")
            best2 = max(x for x in (l2, lo) if x) if (l2 or lo) else None
            flag = " (some < min s)" if any(v.get("short") for v in c.values()) else ""
            L.append(f"| {b['n']} | {b['state']} | {b['contacts_initial']} → {fmt(b.get('contacts_final'))} | "
                     f"{b['steps']}{flag} | {e3(s1)} | {e3(s2)} | {e3(l1)} | {e3(l2)} | {e3(lo)} | "
                     f"{fmt(s1 / l1 if s1 and l1 else None)} | {fmt(s2 / best2 if s2 and best2 else None)} | "
                     f"{fmt(s2 / s1 if s1 and s2 else None)} | {fmt(l2 / l1 if l1 and l2 else None)} | "
                     f"{e3(gr1)} / {e3(gr2)} | {e3(g('sinter 1t sorted input'))} |")
        L.append("")
    if beds:
        L.append("### Beds: peak RSS [MB] (/usr/bin/time; for 2 ranks the largest single process)\n")
        L.append("| N | state | sinter 1t | sinter 2t | LAMMPS hooke 1 rank | LAMMPS hooke 2 ranks | LAMMPS 1×2 OMP "
                 "| LAMMPS granular 1 rank | sinter, same N from a generated RandomPacking (settling run) |")
        L.append("|---|---|---|---|---|---|---|---|---|")
        mb = lambda x: "—" if not x else f"{x / 1024:.0f}"
        for key in sorted(beds, key=lambda k: (beds[k]["n"], beds[k]["state"] != "settled")):
            b = beds[key]
            c = b["configs"]
            g = lambda name: c.get(name, {}).get("rss_kb")
            L.append(f"| {b['n']} | {b['state']} | {mb(g('sinter 1t'))} | {mb(g('sinter 2t'))} | "
                     f"{mb(g('LAMMPS gran/hooke/history 1x1'))} | {mb(g('LAMMPS gran/hooke/history 2x1'))} | "
                     f"{mb(g('LAMMPS gran/hooke/history 1x2omp'))} | {mb(g('LAMMPS granular 1x1'))} | "
                     f"{mb(b.get('prep_rss_kb'))} |")
        L.append("")
    if beds or results.get("rolling"):
        L.append("### Same physics? Final state after the timed steps, from the same initial state\n")
        L.append("| workload | steps | code | KE [J] | KE_rot [J] | overlapping pairs | KE vs sinter | pairs vs sinter |")
        L.append("|---|---|---|---|---|---|---|---|")
        items = [(f"{b['n']} {b['state']}", b) for _, b in sorted(beds.items(), key=lambda kv: (kv[1]["n"], kv[1]["state"] != "settled"))]
        if results.get("rolling"):
            items.append(("10000 settled, rolling + twisting", results["rolling"]))
        for label, b in items:
            for name, v in (b.get("physics") or {}).items():
                if name.endswith("2t") or "2x1" in name or "omp" in name:
                    continue      # same as the 1-thread / 1-rank row (sinter: bit-identical)
                kv = v.get("ke_vs_sinter")
                pv = v.get("pairs_vs_sinter")
                ref = name == "sinter 1t"
                kvs = "—" if kv is None or ref else f"{100 * kv:+.2f} %"
                pvs = "—" if pv is None or ref else f"{pv:+d}"
                L.append(f"| {label} | {b['steps']} | {name} | {v['ke']:.5e} | {v.get('ke_rot') or 0:.4e} | "
                         f"{v.get('pairs')} | {kvs} | {pvs} |")
        L.append("")
    rl = results.get("rolling")
    if rl:
        c = rl["configs"]
        g = lambda name: c.get(name, {}).get("particle_steps_per_s")
        s1, s2 = g("sinter 1t"), g("sinter 2t")
        l1, l2 = g("LAMMPS granular+rolling+twisting 1x1"), g("LAMMPS granular+rolling+twisting 2x1")
        L.append("### 10^4 bed with rolling + twisting: particle-steps/s\n")
        L.append("| steps | sinter 1t | sinter 2t | LAMMPS 1 rank | LAMMPS 2 ranks | sinter 1t / LAMMPS 1 | "
                 "sinter 2t / LAMMPS 2 | sinter 2t/1t | LAMMPS 2r/1r |")
        L.append("|" + "---|" * 9)
        L.append(f"| {rl['steps']} | {e3(s1)} | {e3(s2)} | {e3(l1)} | {e3(l2)} | {fmt(s1 / l1 if s1 and l1 else None)} | "
                 f"{fmt(s2 / l2 if s2 and l2 else None)} | {fmt(s2 / s1 if s1 and s2 else None)} | "
                 f"{fmt(l2 / l1 if l1 and l2 else None)} |")
        L.append("")
    im = results.get("impact_fixed")
    if im:
        L.append(f"### Impact, fixed dt = {im['dt']:.5g} s (the staged run's fine step), {im['steps']} steps "
                 f"= {im.get('simulated_time', im['steps'] * im['dt']):.4g} s simulated, {im['particles']} particles\n")
        L.append("| config | loop [s] | steps/s | vs LAMMPS bpm/spring 1x1 | process wall [s] | runs/min (process) "
                 "| bonds intact at end (of total) | peak RSS [MB] |")
        L.append("|---|---|---|---|---|---|---|---|")
        ref = im["configs"].get("LAMMPS bpm/spring 1x1", {}).get("steps_per_s")
        for name, r in im["configs"].items():
            intact = (r.get("bonds") or {}).get("intact") if r["code"] == "sinter" else (r.get("final") or {}).get("bonds")
            L.append(f"| {name} | {r['loop']:.3f} | {r['steps_per_s']:.4g} | "
                     f"{fmt(r['steps_per_s'] / ref if ref else None)} | {fmt(r.get('process_wall'))} | "
                     f"{fmt(r.get('runs_per_minute'))} | {fmt(intact)} ({im.get('bonds')}) | "
                     f"{(r.get('rss_kb') or 0) / 1024:.1f} |")
        L.append("")
    sc = results.get("impact_schedule")
    if sc:
        L.append(f"### Impact, sinter's staged schedule in both codes: {sc['fine_steps']} steps at {sc['dt']:.4g} s "
                 f"then {sc['coarse_steps']} at {sc['coarse_dt']:.4g} s = {sc['simulated_time']:.4g} s simulated "
                 f"(sinter outputs and stop rule off)\n")
        L.append("| config | loop [s] | steps/s | process wall [s] | runs/min (process) | runs/min (loop only) "
                 "| bonds intact at end | peak RSS [MB] |")
        L.append("|---|---|---|---|---|---|---|---|")
        for name, r in sc["configs"].items():
            intact = (r.get("bonds") or {}).get("intact") if r["code"] == "sinter" else (r.get("final") or {}).get("bonds")
            L.append(f"| {name} | {r['loop']:.3f} | {r['steps_per_s']:.4g} | {fmt(r.get('process_wall'))} | "
                     f"{fmt(r.get('runs_per_minute'))} | {60.0 / r['loop']:.0f} | {fmt(intact)} | "
                     f"{(r.get('rss_kb') or 0) / 1024:.1f} |")
        L.append("")
    st = results.get("impact_staged")
    if st:
        L.append("### Impact, staged step, as shipped (`sinter run scenes/impact78.ron`)\n")
        L.append("| threads | steps (fine + coarse) | simulated [s] | loop [s] | process wall [s] | runs/min | "
                 "bonds intact | peak RSS [MB] |")
        L.append("|---|---|---|---|---|---|---|---|")
        for k, r in st.items():
            L.append(f"| {k} | {r['steps']} ({r['fine_steps']} + {r['coarse_steps']}) | {r['simulated_time']:.4g} | "
                     f"{r['loop']:.3f} | {r['process_wall']:.3f} | {r['runs_per_minute']:.0f} | "
                     f"{(r.get('bonds') or {}).get('intact')} | {(r.get('rss_kb') or 0) / 1024:.1f} |")
        L.append("")
    sb = results.get("sinter_bench")
    if sb:
        L.append(f"### `sinter bench{' --quick' if sb['quick'] else ''}` (generated loose beds, src/tools/bench.rs)\n")
        L.append("| workload | particles | threads | steps | seconds | particle-steps/s |")
        L.append("|---|---|---|---|---|---|")
        for r in sb["rows"]:
            L.append(f"| {r['workload']} | {r['particles']} | {r['threads']} | {r['steps']} | {r['seconds']:.3f} | "
                     f"{r['particle_steps_per_s']:.3e} |")
        L.append("")
    for key in ("sweep", "sweep_quick"):
        sw = results.get(key)
        if sw:
            L.append(f"### Sweep ({'scenes/paper_sweep.ron, 1008 runs' if key == 'sweep' else '72-run subset'})\n")
            L.append("| threads | runs | wall [s] | runs/min | median run [s] | peak RSS [MB] |")
            L.append("|---|---|---|---|---|---|")
            for k, r in sorted(sw.items()):
                L.append(f"| {r['threads']} | {r['runs']} | {r['wall']:.1f} | {r['runs_per_minute']:.0f} | "
                         f"{fmt(r['median_run_seconds'])} | {(r.get('rss_kb') or 0) / 1024:.0f} |")
            L.append("")
    L += conditions(results)
    return "\n".join(L)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="10^3 and 10^4 only, >= 2 s runs, a 72-run sweep")
    ap.add_argument("--only", nargs="+", choices=["beds", "rolling", "impact", "sweep", "bench"],
                    default=["beds", "rolling", "impact", "sweep", "bench"])
    ap.add_argument("--sizes", type=int, nargs="+")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--min-seconds", type=float)
    ap.add_argument("--work", default=os.path.join(ROOT, "runs", "compare"))
    ap.add_argument("--max-busy", type=float, default=0.15,
                    help="before each timed run wait until other processes use less than this many cores")
    ap.add_argument("--max-wait", type=float, default=300.0, help="... but at most this many seconds")
    ap.add_argument("--tables-only", action="store_true", help="print the tables of WORK/results.json")
    ap.add_argument("--plots-only", action="store_true",
                    help="write WORK/cost_vs_n.svg and WORK/cost_vs_threads.svg from WORK/results.json")
    ap.add_argument("--prep-only", action="store_true",
                    help="only settle the beds of --sizes (cached in WORK/bedN/prep) and exit: untimed")
    ap.add_argument("--tile100k", action="store_true",
                    help="10^5 bed = the settled 10^4 bed tiled 5 x 2 instead of its own 10^5 settling run "
                         "(and a 10^6 bed in --sizes = the 10^4 bed tiled 10 x 10)")
    ap.add_argument("--configs", nargs="+", default=[],
                    help="beds/rolling: rerun only configurations whose names contain one of these strings, "
                         "with the step count of the earlier result in WORK, and merge them into it")
    ap.add_argument("--no-falling", action="store_true", help="skip the 10^4 falling-state bed")
    ap.add_argument("--no-build", action="store_true", help="do not run `cargo build --release`; use the binary as is")
    ap.add_argument("--sinter", help="sinter binary (default target/release/sinter); copied to WORK/bin first")
    a = ap.parse_args()
    work = os.path.abspath(a.work)
    IDLE["max_busy"], IDLE["max_wait"] = a.max_busy, a.max_wait
    TILE["on"] = a.tile100k
    TILE["no_falling"] = a.no_falling
    CONFIG_FILTER[:] = a.configs
    os.makedirs(work, exist_ok=True)
    results = {}
    rpath = os.path.join(work, "results.json")
    if os.path.exists(rpath):
        with open(rpath) as fh:
            try:
                results = json.load(fh)
            except json.JSONDecodeError as e:
                sys.exit(f"{rpath}:{e.lineno}:{e.colno}: not valid JSON ({e.msg}); "
                         "fix or remove it (it holds the results merged across runs)")
    if a.tables_only:
        print(tables(results))
        return
    if a.plots_only:
        if not os.path.exists(rpath):
            sys.exit(f"--plots-only: no {rpath} (run compare.py with this --work first)")
        write_plots(results, work)
        return
    sizes = a.sizes or ([1000, 10000] if a.quick else [1000, 10000, 100000])
    min_s = a.min_seconds or (2.0 if a.quick else 5.0)
    ensure_tools(build=not a.no_build, sinter=a.sinter, work=work)
    results["machine"] = machine()
    results["machine"]["load_at_start"] = os.getloadavg()
    results["machine"]["started"] = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    results["settings"] = {"quick": a.quick, "sizes": sizes, "repeat": a.repeat, "min_seconds": min_s,
                           "dt": DT, "tau": TAU, "prep_steps": PREP_STEPS}
    save(work, results)
    if a.prep_only:
        for n in sizes:
            prepare_bed(work, n)
        return
    if "beds" in a.only:
        workload_beds(work, sizes, min_s, a.repeat, results)
    if "rolling" in a.only:
        workload_rolling_only(work, min_s, a.repeat, results)
    if "impact" in a.only:
        workload_impact(work, min_s, a.repeat, results)
    if "sweep" in a.only:
        workload_sweep(work, a.quick, results)
    if "bench" in a.only:
        workload_bench(work, a.quick, results)
    results["machine"]["load_at_end"] = os.getloadavg()
    results["machine"]["finished"] = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    save(work, results)
    txt = tables(results)
    with open(os.path.join(work, "tables.md"), "w") as fh:
        fh.write(txt + "\n")
    print(txt)
    write_plots(results, work)


def write_plots(results, work):
    """bench/plots.py's SVGs into WORK; a broken results.json or no matplotlib is an error (exit 1)."""
    try:
        import plots
    except ImportError as e:
        sys.exit(f"plots: cannot import bench/plots.py: {e}")
    try:
        plots.write_plots(results, work, log=log)
    except plots.PlotDataError as e:
        sys.exit(f"plots: {os.path.join(work, 'results.json')}: {e}")
    except ImportError as e:
        sys.exit(f"plots: {e}; install it with `python3 -m pip install -r bench/requirements.txt`")
    except OSError as e:
        log(f"plots: cannot write into {work}: {e}")
        sys.exit(4)


if __name__ == "__main__":
    main()
