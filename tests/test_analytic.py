"""Independent checks of pericem.analytic.

Each reference is checked against something that does not reuse its own formula: hand
arithmetic, the governing equation evaluated by finite differences, a different numerical
method (ODE integrator, Crank-Nicolson), or an independent number quoted in the spec.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, linalg, special

from pericem import analytic as an

# ---------------------------------------------------------------------------------------
# elastic constants
# ---------------------------------------------------------------------------------------


def test_plane_strain_uniaxial_from_3d_hooke() -> None:
    E, nu = 30.0, 0.25
    # 3D isotropic compliance (normal components only)
    S = (1.0 / E) * np.array([[1, -nu, -nu], [-nu, 1, -nu], [-nu, -nu, 1]], dtype=float)
    # unknowns: eps_xx, eps_yy, sigma_zz with sigma_xx = 1, sigma_yy = 0, eps_zz = 0
    # eps = S @ (1, 0, szz)
    M = np.array([[1, 0, -S[0, 2]], [0, 1, -S[1, 2]], [0, 0, -S[2, 2]]])
    rhs = S[:, 0]
    exx, eyy, szz = np.linalg.solve(M, rhs)
    Ep, nup = an.plane_strain_isotropic_uniaxial(E, nu)
    assert Ep == pytest.approx(1.0 / exx, rel=1e-13)
    assert nup == pytest.approx(-eyy / exx, rel=1e-13)
    assert Ep == pytest.approx(32.0, rel=1e-13)  # 16/15 * 30
    assert nup == pytest.approx(1.0 / 3.0, rel=1e-13)


# ---------------------------------------------------------------------------------------
# A3: beam compliance
# ---------------------------------------------------------------------------------------


def test_timoshenko_large_shear_stiffness_limit() -> None:
    E, nu, l, H = 30.0, 0.25, 64.0, 10.0
    c_inf = an.timoshenko_compliance(E, nu, l, H, kappa=1e12)
    assert c_inf == pytest.approx(l**3 / (4 * (E / (1 - nu**2)) * H**3), rel=1e-9)
    c_inf_E = an.timoshenko_compliance(E, nu, l, H, kappa=1e12, plane_strain=False)
    assert c_inf_E == pytest.approx(an.bending_only_compliance(E, l, H), rel=1e-9)
    assert an.bending_only_compliance(E, l, H) == pytest.approx(64.0**3 / (4 * 30 * 1000), rel=1e-14)


def test_timoshenko_is_bending_plus_shear_term() -> None:
    E, nu, l, H, kappa = 30.0, 0.25, 64.0, 10.0, 5.0 / 6.0
    G = E / (2 * (1 + nu))
    total = an.timoshenko_compliance(E, nu, l, H, kappa=kappa, plane_strain=False)
    shear = total - an.bending_only_compliance(E, l, H)
    assert shear == pytest.approx(l / (4 * kappa * G * H), rel=1e-12)


def test_shear_fraction_at_a3_geometry() -> None:
    E, nu, l, H, kappa = 30.0, 0.25, 64.0, 10.0, 5.0 / 6.0
    total = an.timoshenko_compliance(E, nu, l, H, kappa=kappa)
    bending = an.timoshenko_compliance(E, nu, l, H, kappa=1e15)
    ratio = (total - bending) / bending
    # by hand: shear/bending = (E'/(kappa G)) (H/l)^2;
    # E' = E/(1 - 1/16) = 16E/15, kappa G = (5/6)(E/2.5) = E/3, so E'/(kappa G) = 3.2,
    # (H/l)^2 = 1/6.4^2 = 1/40.96 -> 3.2/40.96 = 0.078125
    assert ratio == pytest.approx(3.2 / 40.96, rel=1e-9)
    assert ratio == pytest.approx(0.08, abs=0.005)  # "about 8 %" (SCENARIOS.md A3)


def test_compliance_vectorised_and_scales_as_one_over_E() -> None:
    E = np.array([10.0, 20.0, 40.0])
    c = an.timoshenko_compliance(E, 0.25, 64.0, 10.0)
    assert c.shape == (3,)
    np.testing.assert_allclose(c * E, c[0] * E[0], rtol=1e-13)


# ---------------------------------------------------------------------------------------
# A4: SENB
# ---------------------------------------------------------------------------------------


def test_senb_factor_hand_value() -> None:
    # x = 0.1, by hand:
    #  3 sqrt(0.1) = 0.9486833; (1 + 0.2) = 1.2; 0.9^1.5 = 0.8538150;
    #  prefactor = 0.9486833 / (2 * 1.2 * 0.8538150) = 0.4629588
    #  bracket: 2.15 - 0.393 + 0.027 = 1.784; x(1-x) = 0.09; 1.99 - 0.16056 = 1.82944
    #  f = 0.4629588 * 1.82944 = 0.846963
    assert an.senb_geometry_factor(0.1) == pytest.approx(0.846963, abs=2e-6)
    # ASTM E399 table value at a/W = 0.5: 2.66
    assert an.senb_geometry_factor(0.5) == pytest.approx(2.66, abs=0.005)
    f = an.senb_geometry_factor(np.array([0.1, 0.5, 1.2]))
    assert np.isnan(f[2]) and f[0] == pytest.approx(0.846963, abs=2e-6)


def test_stress_intensity_3pb() -> None:
    F, a, H, l = 0.002, 1.0, 10.0, 64.0
    K = an.stress_intensity_3pb(F, a, H, l)
    assert K == pytest.approx(0.846963 / math.sqrt(10.0) * 6.4 * 0.002, rel=3e-6)
    # the force that gives K_Ic = 2.8 MPa cm^1/2 = 0.0028 GPa cm^1/2, by hand:
    # 0.0028 sqrt(10) / (0.846963 * 6.4) = 1.633479e-3 GPa cm
    assert an.stress_intensity_3pb(1.633479e-3, a, H, l) == pytest.approx(0.0028, rel=3e-6)
    # the scaling K = f(a/H) F l / H^(3/2) at another size (a/H = 0.1 kept, l/H = 6.4):
    # doubling every length divides K by sqrt(2)
    assert an.stress_intensity_3pb(F, 2 * a, 2 * H, 2 * l) == pytest.approx(K / math.sqrt(2.0), rel=1e-12)


# ---------------------------------------------------------------------------------------
# A6: shrinkage cylinder
# ---------------------------------------------------------------------------------------

R_I, R_O, ALPHA, NU, E_MOD = 1.784, 8.0, -0.002, 0.25, 30.0


def _fd_strains(r: np.ndarray, h: float = 1e-5) -> tuple[np.ndarray, np.ndarray]:
    u = lambda x: an.shrinkage_cylinder_u(x, R_I, R_O, ALPHA, NU)  # noqa: E731
    du = (u(r + h) - u(r - h)) / (2 * h)
    return du, u(r) / r


def _hooke(err: np.ndarray, ett: np.ndarray, a: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    lam = E_MOD * NU / ((1 + NU) * (1 - 2 * NU))
    mu = E_MOD / (2 * (1 + NU))
    s_rr = (lam + 2 * mu) * (err - a) + lam * (ett - a)
    s_tt = lam * (err - a) + (lam + 2 * mu) * (ett - a)
    return s_rr, s_tt


def test_shrinkage_matches_spec_formula() -> None:
    r = np.linspace(0.0, R_O, 401)
    u = an.shrinkage_cylinder_u(r, R_I, R_O, ALPHA, NU)
    core = ALPHA * ((1 - 2 * NU) * R_I**2 + R_O**2) / (2 * (1 - NU) * R_O**2) * r
    with np.errstate(divide="ignore", invalid="ignore"):
        ann = ALPHA * ((1 - 2 * NU) * r**2 + R_O**2) / (2 * (1 - NU) * R_O**2) * R_I**2 / r
    np.testing.assert_allclose(u, np.where(r < R_I, core, ann), rtol=1e-13, atol=1e-16)


def test_shrinkage_satisfies_ode_piecewise() -> None:
    h = 1e-3
    for r in [np.linspace(0.2, R_I - 0.05, 20), np.linspace(R_I + 0.05, R_O - 0.05, 40)]:
        u = lambda x: an.shrinkage_cylinder_u(x, R_I, R_O, ALPHA, NU)  # noqa: E731
        q = lambda x, u=u: ((x + h) * u(x + h) - (x - h) * u(x - h)) / (2 * h) / x  # noqa: E731
        res = (q(r + h) - q(r - h)) / (2 * h)  # d/dr (1/r d(r u)/dr)
        scale = abs(ALPHA) / R_I  # size of the individual terms
        assert np.max(np.abs(res)) < 1e-6 * scale


def test_shrinkage_equilibrium_interface_and_free_surface() -> None:
    eps = 1e-7
    # continuity of u at r_i
    u_minus = an.shrinkage_cylinder_u(R_I - eps, R_I, R_O, ALPHA, NU)
    u_plus = an.shrinkage_cylinder_u(R_I + eps, R_I, R_O, ALPHA, NU)
    # a jump would be O(alpha r_i); a continuous u changes by O(alpha eps) over 2 eps
    assert abs(u_plus - u_minus) < 10 * eps * abs(ALPHA)
    # stresses from u (finite differences) with the eigenstrain in the core
    d = 1e-3
    err_m, ett_m = _fd_strains(np.array([R_I - 2 * d]), h=d)
    err_p, ett_p = _fd_strains(np.array([R_I + 2 * d]), h=d)
    s_m, _ = _hooke(err_m, ett_m, ALPHA)
    s_p, _ = _hooke(err_p, ett_p, 0.0)
    s_scale = E_MOD * abs(ALPHA)
    # sigma_rr is smooth on each side; its jump across 4d must be O(d)
    assert abs(s_p[0] - s_m[0]) < 1e-2 * s_scale
    # one-sided (second-order) derivative at the outer surface
    ro = R_O
    u = lambda x: an.shrinkage_cylinder_u(x, R_I, R_O, ALPHA, NU)  # noqa: E731
    du = (3 * u(ro) - 4 * u(ro - d) + u(ro - 2 * d)) / (2 * d)
    s_o, _ = _hooke(np.array([du]), np.array([u(ro) / ro]), 0.0)
    assert abs(s_o[0]) < 1e-5 * s_scale
    # radial equilibrium sigma_rr' + (sigma_rr - sigma_tt)/r = 0 in the annulus and core
    for r, a in [(np.linspace(R_I + 0.1, R_O - 0.1, 15), 0.0), (np.linspace(0.3, R_I - 0.1, 8), ALPHA)]:

        def srr(x: np.ndarray, a: float = a) -> np.ndarray:
            e1, e2 = _fd_strains(x, h=1e-4)
            return _hooke(e1, e2, a)[0]

        e1, e2 = _fd_strains(r, h=1e-4)
        s_rr, s_tt = _hooke(e1, e2, a)
        ds = (srr(r + d) - srr(r - d)) / (2 * d)
        assert np.max(np.abs(ds + (s_rr - s_tt) / r)) < 1e-5 * s_scale
    # the module's own stress function agrees and satisfies the same conditions
    s_rr_fun, _ = an.shrinkage_cylinder_stress(np.array([R_I - eps, R_I + eps, R_O]), R_I, R_O, ALPHA, E_MOD, NU)
    assert abs(s_rr_fun[0] - s_rr_fun[1]) < 10 * eps * s_scale  # continuous (O(eps) change)
    assert abs(s_rr_fun[2]) < 1e-14 * s_scale


def test_shrinkage_limits() -> None:
    # core filling the whole disk: free, stress-free contraction u = alpha r
    r = np.linspace(0.1, 7.9, 9)
    u = an.shrinkage_cylinder_u(r, R_O * (1 - 1e-12), R_O, ALPHA, NU)
    np.testing.assert_allclose(u, ALPHA * r, rtol=1e-9)
    # shrinking core pulls the annulus inwards, displacement is negative everywhere
    assert np.all(an.shrinkage_cylinder_u(r, R_I, R_O, ALPHA, NU) < 0)


# ---------------------------------------------------------------------------------------
# A7: radial diffusion
# ---------------------------------------------------------------------------------------

D_W, RI, RO = 1.4, 1.0, 11.0


def test_eigenvalues_are_all_roots_in_order() -> None:
    n = 60
    beta = an.radial_diffusion_eigenvalues(RI, RO, n)
    assert beta.shape == (n,) and np.all(np.diff(beta) > 0)
    cross = special.j0(beta * RI) * special.y0(beta * RO) - special.j0(beta * RO) * special.y0(beta * RI)
    assert np.max(np.abs(cross * np.sqrt(beta))) < 1e-11
    # no root missed: count sign changes on a much finer independent grid
    g = np.linspace(1e-6, beta[-1] + 0.5 * (beta[-1] - beta[-2]), 200_001)
    s = special.j0(g * RI) * special.y0(g * RO) - special.j0(g * RO) * special.y0(g * RI)
    assert np.count_nonzero(np.diff(np.sign(s)) != 0) == n
    # asymptotic spacing pi/(R_o - R_i)
    assert beta[-1] - beta[-2] == pytest.approx(math.pi / (RO - RI), rel=1e-3)


def test_radial_boundary_values() -> None:
    t = np.array([0.01, 0.1, 1.0, 10.0, 100.0])
    np.testing.assert_allclose(an.radial_diffusion(RI, t, D_W, RI, RO), 1.0, atol=1e-10)
    np.testing.assert_allclose(an.radial_diffusion(RO, t, D_W, RI, RO), 0.0, atol=1e-10)


def test_radial_small_time_interior_is_dry() -> None:
    r = np.linspace(2.0, 10.5, 30)
    w = an.radial_diffusion(r, 0.01, D_W, RI, RO)
    assert np.max(np.abs(w)) < 1e-6
    # near the wet boundary at small t: semi-infinite erfc times the cylindrical
    # spreading factor sqrt(R_i/r) (leading term of the small-time expansion)
    rr = np.array([1.05, 1.1, 1.2])
    w = an.radial_diffusion(rr, 0.01, D_W, RI, RO)
    lead = np.sqrt(RI / rr) * special.erfc((rr - RI) / (2 * np.sqrt(D_W * 0.01)))
    np.testing.assert_allclose(w, lead, atol=0.01)


def test_radial_pde_residual() -> None:
    dr, dt = 1e-3, 1e-5
    for t in [0.05, 0.3, 2.0, 10.0]:
        r = np.array([1.3, 2.0, 4.0, 7.0, 10.0])
        w = lambda rr, tt: an.radial_diffusion(rr, tt, D_W, RI, RO, n_terms=400)  # noqa: E731
        w_t = (w(r, t + dt) - w(r, t - dt)) / (2 * dt)
        w_r = (w(r + dr, t) - w(r - dr, t)) / (2 * dr)
        w_rr = (w(r + dr, t) - 2 * w(r, t) + w(r - dr, t)) / dr**2
        res = w_t - D_W * (w_rr + w_r / r)
        scale = max(np.max(np.abs(w_t)), 1e-3)
        assert np.max(np.abs(res)) < 1e-3 * scale, (t, res)


def test_radial_steady_state() -> None:
    r = np.linspace(RI, RO, 41)
    w = an.radial_diffusion(r, 300.0, D_W, RI, RO)
    np.testing.assert_allclose(w, np.log(r / RO) / np.log(RI / RO), atol=1e-10)


def test_radial_against_crank_nicolson() -> None:
    """Independent method-of-lines solution (conservative FV in r, Crank-Nicolson)."""
    n = 1001
    r = np.linspace(RI, RO, n)
    h = r[1] - r[0]
    rp, rm = r[1:-1] + h / 2, r[1:-1] - h / 2
    lower = D_W * rm / (r[1:-1] * h**2)
    upper = D_W * rp / (r[1:-1] * h**2)
    diag = -(lower + upper)
    w = np.zeros(n)
    w[0] = 1.0
    dt = 2e-3

    def step(w: np.ndarray, dt: float, theta: float) -> np.ndarray:
        m = n - 2
        ab = np.zeros((3, m))
        ab[0, 1:] = -theta * dt * upper[:-1]
        ab[1, :] = 1 - theta * dt * diag
        ab[2, :-1] = -theta * dt * lower[1:]
        Lw = diag * w[1:-1] + lower * w[:-2] + upper * w[2:]
        rhs = w[1:-1] + (1 - theta) * dt * Lw
        rhs[0] += theta * dt * lower[0] * 1.0  # boundary w = 1 at R_i (w = 0 at R_o)
        out = w.copy()
        out[1:-1] = linalg.solve_banded((1, 1), ab, rhs)
        return out

    t = 0.0
    # Rannacher start: implicit Euler substeps damp the initial discontinuity
    for _ in range(8):
        w = step(w, dt / 4, 1.0)
        t += dt / 4
    checks = {0.5: None, 2.0: None}
    while t < 2.0 - 1e-12:
        w = step(w, dt, 0.5)
        t += dt
        for tc in checks:
            if checks[tc] is None and abs(t - tc) < dt / 2:
                checks[tc] = (t, w.copy())
    for tc, (tt, wn) in checks.items():
        exact = an.radial_diffusion(r, tt, D_W, RI, RO)
        assert np.max(np.abs(exact - wn)) < 2e-4, tc


def test_radial_broadcasting_and_t0() -> None:
    r = np.linspace(RI, RO, 5)
    t = np.array([[0.0], [1.0]])
    w = an.radial_diffusion(r, t, D_W, RI, RO)
    assert w.shape == (2, 5)
    np.testing.assert_array_equal(w[0], [1.0, 0, 0, 0, 0])


# ---------------------------------------------------------------------------------------
# A8: erfc front
# ---------------------------------------------------------------------------------------


def test_erfc_front_spec_numbers() -> None:
    x = an.erfc_front(1.4, np.array([10.0, 100.0]))
    assert x[0] == pytest.approx(3.6, abs=0.05)  # SCENARIOS.md A8: about 3.6 cm at 10 yr
    assert x[1] == pytest.approx(11.3, abs=0.05)  # and 11.3 cm at 100 yr
    assert an.erfc_front(1.0, 1.0) == pytest.approx(0.954, abs=5e-4)


def test_erfc_front_is_level_set_of_profile() -> None:
    for level in [0.1, 0.5, 0.9]:
        x = an.erfc_front(1.4, 37.0, level=level)
        assert an.semi_infinite_profile(x, 37.0, 1.4) == pytest.approx(level, rel=1e-12)
    # profile solves w_t = D w_xx
    D, x, t, d = 1.4, np.array([0.5, 2.0, 5.0]), 3.0, 1e-4
    w = lambda xx, tt: an.semi_infinite_profile(xx, tt, D)  # noqa: E731
    res = (w(x, t + d) - w(x, t - d)) / (2 * d) - D * (w(x + d, t) - 2 * w(x, t) + w(x - d, t)) / d**2
    assert np.max(np.abs(res)) < 1e-5
    assert an.semi_infinite_profile(0.0, 5.0, D) == 1.0


# ---------------------------------------------------------------------------------------
# reaction at a wet point
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("K1,dK,c0", [(22.0, 31.0, 1.0), (22.0, 31.0, 0.6), (18.0, 0.0, 1.0), (0.5, 33.0, 0.9)])
def test_reaction_decay_vs_solve_ivp(K1: float, dK: float, c0: float) -> None:
    t_end = 0.5
    sol = integrate.solve_ivp(
        lambda t, c: -(K1 + dK * (1 - c)) * c,
        (0.0, t_end),
        [c0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-15,
        dense_output=True,
    )
    t = np.linspace(0.0, t_end, 51)
    np.testing.assert_allclose(an.reaction_decay(t, K1, dK, c0), sol.sol(t)[0], rtol=1e-8, atol=1e-14)


def test_reaction_decay_limits() -> None:
    t = np.array([0.0, 0.01, 0.1, 1.0, 100.0])
    np.testing.assert_allclose(an.reaction_decay(t, 22.0, 0.0), np.exp(-22.0 * t), rtol=1e-13)
    c = an.reaction_decay(t, 22.0, 31.0)
    assert c[0] == 1.0 and np.all(np.diff(c) < 0) and np.all(np.isfinite(c)) and c[-1] >= 0
    # K1 + dK = 0 limit (a -> 0): c' = dK c^2 with dK = -K1 -> c = c0 / (1 - dK c0 t)
    np.testing.assert_allclose(an.reaction_decay(0.3, 1.0, -1.0, 0.5), 0.5 / (1 + 0.5 * 0.3), rtol=1e-13)
