#![allow(clippy::needless_range_loop)] // index loops mirror the band-matrix formulas
//! Real symmetric banded matrices: assembly, matrix–vector products and a banded Cholesky
//! factorisation with full and *local* (truncated) solves.
//!
//! The rail's Newmark matrix K̂ = K + (2/Δt)C + (4/Δt²)M is factorised once. Its inverse
//! decays exponentially away from the diagonal (the 4M/Δt² term makes every point of the
//! rail "heavy" over one step), so the response to a point load — needed per wheel and per
//! step — is obtained by a forward/backward sweep that starts at the load and stops where
//! the solution has fallen below a relative tolerance, at a cost independent of the rail
//! length.

use super::error::TimeDomainError;

/// Symmetric band matrix of order `n` with `kd` sub-diagonals, stored as full rows of
/// width 2·kd + 1 (entry (i, j) at `i·(2kd+1) + (j − i + kd)`), so that a product is one
/// pass over contiguous memory.
#[derive(Clone, Debug, PartialEq)]
pub struct SymBand {
    n: usize,
    kd: usize,
    data: Vec<f64>,
}

impl SymBand {
    pub fn zeros(n: usize, kd: usize) -> Self {
        SymBand {
            n,
            kd,
            data: vec![0.0; n * (2 * kd + 1)],
        }
    }

    pub fn dim(&self) -> usize {
        self.n
    }

    pub fn bandwidth(&self) -> usize {
        self.kd
    }

    /// Adds `v` to entries (i, j) and (j, i) (once on the diagonal). Entries outside the
    /// band are a programming error of the assembly and are reported, not dropped.
    pub fn add(&mut self, i: usize, j: usize, v: f64) -> Result<(), TimeDomainError> {
        let w = 2 * self.kd + 1;
        if i >= self.n || j >= self.n || i.abs_diff(j) > self.kd {
            return Err(TimeDomainError::Assembly { row: i, col: j });
        }
        self.data[i * w + (j + self.kd - i)] += v;
        if i != j {
            self.data[j * w + (i + self.kd - j)] += v;
        }
        Ok(())
    }

    pub fn get(&self, i: usize, j: usize) -> f64 {
        if i >= self.n || j >= self.n || i.abs_diff(j) > self.kd {
            return 0.0;
        }
        self.data[i * (2 * self.kd + 1) + (j + self.kd - i)]
    }

    /// `self·scale_a + other·scale_b` (same order and bandwidth, else `None`).
    pub fn combine(&self, scale_a: f64, other: &SymBand, scale_b: f64) -> Option<SymBand> {
        if self.n != other.n || self.kd != other.kd {
            return None;
        }
        Some(SymBand {
            n: self.n,
            kd: self.kd,
            data: self
                .data
                .iter()
                .zip(&other.data)
                .map(|(a, b)| a * scale_a + b * scale_b)
                .collect(),
        })
    }

    /// y += alpha · A x.
    pub fn mul_add(&self, alpha: f64, x: &[f64], y: &mut [f64]) {
        match self.kd {
            3 => self.mul_add_kd::<3, 7>(alpha, x, y),
            4 => self.mul_add_kd::<4, 9>(alpha, x, y),
            _ => self.mul_add_generic(alpha, x, y, 0, self.n),
        }
    }

    /// Rows [from, to) of y += alpha · A x, any bandwidth.
    fn mul_add_generic(&self, alpha: f64, x: &[f64], y: &mut [f64], from: usize, to: usize) {
        let (n, kd, w) = (self.n, self.kd, 2 * self.kd + 1);
        for i in from..to {
            let lo = i.saturating_sub(kd);
            let hi = (i + kd).min(n - 1);
            let row = &self.data[i * w + (lo + kd - i)..i * w + (hi + kd - i) + 1];
            let s: f64 = row.iter().zip(&x[lo..=hi]).map(|(a, b)| a * b).sum();
            y[i] += alpha * s;
        }
    }

