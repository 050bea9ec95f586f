#!/usr/bin/python3
"""Read sinter's VTK output back with the real VTK library and summarise it.

Usage (Debian's interpreter: it is the one that imports the python3-vtk9
bindings; a pyenv/venv `python3` earlier on PATH usually cannot):

    /usr/bin/python3 tests/vtk_readback.py FILE [FILE ...]
    /usr/bin/python3 tests/vtk_readback.py --check EXPECTED.json FILE

FILE is a .vtp (read with vtkXMLPolyDataReader) or a .pvd. python3-vtk9
(VTK 9.1) has no .pvd reader (ParaView's vtkPVDReader is not part of VTK),
so a .pvd is parsed here as XML the way ParaView does, and every referenced
file, taken relative to the .pvd's folder, is read with the real reader.

Prints a JSON summary per file (a list for several files): counts of points,
verts, lines, polys, strips; SHA-256 of the points and of each cell type's
connectivity and offsets (as little-endian Int64, VTK 9 offsets with their
leading 0); and for every point, cell and field array: name, type,
components, tuples, min, max (over all components, NaN ignored, null when
nothing is left), the first tuple, and SHA-256 of the little-endian values,
which pins every bit. JSON has no NaN or infinities, so those are written as
the strings "NaN", "Infinity", "-Infinity".

--check compares the summary with EXPECTED.json: every key present there
must match (keys it leaves out are not checked); numbers compare by their
exact f64 bits or integer values.

Exit status: 0 read (and matched), 1 mismatch, 2 unreadable file, VTK error
or warning, or bad usage.
"""

import array
import hashlib
import json
import math
import os
import struct
import sys
import xml.etree.ElementTree as ET

try:
    from vtkmodules.vtkCommonCore import (
        vtkLogger,
        vtkOutputWindow,
        vtkStringOutputWindow,
    )
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
except ImportError as e:
    print(
        f"{sys.executable} cannot import VTK ({e}): install python3-vtk9 "
        "(apt-get install -y python3-vtk9) and run this with /usr/bin/python3",
        file=sys.stderr,
    )
    sys.exit(2)


class ReadError(Exception):
    pass


# VTK reports problems through its output window, not exceptions, and the
# reader's error code stays 0 even when parsing fails, so capture the window
# and treat any error or warning as a failed read. Its logger would print
# the same messages again to stderr; ours prints them once.
_WINDOW = vtkStringOutputWindow()
vtkOutputWindow.SetInstance(_WINDOW)
vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)


def jf(v):
    """A float as strict JSON can carry it."""
    if math.isnan(v):
        return "NaN"
    if math.isinf(v):
        return "Infinity" if v > 0 else "-Infinity"
    return v


def type_name(fmt, itemsize):
    """VTK XML type name from a buffer format, e.g. ('d', 8) -> Float64."""
    code = fmt.lstrip("@=<>!")
    if code in "fd":
        return f"Float{itemsize * 8}"
    return f"{'U' if code.isupper() else ''}Int{itemsize * 8}"


def values_of(arr):
    """(type name, flat list of values, little-endian bytes) of a VTK array."""
    mv = memoryview(arr)
    code = mv.format.lstrip("@=<>!")
    flat = array.array(code, mv.cast("B").tobytes()) if mv.nbytes else array.array(code)
    kind = type_name(code, flat.itemsize)
    values = flat.tolist()
    if sys.byteorder == "big":
        flat.byteswap()
    return kind, values, flat.tobytes()


def array_summary(arr):
    if arr is None:
        raise ReadError("array is not a numeric data array")
    kind, values, raw = values_of(arr)
    comps = arr.GetNumberOfComponents()
    if kind.startswith("Float"):
        present = [v for v in values if not math.isnan(v)]
        lo = jf(min(present)) if present else None
        hi = jf(max(present)) if present else None
        first = [jf(v) for v in values[:comps]]
    else:
        lo = min(values) if values else None
        hi = max(values) if values else None
        first = values[:comps]
    return {
        "name": arr.GetName(),
        "type": kind,
        "components": comps,
        "tuples": arr.GetNumberOfTuples(),
        "min": lo,
        "max": hi,
        "first": first if values else None,
        "sha256": hashlib.sha256(raw).hexdigest(),
    }


def int64_sha(arr):
    """SHA-256 of an integer array's values widened to little-endian Int64,
    so the hash does not depend on VTK's internal id width."""
    if arr is None:
        return hashlib.sha256(b"").hexdigest()
    _, values, _ = values_of(arr)
    return hashlib.sha256(struct.pack(f"<{len(values)}q", *values)).hexdigest()


