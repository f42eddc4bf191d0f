"""clot-fenicsx: a FEniCSx (dolfinx 0.5) implementation of a finite-strain
poro-visco-hyperelastic gradient-enhanced damage model of blood clots.

Units everywhere: mm, MPa, s (force in N, density in t/mm³).

Importing the package is cheap on purpose: it does not import dolfinx, petsc4py or mpi4py.
Modules that need them (``clot_fenicsx.compat`` and what builds on it) import them themselves.
"""

#: The one definition of the version: pyproject.toml reads it (``[tool.setuptools.dynamic]``),
#: ``clot-fenicsx --version`` prints it; CITATION.cff repeats it (tests/test_cli_inputs.py).
__version__ = "0.1.0"

__all__ = ["__version__"]
