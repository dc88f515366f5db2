"""The nginx snippet of docs/deployment.md, run for real in front of ``ur5 serve``: the
dashboard, the API, the scene page and the scene's websocket all work through the proxy."""

from __future__ import annotations

import asyncio
import os
import re
import shutil
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest
import viser
import websockets

from tests.serving import free_port, serve

from .test_dockerfile import ROOT

pytestmark = pytest.mark.slow

NGINX = os.environ.get("UR5_NGINX") or shutil.which("nginx") or "/usr/sbin/nginx"


def documented_nginx_snippet() -> str:
    deployment = ROOT.joinpath("docs", "deployment.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```nginx\n(.*?)```", deployment, re.S)
    assert len(blocks) == 1, "docs/deployment.md should hold one nginx snippet"
    return blocks[0]


def nginx_conf(snippet: str, listen: int, api: int, scene: int) -> str:
    assert "listen 80;" in snippet and "127.0.0.1:8000" in snippet and "127.0.0.1:8080" in snippet
    server = (
        snippet.replace("listen 80;", f"listen 127.0.0.1:{listen};")
        .replace("127.0.0.1:8000", f"127.0.0.1:{api}")
        .replace("127.0.0.1:8080", f"127.0.0.1:{scene}")
    )
    # Everything nginx writes stays under its prefix (the temporary folder).
    return f"""
worker_processes 1;
events {{ worker_connections 64; }}
http {{
    access_log off;
    client_body_temp_path tmp/body;
    proxy_temp_path tmp/proxy;
    fastcgi_temp_path tmp/fastcgi;
    uwsgi_temp_path tmp/uwsgi;
    scgi_temp_path tmp/scgi;
{server}
}}
"""


async def _scene_handshake(url: str) -> bytes:
    """Open the scene's websocket as the viser client does; return its first message."""
    # The client names its version in the subprotocol; viser refuses any other version.
    protocol = websockets.Subprotocol(f"viser-v{viser.__version__}")
    async with websockets.connect(
        url, subprotocols=[protocol], open_timeout=10, max_size=None
    ) as ws:
        assert ws.subprotocol == protocol
        first = await asyncio.wait_for(ws.recv(), timeout=10)
    return first if isinstance(first, bytes) else first.encode()


def test_documented_nginx_snippet_proxies_dashboard_api_and_scene(tmp_path) -> None:
    served = serve(
        tmp_path / "data", {"UR5_SCENE_PUBLIC_URL": "/scene/"}, log_path=tmp_path / "serve.log"
    )
    listen = free_port()
    prefix = tmp_path / "nginx"
    (prefix / "tmp").mkdir(parents=True)
    conf = prefix / "nginx.conf"
    conf.write_text(nginx_conf(documented_nginx_snippet(), listen, served.port, served.scene_port))
    cmd = [NGINX, "-p", str(prefix), "-e", "stderr", "-c", str(conf)]
    check = subprocess.run([*cmd, "-t"], capture_output=True, text=True, check=False)
    assert check.returncode == 0, check.stderr
    nginx = subprocess.Popen(
        [*cmd, "-g", f"daemon off; pid {prefix / 'nginx.pid'};"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    base = f"http://127.0.0.1:{listen}"
    try:
        deadline = time.monotonic() + 10
        health = None
        while time.monotonic() < deadline and nginx.poll() is None:
            try:
                health = httpx.get(base + "/api/health", timeout=2)
                break
            except httpx.HTTPError:
                time.sleep(0.1)
        assert health is not None and health.status_code == 200, "nginx did not answer"
        assert health.json()["status"] == "ok"

        page = httpx.get(base + "/", timeout=5)
        assert page.status_code == 200 and "UR5 Studio" in page.text
        scene_info = httpx.get(base + "/api/scene", timeout=5).json()
        assert scene_info["url"] == "/scene/"

        # The scene page (viser's client, one self-contained file) as the scene serves it.
        scene = httpx.get(base + scene_info["url"], timeout=10)
        direct = httpx.get(f"http://127.0.0.1:{served.scene_port}/", timeout=10)
        assert scene.status_code == 200 and "<html" in scene.text[:200].lower()
        assert scene.content == direct.content

        # The websocket at the page's URL without its trailing slash, as the client opens it.
        # A thread of its own: Playwright's sync API may have left an event loop running in
        # this one when the browser tests ran first.
        with ThreadPoolExecutor(1) as pool:
            url = f"ws://127.0.0.1:{listen}/scene"
            first = pool.submit(asyncio.run, _scene_handshake(url)).result()
        assert len(first) > 0
    finally:
        nginx.terminate()
        try:
            nginx.wait(timeout=10)
        except subprocess.TimeoutExpired:
            nginx.kill()
        served.stop()
