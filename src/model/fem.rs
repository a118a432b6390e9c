//! Finite-length finite-element track (banded complex solve), docs/model.md, "Finite-element track (cross-check)": the
//! independent cross-check of the symplectic solver. Same rail, supports and Hermite mesh,
//! but a plain finite rail of `n_spans` spans solved directly, so its only error against
//! the infinite track is the reflection from its free ends, which decays with length.

use super::linalg::{BandMatrix, C64};
use super::track::{Element, NODE_MERGE_M, Track};
use nalgebra::DMatrix;
use std::f64::consts::PI;

/// Failure of the finite-element solve.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FemError {
    #[error("finite-element track is singular at {freq_hz} Hz")]
    Singular { freq_hz: f64 },
    #[error("{0} spans cannot hold all points (need at least {1})")]
    TooShort(usize, usize),
}

/// A finite rail of `n_spans` spans centred on the points of interest, with supports at
/// every span end (half a support at the two outer ends, as if cut from the infinite track).
#[derive(Clone, Debug)]
pub struct FiniteTrack {
    track: Track,
    /// Node positions (m).
    nodes: Vec<f64>,
    /// Element between node e and e+1.
    elements: Vec<Element>,
    /// Nodes carrying a support and the fraction of k*_s each gets.
    supports: Vec<(usize, f64)>,
    point_node: Vec<usize>,
}

impl FiniteTrack {
    pub fn new(track: &Track, points_m: &[f64], n_spans: usize) -> Result<Self, FemError> {
        let l = track.spacing_m;
        let lo = points_m.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = points_m.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let first = (lo / l).floor() as i64;
        let last = (hi / l).floor() as i64;
        let covered = (last - first + 1) as usize;
        if n_spans < covered {
            return Err(FemError::TooShort(n_spans, covered));
        }
        let start = first - ((n_spans - covered) / 2) as i64;
        let mass = track.mass_per_length();
        let mut nodes = Vec::new();
        for j in start..start + n_spans as i64 {
            let x0 = j as f64 * l;
            let extra: Vec<f64> = points_m
                .iter()
                .map(|p| p - x0)
                .filter(|o| *o > 0.0 && *o < l)
                .collect();
            let mesh = track.span_nodes(&extra);
            let skip = usize::from(!nodes.is_empty());
            nodes.extend(mesh.iter().skip(skip).map(|o| x0 + o));
        }
        let elements = nodes
            .windows(2)
            .map(|w| Element::new(w[1] - w[0], mass, l))
            .collect();
        let supports = nodes
            .iter()
            .enumerate()
            .filter_map(|(i, x)| {
                let r = x / l - (x / l).round();
                (r.abs() * l < NODE_MERGE_M).then_some(i)
            })
            .map(|i| {
                (
                    i,
                    if i == 0 || i == nodes.len() - 1 {
                        0.5
                    } else {
                        1.0
                    },
                )
            })
            .collect();
        let point_node = points_m
            .iter()
            .map(|p| {
                nodes
                    .iter()
                    .enumerate()
                    .min_by(|a, b| (a.1 - p).abs().total_cmp(&(b.1 - p).abs()))
                    .map_or(0, |(i, _)| i)
            })
            .collect();
        Ok(FiniteTrack {
            track: track.clone(),
            nodes,
            elements,
            supports,
            point_node,
        })
    }

    /// Total degrees of freedom.
    pub fn dof_count(&self) -> usize {
        2 * self.nodes.len()
    }

    /// Receptance (m/N): entry (p, s) = displacement at point p per unit downward force at
    /// point `sources[s]`.
    pub fn receptance(&self, freq_hz: f64, sources: &[usize]) -> Result<DMatrix<C64>, FemError> {
        let omega = 2.0 * PI * freq_hz;
        let ei = self.track.complex_bending_stiffness(0.0);
        let ks = self.track.support_stiffness(freq_hz);
        let n = self.dof_count();
        let mut a = BandMatrix::zeros(n, 3, 3);
        let sing = || FemError::Singular { freq_hz };
        for (e, el) in self.elements.iter().enumerate() {
            let d = el.dynamic(ei, omega);
            for (r, row) in d.iter().enumerate() {
                for (c, v) in row.iter().enumerate() {
                    a.add(2 * e + r, 2 * e + c, *v).map_err(|_| sing())?;
                }
            }
        }
        for &(node, frac) in &self.supports {
            a.add(2 * node, 2 * node, ks * frac).map_err(|_| sing())?;
        }
        a.factor().map_err(|_| sing())?;
        let mut out = DMatrix::zeros(self.point_node.len(), sources.len());
        let mut rhs = vec![C64::new(0.0, 0.0); n];
        for (s, &src) in sources.iter().enumerate() {
            rhs.iter_mut().for_each(|v| *v = C64::new(0.0, 0.0));
            rhs[2 * self.point_node[src]] = C64::new(1.0, 0.0);
            a.solve_in_place(&mut rhs);
            for (p, &node) in self.point_node.iter().enumerate() {
                out[(p, s)] = rhs[2 * node];
            }
        }
        Ok(out)
    }
}
