//! Peridynamic water transport, (P9)-(P10) of MODEL.md section 6, explicit in time.
//!
//! ```text
//! dw_I/dt = (dV / V_h) * sum_J kappa_b (w_J - w_I) / |xi_IJ|        (P9)
//! kappa_b = C_d * D(c_b) / h,   c_b = (c_I + c_J) / 2                (P10)
//! ```
//!
//! Every bond of the body conducts, intact or broken (bonds cut by a slit do not exist).
//! `|xi|` is the current bond length `|Xi0 + u_J - u_I|` ([`Transport::set_lengths`]);
//! until it is set, the reference length is used.
//!
//! Boundary conditions. The body's surface is impermeable: there is no flux to points
//! outside the body (the natural condition of the bond sum). Points in the *held* set
//! keep a prescribed value (a Dirichlet condition): `w = 1` for water sources and for the
//! points exposed later by fracture ([`Transport::hold`]), any value by
//! [`Transport::hold_value`] (A7 holds `w = 0` on its outer layer). A held point stays
//! held.
//!
//! Time stepping: forward Euler on the bond graph Laplacian, as one loop over the bonds
//! into preallocated work arrays; no allocation per step.
//!
//! Stability (documented derivation). Write (P9) for the free points as
//! `dw/dt = -A w + b` with `A_II = a_I = (dV/V_h) sum_J kappa_b/|xi|` (all neighbours,
//! held or free) and `A_IJ = -(dV/V_h) kappa_b/|xi|` (free J). Gershgorin puts every
//! eigenvalue of `A` in the union of the discs centred at `a_I` of radius
//! `r_I = sum_{J free} g_IJ <= a_I`, so `0 <= lambda <= max_I (a_I + r_I) <= 2 max_I a_I`.
//! Forward Euler needs `dt <= 2 / lambda_max`, so the step guaranteed by the row sums is
//! `dt_stable = 1 / max_{I free} a_I` ([`Transport::stable_dt`]). Decision: this, not
//! `2 / max a_I`. The latter would need `lambda_max <= max a_I`, which is false: two
//! free points joined by one bond have `a = g` and `lambda = 2 g`, and `dt = 2/g`
//! amplifies their difference by `-3` per step (unit test). `dt <= 1/max a_I` is also
//! exactly the condition that makes every update a convex combination of old values
//! (discrete maximum principle: `w` stays within the range of its initial and held
//! values and never oscillates across the `w = 1/2` reaction trigger). On the bulk
//! N = 20 lattice the true `lambda_max` is about 1.22 `a` (maximum of the Fourier
//! symbol `sum_J g_J (1 - cos k.Xi_J)`), so the bound is about 0.61 of the sharp limit
//! there; on a bipartite graph (the two-point test) it is sharp. What
//! [`Transport::advance`] does with a step above the bound is the [`SteppingPolicy`]:
//! `Refuse` (the default: an error naming `dt` and the bound) or `Subcycle` (an integer
//! number of equal substeps).
//!
//! Bookkeeping. [`Transport::total_water`] is `sum_I w_I dV` over all points (held ones
//! included). [`Transport::inflow`] accumulates, over every (sub)step, the net water that
//! the held points give to the free ones, `-dt dV sum_{I held} F_I` with `F_I` the bond
//! sum of (P9) at `I`; in exact arithmetic the change of total water equals it.
//!
//! Continuum limit and the lattice factor (documented derivation). For a smooth field,
//! `w_J - w_I = grad w . Xi + (1/2) Xi . H . Xi + ...`; the odd term cancels at an
//! interior point (the neighbourhood is point-symmetric) and the even one gives
//! `dw/dt = (dV/V_h) sum_J kappa / (2 |Xi|) Xi_a Xi_b w_ab`. The lattice's square
//! symmetry makes the tensor isotropic, `sum_J Xi_x^2/|Xi| = sum_J Xi_y^2/|Xi| =
//! (1/2) sum_J |Xi|`, `sum_J Xi_x Xi_y / |Xi| = 0`, so
//! `D_eff = kappa dV/(4 V_h) sum_J |Xi_J| = C_d D g` with the geometric factor
//! `g = dV sum_J |Xi_J| / (4 V_h h) = mean_J |Xi_J| / (4 h)` (using `N dV = V_h`)
//! ([`lattice_diffusivity_factor`]). The continuum integral over the disk gives
//! `g = 1/6` (hence the starting point `C_d = 6`); the N = 20 lattice gives
//! `g = 0.17610`, i.e. `C_d = 1/g = 5.679` makes `D_eff = D` in the bulk. Near a free
//! surface a point has fewer bonds and conducts less along the surface; a quasi-1D bar
//! conducts with the cross-section average of `(kappa dV/(2 V_h)) sum_J Xi_x^2/|Xi|`:
//! at s = 0.5, N = 20, a bar 1.5 wide conducts 0.833 of the bulk, a strip 8 wide about
//! 0.965 (tests/transport.rs).
//!
//! Where a held layer puts the boundary (measured in tests/transport.rs, bar along x,
//! w = 1 held at its left end x = 0, s = 0.5, N = 20): holding only the point column
//! x = 0 (half of a lattice layer) is a weak contact, and the w = 1/2 front runs about
//! 0.41 cm behind `0.954 sqrt(D t)` at every time; holding the first full lattice layer
//! (the columns x = 0 and x = s/2) puts the front 0.12-0.14 cm ahead. In both cases the
//! front speed gives the lattice D to within 1.5 %; the offset is a fixed shift of the
//! effective boundary, not a change of diffusivity.

use crate::discretization::body::Body;
use crate::discretization::horizon::horizon_over_s;
use crate::error::{input_err, PericemError, Result};
use crate::memory;
use crate::physics::properties::{Coefficients, Linear, Material};

