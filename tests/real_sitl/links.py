"""UDP plumbing between the app and a real autopilot (127.0.0.1 only).

``Relay`` sits between ``companion fly`` and the autopilot's offboard link: it lets the
app listen on any free port and can cut the link for a while (both directions dropped),
like the stand-in's ``cut=`` fault. ``free_udp_port`` and ``udp_port_free`` pick ports.
"""

from __future__ import annotations

import contextlib
import selectors
import socket
import threading
import time


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def udp_port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        try:
            sock.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def tcp_port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        try:
            sock.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


class Relay:
    """Forwards datagrams between the autopilot's link and the app.

    The autopilot side is bound to ``autopilot_port`` (where the autopilot sends, or
    where it is told to send) and answers whatever address last sent from the autopilot
    (or ``autopilot_addr`` until then). The app listens with ``udpin://`` on ``app_port``
    and answers the relay's own app-side socket.
    """

    def __init__(self, autopilot_port: int, autopilot_addr: tuple[str, int] | None = None) -> None:
        self.app_port = free_udp_port()
        self._ap = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._ap.bind(("127.0.0.1", autopilot_port))
        self._app = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._app.bind(("127.0.0.1", 0))
        self._ap_addr = autopilot_addr
        self._cut_until = 0.0
        self._stop = threading.Event()
        self.dropped = 0
        self.forwarded = 0
        self._thread = threading.Thread(target=self._run, name="real-sitl-relay", daemon=True)
        self._thread.start()

    @property
    def app_url(self) -> str:
        return f"udpin://127.0.0.1:{self.app_port}"

    def cut(self, seconds: float) -> None:
        """Drop everything, both ways, for ``seconds`` from now."""
        self._cut_until = time.monotonic() + seconds

    def _run(self) -> None:
        sel = selectors.DefaultSelector()
        sel.register(self._ap, selectors.EVENT_READ, "ap")
        sel.register(self._app, selectors.EVENT_READ, "app")
        try:
            while not self._stop.is_set():
                for key, _ in sel.select(timeout=0.1):
                    sock: socket.socket = key.fileobj  # type: ignore[assignment]
                    try:
                        data, addr = sock.recvfrom(65535)
                    except OSError:
                        continue
                    if key.data == "ap":
                        self._ap_addr = addr
                    cut = time.monotonic() < self._cut_until
                    if cut:
                        self.dropped += 1
                        continue
                    with contextlib.suppress(OSError):
                        if key.data == "ap":
                            self._app.sendto(data, ("127.0.0.1", self.app_port))
                        elif self._ap_addr is not None:
                            self._ap.sendto(data, self._ap_addr)
                        self.forwarded += 1
        finally:
            sel.close()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._ap.close()
        self._app.close()

    def __enter__(self) -> Relay:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
