//! Infinite periodic track by the symplectic (wave-propagation) method, physics.md §4.
//!
//! Per frequency the span between two supports is condensed onto its interfaces; the
//! semi-infinite chains on either side are reduced to 2×2 boundary stiffnesses `K_L`, `K_R`
//! by the doubling (cyclic-reduction) solution of the span's Riccati equation, which picks
//! the decaying waves without eigenvectors and stays robust where |μ| → 1. The points of
//! interest (contacts, sensors) become nodes of a short block-tridiagonal chain whose links
//! are products of partial spans and powers of the span (computed by repeated squaring in
//! stiffness form, which — unlike transfer-matrix powers Sᵏ — never excites growing waves).

use super::linalg::{C64, M2, TwoPort, inv2, max_abs};
use super::track::{Element, LIMITING_ABSORPTION, NODE_MERGE_M, Track};
use nalgebra::{DMatrix, Matrix4};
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
}

/// Where a point sits: span index and offset from the span's left support (0 = at it).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Loc {
    span: i64,
    offset_m: f64,
}

/// A run of elements inside a piece.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Seg {
    /// `q` consecutive elements of the uniform mesh (q ≤ elements per span).
    Uniform(usize),
    /// One element of another length (index into `Layout::elements`).
    Odd(usize),
}

#[derive(Clone, Debug)]
enum Part {
    /// Elements with a half support at the start.
    Left(Vec<Seg>),
    /// Elements with a half support at the end.
    Right(Vec<Seg>),
    /// Elements without supports (both ends inside one span).
    Inner(Vec<Seg>),
    /// `n` whole spans.
    Spans(u64),
}

/// Chain of points on the infinite track, fixed for all frequencies.
#[derive(Clone, Debug)]
struct Layout {
    /// Sorted distinct node positions (m).
    nodes: Vec<f64>,
    /// Node index of each point in the caller's order.
    point_node: Vec<usize>,
    /// Parts linking node i to node i+1.
    links: Vec<Vec<Part>>,
    /// Piece between the left semi-infinite chain and node 0 (None: node 0 is at a support).
    left_end: Option<Part>,
    /// Piece between the last node and the right semi-infinite chain.
    right_end: Option<Part>,
    /// Distinct non-uniform elements used by the pieces.
    elements: Vec<Element>,
    /// Largest span power 2^k needed.
    max_power: usize,
}

/// The infinite periodic track with a fixed set of points of interest (positions in m
/// along the track, positive in the direction of travel; supports at integer multiples of
/// the spacing).
#[derive(Clone, Debug)]
pub struct InfiniteTrack {
    track: Track,
    layout: Layout,
    uniform: Element,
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
    /// Doubling steps used.
    pub doubling_steps: usize,
}

impl SpanSolution {
    /// One-span propagator moving right, u_{n+1} = P_R u_n (physics.md §4.6).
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

