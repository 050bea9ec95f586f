"""Plots of bench/compare.py's WORK/results.json (docs/performance.md, issue 15).

    python3 bench/compare.py --plots-only [--work runs/compare]

writes, from the settled beds of results.json:

  WORK/cost_vs_n.svg        cost per particle-step [s] against N, log-log, one
                            line per configuration;
  WORK/cost_vs_threads.svg  cost per particle-step against threads / cores
                            (1, 2; log2), one line per N: sinter solid, LAMMPS
                            gran/hooke/history on MPI ranks dashed, on OpenMP
                            threads dotted.

cost per particle-step = 1 / particle_steps_per_s (best of the repeats, the
loop time only).  A configuration that has no result for some N has no point
there: lines join measured points only, so a gap is never bridged by an
invented value, and a line with a single point shows as its marker alone.

A plot with no data at all is skipped with a note on stderr (not an error: the
tables are what a run must produce); a results.json whose layout is broken
raises PlotDataError.  matplotlib is imported only when drawing, so
compare.py's measurements do not need it (bench/requirements.txt pins it).
"""

from __future__ import annotations

import os
import re
import sys

# (results.json configuration name, legend label, line style, marker).  The names
# are compare.py's bed_configs("beds") names, kept exactly.
COST_VS_N_LINES = [
    ("sinter 1t", "sinter, 1 thread", "-", "o"),
    ("sinter 2t", "sinter, 2 threads", "-", "s"),
    ("LAMMPS gran/hooke/history 1x1", "LAMMPS gran/hooke/history, 1 rank", "--", "o"),
    ("LAMMPS gran/hooke/history 2x1", "LAMMPS gran/hooke/history, 2 ranks", "--", "s"),
    ("LAMMPS gran/hooke/history 1x2omp", "LAMMPS gran/hooke/history, 1 rank x 2 OpenMP", ":", "^"),
    ("LAMMPS granular 1x1", "LAMMPS granular, 1 rank", "-.", "o"),
    ("LAMMPS granular 2x1", "LAMMPS granular, 2 ranks", "-.", "s"),
]

# (family label, line style, marker, {threads or cores: configuration name})
THREAD_FAMILIES = [
    ("sinter", "-", "o", {1: "sinter 1t", 2: "sinter 2t"}),
    ("LAMMPS hooke, MPI ranks", "--", "s", {1: "LAMMPS gran/hooke/history 1x1", 2: "LAMMPS gran/hooke/history 2x1"}),
    ("LAMMPS hooke, OpenMP threads", ":", "^", {1: "LAMMPS gran/hooke/history 1x1",
                                                 2: "LAMMPS gran/hooke/history 1x2omp"}),
]

COST_LABEL = "cost per particle-step [s]  (= 1 / particle-steps per second)"


class PlotDataError(Exception):
    """results.json does not have compare.py's layout where the plots read it."""


def _bed_n(key, bed):
    n = bed.get("n")
    if n is None:
        m = re.fullmatch(r"(\d+)_\w+", key)
        if not m:
            raise PlotDataError(f"beds.{key}: no \"n\" and the key is not \"<N>_<state>\"")
        n = int(m.group(1))
    if not isinstance(n, int) or isinstance(n, bool) or n <= 0:
        raise PlotDataError(f"beds.{key}.n: {n!r} is not a positive integer particle count")
    return n


def _bed_state(key, bed):
    state = bed.get("state")
    if state is None:
        state = key.partition("_")[2]
    return state


def settled_beds(results):
    """[(N, bed)] of the settled beds, by N.  The falling 10^4 state is a different workload."""
    if not isinstance(results, dict):
        raise PlotDataError("results.json: the top level is not an object")
    beds = results.get("beds", {})
    if not isinstance(beds, dict):
        raise PlotDataError("results.json: \"beds\" is not an object of \"<N>_<state>\" entries")
    out = []
    for key, bed in beds.items():
        if not isinstance(bed, dict):
            raise PlotDataError(f"beds.{key}: not an object")
        if _bed_state(key, bed) != "settled":
            continue
        configs = bed.get("configs")
        if not isinstance(configs, dict):
            raise PlotDataError(f"beds.{key}.configs: missing or not an object of configuration results")
        out.append((_bed_n(key, bed), bed))
    return sorted(out, key=lambda nb: nb[0])


def cost(bed, name):
    """Seconds per particle-step of configuration `name`, or None if it has no usable result."""
    r = bed["configs"].get(name)
    if r is None:
        return None
    if not isinstance(r, dict):
        raise PlotDataError(f"configuration {name!r}: not an object")
    rate = r.get("particle_steps_per_s")
    if rate is None:
        return None
    if isinstance(rate, bool) or not isinstance(rate, (int, float)):
        raise PlotDataError(f"configuration {name!r}: particle_steps_per_s = {rate!r} is not a number")
    # a zero or negative rate is a failed measurement, not a point at infinite cost
    return 1.0 / rate if rate > 0 else None


def cost_vs_n(results):
    """{configuration: [(N, cost)]}, measured points only; configurations without any are left out."""
    beds = settled_beds(results)
    out = {}
    for name, *_ in COST_VS_N_LINES:
        pts = [(n, c) for n, b in beds if (c := cost(b, name)) is not None]
        if pts:
            out[name] = pts
    return out


