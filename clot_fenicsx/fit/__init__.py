"""Parameter identification: fit the model to a user's measured uniaxial curves
(``clot-fenicsx fit``, docs/fit.md).

:mod:`.data` reads and checks the data file (curves, fitted parameters, start, bounds);
:mod:`.estimate` runs the bounded least squares on the material-point driver, with the
Jacobian's columns in parallel over the ranks, and the statistics at the optimum;
:mod:`.output` writes parameters.toml, fit.json and the figures; :mod:`.example` makes the
synthetic example of ``clot-fenicsx fit --example``.
"""

from .data import DAMAGE_PARAMETERS, Curve, FitInput, FitInputError, read_fit_input
from .estimate import CORRELATION_WARNING, FitResult, ModelCurves, fit
from .example import EXAMPLE_PARAMETERS, example_curves, example_toml
from .output import summary, write_outputs

__all__ = ["CORRELATION_WARNING", "DAMAGE_PARAMETERS", "EXAMPLE_PARAMETERS", "Curve",
           "FitInput", "FitInputError", "FitResult", "ModelCurves", "example_curves",
           "example_toml", "fit", "read_fit_input", "summary", "write_outputs"]
