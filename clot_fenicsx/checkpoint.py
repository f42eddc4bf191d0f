"""Checkpoints of a running case, and restart from them (docs/run.md, "Checkpoints").

A checkpoint is a folder ``checkpoint/`` next to the case's history.csv::

    checkpoint/
      meta.json        written last: format version, step, t, the fingerprint (case file,
                       parameters, mesh, package version, number of ranks), run metadata,
                       the file sizes; a folder without it is incomplete
      fields.npz       the mixed solution (current, last and second-to-last accepted) and
                       every quadrature internal variable (current and committed), gathered
                       over the ranks and keyed by position: a dof by (sub-space, component,
                       coordinates), a quadrature point by its coordinates (rounded to 1e-9
                       of the mesh size), so that it does not depend on the mesh partition
      driver.pkl       the loop state (t, dt, step, the convergence-test reference, the
                       history rows so far) and the case driver's state (curve rows,
                       snapshots, crack measures, force maximum): a Python pickle, for this
                       package's own restart only (load only files you wrote)

dolfinx 0.5 has no ADIOS2 checkpointing, and its gmsh meshes are partitioned differently
from one launch to the next (SCOTCH), so the fields are stored by position, not by rank:
on resume every rank looks its dofs and points up. It is written atomically: rank 0 writes
into ``checkpoint.tmp/`` (meta.json last), then ``checkpoint/`` is replaced by a rename; a
kill at any moment leaves either the previous checkpoint or the new one complete
(``checkpoint.old/`` during the swap, used when ``checkpoint/`` is missing). A resume must
use the same number of ranks (refused otherwise), so that the continued run takes the
same path as an uninterrupted one up to round-off.

When: every ``every_steps`` accepted steps, every ``every_minutes`` of wall time, and after
the step during which the process received SIGTERM or SIGINT (then the run stops with
:class:`Interrupted`). All ranks decide together (the signal flag is reduced over ranks).
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import shutil
import signal
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["CHECKPOINT_FORMAT", "CheckpointError", "CheckpointPolicy", "Checkpointer",
           "Interrupted", "PositionKeys", "fingerprint_differences", "latest_checkpoint",
           "mesh_fingerprint", "read_checkpoint", "text_hash"]

CHECKPOINT_FORMAT = 1
NAME, TMP, OLD = "checkpoint", "checkpoint.tmp", "checkpoint.old"


class CheckpointError(RuntimeError):
    """No usable checkpoint, or one that does not belong to this case / ranks / version."""


class Interrupted(RuntimeError):
    """The run was stopped by a signal after writing a checkpoint (``signum``)."""

    def __init__(self, signum: int, path):
        name = signal.Signals(signum).name
        super().__init__(f"stopped by {name}; checkpoint written to {path}; continue with "
                         "--resume")
        self.signum = signum
        self.path = path


@dataclass(frozen=True)
class CheckpointPolicy:
    """When to write checkpoints: every N accepted steps, every M minutes (None: never),
    and on SIGTERM / SIGINT (``on_signal``)."""

    every_steps: int | None = 25
    every_minutes: float | None = 20.0
    on_signal: bool = True

    def __post_init__(self):
        if self.every_steps is not None and self.every_steps < 1:
            raise ValueError(f"checkpoint every_steps = {self.every_steps} must be >= 1 or "
                             "None (never)")
        if self.every_minutes is not None and not self.every_minutes > 0:
            raise ValueError(f"checkpoint every_minutes = {self.every_minutes} must be > 0 or "
                             "None (never)")


def text_hash(text: str | bytes) -> str:
    """Short sha256 of a text (fingerprint entries)."""
    if isinstance(text, str):
        text = text.encode()
    return hashlib.sha256(text).hexdigest()[:16]


def mesh_fingerprint(mesh) -> str:
    """Hash of the global mesh (number of cells and vertices, and the sorted vertex
    coordinates rounded to 1e-9 of the mesh size): the same mesh on any partition."""

    comm = mesh.comm
    tdim = mesh.topology.dim
    n_cells = mesh.topology.index_map(tdim).size_global
    n_owned = mesh.geometry.index_map().size_local
    x = np.asarray(mesh.geometry.x[:n_owned, : mesh.geometry.dim])
    allx = comm.gather(x, root=0)
    digest = None
    if comm.rank == 0:
        X = np.concatenate(allx)
        scale = max(float(np.ptp(X)) if X.size else 1.0, 1e-300)
        key = np.round(X / (1e-9 * scale)).astype(np.int64)
        key = key[np.lexsort(key.T[::-1])]
        digest = text_hash(f"{n_cells}:{len(X)}:".encode() + key.tobytes())
    return comm.bcast(digest, root=0)


def fingerprint_differences(saved: dict, now: dict, what: str = "checkpoint") -> list[str]:
    """Human-readable differences between two fingerprints ('' when equal); ``what`` names
    the saved one (a checkpoint, a finished case's record)."""
    out = []
    for key in sorted(set(saved) | set(now)):
        a, b = saved.get(key), now.get(key)
        if a != b:
            out.append(f"{key}: {what} {a!r}, now {b!r}")
    return out


class Checkpointer:
    """Writes checkpoints of one case into ``directory`` (collective)."""

    def __init__(self, directory, comm, policy: CheckpointPolicy, fingerprint: dict,
                 metadata: dict | None = None):
        self.directory = Path(directory)
        self.comm = comm
        self.policy = policy
        self.fingerprint = dict(fingerprint)
        self.metadata = dict(metadata or {})
        self._signal = 0
        self._last_step = 0
        self._last_time = time.monotonic()
        self._previous_handlers = {}
        #: (seconds, bytes over all ranks) of each checkpoint written
        self.written: list[tuple[float, int]] = []

    # ------------------------------------------------------------------ signals
    def __enter__(self):
        if self.policy.on_signal:
            for sig in (signal.SIGTERM, signal.SIGINT):
                try:
                    self._previous_handlers[sig] = signal.signal(sig, self._on_signal)
                except ValueError:  # not the main thread: no handler
                    pass
        return self

    def __exit__(self, *exc):
        for sig, handler in self._previous_handlers.items():
            signal.signal(sig, handler)
        self._previous_handlers.clear()
        return False

    def _on_signal(self, signum, frame):
        if self._signal:  # a second signal: stop at once (the last checkpoint stays)
            raise KeyboardInterrupt(f"second {signal.Signals(signum).name}")
        self._signal = signum

    def signalled(self) -> bool:
        """Has any rank received SIGTERM/SIGINT? Collective (an allreduce): called by the
        simulation before every staggered pass, so that a step in progress is abandoned
        within one solve and the last accepted state is checkpointed at once."""
        from mpi4py import MPI

        return bool(self.comm.allreduce(self._signal, op=MPI.MAX))

    def interrupted(self, step: int, payload) -> None:
        """The run was interrupted by a signal: write the checkpoint of the last accepted
        state ``payload()`` and raise :class:`Interrupted`. Collective."""
        from mpi4py import MPI

        signum = self.comm.allreduce(self._signal, op=MPI.MAX) or signal.SIGTERM
        self.write(step, payload())
        raise Interrupted(signum, self.directory / NAME)

    # ------------------------------------------------------------------ writing
    def after_step(self, step: int, payload) -> None:
        """Called after every accepted step with ``payload()`` giving this rank's state:
        writes a checkpoint when one is due; raises :class:`Interrupted` after writing when
        a signal arrived. Collective."""
        from mpi4py import MPI

        signum = self.comm.allreduce(self._signal, op=MPI.MAX)
        p = self.policy
        due = bool(signum)
        if p.every_steps is not None and step - self._last_step >= p.every_steps:
            due = True
        if p.every_minutes is not None:
            late = time.monotonic() - self._last_time >= 60.0 * p.every_minutes
            due = due or bool(self.comm.allreduce(int(late), op=MPI.MAX))
        if due:
            self.write(step, payload())
        if signum:
            raise Interrupted(signum, self.directory / NAME)

    def write(self, step: int, state: dict) -> Path:
        """Write the checkpoint of ``step``: ``state`` = {"fields": {name: local array},
        "keys": :class:`PositionKeys`, "driver": picklable, the same on every rank but for
        rank 0's snapshots}; returns its folder. Collective."""
        from mpi4py import MPI

        t0 = time.perf_counter()
        comm = self.comm
        tmp, final, old = (self.directory / n for n in (TMP, NAME, OLD))
        fields = state["keys"].gather(state["fields"])
        sizes = None
        if comm.rank == 0:
            shutil.rmtree(tmp, ignore_errors=True)
            tmp.mkdir(parents=True)
            _write_synced(tmp / "fields.npz", lambda fh: np.savez(fh, **fields))
            _write_synced(tmp / "driver.pkl", lambda fh: pickle.dump(
                state["driver"], fh, protocol=pickle.HIGHEST_PROTOCOL))
            sizes = {p.name: p.stat().st_size for p in tmp.iterdir()}
            meta = {"format": CHECKPOINT_FORMAT, "step": step, "t": state.get("t"),
                    "ranks": comm.size, "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                    "bytes": sizes, "fingerprint": self.fingerprint, "metadata": self.metadata}
            _write_synced(tmp / "meta.json", lambda fh: fh.write(
                json.dumps(meta, indent=2, default=str).encode()))
            if final.exists():
                shutil.rmtree(old, ignore_errors=True)
                final.rename(old)
            tmp.rename(final)
            shutil.rmtree(old, ignore_errors=True)
        comm.barrier()
        self._last_step = step
        self._last_time = time.monotonic()
        seconds = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
        total = comm.bcast(sum(sizes.values()) if sizes else 0, root=0)
        self.written.append((seconds, int(total)))
        return final


def _write_synced(path: Path, write) -> None:
    with open(path, "wb") as fh:
        write(fh)
        fh.flush()
        os.fsync(fh.fileno())


class PositionKeys:
    """Partition-independent keys of the local entries of a problem's arrays: the mixed
    solution's dofs by (sub-space, component, rounded coordinates), the quadrature points by
    their rounded coordinates. ``gather`` collects the owned entries of local arrays on rank
    0, sorted by key; ``scatter`` gives every rank its entries back. Collective."""

    def __init__(self, problem):
        import ufl

        mesh = problem.mesh
        comm = mesh.comm
        x = mesh.geometry.x
        lo = comm.allreduce(float(np.min(x)) if x.size else np.inf, op=_op("MIN"))
        hi = comm.allreduce(float(np.max(x)) if x.size else -np.inf, op=_op("MAX"))
        self._scale = 1e-9 * max(hi - lo, 1e-300)
        self.comm = comm
        W = problem.W
        gdim = mesh.geometry.dim
        n_w = W.dofmap.index_map.size_local + W.dofmap.index_map.num_ghosts
        rows = np.zeros((n_w * W.dofmap.index_map_bs, 5), dtype=np.int64)
        subs = [(0, c) for c in range(gdim)] + [(1, -1), (2, -1)]
        for i, c in subs:
            space = W.sub(i) if c < 0 else W.sub(i).sub(c)
            V, parent = space.collapse()
            X = V.tabulate_dof_coordinates()
            parent = np.asarray(parent)
            rows[parent, 0] = i
            rows[parent, 1] = c
            rows[parent, 2:] = self._round(X[: len(parent)])
        imap = W.dofmap.index_map
        self._w = (self._void(rows), imap.size_local * W.dofmap.index_map_bs)
        self._q = None
        lay = problem.layout
        if problem.state is not None:
            Xq = lay.evaluator(ufl.SpatialCoordinate(mesh))()
            q = np.zeros((lay.num_points, 3), dtype=np.int64)
            q[:, :gdim] = self._round(Xq)[:, :gdim]
            self._q = (self._void(q), lay.num_owned_cells * lay.points_per_cell, lay)

    def _round(self, X):
        return np.round(np.asarray(X, dtype=float) / self._scale).astype(np.int64)

    @staticmethod
    def _void(rows):
        rows = np.ascontiguousarray(rows)
        return rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel()

    def _family(self, name):
        return self._w if name.startswith("w") else self._q

    def gather(self, arrays: dict) -> dict | None:
        """{name: (N_global, ...) values sorted by key} and {"keys/w", "keys/q"} on rank 0
        (None elsewhere) from this rank's local arrays (w-like arrays: the dof array;
        others: point-major quadrature arrays)."""
        out = {}
        for fam, tag in ((self._w, "w"), (self._q, "q")):
            if fam is None:
                continue
            keys = self.comm.gather(fam[0][: fam[1]], root=0)
            if self.comm.rank == 0:
                keys = np.concatenate(keys)
                order = np.argsort(keys, kind="stable")
                out[f"keys/{tag}"] = keys[order]
                if len(np.unique(keys)) != len(keys):
                    raise CheckpointError(f"checkpoint: two {tag} entries share a position "
                                          "key; cannot store the fields by position")
                fam_order = order
            else:
                fam_order = None
            for name, a in arrays.items():
                if (tag == "w") != name.startswith("w"):
                    continue
                vals = self.comm.gather(np.asarray(a)[: fam[1]], root=0)
                if self.comm.rank == 0:
                    out[name] = np.concatenate(vals)[fam_order]
        if self.comm.rank != 0:
            return None
        return {k.replace("/", "|"): v for k, v in out.items()}

    def scatter(self, data: dict | None) -> dict:
        """This rank's local arrays (owned and ghost entries) from :meth:`gather`'s output on
        rank 0; raises CheckpointError when a dof or point has no stored value (another
        mesh or discretisation). Collective."""
        data = self.comm.bcast(data, root=0)
        data = {k.replace("|", "/"): v for k, v in data.items()}
        out, missing = {}, 0
        for tag, fam in (("w", self._w), ("q", self._q)):
            if fam is None:
                continue
            if f"keys/{tag}" not in data:
                missing += len(fam[0])
                continue
            stored = data[f"keys/{tag}"]
            pos = np.searchsorted(stored, fam[0])
            pos = np.minimum(pos, len(stored) - 1)
            missing += int(np.count_nonzero(stored[pos] != fam[0]))
            for name, vals in data.items():
                if name.startswith("keys/") or (tag == "w") != name.startswith("w"):
                    continue
                out[name] = vals[pos]
        if self.comm.allreduce(missing, op=_op("SUM")):
            raise CheckpointError("checkpoint: the stored fields do not cover this mesh (dofs "
                                  "or quadrature points without a value): another mesh or "
                                  "discretisation")
        return out


def _op(name):
    from mpi4py import MPI

    return getattr(MPI, name)


def latest_checkpoint(directory) -> Path | None:
    """The complete checkpoint folder in ``directory`` (checkpoint/, or checkpoint.old/ if a
    kill came during the swap), or None."""
    for name in (NAME, OLD):
        p = Path(directory) / name
        if (p / "meta.json").is_file():
            return p
    return None


def read_checkpoint(directory, comm, fingerprint: dict, keys: PositionKeys) -> tuple:
    """(this rank's fields, driver state, meta) of the latest checkpoint in ``directory``.
    Refuses (with :class:`CheckpointError` saying what differs) a checkpoint of another case
    file, parameter set, mesh, package version or number of ranks. Collective."""
    found = latest_checkpoint(directory)
    error, meta, data, driver = None, None, None, None
    if comm.rank == 0:
        try:
            meta, data, driver = _load(found, directory, comm.size, fingerprint)
        except CheckpointError as err:
            error = err
    error, meta, driver = comm.bcast((error, meta, driver), root=0)
    if error is not None:
        raise error
    return keys.scatter(data), driver, meta


def _load(path, directory, ranks, fingerprint):
    if path is None:
        raise CheckpointError(f"no checkpoint in {directory} (a complete one has "
                              f"{NAME}/meta.json): nothing to resume; run without --resume")
    meta = json.loads((path / "meta.json").read_text())
    if meta.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path}: checkpoint format {meta.get('format')}, this version "
                              f"reads format {CHECKPOINT_FORMAT}")
    if meta["ranks"] != ranks:
        raise CheckpointError(f"{path} was written on {meta['ranks']} MPI rank(s); resume it "
                              f"on {meta['ranks']} (mpirun -n {meta['ranks']}), not {ranks}")
    diff = fingerprint_differences(meta["fingerprint"], fingerprint)
    if diff:
        raise CheckpointError(f"{path} belongs to another run; it differs in " + "; ".join(diff)
                              + ". Resume with the same case file, parameters and package "
                              "version, or start a new run (--overwrite or another --out)")
    with np.load(path / "fields.npz") as z:
        data = {k: z[k] for k in z.files}
    with open(path / "driver.pkl", "rb") as fh:
        driver = pickle.load(fh)
    return meta, data, driver
