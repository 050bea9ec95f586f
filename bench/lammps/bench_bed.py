#!/usr/bin/env python3
"""Bed throughput matrix for LAMMPS (the LAMMPS half of the sinter comparison).

For each size N:
  1. make_data.py bed  -> N-loose.csv / N-loose.data  (seeded lattice-jitter
     bed, ~10 layers, small random velocities: the "settling" state).
  2. optionally settle it with LAMMPS (bed.in, write_data) and export the
     settled state to N-settled.csv with make_data.py data2csv, so sinter can
     start from the very same particles.
  3. run_lammps.py for every (phase, template, config) and append one JSON
     line each to --out; print a markdown table at the end.

    bench_bed.py --work DIR [--sizes 1000 10000] [--settle-steps 40000]
                 [--templates bed bed_granular] [--configs 1 2 1x2omp]
                 [--steps auto] [--repeat 3] [--out results.jsonl]

Configs: "1" = 1 MPI rank, "2" = mpiexec -n 2, "1x2omp" = 1 rank x 2 OpenMP
threads (-sf omp -pk omp 2).  Steps "auto" = clamp(2e7/N, 200, 5000).
Model parameters are the templates' defaults (glass beads, k_n = 5.91e4 N/m,
C_n = 1.16 kg/s, ...); pass --var NAME VALUE to change them.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
PY = sys.executable


def sh(cmd):
    print("+", " ".join(cmd), file=sys.stderr, flush=True)
    subprocess.run(cmd, check=True, stdout=sys.stderr)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", required=True)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--phases", nargs="+", default=["loose", "settled"], choices=["loose", "settled"])
    ap.add_argument("--settle-steps", type=int, default=40000)
    ap.add_argument("--settle-np", type=int, default=1)
    ap.add_argument("--templates", nargs="+", default=["bed", "bed_granular"])
    ap.add_argument("--configs", nargs="+", default=["1", "2"])
    ap.add_argument("--steps", default="auto")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--newton", default="on")
    ap.add_argument("--var", nargs=2, action="append", default=[], metavar=("NAME", "VALUE"))
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    a.work = os.path.abspath(a.work)  # run_lammps.py runs lmp in its log dir
    os.makedirs(a.work, exist_ok=True)
    out = a.out or os.path.join(a.work, "results.jsonl")
    extra = []
    for k, v in a.var:
        extra += ["--var", k, v]

    rows = []
    for n in a.sizes:
        base = os.path.join(a.work, f"bed{n}")
        loose = base + "-loose.data"
        if not os.path.exists(loose):
            sh([PY, os.path.join(HERE, "make_data.py"), "bed", "--n", str(n), "--layers", "10",
                "--fill", "0.9", "--gap", "0.05", "--vel-sigma", "0.05", "--seed", "1",
                "--csv", base + "-loose.csv", "--data", loose, "--box-out", base + "-loose.box"])
        settled = base + "-settled.data"
        if "settled" in a.phases and not os.path.exists(settled):
            sh([PY, os.path.join(HERE, "run_lammps.py"), "bed", "--data", loose,
                "--steps", str(a.settle_steps), "--np", str(a.settle_np),
                "--var", "newton", a.newton, "--var", "write", "1", "--var", "out", settled] + extra)
            sh([PY, os.path.join(HERE, "make_data.py"), "data2csv", settled, base + "-settled.csv",
                "--box-out", base + "-settled.box"])
        steps = int(a.steps) if a.steps != "auto" else max(200, min(5000, int(2e7 / n)))
        for phase in a.phases:
            data = loose if phase == "loose" else settled
            for tpl in a.templates:
                for cfg in a.configs:
                    np_, omp = (1, 2) if cfg == "1x2omp" else (int(cfg), 0)
                    if omp and tpl == "bed_granular":
                        continue  # pair granular has no /omp variant in this build
                    cmd = [PY, os.path.join(HERE, "run_lammps.py"), tpl, "--data", data,
                           "--steps", str(steps), "--np", str(np_), "--omp", str(omp),
                           "--repeat", str(a.repeat), "--var", "newton", a.newton] + extra
                    print("+", " ".join(cmd), file=sys.stderr, flush=True)
                    res = json.loads(subprocess.run(cmd, check=True, stdout=subprocess.PIPE,
                                                    text=True).stdout)
                    res.update({"phase": phase, "config": cfg, "size": n})
                    rows.append(res)
                    with open(out, "a") as fh:
                        fh.write(json.dumps(res) + "\n")
                    print(f"  N={n} {phase} {tpl} cfg={cfg}: {res['particle_steps_per_s']:.3g} "
                          f"particle-steps/s (loop {res['loop_time_from_log']:.3g} s, "
                          f"cpu {res['cpu_use_percent']}%)", file=sys.stderr, flush=True)

    print("| N | phase | template | ranks x threads | steps | loop time [s] (best of runs) | "
          "particle-steps/s | CPU use | Pair/Modify/Comm % |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        t = r["timing_percent"]
        print(f"| {r['particles']} | {r['phase']} | {r['template']} | {r['mpi_tasks']}x{r['omp_threads']} "
              f"| {r['steps']} | {r['loop_time_from_log']:.4g} ({', '.join(f'{x:.3g}' for x in r['loop_times'])}) "
              f"| {r['particle_steps_per_s']:.3g} | {r['cpu_use_percent']}% "
              f"| {t.get('Pair', 0):.0f}/{t.get('Modify', 0):.0f}/{t.get('Comm', 0):.0f} |")


if __name__ == "__main__":
    main()
