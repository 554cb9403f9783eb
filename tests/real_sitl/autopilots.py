"""Start a real autopilot in SITL for one test: PX4 SIH or ArduCopter SITL.

The binaries are built outside any work tree (see docs/benchmarks/real-sitl.md) and
found through ``PLUME_SEEKER_PX4`` (PX4's ``build/px4_sitl_default`` directory, or its
``bin/px4``) and ``PLUME_SEEKER_ARDUCOPTER`` (``build/sitl/bin/arducopter``), else in
``~/.cache/plume-seeker/`` (``PLUME_SEEKER_CACHE``).

Each autopilot runs in its own temporary working directory (parameters, logs) on
127.0.0.1. The app reaches it through a ``Relay`` (any free port, and a link cut on
demand); a second, private MAVLink link (``Monitor``) reads the simulator's ground truth
(``TruthTrack``), the autopilot's heartbeat and status texts, and for PX4 sends the indoor
position feed: ground truth plus 2 mm noise as VISION_POSITION_ESTIMATE at 50 Hz, with
EKF2 on vision only (GPS and baro off, vision height) and a global origin at altitude 0,
like the Qball under motion capture.
"""

from __future__ import annotations

import contextlib
import fcntl
import math
import os
import random
import signal
import subprocess
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pymavlink import mavutil

from tests.real_sitl.links import Relay, free_udp_port, tcp_port_free, udp_port_free
from tests.real_sitl.truth import TruthTrack

CACHE = Path(os.environ.get("PLUME_SEEKER_CACHE", "~/.cache/plume-seeker")).expanduser()

# EKF2 on the indoor feed only (set before ekf2 starts, through px4-rc.params).
PX4_VISION_PARAMS = {
    "EKF2_GPS_CTRL": 0,
    "EKF2_BARO_CTRL": 0,
    "EKF2_EV_CTRL": 3,  # horizontal + vertical position
    "EKF2_HGT_REF": 3,  # vision
    "EKF2_EV_NOISE_MD": 1,  # the noise parameters below, not the message's
    "EKF2_EVP_NOISE": 0.01,
    "EKF2_EV_DELAY": 0,
}
# The feed a motion-capture system with velocity gives (PLUME_SEEKER_PX4_FEED=odometry):
# ODOMETRY with position and velocity in local NED, EKF2 fusing both, and SIH's simulated
# range finder left out of the height (it fought the feed: EKF2 fused it 96 % of the time).
PX4_ODOMETRY_PARAMS = {
    **PX4_VISION_PARAMS,
    "EKF2_EV_CTRL": 7,  # horizontal + vertical position, velocity
    "EKF2_EVV_NOISE": 0.02,
    "EKF2_RNG_CTRL": 0,
}
PX4_FEEDS = ("position", "odometry")
MAV_FRAME_LOCAL_NED = 1

# ArduPilot SITL's home in its autotest (Canberra model airfield).
ARDUPILOT_HOME = "-35.363261,149.165230,584,353"
ARDUPILOT_STREAM_RATES = {
    "SR0_RAW_SENS": 2,
    "SR0_EXT_STAT": 2,
    "SR0_RC_CHAN": 2,
    "SR0_POSITION": 10,
    "SR0_EXTRA1": 10,
    "SR0_EXTRA2": 10,
    "SR0_EXTRA3": 2,
}

MAV_CMD_SET_MESSAGE_INTERVAL = 511
MSG_HIL_STATE_QUATERNION = 115
MSG_SIM_STATE = 108


def px4_build_dir() -> Path | None:
    """PX4's ``build/px4_sitl_default`` (holding ``bin/px4`` and ``etc``), if built."""
    env = os.environ.get("PLUME_SEEKER_PX4")
    candidates = [Path(env).expanduser()] if env else []
    candidates.append(CACHE / "px4" / "build" / "px4_sitl_default")
    for c in candidates:
        build = c.parent.parent if c.name == "px4" and c.is_file() else c
        if (build / "bin" / "px4").is_file() and (build / "etc").is_dir():
            return build
    return None


