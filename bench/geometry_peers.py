#!/usr/bin/env python3
"""Perfuse's mesh curvature next to VTK's vtkCurvatures (Debian's python3-vtk9), on the same meshes.

Speed: the 100 000-vertex wavy grid of bench/geometry_bench.cpp (built here the same way) and the ICT
face when ../shared/data is there; Perfuse's times come from geometry_bench's own benchmarks, VTK's from
vtkCurvatures timed here (median of --runs). Accuracy: both against the analytic curvature of the grid's
height field z = 0.1 sin(6x) cos(4y), on the interior vertices (Perfuse's values through `perfuse geo
curvature` on an OBJ of the grid).

    python3 bench/geometry_peers.py --build build [--runs 15]

Ratios above 1 mean Perfuse is slower. The machines are noisy: read medians and ratios, never one time.
"""
import argparse
import csv
import json
import math
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import vtk
from vtk.util import numpy_support

GRID = 316  # 317² = 100 489 vertices, as in geometry_bench.cpp
FACE = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "faces" / "ict-facekit" / "neutral.obj"


def wavy_grid(n):
    u = np.linspace(0, 1, n + 1)
    x, y = np.meshgrid(u, u)  # row j = y, column i = x: vertex j * (n + 1) + i
    z = 0.1 * np.sin(6 * x) * np.cos(4 * y)
    points = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    j, i = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (j * (n + 1) + i).ravel()
    b, c, d = a + 1, a + n + 2, a + n + 1
    triangles = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    # The bench adds the two triangles of each quad one after the other: same set, order irrelevant here.
    return points, triangles


def analytic_curvature(points):
    x, y = points[:, 0], points[:, 1]
    fx, fy = 0.6 * np.cos(6 * x) * np.cos(4 * y), -0.4 * np.sin(6 * x) * np.sin(4 * y)
    fxx, fyy = -3.6 * np.sin(6 * x) * np.cos(4 * y), -1.6 * np.sin(6 * x) * np.cos(4 * y)
    fxy = -2.4 * np.cos(6 * x) * np.sin(4 * y)
    w = 1 + fx**2 + fy**2
    k = (fxx * fyy - fxy**2) / w**2
    h = ((1 + fx**2) * fyy - 2 * fx * fy * fxy + (1 + fy**2) * fxx) / (2 * w**1.5)
    return k, h


def polydata(points, triangles):
    poly = vtk.vtkPolyData()
    vtk_points = vtk.vtkPoints()
    vtk_points.SetData(numpy_support.numpy_to_vtk(points.astype(np.float64), deep=True))
    poly.SetPoints(vtk_points)
    cells = np.hstack([np.full((len(triangles), 1), 3), triangles]).astype(np.int64).ravel()
    vtk_cells = vtk.vtkCellArray()
    vtk_cells.SetCells(len(triangles), numpy_support.numpy_to_vtkIdTypeArray(cells, deep=True))
    poly.SetPolys(vtk_cells)
    return poly


def vtk_curvature(poly, kind):
    f = vtk.vtkCurvatures()
    f.SetInputData(poly)
    f.SetCurvatureTypeToGaussian() if kind == "gaussian" else f.SetCurvatureTypeToMean()
    f.Update()
    name = "Gauss_Curvature" if kind == "gaussian" else "Mean_Curvature"
    return numpy_support.vtk_to_numpy(f.GetOutput().GetPointData().GetArray(name))


def time_vtk(poly, kind, runs):
    samples = []
    for _ in range(runs):
        start = time.perf_counter()
        vtk_curvature(poly, kind)
        samples.append((time.perf_counter() - start) * 1e3)
    return statistics.median(samples)


def perfuse_times(build, runs):
    out = subprocess.run([str(build / "bin" / "geometry_bench"), "--benchmark_filter=curvature",
                          f"--benchmark_repetitions={runs}", "--benchmark_format=json"],
                         check=True, capture_output=True, text=True)
    times = {}
    for row in json.loads(out.stdout)["benchmarks"]:
        if row.get("run_type") == "iteration" and not row.get("error_occurred"):
            times.setdefault(row["run_name"], []).append(row["real_time"])  # ms (the benchmarks' unit)
    return {name: statistics.median(values) for name, values in times.items()}


def write_obj(path, points, triangles):
    with open(path, "w") as f:
        f.writelines(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in points)
        f.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in triangles)


def perfuse_curvature(build, points, triangles):
    with tempfile.TemporaryDirectory() as folder:
        mesh, out = Path(folder) / "grid.obj", Path(folder) / "k.csv"
        write_obj(mesh, points, triangles)
        subprocess.run([str(build / "bin" / "perfuse"), "-q", "geo", "curvature", "--mesh", str(mesh), "--out",
                        str(out)], check=True)
        with open(out, newline="") as f:
            rows = list(csv.DictReader(f))
    return np.array([float(r["gaussian"]) for r in rows]), np.array([float(r["mean"]) for r in rows])


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", type=Path, default=Path("build"))
    parser.add_argument("--runs", type=int, default=15)
    args = parser.parse_args()

    points, triangles = wavy_grid(GRID)
    poly = polydata(points, triangles)
    ours = perfuse_times(args.build, args.runs)
    print(f"{'operation':44} {'perfuse ms':>11} {'vtk ms':>9} {'ratio':>7}")
    for kind in ("gaussian", "mean"):
        theirs = time_vtk(poly, kind, args.runs)
        mine = ours[f"BM_{kind}_curvature_100k/perfuse"]
        print(f"{kind + ' curvature, 100 489-vertex grid':44} {mine:11.2f} {theirs:9.2f} {mine / theirs:7.2f}")
    if FACE.exists():
        reader = vtk.vtkOBJReader()
        reader.SetFileName(str(FACE))
        triangulate = vtk.vtkTriangleFilter()
        triangulate.SetInputConnection(reader.GetOutputPort())
        triangulate.Update()
        face = triangulate.GetOutput()
        theirs = time_vtk(face, "gaussian", args.runs) + time_vtk(face, "mean", args.runs)
        mine = ours.get("BM_ict_gaussian_and_mean_curvature/perfuse", math.nan)
        print(f"{'gaussian + mean, ICT face (11 248 vertices)':44} {mine:11.2f} {theirs:9.2f} {mine / theirs:7.2f}")
    else:
        print(f"ICT face not found at {FACE}: skipped")

    # Accuracy against the analytic height field, interior vertices (2 rings in from the border).
    k_true, h_true = analytic_curvature(points)
    j, i = np.divmod(np.arange(len(points)), GRID + 1)
    interior = (i >= 2) & (i <= GRID - 2) & (j >= 2) & (j <= GRID - 2)
    k_ours, h_ours = perfuse_curvature(args.build, points, triangles)
    k_vtk, h_vtk = vtk_curvature(poly, "gaussian"), vtk_curvature(poly, "mean")

    def rms(a):
        return float(np.sqrt(np.mean(a[interior] ** 2)))

    print(f"\nRMS error against the analytic curvature (interior vertices; RMS of the true K {rms(k_true):.3g}, "
          f"H {rms(h_true):.3g}); H compared up to its sign convention:")
    print(f"  perfuse: K {rms(k_ours - k_true):.3g}   H {min(rms(h_ours - h_true), rms(h_ours + h_true)):.3g}")
    print(f"  vtk:     K {rms(k_vtk - k_true):.3g}   H {min(rms(h_vtk - h_true), rms(h_vtk + h_true)):.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
