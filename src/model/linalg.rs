//! Small complex linear-algebra kernels the track solvers need and nalgebra does not
//! offer in the shape we want: 2×2 blocks, "two-port" (4×4 condensed) stiffnesses and a
//! banded LU with partial pivoting for the finite-element track.

use nalgebra::{Matrix2, Vector2};
use num_complex::Complex64;

/// Complex scalar used throughout the frequency-domain solvers.
pub type C64 = Complex64;
/// 2×2 complex block acting on one beam node's `[z, θ̂]` (θ̂ = scaled rotation).
pub type M2 = Matrix2<C64>;

/// Inverse of a 2×2 complex block, `None` when it is numerically singular.
#[inline]
pub fn inv2(m: &M2) -> Option<M2> {
    let (a, b, c, d) = (m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
    let det = a * d - b * c;
    // L1 magnitudes: as good for a singularity test and without hypot's cost.
    let scale = a
        .l1_norm()
        .max(b.l1_norm())
        .max(c.l1_norm())
        .max(d.l1_norm());
    let dl = det.l1_norm();
    if !(dl > 1e-300 && dl > scale * scale * 1e-30) {
        return None;
    }
    let inv = det.inv();
    Some(M2::new(d * inv, -b * inv, -c * inv, a * inv))
}

/// Largest entry by L1 magnitude |re| + |im| (a cheap matrix norm for convergence tests).
#[inline]
pub fn max_abs(m: &M2) -> f64 {
    m[(0, 0)]
        .l1_norm()
        .max(m[(0, 1)].l1_norm())
        .max(m[(1, 0)].l1_norm())
        .max(m[(1, 1)].l1_norm())
}

/// 2×2 product `a · b`, entry by entry (nalgebra's generic product is not inlined).
#[inline(always)]
pub fn mul2(a: &M2, b: &M2) -> M2 {
    let (a00, a01, a10, a11) = (a[(0, 0)], a[(0, 1)], a[(1, 0)], a[(1, 1)]);
    let (b00, b01, b10, b11) = (b[(0, 0)], b[(0, 1)], b[(1, 0)], b[(1, 1)]);
    M2::new(
        a00 * b00 + a01 * b10,
        a00 * b01 + a01 * b11,
        a10 * b00 + a11 * b10,
        a10 * b01 + a11 * b11,
    )
}

/// `−a⁻¹ b`, the one-step map of a node's equilibrium `a u_next + b u = 0`; `None` when
/// `a` is singular (see [`inv2`]).
#[inline(always)]
pub fn neg_solve2(a: &M2, b: &M2) -> Option<M2> {
    let g = inv2(a)?;
    Some(-mul2(&g, b))
}

/// 2×2 matrix times 2-vector.
#[inline(always)]
pub fn mulv2(a: &M2, v: &Vector2<C64>) -> Vector2<C64> {
    Vector2::new(
        a[(0, 0)] * v[0] + a[(0, 1)] * v[1],
        a[(1, 0)] * v[0] + a[(1, 1)] * v[1],
    )
}

/// Principal square root by the algebraic formula (no trigonometry): the result has
/// Re ≥ 0, and Im of the sign of Im z on the negative real axis's upper side, as
/// `Complex::sqrt`. Accurate to a few ulps for |z|² within the f64 range (|z| < 1e150).
#[inline]
pub fn csqrt(z: C64) -> C64 {
    let (a, b) = (z.re, z.im);
    if a == 0.0 && b == 0.0 {
        return C64::new(0.0, b);
    }
    let r = (a * a + b * b).sqrt();
    if a >= 0.0 {
        let t = (0.5 * (r + a)).sqrt();
        C64::new(t, b / (2.0 * t))
    } else {
        let t = (0.5 * (r - a)).sqrt();
        C64::new(b.abs() / (2.0 * t), t.copysign(b))
    }
}

/// Dynamic stiffness of a beam piece condensed onto its two end nodes `a` and `b`:
/// `[p_a; p_b] = [[aa, ab], [ba, bb]] [u_a; u_b]` with `ba = abᵀ` for reciprocal structures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoPort {
    pub aa: M2,
    pub ab: M2,
    pub ba: M2,
    pub bb: M2,
}