    /// Fixed-bandwidth product (W = 2·KD + 1): interior rows are fixed-size dot products.
    fn mul_add_kd<const KD: usize, const W: usize>(&self, alpha: f64, x: &[f64], y: &mut [f64]) {
        let n = self.n;
        if n <= 2 * KD {
            return self.mul_add_generic(alpha, x, y, 0, n);
        }
        self.mul_add_generic(alpha, x, y, 0, KD);
        for i in KD..n - KD {
            let row: &[f64; W] = self.data[i * W..(i + 1) * W]
                .try_into()
                .unwrap_or(&[0.0; W]);
            let xs: &[f64; W] = x[i - KD..i + KD + 1].try_into().unwrap_or(&[0.0; W]);
            let mut s = 0.0;
            for k in 0..W {
                s += row[k] * xs[k];
            }
            y[i] += alpha * s;
        }
        self.mul_add_generic(alpha, x, y, n - KD, n);
    }

    /// out = A x + diag ∘ z (elementwise product added), overwriting `out`.
    pub fn mul_plus_diagonal(&self, x: &[f64], diag: &[f64], z: &[f64], out: &mut [f64]) {
        match self.kd {
            3 => self.mul_plus_diagonal_kd::<3, 7>(x, diag, z, out),
            4 => self.mul_plus_diagonal_kd::<4, 9>(x, diag, z, out),
            _ => {
                for i in 0..self.n {
                    out[i] = diag[i] * z[i];
                }
                self.mul_add_generic(1.0, x, out, 0, self.n);
            }
        }
    }

    fn mul_plus_diagonal_kd<const KD: usize, const W: usize>(
        &self,
        x: &[f64],
        diag: &[f64],
        z: &[f64],
        out: &mut [f64],
    ) {
        let n = self.n;
        for i in 0..n {
            out[i] = diag[i] * z[i];
        }
        if n <= 2 * KD {
            return self.mul_add_generic(1.0, x, out, 0, n);
        }
        self.mul_add_generic(1.0, x, out, 0, KD);
        for i in KD..n - KD {
            let row: &[f64; W] = self.data[i * W..(i + 1) * W]
                .try_into()
                .unwrap_or(&[0.0; W]);
            let xs: &[f64; W] = x[i - KD..i + KD + 1].try_into().unwrap_or(&[0.0; W]);
            let mut s = out[i];
            for k in 0..W {
                s += row[k] * xs[k];
            }
            out[i] = s;
        }
        self.mul_add_generic(1.0, x, out, n - KD, n);
    }

    /// True if no entry lies off the diagonal (a product is then elementwise).
    pub fn is_diagonal(&self) -> bool {
        let w = 2 * self.kd + 1;
        self.data.chunks(w).all(|row| {
            row.iter()
                .enumerate()
                .all(|(k, v)| k == self.kd || *v == 0.0)
        })
    }

    /// The diagonal.
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.n).map(|i| self.get(i, i)).collect()
    }
}

/// The last kd unknowns of a triangular sweep, held in scalar fields so they stay in
/// registers. Forward rows pair entry k with y_{i−kd+k} (oldest first), backward rows
/// entry k with x_{i+1+k} (nearest first); both subtract the nearest term last, so only
/// one multiply–subtract waits for the previous row.
trait Window: Default {
    const KD: usize;
    fn forward(&self, row: &[f64], start: f64) -> f64;
    fn backward(&self, row: &[f64], start: f64) -> f64;
    fn push_newest(&mut self, y: f64);
    fn push_nearest(&mut self, x: f64);
}

/// Window of 3: (oldest/farthest, middle, newest/nearest).
#[derive(Default)]
struct W3(f64, f64, f64);

impl Window for W3 {
    const KD: usize = 3;
    #[inline(always)]
    fn forward(&self, r: &[f64], start: f64) -> f64 {
        start - r[0] * self.0 - r[1] * self.1 - r[2] * self.2
    }
    #[inline(always)]
    fn backward(&self, r: &[f64], start: f64) -> f64 {
        start - r[2] * self.0 - r[1] * self.1 - r[0] * self.2
    }
    #[inline(always)]
    fn push_newest(&mut self, y: f64) {
        *self = W3(self.1, self.2, y);
    }
    #[inline(always)]
    fn push_nearest(&mut self, x: f64) {
        *self = W3(self.1, self.2, x);
    }
}

