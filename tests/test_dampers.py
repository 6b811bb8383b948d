"""The ideal damper (eqs. 7-8, docs/model.md §2): clipping and the residual force."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from twin.plant.dampers import IdealDamper

finite = st.floats(-1e3, 1e3, allow_nan=False)


@given(command=finite, velocity=finite, residual=st.floats(0, 50))
@settings(max_examples=300, deadline=None)
def test_ideal_damper_never_supplies_energy_and_exerts_at_least_the_residual_force(command, velocity, residual):
    force = IdealDamper(residual).force(command, 0.0, velocity)
    assert force * velocity >= 0.0  # dissipative: an MR damper cannot push
    if velocity != 0.0:
        assert abs(force) >= residual
        if command * velocity > 0 and abs(command) > residual:
            assert force == command  # trackable forces are tracked exactly


def test_ideal_damper_cases_of_eq_8():
    damper = IdealDamper(residual_force=2.0)
    assert damper.force(10.0, 0.0, 0.1) == 10.0      # f_clip > F0, moving up
    assert damper.force(1.0, 0.0, 0.1) == 2.0        # f_clip < F0: residual force
    assert damper.force(-10.0, 0.0, 0.1) == 2.0      # active force clipped to 0, then F0
    assert damper.force(-10.0, 0.0, -0.1) == -10.0
    assert damper.force(10.0, 0.0, -0.1) == -2.0
    assert damper.force(10.0, 0.0, 0.0) == 0.0       # at rest: no sign, no force


def test_ideal_damper_rejects_negative_residual_force():
    with pytest.raises(ValueError, match="residual_force = -1 N is out of range"):
        IdealDamper(-1.0)


def test_scalar_damper_agrees_with_the_vectorised_closed_forms():
    closed_forms = pytest.importorskip("controllers.closed_forms")
    rng = np.random.default_rng(1)
    command, velocity = rng.normal(0, 20, 500), rng.normal(0, 0.1, 500)
    expected = closed_forms.ideal_damper_force(closed_forms.clipped_force(command, velocity), velocity, 2.0)
    damper = IdealDamper(2.0)
    actual = np.array([damper.force(c, 0.0, v) for c, v in zip(command, velocity)])
    np.testing.assert_allclose(actual, expected)