    /// Transfer matrix S with v_{n+1} = S v_n, v = [u; f] (physics.md §4.3), scaled DOFs.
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

/// K_R of the semi-infinite chain of identical two-ports by doubling (physics.md §4.5).
/// Returns (K_R, steps) or None if it did not converge in `max_steps`.
///
/// For a reciprocal span (`ba = abᵀ`, symmetric `aa`, `bb`) the coupling blocks stay
/// transposes of each other (B = Aᵀ) and E, Eₛ stay symmetric, which halves the work.
pub fn doubling(span: &TwoPort, max_steps: usize) -> Option<(M2, usize)> {
    doubling_with_powers(span, max_steps, 0, None)
}

/// [`doubling`] that also records the span powers it passes through: after step k the
/// decimated chain consists of identical blocks of 2^k spans, whose two-port is
/// (aa, ab, bb) = (Eₛ, A, E − Eₛ). `powers[k]` receives the 2^k-span two-port for
/// k = 0 … max(steps, `min_powers` − 1), iterating past convergence if needed.
pub fn doubling_with_powers(
    span: &TwoPort,
    max_steps: usize,
    min_powers: usize,
    mut powers: Option<&mut Vec<TwoPort>>,
) -> Option<(M2, usize)> {
    let mut es = span.aa;
    let mut e = span.aa + span.bb;
    let mut a = span.ab;
    if let Some(p) = powers.as_deref_mut() {
        p.clear();
        p.push(*span);
    }
    let mut converged = None;
    for step in 1..=max_steps {
        let g = inv2(&e)?;
        let ag = a * g; // A G
        let ga = g * a; // G A
        let agb = sym_product(&ag, &a); // A G Aᵀ
        let bga = sym_product_t(&a, &ga); // Aᵀ G A
        es -= agb;
        e -= agb + bga;
        a = -(ag * a);
        if let Some(p) = powers.as_deref_mut() {
            p.push(TwoPort {
                aa: es,
                ab: a,
                ba: a.transpose(),
                bb: e - es,
            });
        }
        let tol = 1e-15 * max_abs(&e);
        if converged.is_none() && max_abs(&a) < tol {
            converged = Some((es, step));
        }
        if let Some(done) = converged
            && step + 1 >= min_powers
        {
            return Some(done);
        }
    }
    converged
}

/// X Yᵀ for a product known to be symmetric (upper triangle computed).
#[inline]
fn sym_product(x: &M2, y: &M2) -> M2 {
    let p00 = x[(0, 0)] * y[(0, 0)] + x[(0, 1)] * y[(0, 1)];
    let p01 = x[(0, 0)] * y[(1, 0)] + x[(0, 1)] * y[(1, 1)];
    let p11 = x[(1, 0)] * y[(1, 0)] + x[(1, 1)] * y[(1, 1)];
    M2::new(p00, p01, p01, p11)
}

/// Xᵀ Y for a product known to be symmetric (upper triangle computed).
#[inline]
fn sym_product_t(x: &M2, y: &M2) -> M2 {
    let p00 = x[(0, 0)] * y[(0, 0)] + x[(1, 0)] * y[(1, 0)];
    let p01 = x[(0, 0)] * y[(0, 1)] + x[(1, 0)] * y[(1, 1)];
    let p11 = x[(0, 1)] * y[(0, 1)] + x[(1, 1)] * y[(1, 1)];
    M2::new(p00, p01, p01, p11)
}

const MAX_DOUBLING_STEPS: usize = 90;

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

impl InfiniteTrack {
    /// Prepares the chain for `points_m` (any order, duplicates allowed).
    pub fn new(track: &Track, points_m: &[f64]) -> Self {
        let l = track.spacing_m;
        let mass = track.mass_per_length();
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

        // Mesh of every span that holds a point: uniform nodes + all its points.
        let span_mesh = |span: i64| -> Vec<f64> {
            let extra: Vec<f64> = locs
                .iter()
                .filter(|c| c.span == span)
                .map(|c| c.offset_m)
                .collect();
            track.span_nodes(&extra)
        };
        let uniform_len = l / track.elements_per_span as f64;
        let mut elements: Vec<Element> = Vec::new();
        let mut lengths: Vec<f64> = Vec::new();
        let mut elems_between = |span: i64, from: f64, to: f64| -> Vec<Seg> {
            let mesh = span_mesh(span);
            let inside: Vec<f64> = mesh
                .into_iter()
                .filter(|x| *x >= from - 1e-12 && *x <= to + 1e-12)
                .collect();
            let mut segs: Vec<Seg> = Vec::new();
            for w in inside.windows(2) {
                let len = w[1] - w[0];
                if (len - uniform_len).abs() < 1e-12 {
                    match segs.last_mut() {
                        Some(Seg::Uniform(q)) => *q += 1,
                        _ => segs.push(Seg::Uniform(1)),
                    }
                    continue;
                }
                let idx = match lengths.iter().position(|x| (x - len).abs() < 1e-12) {
                    Some(i) => i,
                    None => {
                        lengths.push(len);
                        elements.push(Element::new(len, mass, l));
                        elements.len() - 1
                    }
                };
                segs.push(Seg::Odd(idx));
            }
            segs
        };
        let mut links = Vec::new();
        let mut max_spans = 0u64;
        for w in locs.windows(2) {
            let (a, b) = (w[0], w[1]);
            let mut parts = Vec::new();
            if a.offset_m > 0.0 && b.offset_m > 0.0 && a.span == b.span {
                parts.push(Part::Inner(elems_between(a.span, a.offset_m, b.offset_m)));
            } else {
                let next_iface = if a.offset_m > 0.0 {
                    parts.push(Part::Right(elems_between(a.span, a.offset_m, l)));
                    a.span + 1
                } else {
                    a.span
                };
                let n = (b.span - next_iface) as u64;
                if n > 0 {
                    parts.push(Part::Spans(n));
                    max_spans = max_spans.max(n);
                }
                if b.offset_m > 0.0 {
                    parts.push(Part::Left(elems_between(b.span, 0.0, b.offset_m)));
                }
            }
            links.push(parts);
        }
        let first = locs[0];
        let last = locs[locs.len() - 1];
        let left_end = (first.offset_m > 0.0)
            .then(|| Part::Left(elems_between(first.span, 0.0, first.offset_m)));
        let right_end =
            (last.offset_m > 0.0).then(|| Part::Right(elems_between(last.span, last.offset_m, l)));
        let max_power = (64 - max_spans.leading_zeros()) as usize;
        InfiniteTrack {
            track: track.clone(),
            layout: Layout {
                nodes,
                point_node,
                links,
                left_end,
                right_end,
                elements,
                max_power,
            },
            uniform: Element::new(l / track.elements_per_span as f64, mass, l),
        }
    }

