"""Keep freed heap memory for reuse: an update allocates the same large buffers again and again."""

from __future__ import annotations

import ctypes
import ctypes.util
import functools

# glibc mallopt parameters (malloc.h).
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD_MAX = 32 * 1024 * 1024  # glibc's upper limit on 64-bit
TRIM_THRESHOLD = 1024 * 1024 * 1024


@functools.cache
def retain_freed_memory() -> bool:
    """Tell glibc malloc to serve activation-sized blocks from the heap and not hand them back to the OS.

    With the defaults, each multi-MB tensor of an update is a fresh mmap whose pages fault in again,
    kernel time on every update (docs/performance.md#threads-and-the-allocator). The cost: the process
    keeps its peak heap. A process-wide setting, made by the trainer's setup and the benchmarks.
    Returns False where the C library is not glibc.
    """
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_MAX)) and bool(
        mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD)
    )


def loaded_allocator() -> str:
    """ "tcmalloc" where this process runs with tcmalloc (LD_PRELOAD), else "system"."""
    try:
        with open("/proc/self/maps") as maps:
            return "tcmalloc" if "tcmalloc" in maps.read() else "system"
    except OSError:
        return "system"


def release_free_memory() -> bool:
    """Hand the allocator's free pages back to the OS; False where neither tcmalloc nor glibc is there.

    Building a robosuite env compiles its MuJoCo model, whose one-off peak stays resident as free heap
    otherwise (docs/performance.md#memory): call this after such a peak, not inside the update loop.
    """
    try:
        if loaded_allocator() == "tcmalloc":
            ctypes.CDLL(None).MallocExtension_ReleaseFreeMemory()
            return True
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        libc.malloc_trim(0)
        return True
    except (OSError, AttributeError):
        return False
