//! Receptance of the infinite track whose spans are exact Euler–Bernoulli segments
//! ([`SpanModel::Exact`](crate::model::track::SpanModel::Exact)).
//!
//! An exact segment does not depend on where a span is cut, so the rail to the right of
//! any interface is *the* semi-infinite chain (stiffness K_R), whatever points lie there.
//! The stiffness either side of a point therefore follows from its own span alone — the
//! partial span to the point condensed with K_L or K_R — with no sweep along the chain,
//! and the response to a point force travels from node to node with 2×2 maps: the
//! partial-span steps to and from the span's supports and P_R^n / P_L^n over n whole
//! spans. Everything lives on the stack for up to [`INLINE_NODES`] distinct points.

use super::semi_infinite::{
    MAX_DOUBLING_STEPS, Tp, doubling, matrix_power_lanes, semi_infinite_lanes,
};
use super::{Loc, TrackError};
use crate::model::exact_beam::{Segment, Waves};
use crate::model::lanes::{Cx, Failures, Mask, Mat2, Real, Vec2};
use crate::model::linalg::{C64, inv2};

/// Nodes held on the stack per frequency (more use the heap).
const INLINE_NODES: usize = 8;

/// A node and the lengths of the partial spans either side of it (m; None when the node
/// sits at a support).
#[derive(Clone, Copy, Debug)]
struct Node {
    pieces: Option<(f64, f64)>,
}

/// How node i is linked to node i+1.
#[derive(Clone, Copy, Debug)]
enum Link {
    /// Same span, both between its supports: one segment of this length (m).
    Inner(f64),
    /// Through `n` whole spans between the interface right of node i (node i itself if it
    /// sits at a support) and the interface left of node i+1 (or node i+1 itself).
    Across(u64),
}

/// Layout of the points on the exact-span track, fixed for all frequencies.
#[derive(Clone, Debug)]
pub(super) struct ExactChain {
    nodes: Vec<Node>,
    links: Vec<Link>,
    spacing_m: f64,
    mass_kg_per_m: f64,
}

/// Maps of one node at one frequency (scaled DOFs), needed while its links are formed.
#[derive(Clone, Copy, Debug)]
struct NodeMaps<R: Real> {
    /// Stiffness of everything left / right of the node.
    lt: Mat2<R>,
    rt: Mat2<R>,
    /// Moving right: node → next interface; own left interface → node.
    up_r: Mat2<R>,
    down_r: Mat2<R>,
    /// Moving left: node → own left interface; next interface → node.
    up_l: Mat2<R>,
    down_l: Mat2<R>,
}

/// The rail at one frequency: bending stiffness, ω and half a support stiffness.
#[derive(Clone, Copy, Debug)]
pub(super) struct Rail {
    pub ei: C64,
    pub omega: f64,
    pub half_support: C64,
    pub freq_hz: f64,
}

/// The rail per lane.
#[derive(Clone, Copy, Debug)]
pub(super) struct RailLanes<R: Real> {
    pub ei: Cx<R>,
    pub omega: R,
    pub half_support: Cx<R>,
}

/// Why a lane-wise solve stopped.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum LaneFailure {
    /// A singular block (first reason), in some lane.
    Singular(&'static str),
    /// A lane needs the doubling fallback, which runs one frequency at a time.
    NeedScalar,
    /// The doubling fallback failed (one frequency).
    Track(TrackError),
}

/// Per-frequency results of the node sweep: node flexibilities G = (lt + rt)⁻¹ and the
/// link maps u_{i+1} = to_next[i] u_i, u_i = from_next[i] u_{i+1}.
struct Sweep<'a, R: Real> {
    g: &'a mut [Mat2<R>],
    to_next: &'a mut [Mat2<R>],
    from_next: &'a mut [Mat2<R>],
    u: &'a mut [Vec2<R>],
}

/// Half a support added at the a end (`at_a`) or the b end of a segment's two-port.
#[inline(always)]
fn with_support<R: Real>(s: &Segment<R>, half: Cx<R>, at_a: bool) -> Tp<R> {
    let (mut aa, mut bb) = (s.aa(), s.bb());
    if at_a {
        aa.a += half;
    } else {
        bb.a += half;
    }
    Tp {
        aa,
        ab: s.ab(),
        ba: s.ba(),
        bb,
    }
}

impl ExactChain {
    /// Layout for the distinct points `locs` (sorted along the track).
    pub fn new(locs: &[Loc], spacing_m: f64, mass_kg_per_m: f64) -> Self {
        let l = spacing_m;
        let nodes = locs
            .iter()
            .map(|c| Node {
                pieces: (c.offset_m > 0.0).then(|| (c.offset_m, l - c.offset_m)),
            })
            .collect();
        let links = locs
            .windows(2)
            .map(|w| {
                let (a, b) = (w[0], w[1]);
                if a.offset_m > 0.0 && b.offset_m > 0.0 && a.span == b.span {
                    Link::Inner(b.offset_m - a.offset_m)
                } else {
                    let next_iface = if a.offset_m > 0.0 { a.span + 1 } else { a.span };
                    Link::Across((b.span - next_iface) as u64)
                }
            })
            .collect();
        ExactChain {
            nodes,
            links,
            spacing_m,
            mass_kg_per_m,
        }
    }

