"""The Docker image, built and run: what `docker run` and `docker compose up` give a user.

Needs a Docker engine (tests/deploy/docker_engine.py finds one or, as root, starts its own;
`make test` installs Debian's docker.io, debootstrap and docker-compose when it can). Skipped,
with the reason, where no engine can run. The first build on a machine takes minutes; later
ones reuse the engine's layer cache. Containers use the host network (engines here have no
bridge) on free ports, so they never meet another test's service.
"""

from __future__ import annotations

import copy
import csv
import io
import math
import os
import re
import shutil
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest
import yaml

from tests.serving import free_port

from .docker_engine import Engine, EngineUnavailable, base_image
from .test_shutdown import LONG_RUN, LONG_RUN_ENV

# The first test also waits for the module's fixtures: on a machine that has never built the
# image, debootstrap and the dependency layer take up to ~20 min on 2 loaded cores.
pytestmark = [pytest.mark.slow, pytest.mark.timeout(3600)]

ROOT = Path(__file__).resolve().parents[2]
# The report's regulation target (4.1.2, PD + exact gravity compensation: the equilibrium
# is exactly qd, a fact of the control law, not of our code).
QD = [math.pi / 4, math.pi / 2, math.pi / 8, math.pi / 3, math.pi / 4, math.pi / 5]
TAG = f"ur5studio-test:{os.getpid()}"
NAME = f"ur5test-{os.getpid()}"


@pytest.fixture(scope="module")
def engine() -> Iterator[Engine]:
    try:
        found = Engine.get()
    except EngineUnavailable as exc:
        pytest.skip(f"no Docker engine: {exc}")
    try:
        yield found
    finally:
        found.stop()


@pytest.fixture(scope="module")
def image(engine: Engine) -> Iterator[str]:
    t0 = time.monotonic()
    base, base_seconds = base_image(engine)
    build_seconds = engine.build(ROOT, TAG, ["--build-arg", f"BASE_IMAGE={base}"])
    size = int(engine.docker("image", "inspect", "-f", "{{.Size}}", TAG).stdout)
    base_size = int(engine.docker("image", "inspect", "-f", "{{.Size}}", base).stdout)
    print(
        f"\nimage {TAG} on {base}: base {base_seconds:.0f} s, build {build_seconds:.0f} s, "
        f"total {time.monotonic() - t0:.0f} s; {size / 1e6:.0f} MB "
        f"({(size - base_size) / 1e6:.0f} MB above the base)"
    )
    yield TAG
    # The tag only: its layers stay in the engine's cache for the next run.
    engine.docker("rmi", "--no-prune", TAG, check=False)


@dataclass(frozen=True)
class Container:
    name: str
    port: int
    scene_port: int

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"


class Containers:
    """Containers and volumes made by this module, removed at the end."""

    def __init__(self, engine: Engine, image: str) -> None:
        self.engine, self.image = engine, image
        self.names: list[str] = []
        self.volumes: list[str] = []

    def volume(self, suffix: str) -> str:
        name = f"{NAME}-{suffix}"
        self.volumes.append(name)
        return name

    def run(self, suffix: str, volume: str, *options: str, env: dict[str, str] | None = None):
        c = Container(f"{NAME}-{suffix}", free_port(), free_port())
        envs = {"UR5_PORT": str(c.port), "UR5_SCENE_PORT": str(c.scene_port), **(env or {})}
        self.names.append(c.name)
        self.engine.docker(
            "run",
            "-d",
            "--name",
            c.name,
            "--network=host",
            "-v",
            f"{volume}:/data",
            *[f"--env={k}={v}" for k, v in envs.items()],
            *options,
            self.image,
        )
        return c

    def state(self, c: Container, field: str) -> str:
        return self.engine.docker("inspect", "-f", "{{" + field + "}}", c.name).stdout.strip()

    def logs(self, c: Container) -> str:
        out = self.engine.docker("logs", "--tail", "60", c.name, check=False)
        return out.stdout + out.stderr

    def wait_healthy_api(self, c: Container, within: float = 60) -> float:
        """Seconds until /api/health says ``ok``; fails with the logs after ``within``."""
        t0 = time.monotonic()
        while time.monotonic() - t0 < within:
            try:
                r = httpx.get(c.url + "/api/health", timeout=5)
                if r.status_code == 200 and r.json()["status"] == "ok":
                    return time.monotonic() - t0
            except httpx.HTTPError:
                pass
            if self.state(c, ".State.Running") != "true":
                break
            time.sleep(0.5)
        pytest.fail(f"{c.name}: no healthy /api/health within {within} s:\n{self.logs(c)}")

    def cleanup(self) -> None:
        for name in self.names:
            self.engine.docker("rm", "-f", "-v", name, check=False)
        for volume in self.volumes:
            self.engine.docker("volume", "rm", volume, check=False)


