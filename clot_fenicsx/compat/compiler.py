"""JIT options of the project as each dolfinx / FFCx version names and takes them, and FFCx's
exact printing of float literals.

Importing this module makes :func:`clot_fenicsx.jit.jit_options` dolfinx's JIT defaults
(:func:`install_jit_defaults`) and makes FFCx print float literals exactly
(:func:`exact_float_literals`).
"""

from __future__ import annotations

import numpy as np

from clot_fenicsx import jit

from .version import V05

__all__ = ["compile_kwargs", "dolfinx_jit_defaults", "exact_float_literals",
           "ffcx_default_options", "form_compiler_options", "install_jit_defaults",
           "is_cache_hit", "jit_kwargs", "merged_jit_options"]


def form_compiler_options() -> dict:
    """FFCx options of the project (``form_compiler_params`` in 0.5): float64 kernels, which
    FFCx 0.5 spells ``"double"`` and later versions as the numpy type. A fresh dict on every
    call: dolfinx 0.5 writes into the dict it is given."""
    if V05:
        return {"scalar_type": "double"}
    return {"scalar_type": np.float64}


def dolfinx_jit_defaults() -> dict:
    """dolfinx's table of default JIT options, ``{name: (value, description)}``."""
    import dolfinx.jit

    for name in ("DOLFINX_DEFAULT_JIT_PARAMETERS", "DOLFINX_DEFAULT_JIT_OPTIONS"):
        table = getattr(dolfinx.jit, name, None)
        if table is not None:
            return table
    raise RuntimeError(f"dolfinx {dolfinx.__version__}: no table of default JIT options")


def merged_jit_options() -> dict:
    """The JIT options dolfinx uses when a call passes none (defaults, then JSON files)."""
    import dolfinx.jit

    if V05:
        return dolfinx.jit.get_parameters()
    return dolfinx.jit.get_options()


def ffcx_default_options() -> dict:
    """FFCx's table of default options, ``{name: (value, description)}``."""
    if V05:
        import ffcx.parameters

        return ffcx.parameters.FFCX_DEFAULT_PARAMETERS
    import ffcx.options

    return ffcx.options.FFCX_DEFAULT_OPTIONS


def install_jit_defaults() -> None:
    """Make :func:`clot_fenicsx.jit.jit_options` dolfinx's defaults, so that a form compiled
    by dolfinx itself (e.g. inside ``dolfinx.fem.petsc.LinearProblem``) uses the same cache
    and flags."""
    defaults = dolfinx_jit_defaults()
    for key, value in jit.jit_options().items():
        if key in defaults:
            defaults[key] = (value, defaults[key][1])


def exact_float_literals() -> bool:
    """Make FFCx (>= 0.8) write float literals of generated C code with all the digits of
    their float64 value; returns True when FFCx's code printer is (now) exact.

    FFCx 0.8-0.9 prints every literal and table value with 16 significant digits
    (``f"{x:.16}"`` in ``CFormatter._format_number``), which rounds float64 values that need
    17, e.g. sqrt(216) = 14.696938456699069 becomes 14.69693845669907 (1.2e-16 relative). FFCx
    0.5 prints ``repr(x)`` (shortest round trip). Most results do not notice; ill-conditioned
    ones do: the inverse Langevin function near locking amplifies a one-ulp change of its
    argument by 1/(1 - x) (1e-13 at x = 0.999). Printing ``repr`` as FFCx 0.5 does keeps the
    compiled kernels' constants identical on both versions. No-op for FFCx 0.5.
    """
    if V05:
        return True
    try:
        from ffcx.codegeneration.C import c_implementation
    except ImportError:  # pragma: no cover - another FFCx layout
        return False
    formatter = getattr(c_implementation, "CFormatter", None)
    original = getattr(formatter, "_format_number", None)
    if original is None:  # pragma: no cover - another FFCx layout
        return False
    if getattr(original, "_clot_exact", False):
        return True

    def _format_number(self, x):
        if isinstance(x, complex):
            return f"({float(x.real)!r}+I*{float(x.imag)!r})"
        if isinstance(x, float):
            return repr(float(x))
        return original(self, x)

    _format_number._clot_exact = True
    formatter._format_number = _format_number
    return True


def compile_kwargs() -> dict:
    """Keyword arguments carrying the project's JIT options, named for this dolfinx."""
    if V05:
        return {"form_compiler_params": form_compiler_options(),
                "jit_params": jit.jit_options()}
    return {"form_compiler_options": form_compiler_options(),
            "jit_options": jit.jit_options()}


def jit_kwargs(cache=None) -> dict:
    """Keyword arguments for a direct ``dolfinx.fem.form``/``Expression`` call with the
    project's options (``cache`` overrides the directory, e.g. to force a cold compile)."""
    kwargs = compile_kwargs()
    key = "jit_params" if V05 else "jit_options"
    kwargs[key] = jit.jit_options(cache=cache)
    return kwargs


def is_cache_hit(compiled) -> bool | None:
    """True when FFCx loaded ``compiled`` from the cache (its generated code is then None)."""
    code = getattr(compiled, "code", None)  # (declarations, implementation) from FFCx
    if isinstance(code, tuple):
        return all(c is None for c in code)
    return None


install_jit_defaults()
exact_float_literals()
