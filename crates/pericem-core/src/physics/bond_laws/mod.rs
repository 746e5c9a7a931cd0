//! Bond laws. A bond law maps a bond's current length to its scalar force and tangent,
//! and states its failure limits; the solvers and drivers only see the [`BondLaw`]
//! trait. A new law (softening, rate-dependent, ...) is a new file here with its type,
//! plus its name in [`BondLawName`] and one arm in [`BondLawName::with`]; no solver,
//! driver or binding file changes. Code outside the crate can also run its own law
//! directly ([`crate::model::Model::with_law`], [`crate::drivers::coupled::Coupled::with_laws`]).

mod linear_brittle;

pub use linear_brittle::{LinearBond, LinearBrittle};

use serde::{Deserialize, Serialize};

use crate::discretization::body::Bonds;
use crate::error::Result;
use crate::physics::fields::PointFields;
use crate::physics::properties::{Coefficients, Material};

/// A bond's force acts along the current bond direction e: f = t(r) e. Its tangent is
/// dt/dr e e^T + t/r (I - e e^T) (MODEL.md (P7) for the linear law).
///
/// A law keeps one `Bond` (its per-bond parameters) per bond, in bond order: the solver's
/// bond loops walk that slice alongside the bond list, so a law's per-bond data is one
/// stream with no per-bond bounds checks.
pub trait BondLaw: Send + Sync {
    /// The per-bond parameters the law derives from the point states.
    type Bond: Copy + Send + Sync;
    /// Recompute the per-bond parameters from the point fields (e.g. the bond state as
    /// the mean of its end points' c). Never changes the bond pattern. A bond's force
    /// and tangent scale with its quadrature fraction `bonds.fraction[b]` (the share of
    /// the neighbour's volume it stands for; 1 under point quadrature), its limits do not.
    fn update(&mut self, bonds: &Bonds, horizon: f64, fields: &PointFields);
    /// The per-bond parameters, one per bond of the `Bonds` last given to `update`.
    fn bonds(&self) -> &[Self::Bond];
    /// Scalar force t and its derivative dt/dr of a bond with parameters `p` at current
    /// length `r`.
    fn force(&self, p: &Self::Bond, r: f64) -> (f64, f64);
    /// Stretch at current length `r` relative to the rest length.
    fn stretch(&self, p: &Self::Bond, r: f64) -> f64;
    /// Ratio of the stretch to the limit on its side (tension or compression): a value
    /// above 1 means the bond is beyond its true limit.
    fn overstrain(&self, p: &Self::Bond, r: f64) -> f64;
    /// Typical bond stiffness k [GPa/cm], used to scale penalties and tolerances.
    fn stiffness_scale(&self) -> f64;

    /// Whether the law keeps a per-bond history (internal variables such as the largest
    /// stretch reached) that [`BondLaw::accept`] advances. The drivers compute the bond
    /// lengths for `accept` only when this is true, so a law without history costs
    /// nothing.
    const HAS_HISTORY: bool = false;

    /// Advances the per-bond history to an accepted equilibrium: `lengths[b]` is bond
    /// b's current length and `intact[b]` whether it still carries force. Called once per
    /// accepted equilibrium, never inside Newton iterations, so `force` sees the history
    /// of the last accepted state. The default keeps no history.
    fn accept(&mut self, _lengths: &[f64], _intact: &[bool]) {}
}

/// What a specification gives a bond law to build it.
#[derive(Clone, Copy, Debug)]
pub struct BondLawInputs<'a> {
    pub material: &'a Material,
    pub coefficients: &'a Coefficients,
    /// Whether the tension and the compression limits are active.
    pub tension_limit: bool,
    pub compression_limit: bool,
    pub bonds: &'a Bonds,
    pub horizon: f64,
    pub fields: PointFields<'a>,
}

/// A bond law a specification can name and build.
pub trait FromInputs: BondLaw + Clone + Sized + 'static {
    fn from_inputs(inputs: &BondLawInputs) -> Result<Self>;
}

/// The bond laws a specification can name (the problem's `"bond_law"`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BondLawName {
    /// The published law: linear elastic, brittle (MODEL.md (P2)-(P6)).
    #[default]
    LinearBrittle,
}

/// Code generic over the bond law, to be run with the law a specification names.
pub trait WithBondLaw {
    type Output;
    fn call<L: FromInputs>(self) -> Self::Output;
}

impl BondLawName {
    /// Runs `code` with the named law's type: the one place a name becomes a type.
    pub fn with<V: WithBondLaw>(self, code: V) -> V::Output {
        match self {
            BondLawName::LinearBrittle => code.call::<LinearBrittle>(),
        }
    }
}
