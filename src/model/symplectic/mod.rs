//! Infinite periodic track by the symplectic (wave-propagation) method (docs/model.md,
//! "Infinite periodic track").
//!
//! Per frequency one span between two supports is condensed onto its interfaces — one
//! exact Euler–Bernoulli segment, or a chain of Hermite elements ([`SpanModel`]) — and the
//! semi-infinite chains on either side reduce to 2×2 boundary stiffnesses `K_L`, `K_R`
//! ([`semi_infinite`]: closed form from the two decaying propagation constants, or the
//! doubling (cyclic-reduction) solution of the span's Riccati equation, which picks the
//! decaying waves without eigenvectors and stays robust where |μ| → 1). The points of
//! interest (contacts, sensors) are then joined to these chains: [`exact_chain`] for
//! exact spans, [`element_chain`] for meshed spans. Neither ever forms transfer-matrix
//! powers Sᵏ, which would excite growing waves.

mod element_chain;
mod exact_chain;
pub mod semi_infinite;

use super::lanes::{Cx, Real};
use super::linalg::{C64, M2, TwoPort, inv2};
use super::track::{LIMITING_ABSORPTION, NODE_MERGE_M, SpanModel, Track};
use element_chain::ElementChain;
use exact_chain::{ExactChain, Rail, RailLanes};
use nalgebra::{DMatrix, Matrix4};
pub use semi_infinite::doubling;
use semi_infinite::{MAX_DOUBLING_STEPS, mirror};
use std::f64::consts::PI;

/// Failure of the infinite-track solve at one frequency.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackError {
    #[error("track dynamic stiffness is singular at {freq_hz} Hz ({what})")]
    Singular { freq_hz: f64, what: &'static str },
    #[error("doubling for the semi-infinite chain did not converge at {freq_hz} Hz")]
    NotConverged { freq_hz: f64 },
    #[error("point index {0} out of range")]
    BadIndex(usize),
    #[error("receptance buffer holds {got} values, {need} needed")]
    OutputSize { got: usize, need: usize },
}

/// Where a point sits: span index and offset from the span's left support (0 = at it).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Loc {
    span: i64,
    offset_m: f64,
}

fn locate(x: f64, l: f64) -> Loc {
    let mut span = (x / l).floor() as i64;
    let mut off = x - span as f64 * l;
    if off > l - NODE_MERGE_M {
        span += 1;
        off = 0.0;
    }
    if off < NODE_MERGE_M {
        off = 0.0;
    }
    Loc {
        span,
        offset_m: off,
    }
}

#[derive(Clone, Debug)]
enum Chain {
    Exact(ExactChain),
    Elements(ElementChain),
}

/// The infinite periodic track with a fixed set of points of interest (positions in m
/// along the track, positive in the direction of travel; supports at integer multiples of
/// the spacing).
#[derive(Clone, Debug)]
pub struct InfiniteTrack {
    track: Track,
    /// Node index of each point in the caller's order (nodes: distinct points, sorted).
    point_node: Vec<usize>,
    chain: Chain,
}

/// Per-frequency condensed quantities, exposed for diagnostics and invariant tests.
#[derive(Clone, Copy, Debug)]
pub struct SpanSolution {
    /// One span (half supports at both ends) condensed onto its interfaces, scaled DOFs.
    pub span: TwoPort,
    /// Stiffness of the semi-infinite chain to the right of an interface.
    pub k_right: M2,
    /// Stiffness of the semi-infinite chain to the left of an interface.
    pub k_left: M2,
    /// Doubling steps used (0: the closed form of [`semi_infinite`] was accepted).
    pub doubling_steps: usize,
}

impl SpanSolution {
    /// One-span propagator moving right, u_{n+1} = P_R u_n (docs/model.md, "One-span
    /// propagators").
    pub fn propagator_right(&self) -> Option<M2> {
        Some(-(inv2(&(self.span.bb + self.k_right))? * self.span.ba))
    }

