"""Signed numbers as the user reads them: no negative zero (the export review said 'offset -0.000 s')."""
import pytest

from core.numbers import signed


@pytest.mark.parametrize("value, decimals, text", [
    (-0.0002, 3, "+0.000"), (-0.0, 3, "+0.000"), (0.0004, 3, "+0.000"), (-0.0005001, 3, "-0.001"),
    (1.23456, 2, "+1.23"), (-12.5, 1, "-12.5"), (-0.04, 1, "+0.0"), (3.0, 0, "+3")])
def test_signed(value, decimals, text):
    assert signed(value, decimals) == text
