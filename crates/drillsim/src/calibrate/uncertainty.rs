//! How well the matched channels determine the fitted values: the local covariance from
//! the Jacobian at the answer, and the combinations of fields the data cannot tell apart.
//!
//! With J the Jacobian of the residuals and s² their variance, the covariance of the
//! values is s² (JᵀJ)⁻¹. It is taken in relative units (each column scaled by its value)
//! and through the eigenvectors of JᵀJ: a direction whose eigenvalue is numerically zero,
//! or along which one standard deviation exceeds [`UNDETERMINED_RELATIVE_STD`] of the
//! values, is not determined by the data, and the fields that make it up are reported as
//! a combination instead of values. Residuals of a time series are correlated from sample
//! to sample, which would make s² (and every standard deviation) too small: the samples
//! are counted as n (1 − ρ₁)/(1 + ρ₁) independent ones, ρ₁ their lag-one correlation.

/// A direction along which one standard deviation is more than this fraction of the
/// values is reported as undetermined.
pub const UNDETERMINED_RELATIVE_STD: f64 = 0.3;

/// Eigenvalues of JᵀJ below this fraction of the largest are zero (the finite
/// differences' noise).
const NUMERICAL_ZERO: f64 = 1e-10;

/// The analysis.
#[derive(Clone, Debug)]
pub struct Uncertainty {
    /// One standard deviation of each value (fields' units); None where undetermined.
    pub std: Vec<Option<f64>>,
    /// Correlations of the determined values.
    pub correlation: Vec<Vec<Option<f64>>>,
    /// For each field, why it is not determined (empty: it is).
    pub undetermined: Vec<String>,
    /// The undetermined combinations and strongly correlated pairs, in words.
    pub combinations: Vec<String>,
}

/// `jac[j]` is ∂r/∂x_j (one column per field), `r` the residuals at `x`.
pub fn analyse(jac: &[Vec<f64>], r: &[f64], x: &[f64], names: &[String]) -> Uncertainty {
    let p = x.len();
    let m = r.len();
    let unit = |j: usize| if x[j] != 0.0 { x[j].abs() } else { 1.0 };
    let f = faer::Mat::<f64>::from_fn(p, p, |i, k| {
        jac[i].iter().zip(&jac[k]).map(|(a, b)| a * b).sum::<f64>() * unit(i) * unit(k)
    });
    let rho = lag_one_correlation(r).clamp(0.0, 0.99);
    let n_eff = (m as f64 * (1.0 - rho) / (1.0 + rho)).max(p as f64 + 1.0);
    let s2 = r.iter().map(|v| v * v).sum::<f64>() / (n_eff - p as f64);
    let mut undetermined = vec![String::new(); p];
    let mut combinations = vec![];
    let mut cov = vec![vec![0.0; p]; p];
    let eig = f.self_adjoint_eigen(faer::Side::Lower);
    let Ok(eig) = eig else {
        for (j, u) in undetermined.iter_mut().enumerate() {
            *u = format!("{}: the covariance could not be computed", names[j]);
        }
        return Uncertainty {
            std: vec![None; p],
            correlation: vec![vec![None; p]; p],
            undetermined,
            combinations,
        };
    };
    let largest = (0..p).map(|k| eig.S()[k]).fold(0.0, f64::max);
    for k in 0..p {
        let lambda = eig.S()[k];
        let v: Vec<f64> = (0..p).map(|i| eig.U()[(i, k)]).collect();
        let spread = (s2 / lambda.max(f64::MIN_POSITIVE)).sqrt();
        if lambda <= NUMERICAL_ZERO * largest || spread > UNDETERMINED_RELATIVE_STD {
            let members: Vec<usize> = (0..p).filter(|&i| v[i].abs() > 0.3).collect();
            let text = if members.len() == 1 {
                format!(
                    "{} has no measurable effect on the matched channels{}",
                    names[members[0]],
                    spread_note(spread)
                )
            } else {
                let terms: Vec<String> = members
                    .iter()
                    .map(|&i| format!("{:+.2}·Δ{}/{:.3e}", v[i], names[i], unit(i)))
                    .collect();
                format!(
                    "only combinations are determined: {} = 0 is not{}",
                    terms.join(" "),
                    spread_note(spread)
                )
            };
            for &i in &members {
                if undetermined[i].is_empty() {
                    undetermined[i] = text.clone();
                }
            }
            combinations.push(text);
            continue;
        }
        for i in 0..p {
            for j in 0..p {
                cov[i][j] += s2 * v[i] * v[j] / lambda;
            }
        }
    }
    let std: Vec<Option<f64>> = (0..p)
        .map(|j| {
            undetermined[j]
                .is_empty()
                .then(|| cov[j][j].sqrt() * unit(j))
        })
        .collect();
    let mut correlation = vec![vec![None; p]; p];
    for i in 0..p {
        for j in 0..p {
            if undetermined[i].is_empty() && undetermined[j].is_empty() {
                let d = (cov[i][i] * cov[j][j]).sqrt();
                correlation[i][j] = Some(if d > 0.0 { cov[i][j] / d } else { 0.0 });
            }
        }
    }
    for i in 0..p {
        for j in 0..i {
            if let Some(c) = correlation[i][j] {
                if c.abs() > 0.99 {
                    combinations.push(format!(
                        "{} and {} are strongly correlated (ρ = {c:.3}): the data determine mostly a combination of the two",
                        names[j], names[i]
                    ));
                }
            }
        }
    }
    Uncertainty {
        std,
        correlation,
        undetermined,
        combinations,
    }
}

