//! Finite rail for the time-domain simulation: Hermite Euler–Bernoulli elements on
//! discrete pads (generalised Maxwell series) at the supports x = n·l, an optional sleeper
//! mass on a foundation spring–dashpot under each pad, and graded dashpots to ground in
//! the end zones so that waves leaving the region of interest are absorbed instead of
//! reflected.
//!
//! Degrees of freedom per rail node are `[z, θ̂]` with the scaled rotation θ̂ = l·θ of
//! `model::track::Element` (l = support spacing); a support node with a sleeper has a third
//! DOF, the sleeper's z, right after θ̂. The rail's self-weight is not applied (as in the
//! frequency-domain engine: only the wheel loads load the track).

use super::band::{LocalVector, SymBand};
use super::error::TimeDomainError;
use crate::model::pad::{MaxwellSeries, SleeperLayer};
use crate::model::track::{Element, NODE_MERGE_M, Track};

/// Geometry of the finite rail.
#[derive(Clone, Debug, PartialEq)]
pub struct RailLayout {
    /// Supports at n·l for n = `first_support` ..= `last_support`; the rail runs between
    /// the outer supports (free ends there).
    pub first_support: i64,
    pub last_support: i64,
    /// Hermite elements per span (≥ 4).
    pub elements_per_span: usize,
    /// Length of the graded damping zone at each rail end (m).
    pub damping_zone_m: f64,
    /// Dashpot to ground per unit rail length at the very end, growing as the square of the
    /// depth into the zone (N·s/m²).
    pub zone_damping_n_s_per_m2: f64,
    /// Points that must be nodes (sensors, force points) (m).
    pub extra_nodes_m: Vec<f64>,
}

/// One support (rail seat).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Support {
    pub node: usize,
    pub position_m: f64,
    /// DOF of the rail z at the support.
    pub rail_dof: usize,
    /// DOF of the sleeper under it, if the track has a sleeper layer.
    pub sleeper_dof: Option<usize>,
}

/// The assembled finite rail: constant matrices of M ü + C u̇ + K u + Σ pad arm forces = F.
/// K holds the rail bending, the pads' long-term springs k_∞ and the foundation springs;
/// C the pads' dashpots c_∞, foundation and end-zone dashpots (and stiffness-proportional
/// rail damping if requested); the pads' Maxwell arms are kept apart (internal variables).
#[derive(Clone, Debug)]
pub struct RailModel {
    nodes_m: Vec<f64>,
    node_dof: Vec<usize>,
    supports: Vec<Support>,
    dofs: usize,
    spacing_m: f64,
    pub(crate) k: SymBand,
    pub(crate) m: SymBand,
    pub(crate) c: SymBand,
    pad: MaxwellSeries,
    undamped_m: (f64, f64),
    bending_stiffness: f64,
}

/// Relative tolerance for matching a point to a node (as in the frequency-domain mesh).
const MERGE_M: f64 = NODE_MERGE_M;