def read_vtp(path):
    if not os.path.isfile(path):
        raise ReadError(f"{path}: no such file")
    reader = vtkXMLPolyDataReader()
    if not reader.CanReadFile(path):
        raise ReadError(f"{path}: not a VTK XML PolyData file")
    # The window only accumulates: look at what this read added.
    before = len(_WINDOW.GetOutput())
    reader.SetFileName(path)
    reader.Update()
    messages = _WINDOW.GetOutput()[before:]
    if "ERROR" in messages or "Warning" in messages:
        raise ReadError(f"{path}: VTK reported:\n{messages.strip()}")
    pd = reader.GetOutput()

    pts = pd.GetPoints()
    _, _, pts_raw = values_of(pts.GetData()) if pts is not None else (None, None, b"")
    topology = {}
    for key, cells in [
        ("verts", pd.GetVerts()),
        ("lines", pd.GetLines()),
        ("polys", pd.GetPolys()),
        ("strips", pd.GetStrips()),
    ]:
        topology[key] = {
            "connectivity_sha256": int64_sha(cells.GetConnectivityArray()),
            "offsets_sha256": int64_sha(cells.GetOffsetsArray()),
        }

    def arrays(data):
        return [array_summary(data.GetArray(i)) for i in range(data.GetNumberOfArrays())]

    summary = {
        "file": path,
        "points": pd.GetNumberOfPoints(),
        "verts": pd.GetNumberOfVerts(),
        "lines": pd.GetNumberOfLines(),
        "polys": pd.GetNumberOfPolys(),
        "strips": pd.GetNumberOfStrips(),
        "points_sha256": hashlib.sha256(pts_raw).hexdigest(),
        "topology": topology,
        "point_data": arrays(pd.GetPointData()),
        "cell_data": arrays(pd.GetCellData()),
        "field_data": arrays(pd.GetFieldData()),
    }
    # Present when the file has a `TimeValue` field array: the time VTK
    # (and ParaView's file series) will show for this file.
    info = reader.GetOutputInformation(0)
    key = vtkStreamingDemandDrivenPipeline.TIME_STEPS()
    if info.Has(key):
        summary["time_steps"] = [jf(t) for t in info.Get(key)]
    return summary


def read_pvd(path):
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        raise ReadError(f"{path}: {e}") from e
    if root.tag != "VTKFile" or root.get("type") != "Collection":
        raise ReadError(f'{path}: root is not <VTKFile type="Collection">')
    collection = root.find("Collection")
    if collection is None:
        raise ReadError(f"{path}: no <Collection> element")
    base = os.path.dirname(path)
    entries = []
    for ds in collection:
        if ds.tag != "DataSet":
            raise ReadError(f"{path}: unexpected <{ds.tag}> in <Collection>")
        file, step = ds.get("file"), ds.get("timestep")
        if not file or step is None:
            raise ReadError(f"{path}: <DataSet> without file or timestep")
        try:
            t = float(step)
        except ValueError as e:
            raise ReadError(f"{path}: timestep {step!r} is not a number") from e
        if not math.isfinite(t):
            raise ReadError(f"{path}: timestep {step!r} is not finite")
        entries.append(
            {"timestep": t, "file": file, "summary": read_vtp(os.path.join(base, file))}
        )
    return {"file": path, "collection": entries}


def read_any(path):
    return read_pvd(path) if path.lower().endswith(".pvd") else read_vtp(path)


def same_number(a, b):
    if isinstance(a, int) and isinstance(b, int):
        return a == b
    return struct.pack("<d", float(a)) == struct.pack("<d", float(b))


def compare(expected, actual, where, out):
    """Append to `out` every place where `actual` differs from `expected`."""
    number = (int, float)
    if isinstance(expected, dict):
        if not isinstance(actual, dict):
            out.append(f"{where}: expected an object, got {actual!r}")
            return
        for k, v in expected.items():
            if k not in actual:
                out.append(f"{where}.{k}: missing")
            else:
                compare(v, actual[k], f"{where}.{k}", out)
    elif isinstance(expected, list):
        if not isinstance(actual, list) or len(actual) != len(expected):
            out.append(f"{where}: expected {expected!r}, got {actual!r}")
            return
        for i, (e, a) in enumerate(zip(expected, actual)):
            compare(e, a, f"{where}[{i}]", out)
    elif (
        isinstance(expected, number)
        and not isinstance(expected, bool)
        and isinstance(actual, number)
        and not isinstance(actual, bool)
    ):
        if not same_number(expected, actual):
            out.append(f"{where}: expected {expected!r}, got {actual!r}")
    elif expected != actual or type(expected) is not type(actual):
        out.append(f"{where}: expected {expected!r}, got {actual!r}")


def main(argv):
    args = argv[1:]
    expected_path = None
    if args[:1] == ["--check"]:
        if len(args) != 3:
            print(__doc__, file=sys.stderr)
            return 2
        expected_path, args = args[1], args[2:]
    if not args or any(a.startswith("-") for a in args):
        print(__doc__, file=sys.stderr)
        return 2
    try:
        summaries = [read_any(a) for a in args]
    except ReadError as e:
        print(f"read failed: {e}", file=sys.stderr)
        return 2
    if expected_path is None:
        out = summaries[0] if len(summaries) == 1 else summaries
        print(json.dumps(out, indent=1, allow_nan=False))
        return 0
    with open(expected_path, encoding="utf-8") as f:
        expected = json.load(f)
    problems = []
    compare(expected, summaries[0], "$", problems)
    if problems:
        print(json.dumps(summaries[0], indent=1, allow_nan=False))
        print(f"{args[0]} does not match {expected_path}:", file=sys.stderr)
        for p in problems:
            print(f"  {p}", file=sys.stderr)
        return 1
    print(f"ok: {args[0]} matches {expected_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
