//! Rail, supports and the Hermite beam element shared by both track solvers
//! (docs/model.md, "Rail and generator"). DOFs per node are `[z, θ̂]` with the scaled rotation θ̂ = l_ref·θ
//! (l_ref = support spacing), which keeps z- and θ-blocks of similar size (§4.8).

use super::linalg::{C64, M2, TwoPort};
use super::pad::{Pad, SleeperLayer};
use std::f64::consts::PI;

/// Euler–Bernoulli rail.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rail {
    pub youngs_modulus_pa: f64,
    pub second_moment_m4: f64,
    pub mass_per_length_kg_per_m: f64,
    /// Structural loss factor η_r (E → E(1 + iη_r)).
    pub loss_factor: f64,
}

/// Rail-borne electromagnetic generator: co-moving added mass and second moment of area.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Generator {
    pub added_mass_kg_per_m: f64,
    pub added_second_moment_m4: f64,
}

/// How the infinite-track solver represents the rail between two points of a span.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SpanModel {
    /// Exact (spectral) Euler–Bernoulli segments: the closed-form dynamic stiffness of a
    /// uniform beam, the limit of the element chain as its elements shrink
    /// ([`exact_beam`](super::exact_beam)). One segment per span or partial span.
    #[default]
    Exact,
    /// Chains of `elements_per_span` Hermite elements per span, nodes added at the points
    /// (the paper's 16-DOF substructure is 7 elements).
    Elements,
}

/// One rail on identical discrete supports at `x = n·spacing_m`.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    pub rail: Rail,
    pub generator: Option<Generator>,
    pub spacing_m: f64,
    /// Hermite elements per span (the paper's 16 DOFs per substructure = 7 elements): the
    /// mesh of [`SpanModel::Elements`] and of the finite-element rail.
    pub elements_per_span: usize,
    /// Rail representation of the infinite-track solver.
    pub span_model: SpanModel,
    pub pad: Pad,
    pub sleeper: Option<SleeperLayer>,
}

/// Smallest rail loss factor used by the infinite-chain solver. An undamped periodic track
/// has no decaying waves in its pass bands; this limiting absorption selects the outgoing
/// ones and keeps the clamped-span poles finite, changing results by ~1e-8 relative.
pub const LIMITING_ABSORPTION: f64 = 1e-8;

impl Track {
    /// Mass per length including the generator (kg/m).
    pub fn mass_per_length(&self) -> f64 {
        self.rail.mass_per_length_kg_per_m + self.generator.map_or(0.0, |g| g.added_mass_kg_per_m)
    }

    /// Real bending stiffness E(I + ΔI) (N·m²).
    pub fn bending_stiffness(&self) -> f64 {
        self.rail.youngs_modulus_pa
            * (self.rail.second_moment_m4
                + self.generator.map_or(0.0, |g| g.added_second_moment_m4))
    }

    /// Complex bending stiffness with the rail loss factor, floored at `min_loss`.
    pub fn complex_bending_stiffness(&self, min_loss: f64) -> C64 {
        C64::new(1.0, self.rail.loss_factor.max(min_loss)) * self.bending_stiffness()
    }

    /// Complex stiffness of one rail seat k*_s(f), including the sleeper layer if any (N/m).
    pub fn support_stiffness(&self, freq_hz: f64) -> C64 {
        let k = self.pad.complex_stiffness(freq_hz);
        match &self.sleeper {
            Some(s) => s.in_series(k, freq_hz),
            None => k,
        }
    }

    /// Uniform-translation (rail bounce) frequency √(K/(m l))/2π with support stiffness K.
    pub fn uniform_mode_hz(&self, support_n_per_m: f64) -> f64 {
        (support_n_per_m / (self.mass_per_length() * self.spacing_m)).sqrt() / (2.0 * PI)
    }

    /// Euler–Bernoulli pinned–pinned frequency (π/(2l²))√(EI/m).
    pub fn pinned_pinned_hz(&self) -> f64 {
        PI / (2.0 * self.spacing_m.powi(2))
            * (self.bending_stiffness() / self.mass_per_length()).sqrt()
    }

    /// Node offsets in one span: the uniform mesh of `elements_per_span` elements plus
    /// the `extra` points (offsets in [0, l)), sorted, duplicates (< 1 µm apart) merged.
    pub fn span_nodes(&self, extra: &[f64]) -> Vec<f64> {
        span_nodes(self.spacing_m, self.elements_per_span, extra)
    }
}

/// See [`Track::span_nodes`].
pub fn span_nodes(spacing_m: f64, elements: usize, extra: &[f64]) -> Vec<f64> {
    let mut nodes: Vec<f64> = (0..=elements)
        .map(|k| spacing_m * k as f64 / elements as f64)
        .collect();
    nodes.extend(extra.iter().copied().filter(|x| *x > 0.0 && *x < spacing_m));
    nodes.sort_by(f64::total_cmp);
    nodes.dedup_by(|a, b| (*a - *b).abs() < NODE_MERGE_M);
    nodes
}

/// Points closer than this are the same node (m).
pub const NODE_MERGE_M: f64 = 1e-6;

/// Element matrices in scaled DOFs, split so that D(ω) = K − ω²M is a cheap combination.
#[derive(Clone, Copy, Debug)]
pub struct Element {
    k: [[f64; 4]; 4],
    m: [[f64; 4]; 4],
}

