#!/usr/bin/env bash
# Install LAMMPS (PyPI wheel, MPI + OpenMP build with GRANULAR and BPM) and
# the PyPI MPICH it links against.  Idempotent: does nothing if the pinned
# versions are already importable.  Prints the lmp path on the last line.
#
#   bash bench/lammps/install.sh            # install (or check) and print lmp path
#   PYTHON=python3.12 bash bench/lammps/install.sh
#   LAMMPS_SPEC=lammps MPICH_SPEC=mpich bash ...   # unpinned (newest on PyPI)
#
# Needs only pip and PyPI.  Debian's lammps package is too old for this
# comparison (no BPM, old granular models).
set -euo pipefail

PYTHON=${PYTHON:-python3}
LAMMPS_SPEC=${LAMMPS_SPEC:-lammps==2025.7.22.4.0}
MPICH_SPEC=${MPICH_SPEC:-mpich==5.0.2}

have() {
  "$PYTHON" - "$LAMMPS_SPEC" "$MPICH_SPEC" <<'EOF' 2>/dev/null
import sys
from importlib import metadata
for spec in sys.argv[1:]:
    name, _, ver = spec.partition("==")
    got = metadata.version(name)          # raises if absent
    if ver and got != ver:
        sys.exit(1)
EOF
}

if have; then
  echo "install.sh: $LAMMPS_SPEC and $MPICH_SPEC already installed" >&2
else
  echo "install.sh: pip install $LAMMPS_SPEC $MPICH_SPEC" >&2
  "$PYTHON" -m pip install --disable-pip-version-check -q "$LAMMPS_SPEC" "$MPICH_SPEC" >&2
fi

# Locate: the `lmp` console script (a Python wrapper that sets LD_LIBRARY_PATH
# to the PyPI mpich's lib dir and execs the real binary), the real binary, and
# mpiexec (same bin dir as the Python that owns the packages).
read -r LMP_WRAPPER LMP_BIN MPI_LIB MPIEXEC < <("$PYTHON" - <<'EOF'
import os, shutil, sys, sysconfig
from importlib import metadata
import lammps
pkg = os.path.dirname(lammps.__file__)
scripts = sysconfig.get_path("scripts")
wrapper = os.path.join(scripts, "lmp")
if not os.access(wrapper, os.X_OK):
    wrapper = shutil.which("lmp") or "lmp"
lib = [p for p in metadata.files("mpich") if "libmpi.so" in str(p)][0].locate().parent
mpiexec = os.path.join(scripts, "mpiexec")
if not os.access(mpiexec, os.X_OK):
    mpiexec = shutil.which("mpiexec") or "mpiexec"
print(wrapper, os.path.join(pkg, "lmp"), os.path.realpath(lib), mpiexec)
EOF
)

# Smoke test: version and the packages this comparison needs.
HELP=$(OMP_NUM_THREADS=1 "$LMP_WRAPPER" -h 2>&1 || true)
VERSION=$(printf '%s\n' "$HELP" | grep -m1 -o 'Large-scale Atomic/Molecular Massively Parallel Simulator - .*' | sed 's/.*Simulator - //')
for pkg in GRANULAR BPM OPENMP; do
  printf '%s\n' "$HELP" | sed -n '/^Installed packages:/,/^List of individual/p' | grep -qw "$pkg" \
    || { echo "install.sh: LAMMPS lacks package $pkg" >&2; exit 1; }
done
echo "install.sh: LAMMPS $VERSION (GRANULAR BPM OPENMP present)" >&2
echo "install.sh: real binary  $LMP_BIN  (needs LD_LIBRARY_PATH=$MPI_LIB)" >&2
echo "install.sh: mpiexec      $MPIEXEC" >&2
echo "$LMP_WRAPPER"
