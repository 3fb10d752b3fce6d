//! Linear stability of steady drilling (the full nonlinear model with its drive, linearised
//! about steady rotation at ω_d with the bit sliding on bottom). An eigenvalue with positive
//! real part predicts stick-slip growing from steady drilling, without a time simulation.

use super::linear::jacobian_of;
use crate::bitlaws::BitLaw;
use crate::model::{Drillstring, ModelError, Params};
use crate::observer::Observer;
use crate::scenario::{InitialKind, Scenario};
use crate::sim::{drive_for, start_state, Simulation};
use crate::solver::HybridSystem;
use serde::Serialize;

#[derive(Clone, Debug, Serialize)]
/// An eigenvalue of the linearised system (1/s) and its damping ratio.
pub struct Eigenvalue {
    /// Real part (1/s): the growth rate; positive is unstable.
    pub re: f64,
    /// Imaginary part (rad/s): the oscillation's angular frequency.
    pub im: f64,
    /// −re / |λ|.
    pub damping_ratio: f64,
}

/// An unstable mode: its eigenvalue and the magnitudes of its node speeds along the string
/// (largest 1), torsional and axial.
#[derive(Clone, Debug, Serialize)]
pub struct UnstableMode {
    /// The mode's eigenvalue.
    pub eigenvalue: Eigenvalue,
    /// Torsional node speeds, top to bit, largest magnitude 1.
    pub torsional_speed_shape: Vec<f64>,
    /// Axial node speeds, top to bit, largest magnitude 1.
    pub axial_speed_shape: Vec<f64>,
}

#[derive(Clone, Debug, Serialize)]
/// Linear stability of steady drilling: the Jacobian's spectrum at the operating point.
pub struct StabilityReport {
    /// The rotary speed set point linearised about (rad/s).
    pub rotary_speed_rad_s: f64,
    /// The applied WOB linearised about (N).
    pub wob_n: f64,
    /// True when no eigenvalue has a positive real part (beyond the neutral ones).
    pub stable: bool,
    /// States of the observer in the closed loop (0 unless the drive reads the observer:
    /// then the eigenvalues are those of plant + observer + drive).
    pub observer_states: usize,
    /// With the observer: the loop as it runs, sampled and delayed ([`sampled_loop`]).
    pub sampled: Option<SampledLoop>,
    /// Largest real part among the non-neutral eigenvalues (1/s).
    pub max_growth_rate: f64,
    /// Eigenvalues with |λ| below 1e-9 ‖J‖: the angle and depth integrators.
    pub neutral: usize,
    /// Every other eigenvalue, ascending in |im| (the upper half plane and real ones).
    pub eigenvalues: Vec<Eigenvalue>,
    /// The unstable modes, most unstable first.
    pub unstable: Vec<UnstableMode>,
    /// Distance of each node below the top of the kelly (m), for the mode shapes.
    pub node_depth_m: Vec<f64>,
    /// Which eigenvalues were sought: all (dense), or those nearest a shift (long strings).
    pub eigenvalue_search: String,
}

/// Steady drilling under the drive's law in force after any switch-on (the LQR of Fig. 11
/// from 40 s, not the conventional drive before it; its angle reference starts at the table
/// angle), the rock profile off: the scenario, model, simulation and state to linearise at,
/// and whether the drive reads the observer.
fn steady_system(
    p: &Params,
) -> Result<(Params, Drillstring, Simulation, Vec<f64>, bool), ModelError> {
    let s = p.changed(|s| s.initial.state = InitialKind::Steady)?;
    let m = Drillstring::from_params(s.clone())?;
    let init = m.initial_state()?;
    let mut drive = drive_for(&m, &init)?;
    drive.switch_on();
    let x = start_state(&m, &init, &drive);
    let reads_observer = drive.reads_observer();
    let mut sim = Simulation::new(&m, drive, false)?;
    sim.set_profile(false);
    Ok((s, m, sim, x, reads_observer))
}

