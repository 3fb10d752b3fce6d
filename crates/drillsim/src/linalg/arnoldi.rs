//! Eigenvalues of a large sparse matrix nearest a shift: Arnoldi's method on the inverse
//! (J − σI)⁻¹ (shift-invert), whose largest eigenvalues 1/(λ − σ) belong to the λ nearest σ.
//!
//! Why by hand: no maintained Rust crate offers a sparse nonsymmetric eigensolver; the
//! method needs only the operator (a banded solve here), a Gram–Schmidt loop and faer's dense
//! eigensolver on the small Hessenberg matrix.

use faer::Mat;

/// A Ritz pair of J: the eigenvalue and its unit eigenvector (real and imaginary parts).
#[derive(Clone, Debug)]
pub struct RitzPair {
    /// Real part of λ.
    pub re: f64,
    /// Imaginary part of λ.
    pub im: f64,
    /// Eigenvector, real parts.
    pub vec_re: Vec<f64>,
    /// Eigenvector, imaginary parts.
    pub vec_im: Vec<f64>,
    /// Arnoldi's residual estimate of (J − σI)⁻¹ x = θ x, relative to |θ|.
    pub estimate: f64,
}

/// The Ritz pairs of J from an m-step Arnoldi process on `inverse` = (σI − J)⁻¹ (applied
/// as `inverse(v, out)`), each with its residual estimate; the caller checks them against J.
/// Full reorthogonalisation (classical Gram–Schmidt, twice).
pub fn shift_invert(
    n: usize,
    sigma: f64,
    m: usize,
    mut inverse: impl FnMut(&[f64], &mut [f64]),
) -> Result<Vec<RitzPair>, String> {
    let m = m.min(n).max(1);
    let mut v: Vec<Vec<f64>> = Vec::with_capacity(m + 1);
    let mut h = Mat::<f64>::zeros(m + 1, m);
    // A start vector with every component: the modes at the bit and at the top both show.
    let mut v0: Vec<f64> = (0..n)
        .map(|i| 1.0 + 0.5 * ((i as f64 * 0.754_877_666).fract() - 0.5))
        .collect();
    normalise(&mut v0);
    v.push(v0);
    let mut w = vec![0.0; n];
    let mut steps = m;
    for j in 0..m {
        inverse(&v[j], &mut w);
        for _pass in 0..2 {
            for (i, vi) in v.iter().enumerate() {
                let c: f64 = dot(vi, &w);
                h[(i, j)] += c;
                for (wk, &vk) in w.iter_mut().zip(vi) {
                    *wk -= c * vk;
                }
            }
        }
        let beta = dot(&w, &w).sqrt();
        h[(j + 1, j)] = beta;
        if !beta.is_finite() {
            return Err("the shifted system is singular at the shift".into());
        }
        if beta <= 1e-14 * h[(j, j)].abs().max(1e-300) {
            // An invariant subspace: the Ritz values are exact.
            steps = j + 1;
            break;
        }
        let next: Vec<f64> = w.iter().map(|x| x / beta).collect();
        v.push(next);
    }
    let hm = Mat::<f64>::from_fn(steps, steps, |i, j| h[(i, j)]);
    let eig = hm.eigen().map_err(|e| format!("{e:?}"))?;
    let (theta, y) = (eig.S(), eig.U());
    let last = h[(steps, steps - 1)];
    let mut out = vec![];
    for k in 0..steps {
        let t = theta[k];
        let mag = (t.re * t.re + t.im * t.im).sqrt();
        if mag == 0.0 {
            continue;
        }
        // θ = 1/(σ − λ), so λ = σ − 1/θ.
        let (inv_re, inv_im) = (t.re / (mag * mag), -t.im / (mag * mag));
        let yk = y[(steps - 1, k)];
        let estimate = last.abs() * (yk.re * yk.re + yk.im * yk.im).sqrt() / mag;
        let (mut xr, mut xi) = (vec![0.0; n], vec![0.0; n]);
        for (j, vj) in v.iter().take(steps).enumerate() {
            let c = y[(j, k)];
            for i in 0..n {
                xr[i] += c.re * vj[i];
                xi[i] += c.im * vj[i];
            }
        }
        let len = (dot(&xr, &xr) + dot(&xi, &xi)).sqrt().max(1e-300);
        xr.iter_mut().for_each(|x| *x /= len);
        xi.iter_mut().for_each(|x| *x /= len);
        out.push(RitzPair {
            re: sigma - inv_re,
            im: -inv_im,
            vec_re: xr,
            vec_im: xi,
            estimate,
        });
    }
    Ok(out)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn normalise(v: &mut [f64]) {
    let len = dot(v, v).sqrt();
    v.iter_mut().for_each(|x| *x /= len);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A block-diagonal matrix of known 2 × 2 rotations-with-decay: the eigenvalues nearest
    /// the shift come out to 1e-10.
    #[test]
    fn finds_the_eigenvalues_nearest_the_shift() {
        let blocks = 200;
        let n = 2 * blocks;
        // Block b: [[a, w], [−w, a]] with λ = a ± iw; a = −0.01 b, w = 1 + b.
        let lam = |b: usize| (-0.01 * b as f64, 1.0 + b as f64);
        let sigma = 0.2;
        let inverse = |x: &[f64], out: &mut [f64]| {
            for b in 0..blocks {
                let (a, w) = lam(b);
                // (σI − B)⁻¹ for B = [[a, w], [−w, a]]: [[s, −w], [w, s]]⁻¹ with s = σ − a.
                let s = sigma - a;
                let det = s * s + w * w;
                let (x0, x1) = (x[2 * b], x[2 * b + 1]);
                out[2 * b] = (s * x0 + w * x1) / det;
                out[2 * b + 1] = (-w * x0 + s * x1) / det;
            }
        };
        let pairs = shift_invert(n, sigma, 60, inverse).unwrap();
        let good: Vec<&RitzPair> = pairs.iter().filter(|p| p.estimate < 1e-10).collect();
        assert!(good.len() >= 10, "only {} converged", good.len());
        for p in good {
            let b = (p.im.abs() - 1.0).round() as usize;
            let (a, w) = lam(b);
            assert!(
                (p.re - a).abs() < 1e-9 && (p.im.abs() - w).abs() < 1e-9,
                "λ = {} + {}i vs block {b}: {a} ± {w}i",
                p.re,
                p.im
            );
        }
    }
}
