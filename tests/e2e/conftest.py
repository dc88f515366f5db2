"""Fixtures for browser tests: a real ``ur5 serve`` on free loopback ports, and Chromium.

The browser is Debian's chromium (``UR5_CHROMIUM``, default /usr/bin/chromium) driven by
Playwright for Python; Playwright's own browser download is never used.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

CHROMIUM = os.environ.get("UR5_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--no-first-run",
    # WebGL without a GPU: SwiftShader (software) for the viser canvas.
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]
SCREENSHOT_DIR = Path(__file__).resolve().parents[2] / "test-output" / "screenshots"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass(frozen=True)
class LiveServer:
    url: str
    scene_url: str
    data_dir: Path
    process: subprocess.Popen


def start_server(data_dir: Path, env_extra: dict[str, str] | None = None) -> LiveServer:
    port, scene_port = free_port(), free_port()
    env = {
        **os.environ,
        "UR5_HOST": "127.0.0.1",
        "UR5_PORT": str(port),
        "UR5_SCENE_PORT": str(scene_port),
        "UR5_DATA_DIR": str(data_dir),
        **(env_extra or {}),
    }
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"ur5 serve exited with {proc.returncode}")
        try:
            if httpx.get(url + "/api/health", timeout=1).status_code == 200:
                return LiveServer(url, f"http://127.0.0.1:{scene_port}", data_dir, proc)
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    proc.kill()
    raise RuntimeError("ur5 serve did not answer /api/health within 60 s")


def stop_server(server: LiveServer) -> None:
    if server.process.poll() is None:
        server.process.send_signal(signal.SIGINT)
        try:
            server.process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.process.kill()
            server.process.wait()


@pytest.fixture(scope="module")
def live_server(tmp_path_factory) -> Iterator[LiveServer]:
    # One server per test module: the 3D scene is shared by every client on purpose, so a
    # module that leaves it in playback must not change what the next module sees.
    server = start_server(tmp_path_factory.mktemp("ur5data"))
    try:
        yield server
    finally:
        stop_server(server)


@pytest.fixture(scope="session")
def browser():
    if not shutil.which(CHROMIUM) and not Path(CHROMIUM).exists():
        pytest.fail(f"Chromium not found at {CHROMIUM}: apt-get install -y chromium")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture
def page(browser):
    context = browser.new_context(viewport={"width": 1400, "height": 900}, accept_downloads=True)
    pg = context.new_page()
    try:
        yield pg
    finally:
        context.close()


def screenshot(page, name: str) -> Path:
    """Save a screenshot under test-output/screenshots/ (for a person to look at)."""
    SCREENSHOT_DIR.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOT_DIR / f"{name}.png"
    page.screenshot(path=str(path), full_page=True)
    return path