/// Most forward-Euler steps one [`Transport::advance`] call may take (steps times
/// substeps): a guard against a subcycled step many orders of magnitude above the stable
/// one, which would otherwise run for days (or overflow the step count).
pub const MAX_EULER_STEPS: f64 = 1.0e10;

/// What [`Transport::advance`] does with a step `dt` above the stable bound.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum SteppingPolicy {
    /// Return `PericemError::Input` naming `dt` when `dt > stable_dt()`.
    #[default]
    Refuse,
    /// Split every step into `n = max(1, ceil(safety * dt / stable_dt()))` equal substeps
    /// of `dt / n`, `safety >= 1` (`1` is enough: the bound already keeps the maximum
    /// principle; larger values leave margin). Steps within the bound are not split.
    Subcycle { safety: f64 },
}

/// What one call of [`Transport::advance`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdvanceReport {
    /// Substeps per requested step (1 unless subcycling).
    pub substeps_per_step: usize,
    /// The substep length actually used (yr).
    pub substep: f64,
    /// Water given by the held points and the source regions during this call
    /// (`sum w dV` units).
    pub inflow: f64,
}

/// The transport state and its preallocated work arrays (structure of arrays).
#[derive(Clone, Debug)]
pub struct Transport {
    n: usize,
    /// Bond end points, copied from the body and checked `< n` once (the invariant that
    /// makes the unchecked indexing of the step loop sound).
    bi: Vec<u32>,
    bj: Vec<u32>,
    /// kappa_b [cm/yr], times the bond's quadrature fraction.
    kappa: Vec<f64>,
    /// The bonds' quadrature fractions (`Bonds::fraction`).
    fraction: Vec<f64>,
    /// Current bond lengths |xi| (cm) and their inverses.
    len: Vec<f64>,
    inv_len: Vec<f64>,
    /// Bond weight g_b = (dV/V_h) kappa_b / |xi| [1/yr].
    g: Vec<f64>,
    /// Row sums a_I = sum_J g_b [1/yr].
    diag: Vec<f64>,
    /// 1 for a free point, 0 for a held one (branch-free update).
    free: Vec<f64>,
    /// Held value of each point (meaningful where `free == 0`).
    held_value: Vec<f64>,
    w: Vec<f64>,
    /// Work array: bond sums F_I of (P9).
    flux: Vec<f64>,
    diffusivity: Linear,
    c_d: f64,
    horizon: f64,
    dv: f64,
    /// dV / V_h.
    scale: f64,
    policy: SteppingPolicy,
    /// Cached 1 / max_{free} a_I, valid unless `stale`.
    stable: f64,
    stale: bool,
    inflow: f64,
    /// Source regions (`source_regions.rs`): (point, G_I = int dA / r over the region
    /// inside its horizon [cm]), empty unless [`Transport::set_region_source`] was called.
    region: Vec<(u32, f64)>,
    /// Their weights (kappa_I / V_h) G_I [1/yr], kappa_I = C_d D((c_I + 1) / 2) / h (the
    /// region is water, c = 1, as the published flaw's points are).
    region_g: Vec<f64>,
    /// dV / V_I: 1 but at the points with a cut cell ([`Transport::set_cut_cells`]).
    ratio: Vec<f64>,
    /// Whether some V_I differs from dV (cut cells set).
    cut_volumes: bool,
    /// Probes ([`Transport::set_probes`]): none unless set.
    probes: Probes,
    /// The sum of the Euler steps taken [yr] (the probes' clock).
    clock: f64,
}

/// Probes: virtual paste points that take water from the lattice's field by (P9) and
/// give none back, so they measure w where no lattice point is (the flaw's edge) and
/// change nothing. Each probe's bonds are to lattice points, with the quadrature's
/// fractions; its own c is 1 (unreacted paste) and its lengths the reference ones.
#[derive(Clone, Debug, Default)]
pub struct Probes {
    /// Bonds of probe k: `nbr[start[k]..start[k + 1]]`, with `fraction`, `inv_len`, `g`.
    start: Vec<u32>,
    nbr: Vec<u32>,
    fraction: Vec<f64>,
    inv_len: Vec<f64>,
    g: Vec<f64>,
    /// Region integral G_k [cm] of each probe and its weight [1/yr].
    geo: Vec<f64>,
    src: Vec<f64>,
    w: Vec<f64>,
    /// The first time (transport clock) each probe reached `PROBE_LEVEL`, by linear
    /// interpolation within the step.
    wet: Vec<Option<f64>>,
}

/// The level of w whose first time a probe records (P11's threshold).
pub const PROBE_LEVEL: f64 = 0.5;

/// A probe's bond: (lattice point, quadrature fraction, reference length [cm]).
pub type ProbeBond = (u32, f64, f64);