@pytest.fixture(scope="module")
def containers(engine: Engine, image: str) -> Iterator[Containers]:
    made = Containers(engine, image)
    try:
        yield made
    finally:
        made.cleanup()


@pytest.fixture(scope="module")
def service(containers: Containers) -> Container:
    """The image as docs/deployment.md runs it (a named volume on /data), with room for long
    runs."""
    c = containers.run("main", containers.volume("data"), env=LONG_RUN_ENV)
    seconds = containers.wait_healthy_api(c, within=60)
    print(f"\n/api/health ok {seconds:.1f} s after docker run")
    return c


def wait_run(url: str, run_id: str, statuses: set[str], within: float) -> dict:
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        record = httpx.get(f"{url}/api/runs/{run_id}", timeout=10).json()
        if record["status"] in statuses:
            return record
        time.sleep(0.5)
    pytest.fail(f"run {run_id} not in {statuses} within {within} s: {record}")


def completed_run(url: str, body: dict) -> dict:
    """Launch a run, wait for it to complete, return its record."""
    r = httpx.post(url + "/api/runs", json=body, timeout=10)
    assert r.status_code == 202, r.text
    record = wait_run(url, r.json()["id"], {"completed", "diverged", "failed", "cancelled"}, 180)
    assert record["status"] == "completed", record
    return record


def completed_run_csv(url: str, body: dict) -> tuple[str, str]:
    """Launch a run, wait for it to complete, return its id and its CSV."""
    run_id = completed_run(url, body)["id"]
    data = httpx.get(f"{url}/api/runs/{run_id}/data.csv", timeout=30)
    assert data.status_code == 200 and data.headers["content-type"].startswith("text/csv")
    return run_id, data.text


def assert_reaches_qd(text: str) -> None:
    rows = list(csv.DictReader(io.StringIO(text)))
    assert {"t", "q1", "q6", "tau1"} <= set(rows[0]), list(rows[0])
    assert float(rows[0]["t"]) == 0.0 and all(float(rows[0][f"q{i}"]) == 0.0 for i in range(1, 7))
    final = [float(rows[-1][f"q{i}"]) for i in range(1, 7)]
    assert max(abs(a - b) for a, b in zip(final, QD, strict=True)) < 1e-3, final


def test_serves_dashboard_assets_scene_and_a_run_as_uid_10001(containers, service) -> None:
    page = httpx.get(service.url + "/", timeout=10)
    assert page.status_code == 200 and "UR5 Studio" in page.text
    # Every asset the dashboard page loads from the installed wheels is in the slim image.
    vendor = re.findall(r'src="(/vendor/[^"]+)"', page.text)
    assert {"/vendor/plotly.min.js", "/vendor/mathjax/tex-svg.js"} <= set(vendor)
    for path in vendor:
        r = httpx.get(service.url + path, timeout=30)
        assert r.status_code == 200 and len(r.content) > 100_000, path
    scene = httpx.get(f"http://127.0.0.1:{service.scene_port}/", timeout=10)
    assert scene.status_code == 200 and "<html" in scene.text.lower()

    # The server process itself (PID 1), not what `docker exec` would run as.
    status = containers.engine.docker("exec", service.name, "cat", "/proc/1/status").stdout
    uids = next(line.split()[1:] for line in status.splitlines() if line.startswith("Uid:"))
    assert uids == ["10001"] * 4, status

    _, text = completed_run_csv(service.url, {"scenario": "4.1.2"})
    assert_reaches_qd(text)


def health_status(engine: Engine, container: str, within: float) -> str:
    """The HEALTHCHECK's verdict once it is no longer ``starting`` (or after ``within``)."""
    deadline = time.monotonic() + within
    while True:
        status = engine.docker("inspect", "-f", "{{.State.Health.Status}}", container).stdout
        if status.strip() != "starting" or time.monotonic() > deadline:
            break
        time.sleep(1)
    if status.strip() != "healthy":
        inspect = engine.docker("inspect", "-f", "{{json .State.Health}}", container).stdout
        logs = engine.docker("logs", "--tail", "40", container, check=False)
        print(inspect[-2000:], logs.stdout, logs.stderr)
    return status.strip()