/// Window of 4 (farthest … nearest).
#[derive(Default)]
struct W4(f64, f64, f64, f64);

impl Window for W4 {
    const KD: usize = 4;
    #[inline(always)]
    fn forward(&self, r: &[f64], start: f64) -> f64 {
        start - r[0] * self.0 - r[1] * self.1 - r[2] * self.2 - r[3] * self.3
    }
    #[inline(always)]
    fn backward(&self, r: &[f64], start: f64) -> f64 {
        start - r[3] * self.0 - r[2] * self.1 - r[1] * self.2 - r[0] * self.3
    }
    #[inline(always)]
    fn push_newest(&mut self, y: f64) {
        *self = W4(self.1, self.2, self.3, y);
    }
    #[inline(always)]
    fn push_nearest(&mut self, x: f64) {
        *self = W4(self.1, self.2, self.3, x);
    }
}

/// Banded Cholesky factor L (A = L Lᵀ), stored for the two sweeps with every row scaled
/// by the reciprocal diagonal d_i = 1/L_ii, so that a sweep row is
/// y_i = d_i b_i − Σ_k (d_i L_ik) y_k: the loop-carried dependency through the nearest
/// unknown is one multiply and one subtract (the sweeps are latency-bound).
#[derive(Clone, Debug)]
pub struct BandCholesky {
    n: usize,
    kd: usize,
    /// Row i: d_i·L[i, i−kd .. i−1] (entries before column 0 are zero).
    lower: Vec<f64>,
    /// Row i: d_i·L[i+1 .. i+kd, i] (the column below the diagonal, for the backward
    /// sweep; entries past the end are zero).
    upper: Vec<f64>,
    inv_diag: Vec<f64>,
}

/// Sparse vector: values of consecutive entries starting at `start`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LocalVector {
    pub start: usize,
    pub values: Vec<f64>,
}

impl LocalVector {
    /// Entry i (zero outside the stored range).
    pub fn get(&self, i: usize) -> f64 {
        i.checked_sub(self.start)
            .and_then(|k| self.values.get(k))
            .copied()
            .unwrap_or(0.0)
    }

    /// y += alpha · self.
    pub fn add_to(&self, alpha: f64, y: &mut [f64]) {
        for (yi, v) in y[self.start..self.start + self.values.len()]
            .iter_mut()
            .zip(&self.values)
        {
            *yi += alpha * v;
        }
    }
}

impl BandCholesky {
    /// Factorises a symmetric positive definite band matrix; fails with the first
    /// non-positive pivot.
    pub fn new(a: &SymBand) -> Result<Self, TimeDomainError> {
        let (n, kd) = (a.n, a.kd);
        let mut lower = vec![0.0; n * kd];
        let mut inv_diag = vec![0.0; n];
        for i in 0..n {
            let lo = i.saturating_sub(kd);
            for j in lo..=i {
                let mut s = a.get(i, j);
                // Σ_{k = max(lo, j−kd)}^{j−1} L_ik L_jk
                let klo = lo.max(j.saturating_sub(kd));
                for k in klo..j {
                    s -= lower[i * kd + (k + kd - i)] * lower[j * kd + (k + kd - j)];
                }
                if j == i {
                    if s.is_nan() || s <= 0.0 || s.is_infinite() {
                        return Err(TimeDomainError::NotPositiveDefinite { row: i });
                    }
                    inv_diag[i] = 1.0 / s.sqrt();
                } else {
                    lower[i * kd + (j + kd - i)] = s * inv_diag[j];
                }
            }
        }
        let mut upper = vec![0.0; n * kd];
        for i in 0..n {
            for k in 1..=kd {
                if i + k < n {
                    upper[i * kd + k - 1] = lower[(i + k) * kd + (kd - k)] * inv_diag[i];
                }
            }
        }
        for i in 0..n {
            for k in 0..kd {
                lower[i * kd + k] *= inv_diag[i];
            }
        }
        Ok(BandCholesky {
            n,
            kd,
            lower,
            upper,
            inv_diag,
        })
    }

