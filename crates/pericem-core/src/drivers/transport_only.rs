//! Transport-only runs (A7, A8, conservation checks): water diffusion (P9)-(P10) with
//! optional portlandite dissolution (P11), no mechanics. The step is the coupled
//! column's own fractional step ([`crate::drivers::reactive_transport`]), so A7 and A8
//! verify the code the column runs.
//!
//! A run takes a [`TransportSpec`] (as JSON, unknown fields refused) and returns a
//! [`TransportOutcome`] of flat arrays (the Python wrapper `pericem.transport` reshapes
//! them).
//!
//! Decisions (documented):
//! - Output times. The run visits the requested `times` in order (increasing, `>= 0`);
//!   each interval `T` between consecutive output times (the first from `t = 0`) is
//!   covered by `m = ceil(T / dt)` equal steps of `T / m <= dt`, so every snapshot is
//!   taken exactly at its time and no step exceeds the requested `dt`. A time equal to
//!   the previous one takes no step.
//! - Stability. With `policy = "refuse"` a `dt` above the stable explicit step of the
//!   initial state (`Transport::stable_dt`, 1 / max row sum of the free points) is an
//!   error (a `ValueError` naming `dt` and the bound) before anything runs. When `D`
//!   grows with degradation (`dD > 0`) the bound shrinks as `c` falls; a step that
//!   becomes unstable during the run is refused by the core's own check (again naming
//!   `dt` and the bound), never taken. `policy = "subcycle"` instead splits each step
//!   into the fewest equal transport substeps within the current bound (safety 1, which
//!   already keeps the discrete maximum principle, see `transport.rs`).
//! - Fractional steps. One step of length `h` is [`ReactiveTransport::step`]: transport
//!   (P9) over `h` (possibly subcycled), then, with `reaction = true`, (P11) over `h`
//!   with the rate frozen at the new `w` and the current `c`, then the conductances
//!   from the new `c` (P10) when `D` depends on `c` ([`Conductances::EveryStep`]: there
//!   is no mechanical solve to refresh them at). This is the first-order (Lie)
//!   splitting of MODEL.md section 7 without the mechanical solve.
//! - Boundary conditions. Every point inside a source region is held at that source's
//!   value from `t = 0` (a later source in the list wins where regions overlap); all
//!   other points start at `initial_w`, or at the `w` of the last `initial` region that
//!   contains them; the remaining surface is impermeable. A source
//!   region that selects no point is an error (it would silently do nothing).
//! - Initial state `c`: 1 everywhere, then each `state` region in order sets `c` (values
//!   in `[0, 1]`); the conductances use that state from the first step.
//! - Bookkeeping. `total_water[k]` is `sum w dV` at `times[k]`, `inflow[k]` the water
//!   given by the held points since `t = 0` (`Transport::inflow`), so
//!   `total_water[k] - total_water0 = inflow[k]` up to round-off; `total_water0` is the
//!   total after the held values are set.

use serde::{Deserialize, Serialize};

use crate::discretization::body::{Body, BodySpec};
use crate::discretization::geometry::{Shape, P2};
use crate::drivers::reactive_transport::{Conductances, ReactiveTransport};
use crate::error::PericemError;
use crate::memory;
use crate::physics::properties::{Coefficients, Material};
use crate::physics::reaction::Reaction;
use crate::physics::reaction_laws::{FromMaterial, ReactionLawName, WithReactionLaw};
use crate::physics::transport::{SteppingPolicy, Transport};

/// A held-`w` region.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Source {
    pub region: Shape,
    /// Held value of `w` (1: environmental water).
    #[serde(default = "one")]
    pub value: f64,
}

fn one() -> f64 {
    1.0
}

/// An initial-`c` region.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateRegion {
    pub region: Shape,
    pub c: f64,
}

/// An initial-`w` region (on top of `initial_w`; lets a closed body start out of
/// equilibrium).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialRegion {
    pub region: Shape,
    pub w: f64,
}

/// What a step above the stable bound does.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum Policy {
    #[default]
    Refuse,
    Subcycle,
}

/// A transport-only run.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransportSpec {
    pub body: BodySpec,
    pub material: Material,
    pub coefficients: Coefficients,
    #[serde(default)]
    pub sources: Vec<Source>,
    #[serde(default)]
    pub initial_w: f64,
    /// Regions of other initial `w`, applied in order after `initial_w`.
    #[serde(default)]
    pub initial: Vec<InitialRegion>,
    /// Largest step [yr].
    pub dt: f64,
    /// Output times [yr], increasing, >= 0.
    pub times: Vec<f64>,
    /// Whether (P11) runs (with the named law; K(c) of the material).
    #[serde(default)]
    pub reaction: bool,
    /// The reaction law by name (default: the published step trigger at w = 1/2).
    #[serde(default)]
    pub reaction_law: ReactionLawName,
    #[serde(default)]
    pub policy: Policy,
    #[serde(default)]
    pub state: Vec<StateRegion>,
}

