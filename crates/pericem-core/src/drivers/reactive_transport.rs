//! The transport-and-reaction fractional step (MODEL.md section 7) that both drivers
//! take: the coupled column ([`crate::drivers::coupled`]) between its mechanical solves,
//! and the transport-only runs of A7 and A8 ([`crate::drivers::transport_only`]). One
//! step of length `h` is Lie splitting:
//!
//! 1. transport (P9) over `h` with the conductances of the current state (subcycled
//!    when the policy says so);
//! 2. the reaction (P11) over `h` with the rate frozen at the new `w` and the current
//!    `c` (`c <- c exp(-r(c, w) h)`, [`crate::physics::reaction`]); values of `c` below
//!    the smallest normal double (2.2e-308) are then set to 0: `c = exp(-K t)` underflows
//!    after about 32 yr of wetting at K = 22/yr, subnormal arithmetic is about two orders
//!    of magnitude slower (the nominal A8 run took 11 s instead of 2 s), and the change
//!    of `c` is below 2.2e-308;
//! 3. with [`Conductances::EveryStep`], the conductances from the new `c` (P10).
//!
//! Transport holds a list of species, each a [`Transport`] on the same body with its
//! own diffusivity, held points and values; species 0 is the water saturation w of
//! (P9), the one the reaction's trigger reads and fracture-driven infiltration holds.
//! Every species takes step 1 in turn, in list order, so a species added to the list
//! leaves the others' arithmetic unchanged.
//!
//! When the conductances follow `c` is the one difference between the drivers, and it
//! is explicit: the column refreshes them at each mechanical solve, together with the
//! bond properties (MODEL.md section 7, step (2)), so [`Conductances::AtSolve`]; a
//! transport-only run has no solve, so a D that depends on c is refreshed every step.

use crate::discretization::body::Body;
use crate::error::Result;
use crate::physics::cell_trigger::CellTrigger;
use crate::physics::reaction::Reaction;
use crate::physics::reaction_laws::ReactionLaw;
use crate::physics::transport::Transport;

/// When the transport's conductances are recomputed from the solid state c.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Conductances {
    /// Only when the caller says so ([`ReactiveTransport::refresh_conductances`]): the
    /// coupled driver does at each mechanical solve.
    AtSolve,
    /// After every step's reaction (when D depends on c and no solve follows).
    EveryStep,
}

/// What one [`ReactiveTransport::step`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// Whether any point reacted by the law's own trigger, on the state after transport.
    pub reacted: bool,
    /// Most transport substeps a species took in this step (1 unless subcycling).
    pub substeps: usize,
}

/// The transported species with an optional reaction, advanced by the fractional step.
#[derive(Clone, Debug)]
pub struct ReactiveTransport<R: ReactionLaw> {
    /// The transported species; species 0 is water (module docs).
    species: Vec<Transport>,
    /// The reaction (None: transport only).
    pub reaction: Option<Reaction<R>>,
    conductances: Conductances,
    /// The cell trigger (`cell_trigger.rs`) and its wet shares; None: the law's own
    /// trigger at each point (the published step).
    cell_trigger: Option<(CellTrigger, Vec<f64>)>,
}

impl<R: ReactionLaw> ReactiveTransport<R> {
    /// Water transport alone, with the reaction (if any).
    pub fn new(water: Transport, reaction: Option<Reaction<R>>, conductances: Conductances) -> Self {
        ReactiveTransport {
            species: vec![water],
            reaction,
            conductances,
            cell_trigger: None,
        }
    }

    /// Reacts by the wet share of each point's cell (`cell_trigger.rs`) from now on.
    pub fn set_cell_trigger(&mut self, trigger: CellTrigger) {
        let n = self.species[0].n_points();
        self.cell_trigger = Some((trigger, vec![0.0; n]));
    }

    /// Adds a transported species (after the ones already there); returns its index.
    /// It must be built on the same body as the water.
    pub fn add_species(&mut self, species: Transport) -> Result<usize> {
        let water = &self.species[0];
        if species.n_points() != water.n_points() || species.step_cost_bonds() != water.step_cost_bonds() {
            return crate::error::input_err("species", "is not transported on the body of the water");
        }
        self.species.push(species);
        Ok(self.species.len() - 1)
    }

    /// Species 0, the water saturation w.
    pub fn water(&self) -> &Transport {
        &self.species[0]
    }

    pub fn water_mut(&mut self) -> &mut Transport {
        &mut self.species[0]
    }

    /// Every transported species, water first.
    pub fn species(&self) -> &[Transport] {
        &self.species
    }

    /// Every transported species, mutable (the list itself is fixed by `add_species`).
    pub fn species_mut(&mut self) -> &mut [Transport] {
        &mut self.species
    }

    /// The values of every species, water first: the `species` of a law's
    /// [`crate::physics::fields::PointFields`].
    pub fn values(&self) -> Vec<&[f64]> {
        self.species.iter().map(|t| t.w()).collect()
    }

    /// One fractional step of length `h` on the solid state `c` (module docs). An error
    /// of the transport (a step above the stable bound) leaves `c` unchanged.
    pub fn step(&mut self, body: &Body, h: f64, c: &mut [f64]) -> Result<StepReport> {
        let mut substeps = 0;
        for t in &mut self.species {
            substeps = substeps.max(t.advance(h, 1)?.substeps_per_step);
        }
        let mut reacted = false;
        if let Some(re) = &self.reaction {
            let w = self.species[0].w();
            if let Some((trigger, chi)) = &mut self.cell_trigger {
                trigger.wet_fractions(w, chi);
                reacted = re.any_reacting_fractions(chi, c);
                re.advance_fractions(h, chi, c)?;
            } else {
                reacted = re.any_reacting(w, c);
                re.advance(h, w, c)?;
            }
            flush_subnormal(c);
            if self.conductances == Conductances::EveryStep {
                self.refresh_conductances(body, c)?;
            }
        }
        Ok(StepReport { reacted, substeps })
    }

    /// Recomputes every species' conductances from `c` (P10).
    pub fn refresh_conductances(&mut self, body: &Body, c: &[f64]) -> Result<()> {
        for t in &mut self.species {
            t.update_properties(body, c)?;
        }
        Ok(())
    }
}

/// Sets values below the smallest normal double to 0.
fn flush_subnormal(c: &mut [f64]) {
    for v in c.iter_mut() {
        if v.abs() < f64::MIN_POSITIVE {
            *v = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subnormal_values_become_zero_and_normal_ones_stay() {
        let mut c = vec![1.0, f64::MIN_POSITIVE, f64::MIN_POSITIVE / 2.0, 5e-324, 0.0, 0.25];
        flush_subnormal(&mut c);
        assert_eq!(c, vec![1.0, f64::MIN_POSITIVE, 0.0, 0.0, 0.0, 0.25]);
    }
}
