"""Closed-form reference solutions for the pericem verification scenarios.

Every function here is independent of the peridynamic engine: it encodes the continuum
(or ODE) answer that a scenario of ``SCENARIOS.md`` is judged against. Units are whatever
the caller uses consistently; inside pericem that is cm, yr, GPa (force per unit
out-of-plane thickness in GPa*cm).

All functions accept numpy arrays and broadcast their arguments where that makes sense.

Summary of the derivations (details in each docstring):

* Three-point bending (A3): Timoshenko beam, centre load F on a simply supported span l,
  per unit thickness: U = F l^3 / (4 E' H^3) + F l / (4 kappa G H).
* SENB stress intensity (A4): the ASTM E399 / Srawley (S/W = 4) fit
  K_I = f(a/H) F l / H^(3/2).
* Shrinkage cylinder (A6): Lame solution in plane strain with an in-plane eigenstrain
  in the core. The derivation here reproduces the formula in ``SCENARIOS.md`` exactly.
* Radial transient diffusion (A7): steady log profile plus a Fourier-Bessel series of
  cylinder functions Z0(beta r) = J0(beta r) Y0(beta R_o) - J0(beta R_o) Y0(beta r), with
  closed-form coefficients (derived with Green's identity, see ``radial_diffusion``).
* Semi-infinite Dirichlet diffusion (A8): erfc profile and its level-set position.
* Reaction at a permanently wet point: exact Bernoulli solution of
  dc/dt = -(K1 + dK (1 - c)) c.
"""

from __future__ import annotations

import math
from typing import Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import optimize, special

__all__ = [
    "plane_strain_isotropic_uniaxial",
    "timoshenko_compliance",
    "bending_only_compliance",
    "senb_geometry_factor",
    "stress_intensity_3pb",
    "shrinkage_cylinder_u",
    "shrinkage_cylinder_stress",
    "radial_diffusion",
    "radial_diffusion_eigenvalues",
    "erfc_front",
    "semi_infinite_profile",
    "reaction_decay",
]


# ---------------------------------------------------------------------------------------
# Elastic constants
# ---------------------------------------------------------------------------------------


def plane_strain_isotropic_uniaxial(E: ArrayLike, nu: ArrayLike) -> Tuple[NDArray, NDArray]:
    """In-plane uniaxial modulus and Poisson ratio of an isotropic body in plane strain.

    With eps_zz = 0, sigma_zz = nu (sigma_xx + sigma_yy). Under in-plane uniaxial stress
    sigma_xx (sigma_yy = 0): eps_xx = (1 - nu^2)/E sigma_xx and
    eps_yy = -nu (1 + nu)/E sigma_xx, hence

        E'  = E / (1 - nu^2),     nu' = nu / (1 - nu).

    For nu = 1/4: E' = 16 E / 15 and nu' = 1/3.

    Returns
    -------
    (E_prime, nu_prime) as numpy arrays (0-d for scalar input).
    """
    E = np.asarray(E, dtype=float)
    nu = np.asarray(nu, dtype=float)
    return E / (1.0 - nu**2), nu / (1.0 - nu)


# ---------------------------------------------------------------------------------------
# A3: three-point bending compliance
# ---------------------------------------------------------------------------------------


