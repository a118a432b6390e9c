//! The speed-independent part of a whole-train pass-by prediction: per grid frequency the
//! matrix T(f) taking the pseudo excitation at the 4N wheels to their contact forces, all
//! wheels coupled through the rail (docs/model.md, "Whole trains").

use super::consist::Consist;
use super::error::WaysideError;
use crate::model::linalg::C64;
use crate::model::pem::{CondensedFrequency, CoupledTrain, SolveError, TrackMethod};
use crate::model::track::Track;
use crate::model::vehicle::Vehicle;
use crate::predict::{EngineInputs, FrequencyGrid, PreparedTrack};

/// Rows of [`CondensedFrequency::response_matrix`] holding the contact forces P_1…P_4.
const CONTACT_ROWS: usize = 15;

/// Per grid frequency T(f) (P̃ = T r̃, n = 4N wheels, row-major n×n), for one consist on one
/// track state. Prepare once per track state and consist; the speed and the irregularity
/// spectrum enter only through r̃.
///
/// For one car T is taken from the vehicle's [`PreparedTrack`] (its 4×4 condensed solve), so
/// a one-car train gives bit for bit the single-vehicle prediction; for N > 1 it comes from
/// [`CoupledTrain`].
#[derive(Clone, Debug)]
pub struct PreparedTrain {
    pub(crate) consist: Consist,
    pub(crate) wheel_lags_m: Vec<f64>,
    track: Track,
    vehicle: Vehicle,
    hertz_n_per_m: f64,
    track_method: TrackMethod,
    contact_phase_m: f64,
    pub(crate) grid: FrequencyGrid,
    /// T per grid frequency, `n²` values each.
    pub(crate) t: Vec<C64>,
    /// The coupled model for off-grid frequencies (sleeper-passing lines), N > 1 only.
    pub(crate) model: Option<CoupledTrain>,
}

impl PreparedTrain {
    /// Prepares `consist` for `inputs` on `grid`: one car through [`PreparedTrack`], more
    /// through the n×n coupled solve at every grid frequency.
    pub fn new(
        inputs: &EngineInputs,
        consist: &Consist,
        grid: &FrequencyGrid,
    ) -> Result<PreparedTrain, WaysideError> {
        consist.validate(&inputs.vehicle)?;
        if consist.cars == 1 {
            let pt = PreparedTrack::new(inputs, grid)?;
            return Self::from_track(&pt, inputs, consist);
        }
        let model = Self::coupled(inputs, consist)?;
        let n = consist.wheel_count();
        let mut t = Vec::with_capacity(grid.points.max(2) * n * n);
        for f in grid.frequencies() {
            let m = model.contact_force_matrix(f)?;
            t.extend((0..n * n).map(|k| m[(k / n, k % n)]));
        }
        Ok(Self::assemble(inputs, consist, grid, t, Some(model)))
    }

    /// The n×n coupled solve at every grid frequency for any N, one car included (the
    /// general path [`new`](Self::new) uses for N > 1; for N = 1 it checks that path against
    /// the 4×4 condensed solve).
    pub fn new_coupled(
        inputs: &EngineInputs,
        consist: &Consist,
        grid: &FrequencyGrid,
    ) -> Result<PreparedTrain, WaysideError> {
        consist.validate(&inputs.vehicle)?;
        let model = Self::coupled(inputs, consist)?;
        let n = consist.wheel_count();
        let mut t = Vec::new();
        for f in grid.frequencies() {
            let m = model.contact_force_matrix(f)?;
            t.extend((0..n * n).map(|k| m[(k / n, k % n)]));
        }
        Ok(Self::assemble(inputs, consist, grid, t, Some(model)))
    }

    /// A one-car consist from an existing [`PreparedTrack`] (cheap: copies its contact-force
    /// rows). `consist.cars` must be 1 (its wheel loads are used).
    pub fn from_track(
        prepared: &PreparedTrack,
        inputs: &EngineInputs,
        consist: &Consist,
    ) -> Result<PreparedTrain, WaysideError> {
        consist.validate(&inputs.vehicle)?;
        if consist.cars != 1 {
            return Err(WaysideError::invalid(
                "cars",
                consist.cars,
                "a prepared single-vehicle track holds one car",
            ));
        }
        if !prepared.matches(inputs, &prepared.grid()) {
            return Err(WaysideError::GridMismatch);
        }
        let t = single_car_matrices(prepared.condensed());
        Ok(Self::assemble(inputs, consist, &prepared.grid(), t, None))
    }