impl TwoPort {
    /// Joins `self` (a→b) and `next` (b→c) at node b, with an extra `shunt` stiffness to
    /// ground at b, and eliminates b. Both pieces must be reciprocal (`ba = abᵀ`, `aa` and
    /// `bb` symmetric), as every piece of rail is. `None` if the joint block is singular (a resonance
    /// of the joined piece with both outer ends clamped).
    #[inline]
    pub fn then(&self, next: &TwoPort, shunt: Option<&M2>) -> Option<TwoPort> {
        let mut d = self.bb + next.aa;
        if let Some(s) = shunt {
            d += s;
        }
        let g = inv2(&d)?;
        // X = G·self.ba, Y = G·next.ab; then aa' = aa − ab X, ab' = −self.ab Y,
        // bb' = next.bb − next.ba Y. aa' and bb' are symmetric for reciprocal pieces, so
        // only their upper triangles are computed; ba' = ab'ᵀ.
        let x = g * self.ba;
        let y = g * next.ab;
        let (a, b) = (&self.ab, &next.ba);
        let aa00 = self.aa[(0, 0)] - (a[(0, 0)] * x[(0, 0)] + a[(0, 1)] * x[(1, 0)]);
        let aa01 = self.aa[(0, 1)] - (a[(0, 0)] * x[(0, 1)] + a[(0, 1)] * x[(1, 1)]);
        let aa11 = self.aa[(1, 1)] - (a[(1, 0)] * x[(0, 1)] + a[(1, 1)] * x[(1, 1)]);
        let bb00 = next.bb[(0, 0)] - (b[(0, 0)] * y[(0, 0)] + b[(0, 1)] * y[(1, 0)]);
        let bb01 = next.bb[(0, 1)] - (b[(0, 0)] * y[(0, 1)] + b[(0, 1)] * y[(1, 1)]);
        let bb11 = next.bb[(1, 1)] - (b[(1, 0)] * y[(0, 1)] + b[(1, 1)] * y[(1, 1)]);
        let ab = -(a * y);
        Some(TwoPort {
            aa: M2::new(aa00, aa01, aa01, aa11),
            ab,
            // Reciprocity: −next.ba·G·self.ba = abᵀ exactly when both pieces are reciprocal;
            // taking the transpose keeps the assembled chain exactly symmetric.
            ba: ab.transpose(),
            bb: M2::new(bb00, bb01, bb01, bb11),
        })
    }

    /// Stiffness seen at node b when node a is attached to a ground stiffness `k_a`
    /// (e.g. the semi-infinite chain on the left).
    #[inline]
    pub fn reduce_to_b(&self, k_a: &M2) -> Option<M2> {
        let g = inv2(&(self.aa + k_a))?;
        Some(self.bb - self.ba * g * self.ab)
    }

    /// Stiffness seen at node a when node b is attached to a ground stiffness `k_b`.
    #[inline]
    pub fn reduce_to_a(&self, k_b: &M2) -> Option<M2> {
        let g = inv2(&(self.bb + k_b))?;
        Some(self.aa - self.ab * g * self.ba)
    }
}

/// Square band matrix with `kl` sub- and `ku` super-diagonals, stored row by row with
/// room for the fill-in that partial pivoting creates (upper bandwidth `ku + kl`).
#[derive(Clone, Debug)]
pub struct BandMatrix {
    n: usize,
    kl: usize,
    ku: usize,
    width: usize,
    data: Vec<C64>,
    pivots: Vec<usize>,
    factored: bool,
}

/// Error from the banded solver.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BandError {
    #[error("band matrix is singular at pivot {0}")]
    Singular(usize),
    #[error("entry ({0}, {1}) lies outside the band")]
    OutsideBand(usize, usize),
}

impl BandMatrix {
    pub fn zeros(n: usize, kl: usize, ku: usize) -> Self {
        let width = 2 * kl + ku + 1;
        BandMatrix {
            n,
            kl,
            ku,
            width,
            data: vec![C64::new(0.0, 0.0); n * width],
            pivots: Vec::new(),
            factored: false,
        }
    }

    pub fn dim(&self) -> usize {
        self.n
    }

