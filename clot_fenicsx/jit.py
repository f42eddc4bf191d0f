"""FFCx just-in-time compilation options and a registry of compile times.

Every form, Expression and function space of the project is compiled through
:mod:`clot_fenicsx.compat`, which passes :func:`jit_options` and
:func:`clot_fenicsx.compat.form_compiler_options` (whose spelling depends on the FFCx version).

The cache lives in ``<repo>/.jit-cache`` (git-ignored) when the package is used from its
source tree (editable install), so the serial and the ``mpirun -n 2`` test runs, CI and demos
share one cache and a second run compiles nothing. ``CLOT_FENICSX_JIT_CACHE`` overrides the
location; a non-editable install falls back to ``~/.cache/clot-fenicsx``. Under MPI every rank
must see the same directory (``scripts/test.sh`` exports the variable with ``mpirun -x``):
rank 0 compiles, the others load the compiled module.

This module does not import dolfinx; :func:`clot_fenicsx.compat.install_jit_defaults` makes
:func:`jit_options` dolfinx's defaults.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import time
from collections.abc import Iterator
from pathlib import Path

__all__ = [
    "CACHE_ENV",
    "COMPILE_ARGS",
    "CompileRecord",
    "CompileTimer",
    "cache_dir",
    "compile_timer",
    "jit_options",
    "repo_root",
]

#: Environment variable that overrides the cache location.
CACHE_ENV = "CLOT_FENICSX_JIT_CACHE"

#: gcc flags for the generated kernels. ``-fno-math-errno`` speeds up ``pow``-heavy kernels;
#: ``-ffast-math`` is excluded on purpose (it assumes no NaN, and a NaN from ln J is the line
#: search's signal), and so is ``-march=native`` (the cache is shared between machines).
COMPILE_ARGS = ("-O2", "-g0", "-fno-math-errno")

#: Seconds a process waits for another process that is compiling the same module. FFCx's
#: default (10 s) is shorter than the cold compile of a large finite-strain Jacobian.
JIT_TIMEOUT = 60


def repo_root() -> Path | None:
    """The source tree this package is imported from, or None when it is installed normally."""
    root = Path(__file__).resolve().parent.parent
    if (root / "pyproject.toml").is_file() and (root / "clot_fenicsx" / "jit.py").is_file():
        return root
    return None


def cache_dir() -> Path:
    """Directory of the FFCx JIT cache: ``$CLOT_FENICSX_JIT_CACHE``, else ``<repo>/.jit-cache``,
    else ``~/.cache/clot-fenicsx``."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser().resolve()
    root = repo_root()
    if root is not None:
        return root / ".jit-cache"
    return Path.home() / ".cache" / "clot-fenicsx"


def jit_options(cache: str | os.PathLike | None = None) -> dict:
    """dolfinx ``jit_params`` (0.5) / ``jit_options`` (>= 0.6): a fresh dict on every call.

    Keys are those of dolfinx's default table (``compat.dolfinx_jit_defaults()``). ``cache``
    overrides the directory (tests use it to force a cold compile).
    """
    return {
        "cache_dir": str(Path(cache) if cache is not None else cache_dir()),
        "cffi_extra_compile_args": list(COMPILE_ARGS),
        "cffi_verbose": False,
        "cffi_debug": False,
        "cffi_libraries": None,
        "timeout": JIT_TIMEOUT,
    }


@dataclasses.dataclass(frozen=True)
class CompileRecord:
    """Wall time of one compilation (FFCx + gcc on a cache miss, a load on a hit)."""

    name: str
    kind: str  # "form", "expression" or "element"
    seconds: float
    cache_hit: bool | None  # None when unknown


@dataclasses.dataclass
class _Pending:
    cache_hit: bool | None = None


class CompileTimer:
    """Records how long each form/Expression took to build, by name (rank-local)."""

    def __init__(self) -> None:
        self._records: list[CompileRecord] = []

    @contextlib.contextmanager
    def measure(self, name: str, kind: str) -> Iterator[_Pending]:
        """Time the block; set ``.cache_hit`` on the yielded object if known."""
        pending = _Pending()
        t0 = time.perf_counter()
        yield pending
        self._records.append(
            CompileRecord(name, kind, time.perf_counter() - t0, pending.cache_hit))

    def records(self) -> list[CompileRecord]:
        """All records, in the order of compilation."""
        return list(self._records)

    def slowest(self, n: int | None = None) -> list[CompileRecord]:
        """Records sorted by time, the slowest first."""
        ordered = sorted(self._records, key=lambda r: r.seconds, reverse=True)
        return ordered if n is None else ordered[:n]

    def total(self) -> float:
        return sum(r.seconds for r in self._records)

    def clear(self) -> None:
        self._records.clear()

    def summary_lines(self, n: int | None = 10) -> list[str]:
        """Human-readable lines, slowest first."""
        lines = []
        for r in self.slowest(n):
            state = {True: "cache hit", False: "compiled", None: "?"}[r.cache_hit]
            lines.append(f"{r.seconds:8.3f} s  {r.kind:<10s} {state:<9s}  {r.name}")
        return lines


#: The process-wide registry used by :mod:`clot_fenicsx.compat`.
compile_timer = CompileTimer()