    #[inline(always)]
    fn waves<R: Real>(&self, rail: &RailLanes<R>) -> Waves<R> {
        Waves::new(rail.ei, self.mass_kg_per_m, rail.omega, self.spacing_m)
    }

    /// One span with half a support at either end, and the lanes where it is not finite.
    #[inline(always)]
    pub fn span_lanes<R: Real>(&self, rail: &RailLanes<R>) -> (Tp<R>, R::Mask) {
        let seg = self.waves(rail).segment(self.spacing_m);
        let mut span = with_support(&seg, rail.half_support, true);
        span.bb.a += rail.half_support;
        (span, seg.not_finite())
    }

    /// Receptances per lane into `out` (column-major, node index per point in
    /// `point_node`), without heap allocation for up to [`INLINE_NODES`] nodes.
    #[inline(always)]
    pub fn receptance_lanes<R: Real>(
        &self,
        rail: &RailLanes<R>,
        point_node: &[usize],
        sources: &[usize],
        out: &mut [Cx<R>],
    ) -> Result<(), LaneFailure> {
        let m = self.nodes.len();
        let z = Mat2::<R>::zero();
        let v = Vec2 {
            x: Cx::zero(),
            y: Cx::zero(),
        };
        if m <= INLINE_NODES {
            let (mut g, mut tn, mut fnx) =
                ([z; INLINE_NODES], [z; INLINE_NODES], [z; INLINE_NODES]);
            let mut u = [v; INLINE_NODES];
            let sweep = Sweep {
                g: &mut g[..m],
                to_next: &mut tn[..m],
                from_next: &mut fnx[..m],
                u: &mut u[..m],
            };
            self.solve(rail, sweep, point_node, sources, out)
        } else {
            let (mut g, mut tn, mut fnx) = (vec![z; m], vec![z; m], vec![z; m]);
            let mut u = vec![v; m];
            let sweep = Sweep {
                g: &mut g,
                to_next: &mut tn,
                from_next: &mut fnx,
                u: &mut u,
            };
            self.solve(rail, sweep, point_node, sources, out)
        }
    }

