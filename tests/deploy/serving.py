"""Start ``ur5 serve`` from the project's environment as a subprocess, on free ports."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import httpx

from .test_container_like_install import free_port
from .test_dockerfile import ROOT

UR5 = Path(sys.executable).parent / "ur5"


@dataclass
class Served:
    proc: subprocess.Popen[str]
    port: int
    scene_port: int
    data_dir: Path
    log_path: Path

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def output(self) -> str:
        return self.log_path.read_text(errors="replace")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def serve(tmp: Path, **env: str) -> Served:
    """``ur5 serve`` with its data in ``tmp``; waits for ``/api/health`` (60 s at most)."""
    port, scene_port = free_port(), free_port()
    data_dir = tmp / "data"
    log_path = tmp / "serve.log"
    full_env = {
        **os.environ,
        "UR5_HOST": "127.0.0.1",
        "UR5_PORT": str(port),
        "UR5_SCENE_PORT": str(scene_port),
        "UR5_DATA_DIR": str(data_dir),
        **env,
    }
    with log_path.open("w") as log:
        proc = subprocess.Popen(
            [str(UR5), "serve"], env=full_env, cwd=ROOT, stdout=log, stderr=log, text=True
        )
    served = Served(proc, port, scene_port, data_dir, log_path)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            if httpx.get(served.url + "/api/health", timeout=1).status_code == 200:
                return served
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    served.stop()
    raise RuntimeError(f"ur5 serve did not answer /api/health:\n{served.output()}")