impl Transport {
    /// Transport on `body` with `D(c) = diffusivity.at(c)` and `kappa = c_d D / h`;
    /// pristine state (`c = 1`), `w = 0`, nothing held, reference lengths, policy
    /// `Refuse`. The per-bond and per-point arrays are allocated fallibly (`memory.rs`).
    pub fn new(body: &Body, diffusivity: Linear, c_d: f64) -> Result<Transport> {
        if !(c_d.is_finite() && c_d > 0.0) {
            return input_err("coefficients.c_d", format!("must be > 0, got {c_d}"));
        }
        if !(diffusivity.pristine.is_finite() && diffusivity.change.is_finite()) {
            return input_err("material.diffusivity", "must be finite");
        }
        let n = body.n_points();
        if n > u32::MAX as usize {
            return input_err("body", "too many points");
        }
        let nb = body.bonds.len();
        if body.bonds.j.len() != nb
            || body.bonds.len0.len() != nb
            || body.bonds.xi0.len() != nb
            || body.bonds.fraction.len() != nb
        {
            return input_err("body.bonds", "inconsistent bond arrays");
        }
        if body.bonds.i.iter().chain(body.bonds.j.iter()).any(|&p| p as usize >= n) {
            return input_err("body.bonds", "bond end point out of range");
        }
        if body.bonds.len0.iter().any(|&l| !(l.is_finite() && l > 0.0)) {
            return input_err("body.bonds", "bond of zero length");
        }
        let (bonds, points) = ("the transport's bond arrays", "the transport's point arrays");
        let mut t = Transport {
            n,
            bi: memory::collect(bonds, body.bonds.i.iter().copied())?,
            bj: memory::collect(bonds, body.bonds.j.iter().copied())?,
            kappa: memory::filled(bonds, nb, 0.0)?,
            fraction: memory::collect(bonds, body.bonds.fraction.iter().copied())?,
            len: memory::collect(bonds, body.bonds.len0.iter().copied())?,
            inv_len: memory::collect(bonds, body.bonds.len0.iter().map(|l| 1.0 / l))?,
            g: memory::filled(bonds, nb, 0.0)?,
            diag: memory::filled(points, n, 0.0)?,
            free: memory::filled(points, n, 1.0)?,
            held_value: memory::filled(points, n, 0.0)?,
            w: memory::filled(points, n, 0.0)?,
            flux: memory::filled(points, n, 0.0)?,
            diffusivity,
            c_d,
            horizon: body.horizon,
            dv: body.dv,
            scale: body.dv / body.vh,
            policy: SteppingPolicy::Refuse,
            stable: f64::INFINITY,
            stale: true,
            inflow: 0.0,
            region: Vec::new(),
            region_g: Vec::new(),
            ratio: memory::filled(points, n, 1.0)?,
            cut_volumes: false,
            probes: Probes::default(),
            clock: 0.0,
        };
        let k = c_d * diffusivity.at(1.0) / body.horizon;
        if k.is_nan() || k < 0.0 {
            return input_err(
                "material.diffusivity",
                format!("D(c = 1) must be >= 0, got {}", diffusivity.at(1.0)),
            );
        }
        t.kappa.iter_mut().zip(&t.fraction).for_each(|(x, &f)| *x = k * f);
        t.refresh_weights();
        Ok(t)
    }

    /// [`Transport::new`] from a material and the calibrated coefficients.
    pub fn from_material(body: &Body, material: &Material, coefficients: &Coefficients) -> Result<Transport> {
        Transport::new(body, material.diffusivity, coefficients.c_d)
    }

    fn check_body(&self, body: &Body) -> Result<()> {
        if body.n_points() != self.n || body.bonds.len() != self.bi.len() {
            return input_err("body", "is not the body this transport was built on");
        }
        Ok(())
    }

    /// g_b = (dV/V_h) kappa_b / |xi_b| and the row sums, one pass; marks the stable
    /// step stale.
    fn refresh_weights(&mut self) {
        let s = self.scale;
        let diag = &mut self.diag[..];
        diag.iter_mut().for_each(|d| *d = 0.0);
        for ((((g, &k), &il), &i), &j) in self
            .g
            .iter_mut()
            .zip(&self.kappa)
            .zip(&self.inv_len)
            .zip(&self.bi)
            .zip(&self.bj)
        {
            let v = s * k * il;
            *g = v;
            // SAFETY: i, j < n = diag.len() (checked in `new`, private, never modified)
            unsafe {
                *diag.get_unchecked_mut(i as usize) += v;
                *diag.get_unchecked_mut(j as usize) += v;
            }
        }
        for (&(p, _), &g) in self.region.iter().zip(&self.region_g) {
            diag[p as usize] += g;
        }
        self.stale = true;
    }

    /// Makes the points `inside` a source region's and the pairs `integrals` (point,
    /// G_I, from [`crate::discretization::source_regions::region_source_integrals`]) its
    /// flux: the bonds with an end inside carry no water from now on, and each listed
    /// point receives (kappa_I / V_h) (1 - w_I) G_I instead (module docs of
    /// `source_regions.rs`). The caller holds the points inside at w = 1 (they stay
    /// water, isolated). Replaces any region set before.
    pub fn set_region_source(&mut self, inside: &[u32], integrals: Vec<(u32, f64)>) -> Result<()> {
        if let Some(&p) = inside
            .iter()
            .chain(integrals.iter().map(|(p, _)| p))
            .find(|&&p| p as usize >= self.n)
        {
            return input_err("transport.sources", format!("point {p} out of range (n = {})", self.n));
        }
        if integrals.iter().any(|&(_, g)| !(g.is_finite() && g >= 0.0)) {
            return input_err("transport.sources", "a region integral is negative or not finite");
        }
        let mut is_in = vec![false; self.n];
        inside.iter().for_each(|&p| is_in[p as usize] = true);
        if integrals.iter().any(|&(p, _)| is_in[p as usize]) {
            return input_err("transport.sources", "a point inside the region has a region integral");
        }
        for (((f, k), &i), &j) in self
            .fraction
            .iter_mut()
            .zip(self.kappa.iter_mut())
            .zip(&self.bi)
            .zip(&self.bj)
        {
            if is_in[i as usize] || is_in[j as usize] {
                *f = 0.0;
                *k = 0.0;
            }
        }
        let k1 = self.c_d * self.diffusivity.at(1.0) / self.horizon;
        let inv_vh = self.scale / self.dv;
        self.region_g = integrals.iter().map(|&(_, g)| inv_vh * k1 * g).collect();
        self.region = integrals;
        self.refresh_weights();
        Ok(())
    }

