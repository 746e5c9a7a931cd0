//! The coupling driver (MODEL.md section 7): nested fractional steps of transport and
//! quasi-static mechanics, with the failure-time detectors of SCENARIOS.md C.
//!
//! One cycle of length m dt: (1) m half steps of dt/2 of transport then reaction (Lie
//! splitting within each half step) with the displacement held; (2) properties from the
//! new c, the load of this cycle, and one equilibrium solve with the breakage schedule;
//! fracture-driven infiltration holds points that lost half of their bonds at w = 1;
//! transport then uses the new current bond lengths; (3) m more half steps. m = 0 is a
//! purely mechanical load step. Each half step is [`ReactiveTransport::step`], the one
//! fractional step the transport-only runs take too.
//!
//! The driver is generic over the bond law and the reaction law (`Coupled<L, R>`):
//! [`run_coupled`] builds the laws the specification names; [`Coupled::with_laws`] and
//! [`run_built`] run laws defined elsewhere (`tests/custom_laws.rs`).
//!
//! Decisions:
//! - A solve is skipped when it provably changes nothing: no point reacted since the
//!   last solve (so no property changed; whether a point reacts is the reaction law's
//!   own trigger, `ReactionLaw::reacting`), the load factor is the same, and no bond broke
//!   or point was newly held. The equilibrium is then the previous one.
//! - t_f is the time of the first solve that ends with a broken bond; t_F the time of the
//!   first solve with no force-controlled equilibrium: Newton failure after the full
//!   schedule, a non-positive pivot of the constrained tangent, or a slider displacement
//!   beyond `slider_bound`. Which one fired is recorded. A run that reaches t_max
//!   without failing is censored; no failure time is invented for it.

use serde::{Deserialize, Serialize};

use crate::discretization::body::Body;
use crate::discretization::cut_cells::CutCells;
use crate::discretization::geometry::{Shape, P2};
use crate::discretization::probes::{probe_bonds, probe_region_integral};
use crate::discretization::source_regions::region_source_integrals;
use crate::drivers::first_crack::FirstCrack;
use crate::drivers::reactive_transport::{Conductances, ReactiveTransport};
use crate::error::{input_err, PericemError, Result};
use crate::memory;
use crate::model::{Model, ProblemSpec};
use crate::physics::bond_laws::{BondLaw, BondLawInputs, FromInputs, LinearBrittle, WithBondLaw};
use crate::physics::cell_trigger::CellTrigger;
use crate::physics::measures::equivalent_crack_length;
use crate::physics::reaction::Reaction;
use crate::physics::reaction_laws::{FromMaterial, ReactionLaw, ReactionLawName, StepTrigger, WithReactionLaw};
use crate::physics::transport::{SteppingPolicy, Transport};
use crate::solvers::breakage::EquilibriumReport;
use crate::solvers::mechanics::SolveFailure;
use crate::solvers::stability::{equilibrium, SoftMode};

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransportOptions {
    /// Transport step dt [yr]; a cycle is m dt.
    pub dt: f64,
    /// m: half steps of dt/2 before and after each solve.
    pub half_steps: usize,
    /// Points held at w = 1 (water sources).
    #[serde(default)]
    pub sources: Vec<Shape>,
    /// Points that never react (e.g. the column's flaw: water, not paste).
    #[serde(default)]
    pub non_reacting: Vec<Shape>,
    /// Fracture-driven infiltration (MODEL.md section 6).
    #[serde(default = "yes")]
    pub infiltration: bool,
    /// The sources as physical regions (`source_regions.rs`): each free point receives
    /// the water of the part of every source shape (clipped by the body) inside its
    /// horizon, exactly, and the source points' bonds carry none. `false` (the
    /// published rule): the points a source selects are held at w = 1 and conduct
    /// through their bonds.
    #[serde(default)]
    pub sources_as_regions: bool,
    /// Cut cells at the source regions' edges (`cut_cells.rs`; needs
    /// `sources_as_regions`, disk sources and a rectangular body): the paste points
    /// beside a disk own the paste between their cells and the disk and none of the
    /// disk, in their volumes, their bonds' fractions, their source integrals (the
    /// cell's mean) and, with `cell_trigger`, their cells.
    #[serde(default)]
    pub cut_cells: bool,
    /// Probe points [cm] (`discretization/probes.rs`): virtual paste points that take
    /// water from the field and give none; the outcome records the first time each
    /// reaches w = 1/2 (`CoupledOutcome::probe_wetting`). They change nothing else.
    #[serde(default)]
    pub probes: Vec<P2>,
    /// React by the wet share of each point's cell (`cell_trigger.rs`) instead of the
    /// step at the point (false, the published trigger). Needs the published reaction
    /// law (its rate on wet paste, K(c), times the share).
    #[serde(default)]
    pub cell_trigger: bool,
    /// The damage at which a point becomes exposed (held at w = 1), in (0, 1]; the
    /// published rule is 1/2 ("lost at least half of its initial bonds").
    #[serde(default = "one_half")]
    pub infiltration_damage: f64,
    /// Subcycle a dt above the stable bound (true) or refuse it (false).
    #[serde(default)]
    pub subcycle: bool,
    /// The reaction law by name (default: the published step trigger at w = 1/2).
    #[serde(default)]
    pub reaction_law: ReactionLawName,
}