def test_healthcheck_turns_healthy(containers, service) -> None:
    # The Dockerfile's timings: first check 30 s after the start, then every 30 s.
    assert health_status(containers.engine, service.name, within=120) == "healthy"


def test_runs_survive_stop_and_start_and_sigterm_stores_a_run_interrupted(
    containers, service
) -> None:
    run_id, before = completed_run_csv(
        service.url, {"scenario": "4.1.2", "duration": 2.0, "output_rate": 100.0}
    )
    r = httpx.post(service.url + "/api/runs", json=LONG_RUN, timeout=10)
    assert r.status_code == 202, r.text
    long_id = r.json()["id"]
    wait_run(service.url, long_id, {"running"}, 30)

    t0 = time.monotonic()
    containers.engine.docker("stop", "-t", "30", service.name, timeout=60)  # SIGTERM
    stop_seconds = time.monotonic() - t0
    # Exit code 137 would mean Docker had to SIGKILL it after the grace period.
    assert containers.state(service, ".State.ExitCode") == "0", containers.logs(service)
    assert stop_seconds < 15, stop_seconds

    containers.engine.docker("start", service.name)
    # This checks the store, not the start-up time (the first start has 60 s): a loaded
    # machine may take longer.
    containers.wait_healthy_api(service, within=120)
    after = httpx.get(f"{service.url}/api/runs/{run_id}/data.csv", timeout=30).text
    assert after == before
    record = httpx.get(f"{service.url}/api/runs/{long_id}", timeout=10).json()
    assert record["status"] == "interrupted", record
    print(f"\ndocker stop with a run in flight: {stop_seconds:.1f} s")


def test_read_only_root_filesystem(containers) -> None:
    c = containers.run("ro", containers.volume("ro"), "--read-only", "--tmpfs", "/tmp")
    containers.wait_healthy_api(c, within=60)
    _, text = completed_run_csv(c.url, {"scenario": "4.1.2"})
    assert_reaches_qd(text)
    # The root really is read-only for the service: only /data and /tmp take writes.
    probe = containers.engine.docker("exec", c.name, "touch", "/app/probe", check=False)
    assert probe.returncode != 0 and "Read-only file system" in probe.stderr


def compose_command() -> list[str] | None:
    if shutil.which("docker-compose"):
        return ["docker-compose"]
    plugin = subprocess.run(["docker", "compose", "version"], capture_output=True, check=False)
    return ["docker", "compose"] if plugin.returncode == 0 else None


class Compose:
    """compose.yaml as a user runs it, adapted to this engine: the tested image instead of a
    build, the host network on free ports (engines here have no bridge), so the Dask services
    reach the scheduler at 127.0.0.1 instead of the name ``dask-scheduler``."""

    def __init__(self, engine: Engine, image: str, workdir: Path, *, dask: bool) -> None:
        command = compose_command()
        if command is None:
            pytest.skip("Docker Compose is not installed (Debian: apt-get install docker-compose)")
        self.engine, self.dask = engine, dask
        spec = yaml.safe_load((ROOT / "compose.yaml").read_text())
        self.check_as_written(spec)
        self.port, scene_port, scheduler_port = free_port(), free_port(), free_port()
        self.scheduler = f"tcp://127.0.0.1:{scheduler_port}"
        service = spec["services"]["ur5studio"]
        service.update(image=image, network_mode="host")
        service.pop("build")
        service.pop("ports")
        service["environment"] = [f"UR5_PORT={self.port}", f"UR5_SCENE_PORT={scene_port}"]
        if dask:
            service["environment"].append(f"UR5_DASK_SCHEDULER={self.scheduler}")
        for name in ("dask-scheduler", "dask-worker-1", "dask-worker-2"):
            # The workers are one YAML anchor: one object until copied.
            dask_service = spec["services"][name] = copy.deepcopy(spec["services"][name])
            dask_service.update(image=image, network_mode="host")
            dask_service.pop("ports", None)
            args = dask_service["command"]
            if name == "dask-scheduler":
                args[args.index("--port") + 1] = str(scheduler_port)
                args[args.index("--dashboard-address") + 1] = f"127.0.0.1:{free_port()}"
            else:
                args[args.index("tcp://dask-scheduler:8786")] = self.scheduler
                args += ["--dashboard-address", "127.0.0.1:0", "--host", "127.0.0.1"]
        spec["volumes"] = {"ur5data": {}}
        (workdir / "compose.yaml").write_text(yaml.safe_dump(spec))
        self.project = [*command, "-p", f"ur5test{os.getpid()}{'d' if dask else ''}"]
        self.project += ["-f", str(workdir / "compose.yaml")]
        if dask:
            self.project += ["--profile", "dask"]

    @staticmethod
    def check_as_written(spec: dict) -> None:
        service = spec["services"]["ur5studio"]
        assert "ur5data:/data" in service["volumes"] and "ur5data" in spec["volumes"]
        assert {p.split(":")[-1] for p in service["ports"]} == {"8000", "8080"}
        for name in ("dask-scheduler", "dask-worker-1", "dask-worker-2"):
            assert spec["services"][name]["profiles"] == ["dask"]
            assert spec["services"][name]["image"] == service["image"]
        assert "tcp://dask-scheduler:8786" in spec["services"]["dask-worker-1"]["command"]

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def __call__(self, *args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [*self.project, *args],
            env=self.engine.env,
            capture_output=True,
            text=True,
            timeout=180,
            check=False,
        )

    def up_healthy(self) -> None:
        up = self("up", "-d")
        assert up.returncode == 0, up.stderr
        ids = self("ps", "-q", "ur5studio").stdout.split()
        assert len(ids) == 1, ids
        assert health_status(self.engine, ids[0], within=120) == "healthy"