impl RailModel {
    /// Assembles the rail of `track` (rail, generator, spacing, optional sleeper layer) on
    /// `layout`, with pads `pad` and stiffness-proportional rail damping factor
    /// `rail_stiffness_damping_s` (C += β K_rail, β in s).
    pub fn new(
        track: &Track,
        pad: &MaxwellSeries,
        layout: &RailLayout,
        rail_stiffness_damping_s: f64,
    ) -> Result<Self, TimeDomainError> {
        let l = track.spacing_m;
        let spans = layout.last_support - layout.first_support;
        if spans < 1 {
            return Err(TimeDomainError::InvalidParameter {
                name: "rail spans",
                value: spans as f64,
                reason: "the rail needs at least one span",
            });
        }
        if layout.elements_per_span < 4 {
            return Err(TimeDomainError::InvalidParameter {
                name: "elements_per_span",
                value: layout.elements_per_span as f64,
                reason: "at least 4 Hermite elements per span are needed",
            });
        }
        let x0 = layout.first_support as f64 * l;
        let x1 = layout.last_support as f64 * l;
        // Mesh: uniform elements per span plus the extra points of that span (the same rule
        // as the frequency-domain mesh, `Track::span_nodes`).
        let mut nodes_m: Vec<f64> = Vec::new();
        for j in layout.first_support..layout.last_support {
            let xs = j as f64 * l;
            let extra: Vec<f64> = layout
                .extra_nodes_m
                .iter()
                .map(|p| p - xs)
                .filter(|o| *o > 0.0 && *o < l)
                .collect();
            let mesh = crate::model::track::span_nodes(l, layout.elements_per_span, &extra);
            let skip = usize::from(!nodes_m.is_empty());
            nodes_m.extend(mesh.iter().skip(skip).map(|o| xs + o));
        }
        let is_support = |x: f64| {
            let r = x / l - (x / l).round();
            (r.abs() * l) < MERGE_M
        };
        let sleeper = track.sleeper;
        let mut node_dof = Vec::with_capacity(nodes_m.len());
        let mut supports = Vec::new();
        let mut next = 0usize;
        for (i, &x) in nodes_m.iter().enumerate() {
            node_dof.push(next);
            next += 2;
            if is_support(x) {
                let sleeper_dof = sleeper.map(|_| {
                    next += 1;
                    next - 1
                });
                supports.push(Support {
                    node: i,
                    position_m: (x / l).round() * l,
                    rail_dof: node_dof[i],
                    sleeper_dof,
                });
            }
        }
        let dofs = next;
        let kd = if sleeper.is_some() { 4 } else { 3 };
        let mut k = SymBand::zeros(dofs, kd);
        let mut m = SymBand::zeros(dofs, kd);
        let mut c = SymBand::zeros(dofs, kd);
        let ei = track.bending_stiffness();
        let mass = track.mass_per_length();
        for e in 0..nodes_m.len() - 1 {
            let len = nodes_m[e + 1] - nodes_m[e];
            let el = Element::new(len, mass, l);
            let dof = [
                node_dof[e],
                node_dof[e] + 1,
                node_dof[e + 1],
                node_dof[e + 1] + 1,
            ];
            let (ku, me) = (el.unit_stiffness(), el.mass());
            for a in 0..4 {
                for b in a..4 {
                    k.add(dof[a], dof[b], ei * ku[a][b])?;
                    m.add(dof[a], dof[b], me[a][b])?;
                    if rail_stiffness_damping_s > 0.0 {
                        c.add(dof[a], dof[b], rail_stiffness_damping_s * ei * ku[a][b])?;
                    }
                }
            }
        }
        for s in &supports {
            pad_block(&mut k, s, pad.static_stiffness_n_per_m())?;
            pad_block(&mut c, s, pad.viscous_n_s_per_m())?;
            if let (Some(sd), Some(layer)) = (s.sleeper_dof, sleeper) {
                foundation(&mut k, &mut c, &mut m, sd, &layer)?;
            }
        }
        // Graded end-zone dashpots, lumped at the nodes over half of each adjacent element.
        let zone = layout.damping_zone_m.max(0.0);
        if zone > 0.0 && layout.zone_damping_n_s_per_m2 > 0.0 {
            for (i, &x) in nodes_m.iter().enumerate() {
                let depth = ((x0 + zone - x).max(x - (x1 - zone))).max(0.0) / zone;
                if depth <= 0.0 {
                    continue;
                }
                let left = if i > 0 { x - nodes_m[i - 1] } else { 0.0 };
                let right = if i + 1 < nodes_m.len() {
                    nodes_m[i + 1] - x
                } else {
                    0.0
                };
                let cn = layout.zone_damping_n_s_per_m2 * depth * depth * 0.5 * (left + right);
                c.add(node_dof[i], node_dof[i], cn)?;
            }
        }
        Ok(RailModel {
            nodes_m,
            node_dof,
            supports,
            dofs,
            spacing_m: l,
            k,
            m,
            c,
            pad: *pad,
            undamped_m: (x0 + zone, x1 - zone),
            bending_stiffness: ei,
        })
    }

    pub fn dof_count(&self) -> usize {
        self.dofs
    }

    pub fn nodes_m(&self) -> &[f64] {
        &self.nodes_m
    }

    pub fn supports(&self) -> &[Support] {
        &self.supports
    }

    pub fn pad(&self) -> &MaxwellSeries {
        &self.pad
    }

    /// The rail between the damping zones (m).
    pub fn undamped_range_m(&self) -> (f64, f64) {
        self.undamped_m
    }

    /// Whole rail (m).
    pub fn range_m(&self) -> (f64, f64) {
        (self.nodes_m[0], self.nodes_m[self.nodes_m.len() - 1])
    }

    /// z DOF of the node at `x_m` (within 1 µm), if there is one.
    pub fn node_z_dof(&self, x_m: f64) -> Option<usize> {
        let i = self.nodes_m.partition_point(|n| *n < x_m - MERGE_M);
        (i < self.nodes_m.len() && (self.nodes_m[i] - x_m).abs() < MERGE_M)
            .then(|| self.node_dof[i])
    }

