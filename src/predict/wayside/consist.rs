//! A train as the wayside prediction sees it: N identical cars of the configured per-rail
//! vehicle, one behind the other, and the static load of every wheel (docs/model.md,
//! "Whole trains").

use super::error::WaysideError;
use crate::model::vehicle::Vehicle;
use crate::msgs::TrainPassage;

/// Most cars a consist may have (a 4N×4N solve per frequency; 64 cars = 256 wheels).
pub const MAX_CARS: usize = 64;

/// N cars of one vehicle type at a fixed centre spacing, with optional per-wheel static
/// loads (per rail, front wheel of the leading car first).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Consist {
    /// Vehicle model key (as in `TrainPassage.vehicle_type`); `""` = the configured vehicle.
    pub vehicle_type: String,
    /// Number of cars N (≥ 1).
    pub cars: usize,
    /// Distance between the centres of consecutive cars (m); unused for one car.
    pub car_spacing_m: f64,
    /// Static load of every wheel on the instrumented rail (N), 4N values car-major;
    /// `None` = the engine's static wheel load on every wheel.
    pub wheel_loads_n: Option<Vec<f64>>,
}

impl Consist {
    /// One car with the engine's static wheel load: today's single-vehicle prediction.
    pub fn single() -> Consist {
        Consist {
            vehicle_type: String::new(),
            cars: 1,
            car_spacing_m: 0.0,
            wheel_loads_n: None,
        }
    }

    /// `cars` cars at `car_spacing_m`, every wheel at the engine's static load.
    pub fn uniform(cars: usize, car_spacing_m: f64) -> Consist {
        Consist {
            cars,
            car_spacing_m,
            ..Consist::single()
        }
    }

    /// Number of wheels on one rail, 4N.
    pub fn wheel_count(&self) -> usize {
        4 * self.cars
    }

    /// Checks the consist against the vehicle's geometry; the error names the field.
    pub fn validate(&self, vehicle: &Vehicle) -> Result<(), WaysideError> {
        if !(1..=MAX_CARS).contains(&self.cars) {
            return Err(WaysideError::invalid(
                "cars",
                self.cars,
                format!("must be in 1..={MAX_CARS}"),
            ));
        }
        let extent = 2.0 * (vehicle.half_bogie_distance_m + vehicle.half_wheelbase_m);
        if self.cars > 1
            && !(self.car_spacing_m.is_finite()
                && self.car_spacing_m > extent
                && self.car_spacing_m <= 10_000.0)
        {
            return Err(WaysideError::invalid(
                "car_spacing_m",
                self.car_spacing_m,
                format!("must exceed the car's wheel extent {extent:.3} m and be ≤ 10 km"),
            ));
        }
        if let Some(q) = &self.wheel_loads_n {
            if q.len() != self.wheel_count() {
                return Err(WaysideError::invalid(
                    "wheel_loads_n",
                    format!("{} values", q.len()),
                    format!("need 4 per car = {}", self.wheel_count()),
                ));
            }
            if let Some(bad) = q
                .iter()
                .find(|x| !(x.is_finite() && **x > 0.0 && **x < 1e7))
            {
                return Err(WaysideError::invalid(
                    "wheel_loads_n",
                    bad,
                    "every load must be in (0, 1e7) N",
                ));
            }
        }
        Ok(())
    }

    /// Distance of every wheel behind the leading wheel (m), car-major: car c's wheel j at
    /// c·spacing + (x₁ − x_j), x_j the vehicle's wheel offsets.
    pub fn wheel_lags_m(&self, vehicle: &Vehicle) -> Vec<f64> {
        let x = vehicle.wheel_offsets_m();
        let mut out = Vec::with_capacity(self.wheel_count());
        for c in 0..self.cars {
            let centre = -(c as f64) * self.car_spacing_m;
            out.extend(x.iter().map(|xj| x[0] - (centre + xj)));
        }
        out
    }

    /// Static load of every wheel (N): the configured loads or `default_n` everywhere.
    pub fn wheel_loads(&self, default_n: f64) -> Vec<f64> {
        self.wheel_loads_n
            .clone()
            .unwrap_or_else(|| vec![default_n; self.wheel_count()])
    }

    /// The consist of a `TrainPassage`: the number of cars from the number of axle loads
    /// (4 axles per car, the per-rail vehicle's 4 wheels), each wheel carrying half its
    /// axle's load; the car spacing from `configured`. A message without axle loads gives
    /// `configured`. A `vehicle_type` other than the configured one (both non-empty) is an
    /// error: the parameter file describes one vehicle model.
    pub fn from_passage(
        passage: &TrainPassage,
        configured: &Consist,
    ) -> Result<Consist, WaysideError> {
        if !passage.vehicle_type.is_empty()
            && !configured.vehicle_type.is_empty()
            && passage.vehicle_type != configured.vehicle_type
        {
            return Err(WaysideError::invalid(
                "vehicle_type",
                &passage.vehicle_type,
                format!(
                    "the parameter file describes \"{}\"",
                    configured.vehicle_type
                ),
            ));
        }
        let q = &passage.axle_loads_n;
        if q.is_empty() {
            return Ok(configured.clone());
        }
        if !q.len().is_multiple_of(4) || q.len() > 4 * MAX_CARS {
            return Err(WaysideError::invalid(
                "axle_loads_n",
                format!("{} values", q.len()),
                format!("need 4 per car, at most {MAX_CARS} cars"),
            ));
        }
        Ok(Consist {
            vehicle_type: configured.vehicle_type.clone(),
            cars: q.len() / 4,
            car_spacing_m: configured.car_spacing_m,
            wheel_loads_n: Some(q.iter().map(|a| 0.5 * a).collect()),
        })
    }
}
