//! Coupled vehicle–track pseudo-excitation solve (docs/model.md, "Coupled pseudo-excitation solve").
//!
//! The vehicle stands still over the track while the irregularity is drawn under the
//! wheels at speed v, so each wheel sees the same random profile delayed by t_j. For a
//! one-sided irregularity PSD S_r(f) the pseudo excitation r̃_j = √S_r e^{−iωt_j} gives
//! every response PSD as |ỹ|². Per frequency the 14×14 block system
//!
//! ```text
//! |  D_v        Bᵀ       | | z̃_v |   |  0  |
//! | −B      H + I/k_h    | | P̃   | = | −r̃  |
//! ```
//!
//! is solved (regular at ω → 0, where the free vehicle alone is singular).

use super::fem::{FemError, FiniteTrack};
use super::irregularity::Irregularity;
use super::lanes::{Cx, F4, Mask, Real, WIDTH};
use super::linalg::C64;
use super::symplectic::{InfiniteTrack, TrackError};
use super::track::Track;
use super::vehicle::{
    Mat10, Vehicle, condense_onto_wheels_lanes, dynamic_stiffness, has_suspension_pattern,
};
use nalgebra::{DMatrix, SMatrix, SVector};
use std::f64::consts::PI;

/// How the rail receptance is obtained.
#[derive(Clone, Debug)]
pub enum TrackSolver {
    /// Infinite periodic track, symplectic/doubling method (the default).
    Symplectic(InfiniteTrack),
    /// Finite-element rail of finite length (the cross-check).
    Fem(FiniteTrack),
    /// Rigid rail: H = 0.
    Rigid,
}

