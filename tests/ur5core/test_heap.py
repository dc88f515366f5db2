"""The heap kept between a run's stages (``ur5core._heap``): measured by the kernel's count
of minor page faults in fresh interpreters, with the setting and without it."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys

import pytest

from ur5core import _heap

pytestmark = pytest.mark.skipif(
    platform.system() != "Linux" or platform.libc_ver()[0] != "glibc", reason="glibc only"
)

# Three runs of 4.2.1 (8,001 output samples: output-grid arrays of 384 KB); the faults of the
# last, when the heap has had two runs to grow to what a run needs.
_PROBE = """
import json, resource
import ur5core
from ur5core import _heap, scenarios
faults = []
for _ in range(3):
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    scenarios.run("4.2.1")
    faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
print(json.dumps({"set": _heap.keep_heap(), "faults": faults[-1]}))
"""


def _probe(**env: str) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", _PROBE],
        env={**os.environ, **env},
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_run_faults_its_pages_in_once() -> None:
    """With the heap kept, a run after the first two faults almost no page in; with glibc's
    own thresholds (``UR5_KEEP_HEAP=0``) it faults in every array again (hundreds of pages),
    and so it does under Dask's worker setting ``MALLOC_TRIM_THRESHOLD_=65536`` unless
    ur5core's thresholds replace it."""
    kept = _probe()
    default = _probe(UR5_KEEP_HEAP="0")
    dask = _probe(UR5_KEEP_HEAP="0", MALLOC_TRIM_THRESHOLD_="65536")
    over_dask = _probe(MALLOC_TRIM_THRESHOLD_="65536")
    assert kept["set"] and over_dask["set"] and not default["set"] and not dask["set"]
    assert default["faults"] > 500 and dask["faults"] > 500, (default, dask)
    assert kept["faults"] < default["faults"] / 10, (kept, default)
    assert over_dask["faults"] < dask["faults"] / 10, (over_dask, dask)


def test_the_opt_out_leaves_the_allocator_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("UR5_KEEP_HEAP", "0")
    assert _heap.keep_heap() is False
    monkeypatch.delenv("UR5_KEEP_HEAP")
    assert _heap.keep_heap() is True  # the same values again: nothing changes
