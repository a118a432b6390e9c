//! The catalogue of responses a prediction reports (car body, bogies, wheelsets, rail at the
//! contacts and at the sensor point, contact forces): JSON name, PSD unit, and where each is read
//! from the pseudo response.

use super::inputs::EngineInputs;
use crate::model::lanes::{F4, Real, WIDTH, sin_cos};
use crate::model::linalg::C64;
use crate::model::pem::{CondensedFrequency, RESPONSE_COUNT, RESPONSE_LANES, pseudo_excitation};
use std::f64::consts::PI;

/// A response the engine reports: JSON name, unit, and how it is read from the pseudo
/// response (accelerations are −ω² × displacement).
#[derive(Clone, Copy, Debug)]
pub struct Response {
    pub name: &'static str,
    pub unit: &'static str,
    source: Source,
}

#[derive(Clone, Copy, Debug)]
enum Source {
    Vehicle(usize),
    RailContact(usize),
    RailSensor,
    Force(usize),
}

const ACC: &str = "(m/s^2)^2/Hz";
const ANG: &str = "(rad/s^2)^2/Hz";
const FORCE: &str = "N^2/Hz";

/// Every response, in the order of the `predict --json` schema.
pub const RESPONSES: [Response; 19] = [
    Response {
        name: "car_body_bounce_accel",
        unit: ACC,
        source: Source::Vehicle(0),
    },
    Response {
        name: "car_body_pitch_accel",
        unit: ANG,
        source: Source::Vehicle(1),
    },
    Response {
        name: "bogie1_bounce_accel",
        unit: ACC,
        source: Source::Vehicle(2),
    },
    Response {
        name: "bogie1_pitch_accel",
        unit: ANG,
        source: Source::Vehicle(3),
    },
    Response {
        name: "bogie2_bounce_accel",
        unit: ACC,
        source: Source::Vehicle(4),
    },
    Response {
        name: "bogie2_pitch_accel",
        unit: ANG,
        source: Source::Vehicle(5),
    },
    Response {
        name: "wheelset1_accel",
        unit: ACC,
        source: Source::Vehicle(6),
    },
    Response {
        name: "wheelset2_accel",
        unit: ACC,
        source: Source::Vehicle(7),
    },
    Response {
        name: "wheelset3_accel",
        unit: ACC,
        source: Source::Vehicle(8),
    },
    Response {
        name: "wheelset4_accel",
        unit: ACC,
        source: Source::Vehicle(9),
    },
    Response {
        name: "rail_contact1_accel",
        unit: ACC,
        source: Source::RailContact(0),
    },
    Response {
        name: "rail_contact2_accel",
        unit: ACC,
        source: Source::RailContact(1),
    },
    Response {
        name: "rail_contact3_accel",
        unit: ACC,
        source: Source::RailContact(2),
    },
    Response {
        name: "rail_contact4_accel",
        unit: ACC,
        source: Source::RailContact(3),
    },
    Response {
        name: "rail_sensor_accel",
        unit: ACC,
        source: Source::RailSensor,
    },
    Response {
        name: "contact_force1",
        unit: FORCE,
        source: Source::Force(0),
    },
    Response {
        name: "contact_force2",
        unit: FORCE,
        source: Source::Force(1),
    },
    Response {
        name: "contact_force3",
        unit: FORCE,
        source: Source::Force(2),
    },
    Response {
        name: "contact_force4",
        unit: FORCE,
        source: Source::Force(3),
    },
];

impl Response {
    /// Row of this response in [`CondensedFrequency::response_matrix`].
    const fn row(&self) -> usize {
        match self.source {
            Source::Vehicle(i) => i,
            Source::RailContact(i) => 10 + i,
            Source::RailSensor => 14,
            Source::Force(i) => 15 + i,
        }
    }

    /// Whether the PSD is of the acceleration (ω⁴ × displacement PSD) rather than the
    /// response itself (forces).
    const fn is_acceleration(&self) -> bool {
        !matches!(self.source, Source::Force(_))
    }
}

/// Rows (= [`RESPONSES`] indices) whose PSD is of the acceleration: all before the forces.
const ACCELERATION_ROWS: usize = 15;