    /// Propagation constants μ_R of the right-decaying waves (eigenvalues of P_R).
    pub fn propagation_constants(&self) -> Option<[C64; 2]> {
        let p = self.propagator_right()?;
        let tr = p[(0, 0)] + p[(1, 1)];
        let det = p[(0, 0)] * p[(1, 1)] - p[(0, 1)] * p[(1, 0)];
        let disc = (tr * tr - 4.0 * det).sqrt();
        Some([(tr + disc) / 2.0, (tr - disc) / 2.0])
    }

    /// Transfer matrix S with v_{n+1} = S v_n, v = [u; f], scaled DOFs.
    pub fn transfer_matrix(&self) -> Option<Matrix4<C64>> {
        let s = &self.span;
        let kab_inv = inv2(&s.ab)?;
        let s11 = -(kab_inv * s.aa);
        let s12 = kab_inv;
        let s21 = s.bb * kab_inv * s.aa - s.ba;
        let s22 = -(s.bb * kab_inv);
        let mut m = Matrix4::zeros();
        m.fixed_view_mut::<2, 2>(0, 0).copy_from(&s11);
        m.fixed_view_mut::<2, 2>(0, 2).copy_from(&s12);
        m.fixed_view_mut::<2, 2>(2, 0).copy_from(&s21);
        m.fixed_view_mut::<2, 2>(2, 2).copy_from(&s22);
        Some(m)
    }
}

impl InfiniteTrack {
    /// Prepares the chain for `points_m` (any order, duplicates allowed).
    pub fn new(track: &Track, points_m: &[f64]) -> Self {
        let l = track.spacing_m;
        let mut nodes: Vec<f64> = points_m.to_vec();
        nodes.sort_by(f64::total_cmp);
        nodes.dedup_by(|a, b| (*a - *b).abs() < NODE_MERGE_M);
        let point_node = points_m
            .iter()
            .map(|p| {
                nodes
                    .iter()
                    .position(|n| (n - p).abs() < NODE_MERGE_M)
                    .unwrap_or(0)
            })
            .collect();
        let locs: Vec<Loc> = nodes.iter().map(|x| locate(*x, l)).collect();
        let chain = match track.span_model {
            SpanModel::Exact => Chain::Exact(ExactChain::new(&locs, l, track.mass_per_length())),
            SpanModel::Elements => Chain::Elements(ElementChain::new(track, &locs)),
        };
        InfiniteTrack {
            track: track.clone(),
            point_node,
            chain,
        }
    }

    pub fn track(&self) -> &Track {
        &self.track
    }

    /// Number of points given to [`new`](Self::new).
    pub fn point_count(&self) -> usize {
        self.point_node.len()
    }

    /// The rail at one frequency.
    fn rail(&self, freq_hz: f64) -> Rail {
        let damped = self.track.rail.loss_factor > 0.0 || self.track.pad.is_damped();
        // Limiting absorption only where nothing else dissipates (see LIMITING_ABSORPTION);
        // the floor is also kept for the clamped-span poles of a lightly damped rail.
        let floor = if damped {
            LIMITING_ABSORPTION * 1e-2
        } else {
            LIMITING_ABSORPTION
        };
        Rail {
            ei: self.track.complex_bending_stiffness(floor),
            omega: 2.0 * PI * freq_hz,
            half_support: self.track.support_stiffness(freq_hz) * 0.5,
            freq_hz,
        }
    }

    /// Span condensation and semi-infinite chain stiffnesses at one frequency, K_R by the
    /// route the receptance takes (closed form or doubling for exact spans, doubling for
    /// element spans).
    pub fn span_solution(&self, freq_hz: f64) -> Result<SpanSolution, TrackError> {
        let rail = self.rail(freq_hz);
        let (span, k_right, steps) = match &self.chain {
            Chain::Exact(c) => {
                let span = c.span(&rail)?;
                let (k, _, steps) = semi_infinite::semi_infinite(&span, freq_hz)?;
                (span, k, steps)
            }
            Chain::Elements(c) => {
                let span = c.span(&rail)?;
                let (k, steps) = doubling(&span, MAX_DOUBLING_STEPS)
                    .ok_or(TrackError::NotConverged { freq_hz })?;
                (span, k, steps)
            }
        };
        Ok(SpanSolution {
            span,
            k_right,
            k_left: mirror(&k_right),
            doubling_steps: steps,
        })
    }