fn spread_note(spread: f64) -> String {
    if spread.is_finite() && spread < 1e6 {
        format!(
            " (one standard deviation along it: {:.0} % of the values)",
            100.0 * spread
        )
    } else {
        String::new()
    }
}

/// The eigenvectors of JᵀJ in relative units (each column scaled by its value), the
/// flattest first: the directions along which a change of the values moves the fit least.
pub fn directions(jac: &[Vec<f64>], x: &[f64]) -> Vec<Vec<f64>> {
    let p = x.len();
    let unit = |j: usize| if x[j] != 0.0 { x[j].abs() } else { 1.0 };
    let f = faer::Mat::<f64>::from_fn(p, p, |i, k| {
        jac[i].iter().zip(&jac[k]).map(|(a, b)| a * b).sum::<f64>() * unit(i) * unit(k)
    });
    let Ok(eig) = f.self_adjoint_eigen(faer::Side::Lower) else {
        return vec![];
    };
    // faer orders the eigenvalues ascending.
    (0..p)
        .map(|k| (0..p).map(|i| eig.U()[(i, k)]).collect())
        .collect()
}

/// Whether a direction is left undetermined by the valley probe, and the words for it.
/// `rise` is the smaller relative change of the misfit of the two probes along `v`,
/// `spread` the misfit²'s relative noise ([`misfit_noise`]). Undetermined: a probe fits
/// better than the answer (the search stopped short along a flat valley), or the misfit²
/// rises by less than twice its noise.
pub fn valley(v: &[f64], names: &[String], rise: f64, spread: f64) -> Option<(Vec<usize>, String)> {
    let gain = (1.0 + rise).powi(2) - 1.0;
    let why = if rise < 0.0 {
        format!(
            "a {:.0} % change along it lowers the misfit by {:.1} %: the search stopped short in a flat valley",
            100.0 * PROBE_STEP,
            -100.0 * rise
        )
    } else if gain < 2.0 * spread {
        format!(
            "a {:.0} % change along it raises the misfit by only {:.2} %, within the record's noise",
            100.0 * PROBE_STEP,
            100.0 * rise
        )
    } else {
        return None;
    };
    let members: Vec<usize> = (0..v.len()).filter(|&i| v[i].abs() > 0.3).collect();
    let what = if members.len() == 1 {
        names[members[0]].clone()
    } else {
        let terms: Vec<String> = members
            .iter()
            .map(|&i| format!("{:+.2}·{}", v[i], names[i]))
            .collect();
        format!("the combination {} (relative changes)", terms.join(" "))
    };
    Some((members, format!("{what}: {why}")))
}

/// The relative noise of a misfit²: √(2 / n) for n independent residuals (a χ² of n
/// degrees of freedom), n counted as in [`analyse`].
pub fn misfit_noise(r: &[f64]) -> f64 {
    let rho = lag_one_correlation(r).clamp(0.0, 0.99);
    let n_eff = (r.len() as f64 * (1.0 - rho) / (1.0 + rho)).max(1.0);
    (2.0 / n_eff).sqrt()
}

/// The relative step of the valley probe.
pub const PROBE_STEP: f64 = 0.1;

/// The lag-one autocorrelation of a sequence.
fn lag_one_correlation(r: &[f64]) -> f64 {
    if r.len() < 3 {
        return 0.0;
    }
    let mean = r.iter().sum::<f64>() / r.len() as f64;
    let var: f64 = r.iter().map(|v| (v - mean).powi(2)).sum();
    if var <= 0.0 {
        return 0.0;
    }
    let cov: f64 = r.windows(2).map(|w| (w[0] - mean) * (w[1] - mean)).sum();
    cov / var
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A linear model y = a t + b t + c t² (a and b with the same effect): a and b are
    /// reported as a combination, c is determined with the standard deviation of the
    /// two-field fit y = d t + c t² (d = a + b), the textbook s² [(XᵀX)⁻¹]_cc.
    #[test]
    fn a_pair_with_the_same_effect_is_a_combination_and_a_lone_field_has_its_std() {
        let t: Vec<f64> = (0..200).map(|i| i as f64 / 200.0).collect();
        // White residuals of a known size: alternating ±σ has ρ₁ = −1, counted as
        // independent (ρ₁ is clamped at 0).
        let sigma = 1e-3;
        let r: Vec<f64> = (0..200)
            .map(|i| if i % 2 == 0 { sigma } else { -sigma })
            .collect();
        let jac = vec![t.clone(), t.clone(), t.iter().map(|t| t * t).collect()];
        let names: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        let u = analyse(&jac, &r, &[1.0, 1.0, 1.0], &names);
        assert!(u.std[0].is_none() && u.std[1].is_none(), "{u:?}");
        assert!(u.undetermined[0].contains("combinations"), "{u:?}");
        let sum = |k: i32| t.iter().map(|t| t.powi(k)).sum::<f64>();
        let s2 = 200.0 * sigma * sigma / (200.0 - 3.0);
        let want = (s2 * sum(2) / (sum(2) * sum(4) - sum(3).powi(2))).sqrt();
        let got = u.std[2].unwrap();
        assert!((got - want).abs() < 1e-6 * want, "{got} vs {want}");
        assert!(u.undetermined[2].is_empty());
    }

    #[test]
    fn a_field_without_effect_is_named() {
        let t: Vec<f64> = (0..50).map(|i| i as f64).collect();
        let jac = vec![t.clone(), vec![0.0; 50]];
        let r = vec![1e-3; 50];
        let names = vec!["k".to_string(), "mu".to_string()];
        let u = analyse(&jac, &r, &[2.0, 0.3], &names);
        assert!(u.std[0].is_some());
        assert!(
            u.undetermined[1].contains("mu has no measurable effect"),
            "{u:?}"
        );
    }
}