/// The closed-loop Jacobian at steady drilling, and the model and state it was taken at.
///
/// With an observer-fed drive (`feedback = "observer"`) the closed loop is plant, observer
/// and drive together: the state is the plant's followed by the torsional observer's (scaled) estimate,
/// in the observer's sliding mode, with continuous, undelayed, noise-free channels — the
/// interconnection's own stability, before sampling and delay (docs/observer.md).
pub fn linearise(
    s: &Scenario,
    rel_step: f64,
) -> Result<(faer::Mat<f64>, Drillstring, Vec<f64>), ModelError> {
    linearise_params(&Params::new(s.clone())?, rel_step)
}

/// [`linearise`] of a validated parameter set.
pub fn linearise_params(
    p: &Params,
    rel_step: f64,
) -> Result<(faer::Mat<f64>, Drillstring, Vec<f64>), ModelError> {
    let (s, m, mut sim, x, reads_observer) = steady_system(p)?;
    if !reads_observer {
        let jac = jacobian_of(&x, &m.nominal_scales(), rel_step, |x, dx| {
            sim.rhs(0.0, x, dx)
        });
        return Ok((jac, m, x));
    }
    if s.observer().design == crate::scenario::ObserverDesign::Kalman {
        return Err(ModelError::Unsupported(
            "observer.design = \"kalman\": the Kalman baseline's gain changes with its covariance, so plant + observer + LQR has no fixed linearisation; linearise the adaptive design".into(),
        ));
    }
    let observer = Observer::new(m.params())?;
    sim.start_observer(observer, 0.0, &x);
    let n = x.len();
    let z0 = sim
        .observer
        .as_ref()
        .map(|o| o.torsional_scaled().to_vec())
        .unwrap_or_default();
    let mut xz = x.clone();
    xz.extend_from_slice(&z0);
    let mut scales = m.nominal_scales();
    scales.extend(std::iter::repeat_n(1.0, z0.len()));
    let jac = jacobian_of(&xz, &scales, rel_step, |xz, dxz| {
        let (xp, zp) = xz.split_at(n);
        let (dx, dz) = dxz.split_at_mut(n);
        if let Some(o) = sim.observer.as_mut() {
            o.set_torsional_scaled(zp);
        }
        sim.rhs(0.0, xp, dx);
        let meas = sim.measurements(0.0, xp);
        if let Some(o) = sim.observer.as_ref() {
            o.torsional_derivative(&meas, dz);
        }
    });
    Ok((jac, m, xz))
}

/// Above this many states (and without an observer in the loop) `stability` takes the
/// sparse path: the Jacobian by central differences over its pattern, and the eigenvalues
/// nearest a shift by shift-invert Arnoldi on the banded LU, instead of a dense n × n
/// eigendecomposition (4 minutes and 2.6 GB at 1/1000/1000).
pub const DENSE_STABILITY_STATES: usize = 1000;

/// The shift of the sparse path (1/s): right of the stable spectrum, near the low modes
/// where stick-slip and bit-bounce start.
const SHIFT: f64 = 0.5;

/// Krylov dimension of the sparse path.
const KRYLOV: usize = 160;

/// Which eigensolver `stability_with` uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpectrumPath {
    /// Dense up to [`DENSE_STABILITY_STATES`] states or with an observer, sparse above.
    Auto,
    /// Every eigenvalue, by faer's dense eigensolver (the reference).
    Dense,
    /// The eigenvalues nearest the shift, by shift-invert Arnoldi.
    Sparse,
}

/// Linearises steady drilling of scenario `s` under its drive (the law after any switch-on) and reports the rightmost eigenvalues.
pub fn stability(s: &Scenario) -> Result<StabilityReport, ModelError> {
    stability_with(s, SpectrumPath::Auto)
}

/// One eigenvalue found and, for the unstable ones, the magnitudes of its eigenvector's
/// components (in the scaled states).
struct Found {
    re: f64,
    im: f64,
    magnitudes: Option<Vec<f64>>,
}

/// [`stability`] with the eigensolver chosen.
pub fn stability_with(s: &Scenario, path: SpectrumPath) -> Result<StabilityReport, ModelError> {
    stability_of(&Params::new(s.clone())?, path)
}