    fn coupled(inputs: &EngineInputs, consist: &Consist) -> Result<CoupledTrain, SolveError> {
        CoupledTrain::new(
            inputs.vehicle,
            inputs.hertz_n_per_m,
            &inputs.track,
            inputs.track_method,
            inputs.contact_phase_m,
            &consist.wheel_lags_m(&inputs.vehicle),
        )
    }

    fn assemble(
        inputs: &EngineInputs,
        consist: &Consist,
        grid: &FrequencyGrid,
        t: Vec<C64>,
        model: Option<CoupledTrain>,
    ) -> PreparedTrain {
        PreparedTrain {
            consist: consist.clone(),
            wheel_lags_m: consist.wheel_lags_m(&inputs.vehicle),
            track: inputs.track.clone(),
            vehicle: inputs.vehicle,
            hertz_n_per_m: inputs.hertz_n_per_m,
            track_method: inputs.track_method,
            contact_phase_m: inputs.contact_phase_m,
            grid: *grid,
            t,
            model,
        }
    }

    /// Whether this preparation holds for `inputs` on `grid` (speed and irregularity free).
    pub fn matches(&self, inputs: &EngineInputs, grid: &FrequencyGrid) -> bool {
        self.grid == *grid
            && self.track == inputs.track
            && self.vehicle == inputs.vehicle
            && self.hertz_n_per_m == inputs.hertz_n_per_m
            && self.track_method == inputs.track_method
            && self.contact_phase_m == inputs.contact_phase_m
    }

    /// The consist.
    pub fn consist(&self) -> &Consist {
        &self.consist
    }

    /// Replaces the static wheel loads (N, 4N values, or `None` for the engine's static load
    /// on every wheel), e.g. per passage from its `TrainPassage`: they enter only the
    /// quasi-static part (the contact is linearised at the engine's static load), so the
    /// prepared matrices stay valid. Invalid loads leave the preparation unchanged.
    pub fn set_wheel_loads(&mut self, wheel_loads_n: Option<Vec<f64>>) -> Result<(), WaysideError> {
        let consist = Consist {
            wheel_loads_n,
            ..self.consist.clone()
        };
        consist.validate(&self.vehicle)?;
        self.consist = consist;
        Ok(())
    }

    /// Wheel distances behind the leading wheel (m).
    pub fn wheel_lags_m(&self) -> &[f64] {
        &self.wheel_lags_m
    }

    /// T at grid frequency `f` (row-major n×n, N/m).
    pub fn contact_force_matrix(&self, f: usize) -> &[C64] {
        let n = self.wheel_lags_m.len();
        &self.t[f * n * n..(f + 1) * n * n]
    }
}

/// The contact-force rows of the condensed 4×4 solve, per frequency.
pub(crate) fn single_car_matrices(condensed: &[CondensedFrequency]) -> Vec<C64> {
    let mut t = Vec::with_capacity(condensed.len() * 16);
    for c in condensed {
        let r = c.response_matrix();
        for row in &r[CONTACT_ROWS..CONTACT_ROWS + 4] {
            t.extend_from_slice(row);
        }
    }
    t
}

/// P = T r with the operation order of [`CondensedFrequency::responses`]
/// (((T₀r₀ + T₁r₁) + T₂r₂) + …), so that a one-car T gives its contact forces bit for bit.
#[inline]
pub(crate) fn apply(t: &[C64], r: &[C64], p: &mut [C64]) {
    let n = r.len();
    for (i, pi) in p.iter_mut().enumerate() {
        let row = &t[i * n..(i + 1) * n];
        let mut acc = row[0] * r[0];
        for j in 1..n {
            acc += row[j] * r[j];
        }
        *pi = acc;
    }
}
