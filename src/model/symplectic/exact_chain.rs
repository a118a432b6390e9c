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

use super::semi_infinite::{matrix_power, mirror, semi_infinite};
use super::{Loc, TrackError};
use crate::model::exact_beam::BeamWaves;
use crate::model::linalg::{C64, M2, TwoPort, inv2, mul2, mulv2, neg_solve2};
use nalgebra::Vector2;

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
struct NodeMaps {
    /// Stiffness of everything left / right of the node.
    lt: M2,
    rt: M2,
    /// Moving right: node → next interface; own left interface → node.
    up_r: M2,
    down_r: M2,
    /// Moving left: node → own left interface; next interface → node.
    up_l: M2,
    down_l: M2,
}

/// The rail at one frequency: bending stiffness, ω and half a support stiffness.
#[derive(Clone, Copy, Debug)]
pub(super) struct Rail {
    pub ei: C64,
    pub omega: f64,
    pub half_support: C64,
    pub freq_hz: f64,
}

/// Per-frequency results of the node sweep: node flexibilities G = (lt + rt)⁻¹ and the
/// link maps u_{i+1} = to_next[i] u_i, u_i = from_next[i] u_{i+1}.
struct Sweep<'a> {
    g: &'a mut [M2],
    to_next: &'a mut [M2],
    from_next: &'a mut [M2],
    u: &'a mut [Vector2<C64>],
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

    fn waves(&self, rail: &Rail) -> BeamWaves {
        BeamWaves::new(rail.ei, self.mass_kg_per_m, rail.omega, self.spacing_m)
    }

    /// One span with half a support at either end.
    pub fn span(&self, rail: &Rail) -> Result<TwoPort, TrackError> {
        let mut s = checked(self.waves(rail).segment(self.spacing_m), rail)?;
        s.aa[(0, 0)] += rail.half_support;
        s.bb[(0, 0)] += rail.half_support;
        Ok(s)
    }

    /// Receptances into `out` (column-major, node index per point in `point_node`).
    pub fn receptance_into(
        &self,
        rail: &Rail,
        point_node: &[usize],
        sources: &[usize],
        out: &mut [C64],
    ) -> Result<(), TrackError> {
        let m = self.nodes.len();
        if m <= INLINE_NODES {
            let z = M2::zeros();
            let (mut g, mut tn, mut fnx) =
                ([z; INLINE_NODES], [z; INLINE_NODES], [z; INLINE_NODES]);
            let mut u = [Vector2::zeros(); INLINE_NODES];
            let sweep = Sweep {
                g: &mut g[..m],
                to_next: &mut tn[..m],
                from_next: &mut fnx[..m],
                u: &mut u[..m],
            };
            self.solve(rail, sweep, point_node, sources, out)
        } else {
            let z = M2::zeros();
            let (mut g, mut tn, mut fnx) = (vec![z; m], vec![z; m], vec![z; m]);
            let mut u = vec![Vector2::zeros(); m];
            let sweep = Sweep {
                g: &mut g,
                to_next: &mut tn,
                from_next: &mut fnx,
                u: &mut u,
            };
            self.solve(rail, sweep, point_node, sources, out)
        }
    }

    fn solve(
        &self,
        rail: &Rail,
        sw: Sweep<'_>,
        point_node: &[usize],
        sources: &[usize],
        out: &mut [C64],
    ) -> Result<(), TrackError> {
        let sing = |what| TrackError::Singular {
            freq_hz: rail.freq_hz,
            what,
        };
        let waves = self.waves(rail);
        let mut span = checked(waves.segment(self.spacing_m), rail)?;
        span.aa[(0, 0)] += rail.half_support;
        span.bb[(0, 0)] += rail.half_support;
        let (k_right, p_right, _) = semi_infinite(&span, rail.freq_hz)?;
        // Mirror symmetry of the span: K_L = T K_R T, T = diag(1, −1).
        let k_left = mirror(&k_right);

        // Stiffness either side of a node from its own span, and the one-step maps
        // between the node and its span's supports.
        let maps = |node: &Node| -> Result<NodeMaps, TrackError> {
            let Some((a, b)) = node.pieces else {
                let i = M2::identity();
                return Ok(NodeMaps {
                    lt: k_left,
                    rt: k_right,
                    up_r: i,
                    down_r: i,
                    up_l: i,
                    down_l: i,
                });
            };
            // Left piece: support half at its a end; right piece: at its b end.
            let mut lp = checked(waves.segment(a), rail)?;
            // A node at mid-span has two equal pieces.
            let mut rp = if a == b {
                lp
            } else {
                checked(waves.segment(b), rail)?
            };
            lp.aa[(0, 0)] += rail.half_support;
            rp.bb[(0, 0)] += rail.half_support;
            let up_l = neg_solve2(&(lp.aa + k_left), &lp.ab).ok_or(sing("left piece"))?;
            let lt = lp.bb + mul2(&lp.ba, &up_l);
            let up_r = neg_solve2(&(rp.bb + k_right), &rp.ba).ok_or(sing("right piece"))?;
            let rt = rp.aa + mul2(&rp.ab, &up_r);
            Ok(NodeMaps {
                lt,
                rt,
                up_r,
                down_r: neg_solve2(&(lp.bb + rt), &lp.ba).ok_or(sing("node"))?,
                up_l,
                down_l: neg_solve2(&(rp.aa + lt), &rp.ab).ok_or(sing("node"))?,
            })
        };
        let m = self.nodes.len();
        let mut prev = maps(&self.nodes[0])?;
        sw.g[0] = inv2(&(prev.lt + prev.rt)).ok_or(sing("node flexibility"))?;
        for i in 1..m {
            let cur = maps(&self.nodes[i])?;
            sw.g[i] = inv2(&(cur.lt + cur.rt)).ok_or(sing("node flexibility"))?;
            let (to_next, from_next) = match self.links[i - 1] {
                Link::Inner(len) => {
                    let p = checked(waves.segment(len), rail)?;
                    (
                        neg_solve2(&(p.bb + cur.rt), &p.ba).ok_or(sing("link"))?,
                        neg_solve2(&(p.aa + prev.lt), &p.ab).ok_or(sing("link"))?,
                    )
                }
                Link::Across(n) => {
                    // P_L^n = T P_R^n T (mirror symmetry).
                    let pn = matrix_power(&p_right, n);
                    (
                        mul2(&cur.down_r, &mul2(&pn, &prev.up_r)),
                        mul2(&prev.down_l, &mul2(&mirror(&pn), &cur.up_l)),
                    )
                }
            };
            sw.to_next[i - 1] = to_next;
            sw.from_next[i - 1] = from_next;
            prev = cur;
        }
        let np = point_node.len();
        let u = sw.u;
        for (s, &src) in sources.iter().enumerate() {
            let j = *point_node.get(src).ok_or(TrackError::BadIndex(src))?;
            u[j] = sw.g[j].column(0).into_owned();
            for k in j + 1..m {
                u[k] = mulv2(&sw.to_next[k - 1], &u[k - 1]);
            }
            for k in (0..j).rev() {
                u[k] = mulv2(&sw.from_next[k], &u[k + 1]);
            }
            let col = &mut out[s * np..(s + 1) * np];
            for (o, &node) in col.iter_mut().zip(point_node) {
                *o = u[node][0];
            }
        }
        Ok(())
    }
}

/// A segment whose entries are finite (an undamped clamped–clamped resonance is not).
fn checked(s: TwoPort, rail: &Rail) -> Result<TwoPort, TrackError> {
    let finite = |m: &M2| {
        m[(0, 0)].is_finite()
            && m[(0, 1)].is_finite()
            && m[(1, 0)].is_finite()
            && m[(1, 1)].is_finite()
    };
    if finite(&s.aa) && finite(&s.ab) {
        Ok(s)
    } else {
        Err(TrackError::Singular {
            freq_hz: rail.freq_hz,
            what: "clamped span resonance",
        })
    }
}
