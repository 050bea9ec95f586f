"""Tests of bench/plots.py and `compare.py --plots-only` on synthetic results.json files.

    python3 -m unittest bench/test_plots.py

Needs matplotlib (bench/requirements.txt), not LAMMPS or a sinter build.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import plots  # noqa: E402

COMPARE = os.path.join(HERE, "compare.py")
HOOKE1 = "LAMMPS gran/hooke/history 1x1"
HOOKE2 = "LAMMPS gran/hooke/history 2x1"
OMP2 = "LAMMPS gran/hooke/history 1x2omp"


def bed(n, state, rates):
    return {"n": n, "state": state, "steps": 100,
            "configs": {name: {"particle_steps_per_s": r, "particles": n} for name, r in rates.items()}}


def synthetic():
    """Three settled sizes with 2x1 missing at 10^4, plus a falling bed that must not be plotted."""
    return {
        "machine": {"git_head": "0123456789abcdef", "git_dirty": [], "sinter": "sinter 9.9.9",
                    "started": "2026-01-02 03:04 UTC", "lscpu": {"Model name": "Test CPU", "CPU(s)": "2"}},
        "settings": {"repeat": 2},
        "beds": {
            "1000_settled": bed(1000, "settled", {"sinter 1t": 4e6, "sinter 2t": 5e6, HOOKE1: 5e6,
                                                  HOOKE2: 8e6, OMP2: 6e6}),
            "10000_settled": bed(10000, "settled", {"sinter 1t": 3.9e6, "sinter 2t": 4.5e6, HOOKE1: 4.4e6,
                                                    OMP2: 7e6}),
            "10000_falling": bed(10000, "falling", {"sinter 1t": 1e9, HOOKE2: 1e9}),
            "100000_settled": bed(100000, "settled", {"sinter 1t": 3.6e6, "sinter 2t": 3.8e6, HOOKE1: 2.5e6,
                                                      HOOKE2: 7.8e6, OMP2: 0.0}),
        },
    }


def run_plots_only(work):
    return subprocess.run([sys.executable, COMPARE, "--plots-only", "--work", work],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def write_results(work, results):
    with open(os.path.join(work, "results.json"), "w") as fh:
        json.dump(results, fh)


class Series(unittest.TestCase):
    def test_cost_vs_n_is_inverse_rate_and_omits_missing_points(self):
        s = plots.cost_vs_n(synthetic())
        self.assertEqual(s["sinter 1t"], [(1000, 1 / 4e6), (10000, 1 / 3.9e6), (100000, 1 / 3.6e6)])
        # no 10^4 point for 2 ranks: omitted, not interpolated; the falling bed is not a settled point
        self.assertEqual(s[HOOKE2], [(1000, 1 / 8e6), (100000, 1 / 7.8e6)])
        # a zero rate is a failed measurement: no point
        self.assertEqual([n for n, _ in s[OMP2]], [1000, 10000])
        self.assertNotIn("LAMMPS granular 1x1", s)

    def test_cost_vs_threads_one_line_per_n_and_family(self):
        s = plots.cost_vs_threads(synthetic())
        self.assertEqual(s[("sinter", 1000)], [(1, 1 / 4e6), (2, 1 / 5e6)])
        self.assertEqual(s[("LAMMPS hooke, MPI ranks", 10000)], [(1, 1 / 4.4e6)])
        self.assertEqual(s[("LAMMPS hooke, OpenMP threads", 100000)], [(1, 1 / 2.5e6)])
        self.assertEqual(sorted({n for _, n in s}), [1000, 10000, 100000])

    def test_broken_layout_is_an_error(self):
        for broken in ({"beds": []}, {"beds": {"1000_settled": {"n": 1000, "state": "settled"}}},
                       {"beds": {"x": {"state": "settled", "configs": {}}}},
                       {"beds": {"1000_settled": bed(1000, "settled", {"sinter 1t": "fast"})}}):
            with self.assertRaises(plots.PlotDataError, msg=broken):
                plots.cost_vs_n(broken)


class PlotsOnly(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.work = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def svgs(self):
        return sorted(f for f in os.listdir(self.work) if f.endswith(".svg"))

    def test_writes_both_svgs_with_lines_caption_and_same_bytes_twice(self):
        write_results(self.work, synthetic())
        p = run_plots_only(self.work)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(self.svgs(), ["cost_vs_n.svg", "cost_vs_threads.svg"])
        with open(os.path.join(self.work, "cost_vs_n.svg")) as fh:
            text = fh.read()
        root = ET.fromstring(text)
        gids = {e.get("id") for e in root.iter() if e.get("id", "").startswith("cost_vs_n_")}
        self.assertIn("cost_vs_n_LAMMPS_gran_hooke_history_2x1", gids)
        self.assertNotIn("cost_vs_n_LAMMPS_granular_1x1", gids)     # no data: no line
        self.assertIn("commit 0123456789", text)
        self.assertIn("cost per particle-step [s]", text)
        with open(os.path.join(self.work, "cost_vs_threads.svg")) as fh:
            tids = {e.get("id") for e in ET.fromstring(fh.read()).iter()}
        self.assertIn("cost_vs_threads_sinter_100000", tids)
        self.assertIn("cost_vs_threads_LAMMPS_hooke_MPI_ranks_1000", tids)
        with open(os.path.join(self.work, "cost_vs_n.svg"), "rb") as fh:
            first = fh.read()
        self.assertEqual(run_plots_only(self.work).returncode, 0)
        with open(os.path.join(self.work, "cost_vs_n.svg"), "rb") as fh:
            self.assertEqual(fh.read(), first)

    def test_no_bed_data_says_so_and_exits_0(self):
        write_results(self.work, {"machine": {}, "sweep": {}})
        p = run_plots_only(self.work)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("cost_vs_n.svg not drawn", p.stderr)
        self.assertIn("cost_vs_threads.svg not drawn", p.stderr)
        self.assertEqual(self.svgs(), [])

    def test_broken_results_fail_without_output(self):
        write_results(self.work, {"beds": {"1000_settled": {"n": 1000, "state": "settled", "configs": {
            "sinter 1t": {"particle_steps_per_s": 4e6}, "sinter 2t": {"particle_steps_per_s": "fast"}}}}})
        p = run_plots_only(self.work)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("particle_steps_per_s", p.stderr)
        self.assertNotIn("Traceback", p.stderr)
        self.assertEqual(self.svgs(), [])

    def test_invalid_json_names_the_place(self):
        with open(os.path.join(self.work, "results.json"), "w") as fh:
            fh.write('{"beds": {\n  "1000_settled": }\n}\n')
        p = run_plots_only(self.work)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("results.json:2:", p.stderr)
        self.assertNotIn("Traceback", p.stderr)
        self.assertEqual(self.svgs(), [])

    def test_missing_results_json_fails(self):
        p = run_plots_only(self.work)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("results.json", p.stderr)


if __name__ == "__main__":
    unittest.main()