    #[inline(always)]
    fn solve<R: Real>(
        &self,
        rail: &RailLanes<R>,
        sw: Sweep<'_, R>,
        point_node: &[usize],
        sources: &[usize],
        out: &mut [Cx<R>],
    ) -> Result<(), LaneFailure> {
        let mut fail = Failures::<R::Mask>::none();
        let waves = self.waves(rail);
        let (span, bad) = self.span_lanes(rail);
        if bad.any() {
            return Err(LaneFailure::Singular("clamped span resonance"));
        }
        let (mut k_right, mut p_right, rejected) = semi_infinite_lanes(&span);
        if rejected.any() {
            if R::LANES > 1 {
                return Err(LaneFailure::NeedScalar);
            }
            // One frequency: doubling decides.
            let s = span.lane(0);
            let (k, _) = doubling(&s, MAX_DOUBLING_STEPS).ok_or(LaneFailure::Track(
                TrackError::NotConverged { freq_hz: f64::NAN },
            ))?;
            let g = inv2(&(s.bb + k)).ok_or(LaneFailure::Singular("semi-infinite chain"))?;
            let p = -(g * s.ba);
            k_right = Mat2::from_fn(|_| k);
            p_right = Mat2::from_fn(|_| p);
        }
        // Mirror symmetry of the span: K_L = T K_R T, T = diag(1, −1).
        let k_left = k_right.mirror();
        let half = rail.half_support;

        // Stiffness either side of a node from its own span, and the one-step maps
        // between the node and its span's supports.
        let mut maps = |node: &Node| -> NodeMaps<R> {
            let Some((a, b)) = node.pieces else {
                let i = Mat2::identity();
                return NodeMaps {
                    lt: k_left,
                    rt: k_right,
                    up_r: i,
                    down_r: i,
                    up_l: i,
                    down_l: i,
                };
            };
            let sa = waves.segment(a);
            // A node at mid-span has two equal pieces.
            let sb = if a == b { sa } else { waves.segment(b) };
            fail.add(
                sa.not_finite().or(sb.not_finite()),
                "clamped sub-span resonance",
            );
            // Left piece: support half at its a end; right piece: at its b end.
            let lp = with_support(&sa, half, true);
            let rp = with_support(&sb, half, false);
            let (up_l, b1) = lp.aa.add(&k_left).neg_solve(&lp.ab);
            let lt = lp.bb.add(&lp.ba.mul(&up_l));
            let (up_r, b2) = rp.bb.add(&k_right).neg_solve(&rp.ba);
            let rt = rp.aa.add(&rp.ab.mul(&up_r));
            let (down_r, b3) = lp.bb.add(&rt).neg_solve(&lp.ba);
            let (down_l, b4) = rp.aa.add(&lt).neg_solve(&rp.ab);
            fail.add(b1.or(b2), "partial span");
            fail.add(b3.or(b4), "node");
            NodeMaps {
                lt,
                rt,
                up_r,
                down_r,
                up_l,
                down_l,
            }
        };
        let m = self.nodes.len();
        let mut prev = maps(&self.nodes[0]);
        let mut node_bad = R::Mask::splat(false);
        let (g0, b0) = prev.lt.add(&prev.rt).inv();
        sw.g[0] = g0;
        node_bad = node_bad.or(b0);
        for i in 1..m {
            let cur = maps(&self.nodes[i]);
            let (gi, bi) = cur.lt.add(&cur.rt).inv();
            sw.g[i] = gi;
            node_bad = node_bad.or(bi);
            let (to_next, from_next) = match self.links[i - 1] {
                Link::Inner(len) => {
                    let p = waves.segment(len);
                    let (t, b1) = p.bb().add(&cur.rt).neg_solve(&p.ba());
                    let (f, b2) = p.aa().add(&prev.lt).neg_solve(&p.ab());
                    node_bad = node_bad.or(b1).or(b2).or(p.not_finite());
                    (t, f)
                }
                Link::Across(n) => {
                    // P_L^n = T P_R^n T (mirror symmetry).
                    let pn = matrix_power_lanes(&p_right, n);
                    (
                        cur.down_r.mul(&pn.mul(&prev.up_r)),
                        prev.down_l.mul(&pn.mirror().mul(&cur.up_l)),
                    )
                }
            };
            sw.to_next[i - 1] = to_next;
            sw.from_next[i - 1] = from_next;
            prev = cur;
        }
        fail.add(node_bad, "node flexibility");
        if let Some(what) = fail.first {
            return Err(LaneFailure::Singular(what));
        }
        let np = point_node.len();
        let u = sw.u;
        for (s, &src) in sources.iter().enumerate() {
            let j = *point_node
                .get(src)
                .ok_or(LaneFailure::Track(TrackError::BadIndex(src)))?;
            u[j] = Vec2 {
                x: sw.g[j].a,
                y: sw.g[j].c,
            };
            for k in j + 1..m {
                u[k] = sw.to_next[k - 1].mulv(&u[k - 1]);
            }
            for k in (0..j).rev() {
                u[k] = sw.from_next[k].mulv(&u[k + 1]);
            }
            let col = &mut out[s * np..(s + 1) * np];
            for (o, &node) in col.iter_mut().zip(point_node) {
                *o = u[node].x;
            }
        }
        Ok(())
    }

    /// One span with half a support at either end (one frequency).
    pub fn span(&self, rail: &Rail) -> Result<crate::model::linalg::TwoPort, TrackError> {
        let (span, bad) = self.span_lanes::<f64>(&rail.lanes());
        if bad {
            return Err(TrackError::Singular {
                freq_hz: rail.freq_hz,
                what: "clamped span resonance",
            });
        }
        Ok(span.lane(0))
    }

    /// Receptances into `out` (column-major, node index per point in `point_node`), one
    /// frequency.
    pub fn receptance_into(
        &self,
        rail: &Rail,
        point_node: &[usize],
        sources: &[usize],
        out: &mut [C64],
    ) -> Result<(), TrackError> {
        let z = Cx::<f64>::zero();
        let np = point_node.len();
        let mut buf = [z; 4 * INLINE_NODES];
        let mut heap = Vec::new();
        let lanes: &mut [Cx<f64>] = if out.len() <= buf.len() {
            &mut buf[..out.len()]
        } else {
            heap.resize(out.len(), z);
            &mut heap
        };
        debug_assert_eq!(out.len(), np * sources.len());
        self.receptance_lanes(&rail.lanes(), point_node, sources, lanes)
            .map_err(|e| match e {
                LaneFailure::Singular(what) => TrackError::Singular {
                    freq_hz: rail.freq_hz,
                    what,
                },
                LaneFailure::Track(TrackError::NotConverged { .. }) => TrackError::NotConverged {
                    freq_hz: rail.freq_hz,
                },
                LaneFailure::Track(e) => e,
                // One lane takes the doubling fallback itself and never asks for this.
                LaneFailure::NeedScalar => TrackError::Singular {
                    freq_hz: rail.freq_hz,
                    what: "lane fallback",
                },
            })?;
        for (o, l) in out.iter_mut().zip(lanes.iter()) {
            *o = l.lane(0);
        }
        Ok(())
    }
}

impl Rail {
    fn lanes(&self) -> RailLanes<f64> {
        RailLanes {
            ei: Cx::splat(self.ei),
            omega: self.omega,
            half_support: Cx::splat(self.half_support),
        }
    }
}
