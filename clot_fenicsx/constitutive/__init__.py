"""The constitutive models of the package and the contract they implement.

* :class:`MaterialModel` (``protocol.py``): the members the solver asks of every model
  (docs/model.md, "The material-model contract");
* :class:`ClotModel` (``clot.py``): the poro-visco-hyperelastic gradient-enhanced damage
  model of a whole blood clot, composed from one module per energy term (``fibrin.py``,
  ``cells.py``, ``compaction.py``, ``damage.py``, ``permeability.py``);
* :class:`NeoHookeanSolid` (``neo_hookean.py``): a compressible neo-Hookean skeleton without
  internal variables, for verification and as the benchmark baseline.
"""

from __future__ import annotations

from .cells import BloodCells
from .clot import ClotModel
from .damage import Damage
from .fibrin import FibrinNetwork
from .neo_hookean import NeoHookeanSolid
from .permeability import Permeability
from .protocol import InternalVariable, MaterialModel, MaterialState, ReturnMap

__all__ = [
    "BloodCells",
    "ClotModel",
    "Damage",
    "FibrinNetwork",
    "InternalVariable",
    "MaterialModel",
    "MaterialState",
    "NeoHookeanSolid",
    "Permeability",
    "ReturnMap",
]