    /// Whether [`receptance_lanes`](Self::receptance_lanes) serves this track (exact spans).
    pub fn has_lanes(&self) -> bool {
        matches!(self.chain, Chain::Exact(_))
    }

    /// [`receptance_into`](Self::receptance_into) for one frequency per lane, bit for bit
    /// the same values. `Err(())` if the track has element spans or some lane needs the
    /// one-frequency path (a singular block or the doubling fallback): the caller then
    /// takes those frequencies one at a time, which also gives the proper error.
    #[inline(always)]
    pub fn receptance_lanes<R: Real>(
        &self,
        freq_hz: R,
        sources: &[usize],
        out: &mut [Cx<R>],
    ) -> Result<(), ()> {
        let Chain::Exact(c) = &self.chain else {
            return Err(());
        };
        if out.len() != self.point_count() * sources.len() {
            return Err(());
        }
        let one = self.rail(0.0);
        let rail = RailLanes {
            ei: Cx::splat(one.ei),
            omega: freq_hz * (2.0 * PI),
            half_support: Cx::from_fn(|i| self.track.support_stiffness(freq_hz.lane(i)) * 0.5),
        };
        c.receptance_lanes(&rail, &self.point_node, sources, out)
            .map_err(|_| ())
    }

    /// Receptance (m/N) at one frequency: entry (p, s) is the vertical displacement at point
    /// `p` per unit downward force at point `sources[s]` (points in the order given to new).
    pub fn receptance(&self, freq_hz: f64, sources: &[usize]) -> Result<DMatrix<C64>, TrackError> {
        let mut out = DMatrix::<C64>::zeros(self.point_count(), sources.len());
        self.receptance_into(freq_hz, sources, out.as_mut_slice())?;
        Ok(out)
    }

