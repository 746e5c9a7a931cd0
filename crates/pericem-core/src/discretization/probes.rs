//! Probe points (`Transport::set_probes`): where a probe takes its water from.
//!
//! A probe at x is a virtual paste point with (P9)'s sum over the lattice points J whose
//! cells meet its horizon, each with the quadrature's fraction of its cell there (its
//! cut cell's part where it has one), and, with source regions, the region integral G
//! at x. It gives nothing back, so a probe on a flaw's edge measures the water the
//! model puts there on a lattice that has no point there.

use crate::discretization::body::{Body, Quadrature};
use crate::discretization::cut_cells::CutCells;
use crate::discretization::geometry::{Shape, P2};
use crate::discretization::partial_volumes::neighbour_fraction;
use crate::discretization::source_regions::{inverse_distance_integral, RAYS, SAMPLES};
use crate::physics::transport::ProbeBond;

/// The bonds of a probe at `x`: every point J not `skip`ped (a source region's inside,
/// whose water G carries) within the horizon (point quadrature: |xi| <= h, the body's
/// rule; partial volumes: cells meeting it, fraction |C_J cap H| / dV). A point closer
/// than 1e-9 s is left out (a bond needs a length).
pub fn probe_bonds(
    body: &Body,
    quadrature: Quadrature,
    cuts: Option<&CutCells>,
    skip: &[bool],
    x: P2,
) -> Vec<ProbeBond> {
    let (h, s, dv) = (body.horizon, body.spacing, body.dv);
    let mut out = Vec::new();
    for (j, &y) in body.points.iter().enumerate() {
        if skip[j] {
            continue;
        }
        let xi = [y[0] - x[0], y[1] - x[1]];
        let r = xi[0].hypot(xi[1]);
        if r < 1e-9 * s {
            continue;
        }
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
        if f > 0.0 {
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