    /// Gives the points `volumes` (point, V_I [cm^2]) their own cell volume and the bonds
    /// `fractions` (bond, fraction) their own quadrature fraction (`cut_cells.rs`): the
    /// water of point I is V_I w_I, and (P9) becomes
    /// V_I dw_I/dt = sum_J (dV^2 / V_h) kappa_b fraction_b (w_J - w_I) / |xi| + V_I
    /// (source), symmetric in I and J, so water is conserved whatever the volumes. A bond
    /// with an end inside a source region keeps fraction 0. Every volume must be > 0 and
    /// every fraction >= 0, finite; otherwise the call is an error and nothing changes.
    pub fn set_cut_cells(&mut self, volumes: &[(u32, f64)], fractions: &[(usize, f64)]) -> Result<()> {
        if let Some(&(p, v)) = volumes
            .iter()
            .find(|&&(p, v)| p as usize >= self.n || !(v.is_finite() && v > 0.0))
        {
            return input_err(
                "transport.cut_cells",
                format!("point {p}: volume {v} (needs a point < {} and V > 0)", self.n),
            );
        }
        if let Some(&(b, f)) = fractions
            .iter()
            .find(|&&(b, f)| b >= self.bi.len() || !(f.is_finite() && f >= 0.0))
        {
            return input_err(
                "transport.cut_cells",
                format!(
                    "bond {b}: fraction {f} (needs a bond < {} and a fraction >= 0)",
                    self.bi.len()
                ),
            );
        }
        let k1 = self.c_d * self.diffusivity.at(1.0) / self.horizon;
        for &(b, f) in fractions {
            if self.fraction[b] > 0.0 {
                self.fraction[b] = f;
                self.kappa[b] = k1 * f;
            }
        }
        for &(p, v) in volumes {
            self.ratio[p as usize] = self.dv / v;
        }
        self.cut_volumes = self.cut_volumes || !volumes.is_empty();
        self.refresh_weights();
        Ok(())
    }

    /// Sets the probes (the type's docs): per probe its bonds and its region integral G
    /// [cm] (0 without source regions), w = 0. Replaces any set before. A bond to a point
    /// out of range, a fraction < 0 (a cut cell's may exceed 1) or a length <= 0, or a
    /// G < 0, is an error and nothing changes.
    pub fn set_probes(&mut self, probes: &[(Vec<ProbeBond>, f64)]) -> Result<()> {
        for (k, (bonds, geo)) in probes.iter().enumerate() {
            if !(geo.is_finite() && *geo >= 0.0) {
                return input_err("transport.probes", format!("probe {k}: region integral {geo}"));
            }
            if let Some(b) = bonds
                .iter()
                .find(|b| b.0 as usize >= self.n || !(b.1.is_finite() && b.1 >= 0.0) || !(b.2.is_finite() && b.2 > 0.0))
            {
                return input_err("transport.probes", format!("probe {k}: bond {b:?}"));
            }
        }
        let mut p = Probes::default();
        p.start.push(0);
        for (bonds, geo) in probes {
            for &(j, f, l) in bonds {
                p.nbr.push(j);
                p.fraction.push(f);
                p.inv_len.push(1.0 / l);
            }
            p.start.push(p.nbr.len() as u32);
            p.geo.push(*geo);
        }
        p.g = vec![0.0; p.nbr.len()];
        p.src = vec![0.0; probes.len()];
        p.w = vec![0.0; probes.len()];
        p.wet = vec![None; probes.len()];
        self.probes = p;
        self.refresh_probe_weights(None);
        Ok(())
    }

    /// The probes' bond weights (dV/V_h) C_d D((1 + c_J)/2) / h fraction / |xi| and source
    /// weights (kappa(c = 1) / V_h) G, from the points' c (`None`: c = 1 everywhere).
    fn refresh_probe_weights(&mut self, c: Option<&[f64]>) {
        let p = &mut self.probes;
        let (f, d, s) = (self.c_d / self.horizon, self.diffusivity, self.scale);
        for k in 0..p.nbr.len() {
            let cj = c.map_or(1.0, |c| c[p.nbr[k] as usize]);
            p.g[k] = s * f * d.at(0.5 * (1.0 + cj)) * p.fraction[k] * p.inv_len[k];
        }
        let inv_vh = s / self.dv;
        for (src, &geo) in p.src.iter_mut().zip(&p.geo) {
            *src = inv_vh * f * d.at(1.0) * geo;
        }
    }

    /// The probes' w.
    pub fn probe_w(&self) -> &[f64] {
        &self.probes.w
    }

    /// The first time each probe reached [`PROBE_LEVEL`] (the transport's clock: the sum
    /// of its steps since construction), None if not yet.
    pub fn probe_wetting(&self) -> &[Option<f64>] {
        &self.probes.wet
    }

    /// Advances the probes over one step of `dt` from `clock`, the points' w held at
    /// their values at the step's start (the explicit step's own state): forward Euler
    /// in substeps of at most 1 / (the probe's row sum), so a probe is stable and
    /// monotone wherever it sits (its row sum can exceed every point's: it sits on the
    /// source's edge).
    fn step_probes(&mut self, dt: f64, clock: f64) {
        let p = &mut self.probes;
        let w = &self.w;
        for k in 0..p.w.len() {
            let (a, b) = (p.start[k] as usize, p.start[k + 1] as usize);
            let (mut inflow, mut row) = (p.src[k], p.src[k]);
            for q in a..b {
                inflow += p.g[q] * w[p.nbr[q] as usize];
                row += p.g[q];
            }
            // dw/dt = inflow - row w, the neighbours frozen over the step
            let sub = (dt * row).ceil().max(1.0);
            let h = dt / sub;
            let mut wk = p.w[k];
            let mut t = clock;
            for _ in 0..sub as usize {
                let next = wk + h * (inflow - row * wk);
                if p.wet[k].is_none() && wk < PROBE_LEVEL && next >= PROBE_LEVEL {
                    p.wet[k] = Some(t + h * (PROBE_LEVEL - wk) / (next - wk));
                }
                wk = next;
                t += h;
            }
            p.w[k] = wk;
        }
    }

