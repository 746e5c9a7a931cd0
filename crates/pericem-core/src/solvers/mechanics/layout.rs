//! The tangent's layout, built once per body: the numbering of the unknowns, the sparsity
//! pattern (every mechanical bond, intact or broken, so breakage never changes it), and
//! the position in the pattern's values of every entry the bond, spring and penalty
//! loops add to, with the bond runs the loops walk.

use crate::discretization::body::Body;
use crate::error::Result;
use crate::memory;
use crate::physics::constraints::Constraint;
use crate::solvers::linalg::pattern::Pattern;
use crate::solvers::linalg::sparse_cholesky::OrderingCandidates;

/// The unknown number of a point off the mechanical system.
pub(super) const NONE: u32 = u32::MAX;

/// Numbering, pattern positions and scales of one body's mechanical system.
pub(crate) struct TangentLayout {
    /// Point takes part in mechanics.
    pub(super) mech: Vec<bool>,
    /// Bond is mechanical (both ends mechanical).
    pub(super) mech_bond: Vec<bool>,
    pub(super) unbreakable: Vec<bool>,
    /// Point belongs to a constraint's group.
    pub(super) constrained: Vec<bool>,
    /// First unknown of each point (`NONE` off the mechanical system), and the number
    /// of point unknowns (the sliders' follow).
    pub(super) dof: Vec<u32>,
    pub(super) n_dof: usize,
    /// Positions in the tangent's values of each bond's entries other than its first
    /// end's diagonal block (that one is `diag_pos[i]`): the second end's diagonal
    /// block, then the off-diagonal block (u32: half the memory traffic of usize).
    pub(super) bond_pos: Vec<[u32; 7]>,
    /// The bonds of point p are `first_bond[p]..first_bond[p + 1]` (bonds are sorted by
    /// their first end).
    pub(super) first_bond: Vec<u32>,
    /// Each bond's second end j and its first unknown (0 for a non-mechanical bond),
    /// checked here (j < n points, unknown + 1 < n_dof): the bond loops index the
    /// points and the gradient with them unchecked.
    pub(super) bond_end: Vec<[u32; 2]>,
    pub(super) diag_pos: Vec<[usize; 3]>,
    pub(super) slider_pos: Vec<Vec<[usize; 2]>>,
    pub(super) slider_diag: Vec<usize>,
    /// Position of every unknown's diagonal entry in the pattern.
    pub(super) diag_all: Vec<usize>,
    /// Penalty stiffness eps = beta k / h, bond weight dV^2 / V_h, point stiffness
    /// scale dV k / h.
    pub(super) eps: f64,
    pub(super) bond_weight: f64,
    pub(super) point_scale: f64,
}

