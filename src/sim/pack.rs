//! Initial conditions: random sequential addition of grains in a dilute column above the base, and the
//! settling loop with the static criterion (docs/model.md, "Static criterion").

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::engine::{Engine, SleepRule};
use super::params::{DIAMETER, MASS, Model, Params, RADIUS};
use crate::error::{Error, Result};

/// Projected area fraction of the dilute column the grains are dropped from.
pub const DEFAULT_AREA_FRACTION: f64 = 0.30;

/// N non-overlapping grain centres placed uniformly at random (seeded, ChaCha8) in a column above the base:
/// x ∈ [0.55, L − 0.55], z from 0.6 up to the height that gives projected area fraction `area_fraction`;
/// y ∈ [0.5, 0.6] in the quasi-2D cell (off the front/back walls), thickness/2 in the planar model.
/// Overlap is tested on the x–z projection (distance ≥ d), so the 3D distance is ≥ d too.
pub fn random_column(params: &Params, n: usize, seed: u64, area_fraction: f64) -> Result<Vec<Vector3<f64>>> {
    if !(area_fraction > 0.0 && area_fraction <= 0.5) {
        return Err(Error::Parameter {
            name: "area_fraction".into(),
            value: area_fraction.to_string(),
            allowed: "(0, 0.5]".into(),
        });
    }
    let (xlo, xhi) = (RADIUS + 0.05, params.width - RADIUS - 0.05);
    if xhi <= xlo {
        return Err(Error::Parameter {
            name: "width".into(),
            value: params.width.to_string(),
            allowed: ">= 2 d".into(),
        });
    }
    let zlo = RADIUS + 0.1;
    let height = n as f64 * std::f64::consts::FRAC_PI_4 / (area_fraction * (xhi - xlo));
    let zhi = zlo + height;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Hash-free grid of unit bins over the column for the overlap test.
    let nx = (params.width / DIAMETER).ceil() as usize + 1;
    let nz = (height / DIAMETER).ceil() as usize + 2;
    let mut bins: Vec<Vec<usize>> = vec![Vec::new(); nx * nz];
    let mut out: Vec<Vector3<f64>> = Vec::with_capacity(n);
    let mut tries = 0usize;
    while out.len() < n {
        tries += 1;
        if tries > 200 * n + 1000 {
            return Err(Error::Parameter {
                name: "area_fraction".into(),
                value: area_fraction.to_string(),
                allowed: "a lower value: random placement failed".into(),
            });
        }
        let x = rng.random_range(xlo..xhi);
        let z = rng.random_range(zlo..zhi);
        let (bx, bz) = ((x / DIAMETER) as usize, ((z - zlo) / DIAMETER) as usize);
        let mut ok = true;
        'scan: for jz in bz.saturating_sub(1)..=(bz + 1).min(nz - 1) {
            for jx in bx.saturating_sub(1)..=(bx + 1).min(nx - 1) {
                for &k in &bins[jz * nx + jx] {
                    let p: &Vector3<f64> = &out[k];
                    if (p.x - x).powi(2) + (p.z - z).powi(2) < DIAMETER * DIAMETER {
                        ok = false;
                        break 'scan;
                    }
                }
            }
        }
        if ok {
            let y = match params.model {
                Model::Quasi2d => rng.random_range(0.5..0.6) * params.thickness / 1.1,
                Model::Planar => 0.5 * params.thickness,
            };
            bins[bz * nx + bx].push(out.len());
            out.push(Vector3::new(x, y, z));
        }
    }
    // Number grains row by row (unit rows in z, then x): neighbours get nearby ids, so the force loop's
    // gathers stay within a few kilobytes. The placement itself is unchanged.
    out.sort_by(|a, b| {
        (a.z.floor(), a.x)
            .partial_cmp(&(b.z.floor(), b.x))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    Ok(out)
}

/// The static criterion: when it is checked and what must hold.
///
/// Two phases, as the LAMMPS reference input measures them. (1) Static: the cell at rest, the mean
/// translational kinetic energy per grain below `ke_threshold` and the walls carrying at least `min_support`
/// of the weight, at `confirmations` consecutive checks `check_every` steps apart. The geometry is then
/// frozen. (2) If `include_rotation`, continue up to `rotation_grace_steps` until translational plus
/// rotational energy is below the threshold too. A grain spinning about its contact normal feels no friction
/// in this model and may never stop, so phase 2 can end without success: the configuration is then stored
/// with `rotation_settled = false` instead of costing millions of steps.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StaticCriterion {
    /// Threshold on the mean kinetic energy per grain [m g d] (paper: 1e-6).
    pub ke_threshold: f64,
    /// Whether rotational kinetic energy must fall below the threshold too (phase 2).
    pub include_rotation: bool,
    /// Steps phase 2 may take (LAMMPS reference input: 200 000).
    pub rotation_grace_steps: u64,
    /// Steps between checks.
    pub check_every: u64,
    /// Consecutive passing checks required (2 with `check_every` = 100: the state must hold 100 steps later,
    /// as the 200-step re-check of the LAMMPS reference input).
    pub confirmations: u32,
    /// Minimum fraction of the bed's weight the walls must carry: at the apex of a flight nothing touches
    /// the base, so a stop there is impossible whatever the kinetic energy.
    pub min_support: f64,
    /// Settle acceleration (0 = off, the reference): once the bed has landed (cell at rest, walls carrying
    /// `min_support`) and the translational energy per grain is below `damping_below`, a viscous drag of
    /// this rate [1/time] on every grain's velocity and spin until the criterion holds; then the drag is
    /// removed and the criterion must hold again without it, so the stored state is static by the same
    /// test as the reference. Drag vanishes at rest, so it adds no equilibrium states; it only picks among
    /// them faster. Its effect on the observables is measured by `tapas levers`.
    #[serde(skip_serializing_if = "is_zero")]
    pub damping: f64,
    /// Translational kinetic energy per grain [m g d] below which the drag starts.
    #[serde(skip_serializing_if = "is_zero")]
    pub damping_below: f64,
    /// Settle acceleration by sleeping grains (0 = off, the reference; `Engine::set_sleep`): from the end
    /// of the cycle, a grain whose speed and rim speed stay below this [sqrt(g d)] for `sleep_steps`
    /// steps is frozen, and wakes when the force on it exceeds `wake_force`. Once the criterion holds,
    /// every grain is woken and the criterion must hold again, so the stored state is static by the same
    /// test as the reference. Its effect on the observables is measured by `tapas levers`.
    #[serde(skip_serializing_if = "is_zero")]
    pub sleep_speed: f64,
    /// Quiet steps before a grain sleeps.
    #[serde(skip_serializing_if = "is_zero_u32")]
    pub sleep_steps: u32,
    /// Force [m g] (and torque / (d/2)) above which a sleeping grain wakes.
    #[serde(skip_serializing_if = "is_zero")]
    pub wake_force: f64,
    /// Settle acceleration by a coarser step (0 = off, the reference): once the bed has landed (cell at
    /// rest, walls carrying `min_support`) and its translational energy per grain is below
    /// `settle_dt_below`, the settle goes on with this time step; when the criterion holds, the step
    /// goes back to `model.dt` and the criterion must hold again, so the stored state is static by the
    /// same test at the reference step. The landing, where a coarse step biases φ, keeps the reference
    /// step. Its effect on the observables is measured by `tapas levers`.
    #[serde(skip_serializing_if = "is_zero")]
    pub settle_dt: f64,
    /// Translational kinetic energy per grain [m g d] below which the coarse step starts.
    #[serde(skip_serializing_if = "is_zero")]
    pub settle_dt_below: f64,
    /// A force-balance test instead of the kinetic-energy one (0 = off, the reference): phase 1 holds when
    /// the mean net force per grain (contacts, walls and gravity) is below this [m g], with the cell at
    /// rest and the walls carrying `min_support`. Phase 2 still tests the total kinetic energy. Its effect
    /// on the observables is measured by `tapas levers`.
    #[serde(skip_serializing_if = "is_zero")]
    pub force_tolerance: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

fn is_zero_u32(x: &u32) -> bool {
    *x == 0
}

impl Default for StaticCriterion {
    fn default() -> Self {
        StaticCriterion {
            ke_threshold: 1e-6,
            include_rotation: true,
            rotation_grace_steps: 200_000,
            check_every: 100,
            confirmations: 2,
            min_support: 0.9,
            damping: 0.0,
            damping_below: 0.0,
            sleep_speed: 0.0,
            sleep_steps: 0,
            wake_force: 0.0,
            settle_dt: 0.0,
            settle_dt_below: 0.0,
            force_tolerance: 0.0,
        }
    }
}

impl StaticCriterion {
    /// The sleep rule of `sleep_speed`, `sleep_steps`, `wake_force` (None when off).
    pub fn sleep_rule(&self) -> Option<SleepRule> {
        (self.sleep_speed > 0.0).then_some(SleepRule {
            speed: self.sleep_speed,
            steps: self.sleep_steps,
            wake_force: self.wake_force,
        })
    }

    /// Whether the current state passes one phase-1 check: cell at rest, translational kinetic energy below
    /// the threshold (or, with `force_tolerance`, the mean net force below it) and the weight carried by
    /// the walls.
    pub fn holds(&self, engine: &Engine) -> bool {
        let quiet = if self.force_tolerance > 0.0 {
            self.mean_net_force(engine) < self.force_tolerance
        } else {
            engine.kinetic_energy().translational < self.ke_threshold
        };
        quiet && self.support(engine) >= self.min_support && engine.drive().finished(engine.step_index())
    }

    /// Mean over grains of |net force| [m g] at the last force evaluation (0 for an empty engine).
    pub fn mean_net_force(&self, engine: &Engine) -> f64 {
        let weight = MASS * engine.params().gravity;
        let sum: f64 = engine.loads().iter().map(|l| l.force.norm()).sum();
        sum / (engine.len().max(1) as f64 * weight)
    }

    /// Whether the state also passes the phase-2 check (translational plus rotational energy).
    pub fn holds_total(&self, engine: &Engine) -> bool {
        engine.kinetic_energy().total() < self.ke_threshold && self.holds(engine)
    }

    /// The test that ends an accelerated stretch of a settle: phase 1, and with `include_rotation` phase 2
    /// as well (the acceleration is removed once it holds, and phase 1 must hold again without it).
    pub fn holds_final(&self, engine: &Engine) -> bool {
        if self.include_rotation {
            self.holds_total(engine)
        } else {
            self.holds(engine)
        }
    }

    /// Fraction of the bed's weight carried by the walls (base normal force plus the walls' vertical friction).
    pub fn support(&self, engine: &Engine) -> f64 {
        let loads = engine.wall_loads();
        let weight = engine.len() as f64 * MASS * engine.params().gravity;
        loads.iter().map(|f| f.z).sum::<f64>() / weight
    }
}

/// How a settle ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SettleOutcome {
    /// Steps taken in all.
    pub steps: u64,
    /// Steps until the phase-1 (static) criterion held.
    pub steps_static: u64,
    /// Whether phase 1 was met (false: the step cap was hit).
    pub reached: bool,
    /// Whether the total kinetic energy fell below the threshold too (always true without phase 2).
    pub rotation_settled: bool,
}

