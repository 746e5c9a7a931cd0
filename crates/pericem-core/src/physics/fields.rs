//! The point fields a law reads: a read-only view of the state, so that a law that needs
//! more than the solid state (a second species, the water content) gets it without a
//! new argument in every solver and driver.

/// The state of every point, by field. Every slice has one value per point of the body.
#[derive(Clone, Copy, Debug)]
pub struct PointFields<'a> {
    /// The solid state c: 1 for pristine paste, 0 for fully leached (MODEL.md section 2).
    pub c: &'a [f64],
    /// The transported species, in the transport's order; species 0 is the water
    /// saturation w of (P9). Empty where no transport runs (a static problem).
    pub species: &'a [&'a [f64]],
}

impl<'a> PointFields<'a> {
    /// The solid state alone (no transport).
    pub fn solid(c: &'a [f64]) -> PointFields<'a> {
        PointFields { c, species: &[] }
    }

    /// The solid state and the transported species.
    pub fn new(c: &'a [f64], species: &'a [&'a [f64]]) -> PointFields<'a> {
        PointFields { c, species }
    }

    /// Number of points.
    pub fn n_points(&self) -> usize {
        self.c.len()
    }
}
