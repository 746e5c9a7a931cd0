"""Closed-form Ishigami references shared by the studies tests.

Ishigami, f = sin x1 + a sin^2 x2 + b x3^4 sin x1 with x_i ~ U(-pi, pi).  With
E[sin^2] = 1/2, E[sin^4] = 3/8, E[x^4] = pi^4/5, E[x^8] = pi^8/9:
    V1  = Var E[f|x1] = Var((1 + b pi^4/5) sin x1) = (1 + b pi^4/5)^2 / 2
    V2  = Var(a sin^2 x2) = a^2 (3/8 - 1/4) = a^2/8
    V3  = 0                                      (E[f|x3] does not depend on x3)
    V13 = Var(b (x3^4 - pi^4/5) sin x1) = b^2 (pi^8/9 - pi^8/25) / 2 = 8 b^2 pi^8 / 225
    V12 = V23 = 0,  V = V1 + V2 + V13
so S1 = (V1, V2, 0)/V, ST = (V1 + V13, V2, V13)/V, S13 = V13/V.  The formulas are
cross-checked by tensor Gauss-Legendre quadrature in test_studies_sobol_analysis.py.
"""

from __future__ import annotations

import math

import numpy as np

A, B = 7.0, 0.1


def ishigami_reference(a=A, b=B):
    v1 = 0.5 * (1 + b * math.pi**4 / 5) ** 2
    v2 = a * a / 8
    v13 = 8 * b * b * math.pi**8 / 225
    v = v1 + v2 + v13
    s2 = np.zeros((3, 3))
    s2[0, 2] = v13 / v
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v, s2, v


def f_ishigami(x, a=A, b=B):
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])