/// Runs checks every `check_every` steps until `test` holds at `confirmations` consecutive checks or
/// `max_steps` are taken; returns (steps, success).
fn run_until(
    engine: &mut Engine,
    c: &StaticCriterion,
    max_steps: u64,
    observe: &mut impl FnMut(&Engine),
    test: impl Fn(&Engine) -> bool,
) -> Result<(u64, bool)> {
    let every = c.check_every.max(1);
    let (mut passed, mut steps) = (0u32, 0u64);
    while steps < max_steps {
        let chunk = every.min(max_steps - steps);
        engine.run(chunk)?;
        steps += chunk;
        observe(engine);
        if test(engine) {
            passed += 1;
            if passed >= c.confirmations.max(1) {
                return Ok((steps, true));
            }
        } else {
            passed = 0;
        }
    }
    Ok((steps, false))
}

/// Integrates until the bed has landed (cell at rest, walls carrying `min_support` of the weight) and its
/// translational energy per grain is below `below`, at one check (at most `max_steps`): where a settle
/// acceleration that acts only on a landed bed starts.
fn run_until_landed(
    engine: &mut Engine,
    c: &StaticCriterion,
    below: f64,
    max_steps: u64,
    observe: &mut impl FnMut(&Engine),
) -> Result<(u64, bool)> {
    let landed = |e: &Engine| {
        e.kinetic_energy().translational < below
            && c.support(e) >= c.min_support
            && e.drive().finished(e.step_index())
    };
    let once = StaticCriterion {
        confirmations: 1,
        ..*c
    };
    run_until(engine, &once, max_steps, observe, landed)
}

