"""Memory of the process: the resident set and its peak from ``/proc/self/status`` (Linux;
elsewhere the peak from ``getrusage``), resetting the peak (``/proc/self/clear_refs``) so that
each case's peak is its own, returning freed memory to the OS (glibc), and MUMPS's own count
of the memory of its last factorization."""

from __future__ import annotations


def _status_kb(key: str) -> float | None:
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return float(line.split()[1])
    except OSError:
        pass
    return None


def _status_mb(key: str) -> float:
    """/proc/self/status ``key`` in MB, or the peak RSS where /proc is not available."""
    kb = _status_kb(key)
    if kb is None:
        import resource

        kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kb / 1024.0


def _rss_mb() -> float:
    return _status_mb("VmRSS")


def _reset_peak() -> bool:
    """Reset the peak resident set size (VmHWM) to the current one; False if impossible."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False


def _peak_mb() -> float:
    return _status_mb("VmHWM")


def _libc():
    import ctypes
    import ctypes.util

    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    except OSError:
        return None


def _return_freed_memory_to_os() -> None:
    """Make freed memory leave the resident set, so that each case's peak is its own:
    large blocks always mmap'ed (glibc otherwise raises its mmap threshold after frees and
    keeps later large blocks on the heap), and the heap trimmed."""
    libc = _libc()
    if libc is None:
        return
    try:
        libc.mallopt(-3, 1 << 17)  # M_MMAP_THRESHOLD = 128 KiB (fixed, not dynamic)
        libc.malloc_trim(0)
    except AttributeError:  # not glibc
        pass


def _mumps_memory_mb(solver) -> tuple[float, float] | None:
    """(max per rank, total) MB MUMPS used in the last factorization (INFOG(21), (22))."""
    try:
        pc = solver.snes.getKSP().getPC()
        if pc.getType() != "lu" or pc.getFactorSolverType() != "mumps":
            return None
        F = pc.getFactorMatrix()
        return float(F.getMumpsInfog(21)), float(F.getMumpsInfog(22))
    except Exception:  # noqa: BLE001 - no factorization, other solver
        return None

