#!/usr/bin/env python3
"""Run one LAMMPS template on one data file and print a JSON summary.

    run_lammps.py TEMPLATE --data FILE --steps N [--np P] [--omp T]
                  [--var NAME VALUE ...] [--log DIR] [--lmp PATH]

TEMPLATE is a path or one of the names bed, bed_granular, impact (the .in
files beside this script).  The JSON on stdout has

    particles            atoms in the run (from the "Loop time" line)
    steps                steps in the run
    wall_seconds         wall time of the whole lmp process (start-up,
                         read_data and setup included)
    particle_steps_per_s particles*steps / loop_time_from_log
    loop_time_from_log   X from LAMMPS's own "Loop time of X on P procs ..."
                         (the time-stepping loop only)

and, for the record, mpi_tasks, omp_threads (LAMMPS's own "on P procs"
counts MPI tasks x OpenMP threads), particle_steps_per_s_wall, the
task-timing breakdown (percent of loop time), the LAMMPS version and the
exact command.  If a template does several `run`s, the last "Loop time"
line is used.

The PyPI `lmp` on PATH is a Python wrapper that starts the real binary with
LD_LIBRARY_PATH pointing at the PyPI mpich's libmpi.  To keep the Python
start-up out of wall_seconds this script starts the real binary itself, with
the same LD_LIBRARY_PATH (falls back to `lmp` on PATH).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
LOOP_RE = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")
THREADS_RE = re.compile(r"with (\d+) MPI tasks x (\d+) OpenMP threads")
CPU_RE = re.compile(r"([0-9.]+)% CPU use with")
SECTION_RE = re.compile(r"^(Pair|Bond|Neigh|Comm|Output|Modify|Other)\s*\|.*\|\s*([0-9.]+)\s*$")
VERSION_RE = re.compile(r"^LAMMPS \((.*)\)")


def find_lammps():
    """Return (argv prefix for lmp, env additions, mpiexec path or None)."""
    env = {}
    exe = None
    try:
        from importlib import metadata
        import lammps  # noqa: F401  (the PyPI package)
        pkg = os.path.dirname(sys.modules["lammps"].__file__)
        cand = os.path.join(pkg, "lmp")
        if os.access(cand, os.X_OK):
            exe = cand
        try:
            libmpi = [p for p in metadata.files("mpich") if "libmpi.so" in str(p)][0]
            env["LD_LIBRARY_PATH"] = str(libmpi.locate().parent)
        except Exception:
            pass
    except Exception:
        pass
    if exe is None:
        exe = shutil.which("lmp")
        if exe is None:
            sys.exit("no lmp found: run bench/lammps/install.sh")
        env = {}
    mpiexec = None
    bindir = os.path.dirname(sys.executable)
    for name in ("mpiexec", "mpirun"):
        cand = os.path.join(bindir, name)
        if os.access(cand, os.X_OK):
            mpiexec = cand
            break
    if mpiexec is None:
        mpiexec = shutil.which("mpiexec") or shutil.which("mpirun")
    return [exe], env, mpiexec


def run_once(cmd, env, logdir, logfile, screen):
    """One lmp process; returns the parsed numbers of its last run."""
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, cwd=logdir, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.perf_counter() - t0

    text = ""
    for path in (logfile, screen):
        if os.path.exists(path):
            with open(path) as fh:
                text = fh.read()
            if LOOP_RE.search(text):
                break
    loops = LOOP_RE.findall(text)
    if proc.returncode != 0 or not loops:
        tail = "\n".join((text or proc.stdout).splitlines()[-30:])
        sys.stderr.write(f"lmp failed (rc={proc.returncode}); log in {logdir}\n{proc.stdout[-2000:]}\n{tail}\n")
        sys.exit(1)
    loop_time, procs, steps, atoms = loops[-1]
    loop_time, procs, steps, atoms = float(loop_time), int(procs), int(steps), int(atoms)
    tasks, threads = procs, 1
    m = THREADS_RE.findall(text)
    if m:
        tasks, threads = int(m[-1][0]), int(m[-1][1])
    # timing breakdown of the last run
    last = text[text.rfind("Loop time of"):]
    breakdown = {}
    for line in last.splitlines():
        sm = SECTION_RE.match(line.strip())
        if sm:
            breakdown[sm.group(1)] = float(sm.group(2))
    version = None
    for line in text.splitlines():
        vm = VERSION_RE.match(line.strip())
        if vm:
            version = vm.group(1)
            break
    cm = CPU_RE.findall(last)
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"loop_time": loop_time, "procs": procs, "steps": steps, "atoms": atoms, "wall": wall,
            "tasks": tasks, "threads": threads, "breakdown": breakdown, "version": version,
            "cpu_percent": float(cm[0]) if cm else None,
            "cpu_seconds": (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("template")
    ap.add_argument("--data", required=True)
    ap.add_argument("--steps", type=int, required=True)
    ap.add_argument("--np", type=int, default=1, help="MPI ranks (mpiexec -n); 1 = no mpiexec")
    ap.add_argument("--omp", type=int, default=0, help="OpenMP threads per rank via -sf omp -pk omp T; 0 = off")
    ap.add_argument("--var", nargs=2, action="append", default=[], metavar=("NAME", "VALUE"),
                    help="extra -var for the template (repeatable)")
    ap.add_argument("--log", help="directory for log.lammps/screen (default: a temp dir, removed)")
    ap.add_argument("--lmp", help="lmp executable (default: the PyPI package's binary)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="run k times; report the run with the shortest loop time (all loop times listed)")
    ap.add_argument("--print-command", action="store_true", help="also print the command on stderr")
    a = ap.parse_args(argv)

    tpl = a.template
    if not os.path.exists(tpl):
        cand = os.path.join(HERE, tpl if tpl.endswith(".in") else tpl + ".in")
        if os.path.exists(cand):
            tpl = cand
        else:
            sys.exit(f"template not found: {a.template}")
    tpl = os.path.abspath(tpl)
    data = os.path.abspath(a.data)

    lmp, env_add, mpiexec = find_lammps()
    if a.lmp:
        lmp = [a.lmp]
    env = dict(os.environ)
    if env_add.get("LD_LIBRARY_PATH"):
        old = env.get("LD_LIBRARY_PATH")
        env["LD_LIBRARY_PATH"] = env_add["LD_LIBRARY_PATH"] + (":" + old if old else "")
    env["OMP_NUM_THREADS"] = str(max(1, a.omp))

    logdir = os.path.abspath(a.log) if a.log else tempfile.mkdtemp(prefix="lmp_run_")
    os.makedirs(logdir, exist_ok=True)
    logfile = os.path.join(logdir, "log.lammps")
    screen = os.path.join(logdir, "screen.txt")

    cmd = []
    if a.np > 1:
        if not mpiexec:
            sys.exit("--np > 1 needs mpiexec (pip install mpich)")
        cmd += [mpiexec, "-n", str(a.np)]
    cmd += lmp
    if a.omp > 0:
        cmd += ["-sf", "omp", "-pk", "omp", str(a.omp)]
    cmd += ["-nocite", "-in", tpl, "-log", logfile, "-screen", screen,
            "-var", "data", data, "-var", "nsteps", str(a.steps)]
    for k, v in a.var:
        cmd += ["-var", k, v]
    if a.print_command:
        print(" ".join(cmd), file=sys.stderr)

    runs = []
    for _ in range(max(1, a.repeat)):
        runs.append(run_once(cmd, env, logdir, logfile, screen))
    best = min(runs, key=lambda r: r["loop_time"])
    loop_time, procs, steps, atoms = best["loop_time"], best["procs"], best["steps"], best["atoms"]
    wall, tasks, threads, breakdown, version = (best["wall"], best["tasks"], best["threads"],
                                                best["breakdown"], best["version"])
    out = {
        "particles": atoms,
        "steps": steps,
        "wall_seconds": round(wall, 4),
        "particle_steps_per_s": atoms * steps / loop_time if loop_time > 0 else None,
        "loop_time_from_log": loop_time,
        "mpi_tasks": tasks,
        "omp_threads": threads,
        "particle_steps_per_s_wall": atoms * steps / wall,
        "timing_percent": breakdown,
        "lammps_version": version,
        "cpu_use_percent": best["cpu_percent"],
        "cpu_seconds": round(best["cpu_seconds"], 4),
        "loop_times": [r["loop_time"] for r in runs],
        "template": os.path.basename(tpl),
        "command": " ".join(cmd),
    }
    print(json.dumps(out))
    if not a.log:
        shutil.rmtree(logdir, ignore_errors=True)


if __name__ == "__main__":
    main()
