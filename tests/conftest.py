"""Suite-wide set-up. Runs before any test module imports numpy."""

from __future__ import annotations

import os

# Single-threaded BLAS, as `companion` itself runs (see companion/cli.py): on a small
# shared machine a threaded BLAS makes the LMLS updates several times slower.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