/// Which track solver to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrackMethod {
    Symplectic,
    Fem { spans: usize },
    Rigid,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    #[error(transparent)]
    Track(#[from] TrackError),
    #[error(transparent)]
    Fem(#[from] FemError),
    #[error("coupled vehicle–track system is singular at {0} Hz")]
    Singular(f64),
}

/// Complex pseudo responses at one frequency (displacements in m, forces in N, per √Hz).
#[derive(Clone, Copy, Debug)]
pub struct PseudoResponse {
    pub freq_hz: f64,
    /// Vehicle DOFs `[z_c, φ_c, z_t1, φ_t1, z_t2, φ_t2, z_w1..z_w4]`.
    pub vehicle: [C64; 10],
    /// Dynamic contact force increments P̃_j (positive = compression).
    pub contact_force: [C64; 4],
    /// Rail displacement at the four contacts.
    pub rail_contact: [C64; 4],
    /// Rail displacement at the sensor.
    pub rail_sensor: C64,
}

/// Excitation-independent quantities of the coupled solve at one frequency
/// ([`CoupledModel::condense`]): rail receptances and the matrix taking the pseudo
/// excitation at the four wheels to every response. Depends on the track, the vehicle,
/// k_h, the contact/sensor positions and the frequency — not on the speed or the
/// irregularity spectrum.
#[derive(Clone, Debug)]
pub struct CondensedFrequency {
    pub freq_hz: f64,
    /// Contact–contact rail receptance H (m/N).
    pub h: SMatrix<C64, 4, 4>,
    /// Sensor–contact receptance row h_s (m/N).
    pub hs: [C64; 4],
    /// Response per unit irregularity at each wheel, rows in [`RESPONSE_ROWS`] order, stored
    /// by columns: real parts `re[j][row]` and imaginary parts `im[j][row]` for wheel j,
    /// row [`RESPONSE_COUNT`] (the padding to [`RESPONSE_LANES`]) zero, so that the
    /// per-passage product with the excitation runs over contiguous rows.
    re: [[f64; RESPONSE_LANES]; 4],
    im: [[f64; RESPONSE_LANES]; 4],
}

/// [`RESPONSE_COUNT`] rounded up to a multiple of [`WIDTH`] (the row padding of
/// [`CondensedFrequency::columns`]).
pub const RESPONSE_LANES: usize = RESPONSE_COUNT.div_ceil(WIDTH) * WIDTH;

/// Fewest frequencies per thread in [`CoupledModel::condense_grid_threads`] (about
/// 0.2 ms of work at ~0.4 µs per frequency, well above a thread's spawn and join).
pub const MIN_FREQUENCIES_PER_THREAD: usize = 512;

/// Rows of [`CondensedFrequency::response_matrix`]: the vehicle DOFs
/// `[z_c, φ_c, z_t1, φ_t1, z_t2, φ_t2, z_w1..z_w4]` (m, rad), the rail at the four
/// contacts and at the sensor (m), the four contact forces (N).
pub const RESPONSE_ROWS: [&str; RESPONSE_COUNT] = [
    "z_c",
    "phi_c",
    "z_t1",
    "phi_t1",
    "z_t2",
    "phi_t2",
    "z_w1",
    "z_w2",
    "z_w3",
    "z_w4",
    "rail_1",
    "rail_2",
    "rail_3",
    "rail_4",
    "rail_sensor",
    "P_1",
    "P_2",
    "P_3",
    "P_4",
];

/// Number of rows of the response matrix.
pub const RESPONSE_COUNT: usize = 19;

/// The coupled model at one speed, ready to be evaluated frequency by frequency.
#[derive(Clone, Debug)]
pub struct CoupledModel {
    pub vehicle: Vehicle,
    matrices: (Mat10, Mat10, Mat10),
    /// The matrices couple the DOFs as a suspension does ([`has_suspension_pattern`]),
    /// so the structured wheel condensation applies.
    suspension_pattern: bool,
    pub hertz_n_per_m: f64,
    pub solver: TrackSolver,
    pub irregularity: Irregularity,
    pub speed_mps: f64,
    /// Contact positions X_1…X_4 along the track (m); supports at multiples of the spacing.
    pub contact_positions_m: [f64; 4],
    pub sensor_position_m: f64,
}

impl CondensedFrequency {
    /// Response to the irregularity amplitudes `r` at the four wheels (the per-excitation
    /// tail of [`CoupledModel::solve_with`], which calls this).
    pub fn solve(&self, r: [C64; 4]) -> Result<PseudoResponse, SolveError> {
        let y = self.responses(&r);
        let mut vehicle = [C64::new(0.0, 0.0); 10];
        vehicle.copy_from_slice(&y[..10]);
        Ok(PseudoResponse {
            freq_hz: self.freq_hz,
            vehicle,
            rail_contact: [y[10], y[11], y[12], y[13]],
            rail_sensor: y[14],
            contact_force: [y[15], y[16], y[17], y[18]],
        })
    }

    /// Every response (rows of [`RESPONSE_ROWS`]) to the amplitudes `r`.
    #[inline]
    pub fn responses(&self, r: &[C64; 4]) -> [C64; RESPONSE_COUNT] {
        self.response_matrix()
            .map(|row| row[0] * r[0] + row[1] * r[1] + row[2] * r[2] + row[3] * r[3])
    }

    /// Response per unit irregularity at each wheel: `y = R r`, rows in
    /// [`RESPONSE_ROWS`] order, one column per wheel.
    pub fn response_matrix(&self) -> [[C64; 4]; RESPONSE_COUNT] {
        std::array::from_fn(|i| std::array::from_fn(|j| C64::new(self.re[j][i], self.im[j][i])))
    }

    /// The response matrix by columns: (real, imaginary) parts, `[wheel][row]`, rows padded
    /// with zeros to [`RESPONSE_LANES`].
    #[inline(always)]
    pub fn columns(&self) -> (&[[f64; RESPONSE_LANES]; 4], &[[f64; RESPONSE_LANES]; 4]) {
        (&self.re, &self.im)
    }

    /// All zeros at 0 Hz: the buffer the batched solve writes into.
    fn zeroed() -> Self {
        let z = C64::new(0.0, 0.0);
        CondensedFrequency {
            freq_hz: 0.0,
            h: SMatrix::from_element(z),
            hs: [z; 4],
            re: [[0.0; RESPONSE_LANES]; 4],
            im: [[0.0; RESPONSE_LANES]; 4],
        }
    }

    /// Writes lane `l` of a batched response matrix into the columns (the padding row stays
    /// as it is, zero).
    #[inline(always)]
    fn set_columns<R: Real>(&mut self, resp: &[[Cx<R>; 4]; RESPONSE_COUNT], l: usize) {
        for (i, row) in resp.iter().enumerate() {
            for j in 0..4 {
                self.re[j][i] = row[j].re.lane(l);
                self.im[j][i] = row[j].im.lane(l);
            }
        }
    }
}

/// Pseudo excitation r̃_j = √S_r(f) e^{−iωt_j} (m/√Hz) of `vehicle` at `speed_mps`.
pub fn pseudo_excitation(
    vehicle: &Vehicle,
    irregularity: &Irregularity,
    speed_mps: f64,
    freq_hz: f64,
) -> [C64; 4] {
    let amp = irregularity.temporal_psd(freq_hz, speed_mps).sqrt();
    let omega = 2.0 * PI * freq_hz;
    vehicle
        .time_lags_s(speed_mps)
        .map(|t| C64::from_polar(amp, -omega * t))
}

impl CoupledModel {
    /// Builds the model with wheel 1 at `contact_phase_m` from a support and the sensor
    /// `sensor_offset_m` ahead of wheel 1 (negative = behind).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        vehicle: Vehicle,
        hertz_n_per_m: f64,
        track: &Track,
        method: TrackMethod,
        irregularity: Irregularity,
        speed_mps: f64,
        contact_phase_m: f64,
        sensor_offset_m: f64,
    ) -> Result<Self, SolveError> {
        let x = vehicle.wheel_offsets_m();
        let contact_positions_m = x.map(|xj| contact_phase_m - (x[0] - xj));
        let sensor_position_m = contact_phase_m + sensor_offset_m;
        let points = [
            contact_positions_m[0],
            contact_positions_m[1],
            contact_positions_m[2],
            contact_positions_m[3],
            sensor_position_m,
        ];
        let solver = match method {
            TrackMethod::Symplectic => TrackSolver::Symplectic(InfiniteTrack::new(track, &points)),
            TrackMethod::Fem { spans } => {
                TrackSolver::Fem(FiniteTrack::new(track, &points, spans)?)
            }
            TrackMethod::Rigid => TrackSolver::Rigid,
        };
        let matrices = vehicle.matrices();
        Ok(CoupledModel {
            suspension_pattern: has_suspension_pattern(&matrices.0, &matrices.1, &matrices.2),
            matrices,
            vehicle,
            hertz_n_per_m,
            solver,
            irregularity,
            speed_mps,
            contact_positions_m,
            sensor_position_m,
        })
    }

    /// Rail receptances: contact–contact H (4×4) and sensor–contact row h_s (m/N).
    pub fn track_receptance(
        &self,
        freq_hz: f64,
    ) -> Result<(SMatrix<C64, 4, 4>, [C64; 4]), SolveError> {
        // Column-major: point p (4 contacts, sensor) for source s at 5 s + p.
        let mut h = [C64::new(0.0, 0.0); 20];
        match &self.solver {
            TrackSolver::Symplectic(t) => t.receptance_into(freq_hz, &[0, 1, 2, 3], &mut h)?,
            TrackSolver::Fem(t) => {
                let m = t.receptance(freq_hz, &[0, 1, 2, 3])?;
                h.copy_from_slice(m.as_slice());
            }
            TrackSolver::Rigid => return Ok((SMatrix::zeros(), [C64::new(0.0, 0.0); 4])),
        }
        Ok((
            SMatrix::from_fn(|i, j| h[5 * j + i]),
            [h[4], h[9], h[14], h[19]],
        ))
    }

    /// Pseudo excitation r̃_j = √S_r(f) e^{−iωt_j} (m/√Hz).
    pub fn pseudo_excitation(&self, freq_hz: f64) -> [C64; 4] {
        pseudo_excitation(&self.vehicle, &self.irregularity, self.speed_mps, freq_hz)
    }

    /// Response to the given irregularity amplitudes at the four wheels.
    pub fn solve(&self, freq_hz: f64, r: [C64; 4]) -> Result<PseudoResponse, SolveError> {
        let (h, hs) = self.track_receptance(freq_hz)?;
        self.solve_with(freq_hz, &h, &hs, r)
    }

    /// As [`solve`](Self::solve) with precomputed rail receptances.
    ///
    /// The sprung DOFs are condensed first (their block D_ss is regular at every ω because
    /// the suspension ties them to the wheels), giving the vehicle's dynamic stiffness at
    /// the wheels K_w = D_ww − D_ws D_ss⁻¹ D_sw. With P = −K_w z_w and the contact law,
    /// ((I + k_h H) K_w + k_h I) z_w = k_h r̃ — a 4×4 system that stays regular at ω → 0
    /// where K_w (the free vehicle) is singular. Equivalent to the 14×14 block system of
    /// [`solve_block`](Self::solve_block), at a fraction of the cost.
    pub fn solve_with(
        &self,
        freq_hz: f64,
        h: &SMatrix<C64, 4, 4>,
        hs: &[C64; 4],
        r: [C64; 4],
    ) -> Result<PseudoResponse, SolveError> {
        let c = self.condense(freq_hz, h, hs)?;
        c.solve(r)
    }

    /// The excitation-independent part of [`solve_with`](Self::solve_with) at one frequency:
    /// the vehicle condensed onto its wheels (K_w and D_ss⁻¹ D_sw), the coupled 4×4 matrix
    /// A = (I + k_h H) K_w + k_h I and from it the matrix taking the pseudo excitation to
    /// every response: z_w = k_h A⁻¹ r̃, P = −K_w z_w, z_s = −D_ss⁻¹ D_sw z_w, rail
    /// z_r = H P, sensor h_s·P. None of it depends on the speed or the irregularity
    /// (these enter only through r̃), so it can be kept per frequency and reused for every
    /// passage.
    ///
    /// Fails where the coupled matrix is singular (nalgebra's LU with partial pivoting
    /// finds a zero pivot), for any right-hand side.
    pub fn condense(
        &self,
        freq_hz: f64,
        h: &SMatrix<C64, 4, 4>,
        hs: &[C64; 4],
    ) -> Result<CondensedFrequency, SolveError> {
        let omega = 2.0 * PI * freq_hz;
        let (k, c, m) = &self.matrices;
        let (kw, x) = if self.suspension_pattern {
            let (kw, x, bad) = condense_onto_wheels_lanes::<f64>(k, c, m, omega);
            if bad {
                return Err(SolveError::Singular(freq_hz));
            }
            (kw, x)
        } else {
            let dv = dynamic_stiffness(k, c, m, omega);
            let dss = dv.fixed_view::<6, 6>(0, 0).into_owned();
            let dsw = dv.fixed_view::<6, 4>(0, 6).into_owned();
            let dww = dv.fixed_view::<4, 4>(6, 6).into_owned();
            let x = dss.lu().solve(&dsw).ok_or(SolveError::Singular(freq_hz))?;
            let kw = dww - dsw.transpose() * x;
            (
                std::array::from_fn(|i| std::array::from_fn(|j| Cx::splat(kw[(i, j)]))),
                std::array::from_fn(|i| std::array::from_fn(|j| Cx::splat(x[(i, j)]))),
            )
        };
        let hl = std::array::from_fn(|i| std::array::from_fn(|j| Cx::splat(h[(i, j)])));
        let hsl = hs.map(Cx::splat);
        let (resp, bad) = coupled_response::<f64>(&kw, &x, &hl, &hsl, self.hertz_n_per_m);
        if bad {
            return Err(SolveError::Singular(freq_hz));
        }
        let mut c = CondensedFrequency::zeroed();
        c.freq_hz = freq_hz;
        c.h = *h;
        c.hs = *hs;
        c.set_columns(&resp, 0);
        Ok(c)
    }

    /// [`track_receptance`](Self::track_receptance) then [`condense`](Self::condense).
    pub fn condense_at(&self, freq_hz: f64) -> Result<CondensedFrequency, SolveError> {
        let (h, hs) = self.track_receptance(freq_hz)?;
        self.condense(freq_hz, &h, &hs)
    }

    /// [`condense_at`](Self::condense_at) for every frequency of `freq_hz`, in order,
    /// handed to `sink`; stops at the first failing frequency with its error (the
    /// receptance's before the vehicle's, as `condense_at`).
    ///
    /// Exact-span symplectic tracks with the suspension's coupling pattern run
    /// [`WIDTH`] frequencies side by side ([`lanes`](super::lanes), with AVX2 where the
    /// processor has it): bit for bit the values of `condense_at`, since every lane does
    /// the same IEEE operations. A batch with any lane needing the one-frequency path
    /// (singular block, doubling fallback) is redone one frequency at a time.
    ///
    /// With the cargo feature `parallel` the grid is split over
    /// [`std::thread::available_parallelism`] threads
    /// ([`condense_grid_threads`](Self::condense_grid_threads)); the values are the same
    /// bit for bit, since every frequency is computed independently of the others.
    pub fn condense_grid(
        &self,
        freq_hz: &[f64],
        sink: impl FnMut(&CondensedFrequency),
    ) -> Result<(), SolveError> {
        #[cfg(feature = "parallel")]
        {
            let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
            self.condense_grid_threads(freq_hz, threads, sink)
        }
        #[cfg(not(feature = "parallel"))]
        self.condense_grid_serial(freq_hz, sink)
    }

    /// [`condense_grid`](Self::condense_grid) on `threads` scoped threads, each taking one
    /// contiguous part of the grid (a multiple of [`WIDTH`] frequencies); the results are
    /// handed to `sink` in grid order once all parts are done, and the error is the first
    /// failing frequency's in grid order, as in the serial solve. Grids shorter than
    /// [`MIN_FREQUENCIES_PER_THREAD`] per thread use fewer threads (the spawn costs
    /// ~10–50 µs per thread). Same values bit for bit as one thread.
    pub fn condense_grid_threads(
        &self,
        freq_hz: &[f64],
        threads: usize,
        mut sink: impl FnMut(&CondensedFrequency),
    ) -> Result<(), SolveError> {
        let threads = threads
            .min(freq_hz.len() / MIN_FREQUENCIES_PER_THREAD)
            .max(1);
        if threads == 1 {
            return self.condense_grid_serial(freq_hz, sink);
        }
        let part = freq_hz.len().div_ceil(threads).div_ceil(WIDTH) * WIDTH;
        let parts: Vec<Result<Vec<CondensedFrequency>, SolveError>> = std::thread::scope(|s| {
            let handles: Vec<_> = freq_hz
                .chunks(part)
                .map(|ch| {
                    s.spawn(move || {
                        let mut v = Vec::with_capacity(ch.len());
                        self.condense_grid_serial(ch, |c| v.push(c.clone()))
                            .map(|()| v)
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
                .collect()
        });
        for p in parts {
            p?.iter().for_each(&mut sink);
        }
        Ok(())
    }

    /// [`condense_grid`](Self::condense_grid) on the calling thread.
    fn condense_grid_serial(
        &self,
        freq_hz: &[f64],
        mut sink: impl FnMut(&CondensedFrequency),
    ) -> Result<(), SolveError> {
        let lanes = self.suspension_pattern
            && matches!(&self.solver, TrackSolver::Symplectic(t) if t.has_lanes());
        if !lanes {
            for &f in freq_hz {
                sink(&self.condense_at(f)?);
            }
            return Ok(());
        }
        // The batch is written in place and handed out by reference (no per-frequency
        // moves of the 1.6 kB condensations).
        let mut batch: [CondensedFrequency; WIDTH] =
            std::array::from_fn(|_| CondensedFrequency::zeroed());
        let mut chunks = freq_hz.chunks_exact(WIDTH);
        for ch in &mut chunks {
            if self.condense_batch_dispatch([ch[0], ch[1], ch[2], ch[3]], &mut batch) {
                batch.iter().for_each(&mut sink);
            } else {
                for &f in ch {
                    sink(&self.condense_at(f)?);
                }
            }
        }
        for &f in chunks.remainder() {
            sink(&self.condense_at(f)?);
        }
        Ok(())
    }

    fn condense_batch_dispatch(
        &self,
        f: [f64; WIDTH],
        out: &mut [CondensedFrequency; WIDTH],
    ) -> bool {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above).
            return unsafe { self.condense_batch_avx2(f, out) };
        }
        self.condense_batch(f, out)
    }

    /// [`condense_batch`](Self::condense_batch) compiled for AVX2 (4 f64 per instruction).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn condense_batch_avx2(&self, f: [f64; WIDTH], out: &mut [CondensedFrequency; WIDTH]) -> bool {
        self.condense_batch(f, out)
    }

    /// [`WIDTH`] frequencies side by side, written into `out`; false (and `out` partly
    /// written) if any lane needs the one-frequency path.
    #[inline(always)]
    fn condense_batch(&self, f: [f64; WIDTH], out: &mut [CondensedFrequency; WIDTH]) -> bool {
        let TrackSolver::Symplectic(t) = &self.solver else {
            return false;
        };
        let fr = F4(f);
        let mut rec = [Cx::<F4>::zero(); 20];
        if t.receptance_lanes(fr, &[0, 1, 2, 3], &mut rec).is_err() {
            return false;
        }
        let h: [[Cx<F4>; 4]; 4] = std::array::from_fn(|i| std::array::from_fn(|j| rec[5 * j + i]));
        let hs: [Cx<F4>; 4] = std::array::from_fn(|j| rec[5 * j + 4]);
        let (k, c, m) = &self.matrices;
        let (kw, x, bad) = condense_onto_wheels_lanes::<F4>(k, c, m, fr * (2.0 * PI));
        if bad.any() {
            return false;
        }
        let (resp, bad) = coupled_response::<F4>(&kw, &x, &h, &hs, self.hertz_n_per_m);
        if bad.any() {
            return false;
        }
        for (l, o) in out.iter_mut().enumerate() {
            o.freq_hz = f[l];
            for i in 0..4 {
                for j in 0..4 {
                    o.h[(i, j)] = h[i][j].lane(l);
                }
                o.hs[i] = hs[i].lane(l);
            }
            o.set_columns(&resp, l);
        }
        true
    }

    fn response(
        freq_hz: f64,
        vehicle: [C64; 10],
        p: SVector<C64, 4>,
        h: &SMatrix<C64, 4, 4>,
        hs: &[C64; 4],
    ) -> PseudoResponse {
        let zr = h * p;
        let contact_force = [p[0], p[1], p[2], p[3]];
        let rail_sensor = hs.iter().zip(&contact_force).map(|(a, b)| a * b).sum();
        PseudoResponse {
            freq_hz,
            vehicle,
            contact_force,
            rail_contact: [zr[0], zr[1], zr[2], zr[3]],
            rail_sensor,
        }
    }

    /// Reference form: the full 14×14 block system of the module docs, solved directly.
    pub fn solve_block(
        &self,
        freq_hz: f64,
        h: &SMatrix<C64, 4, 4>,
        hs: &[C64; 4],
        r: [C64; 4],
    ) -> Result<PseudoResponse, SolveError> {
        let omega = 2.0 * PI * freq_hz;
        let (k, c, m) = &self.matrices;
        let dv = dynamic_stiffness(k, c, m, omega);
        let mut a = SMatrix::<C64, 14, 14>::zeros();
        a.fixed_view_mut::<10, 10>(0, 0).copy_from(&dv);
        let one = C64::new(1.0, 0.0);
        for j in 0..4 {
            a[(6 + j, 10 + j)] = one;
            a[(10 + j, 6 + j)] = -one;
            for i in 0..4 {
                a[(10 + i, 10 + j)] = h[(i, j)];
            }
            a[(10 + j, 10 + j)] += one / self.hertz_n_per_m;
        }
        let mut b = SVector::<C64, 14>::zeros();
        for j in 0..4 {
            b[10 + j] = -r[j];
        }
        let x = a.lu().solve(&b).ok_or(SolveError::Singular(freq_hz))?;
        let mut vehicle = [C64::new(0.0, 0.0); 10];
        vehicle.copy_from_slice(&x.as_slice()[..10]);
        let p = SVector::<C64, 4>::from_column_slice(&x.as_slice()[10..]);
        Ok(Self::response(freq_hz, vehicle, p, h, hs))
    }

    /// Pseudo response to the random irregularity at `freq_hz`.
    pub fn pseudo_response(&self, freq_hz: f64) -> Result<PseudoResponse, SolveError> {
        self.solve(freq_hz, self.pseudo_excitation(freq_hz))
    }
}

/// The response matrix of [`CoupledModel::condense`] per lane, and the lanes where the
/// coupled matrix is singular.
///
/// With H_c = H + I/k_h, the wheel displacements per unit irregularity solve
/// (I + H_c K_w) Z = I (the same Z = k_h A⁻¹ as the block system, A = (I + k_h H) K_w +
/// k_h I, but regular to form at ω → 0 where K_w is singular); Gaussian elimination with
/// partial pivoting (L1 magnitudes) per lane. Then P = −K_w Z, z_r = H P, z_s = −X Z,
/// the sensor h_s·P.
#[inline(always)]
fn coupled_response<R: Real>(
    kw: &[[Cx<R>; 4]; 4],
    x: &[[Cx<R>; 4]; 6],
    h: &[[Cx<R>; 4]; 4],
    hs: &[Cx<R>; 4],
    kh: f64,
) -> ([[Cx<R>; 4]; RESPONSE_COUNT], R::Mask) {
    let inv_kh = 1.0 / kh;
    // Augmented [I + H_c K_w | I].
    let mut a = [[Cx::<R>::zero(); 8]; 4];
    for i in 0..4 {
        for j in 0..4 {
            let mut s = Cx::zero();
            for l in 0..4 {
                let hc = if i == l { h[i][l] + inv_kh } else { h[i][l] };
                s += hc * kw[l][j];
            }
            a[i][j] = if i == j { s + 1.0 } else { s };
        }
        a[i][4 + i] = Cx::real(1.0);
    }
    let mut bad = R::Mask::splat(false);
    for col in 0..4 {
        for r in col + 1..4 {
            let swap = a[r][col].l1_norm().gt(a[col][col].l1_norm());
            if swap.any() {
                for j in col..8 {
                    let (p, q) = (a[col][j], a[r][j]);
                    a[col][j] = Cx::select(swap, q, p);
                    a[r][j] = Cx::select(swap, p, q);
                }
            }
        }
        let piv = a[col][col];
        let pl = piv.l1_norm();
        bad = bad.or(pl.gt(R::splat(0.0)).and(pl.is_finite()).not());
        let inv = piv.inv();
        for r in col + 1..4 {
            let l = a[r][col] * inv;
            for j in col + 1..8 {
                a[r][j] = a[r][j] - l * a[col][j];
            }
        }
    }
    let mut z = [[Cx::<R>::zero(); 4]; 4];
    for j in 0..4 {
        for row in (0..4).rev() {
            let mut v = a[row][4 + j];
            for c in row + 1..4 {
                v = v - a[row][c] * z[c][j];
            }
            z[row][j] = v / a[row][row];
        }
    }
    let mut resp = [[Cx::<R>::zero(); 4]; RESPONSE_COUNT];
    for j in 0..4 {
        let mut p = [Cx::<R>::zero(); 4];
        for (i, pi) in p.iter_mut().enumerate() {
            let mut s = Cx::zero();
            for l in 0..4 {
                s += kw[i][l] * z[l][j];
            }
            *pi = -s;
        }
        for i in 0..6 {
            let mut s = Cx::zero();
            for l in 0..4 {
                s += x[i][l] * z[l][j];
            }
            resp[i][j] = -s;
        }
        let mut sensor = Cx::zero();
        for i in 0..4 {
            let mut s = Cx::zero();
            for l in 0..4 {
                s += h[i][l] * p[l];
            }
            resp[6 + i][j] = z[i][j];
            resp[10 + i][j] = s;
            resp[15 + i][j] = p[i];
            sensor += hs[i] * p[i];
        }
        resp[14][j] = sensor;
    }
    (resp, bad)
}

/// The wheels of several identical cars, all coupled through the rail (docs/model.md,
/// "Whole trains"): per frequency the n×n system (n = 4·cars)
///
/// ```text
/// (I + (H + I/k_h) K) Z = I,   P̃ = −K Z r̃ = T r̃
/// ```
///
/// with H the rail receptance between all n contacts and K the block-diagonal matrix of the
/// cars' dynamic stiffnesses at their wheels (cars are not coupled mechanically: their only
/// coupling is through the rail). For one car this is the 4×4 solve of
/// [`CoupledModel::condense`], written for any n.
#[derive(Clone, Debug)]
pub struct CoupledTrain {
    pub vehicle: Vehicle,
    matrices: (Mat10, Mat10, Mat10),
    suspension_pattern: bool,
    pub hertz_n_per_m: f64,
    pub solver: TrackSolver,
    /// Contact positions of every wheel, car-major (m); supports at multiples of the spacing.
    pub contact_positions_m: Vec<f64>,
}

impl CoupledTrain {
    /// Wheel 1 of the leading car at `contact_phase_m` from a support; wheel k at
    /// `wheel_lags_m[k]` behind it (`wheel_lags_m.len()` a multiple of 4, car-major, lag 0
    /// first).
    pub fn new(
        vehicle: Vehicle,
        hertz_n_per_m: f64,
        track: &Track,
        method: TrackMethod,
        contact_phase_m: f64,
        wheel_lags_m: &[f64],
    ) -> Result<Self, SolveError> {
        let contact_positions_m: Vec<f64> =
            wheel_lags_m.iter().map(|d| contact_phase_m - d).collect();
        let solver = match method {
            TrackMethod::Symplectic => {
                TrackSolver::Symplectic(InfiniteTrack::new(track, &contact_positions_m))
            }
            TrackMethod::Fem { spans } => {
                TrackSolver::Fem(FiniteTrack::new(track, &contact_positions_m, spans)?)
            }
            TrackMethod::Rigid => TrackSolver::Rigid,
        };
        let matrices = vehicle.matrices();
        Ok(CoupledTrain {
            suspension_pattern: has_suspension_pattern(&matrices.0, &matrices.1, &matrices.2),
            matrices,
            vehicle,
            hertz_n_per_m,
            solver,
            contact_positions_m,
        })
    }

    /// Number of wheels n.
    pub fn wheel_count(&self) -> usize {
        self.contact_positions_m.len()
    }

    /// Rail receptance between all contacts, n×n (m/N).
    pub fn track_receptance(&self, freq_hz: f64) -> Result<DMatrix<C64>, SolveError> {
        let n = self.wheel_count();
        let sources: Vec<usize> = (0..n).collect();
        Ok(match &self.solver {
            TrackSolver::Symplectic(t) => t.receptance(freq_hz, &sources)?,
            TrackSolver::Fem(t) => t.receptance(freq_hz, &sources)?,
            TrackSolver::Rigid => DMatrix::zeros(n, n),
        })
    }

    /// The car's dynamic stiffness at its wheels K_w (N/m), as [`CoupledModel::condense`]
    /// forms it.
    pub fn wheel_stiffness(&self, freq_hz: f64) -> Result<SMatrix<C64, 4, 4>, SolveError> {
        let omega = 2.0 * PI * freq_hz;
        let (k, c, m) = &self.matrices;
        if self.suspension_pattern {
            let (kw, _, bad) = condense_onto_wheels_lanes::<f64>(k, c, m, omega);
            if bad {
                return Err(SolveError::Singular(freq_hz));
            }
            Ok(SMatrix::from_fn(|i, j| kw[i][j].lane(0)))
        } else {
            let dv = dynamic_stiffness(k, c, m, omega);
            let dss = dv.fixed_view::<6, 6>(0, 0).into_owned();
            let dsw = dv.fixed_view::<6, 4>(0, 6).into_owned();
            let dww = dv.fixed_view::<4, 4>(6, 6).into_owned();
            let x = dss.lu().solve(&dsw).ok_or(SolveError::Singular(freq_hz))?;
            Ok(dww - dsw.transpose() * x)
        }
    }

    /// T(f): the contact forces per unit irregularity at every wheel, P̃ = T r̃ (n×n, N/m).
    pub fn contact_force_matrix(&self, freq_hz: f64) -> Result<DMatrix<C64>, SolveError> {
        let h = self.track_receptance(freq_hz)?;
        let kw = self.wheel_stiffness(freq_hz)?;
        coupled_contact_forces(&h, &kw, self.hertz_n_per_m).ok_or(SolveError::Singular(freq_hz))
    }
}

/// T = −K (I + (H + I/k_h) K)⁻¹ for n wheels of identical cars (K block-diagonal with
/// `kw` per car of four wheels); `None` where the system is singular or not finite.
pub fn coupled_contact_forces(
    h: &DMatrix<C64>,
    kw: &SMatrix<C64, 4, 4>,
    kh: f64,
) -> Option<DMatrix<C64>> {
    let n = h.nrows();
    let inv_kh = 1.0 / kh;
    // A = I + (H + I/k_h) K, column block b of K only touches rows of block b.
    let mut a = DMatrix::<C64>::identity(n, n);
    for i in 0..n {
        for b in 0..n / 4 {
            for jj in 0..4 {
                let mut s = C64::new(0.0, 0.0);
                for ll in 0..4 {
                    let l = 4 * b + ll;
                    let hc = if i == l {
                        h[(i, l)] + inv_kh
                    } else {
                        h[(i, l)]
                    };
                    s += hc * kw[(ll, jj)];
                }
                a[(i, 4 * b + jj)] += s;
            }
        }
    }
    let z = a.lu().try_inverse()?;
    let mut t = DMatrix::<C64>::zeros(n, n);
    for b in 0..n / 4 {
        for ii in 0..4 {
            for j in 0..n {
                let mut s = C64::new(0.0, 0.0);
                for ll in 0..4 {
                    s += kw[(ii, ll)] * z[(4 * b + ll, j)];
                }
                t[(4 * b + ii, j)] = -s;
            }
        }
    }
    t.iter()
        .all(|z| z.re.is_finite() && z.im.is_finite())
        .then_some(t)
}