    pub fn track(&self) -> &Track {
        &self.track
    }

    /// Number of points given to [`new`](Self::new).
    pub fn point_count(&self) -> usize {
        self.layout.point_node.len()
    }

    fn bending(&self) -> C64 {
        let damped = self.track.rail.loss_factor > 0.0 || self.track.pad.is_damped();
        // Limiting absorption only where nothing else dissipates (see LIMITING_ABSORPTION);
        // the floor is also kept for the clamped-span poles of a lightly damped rail.
        let floor = if damped {
            LIMITING_ABSORPTION * 1e-2
        } else {
            LIMITING_ABSORPTION
        };
        self.track.complex_bending_stiffness(floor)
    }

    /// Uniform-element powers E¹…E^{n_e} at one frequency (E^{n_e} is the bare span).
    fn uniform_powers(
        &self,
        ei: C64,
        omega: f64,
        freq_hz: f64,
    ) -> Result<Vec<TwoPort>, TrackError> {
        let e = self.uniform.two_port(ei, omega);
        let mut pw = Vec::with_capacity(self.track.elements_per_span);
        pw.push(e);
        for q in 1..self.track.elements_per_span {
            let next = pw[q - 1].then(&e, None).ok_or(TrackError::Singular {
                freq_hz,
                what: "clamped sub-span resonance",
            })?;
            pw.push(next);
        }
        Ok(pw)
    }

    fn chain(
        &self,
        segs: &[Seg],
        upow: &[TwoPort],
        ei: C64,
        omega: f64,
        freq_hz: f64,
    ) -> Result<TwoPort, TrackError> {
        let get = |s: &Seg| match *s {
            Seg::Uniform(q) => upow[q - 1],
            Seg::Odd(i) => self.layout.elements[i].two_port(ei, omega),
        };
        let mut it = segs.iter();
        let mut acc = get(it.next().ok_or(TrackError::Singular {
            freq_hz,
            what: "empty piece",
        })?);
        for s in it {
            acc = acc.then(&get(s), None).ok_or(TrackError::Singular {
                freq_hz,
                what: "clamped sub-span resonance",
            })?;
        }
        Ok(acc)
    }

    fn span_from(
        &self,
        upow: &[TwoPort],
        freq_hz: f64,
        powers: Option<&mut Vec<TwoPort>>,
    ) -> Result<SpanSolution, TrackError> {
        let half = self.track.support_stiffness(freq_hz) * 0.5;
        let mut span = upow[upow.len() - 1];
        span.aa[(0, 0)] += half;
        span.bb[(0, 0)] += half;
        let (k_right, steps) =
            doubling_with_powers(&span, MAX_DOUBLING_STEPS, self.layout.max_power, powers)
                .ok_or(TrackError::NotConverged { freq_hz })?;
        // Mirror symmetry of the span: K_L = T K_R T, T = diag(1, −1).
        let k_left = M2::new(
            k_right[(0, 0)],
            -k_right[(0, 1)],
            -k_right[(1, 0)],
            k_right[(1, 1)],
        );
        Ok(SpanSolution {
            span,
            k_right,
            k_left,
            doubling_steps: steps,
        })
    }

    /// Span condensation and semi-infinite chain stiffnesses at one frequency.
    pub fn span_solution(&self, freq_hz: f64) -> Result<SpanSolution, TrackError> {
        let upow = self.uniform_powers(self.bending(), 2.0 * PI * freq_hz, freq_hz)?;
        self.span_from(&upow, freq_hz, None)
    }