def arducopter_binary() -> Path | None:
    env = os.environ.get("PLUME_SEEKER_ARDUCOPTER")
    candidates = [Path(env).expanduser()] if env else []
    candidates.append(CACHE / "ardupilot" / "build" / "sitl" / "bin" / "arducopter")
    for c in candidates:
        if c.is_file() and os.access(c, os.X_OK):
            return c
    return None


def arducopter_defaults(binary: Path) -> Path:
    """The source tree's copter.parm (``PLUME_SEEKER_ARDUCOPTER_PARAMS`` wins)."""
    env = os.environ.get("PLUME_SEEKER_ARDUCOPTER_PARAMS")
    if env:
        return Path(env).expanduser()
    # <top>/build/sitl/bin/arducopter -> <top>/Tools/autotest/default_params/copter.parm
    return binary.resolve().parents[3] / "Tools" / "autotest" / "default_params" / "copter.parm"


class Monitor:
    """A private MAVLink link to the autopilot, read and written on its own thread."""

    def __init__(self, port: int, source_system: int) -> None:
        self.conn: Any = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{port}",
            source_system=source_system,
            source_component=mavutil.mavlink.MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY,
            dialect="ardupilotmega",
        )
        self.statustexts: list[str] = []
        self.armed: bool | None = None
        self.custom_mode: int | None = None
        self.autopilot_sysid: int | None = None
        self._handlers: dict[str, Callable[[Any], None]] = {}
        self._ticks: list[tuple[float, Callable[[], None]]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="real-sitl-monitor", daemon=True)

    def on(self, msg_type: str, handler: Callable[[Any], None]) -> None:
        self._handlers[msg_type] = handler

    def every(self, period_s: float, tick: Callable[[], None]) -> None:
        self._ticks.append((period_s, tick))

    def start(self) -> None:
        self._thread.start()

    def _run(self) -> None:
        due = [time.monotonic()] * len(self._ticks)
        while not self._stop.is_set():
            now = time.monotonic()
            for i, (period, tick) in enumerate(self._ticks):
                if now >= due[i]:
                    due[i] = max(due[i] + period, now)
                    with contextlib.suppress(OSError):
                        tick()
            timeout = max(0.0, min(due, default=now + 0.05) - time.monotonic())
            try:
                msg = self.conn.recv_match(blocking=True, timeout=min(timeout, 0.05))
            except OSError:
                continue
            if msg is not None:
                self._handle(msg)

    def _handle(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT" and msg.get_srcComponent() == 1:
            if msg.type != mavutil.mavlink.MAV_TYPE_GCS:
                self.autopilot_sysid = msg.get_srcSystem()
                self.armed = bool(msg.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
                self.custom_mode = int(msg.custom_mode)
        elif kind == "STATUSTEXT":
            self.statustexts.append(str(msg.text))
        handler = self._handlers.get(kind)
        if handler is not None:
            handler(msg)

    def request_interval(self, target_system: int, msg_id: int, interval_us: int) -> None:
        self.conn.mav.command_long_send(
            target_system, 1, MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, interval_us, 0, 0, 0, 0, 0
        )

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self.conn.close()


class RealAutopilot:
    """What both autopilots share: a process, a relay for the app, a monitor link."""

    name = "autopilot"

    def __init__(self, workdir: Path) -> None:
        self.workdir = workdir
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.truth = TruthTrack()
        self.proc: subprocess.Popen[bytes] | None = None
        self.relay: Relay | None = None
        self.monitor: Monitor | None = None
        self.log_path = workdir / f"{self.name}.log"
        self._log: Any = None

    def start(self, ready_timeout_s: float = 120.0) -> None:
        """Boot the autopilot and wait until it can fly."""
        raise NotImplementedError

    @property
    def app_url(self) -> str:
        assert self.relay is not None
        return self.relay.app_url

    def cut_link(self, seconds: float) -> None:
        assert self.relay is not None
        self.relay.cut(seconds)

    def _spawn(self, cmd: list[str], env: dict[str, str] | None = None) -> None:
        self._log = self.log_path.open("wb")
        self.proc = subprocess.Popen(
            cmd,
            cwd=self.workdir,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=subprocess.STDOUT,
        )

    def log_text(self) -> str:
        return self.log_path.read_text(encoding="utf-8", errors="replace")

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def _wait(self, ready: Callable[[], bool], timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not ready():
            if not self.alive():
                raise RuntimeError(f"{self.name} exited while waiting for {what}")
            if time.monotonic() > deadline:
                raise TimeoutError(f"{self.name}: no {what} within {timeout_s:g} s")
            time.sleep(0.2)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=15.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10.0)
        if self.monitor is not None:
            self.monitor.close()
        if self.relay is not None:
            self.relay.close()
        if self._log is not None:
            self._log.close()

    def __enter__(self) -> RealAutopilot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def _px4_instance_free(n: int) -> bool:
    ports = [14540 + n, 14580 + n, 18570 + n, 14280 + n, 13030 + n, 19450 + n, 19410 + n]
    if not all(udp_port_free(p) for p in ports):
        return False
    lock = Path(f"/tmp/px4_lock-{n}")
    if not lock.exists():
        return True
    with lock.open("a") as fd:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return False
        fcntl.flock(fd, fcntl.LOCK_UN)
    return True


def _euler(q: Any) -> tuple[float, float, float]:
    w, x, y, z = (float(v) for v in q)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


class Px4Sih(RealAutopilot):
    """PX4 SIH quadrotor (airframe 10040_sihsim_quadx), with the indoor position feed."""

    name = "px4"

    def __init__(
        self,
        build_dir: Path,
        workdir: Path,
        *,
        vision: bool = True,
        noise_m: float = 0.002,
        vision_rate_hz: float = 50.0,
        seed: int = 0,
        feed: str | None = None,
    ) -> None:
        super().__init__(workdir)
        self.build_dir = build_dir
        self.vision = vision
        self.feed = feed or os.environ.get("PLUME_SEEKER_PX4_FEED", "position")
        if self.feed not in PX4_FEEDS:
            raise ValueError(f"PX4 feed {self.feed!r}: one of {', '.join(PX4_FEEDS)}")
        self.noise_m = noise_m
        self.vision_rate_hz = vision_rate_hz
        self._rng = random.Random(seed)
        self.instance = -1
        self._attitude = (0.0, 0.0, 0.0)
        self._origin_sent = 0
        self.vision_sent = 0

    @property
    def sysid(self) -> int:
        return self.instance + 1  # rcS: MAV_SYS_ID = instance + 1

    def start(self, ready_timeout_s: float = 120.0) -> None:
        self.instance = next((n for n in range(1, 10) if _px4_instance_free(n)), -1)
        if self.instance < 0:
            raise RuntimeError("no free PX4 SITL instance (1-9): ports or /tmp/px4_lock-N busy")
        n = self.instance
        # The offboard link sends from 14580+n to 14540+n: the relay takes 14540+n.
        self.relay = Relay(14540 + n, ("127.0.0.1", 14580 + n))
        # SIH's display link sends HIL_STATE_QUATERNION from 19450+n to 19410+n.
        self.monitor = Monitor(19410 + n, source_system=250)
        self.monitor.on("HIL_STATE_QUATERNION", self._on_truth)
        self.monitor.every(2.0, self._request_truth)
        if self.vision:
            self.monitor.every(1.0 / self.vision_rate_hz, self._send_vision)
            self.monitor.every(1.0, self._send_origin)
        self.monitor.start()
        params_dir = self.workdir / "rc"
        params_dir.mkdir(exist_ok=True)
        params = PX4_ODOMETRY_PARAMS if self.feed == "odometry" else PX4_VISION_PARAMS
        lines = [f"param set {k} {v}" for k, v in params.items()] if self.vision else []
        (params_dir / "px4-rc.params").write_text("\n".join(["#!/bin/sh", *lines, ""]))
        env = dict(os.environ)
        env.update(
            PX4_SYS_AUTOSTART="10040",
            PX4_SIMULATOR="sihsim",
            PX4_SIM_MODEL="sihsim_quadx",
            PATH=f"{params_dir}:{env.get('PATH', '/usr/bin:/bin')}",  # px4-rc.params first
        )
        root = self.workdir / "rootfs"
        root.mkdir(exist_ok=True)
        bin_px4 = str(self.build_dir / "bin" / "px4")
        etc = str(self.build_dir / "etc")
        self._spawn([bin_px4, "-i", str(n), "-d", "-w", str(root), etc], env)
        self._wait(lambda: len(self.truth) > 0, 60.0, "ground truth (HIL_STATE_QUATERNION)")
        self._wait(lambda: "Ready for takeoff" in self.log_text(), ready_timeout_s, "readiness")

    def _request_truth(self) -> None:
        assert self.monitor is not None
        if len(self.truth) > 0:
            self.monitor.request_interval(self.sysid, MSG_HIL_STATE_QUATERNION, 20_000)

    def _on_truth(self, msg: Any) -> None:
        self._attitude = _euler(msg.attitude_quaternion)
        self.truth.add_geodetic(
            time.monotonic(),
            msg.lat * 1e-7,
            msg.lon * 1e-7,
            msg.alt * 1e-3,
            msg.vx * 1e-2,
            msg.vy * 1e-2,
            msg.vz * 1e-2,
        )

    def _send_vision(self) -> None:
        assert self.monitor is not None
        s = self.truth.last()
        if s is None:
            return
        g = self._rng.gauss
        roll, pitch, yaw = self._attitude
        north, east, down = (v + g(0.0, self.noise_m) for v in (s.north_m, s.east_m, -s.height_m))
        if self.feed == "odometry":
            self.monitor.conn.mav.odometry_send(
                int(time.monotonic() * 1e6),
                MAV_FRAME_LOCAL_NED,
                MAV_FRAME_LOCAL_NED,  # the velocity in local NED too
                north,
                east,
                down,
                [math.nan, 0.0, 0.0, 0.0],  # no attitude: PX4 keeps its own
                s.vn_mps,
                s.ve_mps,
                s.vd_mps,
                math.nan,
                math.nan,
                math.nan,
                [math.nan] + [0.0] * 20,
                [math.nan] + [0.0] * 20,
                0,
                0,
            )
            self.vision_sent += 1
            return
        self.monitor.conn.mav.vision_position_estimate_send(
            int(time.monotonic() * 1e6),
            north,
            east,
            down,
            roll,
            pitch,
            yaw,
            [math.nan] + [0.0] * 20,
            0,
        )
        self.vision_sent += 1

    def _send_origin(self) -> None:
        """SET_GPS_GLOBAL_ORIGIN at the spawn point, altitude 0 (a few times)."""
        assert self.monitor is not None
        origin = self.truth.origin
        if origin is None or self._origin_sent >= 2 or self.vision_sent < 100:
            return
        self.monitor.conn.mav.set_gps_global_origin_send(
            self.sysid, round(origin.lat_deg * 1e7), round(origin.lon_deg * 1e7), 0, 0
        )
        self._origin_sent += 1

    def hold(self) -> None:
        """Put PX4 in HOLD through its shell (what a user does between missions)."""
        commander = str(self.build_dir / "bin" / "px4-commander")
        subprocess.run(
            [commander, "--instance", str(self.instance), "mode", "auto:loiter"],
            capture_output=True,
            timeout=10,
            check=False,
        )


class ArduCopterSitl(RealAutopilot):
    """ArduCopter SITL (``--model +``), GPS as in ArduPilot's autotest."""

    name = "arducopter"

    def __init__(self, binary: Path, workdir: Path, *, stream_rates: bool = False) -> None:
        super().__init__(workdir)
        self.binary = binary
        self.stream_rates = stream_rates
        self.instance = -1

    def start(self, ready_timeout_s: float = 180.0) -> None:
        self.instance = next(
            (
                i
                for i in range(1, 40)
                if udp_port_free(5501 + 10 * i)
                and all(tcp_port_free(5760 + 10 * i + k) for k in range(4))
            ),
            -1,
        )
        if self.instance < 0:
            raise RuntimeError("no free ArduPilot SITL instance")
        ap_port = free_udp_port()
        self.relay = Relay(ap_port)
        monitor_port = free_udp_port()
        self.monitor = Monitor(monitor_port, source_system=250)
        self.monitor.on("SIM_STATE", self._on_truth)
        self.monitor.every(2.0, self._request_truth)
        self.monitor.start()
        defaults = [str(arducopter_defaults(self.binary))]
        if self.stream_rates:
            parm = self.workdir / "streams.parm"
            parm.write_text("".join(f"{k} {v}\n" for k, v in ARDUPILOT_STREAM_RATES.items()))
            defaults.append(str(parm))
        # SITL exits with its parent: this (pytest) process is the long-lived parent.
        self._spawn(
            [
                str(self.binary),
                "--model",
                "+",
                "--speedup",
                "1",
                "--defaults",
                ",".join(defaults),
                "-I",
                str(self.instance),
                "--home",
                ARDUPILOT_HOME,
                "--serial0",
                f"udpclient:127.0.0.1:{ap_port}",
                "--serial1",
                f"udpclient:127.0.0.1:{monitor_port}",
                "--serial2",
                "none",
                "-w",
            ]
        )
        self._wait(lambda: len(self.truth) > 0, 60.0, "ground truth (SIM_STATE)")
        self._wait(self._ekf_on_gps, ready_timeout_s, "EKF using GPS")

    def _ekf_on_gps(self) -> bool:
        assert self.monitor is not None
        return any("is using GPS" in t for t in self.monitor.statustexts)

    def _request_truth(self) -> None:
        assert self.monitor is not None
        if self.monitor.autopilot_sysid is not None:
            self.monitor.request_interval(self.monitor.autopilot_sysid, MSG_SIM_STATE, 20_000)

    def _on_truth(self, msg: Any) -> None:
        lat = getattr(msg, "lat_int", 0) * 1e-7 or _degrees(msg.lat)
        lon = getattr(msg, "lon_int", 0) * 1e-7 or _degrees(msg.lon)
        self.truth.add_geodetic(time.monotonic(), lat, lon, msg.alt, msg.vn, msg.ve, msg.vd)


def _degrees(value: float) -> float:
    """SIM_STATE's float lat/lon: degrees, or (ArduPilot) degrees * 1e7."""
    return value * 1e-7 if abs(value) > 360.0 else value


def main(argv: list[str] | None = None) -> int:
    """``python -m tests.real_sitl.autopilots px4|arducopter [workdir]``: start one, print
    the URL the app connects to (``companion fly --connection-url URL``), run until ^C."""
    import sys
    import tempfile

    args = sys.argv[1:] if argv is None else argv
    if not args or args[0] not in ("px4", "arducopter"):
        print(main.__doc__, file=sys.stderr)
        return 2
    workdir = Path(args[1]) if len(args) > 1 else Path(tempfile.mkdtemp(prefix="real-sitl-"))
    ap: RealAutopilot
    if args[0] == "px4":
        build = px4_build_dir()
        if build is None:
            print("PX4 SIH not built", file=sys.stderr)
            return 1
        ap = Px4Sih(build, workdir)
    else:
        binary = arducopter_binary()
        if binary is None:
            print("ArduCopter SITL not built", file=sys.stderr)
            return 1
        ap = ArduCopterSitl(binary, workdir)
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # stop the autopilot too
    with ap:
        ap.start()
        print(f"{ap.name} ready: --connection-url {ap.app_url}  (log {ap.log_path})", flush=True)
        with contextlib.suppress(KeyboardInterrupt):
            while ap.alive():
                time.sleep(0.5)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
