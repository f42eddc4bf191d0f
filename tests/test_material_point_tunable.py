"""MaterialPoint(tunable=...): parameters as fem.Constants give the same curves as a point
compiled for the values (the basis of `clot-fenicsx fit`, which changes them without
recompiling).

Serial only: on 2 ranks each rank would repeat the same one-point curves (the tunable point
under MPI is exercised by the distributed fit of test_fit)."""

import numpy as np
import pytest

from clot_fenicsx.material_point import TUNABLE_PARAMETERS, MaterialPoint, run_uniaxial
from clot_fenicsx.parameters import preset

pytestmark = pytest.mark.skip_in_parallel


@pytest.fixture(scope="module")
def tunable_point():
    return MaterialPoint(preset("middle"), tunable=TUNABLE_PARAMETERS)


def _changed():
    """Every tunable parameter changed at once (so that one compiled reference suffices);
    the damage ones so that the curve passes its maximum."""
    base = preset("middle")
    factors = np.linspace(0.8, 1.25, len(TUNABLE_PARAMETERS))
    values = {n: float(getattr(base, n)) * f for n, f in zip(TUNABLE_PARAMETERS, factors)}
    values["d_cri"] = 0.75
    return base.replace(**values)


@pytest.mark.parametrize("case", ["undrained", "drained"])
def test_tunable_point_matches_a_point_compiled_for_the_values(tunable_point, case):
    changed = _changed()
    tunable_point.set_parameters(changed)
    got = run_uniaxial(changed, case, 0.01, 2.2, steps=60, point=tunable_point)
    ref = run_uniaxial(changed, case, 0.01, 2.2, steps=60)
    assert ref["d"][-1] > 0.2  # damage, monomer unfolding and viscosity all act
    for key in ("P11", "d", "lambda_fm", "lam2"):
        np.testing.assert_allclose(got[key], ref[key], rtol=1e-12, atol=1e-15)
    # and back: the preset's own values give the preset's curve
    tunable_point.set_parameters(preset("middle"))
    back = run_uniaxial(preset("middle"), case, 0.01, 2.2, steps=60, point=tunable_point)
    assert np.max(np.abs(back["P11"] - got["P11"])) > 1e-2 * np.max(np.abs(got["P11"]))


def test_set_parameters_refuses_a_change_that_is_not_tunable():
    point = MaterialPoint(preset("middle"), tunable=("mu_fib",))
    with pytest.raises(ValueError, match="n_fib"):
        point.set_parameters(preset("middle").replace(n_fib=0.4))
    with pytest.raises(ValueError, match="cannot be tunable"):
        MaterialPoint(preset("middle"), tunable=("n_0S",))