/// The source regions' points and integrals (`source_regions.rs`), several regions
/// merged: a point inside any is inside, and the others' integrals add.
fn merged_region_sources(body: &Body, sources: &[Shape], body_shape: &Shape) -> (Vec<u32>, Vec<(u32, f64)>) {
    let mut inside = std::collections::BTreeSet::new();
    let mut sum = std::collections::BTreeMap::new();
    for s in sources {
        let (i, g) = region_source_integrals(body, s, body_shape);
        inside.extend(i);
        for (p, v) in g {
            *sum.entry(p).or_insert(0.0) += v;
        }
    }
    let integrals = sum.into_iter().filter(|(p, _)| !inside.contains(p)).collect();
    (inside.into_iter().collect(), integrals)
}

fn yes() -> bool {
    true
}

fn one_half() -> f64 {
    0.5
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunOptions {
    /// Stop at this time [yr] (censoring time).
    pub t_max: f64,
    /// Load factor of cycle k is `load_start + k * load_increment` (0: constant load).
    #[serde(default)]
    pub load_start: f64,
    #[serde(default)]
    pub load_increment: f64,
    /// Stop after this many cycles (None: until t_max or failure).
    #[serde(default)]
    pub max_cycles: Option<usize>,
    /// Slider runaway bound [cm] on |slider position|.
    #[serde(default = "default_slider_bound")]
    pub slider_bound: f64,
    /// Stop at total failure (true) or continue recording (false).
    #[serde(default = "yes")]
    pub stop_at_failure: bool,
    /// Times at which full fields are kept (nearest cycle end).
    #[serde(default)]
    pub snapshot_times: Vec<f64>,
    /// Also keep full fields every this many cycles (e.g. for a PVD series).
    #[serde(default)]
    pub snapshot_every_cycles: Option<usize>,
    /// Keep the per-cycle records (reactions, load, broken count).
    #[serde(default)]
    pub record_cycles: bool,
    /// First cracking as cracks of these lengths [cm]: the time the equivalent crack
    /// length first reaches each (`first_crack.rs`; `CoupledOutcome::t_crack`, in the
    /// same order). Empty (the default): not measured, no cost.
    #[serde(default)]
    pub crack_lengths: Vec<f64>,
    /// Keep the event snapshots (first breakage, the last equilibrium and the failure
    /// state) even without requested times, and the final state of a censored run.
    #[serde(default)]
    pub keep_fields: bool,
}

fn default_slider_bound() -> f64 {
    0.1
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoupledSpec {
    pub problem: ProblemSpec,
    pub transport: TransportOptions,
    pub run: RunOptions,
}

/// Most transport half steps (`dt / 2` each) one coupled run may take, counted to
/// `t_max` or over `max_cycles` cycles, whichever ends first: 1e9 is hours of transport
/// on the nominal column (the deck's ranges are far tighter), so the bound refuses
/// only a mistyped `dt` or `t_max` (1e9 yr at dt = 1e-3 yr would need 2e12).
pub const MAX_HALF_STEPS: f64 = 1.0e9;

/// Most coupling cycles one run may take (each is a mechanical solve).
pub const MAX_CYCLES: f64 = 1.0e8;

/// Most requested snapshot times.
pub const MAX_SNAPSHOT_TIMES: usize = 100_000;

/// Most requested crack lengths (`RunOptions::crack_lengths`).
pub const MAX_CRACK_LENGTHS: usize = 100;

impl TransportOptions {
    /// Checks `dt` (finite, > 0), `half_steps` (at most [`MAX_HALF_STEPS`]),
    /// `infiltration_damage` (in (0, 1]) and the source and non-reacting regions (fields
    /// `transport.<name>`).
    pub fn validate(&self) -> Result<()> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return input_err("transport.dt", format!("must be > 0 yr, got {}", self.dt));
        }
        if self.half_steps as f64 > MAX_HALF_STEPS {
            return input_err(
                "transport.half_steps",
                format!("must be in [0, {MAX_HALF_STEPS:e}], got {}", self.half_steps),
            );
        }
        if !(self.infiltration_damage > 0.0 && self.infiltration_damage <= 1.0) {
            return input_err(
                "transport.infiltration_damage",
                format!("must be in (0, 1], got {}", self.infiltration_damage),
            );
        }
        for (k, r) in self.sources.iter().enumerate() {
            r.validate(&format!("transport.sources[{k}]"))?;
        }
        for (k, r) in self.non_reacting.iter().enumerate() {
            r.validate(&format!("transport.non_reacting[{k}]"))?;
        }
        Ok(())
    }
}