    /// Recomputes kappa_b = C_d D(c_b) / h, c_b = (c_I + c_J)/2 (P10), in place: one
    /// pass over the points (validation) and one over the bonds, no allocation. `c` must
    /// be finite with `D >= 0` at its smallest and largest value (then `D(c_b) >= 0` on
    /// every bond, D being linear); otherwise the call is an error naming `c` and nothing
    /// changes.
    pub fn update_properties(&mut self, body: &Body, c: &[f64]) -> Result<()> {
        self.check_body(body)?;
        if c.len() != self.n {
            return input_err("c", format!("has {} values for {} points", c.len(), self.n));
        }
        let d = self.diffusivity;
        let (lo, hi) = c
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| (l.min(x), h.max(x)));
        let finite = c.iter().all(|x| x.is_finite());
        if !(finite && d.at(lo) >= 0.0 && d.at(hi) >= 0.0) {
            return input_err(
                "c",
                format!(
                    "must be finite with D(c) >= 0 (c in [{lo}, {hi}] gives D from {} to {})",
                    d.at(lo),
                    d.at(hi)
                ),
            );
        }
        let f = self.c_d / self.horizon;
        let s = self.scale;
        let diag = &mut self.diag[..];
        diag.iter_mut().for_each(|x| *x = 0.0);
        for (((((k, g), &il), &i), &j), &fr) in self
            .kappa
            .iter_mut()
            .zip(self.g.iter_mut())
            .zip(&self.inv_len)
            .zip(&self.bi)
            .zip(&self.bj)
            .zip(&self.fraction)
        {
            let (i, j) = (i as usize, j as usize);
            // SAFETY: i, j < n (checked in `new`; `bi`, `bj` private and never modified);
            // c.len() == n checked above, diag.len() == n for the whole lifetime.
            unsafe {
                let v = f * d.at(0.5 * (*c.get_unchecked(i) + *c.get_unchecked(j))) * fr;
                *k = v;
                let gv = s * v * il;
                *g = gv;
                *diag.get_unchecked_mut(i) += gv;
                *diag.get_unchecked_mut(j) += gv;
            }
        }
        let inv_vh = s / self.dv;
        for (&(p, geo), g) in self.region.iter().zip(self.region_g.iter_mut()) {
            let p = p as usize;
            *g = inv_vh * f * d.at(0.5 * (c[p] + 1.0)) * geo;
            diag[p] += *g;
        }
        self.stale = true;
        if !self.probes.w.is_empty() {
            self.refresh_probe_weights(Some(c));
        }
        Ok(())
    }

    /// Sets the current bond lengths |xi| = |Xi0 + u_J - u_I| from the displacements
    /// (one pass over the bonds, no allocation). A bond collapsed to zero (or
    /// non-finite) length is an error naming `u`, and the lengths fall back to the
    /// reference ones.
    pub fn set_lengths(&mut self, body: &Body, u: &[[f64; 2]]) -> Result<()> {
        self.check_body(body)?;
        if u.len() != self.n {
            return input_err("u", format!("has {} values for {} points", u.len(), self.n));
        }
        let s = self.scale;
        let diag = &mut self.diag[..];
        diag.iter_mut().for_each(|x| *x = 0.0);
        // sum of 1/|xi|: infinite or NaN exactly when some length is 0 or non-finite
        let mut check = 0.0;
        for ((((((l, il), g), &k), &i), &j), x0) in self
            .len
            .iter_mut()
            .zip(self.inv_len.iter_mut())
            .zip(self.g.iter_mut())
            .zip(&self.kappa)
            .zip(&self.bi)
            .zip(&self.bj)
            .zip(&body.bonds.xi0)
        {
            let (i, j) = (i as usize, j as usize);
            // SAFETY: i, j < n (checked in `new`, private, never modified); u.len() == n
            // checked above; diag.len() == n for the whole lifetime.
            unsafe {
                let (ui, uj) = (*u.get_unchecked(i), *u.get_unchecked(j));
                let x = [x0[0] + uj[0] - ui[0], x0[1] + uj[1] - ui[1]];
                let v = (x[0] * x[0] + x[1] * x[1]).sqrt();
                let inv = 1.0 / v;
                check += inv;
                *l = v;
                *il = inv;
                let gv = s * k * inv;
                *g = gv;
                *diag.get_unchecked_mut(i) += gv;
                *diag.get_unchecked_mut(j) += gv;
            }
        }
        // the region integrals are over the reference configuration
        for (&(p, _), &g) in self.region.iter().zip(&self.region_g) {
            diag[p as usize] += g;
        }
        self.stale = true;
        if !check.is_finite() {
            // keep the state usable: fall back to the reference lengths
            self.len.copy_from_slice(&body.bonds.len0);
            for (il, &l) in self.inv_len.iter_mut().zip(&body.bonds.len0) {
                *il = 1.0 / l;
            }
            self.refresh_weights();
            return input_err("u", "collapses a bond to zero or non-finite length");
        }
        Ok(())
    }

    /// Holds point `p` at `w = 1` from now on (water source, fracture exposure).
    pub fn hold(&mut self, p: usize) -> Result<()> {
        self.hold_value(p, 1.0)
    }

    /// Holds point `p` at `w = v` from now on (Dirichlet condition). Holding again
    /// changes the value.
    pub fn hold_value(&mut self, p: usize, v: f64) -> Result<()> {
        if p >= self.n {
            return input_err("point", format!("{p} is not a point of the body ({} points)", self.n));
        }
        if !v.is_finite() {
            return input_err("w", format!("held value must be finite, got {v}"));
        }
        self.free[p] = 0.0;
        self.held_value[p] = v;
        self.w[p] = v;
        self.stale = true;
        Ok(())
    }

    pub fn is_held(&self, p: usize) -> bool {
        self.free[p] == 0.0
    }

    /// The held points, in increasing order.
    pub fn held_points(&self) -> Vec<u32> {
        (0..self.n as u32).filter(|&p| self.free[p as usize] == 0.0).collect()
    }

    pub fn w(&self) -> &[f64] {
        &self.w
    }

    /// Sets `w` everywhere; held points keep their held value (the Dirichlet value wins).
    pub fn set_w(&mut self, w: &[f64]) -> Result<()> {
        if w.len() != self.n {
            return input_err("w", format!("has {} values for {} points", w.len(), self.n));
        }
        if w.iter().any(|x| !x.is_finite()) {
            return input_err("w", "must be finite");
        }
        for (((d, &s), &f), &h) in self.w.iter_mut().zip(w).zip(&self.free).zip(&self.held_value) {
            *d = if f == 0.0 { h } else { s };
        }
        Ok(())
    }

    pub fn policy(&self) -> SteppingPolicy {
        self.policy
    }

    pub fn set_policy(&mut self, policy: SteppingPolicy) -> Result<()> {
        if let SteppingPolicy::Subcycle { safety } = policy {
            if !(safety.is_finite() && safety >= 1.0) {
                return input_err("policy.safety", format!("must be >= 1, got {safety}"));
            }
        }
        self.policy = policy;
        Ok(())
    }

    /// Bond conductances kappa_b [cm/yr].
    pub fn kappa(&self) -> &[f64] {
        &self.kappa
    }

    /// Current bond lengths |xi| (cm).
    pub fn lengths(&self) -> &[f64] {
        &self.len
    }

    /// Row sums a_I = (dV/V_h) sum_J kappa_b/|xi| [1/yr].
    pub fn row_sums(&self) -> &[f64] {
        &self.diag
    }

    fn compute_stable(&self) -> f64 {
        let m = self
            .diag
            .iter()
            .zip(&self.free)
            .zip(&self.ratio)
            .fold(0.0f64, |m, ((&d, &f), &r)| if f != 0.0 { m.max(d * r) } else { m });
        if m > 0.0 {
            1.0 / m
        } else {
            f64::INFINITY
        }
    }

    /// The forward-Euler step guaranteed stable (and monotone) by the row sums,
    /// `1 / max_{I free} a_I dV / V_I` (yr; V_I = dV but at cut cells) (module docs);
    /// infinite when no free point conducts.
    pub fn stable_dt(&self) -> f64 {
        if self.stale {
            self.compute_stable()
        } else {
            self.stable
        }
    }

    /// Total water `sum_I w_I V_I` over all points (V_I = dV but at cut cells).
    pub fn total_water(&self) -> f64 {
        self.w.iter().zip(&self.ratio).map(|(w, r)| w / r).sum::<f64>() * self.dv
    }

    /// Cumulative water given by the held points and the source regions to the free
    /// ones since construction
    /// (or the last [`Transport::reset_inflow`]).
    pub fn inflow(&self) -> f64 {
        self.inflow
    }

    pub fn reset_inflow(&mut self) {
        self.inflow = 0.0;
    }

    /// Work of one step in bonds visited (every bond once).
    pub fn step_cost_bonds(&self) -> usize {
        self.bi.len()
    }

    pub fn n_points(&self) -> usize {
        self.n
    }

    /// Advances (P9) by `steps` steps of `dt` under the current [`SteppingPolicy`].
    /// With `Refuse`, `dt > stable_dt()` is an error naming `dt` and nothing is changed.
    pub fn advance(&mut self, dt: f64, steps: usize) -> Result<AdvanceReport> {
        if !(dt.is_finite() && dt >= 0.0) {
            return input_err("dt", format!("must be a finite step >= 0 yr, got {dt}"));
        }
        if self.stale {
            self.stable = self.compute_stable();
            self.stale = false;
        }
        let bound = self.stable;
        let sub = match self.policy {
            SteppingPolicy::Refuse => {
                if dt > bound {
                    return Err(PericemError::Input {
                        field: "dt".into(),
                        message: format!(
                            "{dt} yr exceeds the stable explicit transport step {bound:.6e} yr \
                             (1 / max row sum of the free points); reduce dt or use SteppingPolicy::Subcycle"
                        ),
                    });
                }
                1
            }
            SteppingPolicy::Subcycle { safety } => {
                let r = safety * dt / bound;
                if r <= 1.0 {
                    1
                } else if r <= MAX_EULER_STEPS {
                    r.ceil() as usize
                } else {
                    return input_err("dt", format!("{dt} yr needs {r:.3e} substeps of the stable step {bound:.6e} yr; the limit is {MAX_EULER_STEPS:e}"));
                }
            }
        };
        if steps as f64 * sub as f64 > MAX_EULER_STEPS {
            return input_err(
                "dt",
                format!("{steps} steps of {sub} substeps exceed the limit of {MAX_EULER_STEPS:e} Euler steps per call"),
            );
        }
        let h = dt / sub as f64;
        let before = self.inflow;
        if self.probes.w.is_empty() {
            for _ in 0..steps * sub {
                self.euler_step(h);
            }
            self.clock += (steps * sub) as f64 * h;
        } else {
            // each probe step reads the field at the step's start, before the points move
            for _ in 0..steps * sub {
                self.step_probes(h, self.clock);
                self.euler_step(h);
                self.clock += h;
            }
        }
        Ok(AdvanceReport {
            substeps_per_step: sub,
            substep: h,
            inflow: self.inflow - before,
        })
    }

    /// One forward-Euler step of length `dt` (no stability check).
    fn euler_step(&mut self, dt: f64) {
        let w = &mut self.w[..];
        let flux = &mut self.flux[..];
        debug_assert_eq!(w.len(), self.n);
        debug_assert_eq!(flux.len(), self.n);
        flux.iter_mut().for_each(|f| *f = 0.0);
        if let Some(&first) = self.bi.first() {
            // Bonds come sorted by i (Body sorts them by (i, j)): the contributions to
            // flux[i] of one run of equal i are summed in a register and stored once,
            // which breaks the store-to-load dependency chain through flux[i]. Any
            // order is still correct (the run is flushed whenever i changes).
            let mut cur = first as usize;
            // SAFETY (all unchecked accesses below): every i, j was checked `< n` in
            // `new`; `bi`, `bj` are private and never modified; `w` and `flux` have
            // length `n` for the whole lifetime (no method resizes them).
            let mut wi = unsafe { *w.get_unchecked(cur) };
            let mut acc = 0.0;
            for ((&i, &j), &g) in self.bi.iter().zip(&self.bj).zip(&self.g) {
                let (i, j) = (i as usize, j as usize);
                unsafe {
                    if i != cur {
                        *flux.get_unchecked_mut(cur) += acc;
                        cur = i;
                        wi = *w.get_unchecked(i);
                        acc = 0.0;
                    }
                    let q = g * (*w.get_unchecked(j) - wi);
                    acc += q;
                    *flux.get_unchecked_mut(j) -= q;
                }
            }
            unsafe {
                *flux.get_unchecked_mut(cur) += acc;
            }
        }
        // source regions: free points only (a held point keeps its value, and its
        // received flux would count against the inflow below)
        let mut region_flux = 0.0;
        for (&(p, _), &g) in self.region.iter().zip(&self.region_g) {
            let p = p as usize;
            let q = self.free[p] * g * (1.0 - w[p]);
            flux[p] += q;
            region_flux += q;
        }
        // branch-free update: free = 1 moves, free = 0 (held) stays exactly (w + 0 = w)
        let mut held_flux = 0.0;
        if self.cut_volumes {
            for (((w, &f), &m), &r) in w.iter_mut().zip(flux.iter()).zip(&self.free).zip(&self.ratio) {
                *w += (dt * m * r) * f;
                held_flux += (1.0 - m) * f;
            }
        } else {
            // every V_I = dV: the loop without the volume ratio (the same values, r = 1)
            for ((w, &f), &m) in w.iter_mut().zip(flux.iter()).zip(&self.free) {
                *w += (dt * m) * f;
                held_flux += (1.0 - m) * f;
            }
        }
        self.inflow += dt * self.dv * (region_flux - held_flux);
    }
}