def timoshenko_compliance(
    E: ArrayLike,
    nu: ArrayLike,
    span: ArrayLike,
    height: ArrayLike,
    kappa: float = 5.0 / 6.0,
    plane_strain: bool = True,
) -> NDArray:
    """Centre-deflection compliance U/F of a simply supported beam under a centre load.

    Per unit out-of-plane thickness (force F in GPa*cm, U in cm, so U/F in 1/GPa).

    Derivation: Timoshenko beam of span l, depth H, unit width, so I = H^3/12 and shear
    area A_s = kappa H. Bending: U_b = F l^3 / (48 E' I) = F l^3 / (4 E' H^3). Shear: the
    shear force is F/2 on each half-span, the shear strain F/(2 kappa G H), so the
    shear deflection at mid-span is U_s = (F/2)(l/2)/(kappa G H) = F l / (4 kappa G H).

        U/F = l^3 / (4 E' H^3) + l / (4 kappa G H).

    Decisions: ``plane_strain=True`` uses E' = E/(1 - nu^2) for the bending term (a 2D
    plane-strain beam), ``False`` uses E' = E. The shear modulus is G = E/(2(1 + nu)) in
    both cases (the in-plane shear modulus is unchanged by plane strain). The shear term
    relative to the bending term is (E'/(kappa G)) (H/l)^2, i.e. about 7.8 % at
    l/H = 6.4, nu = 1/4, kappa = 5/6.
    """
    E = np.asarray(E, dtype=float)
    nu = np.asarray(nu, dtype=float)
    span = np.asarray(span, dtype=float)
    height = np.asarray(height, dtype=float)
    E_bend = E / (1.0 - nu**2) if plane_strain else E
    G = E / (2.0 * (1.0 + nu))
    bending = span**3 / (4.0 * E_bend * height**3)
    shear = span / (4.0 * kappa * G * height)
    return bending + shear


def bending_only_compliance(E: ArrayLike, span: ArrayLike, height: ArrayLike) -> NDArray:
    """Euler-Bernoulli centre-deflection compliance U/F = l^3 / (4 E H^3), unit thickness.

    This is the choice of the published calibration (bending term only, with E rather
    than the plane-strain E'). Fitting C_k to it instead of ``timoshenko_compliance``
    changes the fitted stiffness. The PD compliance scales as 1/C_k, so C_k is inversely
    proportional to the target compliance. Dropping the shear term (same modulus) lowers
    the target by the shear fraction, 1/(1 + 0.078) at l/H = 6.4, nu = 1/4, raising C_k by
    7.8 %; using E instead of E' = E/(1 - nu^2) raises the target by 1/(1 - nu^2) = 16/15,
    lowering C_k by 6.25 %. Net, at A3's geometry the published choice gives
    C_k(bending, E) / C_k(Timoshenko, E') = 1.078 * 0.9375 = 1.011.
    """
    E = np.asarray(E, dtype=float)
    span = np.asarray(span, dtype=float)
    height = np.asarray(height, dtype=float)
    return span**3 / (4.0 * E * height**3)


# ---------------------------------------------------------------------------------------
# A4: single-edge notched beam
# ---------------------------------------------------------------------------------------


