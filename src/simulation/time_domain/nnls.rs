//! Non-negative least squares, min ‖A x − b‖₂ subject to x ≥ 0, by the active-set method
//! of Lawson & Hanson (Solving Least Squares Problems, 1974, ch. 23). Sized for the pad
//! fit: a few hundred rows, at most a dozen columns.

use nalgebra::{DMatrix, DVector};

/// Solution and residual norm of the NNLS problem; `None` if an unconstrained
/// sub-problem is rank deficient beyond recovery.
pub fn nnls(a: &DMatrix<f64>, b: &DVector<f64>) -> Option<(DVector<f64>, f64)> {
    let n = a.ncols();
    let mut x = DVector::<f64>::zeros(n);
    let mut passive = vec![false; n];
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs())) * b.norm().max(1e-300);
    let tol = 1e-12 * scale;
    // At most 3n outer iterations (Lawson–Hanson terminate in finitely many; this bounds
    // round-off cycling).
    for _ in 0..3 * n + 3 {
        let w = a.transpose() * (b - a * &x);
        let candidate = (0..n)
            .filter(|&j| !passive[j])
            .max_by(|&i, &j| w[i].total_cmp(&w[j]));
        match candidate {
            Some(t) if w[t] > tol => passive[t] = true,
            _ => break,
        }
        loop {
            let s = least_squares_on(a, b, &passive)?;
            if (0..n).all(|j| !passive[j] || s[j] > 0.0) {
                x = s;
                break;
            }
            let mut alpha = f64::INFINITY;
            for j in 0..n {
                if passive[j] && s[j] <= 0.0 {
                    alpha = alpha.min(x[j] / (x[j] - s[j]));
                }
            }
            x += (s - &x) * alpha;
            for j in 0..n {
                if passive[j] && x[j] <= 1e-15 * x.amax().max(1e-300) {
                    passive[j] = false;
                    x[j] = 0.0;
                }
            }
        }
    }
    let r = (b - a * &x).norm();
    Some((x, r))
}

/// Unconstrained least squares over the passive columns (others zero), by SVD.
fn least_squares_on(a: &DMatrix<f64>, b: &DVector<f64>, passive: &[bool]) -> Option<DVector<f64>> {
    let cols: Vec<usize> = (0..a.ncols()).filter(|&j| passive[j]).collect();
    let sub = DMatrix::from_fn(a.nrows(), cols.len(), |i, k| a[(i, cols[k])]);
    let svd = sub.svd(true, true);
    let eps = 1e-13 * svd.singular_values.max();
    let z = svd.solve(b, eps).ok()?;
    let mut s = DVector::zeros(a.ncols());
    for (k, &j) in cols.iter().enumerate() {
        s[j] = z[k];
    }
    Some(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_nonnegative_solution_and_clips_a_negative_one() {
        let a = DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, -1.0]);
        let x_true = DVector::from_vec(vec![2.0, 0.5]);
        let b = &a * &x_true;
        let (x, r) = nnls(&a, &b).unwrap();
        assert!((x - x_true).norm() < 1e-12 && r < 1e-12);
        // b favouring a negative second coefficient: the constrained optimum puts it at 0
        // and fits the first alone, x₁ = (a₁·b)/(a₁·a₁).
        let b = DVector::from_vec(vec![1.0, -1.0, 0.0, 2.0]);
        let (x, _) = nnls(&a, &b).unwrap();
        assert_eq!(x[1], 0.0);
        assert!((x[0] - 3.0 / 3.0).abs() < 1e-12, "{x}");
    }
}
