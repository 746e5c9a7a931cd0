//! Probe points (`Transport::set_probes`): where a probe takes its water from.
//!
//! A probe at x is a virtual paste point with (P9)'s sum over the lattice points J whose
//! cells meet its horizon, each with the quadrature's fraction of its cell there (its
//! cut cell's part where it has one), and, with source regions, the region integral G
//! at x. It gives nothing back, so a probe on a flaw's edge measures the water the
//! model puts there on a lattice that has no point there.
//!
//! The cells within [`NEAR`] spacings of the probe carry their exact kernel integral,
//! int over (C_J cap H) of dA / |y - x| (rays, `source_regions::inverse_distance_integral`),
//! instead of the one-point |C_J cap H| / |x_J - x|: a probe sits anywhere, and a
//! lattice point a hundredth of a spacing from it would otherwise take almost all of its
//! weight (1/r at its centre), so the probe would read that point's w and move with the
//! lattice's placement. With the integral a probe's weights are bounded and continuous
//! in its position; farther cells keep the one-point weight (the kernel varies by
//! O(s / r) over a cell there).

use crate::discretization::body::{Body, Quadrature};
use crate::discretization::cut_cells::CutCells;
use crate::discretization::geometry::{Shape, P2};
use crate::discretization::partial_volumes::neighbour_fraction;
use crate::discretization::source_regions::{inverse_distance_integral, RAYS, SAMPLES};

/// Cells nearer than this many spacings carry their exact kernel integral (module docs).
pub const NEAR: f64 = 2.0;
/// Rays of that integral (its error falls as rays^-2: below 5e-4 of it at 1024).
const NEAR_RAYS: usize = 1024;
use crate::physics::transport::ProbeBond;

/// The bonds of a probe at `x`: every point J not `skip`ped (a source region's inside,
/// whose water G carries) within the horizon (point quadrature: |xi| <= h, the body's
/// rule; partial volumes: cells meeting it, fraction |C_J cap H| / dV; the cells within
/// [`NEAR`] s by their kernel integral, module docs, each as a bond of nominal length s
/// whose fraction gives that integral).
pub fn probe_bonds(
    body: &Body,
    quadrature: Quadrature,
    cuts: Option<&CutCells>,
    skip: &[bool],
    x: P2,
) -> Vec<ProbeBond> {
    let (h, s, dv) = (body.horizon, body.spacing, body.dv);
    let near = NEAR * s;
    let mut out = Vec::new();
    for (j, &y) in body.points.iter().enumerate() {
        if skip[j] {
            continue;
        }
        let xi = [y[0] - x[0], y[1] - x[1]];
        let r = xi[0].hypot(xi[1]);
        let cut = cuts.and_then(|c| c.of(j));
        let f = match quadrature {
            Quadrature::Points => {
                if r > h * (1.0 + 1e-9) {
                    continue;
                }
                cut.map_or(1.0, |c| c.area / dv)
            }
            Quadrature::PartialVolumes => {
                if r > h + s {
                    continue;
                }
                cut.map_or_else(|| neighbour_fraction(xi, h, s), |c| c.region.area_in_disk(x, h) / dv)
            }
        };
        if f <= 0.0 {
            continue;
        }
        if r < near {
            // the exact kernel integral over the cell (its part in H), as the fraction
            // that gives it through the one-point weight f dV / l at a nominal l = s (a
            // point on the probe has r = 0)
            let inside = |z: P2| match cut {
                Some(c) => c.region.contains(z),
                None => (z[0] - y[0]).abs() + (z[1] - y[1]).abs() <= 0.5 * s,
            };
            let k = inverse_distance_integral(x, h, &inside, NEAR_RAYS, SAMPLES);
            out.push((j as u32, k * s / dv, s));
        } else {
            out.push((j as u32, f, r));
        }
    }
    out
}

/// G at `x` over the source regions `sources` clipped by `body_shape` (0 without any).
pub fn probe_region_integral(body: &Body, sources: &[Shape], body_shape: &Shape, x: P2) -> f64 {
    if sources.is_empty() {
        return 0.0;
    }
    let inside = |y: P2| body_shape.contains(y, 0.0) && sources.iter().any(|s| s.contains(y, 0.0));
    inverse_distance_integral(x, body.horizon, &inside, RAYS, SAMPLES)
}