    /// [`receptance`](Self::receptance) into `out`, column-major: point p, source s at
    /// `out[s · point_count + p]`. Exact spans need no heap allocation for up to 8
    /// distinct points.
    pub fn receptance_into(
        &self,
        freq_hz: f64,
        sources: &[usize],
        out: &mut [C64],
    ) -> Result<(), TrackError> {
        let need = self.point_count() * sources.len();
        if out.len() != need {
            return Err(TrackError::OutputSize {
                got: out.len(),
                need,
            });
        }
        let rail = self.rail(freq_hz);
        match &self.chain {
            Chain::Exact(c) => c.receptance_into(&rail, &self.point_node, sources, out),
            Chain::Elements(c) => c.receptance_into(&rail, &self.point_node, sources, out),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::linalg::max_abs;
    use crate::model::pad::{Pad, PadDamping};
    use crate::model::track::Rail;

    fn track(l: f64, c: f64, eta_r: f64) -> Track {
        track_with(l, c, eta_r, SpanModel::Elements)
    }

    fn track_with(l: f64, c: f64, eta_r: f64, span_model: SpanModel) -> Track {
        Track {
            rail: Rail {
                youngs_modulus_pa: 2.059e11,
                second_moment_m4: 3.217e-5,
                mass_per_length_kg_per_m: 60.64,
                loss_factor: eta_r,
            },
            generator: None,
            spacing_m: l,
            elements_per_span: 8,
            span_model,
            pad: Pad::constant(
                1.6e7,
                PadDamping::ViscousHysteretic {
                    viscous_n_s_per_m: c,
                    loss_factor: 0.0,
                },
            ),
            sleeper: None,
        }
    }

    #[test]
    fn regression_values() {
        // Discrete columns of the §5.1 table (prototype, l = 0.6 m, n_e = 8, c = 5e4);
        // the table is printed to 4 decimals in nm/N, so compare to 1e-4 nm/N (+ rounding).
        let t = track(0.6, 5e4, 0.0);
        let it = InfiniteTrack::new(&t, &[0.0, 0.3]);
        for (f, at_support, mid) in [
            (20.0, (17.4401, -5.2153), (17.5020, -5.2084)),
            (150.0, (1.1051, -7.9341), (1.1878, -7.9342)),
            (500.0, (-0.8258, -1.5690), (-0.7455, -1.5764)),
            (1000.0, (-0.4382, -0.5043), (-0.3030, -0.5253)),
        ] {
            let h = it.receptance(f, &[0, 1]).unwrap();
            let hs = h[(0, 0)] * 1e9;
            let hm = h[(1, 1)] * 1e9;
            assert!(
                (hs - C64::new(at_support.0, at_support.1)).norm() < 2e-4,
                "{f} Hz support {hs}"
            );
            assert!(
                (hm - C64::new(mid.0, mid.1)).norm() < 2e-4,
                "{f} Hz mid-span {hm}"
            );
        }
    }

    #[test]
    fn invariants_over_a_sweep() {
        for (l, c, eta, model) in [
            (0.6, 5e4, 0.0, SpanModel::Elements),
            (0.4284, 5e4, 0.0, SpanModel::Elements),
            (0.6, 0.0, 0.01, SpanModel::Elements),
            (0.6, 0.0, 0.0, SpanModel::Elements),
            (0.6, 5e4, 0.0, SpanModel::Exact),
            (0.4284, 5e4, 0.0, SpanModel::Exact),
            (0.6, 0.0, 0.01, SpanModel::Exact),
            (0.6, 0.0, 0.0, SpanModel::Exact),
        ] {
            let t = track_with(l, c, eta, model);
            let it = InfiniteTrack::new(&t, &[0.13, 0.13 - 2.2, 0.13 - 12.6, 0.13 - 14.8, 0.05]);
            // 1e-10 for a damped track (docs/model.md, "Invariants checked by the tests").
            // Undamped pads leave the rail-bounce (uniform translation) cut-on with only the 1e-8 limiting absorption — rail loss
            // η_r acts on bending alone — so there the chain solve has a condition number ~1e8
            // and round-off alone is ~1e8·ε ≈ 2e-8 (also for the Riccati and mirror checks,
            // whose doubling then needs ~34 steps).
            let recip_tol = if c == 0.0 { 2e-8 } else { 1e-10 };
            let mut f = 0.5;
            while f <= 5000.0 {
                let sol = it.span_solution(f).unwrap();
                // Riccati residual of K_R: K_R = K_aa − K_ab (K_bb + K_R)⁻¹ K_ba.
                let s = sol.span;
                let res = s.aa - s.ab * inv2(&(s.bb + sol.k_right)).unwrap() * s.ba - sol.k_right;
                assert!(
                    max_abs(&res) <= recip_tol * max_abs(&sol.k_right),
                    "Riccati {f} Hz ({l}, {c}, {eta}, {model:?})"
                );
                // Mirror symmetry, checked against an independent doubling for K_L.
                let flipped = TwoPort {
                    aa: s.bb,
                    ab: s.ba,
                    ba: s.ab,
                    bb: s.aa,
                };
                let (kl, _) = doubling(&flipped, MAX_DOUBLING_STEPS).unwrap();
                let mirror = max_abs(&(kl - sol.k_left)) / max_abs(&sol.k_right);
                assert!(
                    mirror <= recip_tol,
                    "mirror {f} Hz ({l}, {c}, {eta}, {model:?}): {mirror:e}, {} steps",
                    sol.doubling_steps
                );
                // Decaying waves: |μ_R| < 1.
                for mu in sol.propagation_constants().unwrap() {
                    assert!(mu.norm() < 1.0, "|mu| = {} at {f} Hz", mu.norm());
                }
                let h = it.receptance(f, &[0, 1, 2, 3, 4]).unwrap();
                let scale = h.iter().map(|v| v.norm()).fold(0.0, f64::max);
                for i in 0..5 {
                    assert!(
                        h[(i, i)].im <= 1e-12 * scale,
                        "passivity at {f} Hz, point {i}"
                    );
                    for j in 0..5 {
                        assert!(h[(i, j)].is_finite());
                        let r = (h[(i, j)] - h[(j, i)]).norm() / scale;
                        assert!(
                            r <= recip_tol,
                            "reciprocity {f} Hz ({l}, {c}, {eta}, {model:?}) {i} {j}: {r:e}"
                        );
                    }
                }
                f *= 1.37;
            }
        }
    }

    /// The closed-form K_R (propagation constants + Cayley–Hamilton) against doubling, an
    /// independent algorithm (iterated cyclic reduction, no eigenvalues), over 0.5–5000 Hz
    /// for both span models, damped and undamped. Measured: ≤ 4e-13 relative for damped
    /// tracks, 6e-10 undamped (where the limiting absorption leaves a condition number
    /// ~1e8, so doubling itself carries ~1e8·ε, see the invariant test). Tolerances: 1e-11
    /// damped, 2e-8 undamped (the invariant tolerances). Also: exact spans of damped
    /// tracks take the closed form at every frequency (no silent fallback to doubling).
    #[test]
    fn closed_form_k_right_agrees_with_doubling() {
        for (c, eta) in [(5e4, 0.0), (0.0, 0.01), (0.0, 0.0)] {
            for model in [SpanModel::Exact, SpanModel::Elements] {
                let it = InfiniteTrack::new(&track_with(0.6, c, eta, model), &[0.0]);
                let tol = if c == 0.0 && eta == 0.0 { 2e-8 } else { 1e-11 };
                let mut f = 0.5;
                while f <= 5000.0 {
                    let sol = it.span_solution(f).unwrap();
                    let (kd, _) = doubling(&sol.span, MAX_DOUBLING_STEPS).unwrap();
                    let (k, _, steps) = semi_infinite::semi_infinite(&sol.span, f).unwrap();
                    let err = max_abs(&(k - kd)) / max_abs(&kd);
                    assert!(err <= tol, "{model:?} c = {c}, η = {eta}, {f} Hz: {err:e}");
                    if model == SpanModel::Exact && tol < 1e-10 {
                        assert_eq!(steps, 0, "{f} Hz: closed form rejected");
                    }
                    f *= 1.07;
                }
            }
        }
    }

    #[test]
    fn transfer_matrix_is_symplectic_and_carries_the_doubling_waves() {
        for model in [SpanModel::Elements, SpanModel::Exact] {
            let t = track_with(0.6, 5e4, 0.0, model);
            let it = InfiniteTrack::new(&t, &[0.0]);
            let j = {
                let mut j = Matrix4::<C64>::zeros();
                j[(0, 2)] = C64::new(1.0, 0.0);
                j[(1, 3)] = C64::new(1.0, 0.0);
                j[(2, 0)] = C64::new(-1.0, 0.0);
                j[(3, 1)] = C64::new(-1.0, 0.0);
                j
            };
            for f in [10.0, 150.0, 500.0, 1442.0, 2000.0] {
                let sol = it.span_solution(f).unwrap();
                // Scale forces by k_ref (§4.8) so the residual is relative.
                let k_ref = sol.span.aa[(0, 0)].norm();
                let mut s = sol.transfer_matrix().unwrap();
                for r in 0..2 {
                    for c in 2..4 {
                        s[(r, c)] *= k_ref;
                        s[(c, r)] /= k_ref;
                    }
                }
                let res = s.transpose() * j * s - j;
                assert!(
                    res.iter().map(|v| v.norm()).fold(0.0, f64::max) < 1e-9,
                    "symplectic at {f} Hz"
                );
                // An eigenvector x of P_R with eigenvalue μ gives the wave [x; K_R x] of S.
                let s = sol.transfer_matrix().unwrap();
                let p = sol.propagator_right().unwrap();
                for mu in sol.propagation_constants().unwrap() {
                    // Null vector of (P − μI).
                    let a = p - M2::identity() * mu;
                    let x = if a[(0, 1)].norm() > a[(0, 0)].norm() {
                        nalgebra::Vector2::new(a[(0, 1)], -a[(0, 0)])
                    } else {
                        nalgebra::Vector2::new(-a[(1, 1)], a[(1, 0)])
                    };
                    let fv = sol.k_right * x;
                    let v = nalgebra::Vector4::new(x[0], x[1], fv[0], fv[1]);
                    let r = s * v - v * mu;
                    let rz = (r[0].norm() + r[1].norm()) / (x[0].norm() + x[1].norm());
                    assert!(rz < 1e-8, "wave check at {f} Hz: {rz}");
                }
            }
        }
    }
}