/// Phase 1 with the drag of `StaticCriterion::damping`: undamped until the bed has landed and its
/// translational energy is below `damping_below`; damped until the phase-1 test (and, with
/// `include_rotation`, the total-energy test) holds; then undamped until the phase-1 test holds again.
fn damped_static(
    engine: &mut Engine,
    c: &StaticCriterion,
    max_steps: u64,
    observe: &mut impl FnMut(&Engine),
) -> Result<(u64, bool)> {
    let (s0, ok) = run_until_landed(engine, c, c.damping_below, max_steps, observe)?;
    if !ok {
        return Ok((s0, false));
    }
    engine.set_damping(c.damping);
    let damped = run_until(engine, c, max_steps - s0, observe, |e| c.holds_final(e));
    engine.set_damping(0.0);
    let (s1, _) = damped?;
    let (s2, ok) = run_until(engine, c, max_steps - s0 - s1, observe, |e| c.holds(e))?;
    Ok((s0 + s1 + s2, ok))
}

/// Phase 1 with sleeping grains (`StaticCriterion::sleep_speed`): asleep-capable until the phase-1 test
/// (and, with `include_rotation`, the total-energy test) holds; then every grain awake until the phase-1
/// test holds again.
fn slept_static(
    engine: &mut Engine,
    c: &StaticCriterion,
    rule: SleepRule,
    max_steps: u64,
    observe: &mut impl FnMut(&Engine),
) -> Result<(u64, bool)> {
    engine.set_sleep(Some(rule));
    let slept = run_until(engine, c, max_steps, observe, |e| c.holds_final(e));
    engine.set_sleep(None);
    let (s0, ok) = slept?;
    if !ok {
        return Ok((s0, false));
    }
    let (s1, ok) = run_until(engine, c, max_steps - s0, observe, |e| c.holds(e))?;
    Ok((s0 + s1, ok))
}

