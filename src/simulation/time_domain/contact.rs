//! Wheel–rail contact: the non-linear Hertz law P = C_H max(δ, 0)^{3/2} (δ = compression,
//! z_wheel − z_rail − r, m), its link to the linearised stiffness of the frequency-domain
//! engine (k_h = dP/dδ at the static load = 1.5 C_H^{2/3} P0^{1/3}) and the per-step solve
//! of the coupled contact equations.

use crate::model::contact::{Tread, hertz_constant};

/// Force law of the contact.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactLaw {
    /// P = C_H max(δ, 0)^{3/2}: stiffening with load, loss of contact allowed.
    Hertz,
    /// P = P0 + k_h (δ − δ0), the frequency-domain engine's linearisation about each
    /// wheel's static load (tension allowed; for checks of the linear engine).
    Linearised,
}

/// Where the Hertz coefficient C_H (N/m^{3/2}) comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HertzSpec {
    /// Zhai's contact constant G(R) of `model::contact` (P = (δ/G)^{3/2}).
    Zhai { tread: Tread, radius_m: f64 },
    /// The linearised stiffness k_h at wheel load P0, as configured for the
    /// frequency-domain engine: C_H = (k_h / (1.5 P0^{1/3}))^{3/2}.
    Linearised {
        stiffness_n_per_m: f64,
        at_load_n: f64,
    },
}

impl HertzSpec {
    /// Hertz coefficient C_H (N/m^{3/2}).
    pub fn coefficient(&self) -> f64 {
        match *self {
            HertzSpec::Zhai { tread, radius_m } => hertz_constant(tread, radius_m).powf(-1.5),
            HertzSpec::Linearised {
                stiffness_n_per_m,
                at_load_n,
            } => (stiffness_n_per_m / (1.5 * at_load_n.cbrt())).powf(1.5),
        }
    }
}

/// Linearised stiffness 1.5 C_H^{2/3} P^{1/3} (N/m) at load `load_n`.
pub fn linearised_stiffness(coefficient: f64, load_n: f64) -> f64 {
    1.5 * coefficient.powf(2.0 / 3.0) * load_n.cbrt()
}

/// Compression δ = (P/C_H)^{2/3} (m) carrying load `load_n`.
pub fn compression_m(coefficient: f64, load_n: f64) -> f64 {
    (load_n / coefficient).powf(2.0 / 3.0)
}

/// The contact law of every wheel: for Hertz only C_H is used; for the linearised law
/// each wheel's (P0, δ0, k_h).
#[derive(Clone, Debug)]
pub struct ContactModel {
    pub law: ContactLaw,
    pub coefficient: f64,
    static_load_n: Vec<f64>,
    static_compression_m: Vec<f64>,
    stiffness_n_per_m: Vec<f64>,
}

/// Newton iterations before the contact solve gives up.
const MAX_NEWTON: usize = 60;

impl ContactModel {
    pub fn new(law: ContactLaw, coefficient: f64, static_loads_n: &[f64]) -> Self {
        ContactModel {
            law,
            coefficient,
            static_load_n: static_loads_n.to_vec(),
            static_compression_m: static_loads_n
                .iter()
                .map(|p| compression_m(coefficient, *p))
                .collect(),
            stiffness_n_per_m: static_loads_n
                .iter()
                .map(|p| linearised_stiffness(coefficient, *p))
                .collect(),
        }
    }

    /// Static compression of wheel j (m).
    pub fn static_compression_m(&self, j: usize) -> f64 {
        self.static_compression_m[j]
    }

    /// (force, dP/dδ) of wheel j at compression δ.
    #[inline]
    pub fn force(&self, j: usize, delta_m: f64) -> (f64, f64) {
        match self.law {
            ContactLaw::Hertz => {
                if delta_m > 0.0 {
                    let s = delta_m.sqrt();
                    (self.coefficient * delta_m * s, 1.5 * self.coefficient * s)
                } else {
                    (0.0, 0.0)
                }
            }
            ContactLaw::Linearised => {
                let k = self.stiffness_n_per_m[j];
                (
                    self.static_load_n[j] + k * (delta_m - self.static_compression_m[j]),
                    k,
                )
            }
        }
    }