    /// Receptance (m/N) at one frequency: entry (p, s) is the vertical displacement at point
    /// `p` per unit downward force at point `sources[s]` (points in the order given to new).
    pub fn receptance(&self, freq_hz: f64, sources: &[usize]) -> Result<DMatrix<C64>, TrackError> {
        let omega = 2.0 * PI * freq_hz;
        let ei = self.bending();
        let half = self.track.support_stiffness(freq_hz) * 0.5;
        let upow = self.uniform_powers(ei, omega, freq_hz)?;
        // Span powers 2^k come free with the doubling iterates.
        let mut powers = Vec::with_capacity(self.layout.max_power.max(8));
        let sol = self.span_from(&upow, freq_hz, Some(&mut powers))?;
        let sing = |what| TrackError::Singular { freq_hz, what };
        let piece = |part: &Part| -> Result<TwoPort, TrackError> {
            match part {
                Part::Left(el) => {
                    let mut p = self.chain(el, &upow, ei, omega, freq_hz)?;
                    p.aa[(0, 0)] += half;
                    Ok(p)
                }
                Part::Right(el) => {
                    let mut p = self.chain(el, &upow, ei, omega, freq_hz)?;
                    p.bb[(0, 0)] += half;
                    Ok(p)
                }
                Part::Inner(el) => self.chain(el, &upow, ei, omega, freq_hz),
                Part::Spans(n) => {
                    let mut acc: Option<TwoPort> = None;
                    for (bit, p) in powers.iter().enumerate() {
                        if n >> bit & 1 == 1 {
                            acc = Some(match acc {
                                None => *p,
                                Some(a) => a.then(p, None).ok_or(sing("span chain"))?,
                            });
                        }
                    }
                    acc.ok_or(sing("empty span chain"))
                }
            }
        };

        let m = self.layout.nodes.len();
        let k_left = match &self.layout.left_end {
            Some(p) => piece(p)?.reduce_to_b(&sol.k_left).ok_or(sing("left end"))?,
            None => sol.k_left,
        };
        let k_right = match &self.layout.right_end {
            Some(p) => piece(p)?
                .reduce_to_a(&sol.k_right)
                .ok_or(sing("right end"))?,
            None => sol.k_right,
        };
        let mut links = Vec::with_capacity(m.saturating_sub(1));
        for parts in &self.layout.links {
            let mut link: Option<TwoPort> = None;
            for part in parts {
                let p = piece(part)?;
                link = Some(match link {
                    None => p,
                    Some(a) => a.then(&p, None).ok_or(sing("link"))?,
                });
            }
            links.push(link.ok_or(sing("empty link"))?);
        }
        // Chain sweeps: stiffness of everything left (lt) and right (rt) of each node, the
        // node's own flexibility G = (lt + rt)⁻¹, and one-link propagators away from a load.
        let mut lt = vec![k_left; m];
        for i in 0..m - 1 {
            lt[i + 1] = links[i].reduce_to_b(&lt[i]).ok_or(sing("left sweep"))?;
        }
        let mut rt = vec![k_right; m];
        for i in (0..m - 1).rev() {
            rt[i] = links[i]
                .reduce_to_a(&rt[i + 1])
                .ok_or(sing("right sweep"))?;
        }
        let mut out = DMatrix::<C64>::zeros(self.layout.point_node.len(), sources.len());
        let mut u = vec![nalgebra::Vector2::<C64>::zeros(); m];
        for (s, &src) in sources.iter().enumerate() {
            let j = *self
                .layout
                .point_node
                .get(src)
                .ok_or(TrackError::BadIndex(src))?;
            let g = inv2(&(lt[j] + rt[j])).ok_or(sing("node flexibility"))?;
            u[j] = g.column(0).into_owned();
            for k in j + 1..m {
                let prop = inv2(&(links[k - 1].bb + rt[k])).ok_or(sing("propagator"))?;
                u[k] = -(prop * (links[k - 1].ba * u[k - 1]));
            }
            for k in (0..j).rev() {
                let prop = inv2(&(links[k].aa + lt[k])).ok_or(sing("propagator"))?;
                u[k] = -(prop * (links[k].ab * u[k + 1]));
            }
            for (p, &node) in self.layout.point_node.iter().enumerate() {
                out[(p, s)] = u[node][0];
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::pad::{Pad, PadDamping};
    use crate::model::track::Rail;

    fn track(l: f64, c: f64, eta_r: f64) -> Track {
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
    fn regression_values_of_physics_md_5_1() {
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
    fn invariants_of_physics_md_4_9_over_a_sweep() {
        for (l, c, eta) in [
            (0.6, 5e4, 0.0),
            (0.4284, 5e4, 0.0),
            (0.6, 0.0, 0.01),
            (0.6, 0.0, 0.0),
        ] {
            let t = track(l, c, eta);
            let it = InfiniteTrack::new(&t, &[0.13, 0.13 - 2.2, 0.13 - 12.6, 0.13 - 14.8, 0.05]);
            // physics.md §4.9 asks 1e-10 of a damped track. Undamped pads leave the rail-bounce
            // (uniform translation) cut-on with only the 1e-8 limiting absorption — rail loss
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
                    "Riccati {f} Hz"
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
                    "mirror {f} Hz ({l}, {c}, {eta}): {mirror:e}, {} steps",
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
                            "reciprocity {f} Hz ({l}, {c}, {eta}) {i} {j}: {r:e}"
                        );
                    }
                }
                f *= 1.37;
            }
        }
    }

    #[test]
    fn transfer_matrix_is_symplectic_and_carries_the_doubling_waves() {
        let t = track(0.6, 5e4, 0.0);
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