impl Element {
    /// Hermite element of length `len_m` with unit bending stiffness (K scales with EI),
    /// mass per length `mass_kg_per_m`, in DOFs scaled by `l_ref_m`.
    pub fn new(len_m: f64, mass_kg_per_m: f64, l_ref_m: f64) -> Self {
        let l = len_m;
        let kb = [
            [12.0, 6.0 * l, -12.0, 6.0 * l],
            [6.0 * l, 4.0 * l * l, -6.0 * l, 2.0 * l * l],
            [-12.0, -6.0 * l, 12.0, -6.0 * l],
            [6.0 * l, 2.0 * l * l, -6.0 * l, 4.0 * l * l],
        ];
        let mb = [
            [156.0, 22.0 * l, 54.0, -13.0 * l],
            [22.0 * l, 4.0 * l * l, 13.0 * l, -3.0 * l * l],
            [54.0, 13.0 * l, 156.0, -22.0 * l],
            [-13.0 * l, -3.0 * l * l, -22.0 * l, 4.0 * l * l],
        ];
        let t = [1.0, 1.0 / l_ref_m, 1.0, 1.0 / l_ref_m];
        let mut k = [[0.0; 4]; 4];
        let mut m = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                k[i][j] = kb[i][j] * t[i] * t[j] / l.powi(3);
                m[i][j] = mb[i][j] * t[i] * t[j] * mass_kg_per_m * l / 420.0;
            }
        }
        Element { k, m }
    }

    /// Stiffness per unit EI (scaled DOFs).
    pub fn unit_stiffness(&self) -> &[[f64; 4]; 4] {
        &self.k
    }

    /// Consistent mass matrix (scaled DOFs).
    pub fn mass(&self) -> &[[f64; 4]; 4] {
        &self.m
    }

    /// Dynamic stiffness D = EI·K − ω²M as a 4×4 array.
    #[inline]
    pub fn dynamic(&self, ei: C64, omega: f64) -> [[C64; 4]; 4] {
        let w2 = omega * omega;
        let mut d = [[C64::new(0.0, 0.0); 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                d[i][j] = ei * self.k[i][j] - w2 * self.m[i][j];
            }
        }
        d
    }

    /// Dynamic stiffness as a two-port between the element's end nodes.
    #[inline]
    pub fn two_port(&self, ei: C64, omega: f64) -> TwoPort {
        let d = self.dynamic(ei, omega);
        let blk = |r: usize, c: usize| M2::new(d[r][c], d[r][c + 1], d[r + 1][c], d[r + 1][c + 1]);
        TwoPort {
            aa: blk(0, 0),
            ab: blk(0, 2),
            ba: blk(2, 0),
            bb: blk(2, 2),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn element_rigid_body_modes_and_mass() {
        let l_ref = 0.6;
        let e = Element::new(0.15, 60.0, l_ref);
        // Rigid translation [1,0,1,0] and rigid rotation (θ = 1 ⇒ z2 − z1 = L, θ̂ = l_ref)
        // give zero elastic force.
        let trans = [1.0, 0.0, 1.0, 0.0];
        let rot = [0.0, l_ref, 0.15, l_ref];
        for mode in [trans, rot] {
            for i in 0..4 {
                let f: f64 = (0..4).map(|j| e.k[i][j] * mode[j]).sum();
                assert!(f.abs() < 1e-9, "rigid mode force {f}");
            }
        }
        // Translational mass uᵀ M u = m L.
        let mt: f64 = (0..4)
            .map(|i| (0..4).map(|j| trans[i] * e.m[i][j] * trans[j]).sum::<f64>())
            .sum();
        assert!((mt - 60.0 * 0.15).abs() < 1e-12);
    }

    #[test]
    fn characteristic_frequencies() {
        let track = |l: f64, dm: f64| Track {
            rail: Rail {
                youngs_modulus_pa: 2.059e11,
                second_moment_m4: 3.217e-5,
                mass_per_length_kg_per_m: 60.64,
                loss_factor: 0.0,
            },
            generator: (dm > 0.0).then_some(Generator {
                added_mass_kg_per_m: dm,
                added_second_moment_m4: 1.454e-6,
            }),
            spacing_m: l,
            elements_per_span: 7,
            span_model: SpanModel::Elements,
            pad: Pad::constant(
                1.6e7,
                super::super::pad::PadDamping::ViscousHysteretic {
                    viscous_n_s_per_m: 0.0,
                    loss_factor: 0.0,
                },
            ),
            sleeper: None,
        };
        // Table of §5.3 (given to 0.1 Hz).
        for (l, dm, fu, fpp) in [
            (0.6, 0.0, 105.5, 1442.1),
            (0.6, 15.0, 94.5, 1320.1),
            (0.4284, 0.0, 124.9, 2828.8),
            (0.4284, 15.0, 111.8, 2589.4),
        ] {
            let t = track(l, dm);
            assert!((t.uniform_mode_hz(1.6e7) - fu).abs() < 0.06, "{l} {dm}");
            assert!(
                (t.pinned_pinned_hz() - fpp).abs() < 0.06,
                "{l} {dm} {}",
                t.pinned_pinned_hz()
            );
        }
    }
}
