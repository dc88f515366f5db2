"""Install the project into a fresh venv exactly as the Dockerfile does, then run it as the
container would: host 0.0.0.0, a temporary data dir, and a clean stop on SIGTERM."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import time
import venv
from pathlib import Path

import httpx
import pytest

from tests.serving import free_port

from .test_dockerfile import ROOT, args_of, pip_install_steps

pytestmark = pytest.mark.slow


def port_is_free(port: int) -> bool:
    with socket.socket() as s:
        try:
            s.bind(("0.0.0.0", port))
        except OSError:
            return False
        return True


def container_env() -> dict[str, str]:
    env = {}
    for spec in args_of("ENV"):
        for item in spec.split():
            key, _, value = item.partition("=")
            env[key] = value
    return env


@pytest.fixture(scope="module")
def image_venv(tmp_path_factory) -> Path:
    """A fresh venv holding exactly what the image's pip steps install."""
    root = tmp_path_factory.mktemp("image")
    venv.create(root, with_pip=True)
    python = root / "bin" / "python"
    for step in pip_install_steps():
        cmd = [str(python), *step[1:]]
        cmd = [w.replace("/app/", str(ROOT) + "/") if w.startswith("/app/") else w for w in cmd]
        cmd = [str(ROOT) if w == "/app" else w for w in cmd]
        subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    return root


def test_image_install_serves_health_and_stops_cleanly_on_sigterm(image_venv, tmp_path) -> None:
    env = {**os.environ, **container_env()}
    port, scene_port = free_port(), free_port()
    env.update(
        UR5_PORT=str(port),
        UR5_SCENE_PORT=str(scene_port),
        UR5_DATA_DIR=str(tmp_path / "data"),
        UR5_STATIC_DIR=str(ROOT / "static"),
    )
    env.pop("PYTHONPATH", None)
    # Run from a neutral folder so nothing is imported from the checkout.
    proc = subprocess.Popen(
        [str(image_venv / "bin" / "ur5"), "serve"],
        env=env,
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        deadline = time.monotonic() + 90
        health = None
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                r = httpx.get(f"http://127.0.0.1:{port}/api/health", timeout=1)
                if r.status_code == 200:
                    health = r.json()
                    break
            except httpx.HTTPError:
                time.sleep(0.3)
        if health is None:
            output = proc.stdout.read() if proc.poll() is not None and proc.stdout else ""
            pytest.fail(f"ur5 serve did not answer /api/health; output:\n{output}")
        assert health["status"] == "ok"
        page = httpx.get(f"http://127.0.0.1:{port}/", timeout=5)
        assert page.status_code == 200 and "UR5 Studio" in page.text
        # The installed package is used, not the checkout.
        check = subprocess.run(
            [str(image_venv / "bin" / "python"), "-c", "import app; print(app.__file__)"],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            check=True,
        )
        assert str(image_venv) in check.stdout

        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    # uvicorn shuts down gracefully, then re-raises the signal it caught: -SIGTERM is the
    # conventional exit status of a service stopped by SIGTERM (Docker reports 143).
    assert proc.returncode in (0, -signal.SIGTERM), out
    assert "Application shutdown complete" in out, out
    assert port_is_free(port), "API port still bound after SIGTERM"
    assert port_is_free(scene_port), "scene port still bound after SIGTERM"
