"""The F test's survival function against scipy's, over the degrees of freedom calibration meets (1-12 extra
parameters, tens to tens of thousands of residual degrees of freedom) and p from 1 down to 1e-250."""
import numpy as np
import pytest
from scipy.special import fdtrc

from core.calibration.fdist import f_survival


@pytest.mark.parametrize("d1", [1, 2, 3, 4, 8, 12])
@pytest.mark.parametrize("d2", [20, 300, 5000, 60000])
def test_f_survival_matches_scipy(d1, d2):
    for F in np.concatenate([[0.0, 1e-6, 0.01], np.linspace(0.1, 6.0, 40), [10.0, 30.0, 100.0, 1e3, 1e4]]):
        expected = fdtrc(d1, d2, F)
        got = f_survival(F, d1, d2)
        if expected > 1e-280:
            assert got == pytest.approx(expected, rel=1e-9, abs=1e-300), (F, d1, d2)
        else:
            assert got < 1e-270