/// Integrates until the static criterion holds (phase 1, at most `max_steps`), then, if asked, until the
/// rotational energy has decayed too (phase 2, at most `rotation_grace_steps`). `observe` is called at every
/// check (e.g. for the flight's maximum height).
pub fn settle(
    engine: &mut Engine,
    criterion: &StaticCriterion,
    max_steps: u64,
    observe: impl FnMut(&Engine),
) -> Result<SettleOutcome> {
    let out = settle_phases(engine, criterion, max_steps, observe);
    // The stored state has no grain in free flight, so a snapshot of it continues exactly.
    engine.end_free_flight();
    out
}

fn settle_phases(
    engine: &mut Engine,
    criterion: &StaticCriterion,
    max_steps: u64,
    mut observe: impl FnMut(&Engine),
) -> Result<SettleOutcome> {
    if criterion.settle_dt > 0.0 {
        coarse_settle(engine, criterion, max_steps, &mut observe)
    } else {
        criterion_phases(engine, criterion, max_steps, &mut observe)
    }
}

/// A settle with the coarse step of `StaticCriterion::settle_dt`: at the run's step until the bed has
/// landed and its translational energy is below `settle_dt_below`; then the phases of the criterion at the
/// coarse step; then, back at the run's step, until the final test (phase 1, and phase 2 if it was met)
/// holds again.
fn coarse_settle(
    engine: &mut Engine,
    c: &StaticCriterion,
    max_steps: u64,
    observe: &mut impl FnMut(&Engine),
) -> Result<SettleOutcome> {
    let reference = engine.params().dt;
    let (s0, ok) = run_until_landed(engine, c, c.settle_dt_below, max_steps, observe)?;
    if !ok {
        return Ok(SettleOutcome {
            steps: s0,
            steps_static: s0,
            reached: false,
            rotation_settled: false,
        });
    }
    engine.set_dt(c.settle_dt)?;
    let coarse = criterion_phases(engine, c, max_steps - s0, &mut *observe);
    // Back to the run's step whatever happened: the engine goes on tapping with it.
    engine.set_dt(reference)?;
    let out = coarse?;
    let used = s0 + out.steps;
    if !out.reached {
        return Ok(SettleOutcome { steps: used, ..out });
    }
    let (s2, ok) = run_until(engine, c, max_steps.saturating_sub(used), observe, |e| {
        if out.rotation_settled {
            c.holds_final(e)
        } else {
            c.holds(e)
        }
    })?;
    Ok(SettleOutcome {
        steps: used + s2,
        steps_static: s0 + out.steps_static,
        reached: ok,
        rotation_settled: out.rotation_settled && ok,
    })
}

