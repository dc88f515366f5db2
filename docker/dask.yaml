# Dask configuration of the image's `dask worker` processes (installed as /etc/dask/ur5studio.yaml).
# Dask's default pre-spawn MALLOC_TRIM_THRESHOLD_=65536 fixes glibc's mmap threshold at 128 KiB:
# a member's output arrays are then mapped and unmapped at every allocation (a 4.1.2 member
# costs 65 ms of CPU instead of 45). null unsets it; the embedded cluster does the same
# (app/studies/engine.py).
distributed:
  nanny:
    pre-spawn-environ:
      MALLOC_TRIM_THRESHOLD_: null