impl RunOptions {
    /// Checks the run's own fields (`run.<name>`): a finite `t_max >= 0`, finite load
    /// factors, a finite `slider_bound > 0`, finite snapshot times `>= 0` (at most
    /// [`MAX_SNAPSHOT_TIMES`]).
    pub fn validate(&self) -> Result<()> {
        if !(self.t_max.is_finite() && self.t_max >= 0.0) {
            return input_err("run.t_max", format!("must be >= 0 yr, got {}", self.t_max));
        }
        for (name, v) in [
            ("run.load_start", self.load_start),
            ("run.load_increment", self.load_increment),
        ] {
            if !v.is_finite() {
                return input_err(name, format!("must be finite, got {v}"));
            }
        }
        if !(self.slider_bound.is_finite() && self.slider_bound > 0.0) {
            return input_err(
                "run.slider_bound",
                format!("must be finite and > 0 cm, got {}", self.slider_bound),
            );
        }
        if self.snapshot_times.len() > MAX_SNAPSHOT_TIMES {
            return input_err(
                "run.snapshot_times",
                format!(
                    "lists {} times; at most {MAX_SNAPSHOT_TIMES}",
                    self.snapshot_times.len()
                ),
            );
        }
        if self.crack_lengths.len() > MAX_CRACK_LENGTHS {
            return input_err(
                "run.crack_lengths",
                format!(
                    "lists {} lengths; at most {MAX_CRACK_LENGTHS}",
                    self.crack_lengths.len()
                ),
            );
        }
        for (k, &l) in self.crack_lengths.iter().enumerate() {
            if !(l.is_finite() && l > 0.0) {
                return input_err(
                    &format!("run.crack_lengths[{k}]"),
                    format!("must be finite and > 0 cm, got {l}"),
                );
            }
        }
        for (k, &t) in self.snapshot_times.iter().enumerate() {
            if !(t.is_finite() && t >= 0.0) {
                return input_err(
                    &format!("run.snapshot_times[{k}]"),
                    format!("must be finite and >= 0 yr, got {t}"),
                );
            }
        }
        Ok(())
    }
}