def senb_geometry_factor(x: ArrayLike) -> NDArray:
    """Geometry factor f(a/H) of a single-edge notched beam in three-point bending.

        f(x) = 3 sqrt(x) / (2 (1 + 2x) (1 - x)^(3/2))
               * (1.99 - x (1 - x) (2.15 - 3.93 x + 2.7 x^2))

    (Srawley's fit, as in ASTM E399 for span/depth = 4; SCENARIOS.md A4 uses it for the
    l/H = 6.4 beam, which is the published choice.) f(0.5) = 2.66 is the tabulated ASTM
    value. Valid for 0 <= x < 1; NaN is returned outside [0, 1).
    """
    x = np.asarray(x, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        f = (
            3.0
            * np.sqrt(x)
            / (2.0 * (1.0 + 2.0 * x) * (1.0 - x) ** 1.5)
            * (1.99 - x * (1.0 - x) * (2.15 - 3.93 * x + 2.7 * x**2))
        )
    return np.where((x >= 0.0) & (x < 1.0), f, np.nan)


def stress_intensity_3pb(F: ArrayLike, a: ArrayLike, H: ArrayLike, span: ArrayLike) -> NDArray:
    """Mode-I stress intensity of the notched beam: K_I = f(a/H)/sqrt(H) * (l/H) * F.

    F is the force per unit thickness (GPa*cm) so K_I is in GPa*cm^(1/2) when lengths are
    in cm. This is the usual K = F S f(a/W) / (B W^(3/2)) with B = 1.
    """
    F = np.asarray(F, dtype=float)
    a = np.asarray(a, dtype=float)
    H = np.asarray(H, dtype=float)
    span = np.asarray(span, dtype=float)
    return senb_geometry_factor(a / H) / np.sqrt(H) * (span / H) * F


# ---------------------------------------------------------------------------------------
# A6: shrinkage cylinder
# ---------------------------------------------------------------------------------------


def _shrinkage_constants(r_i: float, r_o: float, alpha: float, nu: float) -> Tuple[float, float, float]:
    """Return (A, C, D): u = A r in the core, u = C r + D / r in the annulus."""
    D = alpha * r_i**2 / (2.0 * (1.0 - nu))
    C = alpha * (1.0 - 2.0 * nu) * r_i**2 / (2.0 * (1.0 - nu) * r_o**2)
    A = C + D / r_i**2
    return A, C, D


def shrinkage_cylinder_u(r: ArrayLike, r_i: float, r_o: float, alpha: float, nu: float = 0.25) -> NDArray:
    """Radial displacement of a free disk (plane strain) whose core r < r_i has eigenstrain.

    Problem: plane strain (eps_zz = 0), isotropic and homogeneous elastic constants,
    eigenstrain eps* = alpha (e_r e_r + e_t e_t) (in-plane only, eps*_zz = 0, as a 2D
    model's reference-length change) in the core r < r_i, none in the annulus; u and
    sigma_rr continuous at r_i; sigma_rr(r_o) = 0; u regular at r = 0.

    Derivation (Lame). Hooke with eps_zz = 0 and Lame constants lambda, mu:
        sigma_rr = (lambda + 2mu)(u' - a) + lambda (u/r - a),
        sigma_tt = lambda (u' - a) + (lambda + 2mu)(u/r - a),   a = alpha in the core, 0 out.
    Equilibrium sigma_rr' + (sigma_rr - sigma_tt)/r = 0 with piecewise-constant a gives
    d/dr (1/r d(r u)/dr) = 0 in each region, so u = A r (core) and u = C r + D/r
    (annulus). Then
        core:    sigma_rr = 2 (lambda + mu)(A - alpha)
        annulus: sigma_rr = 2 (lambda + mu) C - 2 mu D / r^2
    and the three conditions
        A r_i = C r_i + D / r_i,
        (lambda + mu)(A - alpha) = (lambda + mu) C - mu D / r_i^2,
        (lambda + mu) C = mu D / r_o^2
    give D = (lambda + mu)/(lambda + 2mu) alpha r_i^2 and C = mu/(lambda + 2mu) alpha r_i^2 / r_o^2.
    In plane strain (lambda + mu)/(lambda + 2mu) = 1/(2(1 - nu)) and
    mu/(lambda + 2mu) = (1 - 2nu)/(2(1 - nu)), so

        u = alpha ((1 - 2nu) r_i^2 + r_o^2) / (2 (1 - nu) r_o^2) * r           r <= r_i
        u = alpha ((1 - 2nu) r^2   + r_o^2) / (2 (1 - nu) r_o^2) * r_i^2 / r   r_i <= r <= r_o

    which is exactly the formula of SCENARIOS.md A6 (confirmed). The result depends only
    on nu, not on E (a homogeneous eigenstrain problem). Note: a 3D isotropic eigenstrain
    (eps*_zz = alpha too) would give (1 + nu) times larger displacements; the 2D model's
    shrinkage is a change of in-plane rest length only, hence the in-plane choice.
    A 2D (plane-stress type) medium with nu_2D = nu/(1 - nu) = 1/3 gives the same answer.

    Parameters
    ----------
    r : radii (>= 0); may be any shape.
    r_i, r_o : core and outer radii, 0 < r_i < r_o.
    alpha : eigenstrain in the core (negative = shrinkage).
    nu : Poisson ratio (3D, plane strain), 1/4 for the bond-based model.
    """
    r = np.asarray(r, dtype=float)
    if not (0.0 < r_i < r_o):
        raise ValueError("need 0 < r_i < r_o")
    A, C, D = _shrinkage_constants(r_i, r_o, alpha, nu)
    with np.errstate(divide="ignore", invalid="ignore"):
        outer = C * r + D / r
    return np.where(r <= r_i, A * r, outer)


def shrinkage_cylinder_stress(
    r: ArrayLike, r_i: float, r_o: float, alpha: float, E: float, nu: float = 0.25
) -> Tuple[NDArray, NDArray]:
    """(sigma_rr, sigma_tt) of the shrinkage-cylinder solution (same problem as
    ``shrinkage_cylinder_u``), from the plane-strain Hooke law with the eigenstrain.

    In the core the stress is uniform and equibiaxial; in the annulus
    sigma_rr = 2(lambda + mu) C - 2 mu D / r^2, sigma_tt = 2(lambda + mu) C + 2 mu D / r^2.
    """
    r = np.asarray(r, dtype=float)
    lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    mu = E / (2.0 * (1.0 + nu))
    A, C, D = _shrinkage_constants(r_i, r_o, alpha, nu)
    core = 2.0 * (lam + mu) * (A - alpha)
    with np.errstate(divide="ignore", invalid="ignore"):
        s_rr = np.where(r <= r_i, core, 2.0 * (lam + mu) * C - 2.0 * mu * D / r**2)
        s_tt = np.where(r <= r_i, core, 2.0 * (lam + mu) * C + 2.0 * mu * D / r**2)
    return s_rr, s_tt


# ---------------------------------------------------------------------------------------
# A7: radial transient diffusion in an annulus
# ---------------------------------------------------------------------------------------


def _cross(beta: NDArray, R_i: float, R_o: float) -> NDArray:
    """J0(b R_i) Y0(b R_o) - J0(b R_o) Y0(b R_i)."""
    return special.j0(beta * R_i) * special.y0(beta * R_o) - special.j0(beta * R_o) * special.y0(beta * R_i)


def radial_diffusion_eigenvalues(R_i: float, R_o: float, n: int) -> NDArray:
    """First ``n`` positive roots beta of J0(b R_i) Y0(b R_o) - J0(b R_o) Y0(b R_i) = 0.

    Method: the roots are asymptotically spaced by pi/(R_o - R_i) (McMahon) and simple;
    the function is scaled by sqrt(b) (so its amplitude stays O(1)), sampled on a grid of
    step pi/(R_o - R_i)/40 starting near 0 (the function tends to (2/pi) ln(R_o/R_i) > 0
    as b -> 0, so there is no root at 0), sign changes are bracketed and each root is
    polished with brentq (xtol 1e-14). The grid is extended until n roots are found.
    """
    if not (0.0 < R_i < R_o):
        raise ValueError("need 0 < R_i < R_o")
    if n <= 0:
        return np.zeros(0)
    spacing = math.pi / (R_o - R_i)
    step = spacing / 40.0

    def g(b: NDArray | float) -> NDArray:
        b = np.asarray(b, dtype=float)
        return np.sqrt(b) * _cross(b, R_i, R_o)

    roots: list[float] = []
    lo = step * 1e-3
    chunk = max(n + 5, 16) * 40  # grid points per extension
    while len(roots) < n:
        grid = lo + step * np.arange(chunk + 1)
        vals = g(grid)
        # an exact zero on a node (measure-zero) must not hide a root from the sign test;
        # brentq accepts a bracket end where g == 0 and returns it
        vals[vals == 0.0] = np.finfo(float).tiny
        idx = np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0]
        for k in idx:
            roots.append(optimize.brentq(lambda b: float(g(b)), grid[k], grid[k + 1], xtol=1e-14))
            if len(roots) == n:
                break
        lo = grid[-1]
    return np.asarray(roots[:n])