/// The bulk geometric factor `g = D_eff / (C_d D) = mean_J |Xi_J| / (4 h)` of the
/// continuum limit of (P9) on the lattice with `neighbours` neighbours (module docs).
/// Independent of the spacing. N = 20 gives 0.17610; the continuum disk gives 1/6.
pub fn lattice_diffusivity_factor(neighbours: usize) -> Result<f64> {
    let h = horizon_over_s(neighbours)?; // in units of s
    let m = (2.0 * h).ceil() as i64 + 1;
    let mut sum = 0.0;
    let mut count = 0usize;
    for a in -m..=m {
        for b in -m..=m {
            if (a + b).rem_euclid(2) != 0 || (a == 0 && b == 0) {
                continue;
            }
            let r = ((a * a + b * b) as f64).sqrt() / 2.0;
            if r <= h * (1.0 + 1e-9) {
                sum += r;
                count += 1;
            }
        }
    }
    debug_assert_eq!(count, neighbours);
    Ok(sum / (count as f64 * 4.0 * h))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretization::body::BodySpec;
    use crate::discretization::geometry::Shape;

    fn rect(w: f64, h: f64) -> Body {
        Body::build(&BodySpec {
            shape: Shape::Rectangle {
                min: [0.0, 0.0],
                max: [w, h],
            },
            spacing: 0.5,
            neighbours: 20,
            slits: vec![],
            anchor: None,
            quadrature: Default::default(),
            voids: vec![],
            fixed_horizon: None,
        })
        .unwrap()
    }

    #[test]
    fn n20_factor_from_the_shells_by_hand() {
        // shells of N = 20 (units of s): 4 at 1/sqrt2, 4 at 1, 4 at sqrt2, 8 at sqrt(10)/2
        let sum = 4.0 * 0.5f64.sqrt() + 4.0 + 4.0 * 2f64.sqrt() + 8.0 * (10f64.sqrt() / 2.0);
        let h = (10.0 / std::f64::consts::PI).sqrt();
        let g = lattice_diffusivity_factor(20).unwrap();
        assert!((g - sum / (80.0 * h)).abs() < 1e-14, "{g}");
        assert!((g - 0.17610).abs() < 5e-5);
        // the factor tends to the continuum 1/6 as N grows
        let g120 = lattice_diffusivity_factor(120).unwrap();
        assert!((g120 - 1.0 / 6.0).abs() < (g - 1.0 / 6.0).abs());
        assert!(lattice_diffusivity_factor(21).is_err());
    }

    #[test]
    fn kappa_follows_p10_at_the_bond_mean_state() {
        let b = rect(3.0, 2.0);
        let d = Linear {
            pristine: 1.4,
            change: 15.3,
        };
        let mut t = Transport::new(&b, d, 6.0).unwrap();
        let c: Vec<f64> = (0..b.n_points()).map(|p| (p % 7) as f64 / 6.0).collect();
        t.update_properties(&b, &c).unwrap();
        for k in 0..b.bonds.len() {
            let cb = 0.5 * (c[b.bonds.i[k] as usize] + c[b.bonds.j[k] as usize]);
            let want = 6.0 * (1.4 + 15.3 * (1.0 - cb)) / b.horizon;
            assert!((t.kappa()[k] - want).abs() < 1e-12 * want);
        }
    }

    #[test]
    fn row_sum_of_an_interior_point_and_stable_step() {
        let b = rect(4.0, 4.0);
        let t = Transport::new(&b, Linear::constant(1.4), 6.0).unwrap();
        let kappa = 6.0 * 1.4 / b.horizon;
        // interior: (dV/V_h) kappa sum 1/|Xi| = kappa / (20 s) * (4 sqrt2 + 4 + 4/sqrt2 + 8*2/sqrt10)
        let s1 = 4.0 * 2f64.sqrt() + 4.0 + 4.0 / 2f64.sqrt() + 16.0 / 10f64.sqrt();
        let want = kappa * s1 / (20.0 * 0.5);
        let centre = b
            .points
            .iter()
            .position(|p| (p[0] - 2.0).abs() < 1e-9 && (p[1] - 2.0).abs() < 1e-9)
            .unwrap();
        assert!((t.row_sums()[centre] - want).abs() < 1e-12 * want);
        // surface points have fewer bonds, so the interior row sum is the maximum
        assert!((t.stable_dt() - 1.0 / want).abs() < 1e-12 / want);
    }

    #[test]
    fn invalid_diffusivity_is_refused_and_changes_nothing() {
        let b = rect(2.0, 2.0);
        // D(c) = 1 - 2 (1 - c) < 0 for c < 1/2
        let mut t = Transport::new(
            &b,
            Linear {
                pristine: 1.0,
                change: -2.0,
            },
            6.0,
        )
        .unwrap();
        let k0 = t.kappa().to_vec();
        let mut c = vec![0.9; b.n_points()];
        c[3] = 0.2;
        let e = t.update_properties(&b, &c).unwrap_err();
        assert!(matches!(e, PericemError::Input { ref field, .. } if field == "c"));
        assert_eq!(t.kappa(), &k0[..]);
        c[3] = f64::NAN;
        assert!(t.update_properties(&b, &c).is_err());
        c[3] = 0.9;
        t.update_properties(&b, &c).unwrap();
        assert!((t.kappa()[0] - 6.0 * 0.8 / b.horizon).abs() < 1e-12);
    }

    #[test]
    fn current_lengths_change_conductance() {
        let b = rect(2.0, 2.0);
        let mut t = Transport::new(&b, Linear::constant(1.0), 6.0).unwrap();
        let dt0 = t.stable_dt();
        // uniform expansion by 1 %: lengths and 1/|xi| scale, stable step grows by 1 %
        let u: Vec<[f64; 2]> = b.points.iter().map(|x| [0.01 * x[0], 0.01 * x[1]]).collect();
        t.set_lengths(&b, &u).unwrap();
        for k in 0..b.bonds.len() {
            assert!((t.lengths()[k] - 1.01 * b.bonds.len0[k]).abs() < 1e-14);
        }
        assert!((t.stable_dt() / dt0 - 1.01).abs() < 1e-12);
        // a collapsed bond is refused and the reference lengths come back
        let mut u2 = vec![[0.0; 2]; b.n_points()];
        // move the j end of bond 0 onto its i end (i is at rest)
        let j = b.bonds.j[0] as usize;
        u2[j] = [-b.bonds.xi0[0][0], -b.bonds.xi0[0][1]];
        assert!(t.set_lengths(&b, &u2).is_err());
        assert!((t.stable_dt() - dt0).abs() < 1e-14 * dt0);
    }

    #[test]
    fn held_points_keep_their_value_and_inputs_are_checked() {
        let b = rect(3.0, 1.0);
        let mut t = Transport::new(&b, Linear::constant(1.4), 6.0).unwrap();
        t.hold(0).unwrap();
        t.hold_value(1, 0.25).unwrap();
        t.set_w(&vec![0.5; b.n_points()]).unwrap();
        assert_eq!(t.w()[0], 1.0);
        assert_eq!(t.w()[1], 0.25);
        t.advance(0.5 * t.stable_dt(), 10).unwrap();
        assert_eq!(t.w()[0], 1.0);
        assert_eq!(t.w()[1], 0.25);
        assert_eq!(t.held_points(), vec![0, 1]);
        assert!(t.hold(b.n_points()).is_err());
        assert!(t.set_w(&[0.0]).is_err());
        assert!(t.advance(-1.0, 1).is_err());
        assert!(t.set_policy(SteppingPolicy::Subcycle { safety: 0.5 }).is_err());
        assert!(Transport::new(&b, Linear::constant(1.4), 0.0).is_err());
        let other = rect(2.0, 1.0);
        assert!(t.update_properties(&other, &vec![1.0; other.n_points()]).is_err());
    }

    #[test]
    fn two_point_exchange_matches_the_exact_euler_recursion() {
        // two free points joined by one bond: d(w1 - w0)/dt = -2 g (w1 - w0), Euler
        // multiplies the difference by (1 - 2 g dt) per step, and conserves the sum
        let b = Body::build(&BodySpec {
            shape: Shape::Rectangle {
                min: [0.0, 0.0],
                max: [0.5, 0.0],
            },
            spacing: 0.5,
            neighbours: 20,
            slits: vec![],
            anchor: Some([0.0, 0.0]),
            quadrature: Default::default(),
            voids: vec![],
            fixed_horizon: None,
        })
        .unwrap();
        assert_eq!(b.n_points(), 2);
        assert_eq!(b.bonds.len(), 1);
        let mut t = Transport::new(&b, Linear::constant(2.0), 3.0).unwrap();
        let g = b.dv / b.vh * 3.0 * 2.0 / b.horizon / 0.5;
        // a = g, lambda = 2 g: the row-sum bound 1/a is sharp here
        assert!((t.stable_dt() - 1.0 / g).abs() < 1e-12 / g);
        // 2/a (amplification 1 - 4 = -3) is refused
        assert!(t.advance(2.0 / g, 1).is_err());
        t.set_w(&[1.0, 0.0]).unwrap();
        let dt = 0.3 / g;
        t.advance(dt, 5).unwrap();
        let diff = (1.0 - 2.0 * g * dt).powi(5);
        assert!((t.w()[0] - (1.0 + diff) / 2.0).abs() < 1e-15);
        assert!((t.w()[1] - (1.0 - diff) / 2.0).abs() < 1e-15);
        // at the bound the difference flips sign without growing
        t.set_w(&[1.0, 0.0]).unwrap();
        let d = t.stable_dt();
        t.advance(d, 3).unwrap();
        assert!((t.w()[0] - t.w()[1] + 1.0).abs() < 1e-12);
    }
}
