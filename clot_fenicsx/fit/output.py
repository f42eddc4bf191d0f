"""What a fit writes (rank 0): ``parameters.toml`` (the start set with the fitted values,
loadable by every command), ``fit.json`` and one figure per curve (``figures/NAME.png``:
data, fitted model, start model dashed)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..io import jsonable
from .data import FitInput
from .estimate import FitResult

__all__ = ["summary", "write_outputs"]


def summary(result: FitResult, fit_input: FitInput) -> dict:
    """The content of fit.json."""
    names = list(result.names)
    params = {}
    for j, n in enumerate(names):
        value, se = result.values[n], float(result.stats.std_error[j])
        params[n] = {"start": result.start[n], "value": value, "std_error": se,
                     "relative_std_error": se / abs(value) if value else None,
                     "lower": float(fit_input.lower[j]), "upper": float(fit_input.upper[j]),
                     "log": bool(fit_input.log[j])}
    curves = {}
    for c, failure in zip(fit_input.curves, result.failures.values()):
        curves[c.name] = {"condition": c.condition, "points": int(c.stretch.size),
                          "weight": c.weight, "stress_range_MPa": c.scale,
                          "rms_error_MPa": result.rms[c.name],
                          "rms_error_over_range": result.rms_relative[c.name],
                          "failure": failure, "source": c.source}
    corr = result.stats.correlation
    return {
        "data_file": str(fit_input.path), "parameters": params,
        "correlation": {"names": names,
                        "matrix": [[float(x) if np.isfinite(x) else None for x in row]
                                   for row in corr]},
        "residual_variance": result.stats.residual_variance, "dof": result.stats.dof,
        "curves": curves, "evaluations": result.evaluations, "curve_runs": result.curve_runs,
        "optimizer": result.optimizer, "wall_time_s": result.wall_time, "ranks": result.ranks,
        "warnings": result.warnings,
    }


def write_outputs(result: FitResult, fit_input: FitInput, out, plots: bool = True) -> dict:
    """Write parameters.toml, fit.json and the figures into ``out``; returns the summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    result.parameters.to_toml(out / "parameters.toml")
    data = summary(result, fit_input)
    (out / "fit.json").write_text(json.dumps(jsonable(data), indent=2) + "\n", encoding="utf-8")
    if plots:
        _figures(result, fit_input, out / "figures")
    return data


def _figures(result: FitResult, fit_input: FitInput, folder: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    for c, start, fitted in zip(fit_input.curves, result.model_start, result.model_fit):
        fig, ax = plt.subplots(figsize=(5.5, 4.0))
        ax.plot(c.stretch, 1e3 * c.stress, "o", ms=2.5, color="0.4", label="data")
        ax.plot(c.stretch, 1e3 * fitted, "-", color="C0", label="fitted model")
        ax.plot(c.stretch, 1e3 * start, "--", color="C1", label="start")
        ax.set_xlabel("stretch λ (-)")
        ax.set_ylabel("nominal stress P11 (kPa)")
        ax.set_title(f"{c.name} ({c.condition}); RMS error "
                     f"{100 * result.rms_relative[c.name]:.2g} % of the range")
        ax.legend()
        fig.tight_layout()
        fig.savefig(folder / f"{c.name}.png", dpi=120)
        plt.close(fig)
