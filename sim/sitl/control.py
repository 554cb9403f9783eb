"""Live fault injection by lines of text: ``companion sitl --control-stdin``.

One command a line, ``FAULT [key=value ...]``, the same faults and arguments as
``SitlAutopilot.inject`` (values that read as numbers are numbers, the rest strings):

    cut duration_s=50
    pilot_takeover mode=POSCTL
    gas_nan duration_s=5
    clear

Another process (benchmarks/faults.py) drives a stand-in it started this way, at the
moment its flight reaches a phase. Each line is answered on stdout with
``sitl: injected FAULT ...`` or ``sitl: cannot inject: why``; a bad line never stops the
stand-in, and the end of the input only ends the control.
"""

from __future__ import annotations

import asyncio
import logging
import sys
from collections.abc import Callable
from typing import Any, TextIO

log = logging.getLogger(__name__)

Inject = Callable[..., None]

_MAX_LINE = 1024


def parse_control_line(line: str) -> tuple[str, dict[str, Any]] | None:
    """``"cut duration_s=50"`` -> ``("cut", {"duration_s": 50.0})``; None for a blank line
    or a ``#`` comment; ValueError for an argument that is not ``key=value``."""
    words = line.split("#", 1)[0].split()
    if not words:
        return None
    fault = words[0]
    kwargs: dict[str, Any] = {}
    for word in words[1:]:
        key, sep, value = word.partition("=")
        if not sep or not key or not value:
            raise ValueError(f"{word!r}: expected key=value")
        try:
            kwargs[key] = float(value)
        except ValueError:
            kwargs[key] = value
    return fault, kwargs


def apply_control_line(line: str, inject: Inject) -> str:
    """Parse and apply one line; the answer to print (never raises for a bad line)."""
    try:
        parsed = parse_control_line(line)
        if parsed is None:
            return ""
        fault, kwargs = parsed
        inject(fault, **kwargs)
    except ValueError as exc:
        return f"sitl: cannot inject: {exc}"
    args = " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in kwargs.items())
    return f"sitl: injected {fault} {args}".rstrip()


async def serve_control(inject: Inject, stream: TextIO | None = None) -> None:
    """Read control lines from ``stream`` (stdin) until its end, applying each."""
    loop = asyncio.get_running_loop()
    reader = asyncio.StreamReader(limit=_MAX_LINE)
    transport, _ = await loop.connect_read_pipe(
        lambda: asyncio.StreamReaderProtocol(reader), stream if stream is not None else sys.stdin
    )
    try:
        while True:
            try:
                raw = await reader.readline()
            except ValueError:  # a line over the limit: dropped, and on to the next
                log.warning("sitl control: a line over %d bytes ignored", _MAX_LINE)
                continue
            if not raw:
                log.info("sitl control: end of input")
                return
            answer = apply_control_line(raw.decode("utf-8", "replace"), inject)
            if answer:
                print(answer, flush=True)
    finally:
        transport.close()
