"""The mapping-error bound of thesis 3.2.1 along a trajectory (offline, numpy).

With uncorrelated errors and the line kept under the bar centre (h = 0, 3.13):

    Δq_r,i = [ΔT Σ|cos θ_k| + Δθ Σ|T_k sin θ_k|,  ΔT Σ|sin θ_k| + Δθ Σ|T_k cos θ_k|,  Δθ]   (3.20)
    ξ_r,i  = |Δq_r,i|                                                                  (3.21)
    ξ_l,i  = ξ_r,i + |l Δθ + Δh|                                                       (3.24)

``ΔT`` is the uncertainty of one translation increment T_k as the increments are
given (per control step, or per map sample when the map's samples are used), ``Δθ``
the orientation uncertainty, ``Δh`` that of the line position, all ≥ 0.
"""

from __future__ import annotations

import numpy as np


def robot_bound(theta: np.ndarray, T: np.ndarray, dT: float, dtheta: float) -> np.ndarray:
    """ξ_r of eq. 3.21 after each increment (eqs. 3.19–3.20)."""
    theta, T = np.asarray(theta, float), np.asarray(T, float)
    ex = dT * np.cumsum(np.abs(np.cos(theta))) + dtheta * np.cumsum(np.abs(T * np.sin(theta)))
    ey = dT * np.cumsum(np.abs(np.sin(theta))) + dtheta * np.cumsum(np.abs(T * np.cos(theta)))
    return np.sqrt(ex * ex + ey * ey + dtheta * dtheta)


def line_bound(theta: np.ndarray, T: np.ndarray, offset_m: float, dT: float, dtheta: float, dh: float) -> np.ndarray:
    """ξ_l of eq. 3.24 at each line point: ``ξ_r + |l Δθ + Δh|``."""
    return robot_bound(theta, T, dT, dtheta) + abs(offset_m * dtheta + dh)


def map_bound(dump, dT: float, dtheta: float, dh: float) -> np.ndarray:
    """ξ_l (m) at each sample of a ``MapDump``; T_k are the map's s_r increments."""
    T = np.diff(np.asarray(dump.robot_s, float), prepend=0.0)
    return line_bound(dump.robot_theta, T, dump.offset_m, dT, dtheta, dh)