/// The phases of the criterion at the engine's current step.
fn criterion_phases(
    engine: &mut Engine,
    criterion: &StaticCriterion,
    max_steps: u64,
    mut observe: impl FnMut(&Engine),
) -> Result<SettleOutcome> {
    let (steps_static, reached) = if criterion.damping > 0.0 {
        damped_static(engine, criterion, max_steps, &mut observe)?
    } else if let Some(rule) = criterion.sleep_rule() {
        slept_static(engine, criterion, rule, max_steps, &mut observe)?
    } else {
        run_until(engine, criterion, max_steps, &mut observe, |e| criterion.holds(e))?
    };
    if !reached || !criterion.include_rotation {
        return Ok(SettleOutcome {
            steps: steps_static,
            steps_static,
            reached,
            rotation_settled: reached,
        });
    }
    if criterion.holds_total(engine) {
        return Ok(SettleOutcome {
            steps: steps_static,
            steps_static,
            reached,
            rotation_settled: true,
        });
    }
    let grace = criterion.rotation_grace_steps;
    let (extra, rotation_settled) = run_until(engine, criterion, grace, &mut observe, |e| {
        criterion.holds_total(e)
    })?;
    Ok(SettleOutcome {
        steps: steps_static + extra,
        steps_static,
        reached,
        rotation_settled,
    })
}

/// A prepared pack (docs/model.md, "Protocol"): N grains poured at random into a dilute column (`seed`), then
/// settled with `criterion` (at most `cap` steps), cell at rest; one force-loop thread.
pub fn settled_pack(
    params: &Params,
    n: usize,
    seed: u64,
    criterion: &StaticCriterion,
    cap: u64,
) -> Result<Engine> {
    let pos = random_column(params, n, seed, DEFAULT_AREA_FRACTION)?;
    let mut e = Engine::new(params.clone(), &pos, 1)?;
    settle(&mut e, criterion, cap, |_| {})?;
    e.stop_drive();
    Ok(e)
}