/// [`stability_with`] of a validated parameter set.
pub fn stability_of(s: &Params, path: SpectrumPath) -> Result<StabilityReport, ModelError> {
    let probe = Drillstring::from_params(s.clone())?;
    // A law with memory destabilises steady drilling through its delay, which the
    // linearisation (an ODE's Jacobian) does not hold: its answer would be the delay-free one.
    if probe.layers().iter().any(|l| l.bit_rock.blades().is_some()) {
        return Err(ModelError::Unsupported(format!(
            "the linear stability of steady drilling under rock.law = \"{}\": its delay is not in the linearisation; simulate instead (drillsim threshold --criterion simulated, or a sweep: sweeps/rgd-map.toml)",
            probe.layers().iter().find(|l| l.bit_rock.blades().is_some()).map_or("", |l| l.bit_rock.name().name())
        )));
    }
    let observer_fed = {
        let init = probe.initial_state()?;
        drive_for(&probe, &init)?.reads_observer()
    };
    let sparse = match path {
        SpectrumPath::Auto => !observer_fed && probe.n_states() > DENSE_STABILITY_STATES,
        SpectrumPath::Dense => false,
        SpectrumPath::Sparse if observer_fed => {
            return Err(ModelError::Unsupported(
                "the sparse spectrum of an observer-fed loop: use the dense path".into(),
            ))
        }
        SpectrumPath::Sparse => true,
    };
    if sparse {
        return stability_sparse(s);
    }
    let (jac, m, xz) = linearise_params(s, 1e-6)?;
    let n = jac.nrows();
    // Similarity-scale by the states' nominal sizes, D⁻¹ J D: same eigenvalues, balanced
    // entries (momenta of 20 t nodes beside millimetre spring deflections otherwise span
    // fifteen decades). The observer's states (after the plant's) are scaled already.
    let mut d = m.nominal_scales();
    d.resize(n, 1.0);
    let jac = faer::Mat::<f64>::from_fn(n, n, |i, j| jac[(i, j)] * d[j] / d[i]);
    let norm = (0..n)
        .map(|j| (0..n).map(|i| jac[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let err = |e| ModelError::Eigen(format!("{e:?}"));
    let eig = jac.eigen().map_err(err)?;
    let (vals, vecs) = (eig.S(), eig.U());
    let found = (0..n)
        .map(|k| {
            let l = vals[k];
            Found {
                re: l.re,
                im: l.im,
                magnitudes: (l.re > 0.0 && l.im >= 0.0).then(|| {
                    (0..n)
                        .map(|i| {
                            let c = vecs[(i, k)];
                            (c.re * c.re + c.im * c.im).sqrt()
                        })
                        .collect()
                }),
            }
        })
        .collect();
    let sampled = if n > m.n_states() {
        sampled_loop_at(s, &m, &xz)?
    } else {
        None
    };
    Ok(report(
        s,
        &m,
        &d,
        norm,
        found,
        n - m.n_states(),
        sampled,
        format!("all {n} eigenvalues (dense)"),
    ))
}

/// The report from the eigenvalues found: neutral ones counted, the rest listed in the
/// upper half plane, the unstable ones with their node-speed shapes.
#[allow(clippy::too_many_arguments)]
fn report(
    s: &Params,
    m: &Drillstring,
    d: &[f64],
    norm: f64,
    found: Vec<Found>,
    observer_states: usize,
    sampled: Option<SampledLoop>,
    search: String,
) -> StabilityReport {
    let mut eigenvalues = vec![];
    let mut unstable = vec![];
    let mut neutral = 0;
    let mut growth = f64::NEG_INFINITY;
    let st = |e: usize| m.plan().state_index(e).unwrap();
    for f in found {
        let mag = (f.re * f.re + f.im * f.im).sqrt();
        if mag <= 1e-9 * norm {
            neutral += 1;
            continue;
        }
        growth = growth.max(f.re);
        if f.im < 0.0 {
            continue; // its conjugate is listed
        }
        let ev = Eigenvalue {
            re: f.re,
            im: f.im,
            damping_ratio: -f.re / mag,
        };
        if f.re > 0.0 {
            if let Some(mags) = &f.magnitudes {
                let shape = |inertias: &[usize]| -> Vec<f64> {
                    let v: Vec<f64> = inertias
                        .iter()
                        .map(|&e| {
                            // Back to momentum, then to speed.
                            mags[st(e)] * d[st(e)] * m.speed(&unit(m.n_states(), st(e)), st(e))
                        })
                        .collect();
                    let big = v.iter().copied().fold(0.0, f64::max).max(1e-300);
                    v.iter().map(|x| x / big).collect()
                };
                unstable.push(UnstableMode {
                    eigenvalue: ev.clone(),
                    torsional_speed_shape: shape(&m.handles().torsional_inertia),
                    axial_speed_shape: shape(&m.handles().axial_mass),
                });
            }
        }
        eigenvalues.push(ev);
    }
    eigenvalues.sort_by(|a, b| a.im.total_cmp(&b.im));
    unstable.sort_by(|a, b| b.eigenvalue.re.total_cmp(&a.eigenvalue.re));
    let mut depth: Vec<f64> = m.segments().iter().map(|g| g.top_m).collect();
    depth.push(m.segments().last().map_or(0.0, |g| g.top_m + g.length_m));
    StabilityReport {
        rotary_speed_rad_s: s.operation().rotary_speed_rad_s,
        wob_n: s.operation().wob_n,
        stable: growth < 0.0,
        observer_states,
        sampled,
        max_growth_rate: growth,
        neutral,
        eigenvalues,
        unstable,
        node_depth_m: depth,
        eigenvalue_search: search,
    }
}

/// The sparse path: the plant-and-drive Jacobian over its pattern, balanced by the nominal
/// scales, and the eigenvalues nearest [`SHIFT`] by shift-invert Arnoldi; each one kept is
/// checked against the Jacobian itself (residual ≤ 1e-8 of |λ| + σ).
fn stability_sparse(s: &Params) -> Result<StabilityReport, ModelError> {
    use crate::solver::jacobian::{central_differences, detect_pattern, BandJacobian};
    let (s, m, mut sim, x, _) = steady_system(s)?;
    let n = x.len();
    let scales = m.nominal_scales();
    let mut f0 = vec![0.0; n];
    sim.rhs(0.0, &x, &mut f0);
    let mut pattern = detect_pattern(&x, &scales, &f0, |x, dx| sim.rhs(0.0, x, dx));
    for (row, extra) in pattern.iter_mut().zip(m.plan().state_dependencies()) {
        row.extend(extra);
        row.sort_unstable();
        row.dedup();
    }
    let rows = central_differences(&x, &scales, 1e-6, &pattern, |x, dx| sim.rhs(0.0, x, dx));
    // D⁻¹ J D, as the dense path.
    let scaled: Vec<Vec<(usize, f64)>> = rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            r.iter()
                .map(|&(j, v)| (j, v * scales[j] / scales[i]))
                .collect()
        })
        .collect();
    let mut col_sum = vec![0.0; n];
    for r in &scaled {
        for &(j, v) in r {
            col_sum[j] += v.abs();
        }
    }
    let norm = col_sum.iter().copied().fold(0.0, f64::max);
    let mut band = BandJacobian::from_rows(&scaled, &vec![1.0; n]);
    if band.dropped() > 0 {
        return Err(ModelError::Unsupported(format!(
            "{} Jacobian entries couple states too far apart for the banded shift-invert \
             (a drive reading the whole string?); use a shorter string for the dense path",
            band.dropped()
        )));
    }
    band.factor(SHIFT)
        .map_err(|e| ModelError::Eigen(format!("σI − J is singular at σ = {SHIFT}: {e}")))?;
    let pairs = crate::linalg::arnoldi::shift_invert(n, SHIFT, KRYLOV, |v, out| {
        out.copy_from_slice(v);
        band.solve(out);
    })
    .map_err(ModelError::Eigen)?;
    let apply = |v: &[f64], out: &mut [f64]| {
        for (i, r) in scaled.iter().enumerate() {
            out[i] = r.iter().map(|&(j, a)| a * v[j]).sum();
        }
    };
    let (mut jr, mut ji) = (vec![0.0; n], vec![0.0; n]);
    let mut found = vec![];
    for p in pairs {
        apply(&p.vec_re, &mut jr);
        apply(&p.vec_im, &mut ji);
        // ‖J x − λ x‖ with x = xr + i xi, λ = a + ib.
        let res: f64 = (0..n)
            .map(|i| {
                let r = jr[i] - (p.re * p.vec_re[i] - p.im * p.vec_im[i]);
                let q = ji[i] - (p.re * p.vec_im[i] + p.im * p.vec_re[i]);
                r * r + q * q
            })
            .sum::<f64>()
            .sqrt();
        let mag = (p.re * p.re + p.im * p.im).sqrt();
        if res <= 1e-8 * (mag + SHIFT) {
            let magnitudes = (p.re > 0.0 && p.im >= 0.0).then(|| {
                (0..n)
                    .map(|i| (p.vec_re[i].powi(2) + p.vec_im[i].powi(2)).sqrt())
                    .collect()
            });
            found.push(Found {
                re: p.re,
                im: p.im,
                magnitudes,
            });
        }
    }
    let count = found.len();
    Ok(report(
        &s,
        &m,
        &scales,
        norm,
        found,
        0,
        None,
        format!(
            "the {count} eigenvalues nearest σ = {SHIFT} 1/s that converged (shift-invert Arnoldi, {KRYLOV} Krylov vectors, each checked to 1e-8 against J) of {n}"
        ),
    ))
}

/// The observer-fed loop as it runs: the observer sampled at its rate, its channels'
/// delays, the estimates held between updates.
#[derive(Clone, Debug, Serialize)]
pub struct SampledLoop {
    /// The observer's update period (s).
    pub period_s: f64,
    /// Each channel's delay in whole observer periods: voltage, table speed, current
    /// (, surface torque).
    pub delay_periods: Vec<usize>,
    /// Largest growth rate ln|μ| / period among the non-neutral multipliers μ (1/s).
    pub max_growth_rate: f64,
    /// The multiplier of largest modulus, as the equivalent continuous eigenvalue
    /// ln μ / period (1/s).
    pub dominant: Eigenvalue,
    /// True when every non-neutral multiplier lies inside the unit circle.
    pub stable: bool,
}

/// Runge–Kutta substep of the plant's flow in the one-period map (s): a tenth of the
/// stability limit set by the bit's contact (|λ| ≈ 4600 1/s at 1/10/10).
const FLOW_SUBSTEP: f64 = 5e-5;

/// The multipliers of the sampled loop plant + observer + LQR at steady drilling: the
/// Jacobian of the map over one observer period — the update at t_k (inputs and
/// measurements through each channel's delay line, the estimate held from then), then
/// the plant's flow over the period with the drive reading the held estimate (classical
/// RK4 in substeps) — by central differences. The continuous linearisation (`stability`)
/// is its limit for a fast observer; at the rig's rates the hold and the delays are what
/// decide (docs/observer.md). None unless the drive reads the observer.
pub fn sampled_loop(s: &Scenario) -> Result<Option<SampledLoop>, ModelError> {
    let p = Params::new(s.clone())?;
    let (_, m, xz) = linearise_params(&p, 1e-6)?;
    sampled_loop_at(&p, &m, &xz)
}

/// [`sampled_loop`] about the steady state `xz` (plant then observer) of `linearise`.
fn sampled_loop_at(
    s: &Params,
    m: &Drillstring,
    xz: &[f64],
) -> Result<Option<SampledLoop>, ModelError> {
    let n = m.n_states();
    if xz.len() == n {
        return Ok(None);
    }
    let init = m.initial_state()?;
    let mut drive = drive_for(m, &init)?;
    drive.switch_on();
    let mut sim = Simulation::new(m, drive, false)?;
    sim.set_profile(false);
    let observer = Observer::new(m.params())?;
    let period = observer.period;
    let nc = observer.torsional_channels();
    let ms = &s.observer().measurement;
    let delays: Vec<usize> = [
        &ms.voltage,
        &ms.table_speed,
        &ms.current,
        &ms.surface_torque,
    ][..nc]
        .iter()
        .map(|c| (c.delay_s / period).round() as usize)
        .collect();
    let x0 = &xz[..n];
    sim.start_observer(observer, 0.0, x0);
    let nz = xz.len() - n;
    // The delay lines: for channel c, its last delays[c] samples, newest first; scaled by
    // the channel's steady value.
    let mut state = xz.to_vec();
    let mut scales = m.nominal_scales();
    scales.extend(std::iter::repeat_n(1.0, nz));
    let now = channels_now(&sim.measurements(0.0, x0));
    for (c, &d) in delays.iter().enumerate() {
        state.extend(std::iter::repeat_n(now[c], d));
        scales.extend(std::iter::repeat_n(now[c].abs().max(1.0), d));
    }
    let total = state.len();
    let substeps = (period / FLOW_SUBSTEP).ceil() as usize;
    let h = period / substeps as f64;
    let mut k = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let mut tmp = vec![0.0; n];
    let jac = jacobian_of(&state, &scales, 1e-6, |v, out| {
        let (x, rest) = v.split_at(n);
        let (z, lines) = rest.split_at(nz);
        let o = sim.observer.as_mut().expect("started above");
        o.set_torsional_scaled(z);
        // The update at t_k: the command with the estimate before it, the live channels,
        // each through its delay line.
        sim.rhs(0.0, x, &mut tmp);
        let now = channels_now(&sim.measurements(0.0, x));
        let mut uy = [0.0; 4];
        let mut at = 0;
        let (out_x, out_rest) = out.split_at_mut(n);
        let (out_z, out_lines) = out_rest.split_at_mut(nz);
        for (c, &d) in delays.iter().enumerate() {
            let line = &lines[at..at + d];
            uy[c] = if d == 0 { now[c] } else { line[d - 1] };
            if d > 0 {
                out_lines[at] = now[c];
                out_lines[at + 1..at + d].copy_from_slice(&line[..d - 1]);
            }
            at += d;
        }
        let o = sim.observer.as_mut().expect("started above");
        o.torsional_step(&uy[..nc]);
        out_z.copy_from_slice(o.torsional_scaled());
        // The flow over the period with the estimate held.
        out_x.copy_from_slice(x);
        for _ in 0..substeps {
            sim.rhs(0.0, out_x, &mut k[0]);
            for i in 0..n {
                tmp[i] = out_x[i] + 0.5 * h * k[0][i];
            }
            sim.rhs(0.0, &tmp, &mut k[1]);
            for i in 0..n {
                tmp[i] = out_x[i] + 0.5 * h * k[1][i];
            }
            sim.rhs(0.0, &tmp, &mut k[2]);
            for i in 0..n {
                tmp[i] = out_x[i] + h * k[2][i];
            }
            sim.rhs(0.0, &tmp, &mut k[3]);
            for i in 0..n {
                out_x[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
            }
        }
    });
    // Scaled like the continuous Jacobian, D⁻¹ J D.
    let jac = faer::Mat::<f64>::from_fn(total, total, |i, j| jac[(i, j)] * scales[j] / scales[i]);
    let eig = jac
        .eigenvalues()
        .map_err(|e| ModelError::Eigen(format!("{e:?}")))?;
    let mut best: Option<Eigenvalue> = None;
    let mut growth = f64::NEG_INFINITY;
    for mu in eig.iter() {
        let modulus = (mu.re * mu.re + mu.im * mu.im).sqrt();
        // The angle and depth integrators: multipliers at 1.
        if ((mu.re - 1.0).powi(2) + mu.im * mu.im).sqrt() < 1e-8 || modulus == 0.0 {
            continue;
        }
        let re = modulus.ln() / period;
        if re > growth {
            growth = re;
            let im = mu.im.atan2(mu.re).abs() / period;
            let mag = (re * re + im * im).sqrt();
            best = Some(Eigenvalue {
                re,
                im,
                damping_ratio: -re / mag,
            });
        }
    }
    Ok(best.map(|dominant| SampledLoop {
        period_s: period,
        delay_periods: delays,
        max_growth_rate: growth,
        dominant,
        stable: growth < 0.0,
    }))
}

/// The torsional observer's inputs and measurements in its order.
fn channels_now(m: &crate::controllers::Measurements) -> [f64; 4] {
    [m.voltage, m.table_speed, m.current, m.surface_torque]
}

fn unit(n: usize, i: usize) -> Vec<f64> {
    let mut x = vec![0.0; n];
    x[i] = 1.0;
    x
}