    /// Element holding `x_m` and the local coordinate ξ ∈ [0, 1].
    fn locate(&self, x_m: f64) -> Option<(usize, f64)> {
        let n = self.nodes_m.len();
        if !(x_m >= self.nodes_m[0] && x_m <= self.nodes_m[n - 1]) {
            return None;
        }
        let e = self.nodes_m.partition_point(|p| *p <= x_m).clamp(1, n - 1) - 1;
        let len = self.nodes_m[e + 1] - self.nodes_m[e];
        Some((e, ((x_m - self.nodes_m[e]) / len).clamp(0.0, 1.0)))
    }

    /// Consistent load vector of a unit downward point force at `x_m` (the Hermite shape
    /// functions at the point, in scaled DOFs), or its derivative with respect to the load
    /// position (`derivative = true`, per m). `None` outside the rail.
    pub fn load_vector(&self, x_m: f64, derivative: bool) -> Option<LocalVector> {
        let (e, xi) = self.locate(x_m)?;
        let len = self.nodes_m[e + 1] - self.nodes_m[e];
        let (za, zb) = (self.node_dof[e], self.node_dof[e + 1]);
        let s = len / self.spacing_m; // θ̂ = l·θ ⇒ the θ-shape functions divide by l
        let n = if derivative {
            [
                (-6.0 * xi + 6.0 * xi * xi) / len,
                s * (1.0 - 4.0 * xi + 3.0 * xi * xi) / len,
                (6.0 * xi - 6.0 * xi * xi) / len,
                s * (-2.0 * xi + 3.0 * xi * xi) / len,
            ]
        } else {
            [
                1.0 - 3.0 * xi * xi + 2.0 * xi.powi(3),
                s * (xi - 2.0 * xi * xi + xi.powi(3)),
                3.0 * xi * xi - 2.0 * xi.powi(3),
                s * (-xi * xi + xi.powi(3)),
            ]
        };
        let mut values = vec![0.0; zb + 2 - za];
        values[0] = n[0];
        values[1] = n[1];
        values[zb - za] = n[2];
        values[zb - za + 1] = n[3];
        Some(LocalVector { start: za, values })
    }

    /// Local flexibility of a point load inside its element (m/N) and its derivative with
    /// respect to the load position (m/N per m): the deflection under a load P at
    /// distances a, b from the element's ends, with both ends clamped, is
    /// P a³b³/(3 EI L³). The Hermite field N·u is exact at the nodes but, between them, is
    /// the cubic through the nodal values; adding this clamped-element term gives the exact
    /// static deflection under the load, so a load moving across elements sees no
    /// element-periodic stiffness variation (which would excite spurious lines at
    /// n·v/L_e). The term is massless (the element's own clamped modes lie orders of
    /// magnitude above any frequency of interest).
    pub fn local_flexibility(&self, x_m: f64) -> Option<(f64, f64)> {
        let (e, xi) = self.locate(x_m)?;
        let len = self.nodes_m[e + 1] - self.nodes_m[e];
        let q = xi * (1.0 - xi);
        let c = len.powi(3) * q.powi(3) / (3.0 * self.bending_stiffness);
        let dc = len * len * q * q * (1.0 - 2.0 * xi) / self.bending_stiffness;
        Some((c, dc))
    }

    /// Rail displacement at `x_m` interpolated with the shape functions (exact at nodes).
    pub fn interpolate(&self, u: &[f64], x_m: f64) -> Option<f64> {
        let n = self.load_vector(x_m, false)?;
        Some(dot_local(&n, u))
    }
}

/// Σ n_i u_i over the stored range of `n`.
pub fn dot_local(n: &LocalVector, u: &[f64]) -> f64 {
    n.values
        .iter()
        .zip(&u[n.start..n.start + n.values.len()])
        .map(|(a, b)| a * b)
        .sum()
}

/// Adds stiffness (or damping) `k` between the rail and the sleeper of support `s` (or the
/// ground if there is no sleeper): k·bbᵀ with b = e_rail − e_sleeper.
pub(crate) fn pad_block(a: &mut SymBand, s: &Support, k: f64) -> Result<(), TimeDomainError> {
    if k == 0.0 {
        return Ok(());
    }
    a.add(s.rail_dof, s.rail_dof, k)?;
    if let Some(sd) = s.sleeper_dof {
        a.add(sd, sd, k)?;
        a.add(s.rail_dof, sd, -k)?;
    }
    Ok(())
}

