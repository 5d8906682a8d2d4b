#!/usr/bin/env python3
"""Are two records the same, bit for bit, but for their wall times and creation stamps?

Compares every variable and coordinate of two netCDF records (dims, dtype, values with
``np.array_equal(..., equal_nan=True)``, attributes, the netCDF encoding) and the global
attributes, leaving out what a rerun changes by itself: the ``wall_time`` variable and the
``created``, ``wall_time_s``, ``beta_wall_time_s``, ``host`` and ``scene_source`` (the checkout's path) attributes. Exit 0 when equal,
1 with the differences listed.

Usage::

    python benchmarks/compare_records.py before/oscillatory_shear.nc after/oscillatory_shear.nc
"""
from __future__ import annotations

import sys

import numpy as np

SKIP_VARS = {"wall_time"}
SKIP_ATTRS = {"created", "wall_time_s", "beta_wall_time_s", "host", "scene_source"}


def differences(a_path, b_path) -> list[str]:
    import xarray as xr

    out = []
    with xr.open_dataset(a_path) as a, xr.open_dataset(b_path) as b:
        a, b = a.load(), b.load()
        names_a, names_b = set(a.variables), set(b.variables)
        if names_a != names_b:
            out.append(f"variables differ: {sorted(names_a ^ names_b)}")
        for name in sorted((names_a & names_b) - SKIP_VARS):
            va, vb = a.variables[name], b.variables[name]
            if va.dims != vb.dims or va.dtype != vb.dtype:
                out.append(f"{name}: dims/dtype {va.dims} {va.dtype} vs {vb.dims} {vb.dtype}")
                continue
            x, y = va.values, vb.values
            equal = (np.array_equal(x, y, equal_nan=True) if x.dtype.kind in "fc"
                     else np.array_equal(x, y))
            if not equal and x.shape != y.shape:
                out.append(f"{name}: shapes differ: {x.shape} vs {y.shape}")
            elif not equal:
                diff = (np.nanmax(np.abs(x - y)) if x.dtype.kind in "fc" else "n/a")
                out.append(f"{name}: values differ (largest difference {diff})")
            if va.attrs != vb.attrs:
                out.append(f"{name}: attributes differ")
            ea = {k: v for k, v in va.encoding.items() if k != "source"}
            eb = {k: v for k, v in vb.encoding.items() if k != "source"}
            if str(ea) != str(eb):
                out.append(f"{name}: encoding differs: {ea} vs {eb}")
        ga = {k: v for k, v in a.attrs.items() if k not in SKIP_ATTRS}
        gb = {k: v for k, v in b.attrs.items() if k not in SKIP_ATTRS}
        for k in sorted(set(ga) | set(gb)):
            if str(ga.get(k)) != str(gb.get(k)):
                out.append(f"global attribute {k}: {ga.get(k)!r} vs {gb.get(k)!r}")
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print(__doc__)
        return 2
    diffs = differences(*argv)
    for line in diffs:
        print(line)
    print("identical (but for wall times and stamps)" if not diffs else
          f"{len(diffs)} differences")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
