"""The optional parts of the install and what to type when one is missing.

A board install (``pip install .``) holds only what flies: mavsdk, numpy, pydantic,
tomli-w. The reports' pictures need matplotlib (``.[report]``), the SITL stand-in needs
pymavlink (``.[sitl]``); ``.[dev]`` has both and the test tools. A command that needs a
missing one exits 2 with the line to install it instead of a traceback (``companion.cli``).
"""

from __future__ import annotations

EXTRAS: dict[str, tuple[str, str]] = {  # top-level module -> (extra, what needs it)
    "matplotlib": ("report", "the report pictures"),
    "pymavlink": ("sitl", "the SITL stand-in"),
}


def missing_extra(exc: BaseException) -> str | None:
    """The message for an ImportError of an optional dependency, else None."""
    if not isinstance(exc, ImportError):
        return None
    name = (exc.name or "").split(".")[0]
    if name not in EXTRAS:
        return None
    extra, what = EXTRAS[name]
    return (
        f"{what} need {name}, which is not installed: pip install 'plume-seeker[{extra}]'"
        f" (from a clone: pip install -e '.[{extra}]')"
    )
