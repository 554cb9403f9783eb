"""Soak: 30 missions in a row in one process, through the batch simulator and through
mavsdk (the real app on one event loop against one in-process stand-in at 5x).

    .venv/bin/python benchmarks/soak.py --json [--missions 30] [--paths batch,mavsdk]

One JSON line per path: resident memory after the first and the last mission and its
growth (target <= 10 %), threads / file descriptors / sockets / asyncio tasks after the
first mission and at most after any later one (equal: no leak), the leaks found, and the
per-mission snapshots with --snapshots.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import tempfile
from pathlib import Path

from companion.config import default_config_path, load_config
from companion.provenance import provenance
from sim.soak import Snapshot, growth, soak_batch, soak_mavsdk


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="one JSON line per path")
    parser.add_argument("--missions", type=int, default=30)
    parser.add_argument("--paths", default="batch,mavsdk")
    parser.add_argument("--snapshots", action="store_true", help="each mission's snapshot too")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    cfg = load_config(default_config_path())

    def progress(s: Snapshot) -> None:
        print(f"  mission {s.mission + 1}: {s.as_dict()}", file=sys.stderr, flush=True)

    for path in args.paths.split(","):
        with tempfile.TemporaryDirectory() as tmp:
            if path == "batch":
                snaps = soak_batch(cfg, args.missions, progress)
            elif path == "mavsdk":
                snaps = soak_mavsdk(cfg, args.missions, Path(tmp), on_snapshot=progress)
            else:
                parser.error(f"unknown path {path!r} (batch, mavsdk)")
        row = {"path": path, **growth(snaps), **provenance(cfg)}
        if args.snapshots:
            row["snapshots"] = [s.as_dict() for s in snaps]
        print(json.dumps(row) if args.json else row, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