def radial_diffusion(
    r: ArrayLike,
    t: ArrayLike,
    D: float,
    R_i: float,
    R_o: float,
    n_terms: int | None = None,
    tol: float = 1e-12,
) -> NDArray:
    """Exact w(r, t) of w_t = D (w_rr + w_r / r) on R_i < r < R_o,
    w(R_i) = 1, w(R_o) = 0, w(r, 0) = 0.

    Derivation. w = w_inf + v with the steady profile w_inf(r) = ln(r/R_o) / ln(R_i/R_o)
    (harmonic, meets both boundary values). v has homogeneous Dirichlet data and
    v(r, 0) = -w_inf(r). Separation: v = sum_n a_n Z(beta_n r) exp(-D beta_n^2 t) with
    the cylinder function Z(beta r) = J0(beta r) Y0(beta R_o) - J0(beta R_o) Y0(beta r),
    which vanishes at R_o and, for the roots beta_n of the cross product
    J0(b R_i) Y0(b R_o) - J0(b R_o) Y0(b R_i) = 0, at R_i. The Z_n are orthogonal with
    weight r (Sturm-Liouville), so a_n = -<w_inf, Z_n> / <Z_n, Z_n>, <f, g> = int r f g dr.

    Closed forms. Let Z1(beta r) = J1(beta r) Y0(beta R_o) - J0(beta R_o) Y1(beta r), so
    dZ/dr = -beta Z1.
    * Norm: int r Z0^2 dr = (r^2/2)(Z0^2 + Z1^2), and Z0 = 0 at both ends:
      <Z_n, Z_n> = (R_o^2 Z1(beta R_o)^2 - R_i^2 Z1(beta R_i)^2) / 2.
    * Projection: since (r Z')' = -beta^2 r Z and (r w_inf')' = 0, Green's identity gives
      int r w_inf Z dr = -(1/beta^2) [r (w_inf Z' - w_inf' Z)]_{R_i}^{R_o}
                       = R_i Z'(R_i) / beta^2 = -R_i Z1(beta R_i) / beta.
    Hence a_n = R_i Z1(beta_n R_i) / (beta_n <Z_n, Z_n>).

    Number of terms. The series converges exponentially for t > 0. With
    ``n_terms=None`` it is truncated where exp(-D beta^2 t_min) < tol for the smallest
    positive t requested (beta_n ~ n pi/(R_o - R_i)), plus a margin; at t = 0.01 yr,
    D = 1.4, R_i = 1, R_o = 11 this is ~150 terms. At t <= 0 the initial state is returned
    (0 in the interior, 1 at r <= R_i), since the series does not converge there.

    Parameters
    ----------
    r, t : broadcastable arrays (R_i <= r <= R_o, t in the units of 1/D per length^2).
    D : diffusivity.
    R_i, R_o : inner (wet, w = 1) and outer (w = 0) radii.
    n_terms : number of series terms, or None for automatic.
    tol : truncation tolerance used with ``n_terms=None``.

    Returns
    -------
    w with the broadcast shape of r and t.
    """
    r_b, t_b = np.broadcast_arrays(np.asarray(r, dtype=float), np.asarray(t, dtype=float))
    shape = r_b.shape
    rr = r_b.ravel()
    tt = t_b.ravel()
    w_inf = np.log(rr / R_o) / math.log(R_i / R_o)
    out = np.where(rr <= R_i, 1.0, 0.0)  # initial state, used for t <= 0
    pos = tt > 0.0
    if not np.any(pos):
        return out.reshape(shape)
    if n_terms is None:
        t_min = float(np.min(tt[pos]))
        beta_max = math.sqrt(-math.log(tol) / (D * t_min))
        n_terms = int(math.ceil(beta_max * (R_o - R_i) / math.pi)) + 10
        n_terms = min(n_terms, 20000)
    beta = radial_diffusion_eigenvalues(R_i, R_o, n_terms)
    y0o = special.y0(beta * R_o)
    j0o = special.j0(beta * R_o)
    z1_i = special.j1(beta * R_i) * y0o - j0o * special.y1(beta * R_i)
    z1_o = special.j1(beta * R_o) * y0o - j0o * special.y1(beta * R_o)
    norm = 0.5 * (R_o**2 * z1_o**2 - R_i**2 * z1_i**2)
    a = R_i * z1_i / (beta * norm)

    rp = rr[pos]
    tp = tt[pos]
    res = np.empty(rp.size)
    # chunk to bound memory (n_terms x chunk)
    chunk = max(1, 2_000_000 // max(n_terms, 1))
    for s in range(0, rp.size, chunk):
        rc = rp[s : s + chunk]
        tc = tp[s : s + chunk]
        br = np.outer(beta, rc)
        Z = special.j0(br) * y0o[:, None] - j0o[:, None] * special.y0(br)
        decay = np.exp(-D * np.outer(beta**2, tc))
        res[s : s + chunk] = np.einsum("n,nm,nm->m", a, Z, decay)
    out[pos] = w_inf[pos] + res
    return out.reshape(shape)


# ---------------------------------------------------------------------------------------
# A8: semi-infinite diffusion front
# ---------------------------------------------------------------------------------------


def erfc_front(D: ArrayLike, t: ArrayLike, level: float = 0.5) -> NDArray:
    """Position of the level set w = ``level`` of semi-infinite Dirichlet diffusion.

    w = erfc(x / (2 sqrt(D t))) (w = 1 held at x = 0, w = 0 initially), so
    x_level = 2 erfcinv(level) sqrt(D t); for level = 1/2, 2 erfcinv(1/2) = 0.9539.
    """
    D = np.asarray(D, dtype=float)
    t = np.asarray(t, dtype=float)
    return 2.0 * special.erfcinv(level) * np.sqrt(D * t)


def semi_infinite_profile(x: ArrayLike, t: ArrayLike, D: ArrayLike) -> NDArray:
    """w(x, t) = erfc(x / (2 sqrt(D t))) for w(0, t) = 1, w(x, 0) = 0, x >= 0.

    At t <= 0 the initial state is returned (1 at x <= 0, 0 elsewhere).
    """
    x = np.asarray(x, dtype=float)
    t = np.asarray(t, dtype=float)
    D = np.asarray(D, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = special.erfc(x / (2.0 * np.sqrt(D * t)))
    return np.where(t > 0.0, w, np.where(x <= 0.0, 1.0, 0.0))


# ---------------------------------------------------------------------------------------
# Reaction at a permanently wet point
# ---------------------------------------------------------------------------------------


def reaction_decay(t: ArrayLike, K1: ArrayLike, dK: ArrayLike, c0: ArrayLike = 1.0) -> NDArray:
    """Exact solution of dc/dt = -(K1 + dK (1 - c)) c, c(0) = c0 (reaction always on).

    This is (P11) with H = 1 and the linear rate K(c) = K1 + dK (1 - c). Writing
    a = K1 + dK, b = dK, the ODE is the Bernoulli equation c' = -a c + b c^2. With y = 1/c,
    y' = a y - b, so y = y0 e^(a t) - b (e^(a t) - 1)/a, i.e.

        c(t) = c0 e^(-a t) / (1 - b c0 phi(a, t)),   phi(a, t) = (1 - e^(-a t)) / a

    (phi -> t as a -> 0). This form never overflows for large t and reduces to
    c0 exp(-K1 t) when dK = 0. For dK > 0 the decay starts at rate K1 + dK (1 - c0) and
    accelerates to K1 + dK as c -> 0. Valid for t >= 0 as long as the denominator stays
    positive (always true for K1 >= 0, dK >= 0, 0 <= c0 <= 1).
    """
    t = np.asarray(t, dtype=float)
    K1 = np.asarray(K1, dtype=float)
    dK = np.asarray(dK, dtype=float)
    c0 = np.asarray(c0, dtype=float)
    a = K1 + dK
    at = a * t
    # phi = -expm1(-a t)/a, with the a -> 0 limit t
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = np.where(a != 0.0, -np.expm1(-at) / np.where(a != 0.0, a, 1.0), t)
    return c0 * np.exp(-at) / (1.0 - dK * c0 * phi)
