//! Receptance of the infinite track whose spans are chains of Hermite elements
//! ([`SpanModel::Elements`](crate::model::track::SpanModel::Elements)).
//!
//! Every span holding a point is meshed with the uniform nodes plus its points, so those
//! spans differ (at the discretisation level) from the uniform spans of the semi-infinite
//! chains. The points therefore become nodes of a short block-tridiagonal chain whose
//! links are products of partial spans and powers of the span (taken from the doubling
//! iterates, in stiffness form), reduced by sweeps from both ends — the discrete model the
//! finite-element rail of [`fem`](crate::model::fem) solves, mesh for mesh.

use super::exact_chain::Rail;
use super::semi_infinite::{MAX_DOUBLING_STEPS, doubling_with_powers, mirror};
use super::{Loc, TrackError};
use crate::model::linalg::{C64, TwoPort, inv2};
use crate::model::track::{Element, Track};
use nalgebra::Vector2;

/// A run of elements inside a piece.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Seg {
    /// `q` consecutive elements of the uniform mesh (q ≤ elements per span).
    Uniform(usize),
    /// One element of another length (index into `ElementChain::elements`).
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

/// Chain of points on the element track, fixed for all frequencies.
#[derive(Clone, Debug)]
pub(super) struct ElementChain {
    /// Number of distinct nodes.
    nodes: usize,
    /// Parts linking node i to node i+1.
    links: Vec<Vec<Part>>,
    /// Piece between the left semi-infinite chain and node 0 (None: node 0 is at a support).
    left_end: Option<Part>,
    /// Piece between the last node and the right semi-infinite chain.
    right_end: Option<Part>,
    /// Distinct non-uniform elements used by the pieces.
    elements: Vec<Element>,
    /// The uniform element.
    uniform: Element,
    elements_per_span: usize,
    /// Largest span power 2^k needed.
    max_power: usize,
}

impl ElementChain {
    /// Layout for the distinct points `locs` (sorted along the track).
    pub fn new(track: &Track, locs: &[Loc]) -> Self {
        let l = track.spacing_m;
        let mass = track.mass_per_length();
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
        ElementChain {
            nodes: locs.len(),
            links,
            left_end,
            right_end,
            elements,
            uniform: Element::new(uniform_len, mass, l),
            elements_per_span: track.elements_per_span,
            max_power,
        }
    }

    /// Uniform-element powers E¹…E^{n_e} at one frequency (E^{n_e} is the bare span).
    fn uniform_powers(&self, rail: &Rail) -> Result<Vec<TwoPort>, TrackError> {
        let e = self.uniform.two_port(rail.ei, rail.omega);
        let mut pw = Vec::with_capacity(self.elements_per_span);
        pw.push(e);
        for q in 1..self.elements_per_span {
            let next = pw[q - 1].then(&e, None).ok_or(TrackError::Singular {
                freq_hz: rail.freq_hz,
                what: "clamped sub-span resonance",
            })?;
            pw.push(next);
        }
        Ok(pw)
    }

    fn chain(&self, segs: &[Seg], upow: &[TwoPort], rail: &Rail) -> Result<TwoPort, TrackError> {
        let sing = |what| TrackError::Singular {
            freq_hz: rail.freq_hz,
            what,
        };
        let get = |s: &Seg| match *s {
            Seg::Uniform(q) => upow[q - 1],
            Seg::Odd(i) => self.elements[i].two_port(rail.ei, rail.omega),
        };
        let mut it = segs.iter();
        let mut acc = get(it.next().ok_or(sing("empty piece"))?);
        for s in it {
            acc = acc
                .then(&get(s), None)
                .ok_or(sing("clamped sub-span resonance"))?;
        }
        Ok(acc)
    }

    fn span_from(upow: &[TwoPort], rail: &Rail) -> TwoPort {
        let mut span = upow[upow.len() - 1];
        span.aa[(0, 0)] += rail.half_support;
        span.bb[(0, 0)] += rail.half_support;
        span
    }

    /// One span with half a support at either end.
    pub fn span(&self, rail: &Rail) -> Result<TwoPort, TrackError> {
        Ok(Self::span_from(&self.uniform_powers(rail)?, rail))
    }

    /// Receptances into `out` (column-major, node index per point in `point_node`).
    pub fn receptance_into(
        &self,
        rail: &Rail,
        point_node: &[usize],
        sources: &[usize],
        out: &mut [C64],
    ) -> Result<(), TrackError> {
        let freq_hz = rail.freq_hz;
        let half = rail.half_support;
        let upow = self.uniform_powers(rail)?;
        let span = Self::span_from(&upow, rail);
        // Span powers 2^k come free with the doubling iterates.
        let mut powers = Vec::with_capacity(self.max_power.max(8));
        let (k_right, _) =
            doubling_with_powers(&span, MAX_DOUBLING_STEPS, self.max_power, Some(&mut powers))
                .ok_or(TrackError::NotConverged { freq_hz })?;
        // Mirror symmetry of the span: K_L = T K_R T, T = diag(1, −1).
        let k_left = mirror(&k_right);
        let sing = |what| TrackError::Singular { freq_hz, what };
        let piece = |part: &Part| -> Result<TwoPort, TrackError> {
            match part {
                Part::Left(el) => {
                    let mut p = self.chain(el, &upow, rail)?;
                    p.aa[(0, 0)] += half;
                    Ok(p)
                }
                Part::Right(el) => {
                    let mut p = self.chain(el, &upow, rail)?;
                    p.bb[(0, 0)] += half;
                    Ok(p)
                }
                Part::Inner(el) => self.chain(el, &upow, rail),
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

        let m = self.nodes;
        let k_left = match &self.left_end {
            Some(p) => piece(p)?.reduce_to_b(&k_left).ok_or(sing("left end"))?,
            None => k_left,
        };
        let k_right = match &self.right_end {
            Some(p) => piece(p)?.reduce_to_a(&k_right).ok_or(sing("right end"))?,
            None => k_right,
        };
        let mut links = Vec::with_capacity(m.saturating_sub(1));
        for parts in &self.links {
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
        // node's own flexibility G = (lt + rt)⁻¹, and one-link propagators away from a load
        // (the same for every source, so computed once).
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
        let mut to_next = Vec::with_capacity(m.saturating_sub(1));
        let mut from_next = Vec::with_capacity(m.saturating_sub(1));
        for k in 0..m.saturating_sub(1) {
            to_next.push(-(inv2(&(links[k].bb + rt[k + 1])).ok_or(sing("propagator"))?));
            from_next.push(-(inv2(&(links[k].aa + lt[k])).ok_or(sing("propagator"))?));
        }
        let np = point_node.len();
        let mut u = vec![Vector2::<C64>::zeros(); m];
        for (s, &src) in sources.iter().enumerate() {
            let j = *point_node.get(src).ok_or(TrackError::BadIndex(src))?;
            let g = inv2(&(lt[j] + rt[j])).ok_or(sing("node flexibility"))?;
            u[j] = g.column(0).into_owned();
            for k in j + 1..m {
                u[k] = to_next[k - 1] * (links[k - 1].ba * u[k - 1]);
            }
            for k in (0..j).rev() {
                u[k] = from_next[k] * (links[k].ab * u[k + 1]);
            }
            let col = &mut out[s * np..(s + 1) * np];
            for (o, &node) in col.iter_mut().zip(point_node) {
                *o = u[node][0];
            }
        }
        Ok(())
    }
}
