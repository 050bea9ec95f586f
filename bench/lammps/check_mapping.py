#!/usr/bin/env python3
"""Check the sinter -> LAMMPS parameter mapping with head-on collisions.

Two glass beads hit each other (relative speed 1 m/s) and a third hits the
floor (1 m/s), no gravity, through bed.in (gran/hooke/history) and
bed_granular.in (granular, damping velocity, rolling/twisting off).  The
measured restitution must approach the analytic value of a linear
spring-dashpot with constant C_n,

    e = exp(-C_n/(2 mu) * tau),  tau = pi / sqrt(k_n/mu - (C_n/(2 mu))^2),
    mu = m/2 (pair) or m (wall),

as dt -> 0 (dt = tau/1000 here).  Also prints e at dt = tau/50, the
benchmark step.  Exit status 1 if the fine-dt value misses by > 0.5%.

    check_mapping.py [--kn 5.91e4] [--cn 1.16] [--rad 2.4e-3] [--rho 2500]
"""

import argparse
import math
import os
import re
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from make_data import write_data  # noqa: E402
from run_lammps import find_lammps  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kn", type=float, default=5.91e4)
    ap.add_argument("--cn", type=float, default=1.16)
    ap.add_argument("--rad", type=float, default=2.4e-3)
    ap.add_argument("--rho", type=float, default=2500.0)
    a = ap.parse_args()
    r = a.rad
    m = a.rho * 4.0 / 3.0 * math.pi * r ** 3

    def analytic(mu):
        w = math.sqrt(a.kn / mu - (a.cn / (2 * mu)) ** 2)
        return math.exp(-a.cn / (2 * mu) * math.pi / w)

    e_pp, e_pw = analytic(m / 2), analytic(m)
    base = {"type": 1, "mol": 0, "radius": r, "mass": m, "wx": 0.0, "wy": 0.0, "wz": 0.0}
    atoms = [
        dict(base, id=1, x=0.0, y=0.0, z=10 * r, vx=0.5, vy=0.0, vz=0.0),
        dict(base, id=2, x=2 * r * 1.02, y=0.0, z=10 * r, vx=-0.5, vy=0.0, vz=0.0),
        dict(base, id=3, x=10 * r, y=0.0, z=1.25 * r, vx=0.0, vy=0.0, vz=-1.0),
    ]
    tmp = tempfile.mkdtemp(prefix="lmp_check_")
    data = os.path.join(tmp, "coll.data")
    write_data(data, atoms, (-10 * r, 20 * r, -10 * r, 10 * r, -r, 15 * r))
    lmp, env_add, _ = find_lammps()
    env = dict(os.environ, OMP_NUM_THREADS="1")
    if env_add.get("LD_LIBRARY_PATH"):
        env["LD_LIBRARY_PATH"] = env_add["LD_LIBRARY_PATH"] + ":" + env.get("LD_LIBRARY_PATH", "")

    print(f"analytic e: pair {e_pp:.5f}  wall {e_pw:.5f}  (m = {m:.6g} kg)")
    ok = True
    for tpl, extra in (("bed.in", []), ("bed_granular.in", ["-var", "rolling", "0", "-var", "twist", "none"])):
        # same template, plus a print of the velocities after the run
        src = open(os.path.join(HERE, tpl)).read()
        src += '\nprint "VEL $(vx[1]) $(vx[2]) $(vz[3])"\n'
        inp = os.path.join(tmp, tpl)
        open(inp, "w").write(src)
        for frac in (50, 1000):
            cmd = lmp + ["-nocite", "-log", "none", "-in", inp, "-var", "data", data, "-var", "g", "0",
                         "-var", "kn", repr(a.kn), "-var", "cn", repr(a.cn), "-var", "rad", repr(r),
                         "-var", "rho", repr(a.rho), "-var", "dtfrac", str(frac),
                         "-var", "nsteps", str(10 * frac)] + extra
            out = subprocess.run(cmd, env=env, cwd=tmp, stdout=subprocess.PIPE,
                                 stderr=subprocess.STDOUT, text=True).stdout
            mv = re.search(r"^VEL (\S+) (\S+) (\S+)", out, re.M)
            if not mv:
                sys.exit(out[-2000:])
            v1, v2, v3 = map(float, mv.groups())
            mpp, mpw = (v2 - v1) / 1.0, v3 / 1.0
            line = f"{tpl:16s} dt=tau/{frac:<5d} e_pair {mpp:.5f} ({mpp/e_pp-1:+.2%})  e_wall {mpw:.5f} ({mpw/e_pw-1:+.2%})"
            print(line)
            if frac == 1000 and (abs(mpp / e_pp - 1) > 0.005 or abs(mpw / e_pw - 1) > 0.005):
                ok = False
    print("mapping OK" if ok else "MAPPING MISMATCH")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
