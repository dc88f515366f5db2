"""glibc's heap kept between a run's stages (applied once, when ``ur5core`` is imported).

A run allocates and frees arrays of hundreds of kilobytes to a few megabytes many times
over: the output grid's states and torques, the law on the grid (``io_fbl``'s 5,001 inverse
Jacobians are 1.4 MB), the batched RNEA, the contact check. With glibc's default, dynamic thresholds
the heap's free top is returned to the system as soon as it exceeds twice the largest block
mapped so far, so the next stage faults its pages in again: about 2,500 minor page faults
a run on the report's scenarios, 3 - 5 ms of a 15 - 25 ms run on a virtual machine
(``docs/performance.md``, "The heap between a run's stages").

Here blocks below :data:`MMAP_THRESHOLD` come from the heap and up to :data:`TRIM_THRESHOLD`
of free space at the top of each malloc arena is kept (glibc gives a thread of its own an arena
of its own: a server's or a Dask worker's threads may each keep that much; free space below
the top of a heap stays with the process either way). This is process-wide and replaces
``MALLOC_TRIM_THRESHOLD_`` and ``MALLOC_MMAP_THRESHOLD_`` from the environment (Dask's nanny
starts its workers with a trim threshold of 64 KiB, the worst case here); the environment
variable ``UR5_KEEP_HEAP`` set to ``0`` (or ``false``, ``no``, ``off``) leaves the allocator as
it is. Other C libraries (musl, macOS, Windows) are left alone.
"""

from __future__ import annotations

import ctypes
import os
import platform

__all__ = ["MMAP_THRESHOLD", "TRIM_THRESHOLD", "keep_heap"]

MMAP_THRESHOLD = 16 << 20  # [bytes] blocks below come from the heap
TRIM_THRESHOLD = 64 << 20  # [bytes] free heap top kept before glibc returns it
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's malloc.h


def keep_heap() -> bool:
    """Set glibc's mmap and trim thresholds (module docstring); whether both were set (if
    glibc refused the second, the first stays set)."""
    if os.environ.get("UR5_KEEP_HEAP", "1").strip().lower() in {"0", "false", "no", "off"}:
        return False
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    # mallopt returns 1 on success, 0 on a value it refuses
    mmap = mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)
    return bool(mmap and mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