/// The run's results, flat: `w` and `c` hold one row of every point per output time.
#[derive(Clone, Debug, Serialize)]
pub struct TransportOutcome {
    pub points: Vec<P2>,
    pub held: Vec<u8>,
    pub w: Vec<f64>,
    pub c: Vec<f64>,
    pub total_water: Vec<f64>,
    pub inflow: Vec<f64>,
    pub total_water0: f64,
    pub stable_dt: f64,
    /// Steps of the outer loop per interval.
    pub steps: Vec<u64>,
    /// Largest number of transport substeps per step in each interval.
    pub substeps: Vec<u64>,
    pub dv: f64,
    pub horizon: f64,
    pub wall_s: f64,
}

fn err<T>(field: &str, message: String) -> Result<T, PericemError> {
    Err(PericemError::Input {
        field: field.to_string(),
        message,
    })
}

/// Adds the time to a step refusal met during the run (the bound shrank as `D(c)` grew).
fn during_run(e: PericemError, at: f64) -> PericemError {
    match e {
        PericemError::Input { field, message } if field == "dt" => PericemError::Input {
            field,
            message: format!(
                "{message} (at t = {at} yr: the stable step shrinks as D(c) grows with degradation; \
                 use policy \"subcycle\" or the stable step of the fully degraded state)"
            ),
        },
        other => other,
    }
}

/// Upper bound on the outer steps of one run (a guard against a mistyped `dt`).
const MAX_STEPS: f64 = 1.0e8;

/// The fewest equal steps of length `<= dt` that cover `span` (0 for an empty span);
/// the floating-point quotient is corrected so that e.g. 10 / 0.1 gives 100 steps, not 101.
fn steps_for(span: f64, dt: f64) -> usize {
    if span <= 0.0 {
        return 0;
    }
    let mut m = (span / dt).ceil().max(1.0) as usize;
    if m > 1 && span / (m - 1) as f64 <= dt {
        m -= 1;
    }
    m
}

/// Most output times of one run (each keeps `w` and `c` on every point).
const MAX_TIMES: usize = 100_000;

impl TransportSpec {
    /// Checks the whole specification before anything is built: `dt` (finite, > 0),
    /// the output times (at least one, at most [`MAX_TIMES`], finite, >= 0,
    /// non-decreasing, reached in at most [`MAX_STEPS`] steps), the initial and held
    /// values (finite), the state values (in [0, 1]), every region's numbers, the body
    /// (`BodySpec::validate`), D and K (finite) and `coefficients.c_d` (finite, > 0).
    pub fn validate(&self) -> Result<(), PericemError> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return err("dt", format!("must be a finite step > 0 yr, got {}", self.dt));
        }
        if self.times.is_empty() {
            return err("times", "must list at least one output time".into());
        }
        if self.times.len() > MAX_TIMES {
            return err(
                "times",
                format!("lists {} times; at most {MAX_TIMES}", self.times.len()),
            );
        }
        let mut prev = 0.0;
        for (k, &t) in self.times.iter().enumerate() {
            if !(t.is_finite() && t >= prev) {
                return err(
                    &format!("times[{k}]"),
                    format!("must be finite, >= 0 and non-decreasing, got {t} after {prev}"),
                );
            }
            prev = t;
        }
        let last = *self.times.last().unwrap();
        if last / self.dt > MAX_STEPS {
            return err(
                "dt",
                format!(
                    "{} yr needs {:.3e} steps to reach {last} yr; the limit is {MAX_STEPS:e}",
                    self.dt,
                    last / self.dt
                ),
            );
        }
        if !(self.initial_w.is_finite()) {
            return err("initial_w", format!("must be finite, got {}", self.initial_w));
        }
        for (k, s) in self.state.iter().enumerate() {
            if !(s.c >= 0.0 && s.c <= 1.0) {
                return err(&format!("state[{k}].c"), format!("must be in [0, 1], got {}", s.c));
            }
            s.region.validate(&format!("state[{k}].region"))?;
        }
        for (k, r) in self.initial.iter().enumerate() {
            if !r.w.is_finite() {
                return err(&format!("initial[{k}].w"), format!("must be finite, got {}", r.w));
            }
            r.region.validate(&format!("initial[{k}].region"))?;
        }
        for (k, s) in self.sources.iter().enumerate() {
            if !s.value.is_finite() {
                return err(
                    &format!("sources[{k}].value"),
                    format!("must be finite, got {}", s.value),
                );
            }
            s.region.validate(&format!("sources[{k}].region"))?;
        }
        for (name, p) in [
            ("material.diffusivity", self.material.diffusivity),
            ("material.reaction_rate", self.material.reaction_rate),
        ] {
            if !(p.pristine.is_finite() && p.change.is_finite()) {
                return err(
                    name,
                    format!("must be finite; got pristine {} and change {}", p.pristine, p.change),
                );
            }
        }
        if !(self.coefficients.c_d.is_finite() && self.coefficients.c_d > 0.0) {
            return err(
                "coefficients.c_d",
                format!("must be finite and > 0, got {}", self.coefficients.c_d),
            );
        }
        self.body.validate()
    }
}