// The fast kernels index PSDs by response-matrix row: RESPONSES lists the rows in order,
// accelerations first.
const _: () = {
    let mut i = 0;
    while i < RESPONSES.len() {
        assert!(RESPONSES[i].row() == i);
        assert!(RESPONSES[i].is_acceleration() == (i < ACCELERATION_ROWS));
        i += 1;
    }
    assert!(RESPONSES.len() == RESPONSE_COUNT);
};

/// Looks a response up by its JSON name.
pub fn response(name: &str) -> Option<&'static Response> {
    RESPONSES.iter().find(|o| o.name == name)
}

/// The pseudo excitation r̃_j = √S_r(f; v) e^{−iωt_j} (m/√Hz) of the four wheels at every
/// frequency of `freq_hz`: [`pseudo_excitation`](crate::model::pem::pseudo_excitation) with
/// the phase factors from [`sin_cos`] on [`WIDTH`] frequencies at a time instead of libm
/// (the same operations otherwise: ω = 2πf, phase −ω t_j, r̃ = (a cos, a sin)), so within a
/// few ulps of it (tests/predict_prepared.rs, `fast_per_passage_path_matches_the_libm_reference`).
pub(super) fn excitation_grid(
    inputs: &EngineInputs,
    speed_mps: f64,
    freq_hz: &[f64],
) -> Vec<[C64; 4]> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor supports AVX2 (checked just above).
        return unsafe { excitation_grid_avx2(inputs, speed_mps, freq_hz) };
    }
    excitation_grid_lanes(inputs, speed_mps, freq_hz)
}

/// [`excitation_grid`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn excitation_grid_avx2(inputs: &EngineInputs, speed_mps: f64, freq_hz: &[f64]) -> Vec<[C64; 4]> {
    excitation_grid_lanes(inputs, speed_mps, freq_hz)
}

#[inline(always)]
fn excitation_grid_lanes(inputs: &EngineInputs, speed_mps: f64, freq_hz: &[f64]) -> Vec<[C64; 4]> {
    let lags_s = inputs.vehicle.time_lags_s(speed_mps);
    let mut out = Vec::with_capacity(freq_hz.len());
    for ch in freq_hz.chunks(WIDTH) {
        // A short last chunk is padded with 0 Hz lanes, which are not kept.
        let f = F4::from_fn(|l| ch.get(l).copied().unwrap_or(0.0));
        let amp = F4::from_fn(|l| {
            inputs
                .irregularity
                .temporal_psd(f.lane(l), speed_mps)
                .sqrt()
        });
        let omega = f * (2.0 * PI);
        let mut re = [F4::splat(0.0); 4];
        let mut im = [F4::splat(0.0); 4];
        for j in 0..4 {
            let (s, c) = sin_cos(-omega * lags_s[j]);
            re[j] = amp * c;
            im[j] = amp * s;
        }
        for l in 0..ch.len() {
            out.push(std::array::from_fn(|j| {
                C64::new(re[j].lane(l), im[j].lane(l))
            }));
        }
    }
    out
}

/// The PSDs of every response on a grid, frequency by frequency (in grid order): one row of
/// [`RESPONSE_LANES`] values per frequency, [`RESPONSES`] order, the padding zero.
/// `predict` and `predict_prepared` both fill it through [`push`](Self::push), so their
/// PSDs are the same operations on the same operands.
pub(super) struct PsdTable {
    rows: Vec<[f64; RESPONSE_LANES]>,
}

impl PsdTable {
    pub fn with_capacity(n: usize) -> Self {
        PsdTable {
            rows: Vec::with_capacity(n),
        }
    }