    pub fn dim(&self) -> usize {
        self.n
    }

    /// Solves A x = b in place.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        match self.kd {
            3 => self.solve_window::<W3>(b),
            4 => self.solve_window::<W4>(b),
            _ => self.solve_generic(b),
        }
    }

    fn solve_generic(&self, b: &mut [f64]) {
        let (n, kd) = (self.n, self.kd);
        for i in 0..n {
            let lo = i.saturating_sub(kd);
            let row = &self.lower[i * kd + (lo + kd - i)..(i + 1) * kd];
            let mut y = b[i] * self.inv_diag[i];
            for (l, yk) in row.iter().zip(&b[lo..i]) {
                y -= l * yk;
            }
            b[i] = y;
        }
        for i in (0..n).rev() {
            let hi = (i + kd).min(n - 1);
            let row = &self.upper[i * kd..i * kd + (hi - i)];
            let mut x = b[i] * self.inv_diag[i];
            for (u, xk) in row.iter().zip(&b[i + 1..=hi]).rev() {
                x -= u * xk;
            }
            b[i] = x;
        }
    }

    /// Fixed-bandwidth sweeps with the last kd unknowns carried in registers (a
    /// [`Window`]): reloading a value just stored, possibly paired with its neighbour in
    /// one vector load, stalls store-to-load forwarding, which dominated the sweep
    /// otherwise. Rows near the ends have zeros in the stored factor where the window
    /// holds its initial zeros.
    fn solve_window<W: Window>(&self, b: &mut [f64]) {
        let kd = W::KD;
        let mut w = W::default();
        for i in 0..self.n {
            let y = w.forward(&self.lower[i * kd..(i + 1) * kd], b[i] * self.inv_diag[i]);
            b[i] = y;
            w.push_newest(y);
        }
        let mut w = W::default();
        for i in (0..self.n).rev() {
            let x = w.backward(&self.upper[i * kd..(i + 1) * kd], b[i] * self.inv_diag[i]);
            b[i] = x;
            w.push_nearest(x);
        }
    }

    /// Solves A x = b for a right-hand side that is nonzero only on `b` (entries at
    /// `b.start ..`), keeping only the part of x above `rel_tol` × its largest entry: the
    /// forward sweep stops once kd consecutive entries past the load are below the
    /// tolerance (the homogeneous recurrence is stable, so all later ones stay below it),
    /// the backward sweep likewise. `work` is scratch space of length `n`, left zeroed.
    pub fn solve_local(&self, b: &LocalVector, rel_tol: f64, work: &mut [f64]) -> LocalVector {
        match self.kd {
            1 => self.solve_local_kd::<1>(b, rel_tol, work),
            2 => self.solve_local_kd::<2>(b, rel_tol, work),
            3 => self.solve_local_window::<W3>(b, rel_tol, work),
            4 => self.solve_local_window::<W4>(b, rel_tol, work),
            5 => self.solve_local_kd::<5>(b, rel_tol, work),
            _ => {
                // Wider bands: a full solve (exact, no truncation).
                let mut x = vec![0.0; self.n];
                x[b.start..b.start + b.values.len()].copy_from_slice(&b.values);
                self.solve_in_place(&mut x);
                LocalVector {
                    start: 0,
                    values: x,
                }
            }
        }
    }

    fn solve_local_kd<const KD: usize>(
        &self,
        b: &LocalVector,
        rel_tol: f64,
        work: &mut [f64],
    ) -> LocalVector {
        let n = self.n;
        let r0 = b.start;
        let r1 = b.start + b.values.len();
        // Forward: y = L⁻¹ b, zero before r0.
        let mut peak = 0.0f64;
        let mut quiet = 0usize;
        let mut end = n;
        let mut win = [0.0f64; KD];
        for i in r0..n {
            let row: &[f64; KD] = self.lower[i * KD..(i + 1) * KD]
                .try_into()
                .unwrap_or(&[0.0; KD]);
            let bi = if i < r1 { b.values[i - r0] } else { 0.0 };
            let mut y = bi * self.inv_diag[i];
            for k in 0..KD {
                y -= row[k] * win[k];
            }
            work[i] = y;
            for k in 0..KD - 1 {
                win[k] = win[k + 1];
            }
            win[KD - 1] = y;
            peak = peak.max(y.abs());
            if i >= r1 {
                if y.abs() <= rel_tol * peak {
                    quiet += 1;
                    if quiet >= KD {
                        end = i + 1;
                        break;
                    }
                } else {
                    quiet = 0;
                }
            }
        }
        // Backward: x = L⁻ᵀ y, zero from `end` on.
        let mut peak = 0.0f64;
        let mut quiet = 0usize;
        let mut start = 0usize;
        let mut win = [0.0f64; KD];
        for i in (0..end).rev() {
            let row: &[f64; KD] = self.upper[i * KD..(i + 1) * KD]
                .try_into()
                .unwrap_or(&[0.0; KD]);
            let mut x = work[i] * self.inv_diag[i];
            for k in (0..KD).rev() {
                x -= row[k] * win[k];
            }
            work[i] = x;
            for k in (1..KD).rev() {
                win[k] = win[k - 1];
            }
            win[0] = x;
            peak = peak.max(x.abs());
            if i < r0 {
                if x.abs() <= rel_tol * peak {
                    quiet += 1;
                    if quiet >= KD {
                        start = i;
                        break;
                    }
                } else {
                    quiet = 0;
                }
            }
        }
        let values = work[start..end].to_vec();
        work[start..end].iter_mut().for_each(|v| *v = 0.0);
        LocalVector { start, values }
    }

    /// [`solve_local`](Self::solve_local) for a register [`Window`] bandwidth.
    fn solve_local_window<W: Window>(
        &self,
        b: &LocalVector,
        rel_tol: f64,
        work: &mut [f64],
    ) -> LocalVector {
        let (n, kd) = (self.n, W::KD);
        let r0 = b.start;
        let r1 = b.start + b.values.len();
        let mut peak = 0.0f64;
        let mut quiet = 0usize;
        let mut end = n;
        let mut w = W::default();
        for i in r0..n {
            let bi = if i < r1 { b.values[i - r0] } else { 0.0 };
            let y = w.forward(&self.lower[i * kd..(i + 1) * kd], bi * self.inv_diag[i]);
            work[i] = y;
            w.push_newest(y);
            peak = peak.max(y.abs());
            if i >= r1 {
                if y.abs() <= rel_tol * peak {
                    quiet += 1;
                    if quiet >= kd {
                        end = i + 1;
                        break;
                    }
                } else {
                    quiet = 0;
                }
            }
        }
        let mut peak = 0.0f64;
        let mut quiet = 0usize;
        let mut start = 0usize;
        let mut w = W::default();
        for i in (0..end).rev() {
            let x = w.backward(
                &self.upper[i * kd..(i + 1) * kd],
                work[i] * self.inv_diag[i],
            );
            work[i] = x;
            w.push_nearest(x);
            peak = peak.max(x.abs());
            if i < r0 {
                if x.abs() <= rel_tol * peak {
                    quiet += 1;
                    if quiet >= kd {
                        start = i;
                        break;
                    }
                } else {
                    quiet = 0;
                }
            }
        }
        let values = work[start..end].to_vec();
        work[start..end].iter_mut().for_each(|v| *v = 0.0);
        LocalVector { start, values }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A beam-like SPD band matrix (second-difference squared plus a mass term).
    fn test_matrix(n: usize, mass: f64) -> SymBand {
        let mut a = SymBand::zeros(n, 2);
        for i in 0..n {
            a.add(i, i, 6.0 + mass).unwrap();
            if i + 1 < n {
                a.add(i, i + 1, -4.0).unwrap();
            }
            if i + 2 < n {
                a.add(i, i + 2, 1.0).unwrap();
            }
        }
        a
    }

    #[test]
    fn cholesky_solve_inverts_the_product() {
        let a = test_matrix(50, 0.3);
        let x: Vec<f64> = (0..50).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = vec![0.0; 50];
        a.mul_add(1.0, &x, &mut b);
        let f = BandCholesky::new(&a).unwrap();
        f.solve_in_place(&mut b);
        let err = x
            .iter()
            .zip(&b)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-11, "{err}");
    }

    #[test]
    fn specialised_kernels_equal_the_generic_ones() {
        for kd in [3usize, 4] {
            let n = 40;
            let mut a = SymBand::zeros(n, kd);
            for i in 0..n {
                a.add(i, i, 10.0 + i as f64 * 0.1).unwrap();
                for d in 1..=kd {
                    if i + d < n {
                        a.add(i, i + d, -1.0 / d as f64 + 0.01 * i as f64).unwrap();
                    }
                }
            }
            let x: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
            let mut y1 = vec![0.5; n];
            let mut y2 = vec![0.5; n];
            a.mul_add(2.0, &x, &mut y1);
            a.mul_add_generic(2.0, &x, &mut y2, 0, n);
            assert!(y1.iter().zip(&y2).all(|(p, q)| (p - q).abs() < 1e-12));
            let f = BandCholesky::new(&a).unwrap();
            let mut b1 = x.clone();
            let mut b2 = x.clone();
            f.solve_in_place(&mut b1);
            f.solve_generic(&mut b2);
            assert!(b1.iter().zip(&b2).all(|(p, q)| (p - q).abs() < 1e-14));
            let mut back = vec![0.0; n];
            a.mul_add(1.0, &b1, &mut back);
            assert!(back.iter().zip(&x).all(|(p, q)| (p - q).abs() < 1e-12));
            // Local solve (tolerance 0: nothing truncated) equals the full solve.
            let rhs = LocalVector {
                start: 17,
                values: vec![1.0, 0.5, -0.25],
            };
            let mut full = vec![0.0; n];
            full[17..20].copy_from_slice(&rhs.values);
            f.solve_in_place(&mut full);
            let mut work = vec![0.0; n];
            let local = f.solve_local(&rhs, 0.0, &mut work);
            assert!(
                (0..n).all(|i| (local.get(i) - full[i]).abs() < 1e-14),
                "kd {kd}"
            );
        }
    }

    #[test]
    fn local_solve_equals_the_full_solve() {
        // Strong mass term ⇒ fast decay of the inverse; the truncated solution must equal
        // the full one to the truncation tolerance (relative to its peak).
        let n = 400;
        let a = test_matrix(n, 2.0);
        let f = BandCholesky::new(&a).unwrap();
        let b = LocalVector {
            start: 200,
            values: vec![1.0, -0.3, 0.2],
        };
        let mut full = vec![0.0; n];
        full[200..203].copy_from_slice(&b.values);
        f.solve_in_place(&mut full);
        let mut work = vec![0.0; n];
        let local = f.solve_local(&b, 1e-16, &mut work);
        assert!(work.iter().all(|v| *v == 0.0));
        assert!(local.values.len() < n / 2, "{}", local.values.len());
        let peak = full.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for i in 0..n {
            assert!((full[i] - local.get(i)).abs() <= 1e-14 * peak, "{i}");
        }
    }

    #[test]
    fn not_positive_definite_is_an_error() {
        let mut a = SymBand::zeros(3, 1);
        a.add(0, 0, 1.0).unwrap();
        a.add(1, 1, -1.0).unwrap();
        a.add(2, 2, 1.0).unwrap();
        assert!(matches!(
            BandCholesky::new(&a),
            Err(TimeDomainError::NotPositiveDefinite { row: 1 })
        ));
        assert!(a.add(0, 2, 1.0).is_err());
    }
}