def cost_vs_threads(results):
    """{(family, N): [(threads, cost)]}, measured points only."""
    out = {}
    for n, b in settled_beds(results):
        for family, _, _, by_threads in THREAD_FAMILIES:
            pts = [(t, c) for t, name in sorted(by_threads.items()) if (c := cost(b, name)) is not None]
            if pts:
                out[(family, n)] = pts
    return out


def caption(results):
    """One line naming the code and the sitting the numbers come from (what results.json records)."""
    m = results.get("machine") or {}
    parts = []
    head = m.get("git_head")
    if head:
        parts.append(f"commit {head[:10]}" + (" (uncommitted changes)" if m.get("git_dirty") else ""))
    if m.get("sinter"):
        parts.append(str(m["sinter"]))
    if m.get("started"):
        parts.append(f"run {m['started']}" + (f" to {m['finished']}" if m.get("finished") else ""))
    cpu = (m.get("lscpu") or {})
    if cpu.get("Model name"):
        parts.append(f"{cpu['Model name']}, {cpu.get('CPU(s)', '?')} CPUs")
    s = results.get("settings") or {}
    if s.get("repeat"):
        parts.append(f"best of {s['repeat']} repeat{'s' if s['repeat'] != 1 else ''} per point")
    return "; ".join(parts) or "results.json records no commit or sitting"


def _slug(s):
    return re.sub(r"[^A-Za-z0-9]+", "_", s).strip("_")


def _figure():
    import matplotlib
    from matplotlib.figure import Figure

    # text as SVG text (searchable, editable, small); no date and a fixed id salt,
    # so the same results.json gives byte-identical files
    matplotlib.rcParams["svg.fonttype"] = "none"
    matplotlib.rcParams["svg.hashsalt"] = "sinter-bench-plots"
    fig = Figure(figsize=(10.5, 5.6), layout="constrained")
    return fig, fig.subplots()


def _save(fig, path):
    tmp = path + ".tmp"
    fig.savefig(tmp, format="svg", metadata={"Date": None})
    os.replace(tmp, path)       # never a half-written plot under the final name


def _finish(fig, ax, results, title):
    ax.set_title(title, fontsize=11)
    ax.grid(True, which="major", alpha=0.5)
    ax.grid(True, which="minor", alpha=0.15)
    # outside the axes: with 7 configurations or 3 x N lines any inside spot covers points
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.get_layout_engine().set(h_pad=0.15)
    fig.text(0.5, 0.005, caption(results), ha="center", va="bottom", fontsize=7, color="0.35")


def plot_cost_vs_n(results, path):
    series = cost_vs_n(results)
    if not series:
        return False
    fig, ax = _figure()
    for name, label, style, marker in COST_VS_N_LINES:
        pts = series.get(name)
        if not pts:
            continue
        xs, ys = zip(*pts)
        ax.plot(xs, ys, linestyle=style, marker=marker, label=label, gid=f"cost_vs_n_{_slug(name)}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("N particles (settled bed of glass beads, r = 2.4 mm)")
    ax.set_ylabel(COST_LABEL)
    _finish(fig, ax, results, "Settled beds: cost per particle-step against N (loop time only)")
    _save(fig, path)
    return True


def plot_cost_vs_threads(results, path):
    series = cost_vs_threads(results)
    if not series:
        return False
    from matplotlib.ticker import FixedLocator, NullLocator, ScalarFormatter

    fig, ax = _figure()
    sizes = sorted({n for _, n in series})
    colours = {n: f"C{i % 10}" for i, n in enumerate(sizes)}
    for family, style, marker, _ in THREAD_FAMILIES:
        for n in sizes:
            pts = series.get((family, n))
            if not pts:
                continue
            xs, ys = zip(*pts)
            ax.plot(xs, ys, linestyle=style, marker=marker, color=colours[n], label=f"{family}, N = {n:,}",
                    gid=f"cost_vs_threads_{_slug(family)}_{n}")
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlim(0.8, 2.5)
    ax.xaxis.set_major_locator(FixedLocator([1, 2]))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.set_xlabel("cores used: sinter threads; LAMMPS MPI ranks (dashed) or OpenMP threads on 1 rank (dotted)")
    ax.set_ylabel(COST_LABEL)
    _finish(fig, ax, results, "Settled beds: cost per particle-step against threads / cores")
    _save(fig, path)
    return True


PLOTS = [
    ("cost_vs_n.svg", plot_cost_vs_n),
    ("cost_vs_threads.svg", plot_cost_vs_threads),
]


def write_plots(results, work, log=lambda *a: print(*a, file=sys.stderr, flush=True)):
    """Write every plot that has data into `work`; return the paths written.

    Raises PlotDataError for a broken layout and ImportError without matplotlib."""
    cost_vs_n(results)          # check the whole layout before any file is written
    cost_vs_threads(results)
    written = []
    for fname, draw in PLOTS:
        path = os.path.join(work, fname)
        if draw(results, path):
            written.append(path)
            log(f"plots: wrote {path}")
        else:
            log(f"plots: {fname} not drawn: results.json has no settled bed with a particle_steps_per_s "
                f"for any of its configurations (run compare.py with --only beds first)")
    return written