    /// Appends the PSDs at `c.freq_hz` for the pseudo excitation `r` (of
    /// [`excitation_grid`] at that frequency): S_y = |R r̃|² (× ω⁴ for accelerations).
    #[inline]
    pub fn push(&mut self, c: &CondensedFrequency, r: &[C64; 4]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above).
            self.rows.push(unsafe { psd_row_avx2(c, r) });
            return;
        }
        self.rows.push(psd_row(c, r));
    }

    /// [`push`](Self::push) for every frequency of `condensed` with its excitation.
    pub fn extend(&mut self, condensed: &[CondensedFrequency], r: &[[C64; 4]]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above).
            unsafe { extend_avx2(&mut self.rows, condensed, r) };
            return;
        }
        extend_rows(&mut self.rows, condensed, r);
    }

    /// Adds `other` into this table, frequency by frequency (both on the same grid).
    pub fn accumulate(&mut self, other: &PsdTable) {
        for (a, b) in self.rows.iter_mut().zip(&other.rows) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
    }

    /// Multiplies every PSD by `factor` (1/N of an N-term sum).
    pub fn scale(&mut self, factor: f64) {
        for a in &mut self.rows {
            for x in a.iter_mut() {
                *x *= factor;
            }
        }
    }

    /// The rows, one per frequency.
    pub fn rows(&self) -> &[[f64; RESPONSE_LANES]] {
        &self.rows
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn psd_row_avx2(c: &CondensedFrequency, r: &[C64; 4]) -> [f64; RESPONSE_LANES] {
    psd_row(c, r)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn extend_avx2(
    rows: &mut Vec<[f64; RESPONSE_LANES]>,
    condensed: &[CondensedFrequency],
    r: &[[C64; 4]],
) {
    extend_rows(rows, condensed, r)
}

#[inline(always)]
fn extend_rows(
    rows: &mut Vec<[f64; RESPONSE_LANES]>,
    condensed: &[CondensedFrequency],
    r: &[[C64; 4]],
) {
    // A plain loop, so that psd_row is inlined here and compiled for the caller's target
    // features (through `Vec::extend` the fold was an out-of-line function without AVX2).
    rows.reserve(condensed.len());
    for (c, r) in condensed.iter().zip(r) {
        rows.push(psd_row(c, r));
    }
}

/// One row of [`PsdTable`]: per response |Σ_j R_j r̃_j|² with the products and sums of
/// [`CondensedFrequency::responses`] in the same order (((R₀r₀ + R₁r₁) + R₂r₂) + R₃r₃, the
/// num-complex product), × ω⁴ for accelerations; all rows side by side.
#[inline(always)]
fn psd_row(c: &CondensedFrequency, r: &[C64; 4]) -> [f64; RESPONSE_LANES] {
    let (re, im) = c.columns();
    let w2 = (2.0 * PI * c.freq_hz).powi(2);
    let w4 = w2 * w2;
    let mut out = [0.0; RESPONSE_LANES];
    // WIDTH rows at a time as lanes (each lane the same operations as one row alone).
    for (k, out) in out.chunks_exact_mut(WIDTH).enumerate() {
        let rows = |a: &[f64; RESPONSE_LANES]| F4::from_fn(|l| a[WIDTH * k + l]);
        let prod = |j: usize| {
            let (a, b) = (rows(&re[j]), rows(&im[j]));
            (a * r[j].re - b * r[j].im, a * r[j].im + b * r[j].re)
        };
        let (p0, p1, p2, p3) = (prod(0), prod(1), prod(2), prod(3));
        let y_re = ((p0.0 + p1.0) + p2.0) + p3.0;
        let y_im = ((p0.1 + p1.1) + p2.1) + p3.1;
        let s = y_re * y_re + y_im * y_im;
        // × ω⁴ for accelerations, × 1 (exact) for forces.
        let scale = F4::from_fn(|l| {
            if WIDTH * k + l < ACCELERATION_ROWS {
                w4
            } else {
                1.0
            }
        });
        out.copy_from_slice(&(scale * s).0);
    }
    out
}

/// The PSD arrays the straightforward way, one frequency and one response at a time:
/// libm's phase factors ([`pseudo_excitation`]), [`CondensedFrequency::responses`], |y|²
/// (× ω⁴ for accelerations). The reference of [`excitation_grid`] + [`PsdTable`].
pub(super) fn psd_reference(
    condensed: &[CondensedFrequency],
    inputs: &EngineInputs,
    speed_mps: f64,
) -> Vec<(String, Vec<f64>)> {
    let mut psd: Vec<Vec<f64>> = (0..RESPONSES.len())
        .map(|_| Vec::with_capacity(condensed.len()))
        .collect();
    for c in condensed {
        let r = pseudo_excitation(&inputs.vehicle, &inputs.irregularity, speed_mps, c.freq_hz);
        let y = c.responses(&r);
        let w2 = (2.0 * PI * c.freq_hz).powi(2);
        let w4 = w2 * w2;
        for (o, p) in RESPONSES.iter().zip(psd.iter_mut()) {
            let s = y[o.row()].norm_sqr();
            p.push(if o.is_acceleration() { w4 * s } else { s });
        }
    }
    RESPONSES
        .iter()
        .zip(psd)
        .map(|(o, p)| (o.name.to_string(), p))
        .collect()
}
