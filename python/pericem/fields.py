"""Field post-processing in NumPy: the non-local deformation gradient (P8) and damage
from a bond list, for snapshots that carry only u and the intact flags."""

from __future__ import annotations

import numpy as np


def deformation_gradient(points: np.ndarray, bonds: np.ndarray, u: np.ndarray) -> np.ndarray:
    """F_I = [sum_J (x_J - x_I) (x) Xi] [sum_J Xi (x) Xi]^-1 over all bonds (n, 2, 2)."""
    i, j = bonds[:, 0], bonds[:, 1]
    xi0 = points[j] - points[i]
    xi = xi0 + u[j] - u[i]
    n = len(points)
    A = np.zeros((n, 2, 2))
    M = np.zeros((n, 2, 2))
    outer_a = xi[:, :, None] * xi0[:, None, :]
    outer_m = xi0[:, :, None] * xi0[:, None, :]
    for idx in (i, j):
        np.add.at(A, idx, outer_a)
        np.add.at(M, idx, outer_m)
    return A @ np.linalg.inv(M)


def damage(n: int, bonds: np.ndarray, mech_bond: np.ndarray, intact: np.ndarray) -> np.ndarray:
    i, j = bonds[:, 0], bonds[:, 1]
    init = np.bincount(i[mech_bond], minlength=n) + np.bincount(j[mech_bond], minlength=n)
    now = np.bincount(i[intact], minlength=n) + np.bincount(j[intact], minlength=n)
    return np.where(init > 0, 1.0 - now / np.maximum(init, 1), 0.0)
