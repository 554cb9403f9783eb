"""How long the fuzz tests run: a bounded number of examples in CI, many more on request.

``PLUME_FUZZ=long .venv/bin/python -m pytest tests/fuzz`` (or ``--fuzz-long``) multiplies
every fuzz test's budget (``examples(ci, long)``), for a run before a release or after a
change to a parser.
"""

from __future__ import annotations

import os


def long_run() -> bool:
    return os.environ.get("PLUME_FUZZ", "").lower() == "long"


def examples(ci: int, long: int) -> int:
    """The number of generated examples (or flights) for this run."""
    return long if long_run() else ci


def timeout_s() -> int:
    """pytest-timeout for one fuzz test: the suite's 300 s, or an hour for the long budget."""
    return examples(300, 3600)
