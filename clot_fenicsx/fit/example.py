"""``clot-fenicsx fit --example``: a runnable data file with synthetic curves of known
parameters, so that a user sees the format and what a fit recovers.

The curves come from the model itself with the "middle" preset as the truth: plane-strain
uniaxial tension to stretch 3 (through the force maximum, so the damage resistance
``Y0_fib`` is identifiable), undrained at 0.01/s and 0.0005/s and drained at 0.002/s, 200
points each, with 1 % multiplicative Gaussian noise (fixed seed). The fit starts 30 % away
from the truth (``[initial]``) in the four parameters it fits.
"""

from __future__ import annotations

import math

import numpy as np

from ..parameters import preset
from .data import Curve, FitInput

__all__ = ["EXAMPLE_CURVES", "EXAMPLE_PARAMETERS", "example_curves", "example_toml"]

#: The fitted parameters of the example and the factor of their start value to the truth.
EXAMPLE_PARAMETERS = {"mu_fib": 1.3, "phi_fib": 0.7, "lambda_fib": 1.3, "Y0_fib": 0.7}
#: (name, condition, stretch rate 1/s) of the example's curves.
EXAMPLE_CURVES = (("undrained_fast", "undrained", 0.01),
                  ("undrained_slow", "undrained", 0.0005),
                  ("drained", "drained", 0.002))


def example_curves(truth=None, *, points: int = 200, stretch_max: float = 3.0,
                   noise: float = 0.01, seed: int = 1, curves=EXAMPLE_CURVES,
                   stretch_increment: float = 0.005) -> list[Curve]:
    """Synthetic curves of the parameter set ``truth`` (default: the "middle" preset)."""
    from mpi4py import MPI

    from .estimate import ModelCurves

    truth = preset("middle") if truth is None else truth
    stretch = np.linspace(1.0 + (stretch_max - 1.0) / points, stretch_max, points)
    template = [Curve(name=n, condition=cond, stretch=stretch, stress=np.ones(points),
                      time=(stretch - 1.0) / rate) for n, cond, rate in curves]
    fit = FitInput(path=None, start=truth, names=(), lower=np.zeros(0), upper=np.zeros(0),
                   log=np.zeros(0, bool), curves=template, stretch_increment=stretch_increment)
    model = ModelCurves(fit, MPI.COMM_SELF)
    rng = np.random.default_rng(seed)
    out = []
    for k, c in enumerate(template):
        stress, failure = model.curve_stress(truth, k)
        if failure:
            raise RuntimeError(f"example curve {c.name}: {failure}")
        noisy = stress * (1.0 + noise * rng.standard_normal(stress.size))
        out.append(Curve(name=c.name, condition=c.condition, stretch=stretch, stress=noisy,
                         time=c.time))
    return out


def _numbers(values, fmt="{:.6g}") -> str:
    items = [fmt.format(v) for v in values]
    lines = [", ".join(items[i:i + 10]) for i in range(0, len(items), 10)]
    return "[\n  " + ",\n  ".join(lines) + ",\n]"


def example_toml() -> str:
    """The example data file (TOML), synthetic data included."""
    truth = preset("middle")
    curves = example_curves(truth)
    rates = {n: r for n, _, r in EXAMPLE_CURVES}
    names = list(EXAMPLE_PARAMETERS)
    lines = [
        "# clot-fenicsx fit data file (docs/fit.md); a synthetic example:",
        "#   clot-fenicsx fit --example > data.toml && clot-fenicsx fit data.toml --out f",
        "# The curves were computed with the 'middle' preset, whose values the fit should",
        "# recover (1 % noise added, seed 1):",
    ]
    lines += [f"#   {n} = {getattr(truth, n):.6g}" for n in names]
    lines += [
        "",
        'start = "middle"             # preset name or a parameter file (TOML)',
        f"parameters = {names!r}".replace("'", '"'),
        "log_parameters = true        # fit ln(p) of positive parameters",
        "",
        "[initial]                    # start values of the fitted parameters, 30 % off",
    ]
    lines += [f"{n} = {getattr(truth, n) * f:.6g}" for n, f in EXAMPLE_PARAMETERS.items()]
    lines += ["", "[bounds]                     # optional; default: the allowed range",
              f"mu_fib = [{0.001:g}, {0.1:g}]", ""]
    for c in curves:
        lines += [
            "[[curve]]",
            f'name = "{c.name}"',
            'test = "uniaxial"',
            f'condition = "{c.condition}"',
            f"stretch_rate = {rates[c.name]:g}        # 1/s (or a time column)",
            'stress_unit = "kPa"',
            "weight = 1.0",
            "# or: file = \"curve.csv\", stretch_column = \"...\", stress_column = \"...\"",
            f"stretch = {_numbers(c.stretch)}",
            f"stress = {_numbers(1e3 * c.stress)}",
            "",
        ]
    return "\n".join(lines)


def relative_errors(values: dict, truth=None) -> dict:
    """|fitted/true - 1| of the example's parameters."""
    truth = preset("middle") if truth is None else truth
    return {n: abs(v / getattr(truth, n) - 1.0) for n, v in values.items()
            if math.isfinite(v)}
