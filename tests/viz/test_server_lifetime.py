"""The live view's server process ends with the process that started it, however that
one ends (SIGKILL included): no orphaned server keeps its port open."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time

import pytest

SERVER = """
import sys, time
import numpy as np
from fivelink import Walker
from fivelink.viz.server import serve

t = np.array([0.0, 0.1])
q = np.tile([[0.0], [0.7], [0.1], [2.2], [0.5], [3.1], [0.7]], (1, 2))
vis = serve(Walker(), t, q, [], realtime=False)
print(vis.url(), flush=True)
time.sleep(600)
"""


def _port_open(port: int) -> bool:
    with socket.socket() as sock:
        sock.settimeout(0.5)
        return sock.connect_ex(("127.0.0.1", port)) == 0


def _start_parent() -> tuple[subprocess.Popen, int]:
    proc = subprocess.Popen(
        [sys.executable, "-c", SERVER], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL
    )
    url = ""
    while not url.startswith("http://"):  # serve() prints a line of its own first
        line = proc.stdout.readline()
        assert line, "the parent ended before it printed its server's URL"
        url = line.decode().strip()  # http://127.0.0.1:PORT/static/
    return proc, int(url.split(":")[2].split("/")[0])


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_server_dies_with_its_parent(sig):
    parent, port = _start_parent()
    try:
        assert _port_open(port)
        os.kill(parent.pid, sig)
        parent.wait(10)
        deadline = time.monotonic() + 10.0  # the watch polls twice a second
        while _port_open(port) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not _port_open(port), f"the server still listens on {port} after its parent died"
    finally:
        if parent.poll() is None:
            parent.kill()
