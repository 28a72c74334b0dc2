"""``view --web`` serves a recording to Rerun's web viewer on the loopback address, and a real
browser (Debian's headless Chromium, driven by Selenium) shows the map: not a blank or loading page."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rescue_des import load_scenario, run
from rescue_des.record.rerun_sink import FIERYNESS_COLOURS
from tests import browser
from tests.conftest import assert_one_line_error, default_sigint

MAP_SHARE = 0.05  # of the City view's pixels in the colour of intact buildings: the map is drawn


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def listening_addresses(port: int) -> set[str]:
    """Local addresses (hex, as /proc/net/tcp{,6} give them) with a socket listening on ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.split(":")
            if state == "0A" and int(hex_port, 16) == port:  # 0A: LISTEN
                found.add(address)
    return found


def map_share(png: bytes) -> float:
    """The share of the left half (the City view) in the colour of intact buildings."""
    width = browser.pixels(png).shape[1]
    return browser.share_of_colour(png, FIERYNESS_COLOURS[0], columns=slice(0, width // 2))


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("web") / "city.rrd"
    run(load_scenario(None), seed=1, cycles=20, rerun=path)
    return path


def test_view_without_a_display_points_to_web(cli, recording, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert_one_line_error(cli("view", str(recording)), "no display", "--web")


@pytest.mark.slow
@pytest.mark.skipif(bool(browser.MISSING), reason=browser.MISSING)
def test_a_headless_browser_shows_the_map(recording, tmp_path):
    pytest.importorskip("selenium", reason="selenium is in the dev extra")
    port, grpc_port = free_port(), free_port()
    args = ["view", str(recording), "--web", "--port", str(port), "--grpc-port", str(grpc_port)]
    server = subprocess.Popen(
        [sys.executable, "-m", "rescue_des", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=default_sigint,
    )
    try:
        line = server.stdout.readline()
        assert "http://127.0.0.1:" in line, line + server.stderr.read()
        for p in (port, grpc_port):
            assert listening_addresses(p) == {"0100007F"}, "listens beyond 127.0.0.1"
        shares = []

        def drawn(png: bytes) -> bool:
            shares.append(round(map_share(png), 3))
            return shares[-1] > MAP_SHARE

        png, _ = browser.screenshot_when(line.split(" at ")[1].split()[0], drawn)
        (tmp_path / "web.png").write_bytes(png)
        assert shares[-1] > MAP_SHARE, f"no map after {len(shares)} screenshots: {shares} ({tmp_path / 'web.png'})"
        assert shares[0] <= MAP_SHARE  # the first screenshot is the loading page: the check tells them apart
    finally:
        server.send_signal(signal.SIGINT)
        try:
            _, err = server.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            server.terminate()  # SIGTERM also stops the viewer's process group; then the test fails below
            _, err = server.communicate(timeout=30)
    assert server.returncode == 130 and "stopped serving" in err
    time.sleep(0.5)
    assert not listening_addresses(port) | listening_addresses(grpc_port)  # no viewer left behind


def test_the_native_viewer_listens_on_loopback_only(recording, monkeypatch):
    from rescue_des.record import viewer

    calls = []
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(viewer.subprocess, "call", lambda cmd, **kw: calls.append(cmd) or 0)
    assert viewer.view_native(recording) == 0
    cmd = calls[0]
    assert cmd[cmd.index("--bind") + 1] == "127.0.0.1"