    #[inline]
    fn idx(&self, i: usize, j: usize) -> usize {
        self.row_base(i) + j
    }

    /// Storage index of (i, 0) shifted so that (i, j) lives at `row_base(i) + j`.
    #[inline]
    fn row_base(&self, i: usize) -> usize {
        i * (self.width - 1) + self.kl
    }

    /// Adds `v` to entry (i, j) of the unfactored matrix.
    pub fn add(&mut self, i: usize, j: usize, v: C64) -> Result<(), BandError> {
        if j + self.kl < i || j > i + self.ku || i >= self.n || j >= self.n {
            return Err(BandError::OutsideBand(i, j));
        }
        let k = self.idx(i, j);
        self.data[k] += v;
        Ok(())
    }

    /// In-place LU factorisation with partial (row) pivoting, as LAPACK `zgbtrf`.
    pub fn factor(&mut self) -> Result<(), BandError> {
        let n = self.n;
        let kl = self.kl;
        let ku_fill = self.ku + self.kl;
        self.pivots = vec![0; n];
        for k in 0..n {
            let last_row = (k + kl).min(n - 1);
            let mut p = k;
            let mut best = self.data[self.idx(k, k)].norm();
            for i in k + 1..=last_row {
                let v = self.data[self.idx(i, k)].norm();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            if best == 0.0 || !best.is_finite() {
                return Err(BandError::Singular(k));
            }
            self.pivots[k] = p;
            let last_col = (k + ku_fill).min(n - 1);
            if p != k {
                for j in k..=last_col {
                    let a = self.idx(k, j);
                    let b = self.idx(p, j);
                    self.data.swap(a, b);
                }
            }
            let inv_pivot = self.data[self.idx(k, k)].inv();
            for i in k + 1..=last_row {
                let ik = self.idx(i, k);
                let l = self.data[ik] * inv_pivot;
                self.data[ik] = l;
                if l == C64::new(0.0, 0.0) {
                    continue;
                }
                let row_k = self.row_base(k);
                let row_i = self.row_base(i);
                for j in k + 1..=last_col {
                    // idx(i, j) = row_i + j (offsets are relative to the row start)
                    let a = self.data[row_k + j];
                    self.data[row_i + j] -= l * a;
                }
            }
        }
        self.factored = true;
        Ok(())
    }

    /// Solves `A x = b` in place after [`factor`](Self::factor).
    pub fn solve_in_place(&self, b: &mut [C64]) {
        assert!(self.factored, "BandMatrix::solve_in_place before factor");
        let n = self.n;
        let kl = self.kl;
        let ku_fill = self.ku + self.kl;
        for k in 0..n {
            let p = self.pivots[k];
            if p != k {
                b.swap(k, p);
            }
            let bk = b[k];
            let row_start = k + 1;
            for (i, bi) in b
                .iter_mut()
                .enumerate()
                .take((k + kl).min(n - 1) + 1)
                .skip(row_start)
            {
                *bi -= self.data[self.idx(i, k)] * bk;
            }
        }
        for k in (0..n).rev() {
            let mut s = b[k];
            for j in k + 1..=(k + ku_fill).min(n - 1) {
                s -= self.data[self.idx(k, j)] * b[j];
            }
            b[k] = s / self.data[self.idx(k, k)];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn c(re: f64, im: f64) -> C64 {
        C64::new(re, im)
    }

    /// The algebraic square root against num-complex's polar one (independent route)
    /// over all quadrants and 60 decades of magnitude: equal to 4 ulps.
    #[test]
    fn algebraic_sqrt_matches_polar_sqrt() {
        for e in -30..30 {
            for k in 0..16 {
                let ang = std::f64::consts::PI * (k as f64 / 8.0 - 1.0) + 1e-3;
                let z = C64::from_polar(10f64.powi(e) * 1.7, ang);
                let (a, b) = (csqrt(z), z.sqrt());
                assert!(
                    (a - b).norm() <= 4.0 * f64::EPSILON * b.norm(),
                    "{z}: {a} vs {b}"
                );
            }
        }
        assert_eq!(csqrt(c(4.0, 0.0)), c(2.0, 0.0));
        assert_eq!(csqrt(c(-4.0, 0.0)), c(0.0, 2.0));
        assert_eq!(csqrt(c(0.0, 0.0)), c(0.0, 0.0));
    }

    #[test]
    fn band_lu_matches_dense_solve_with_pivoting_needed() {
        // A band matrix whose leading diagonal entry is tiny forces row swaps.
        let n = 9;
        let (kl, ku) = (2, 3);
        let mut band = BandMatrix::zeros(n, kl, ku);
        let mut dense = DMatrix::<C64>::zeros(n, n);
        for i in 0..n {
            for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
                let v = if i == j && i % 3 == 0 {
                    c(1e-12, 0.0)
                } else {
                    c(((i * 7 + j * 3) % 5) as f64 - 2.0, ((i + 2 * j) % 3) as f64)
                };
                band.add(i, j, v).unwrap();
                dense[(i, j)] = v;
            }
        }
        let rhs: Vec<C64> = (0..n).map(|i| c(i as f64 + 1.0, -(i as f64))).collect();
        let expected = dense
            .clone()
            .lu()
            .solve(&nalgebra::DVector::from_vec(rhs.clone()))
            .unwrap();
        band.factor().unwrap();
        let mut x = rhs;
        band.solve_in_place(&mut x);
        for i in 0..n {
            // Round-off bound for a 9×9 system of O(1) entries.
            assert!(
                (x[i] - expected[i]).norm() < 1e-9 * (1.0 + expected[i].norm()),
                "row {i}"
            );
        }
    }

    #[test]
    fn two_port_join_equals_dense_condensation() {
        // Two arbitrary symmetric 4×4 pieces; joining must equal eliminating the middle
        // node of the assembled 6×6 matrix.
        let p = |s: f64| {
            let aa = M2::new(c(4.0 * s, 0.1), c(1.0, 0.0), c(1.0, 0.0), c(3.0, 0.2));
            let ab = M2::new(c(-1.0, 0.0), c(0.5 * s, 0.0), c(-0.3, 0.0), c(-1.0, 0.05));
            let bb = M2::new(c(5.0, 0.3), c(-0.7, 0.0), c(-0.7, 0.0), c(2.0 + s, 0.0));
            TwoPort {
                aa,
                ab,
                ba: ab.transpose(),
                bb,
            }
        };
        let (a, b) = (p(1.0), p(2.0));
        let shunt = M2::new(c(0.5, 0.1), c(0.0, 0.0), c(0.0, 0.0), c(0.0, 0.0));
        assert_eq!(a.ba, a.ab.transpose());
        let j = a.then(&b, Some(&shunt)).unwrap();
        let mut d = DMatrix::<C64>::zeros(6, 6);
        let put = |d: &mut DMatrix<C64>, r: usize, cc: usize, m: &M2| {
            for i in 0..2 {
                for k in 0..2 {
                    d[(r + i, cc + k)] += m[(i, k)];
                }
            }
        };
        put(&mut d, 0, 0, &a.aa);
        put(&mut d, 0, 2, &a.ab);
        put(&mut d, 2, 0, &a.ba);
        put(&mut d, 2, 2, &(a.bb + b.aa + shunt));
        put(&mut d, 2, 4, &b.ab);
        put(&mut d, 4, 2, &b.ba);
        put(&mut d, 4, 4, &b.bb);
        // Schur complement onto DOFs {0,1,4,5}.
        let outer = [0usize, 1, 4, 5];
        let dii = d.view((2, 2), (2, 2)).into_owned().try_inverse().unwrap();
        for (r, &i) in outer.iter().enumerate() {
            for (cc, &k) in outer.iter().enumerate() {
                let mut v = d[(i, k)];
                for x in 0..2 {
                    for y in 0..2 {
                        v -= d[(i, 2 + x)] * dii[(x, y)] * d[(2 + y, k)];
                    }
                }
                let got = match (r / 2, cc / 2) {
                    (0, 0) => j.aa[(r % 2, cc % 2)],
                    (0, 1) => j.ab[(r % 2, cc % 2)],
                    (1, 0) => j.ba[(r % 2, cc % 2)],
                    _ => j.bb[(r % 2, cc % 2)],
                };
                assert!((got - v).norm() < 1e-12 * (1.0 + v.norm()));
            }
        }
    }
}
