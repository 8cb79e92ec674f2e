"""The Kalman filter's steady-state gain, numpy only: the lowest of the observer modules.

:func:`kalman_unit_gains` is shared by :class:`~agents.observers.linear.KalmanObserver` (its
gain ``L = (2 w, 2 w^2, w^3)``) and :func:`agents.observers.analysis.transfer_function` (its
error polynomial). It lives here, below both, so that the tuning rule's
:func:`~agents.observers.analysis.bandwidth_omega` can be imported by ``linear`` without a
circle. It stays importable from :mod:`agents.observers.linear`, where it was documented.
"""

from __future__ import annotations

import numpy as np


def kalman_unit_gains() -> np.ndarray:
    """Steady-state Kalman-Bucy gain of the triple integrator at unit noise ratio ``q/r = 1``.

    Model: ``x = [q, qd, Psi]``, ``x' = A x + [0, v, 0] + [0, 0, 1] w_psi`` (``Psi`` a random
    walk of intensity ``q``), ``y = x1 + n`` (intensity ``r``). The filter Riccati equation
    ``A P + P A^T - P C^T C P / r + G q G^T = 0`` is solved through the stable invariant
    subspace of its Hamiltonian (numpy only). The gain ``L = P C^T / r``.

    Returns:
        ``L`` at ``q/r = 1``: ``(2, 2, 1)`` (third-order Butterworth, poles on the unit circle).
    """
    a = np.diag([1.0, 1.0], 1)
    c = np.array([[1.0, 0.0, 0.0]])
    g = np.array([[0.0], [0.0], [1.0]])
    # Dual control ARE: F^T X + X F - X B B^T X + Q = 0 with F = A^T, B = C^T, Q = G G^T.
    f = a.T
    ham = np.block([[f, -c.T @ c], [-(g @ g.T), -f.T]])
    vals, vecs = np.linalg.eig(ham)
    stable = vecs[:, vals.real < 0]
    p = np.real(stable[3:] @ np.linalg.inv(stable[:3]))
    return (p @ c.T).ravel()