impl CoupledSpec {
    /// Checks the problem, the transport and run options, and the run's length: the
    /// cycles (to `t_max` or `max_cycles`, whichever ends first; `max_cycles` is
    /// required when `half_steps = 0`) at most [`MAX_CYCLES`] and their transport half
    /// steps at most [`MAX_HALF_STEPS`], so that no mistyped number runs for days.
    pub fn validate(&self) -> Result<()> {
        let (t, r) = (&self.transport, &self.run);
        t.validate()?;
        r.validate()?;
        let cycle_len = t.half_steps as f64 * t.dt;
        let cycles = match (cycle_len > 0.0, r.max_cycles) {
            (true, Some(m)) => (r.t_max / cycle_len).ceil().min(m as f64),
            (true, None) => (r.t_max / cycle_len).ceil(),
            (false, Some(m)) => m as f64,
            (false, None) => {
                return input_err(
                    "run.max_cycles",
                    "required when transport.half_steps = 0 (pure mechanics)",
                )
            }
        };
        if cycles > MAX_CYCLES {
            return input_err(
                "run.t_max",
                format!("{} yr in cycles of {cycle_len} yr (or max_cycles) makes {cycles:.3e} cycles; the limit is {MAX_CYCLES:e}", r.t_max),
            );
        }
        let half_steps = 2.0 * t.half_steps as f64 * cycles;
        if half_steps > MAX_HALF_STEPS {
            return input_err(
                "transport.dt",
                format!(
                    "{} yr to t_max = {} yr (or over max_cycles) makes {half_steps:.3e} transport half steps; the limit is {MAX_HALF_STEPS:e}",
                    t.dt, r.t_max
                ),
            );
        }
        self.problem.validate()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureCriterion {
    NoConvergence,
    NotPositiveDefinite,
    NonFinite,
    SliderRunaway,
}

impl From<SolveFailure> for FailureCriterion {
    fn from(f: SolveFailure) -> Self {
        match f {
            SolveFailure::NoConvergence => FailureCriterion::NoConvergence,
            SolveFailure::NotPositiveDefinite => FailureCriterion::NotPositiveDefinite,
            SolveFailure::NonFinite => FailureCriterion::NonFinite,
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct Snapshot {
    pub label: String,
    pub time: f64,
    pub u: Vec<P2>,
    pub w: Vec<f64>,
    pub c: Vec<f64>,
    pub intact: Vec<bool>,
}

#[derive(Clone, Debug, Serialize)]
pub struct CycleRecord {
    pub time: f64,
    pub load_factor: f64,
    pub reactions: Vec<P2>,
    pub sliders: Vec<f64>,
    pub broken: usize,
    /// This cycle's equilibrium work: breakage rounds, of them linear predictions, full
    /// Newton solves and their iterations (all 0 for a skipped solve).
    pub rounds: usize,
    pub predictions: usize,
    pub solves: usize,
    pub newton_iterations: usize,
    /// The equivalent crack length at this cycle's equilibrium [cm]
    /// (`measures::equivalent_crack_length`).
    pub crack_length: f64,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct RunStats {
    pub cycles: usize,
    pub solves: usize,
    pub skipped_solves: usize,
    pub newton_iterations: usize,
    pub breakage_rounds: usize,
    pub bonds_broken: usize,
    pub factorizations: usize,
    /// Profile of the mechanics: bond-loop evaluations (with the tangent), seconds in
    /// them, in numeric factorizations and in triangular solves (count), the factor's
    /// entries, unknowns and mechanical bonds (for the lower bound of the benchmark).
    pub evaluations: usize,
    pub hessian_evaluations: usize,
    pub assembly_s: f64,
    pub factorization_s: f64,
    pub triangular_solves: usize,
    /// Columns those passes solved (a Woodbury pass solves several at once).
    pub solve_columns: usize,
    pub solve_s: f64,
    pub factor_nnz: usize,
    pub unknowns: usize,
    pub bonds: usize,
    pub pcg_iterations: usize,
    /// Points held because breakage left them weakly bonded (`weak_point_bonds`).
    pub weak_holds: usize,
    /// Local lattice mechanisms stabilized (not failures), and their points.
    pub local_modes: usize,
    pub stabilized_points: usize,
    pub transport_s: f64,
    pub mechanics_s: f64,
    pub wall_s: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct CoupledOutcome {
    pub t_f: Option<f64>,
    /// The time each of `RunOptions::crack_lengths` was first reached (None: not before
    /// the run ended).
    pub t_crack: Vec<Option<f64>>,
    /// The first time each of `TransportOptions::probes` reached w = 1/2 (None: not
    /// before the run ended).
    pub probe_wetting: Vec<Option<f64>>,
    pub t_failure: Option<f64>,
    pub criterion: Option<FailureCriterion>,
    pub censored: bool,
    /// Bonds broken by the preload alone (must be 0 for the column).
    pub preload_broken: usize,
    pub stats: RunStats,
    pub cycles: Vec<CycleRecord>,
    pub snapshots: Vec<Snapshot>,
    /// For a loss of positive definiteness: the mode that went soft (`stability.rs`).
    pub failure_mode: Option<SoftMode>,
}

/// A coupled simulation with bond law `L` and reaction law `R`: the model, the transport
/// and reaction state (advanced by the fractional step that transport-only runs take
/// too), and the clock.
pub struct Coupled<L: BondLaw = LinearBrittle, R: ReactionLaw = StepTrigger> {
    pub model: Model<L>,
    pub reactive: ReactiveTransport<R>,
    pub time: f64,
    opts: TransportOptions,
    initial_bonds: Vec<f64>,
    intact_buf: Vec<f64>,
    work: Vec<(f64, u32)>,
    /// A point reacted after the last solve: the next solve is needed.
    reaction_pending: bool,
}

impl<L: FromInputs, R: FromMaterial> Coupled<L, R> {
    /// The simulation of a specification with laws `L` and `R` built from it.
    pub fn named(spec: &CoupledSpec) -> Result<Coupled<L, R>> {
        let reaction_law = R::from_material(&spec.problem.material)?;
        Self::with_laws(spec, L::from_inputs, reaction_law)
    }
}

impl<L: BondLaw, R: ReactionLaw> Coupled<L, R> {
    /// The simulation of a specification with a bond law that `make_law` builds from
    /// the specification's inputs and the given reaction law (how code outside the
    /// crate runs laws of its own; [`CoupledSpec::validate`] first).
    pub fn with_laws(
        spec: &CoupledSpec,
        make_law: impl FnOnce(&BondLawInputs) -> Result<L>,
        reaction_law: R,
    ) -> Result<Coupled<L, R>> {
        spec.validate()?;
        let t = &spec.transport;
        let model = Model::with_law(&spec.problem, make_law)?;
        let body = &model.body;
        let mut transport = Transport::from_material(body, &spec.problem.material, &spec.problem.coefficients)?;
        if t.subcycle {
            transport.set_policy(SteppingPolicy::Subcycle { safety: 1.0 })?;
        }
        let mut reaction = Reaction::new(reaction_law, body.n_points());
        // the sources' points: water, held, and out of the cell trigger's stencils
        let mut inside_sources = vec![false; body.n_points()];
        for s in &t.sources {
            for p in body.select(s) {
                transport.hold(p as usize)?;
                inside_sources[p as usize] = true;
            }
        }
        if t.cut_cells && !t.sources_as_regions {
            return input_err("transport.cut_cells", "needs sources_as_regions = true");
        }
        let mut cuts = None;
        if t.sources_as_regions && !t.sources.is_empty() {
            let (inside, mut integrals) = merged_region_sources(body, &t.sources, &spec.problem.body.shape);
            if t.cut_cells {
                let shape = &spec.problem.body.shape;
                let c = CutCells::from_sources(body, &t.sources, shape, &inside_sources)?;
                let cut = c.transport_inputs(body, spec.problem.body.quadrature, &mut integrals, &t.sources, shape);
                transport.set_region_source(&inside, integrals)?;
                transport.set_cut_cells(&cut.volumes, &cut.fractions)?;
                cuts = Some(c);
            } else {
                transport.set_region_source(&inside, integrals)?;
            }
        }
        if !t.probes.is_empty() {
            let shape = &spec.problem.body.shape;
            let (skip, regions): (Vec<bool>, &[Shape]) = if t.sources_as_regions {
                (inside_sources.clone(), &t.sources)
            } else {
                (vec![false; body.n_points()], &[])
            };
            let q = spec.problem.body.quadrature;
            let probes: Vec<_> = t
                .probes
                .iter()
                .map(|&x| {
                    (
                        probe_bonds(body, q, cuts.as_ref(), &skip, x),
                        probe_region_integral(body, regions, shape, x),
                    )
                })
                .collect();
            transport.set_probes(&probes)?;
        }
        for s in &t.non_reacting {
            for p in body.select(s) {
                reaction.set_non_reacting(p as usize)?;
            }
        }
        transport.update_properties(body, &model.c)?;
        let mut initial_bonds = vec![0.0f64; body.n_points()];
        for b in 0..body.bonds.len() {
            if model.mechanics.mech_bond()[b] {
                let f = body.bonds.fraction[b];
                initial_bonds[body.bonds.i[b] as usize] += f;
                initial_bonds[body.bonds.j[b] as usize] += f;
            }
        }
        let n = body.n_points();
        let mut reactive = ReactiveTransport::new(transport, Some(reaction), Conductances::AtSolve);
        if t.cell_trigger {
            // held source points own their cells, which tile the paste's up to them;
            // a source region's edge cuts the paste cells instead
            let clip: &[Shape] = if t.sources_as_regions && cuts.is_none() {
                &t.sources
            } else {
                &[]
            };
            let mut trigger = CellTrigger::new(body, &spec.problem.body.shape, clip, &inside_sources)?;
            if let Some(c) = &cuts {
                trigger.set_cut_cells(body, &spec.problem.body.shape, c);
            }
            reactive.set_cell_trigger(trigger);
        }
        Ok(Coupled {
            model,
            reactive,
            time: 0.0,
            opts: t.clone(),
            initial_bonds,
            intact_buf: vec![0.0; n],
            work: Vec::new(),
            reaction_pending: false,
        })
    }

    /// The transport's refusal of a half step, restated in the coupled spec's own terms:
    /// the user sets `transport.dt`, and the refused step is `dt / 2`.
    #[cold]
    fn unstable_step(&self, e: PericemError, h: f64) -> PericemError {
        match e {
            PericemError::Input { ref field, .. } if field == "dt" => {
                let bound = self.reactive.water().stable_dt();
                PericemError::Input {
                    field: "transport.dt".into(),
                    message: format!(
                        "{} yr gives transport half steps of {h} yr, above the stable explicit step \
                         {bound:.4e} yr at t = {:.4} yr (the bound falls with the lattice spacing \
                         squared, and as degraded paste raises D); use a transport.dt below {:.4e} yr (the \
                         bound now; it can fall further), or transport.subcycle = true to split \
                         each half step as needed",
                        self.opts.dt,
                        self.time,
                        2.0 * bound
                    ),
                }
            }
            other => other,
        }
    }

    /// m half steps of transport and reaction; returns whether any point reacted.
    fn half_cycle(&mut self) -> Result<bool> {
        let h = 0.5 * self.opts.dt;
        let mut reacted = false;
        for _ in 0..self.opts.half_steps {
            match self.reactive.step(&self.model.body, h, &mut self.model.c) {
                Ok(step) => reacted |= step.reacted,
                Err(e) => return Err(self.unstable_step(e, h)),
            }
            self.time += h;
        }
        Ok(reacted)
    }

    /// Properties from c, equilibrium with breakage, infiltration, current lengths.
    fn solve(&mut self, lambda: f64) -> Result<EquilibriumReport> {
        let m = &mut self.model;
        m.update_bond_law(&self.reactive.values());
        self.reactive.refresh_conductances(&m.body, &m.c)?;
        let before = m.mechanics.broken_count();
        let rep = equilibrium(
            &mut m.mechanics,
            &m.body,
            lambda,
            m.fracture,
            &m.spec_breakage,
            &mut self.work,
        );
        if self.opts.infiltration && m.mechanics.broken_count() > before {
            self.intact_buf.iter_mut().for_each(|v| *v = 0.0);
            let b = &m.body.bonds;
            for k in 0..b.len() {
                if m.mechanics.intact()[k] {
                    self.intact_buf[b.i[k] as usize] += b.fraction[k];
                    self.intact_buf[b.j[k] as usize] += b.fraction[k];
                }
            }
            for p in crate::physics::reaction::exposed_points(
                &self.intact_buf,
                &self.initial_bonds,
                self.opts.infiltration_damage,
            )? {
                if !self.reactive.water().is_held(p as usize) {
                    self.reactive.water_mut().hold(p as usize)?;
                }
            }
        }
        if rep.failure.is_none() {
            m.accept_equilibrium();
            for t in self.reactive.species_mut() {
                t.set_lengths(&m.body, m.mechanics.u())?;
            }
        }
        Ok(rep)
    }

    /// The equivalent crack length of the state now [cm].
    fn crack_length(&self) -> f64 {
        let m = &self.model;
        equivalent_crack_length(&m.body, m.mechanics.mech_bond(), m.mechanics.intact())
    }

    /// A copy of the fields now (fallibly allocated: a long run that keeps many
    /// snapshots ends with `OutOfMemory`, not an abort).
    fn snapshot(&self, label: &str) -> Result<Snapshot> {
        let what = "a field snapshot";
        Ok(Snapshot {
            label: label.to_string(),
            time: self.time,
            u: memory::collect(what, self.model.mechanics.u().iter().copied())?,
            w: memory::collect(what, self.reactive.water().w().iter().copied())?,
            c: memory::collect(what, self.model.c.iter().copied())?,
            intact: memory::collect(what, self.model.mechanics.intact().iter().copied())?,
        })
    }
}

/// Runs a coupled simulation to t_max, failure or the cycle limit, with the bond and
/// reaction laws the specification names.
pub fn run_coupled(spec: &CoupledSpec) -> Result<CoupledOutcome> {
    spec.problem.bond_law.with(WithBond { spec })
}

struct WithBond<'a> {
    spec: &'a CoupledSpec,
}

impl WithBondLaw for WithBond<'_> {
    type Output = Result<CoupledOutcome>;
    fn call<L: FromInputs>(self) -> Self::Output {
        self.spec.transport.reaction_law.with(WithBoth::<L> {
            spec: self.spec,
            bond_law: std::marker::PhantomData,
        })
    }
}

struct WithBoth<'a, L> {
    spec: &'a CoupledSpec,
    bond_law: std::marker::PhantomData<L>,
}

impl<L: FromInputs> WithReactionLaw for WithBoth<'_, L> {
    type Output = Result<CoupledOutcome>;
    fn call<R: FromMaterial>(self) -> Self::Output {
        let t0 = std::time::Instant::now();
        run(Coupled::<L, R>::named(self.spec)?, self.spec, t0)
    }
}

/// Runs a built simulation of `spec` (any laws) to t_max, failure or the cycle limit.
pub fn run_built<L: BondLaw, R: ReactionLaw>(sim: Coupled<L, R>, spec: &CoupledSpec) -> Result<CoupledOutcome> {
    run(sim, spec, std::time::Instant::now())
}

fn run<L: BondLaw, R: ReactionLaw>(
    mut sim: Coupled<L, R>,
    spec: &CoupledSpec,
    t0: std::time::Instant,
) -> Result<CoupledOutcome> {
    let ro = &spec.run;
    let mut stats = RunStats::default();
    let mut out = CoupledOutcome {
        t_f: None,
        t_crack: Vec::new(),
        probe_wetting: Vec::new(),
        t_failure: None,
        criterion: None,
        censored: false,
        preload_broken: 0,
        stats: RunStats::default(),
        cycles: Vec::new(),
        snapshots: Vec::new(),
        failure_mode: None,
    };
    // fields are copied only when the caller asked for any: a study run allocates none
    let keep_fields = ro.keep_fields || !ro.snapshot_times.is_empty() || ro.snapshot_every_cycles.is_some();
    let mut snaps: Vec<f64> = ro.snapshot_times.clone();
    snaps.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let mut next_snap = 0;
    let cycle_len = spec.transport.half_steps as f64 * spec.transport.dt;
    // preload (cycle 0 load) at t = 0
    let mut lambda = ro.load_start;
    let tm = std::time::Instant::now();
    let rep = sim.solve(lambda)?;
    stats.mechanics_s += tm.elapsed().as_secs_f64();
    stats.solves += rep.solves;
    stats.newton_iterations += rep.newton_iterations;
    out.preload_broken = sim.model.mechanics.broken_count();
    // the crack length is read only where it is asked for (a length, or the cycle table)
    let measure_crack = !ro.crack_lengths.is_empty() || ro.record_cycles;
    let mut first_crack = FirstCrack::new(&ro.crack_lengths);
    let mut crack_length = 0.0;
    if measure_crack && rep.failure.is_none() {
        crack_length = first_crack.observe(0.0, out.preload_broken, || sim.crack_length());
    }
    if out.preload_broken > 0 {
        out.t_f = Some(0.0);
        if keep_fields {
            memory::push(
                &mut out.snapshots,
                "the field snapshots",
                sim.snapshot("first_breakage")?,
            )?;
        }
    }
    if let Some(f) = rep.failure {
        out.t_failure = Some(0.0);
        out.criterion = Some(f.into());
    }
    let mut last_good = if keep_fields {
        Some(sim.snapshot("last_equilibrium")?)
    } else {
        None
    };
    let mut cycle = 0usize;
    while out.criterion.is_none() || !ro.stop_at_failure {
        if let Some(mc) = ro.max_cycles {
            if cycle >= mc {
                break;
            }
        }
        if cycle_len > 0.0 && sim.time + 0.5 * cycle_len > ro.t_max + 1e-12 {
            break;
        }
        if cycle_len == 0.0 && ro.max_cycles.is_none() {
            return input_err(
                "run.max_cycles",
                "required when transport.half_steps = 0 (pure mechanics)",
            );
        }
        cycle += 1;
        let tt = std::time::Instant::now();
        let reacted1 = sim.half_cycle()?;
        stats.transport_s += tt.elapsed().as_secs_f64();
        let new_lambda = ro.load_start + cycle as f64 * ro.load_increment;
        let must_solve = reacted1 || new_lambda != lambda || sim.reaction_pending;
        lambda = new_lambda;
        let mut work = (0usize, 0usize, 0usize, 0usize);
        if must_solve {
            let tm = std::time::Instant::now();
            let before = sim.model.mechanics.broken_count();
            let mut rep = sim.solve(lambda)?;
            stats.mechanics_s += tm.elapsed().as_secs_f64();
            stats.solves += rep.solves;
            stats.newton_iterations += rep.newton_iterations;
            stats.breakage_rounds += rep.rounds;
            work = (rep.rounds, rep.predictions, rep.solves, rep.newton_iterations);
            stats.local_modes += rep.local_modes;
            stats.stabilized_points += rep.stabilized_points;
            let broken = sim.model.mechanics.broken_count();
            sim.reaction_pending = false;
            if broken > 0 && out.t_f.is_none() {
                out.t_f = Some(sim.time);
                if keep_fields {
                    memory::push(
                        &mut out.snapshots,
                        "the field snapshots",
                        sim.snapshot("first_breakage")?,
                    )?;
                }
            }
            let runaway = sim.model.mechanics.sliders().iter().any(|s| s.abs() > ro.slider_bound);
            let failure = rep.failure.map(FailureCriterion::from).or(if runaway {
                Some(FailureCriterion::SliderRunaway)
            } else {
                None
            });
            if let Some(f) = failure {
                if out.criterion.is_none() {
                    out.t_failure = Some(sim.time);
                    out.criterion = Some(f);
                    out.failure_mode = rep.soft_mode.take();
                    if let Some(g) = last_good.take() {
                        memory::push(&mut out.snapshots, "the field snapshots", g)?;
                        memory::push(&mut out.snapshots, "the field snapshots", sim.snapshot("failure")?)?;
                    }
                }
                if ro.stop_at_failure {
                    break;
                }
            } else {
                if measure_crack {
                    crack_length = first_crack.observe(sim.time, broken, || sim.crack_length());
                }
                if keep_fields && (broken != before || next_snap < snaps.len()) {
                    last_good = Some(sim.snapshot("last_equilibrium")?);
                }
            }
        } else {
            stats.skipped_solves += 1;
            if measure_crack && out.criterion.is_none() {
                // the equilibrium is unchanged: the same length, known at a later time
                let broken = sim.model.mechanics.broken_count();
                crack_length = first_crack.observe(sim.time, broken, || sim.crack_length());
            }
        }
        let tt = std::time::Instant::now();
        let reacted2 = sim.half_cycle()?;
        stats.transport_s += tt.elapsed().as_secs_f64();
        sim.reaction_pending = reacted2;
        if ro.record_cycles {
            memory::reserve(&mut out.cycles, "the cycle records", 1)?;
            out.cycles.push(CycleRecord {
                time: sim.time,
                load_factor: lambda,
                reactions: sim.model.mechanics.constraint_forces(&sim.model.body, lambda),
                sliders: sim.model.mechanics.sliders().to_vec(),
                broken: sim.model.mechanics.broken_count(),
                rounds: work.0,
                predictions: work.1,
                solves: work.2,
                newton_iterations: work.3,
                crack_length,
            });
        }
        if let Some(k) = ro.snapshot_every_cycles {
            if k > 0 && cycle.is_multiple_of(k) {
                memory::push(
                    &mut out.snapshots,
                    "the field snapshots",
                    sim.snapshot(&format!("cycle={cycle}"))?,
                )?;
            }
        }
        while next_snap < snaps.len() && sim.time + 1e-12 >= snaps[next_snap] {
            memory::push(
                &mut out.snapshots,
                "the field snapshots",
                sim.snapshot(&format!("t={}", snaps[next_snap]))?,
            )?;
            next_snap += 1;
        }
    }
    out.censored = out.criterion.is_none();
    // the final state of a censored run, only on explicit request: a run that asked for
    // times or a cycle interval gets exactly those (and the events)
    if ro.keep_fields && out.censored {
        memory::push(&mut out.snapshots, "the field snapshots", sim.snapshot("final")?)?;
    }
    out.t_crack = first_crack.times().to_vec();
    out.probe_wetting = sim.reactive.water().probe_wetting().to_vec();
    stats.cycles = cycle;
    stats.bonds_broken = sim.model.mechanics.broken_count();
    stats.factorizations = sim.model.mechanics.n_factorizations();
    stats.pcg_iterations = sim.model.mechanics.n_pcg_iterations();
    stats.weak_holds = sim.model.mechanics.n_weak_holds();
    {
        let m = &sim.model.mechanics;
        let (fs, ns, ss, nnz) = m.solver_profile();
        stats.evaluations = m.n_evaluations();
        stats.hessian_evaluations = m.n_hessian_evaluations();
        stats.assembly_s = m.assembly_seconds();
        stats.factorization_s = fs;
        stats.triangular_solves = ns;
        stats.solve_columns = m.n_solve_columns();
        stats.solve_s = ss;
        stats.factor_nnz = nnz;
        stats.unknowns = m.n_unknowns();
        stats.bonds = sim.model.body.bonds.len();
    }
    stats.wall_s = t0.elapsed().as_secs_f64();
    out.stats = stats;
    Ok(out)
}
