#!/usr/bin/env python3
"""Independent check of ptlab's unscrambled Sobol points against SciPy.

Usage: check_sobol_scipy.py POINTS.csv

POINTS.csv has a header `index,d1,...,dD` and one row per point with the 32-bit integer
coordinates (value * 2^32) of ptlab's `sobol_u32`, in natural index order. SciPy's
`qmc.Sobol(D, scramble=False, bits=32)` uses the same Joe-Kuo new-joe-kuo-6.21201 table
(dimension 1 = van der Corput) and returns integer / 2^32 as float64, which is exact; the
comparison is exact on the integers. SciPy generates the points in Gray-code order (row n is
the point of index g(n) = n XOR (n >> 1)), so row n of SciPy is compared with ptlab's row
g(n); over the first 2^m points that is a permutation, so every point is compared once.
Exit status 0 when every coordinate matches.
"""
import csv
import sys

import numpy as np
from scipy.stats import qmc


def main() -> int:
    path = sys.argv[1]
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    d = len(header) - 1
    ours = np.array([[int(v) for v in r[1:]] for r in body], dtype=np.uint64)
    n = ours.shape[0]
    m = n.bit_length() - 1
    if 1 << m != n:
        print(f"expected a power-of-two number of points, got {n}", file=sys.stderr)
        return 2
    theirs = qmc.Sobol(d, scramble=False, bits=32).random_base2(m)
    theirs = np.round(theirs * 2.0**32).astype(np.uint64)
    idx = np.arange(n, dtype=np.uint64)
    gray = (idx ^ (idx >> np.uint64(1))).astype(np.int64)
    ours = ours[gray]
    bad = np.argwhere(ours != theirs)
    import scipy
    print(f"scipy {scipy.__version__}, numpy {np.__version__}: {n} points x {d} dims, "
          f"{len(bad)} mismatches")
    for i, j in bad[:10]:
        print(f"  SciPy row {i} (index {gray[i]}) dim {j + 1}: ptlab {ours[i, j]} scipy {theirs[i, j]}")
    return 0 if len(bad) == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