/// Runs a [`TransportSpec`] ([`TransportSpec::validate`] first) with the reaction law it
/// names. The stored fields (`w` and `c` at every output time) are allocated fallibly,
/// before the run.
pub fn run_transport(spec: &TransportSpec) -> Result<TransportOutcome, PericemError> {
    spec.reaction_law.with(RunWith { spec })
}

struct RunWith<'a> {
    spec: &'a TransportSpec,
}

impl WithReactionLaw for RunWith<'_> {
    type Output = Result<TransportOutcome, PericemError>;
    fn call<R: FromMaterial>(self) -> Self::Output {
        let law = if self.spec.reaction {
            Some(R::from_material(&self.spec.material)?)
        } else {
            None
        };
        run_transport_with(self.spec, law)
    }
}

/// [`run_transport`] with a given reaction law (None: no reaction, whatever
/// `spec.reaction` says); how code outside the crate runs a law of its own.
pub fn run_transport_with<R: crate::physics::reaction_laws::ReactionLaw>(
    spec: &TransportSpec,
    law: Option<R>,
) -> Result<TransportOutcome, PericemError> {
    let t0 = std::time::Instant::now();
    spec.validate()?;
    let body = Body::build(&spec.body)?;
    let n = body.n_points();
    let mut t = Transport::from_material(&body, &spec.material, &spec.coefficients)?;

    let mut c = memory::filled("the solid state c", n, 1.0)?;
    for s in &spec.state {
        for p in body.select(&s.region) {
            c[p as usize] = s.c;
        }
    }
    t.update_properties(&body, &c)?;

    let mut w0 = memory::filled("the initial w", n, spec.initial_w)?;
    for r in &spec.initial {
        for p in body.select(&r.region) {
            w0[p as usize] = r.w;
        }
    }
    t.set_w(&w0)?;
    for (k, s) in spec.sources.iter().enumerate() {
        let sel = body.select(&s.region);
        if sel.is_empty() {
            return err(&format!("sources[{k}].region"), "selects no point of the body".into());
        }
        for p in sel {
            t.hold_value(p as usize, s.value)?;
        }
    }

    let stable_dt = t.stable_dt();
    match spec.policy {
        Policy::Refuse => {
            if spec.dt > stable_dt {
                return err(
                    "dt",
                    format!(
                        "{} yr exceeds the stable explicit transport step {stable_dt:.6e} yr \
                         (1 / max row sum of the free points); reduce dt or use policy \"subcycle\"",
                        spec.dt
                    ),
                );
            }
        }
        Policy::Subcycle => t.set_policy(SteppingPolicy::Subcycle { safety: 1.0 })?,
    }

    let conductances = if spec.material.diffusivity.change != 0.0 {
        Conductances::EveryStep
    } else {
        Conductances::AtSolve
    };
    let reaction = law.map(|l| Reaction::new(l, n));

    let nt = spec.times.len();
    let fields = memory::checked_len("the stored fields w and c", nt, n)?;
    let mut out = TransportOutcome {
        points: memory::collect("the points", body.points.iter().copied())?,
        held: memory::collect("the held flags", (0..n).map(|p| t.is_held(p) as u8))?,
        w: memory::with_capacity("the stored fields w and c", fields)?,
        c: memory::with_capacity("the stored fields w and c", fields)?,
        total_water: Vec::with_capacity(nt),
        inflow: Vec::with_capacity(nt),
        total_water0: t.total_water(),
        stable_dt,
        steps: Vec::with_capacity(nt),
        substeps: Vec::with_capacity(nt),
        dv: body.dv,
        horizon: body.horizon,
        wall_s: 0.0,
    };

    let mut split = ReactiveTransport::new(t, reaction, conductances);
    let mut time = 0.0;
    for &target in &spec.times {
        let span = target - time;
        let m = steps_for(span, spec.dt);
        let mut most_sub = 0u64;
        if m > 0 {
            let h = span / m as f64;
            for k in 0..m {
                let r = split
                    .step(&body, h, &mut c)
                    .map_err(|e| during_run(e, time + k as f64 * h))?;
                most_sub = most_sub.max(r.substeps as u64);
            }
        }
        time = target;
        let t = split.water();
        out.steps.push(m as u64);
        out.substeps.push(most_sub);
        out.w.extend_from_slice(t.w());
        out.c.extend_from_slice(&c);
        out.total_water.push(t.total_water());
        out.inflow.push(t.inflow());
    }
    out.wall_s = t0.elapsed().as_secs_f64();
    Ok(out)
}
