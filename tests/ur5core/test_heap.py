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
import ctypes, json, resource
# 4 KiB pages whatever the host's transparent huge pages (PR_SET_THP_DISABLE): the counts
# below are of pages
ctypes.CDLL(None).prctl(41, 1, 0, 0, 0)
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
    kept = _probe(UR5_KEEP_HEAP="1")
    default = _probe(UR5_KEEP_HEAP="0")
    dask = _probe(UR5_KEEP_HEAP="0", MALLOC_TRIM_THRESHOLD_="65536")
    over_dask = _probe(UR5_KEEP_HEAP="1", MALLOC_TRIM_THRESHOLD_="65536")
    assert kept["set"] and over_dask["set"] and not default["set"] and not dask["set"]
    assert default["faults"] > 500 and dask["faults"] > 500, (default, dask)
    assert kept["faults"] < default["faults"] / 10, (kept, default)
    assert over_dask["faults"] < dask["faults"] / 10, (over_dask, dask)


@pytest.mark.parametrize("value", ["0", "false", "No", " off "])
def test_the_opt_out_does_not_call_mallopt(monkeypatch: pytest.MonkeyPatch, value: str) -> None:
    """``UR5_KEEP_HEAP`` off: ``mallopt`` is never called; on (or unset): both thresholds are
    set, with the documented values (a stand-in C library records the calls)."""
    calls: list[tuple[int, int]] = []

    class Libc:
        @staticmethod
        def mallopt(param: int, value: int) -> int:
            calls.append((param, value))
            return 1

    monkeypatch.setattr(_heap.ctypes, "CDLL", lambda name: Libc())
    monkeypatch.setenv("UR5_KEEP_HEAP", value)
    assert _heap.keep_heap() is False and calls == []
    monkeypatch.delenv("UR5_KEEP_HEAP")
    assert _heap.keep_heap() is True
    # glibc's malloc.h: M_MMAP_THRESHOLD -3, M_TRIM_THRESHOLD -1
    assert calls == [(-3, 16 << 20), (-1, 64 << 20)]