    /// Solves P = f(δ* − A P) for the contact forces by Newton's method (with step halving
    /// when the residual does not fall), where δ* is the compression the step would give
    /// without contact forces and A (row-major, n×n, symmetric positive semi-definite) the
    /// combined flexibility of rail and wheels over the step. `p` holds the start value
    /// (the previous step's forces) and receives the solution. Returns the iterations used,
    /// or the index of the worst wheel if it did not converge.
    pub fn solve(
        &self,
        delta_star: &[f64],
        a: &[f64],
        p: &mut [f64],
        scratch: &mut ContactScratch,
    ) -> Result<usize, usize> {
        let n = p.len();
        scratch.resize(n);
        let tol = 1e-9 * self.static_load_n.iter().fold(1.0f64, |m, q| m.max(*q));
        let residual = |p: &[f64], r: &mut [f64], d: &mut [f64]| -> f64 {
            let mut norm = 0.0f64;
            for j in 0..n {
                let mut delta = delta_star[j];
                for k in 0..n {
                    delta -= a[j * n + k] * p[k];
                }
                let (f, df) = self.force(j, delta);
                r[j] = p[j] - f;
                d[j] = df;
                norm = norm.max(r[j].abs());
            }
            norm
        };
        let ContactScratch {
            r,
            d,
            jac,
            step,
            trial,
        } = scratch;
        let mut norm = residual(p, r, d);
        for it in 0..MAX_NEWTON {
            if norm <= tol {
                return Ok(it);
            }
            // J = I + diag(f') A
            for j in 0..n {
                for k in 0..n {
                    jac[j * n + k] = d[j] * a[j * n + k] + if j == k { 1.0 } else { 0.0 };
                }
                step[j] = r[j];
            }
            if !gauss_solve(jac, step, n) {
                break;
            }
            let mut lambda = 1.0;
            loop {
                for j in 0..n {
                    trial[j] = p[j] - lambda * step[j];
                }
                let t = residual(trial, r, d);
                if t < norm || lambda < 1e-6 {
                    p.copy_from_slice(trial);
                    norm = t;
                    break;
                }
                lambda *= 0.5;
            }
        }
        if norm <= tol {
            return Ok(MAX_NEWTON);
        }
        let worst = (0..n)
            .max_by(|&i, &j| r[i].abs().total_cmp(&r[j].abs()))
            .unwrap_or(0);
        Err(worst)
    }
}

/// Reusable buffers of [`ContactModel::solve`].
#[derive(Clone, Debug, Default)]
pub struct ContactScratch {
    r: Vec<f64>,
    d: Vec<f64>,
    jac: Vec<f64>,
    step: Vec<f64>,
    trial: Vec<f64>,
}

impl ContactScratch {
    fn resize(&mut self, n: usize) {
        self.r.resize(n, 0.0);
        self.d.resize(n, 0.0);
        self.jac.resize(n * n, 0.0);
        self.step.resize(n, 0.0);
        self.trial.resize(n, 0.0);
    }
}

/// Gaussian elimination with partial pivoting on a row-major n×n system, in place
/// (`b` receives the solution). False if singular.
fn gauss_solve(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    for col in 0..n {
        let piv = (col..n)
            .max_by(|&i, &j| a[i * n + col].abs().total_cmp(&a[j * n + col].abs()))
            .unwrap_or(col);
        if a[piv * n + col] == 0.0 || a[piv * n + col].is_nan() {
            return false;
        }
        if piv != col {
            for k in 0..n {
                a.swap(piv * n + k, col * n + k);
            }
            b.swap(piv, col);
        }
        let inv = 1.0 / a[col * n + col];
        for i in col + 1..n {
            let f = a[i * n + col] * inv;
            if f != 0.0 {
                for k in col..n {
                    a[i * n + k] -= f * a[col * n + k];
                }
                b[i] -= f * b[col];
            }
        }
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::contact::hertz_stiffness;

    #[test]
    fn coefficient_is_consistent_with_the_linearised_stiffness() {
        // Zhai's G at R = 0.42 m: k_h from model::contact equals 1.5 C_H^{2/3} P0^{1/3}.
        let spec = HertzSpec::Zhai {
            tread: Tread::Conical,
            radius_m: 0.42,
        };
        let c = spec.coefficient();
        let kh = hertz_stiffness(Tread::Conical, 0.42, 70e3);
        assert!((linearised_stiffness(c, 70e3) / kh - 1.0).abs() < 1e-12);
        let back = HertzSpec::Linearised {
            stiffness_n_per_m: kh,
            at_load_n: 70e3,
        }
        .coefficient();
        assert!((back / c - 1.0).abs() < 1e-12);
        // δ0 = G P0^{2/3} = 8.8e-5 m (physics reference worked value).
        assert!((compression_m(c, 70e3) - 8.8e-5).abs() < 1e-6);
    }

    #[test]
    fn newton_solves_a_coupled_pair_and_handles_loss_of_contact() {
        let c = 1e13;
        let m = ContactModel::new(ContactLaw::Hertz, c, &[7e4, 7e4]);
        let a = [1e-9, 2e-10, 2e-10, 1e-9];
        let mut s = ContactScratch::default();
        let mut p = [7e4, 7e4];
        let d_star = [2e-4, -1e-3];
        let it = m.solve(&d_star, &a, &mut p, &mut s).unwrap();
        assert!(it < 20);
        // Wheel 2 is lifted off: P2 = 0 and P1 solves P = C(δ* − a P)^{3/2}.
        assert_eq!(p[1], 0.0);
        let d1 = d_star[0] - a[0] * p[0];
        assert!((p[0] - c * d1.powf(1.5)).abs() < 1e-6 * p[0]);
    }
}
