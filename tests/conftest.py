"""Suite-wide set-up. Runs before any test module imports numpy."""

from __future__ import annotations

import os

import pytest

# Single-threaded BLAS, as `companion` itself runs (see companion/cli.py): on a small
# shared machine a threaded BLAS makes the LMLS updates several times slower.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--fuzz-long",
        action="store_true",
        help="the fuzz tests' long budget, as PLUME_FUZZ=long (tests/fuzz/budget.py)",
    )


def pytest_configure(config: pytest.Config) -> None:
    if config.getoption("--fuzz-long"):
        os.environ["PLUME_FUZZ"] = "long"  # read when the fuzz modules are imported