fn foundation(
    k: &mut SymBand,
    c: &mut SymBand,
    m: &mut SymBand,
    dof: usize,
    layer: &SleeperLayer,
) -> Result<(), TimeDomainError> {
    m.add(dof, dof, layer.mass_kg)?;
    k.add(dof, dof, layer.foundation_stiffness_n_per_m)?;
    c.add(dof, dof, layer.foundation_damping_n_s_per_m)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::pad::{Pad, PadDamping};
    use crate::model::track::Rail;
    use crate::simulation::time_domain::band::BandCholesky;

    fn track() -> Track {
        Track {
            rail: Rail {
                youngs_modulus_pa: 2.059e11,
                second_moment_m4: 3.217e-5,
                mass_per_length_kg_per_m: 60.64,
                loss_factor: 0.0,
            },
            generator: None,
            spacing_m: 0.6,
            elements_per_span: 4,
            span_model: crate::model::track::SpanModel::Elements,
            pad: Pad::constant(
                2e7,
                PadDamping::ViscousHysteretic {
                    viscous_n_s_per_m: 0.0,
                    loss_factor: 0.0,
                },
            ),
            sleeper: None,
        }
    }

    fn model(extra: &[f64]) -> RailModel {
        let t = track();
        let layout = RailLayout {
            first_support: -20,
            last_support: 20,
            elements_per_span: 4,
            damping_zone_m: 0.0,
            zone_damping_n_s_per_m2: 0.0,
            extra_nodes_m: extra.to_vec(),
        };
        RailModel::new(
            &t,
            &MaxwellSeries::new(2e7, 0.0, &[]).unwrap(),
            &layout,
            0.0,
        )
        .unwrap()
    }

    #[test]
    fn load_vectors_are_hermite_and_their_derivative_is_consistent() {
        let m = model(&[0.37]);
        assert!(m.node_z_dof(0.37).is_some());
        for x in [0.0, 0.05, 0.151, 0.37, 0.599, -3.3] {
            let n = m.load_vector(x, false).unwrap();
            // Rigid translation: the z shape functions sum to 1.
            let sum_z: f64 = [0, n.values.len() - 2].iter().map(|k| n.values[*k]).sum();
            assert!((sum_z - 1.0).abs() < 1e-12, "{x}");
            let h = 1e-6;
            let (a, b) = (
                m.load_vector(x - h, false).unwrap(),
                m.load_vector(x + h, false).unwrap(),
            );
            let d = m.load_vector(x, true).unwrap();
            if a.start == b.start {
                for k in 0..d.values.len() {
                    let fd = (b.values[k] - a.values[k]) / (2.0 * h);
                    assert!(
                        (fd - d.values[k]).abs() < 1e-5 * (1.0 + fd.abs()),
                        "{x} {k}"
                    );
                }
            }
        }
        assert!(m.load_vector(100.0, false).is_none());
    }

    #[test]
    fn clamped_element_term_makes_the_static_deflection_under_an_interior_load_exact() {
        // Coarse mesh: load at 0.23 m inside an element (elements 0.15 m long); refined
        // mesh: a node at the load (the Hermite solution is then exact at the load).
        // N·u + c_loc·P must equal the refined nodal value; N·u alone is off by c_loc·P.
        let x = 0.23;
        let p = 7e4;
        let solve = |m: &RailModel| {
            let b = m.load_vector(x, false).unwrap();
            let mut f = vec![0.0; m.dof_count()];
            b.add_to(p, &mut f);
            BandCholesky::new(&m.k).unwrap().solve_in_place(&mut f);
            f
        };
        let coarse = model(&[]);
        let fine = model(&[x]);
        let uc = solve(&coarse);
        let uf = solve(&fine);
        let exact = uf[fine.node_z_dof(x).unwrap()];
        let (c_loc, _) = coarse.local_flexibility(x).unwrap();
        let interpolated = coarse.interpolate(&uc, x).unwrap();
        assert!(((interpolated + c_loc * p) / exact - 1.0).abs() < 1e-10);
        assert!(
            (interpolated / exact - 1.0).abs() > 1e-6,
            "the correction matters"
        );
        // And it vanishes at the nodes.
        assert_eq!(coarse.local_flexibility(0.15).unwrap().0, 0.0);
    }
}
