"""Malformed MAVLink at the app's own link: the flight still completes and lands.

tests/sitl/test_fuzz.py fuzzes the stand-in; this is the app's side. From take-off on, a
second sender floods the UDP port mavsdk listens on (the app's ``udpin://`` link, where
the stand-in's telemetry arrives) with generated datagrams:

- random bytes;
- MAVLink 1 and 2 frames with a random header, length, payload and a wrong CRC, some
  claiming to be the autopilot (system 1, component 1);
- frames with a *correct* CRC and random payloads (any length up to the message's, so
  truncated and zero-trimmed ones too) of random message ids, from other system ids
  (2-250): NaN floats, enum values out of range, strings without a terminator.
  (Valid frames from system 1 itself would be spoofing the autopilot, not malformed input.)

Bounded for CI (a three-waypoint mission); ``PLUME_FUZZ=long`` flies whole missions of
three scenarios under a denser flood.
"""

from __future__ import annotations

import asyncio
import socket
import struct
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink
from pymavlink.generator.mavcrc import x25crc

from companion.config import Config
from companion.mission.phases import Phase
from companion.mission.runner import MissionRunner
from sim.sitl import SitlThread
from tests.fuzz.budget import examples, long_run
from tests.integration.sitl_flight import fly, wait_phase

pytestmark = pytest.mark.integration

MESSAGES = sorted(mavlink.mavlink_map.items())


def _payload(rng: np.random.Generator, size: int) -> bytes:
    return rng.integers(0, 256, int(rng.integers(0, size + 1)), dtype=np.uint8).tobytes()


def _v2(rng: np.random.Generator, valid_crc: bool) -> bytes:
    msg_id, cls = MESSAGES[int(rng.integers(len(MESSAGES)))]
    body = _payload(rng, int(cls.unpacker.size) if valid_crc else 255)
    if valid_crc:
        sysid, compid = int(rng.integers(2, 251)), int(rng.integers(0, 256))
    else:
        sysid, compid = (1, 1) if rng.random() < 0.5 else tuple(rng.integers(0, 256, 2))
    header = struct.pack(
        "<BBBBBBBHB", 0xFD, len(body), 0, 0, int(rng.integers(256)), sysid, compid,
        msg_id & 0xFFFF, msg_id >> 16,
    )  # fmt: skip
    crc = x25crc(header[1:] + body)
    if valid_crc:
        crc.accumulate([cls.crc_extra])
        checksum = crc.crc
    else:
        checksum = (crc.crc + 1 + int(rng.integers(0xFFFE))) & 0xFFFF  # never the right one
    return header + body + struct.pack("<H", checksum)


def _v1(rng: np.random.Generator) -> bytes:
    body = _payload(rng, 255)
    header = bytes([0xFE, len(body), int(rng.integers(256)), 1, 1, int(rng.integers(256))])
    return header + body + rng.integers(0, 256, 2, dtype=np.uint8).tobytes()


def garbage(rng: np.random.Generator) -> bytes:
    """One generated datagram (sometimes several frames back to back, or a cut one)."""
    kind = rng.random()
    if kind < 0.2:
        data = _payload(rng, 300) or b"\xfd"
    elif kind < 0.45:
        data = _v2(rng, valid_crc=False)
    elif kind < 0.55:
        data = _v1(rng)
    else:
        data = _v2(rng, valid_crc=True)
    if rng.random() < 0.1:
        data = data[: int(rng.integers(1, len(data) + 1))]  # cut short
    if rng.random() < 0.1:
        data = data + _v2(rng, valid_crc=bool(rng.random() < 0.5))
    return data


def test_the_generator_makes_frames_the_parser_accepts_and_frames_it_rejects() -> None:
    """The valid-CRC frames really are valid (else the flood tests nothing past the CRC)."""
    rng = np.random.default_rng(5)
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    good = bad = 0
    for _ in range(400):
        for msg in parser.parse_buffer(_v2(rng, valid_crc=True)) or []:
            good += msg.get_type() != "BAD_DATA"
        for msg in parser.parse_buffer(_v2(rng, valid_crc=False)) or []:
            bad += msg.get_type() == "BAD_DATA"
    assert good > 200 and bad > 0


async def _flood(port: int, seed: int, rate_hz: float, sent: list[int]) -> None:
    rng = np.random.default_rng(seed)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.setblocking(False)
        while True:
            for _ in range(10):
                try:
                    sock.sendto(garbage(rng), ("127.0.0.1", port))
                    sent[0] += 1
                except OSError:  # the receiver's buffer full: UDP drops, so do we
                    pass
            await asyncio.sleep(10.0 / rate_hz)


@pytest.mark.parametrize("scenario", ["exp1", "exp2", "exp3"][: examples(1, 3)])
def test_a_flood_of_malformed_mavlink_at_the_apps_link_never_stops_the_flight(
    qball: Config, tmp_path: Path, scenario: str
) -> None:
    sent = [0]

    async def during(runner: MissionRunner, sitl: SitlThread) -> None:
        await wait_phase(runner, Phase.TAKEOFF, timeout_s=60.0)
        port = sitl.autopilot.opts.client_port
        rate_hz = 400.0 if long_run() else 150.0
        await _flood(port, seed=sum(map(ord, scenario)), rate_hz=rate_hz, sent=sent)

    budget = {} if long_run() else {"planner": {"waypoint_budget": 3}}
    cfg = qball.with_overrides(**budget)
    flight = fly(cfg, tmp_path, scenario=scenario, during=during)
    s = flight.summary
    assert sent[0] > 500  # the flood ran through the flight
    assert s["status"] == "completed", (s["status"], s["stop_reason"], s["failsafes"])
    assert not flight.failsafes()
    assert flight.phases()[-2:] == ["finish", "land"]
    assert flight.after.landed_state == "ON_GROUND" and not flight.after.armed
    assert not [r for r in flight.records if r["type"] == "event" and r["name"] == "error"]