impl TangentLayout {
    /// The layout of `body` with mechanical points `mech` and the (already numbered)
    /// constraints, with `n_slider` sliders, bond stiffness scale `k` and penalty
    /// factor `penalty_beta`; returns it with the pattern. Arrays are allocated
    /// fallibly (`memory.rs`).
    pub(super) fn new(
        body: &Body,
        mech: Vec<bool>,
        unbreakable: Vec<bool>,
        constraints: &[Constraint],
        n_slider: usize,
        k: f64,
        penalty_beta: f64,
    ) -> Result<(TangentLayout, Pattern)> {
        let n = body.n_points();
        let nb = body.bonds.len();
        let mut dof = memory::filled("the unknowns' numbering", n, NONE)?;
        let mut n_dof = 0usize;
        for p in 0..n {
            if mech[p] {
                dof[p] = n_dof as u32;
                n_dof += 2;
            }
        }
        let n_total = n_dof + n_slider;
        let mech_bond: Vec<bool> = memory::collect(
            "the mechanical-bond flags",
            (0..nb).map(|b| mech[body.bonds.i[b] as usize] && mech[body.bonds.j[b] as usize]),
        )?;
        // pattern
        // exactly the entries pushed below: 3 per point, 4 per bond, 1 + 2 per slider point
        let n_entries = 3 * (n_dof / 2)
            + 4 * mech_bond.iter().filter(|&&m| m).count()
            + constraints
                .iter()
                .filter(|c| c.slider.is_some())
                .map(|c| 1 + 2 * c.points.len())
                .sum::<usize>();
        let mut entries: Vec<(usize, usize)> = memory::with_capacity("the tangent's pattern entries", n_entries)?;
        for &dp in dof.iter() {
            if dp != NONE {
                let d = dp as usize;
                entries.extend_from_slice(&[(d, d), (d, d + 1), (d + 1, d + 1)]);
            }
        }
        for b in 0..nb {
            if mech_bond[b] {
                let di = dof[body.bonds.i[b] as usize] as usize;
                let dj = dof[body.bonds.j[b] as usize] as usize;
                entries.extend_from_slice(&[(di, dj), (di, dj + 1), (di + 1, dj), (di + 1, dj + 1)]);
            }
        }
        for c in constraints {
            if let Some(k) = c.slider {
                let sd = n_dof + k;
                entries.push((sd, sd));
                for &p in &c.points {
                    let d = dof[p as usize] as usize;
                    entries.extend_from_slice(&[(d, sd), (d + 1, sd)]);
                }
            }
        }
        let pattern = Pattern::try_from_entries(n_total, &mut entries)?;
        drop(entries);
        let diag_pos: Vec<[usize; 3]> = memory::collect(
            "the diagonal positions",
            (0..n).map(|p| {
                if dof[p] == NONE {
                    [0; 3]
                } else {
                    let d = dof[p] as usize;
                    [
                        pattern.position(d, d),
                        pattern.position(d, d + 1),
                        pattern.position(d + 1, d + 1),
                    ]
                }
            }),
        )?;
        if pattern.nnz() >= u32::MAX as usize {
            return crate::error::input_err(
                "body",
                format!("its tangent has {} entries; positions are u32, at most {} (use a coarser spacing or a smaller body)", pattern.nnz(), u32::MAX - 1),
            );
        }
        let bond_pos: Vec<[u32; 7]> = memory::collect(
            "the bonds' tangent positions",
            (0..nb).map(|b| {
                if !mech_bond[b] {
                    return [0; 7];
                }
                let i = body.bonds.i[b] as usize;
                let j = body.bonds.j[b] as usize;
                let di = dof[i] as usize;
                let dj = dof[j] as usize;
                let c = diag_pos[j];
                [
                    c[0],
                    c[1],
                    c[2],
                    pattern.position(di, dj),
                    pattern.position(di, dj + 1),
                    pattern.position(di + 1, dj),
                    pattern.position(di + 1, dj + 1),
                ]
                .map(|x| x as u32)
            }),
        )?;
        let mut slider_pos = Vec::new();
        let mut slider_diag = Vec::new();
        for c in constraints {
            if let Some(k) = c.slider {
                let sd = n_dof + k;
                slider_diag.push(pattern.position(sd, sd));
                slider_pos.push(
                    c.points
                        .iter()
                        .map(|&p| {
                            let d = dof[p as usize] as usize;
                            [pattern.position(d, sd), pattern.position(d + 1, sd)]
                        })
                        .collect(),
                );
            }
        }
        let diag_all: Vec<usize> =
            memory::collect("the diagonal positions", (0..n_total).map(|d| pattern.position(d, d)))?;
        let mut constrained = memory::filled("the constrained flags", n, false)?;
        for c in constraints {
            for &p in &c.points {
                constrained[p as usize] = true;
            }
        }
        let h = body.horizon;
        let eps = penalty_beta * k / h;
        let nnz = pattern.nnz();
        let mut first_bond = memory::filled("the first-bond offsets", n + 1, 0u32)?;
        for b in 0..nb {
            let i = body.bonds.i[b] as usize;
            assert!(
                b == 0 || body.bonds.i[b - 1] as usize <= i,
                "bonds must be sorted by their first end"
            );
            first_bond[i + 1] += 1;
        }
        for p in 0..n {
            first_bond[p + 1] += first_bond[p];
        }
        let bond_end: Vec<[u32; 2]> = memory::collect(
            "the bonds' far ends",
            (0..nb).map(|b| {
                let j = body.bonds.j[b];
                [j, if mech_bond[b] { dof[j as usize] } else { 0 }]
            }),
        )?;
        // the bond loops' unchecked indices (with n_dof = 0 they skip every bond)
        assert!(
            bond_end
                .iter()
                .all(|e| (e[0] as usize) < n && (n_dof == 0 || e[1] as usize + 1 < n_dof)),
            "bond ends out of range"
        );
        assert!(
            nnz == 0 || bond_pos.iter().all(|p| p.iter().all(|&x| (x as usize) < nnz)),
            "tangent positions out of range"
        );
        let layout = TangentLayout {
            mech,
            mech_bond,
            unbreakable,
            constrained,
            dof,
            n_dof,
            bond_pos,
            first_bond,
            bond_end,
            diag_pos,
            slider_pos,
            slider_diag,
            diag_all,
            eps,
            bond_weight: body.dv * body.dv / body.vh,
            point_scale: body.dv * k / h,
        };
        Ok((layout, pattern))
    }

    /// The band orderings of this numbering (`band_orderings`), the custom candidates
    /// of the linear solver.
    pub(super) fn band_orderings(&self, body: &Body, n_total: usize) -> Result<OrderingCandidates> {
        band_orderings(body, &self.dof, self.n_dof, n_total)
    }
}

/// Banded orderings along each axis: unknowns sorted by the point's coordinate along
/// the axis (then across it), sliders last. For a slender body (the column) a band
/// along its length has less fill than AMD; the solver keeps whichever is smallest.
fn band_orderings(body: &Body, dof: &[u32], n_dof: usize, n_total: usize) -> Result<OrderingCandidates> {
    let what = "the band orderings";
    let mut pts: Vec<usize> = memory::with_capacity(what, n_dof / 2)?;
    pts.extend((0..dof.len()).filter(|&p| dof[p] != NONE));
    let mut custom = Vec::new();
    for axis in 0..2 {
        let mut order = memory::collect(what, pts.iter().copied())?;
        order.sort_by(|&a, &b| {
            let (xa, xb) = (body.points[a], body.points[b]);
            (xa[axis], xa[1 - axis]).partial_cmp(&(xb[axis], xb[1 - axis])).unwrap()
        });
        let mut fwd = memory::with_capacity(what, n_total)?;
        for p in order {
            fwd.push(dof[p] as usize);
            fwd.push(dof[p] as usize + 1);
        }
        fwd.extend(n_dof..n_total);
        custom.push(fwd);
    }
    Ok(OrderingCandidates { custom })
}
