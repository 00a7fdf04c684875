"""Tyre laws: odd symmetry, sign convention, peak value and slope at zero match their coefficients."""

from __future__ import annotations

import numpy as np
import pytest

from overtake_env.vehicle import load_vehicle
from overtake_env.vehicle.tyres import (
    friction_ellipse_scale,
    pacejka89_lateral,
    pacejka89_longitudinal,
    simplified_pacejka,
)

ALPHA = np.linspace(-0.5, 0.5, 20001)  # [rad]


@pytest.mark.parametrize(("p1", "p2", "p3", "p4"), [(6650.0, 1.55, 9.4, 0.12), (3000.0, 1.3, 15.0, -0.5),
                                                     (8000.0, 1.6, 7.0, 0.9)])
def test_simplified_pacejka(p1, p2, p3, p4):
    F = simplified_pacejka(ALPHA, p1, p2, p3, p4)
    np.testing.assert_allclose(F, -F[::-1], atol=1e-9)  # odd
    assert simplified_pacejka(-0.01, p1, p2, p3, p4) > 0  # pushes against its slip angle
    assert np.max(np.abs(F)) == pytest.approx(p1, rel=1e-6)  # peak D = p1 (C > 1: sin reaches 1)
    h = 1e-7
    slope = (simplified_pacejka(h, p1, p2, p3, p4) - simplified_pacejka(-h, p1, p2, p3, p4)) / (2 * h)
    assert slope == pytest.approx(-p1 * p2 * p3, rel=1e-6)  # cornering stiffness


def test_pacejka89_lateral():
    params = load_vehicle("compact_ev")
    a = np.asarray(params.pacejka_a)
    Fz = 4000.0
    F, D = pacejka89_lateral(ALPHA, Fz, a, 1.0)
    fz = Fz / 1000
    D_expected = (a[1] * fz + a[2]) * fz
    assert float(np.max(D)) == pytest.approx(D_expected)
    np.testing.assert_allclose(F, -F[::-1], atol=1e-8)
    assert np.max(np.abs(F)) == pytest.approx(D_expected, rel=1e-5)
    h = 1e-7
    slope = (pacejka89_lateral(h, Fz, a, 1.0)[0] - pacejka89_lateral(-h, Fz, a, 1.0)[0]) / (2 * h)
    BCD_per_deg = a[3] * np.sin(2 * np.arctan(fz / a[4]))
    assert slope == pytest.approx(-BCD_per_deg * 180 / np.pi, rel=1e-6)
    # Road adherence scales the peak; a lifted wheel carries nothing.
    assert np.max(np.abs(pacejka89_lateral(ALPHA, Fz, a, 0.3)[0])) == pytest.approx(0.3 * D_expected,
                                                                                     rel=1e-5)
    F0, D0 = pacejka89_lateral(0.1, 0.0, a, 1.0)
    assert F0 == 0.0 and D0 == 0.0
    F0, _ = pacejka89_lateral(0.1, -500.0, a, 1.0)
    assert F0 == 0.0


def test_pacejka89_longitudinal():
    b = np.asarray(load_vehicle("compact_ev").pacejka_b)
    sigma = np.linspace(-1, 1, 20001)
    Fz = 4000.0
    F, _D = pacejka89_longitudinal(sigma, Fz, b, 1.0)
    fz = Fz / 1000
    np.testing.assert_allclose(F, -F[::-1], atol=1e-8)
    assert np.max(F) == pytest.approx((b[1] * fz + b[2]) * fz, rel=1e-5)
    assert pacejka89_longitudinal(0.05, Fz, b, 1.0)[0] > 0  # traction slip drives
    h = 1e-8
    slope = (pacejka89_longitudinal(h, Fz, b, 1.0)[0] - pacejka89_longitudinal(-h, Fz, b, 1.0)[0]) / (2 * h)
    BCD = (b[3] * fz**2 + b[4] * fz) * np.exp(-b[5] * fz)  # per percent
    assert slope == pytest.approx(BCD * 100, rel=1e-5)


def test_friction_ellipse_scale():
    assert friction_ellipse_scale(100.0, 100.0, 1000.0, 1000.0) == 1.0
    s = friction_ellipse_scale(900.0, 900.0, 1000.0, 1200.0)
    assert (900 * s / 1000) ** 2 + (900 * s / 1200) ** 2 == pytest.approx(1.0)
    assert friction_ellipse_scale(10.0, 10.0, 0.0, 0.0) < 1e-3