def test_compose_service_turns_healthy(engine: Engine, image: str, tmp_path) -> None:
    compose = Compose(engine, image, tmp_path, dask=False)
    try:
        compose.up_healthy()
        health = httpx.get(compose.url + "/api/health", timeout=10).json()
        assert health["status"] == "ok" and health["store"]["path"].startswith("/data/")
        # Without the profile, no Dask service starts.
        assert compose("ps", "-q", "dask-scheduler").stdout.split() == []
    finally:
        compose("down", "-v")


def wait_study(url: str, study_id: str, within: float) -> dict:
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        view = httpx.get(f"{url}/api/studies/{study_id}", timeout=10).json()
        if view["status"] in {"completed", "failed", "cancelled"}:
            return view
        time.sleep(0.5)
    pytest.fail(f"study {study_id} did not finish within {within} s: {view}")


def test_compose_dask_profile_runs_a_study_on_its_cluster(
    engine: Engine, image: str, tmp_path
) -> None:
    """``--profile dask``: the study's members run on the compose scheduler's two workers (the
    scheduler's own task records say so), and each equals the same request run as a single
    ``POST /api/runs`` by the web service's run worker."""
    from distributed import Client

    compose = Compose(engine, image, tmp_path, dask=True)
    try:
        compose.up_healthy()
        with Client(compose.scheduler, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
            base = {"controller": "pd_gravity", "duration": 1.0, "output_rate": 50.0}
            spec = {"base": base, "grid": {"params.kp": [100.0, 300.0], "params.kd": [10.0, 30.0]}}
            r = httpx.post(compose.url + "/api/studies", json=spec, timeout=30)
            assert r.status_code == 202, r.text
            view = wait_study(compose.url, r.json()["id"], within=300)
            assert view["status"] == "completed", view
            members = httpx.get(f"{compose.url}/api/studies/{view['id']}/results", timeout=30)
            rows = members.json()["items"]
            assert len(rows) == 4 and all(row["status"] == "completed" for row in rows), rows

            def run_batch_seconds(dask_scheduler) -> float:  # runs in the scheduler's process
                prefix = dask_scheduler.task_prefixes.get("run_batch")
                return -1.0 if prefix is None else float(prefix.duration_average)

            # The members' tasks (app.studies.runner submits ``run_batch``) finished there.
            assert client.run_on_scheduler(run_batch_seconds) > 0
            assert len(client.scheduler_info()["workers"]) == 2

            def trim_threshold() -> str | None:  # runs in each worker of the image
                import os

                return os.environ.get("MALLOC_TRIM_THRESHOLD_")

            # docker/dask.yaml unsets Dask's pre-spawn default (65536) in the image's workers
            assert list(client.run(trim_threshold).values()) == [None, None]
        health = httpx.get(compose.url + "/api/health", timeout=10).json()
        assert health["status"] == "ok", health
        assert rows[3]["values"] == {"params.kp": 300.0, "params.kd": 30.0}
        single = completed_run(compose.url, {**base, "params": {"kp": 300.0, "kd": 30.0}})
        for name, value in rows[3]["metrics"].items():
            assert single["metrics"][name] == value, name  # bitwise: the same simulation
    finally:
        logs = compose("logs", "--tail", "30")
        print(logs.stdout[-4000:])
        compose("down", "-v")
