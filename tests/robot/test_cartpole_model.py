"""The cart-pole URDF gives exactly eq 4 of the study (D, C, G, B), and f is consistent."""

from __future__ import annotations

import numpy as np

MC, MP, L, G0 = 1.0, 1.0, 0.5, 9.81


def test_cartpole_matches_eq4(cartpole):
    rng = np.random.default_rng(0)
    for _ in range(100):
        x, th = rng.uniform(-2, 2), rng.uniform(-np.pi, 2 * np.pi)
        dx, dth = rng.uniform(-3, 3, 2)
        q, dq = np.array([x, th]), np.array([dx, dth])
        D = np.array([[MC + MP, MP * L * np.cos(th)], [MP * L * np.cos(th), MP * L**2]])
        C = np.array([[0.0, -MP * L * dth * np.sin(th)], [0.0, 0.0]])
        G = np.array([0.0, MP * G0 * L * np.sin(th)])
        np.testing.assert_allclose(np.array(cartpole.D(q)), D, atol=1e-12)
        np.testing.assert_allclose(np.array(cartpole.C(q, dq)), C, atol=1e-12)
        np.testing.assert_allclose(np.array(cartpole.G(q)).ravel(), G, atol=1e-12)
        u = rng.uniform(-10, 10)
        ddq = np.linalg.solve(D, cartpole.B.ravel() * u - C @ dq - G)
        dxdt = np.array(cartpole.f(np.concatenate([q, dq]), [u])).ravel()
        np.testing.assert_allclose(dxdt, np.concatenate([dq, ddq]), rtol=1e-10, atol=1e-10)


def test_upright_is_an_equilibrium(cartpole):
    dxdt = np.array(cartpole.f([0.3, np.pi, 0.0, 0.0], [0.0])).ravel()
    np.testing.assert_allclose(dxdt, 0.0, atol=1e-12)
    np.testing.assert_allclose(cartpole.B.ravel(), [1.0, 0.0])
