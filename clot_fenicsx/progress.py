"""Progress lines of a running case on rank 0 (docs/run.md, "Progress").

One line at most every ``interval`` seconds (every accepted step with ``every_step``)::

    [strip] step 12  t 3.2/4 s (80 %)  u 1.6 mm  dt 0.5 s  SNES 4 in 2 passes  F 0.0123 N
            d_max 0.412  elapsed 1m12s  left ~18s

The lines go through the logger ``clot_fenicsx.progress`` at INFO level, so that the
command line decides where they go (terminal, ``--log FILE``) and how much (``-q``: none);
plain lines, no carriage-return animation, so batch logs stay readable. "left" extrapolates
the simulated time per wall-clock second of this process to t_end; for a case that a stop
condition may end earlier (a force drop, separation) it reads "left <= ~...", an upper bound.
"""

from __future__ import annotations

import logging
import time

__all__ = ["Progress", "format_duration"]

log = logging.getLogger("clot_fenicsx.progress")


def format_duration(seconds: float) -> str:
    """1h02m, 3m05s, 42s, 0.4s."""
    if seconds != seconds or seconds < 0:  # NaN
        return "?"
    if seconds < 10:
        return f"{seconds:.1f}s"
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    if h:
        return f"{h}h{m:02d}m"
    if m:
        return f"{m}m{s:02d}s"
    return f"{s}s"


class Progress:
    """Rate-limited progress lines of one case (call on every rank; rank 0 prints)."""

    def __init__(self, name: str, t_end: float, comm, interval: float = 5.0,
                 every_step: bool = False, clock=time.monotonic, stops_early: bool = False):
        """``stops_early``: a stop condition may end the case before t_end (the estimate of
        the time left is then shown as an upper bound)."""
        self.name = name
        self.stops_early = bool(stops_early)
        self.t_end = float(t_end)
        self.rank0 = comm.rank == 0
        self.interval = float(interval)
        self.every_step = every_step
        self._clock = clock
        self._start = clock()
        self._t_start = 0.0
        self._last = -float("inf")
        self.lines = 0

    def start(self, t: float = 0.0, step: int = 0) -> None:
        """The run starts (or resumes) at time ``t`` after ``step`` accepted steps."""
        self._start = self._clock()
        self._t_start = float(t)
        if self.rank0:
            what = "resumed" if step else "started"
            log.info("[%s] %s at step %d, t = %.6g s of %.6g s", self.name, what, step, t,
                     self.t_end)

    def line(self, rec, d_max: float, dt_next: float) -> str:
        """The progress text after the accepted step ``rec`` (a StepRecord)."""
        elapsed = self._clock() - self._start
        done = rec.t - self._t_start
        left = (self.t_end - rec.t) * elapsed / done if done > 0 else float("nan")
        pct = 100.0 * rec.t / self.t_end if self.t_end > 0 else 100.0
        return (f"[{self.name}] step {rec.step}  t {rec.t:.4g}/{self.t_end:.4g} s ({pct:.0f} %)"
                f"  u {rec.displacement:.4g} mm  dt {dt_next:.3g} s  SNES {rec.snes_iterations}"
                f" in {rec.stagger_passes} pass{'es' if rec.stagger_passes != 1 else ''}"
                f"  F {rec.force:.5g} N  d_max {d_max:.3f}  elapsed {format_duration(elapsed)}"
                f"  left {'<= ' if self.stops_early else ''}~{format_duration(left)}")

    def step(self, rec, d_max: float, dt_next: float) -> None:
        """After an accepted step: print a line if due."""
        now = self._clock()
        if self.every_step or now - self._last >= self.interval:
            self._last = now
            if self.rank0:
                log.info(self.line(rec, d_max, dt_next))
                self.lines += 1

    def finish(self, status: str, steps: int, t: float) -> None:
        if self.rank0:
            log.info("[%s] %s after %d steps at t = %.6g s (%s)", self.name, status, steps, t,
                     format_duration(self._clock() - self._start))
