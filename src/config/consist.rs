//! The `consist:` section of the parameter file: the train the wayside prediction assumes
//! when a `TrainPassage` does not say (vehicle type, number of cars, car spacing, optional
//! per-wheel static loads), docs/model.md, "Whole trains".

use super::ConfigError;
use crate::predict::wayside::{Consist, MAX_CARS};
use serde::{Deserialize, Serialize};

/// `consist:` — every field has a default (one car: the single-vehicle prediction).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConsistConfig {
    /// Vehicle model key the `vehicle:` section describes (as in `TrainPassage.vehicle_type`;
    /// default `""` = accept any).
    pub vehicle_type: String,
    /// Number of cars (default 1).
    pub cars: usize,
    /// Distance between the centres of consecutive cars (m, default 19, the metro car of the
    /// paper set); must exceed the car's wheel extent 2(a + b) when `cars` > 1.
    pub car_spacing_m: f64,
    /// Static load of every wheel on the instrumented rail, 4 per car, front first (N);
    /// default empty = `contact.static_wheel_load_n` (or the vehicle's weight) on every wheel.
    pub wheel_loads_n: Vec<f64>,
}

impl Default for ConsistConfig {
    fn default() -> Self {
        ConsistConfig {
            vehicle_type: String::new(),
            cars: 1,
            car_spacing_m: 19.0,
            wheel_loads_n: Vec::new(),
        }
    }
}

fn invalid(key: &str, value: impl std::fmt::Display, allowed: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        path: format!("consist.{key}"),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

impl ConsistConfig {
    /// Checks the ranges that need no vehicle; the first problem names its key
    /// (`consist.<key>`). The car spacing against the vehicle's length is checked by
    /// [`LoadedParams::consist`](super::LoadedParams::consist).
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(1..=MAX_CARS).contains(&self.cars) {
            return Err(invalid(
                "cars",
                self.cars,
                format!("must be in 1..={MAX_CARS}"),
            ));
        }
        if !(self.car_spacing_m.is_finite()
            && self.car_spacing_m > 0.0
            && self.car_spacing_m <= 10_000.0)
        {
            return Err(invalid(
                "car_spacing_m",
                self.car_spacing_m,
                "must be in (0, 10000] m",
            ));
        }
        if !self.wheel_loads_n.is_empty() && self.wheel_loads_n.len() != 4 * self.cars {
            return Err(invalid(
                "wheel_loads_n",
                format!("{} values", self.wheel_loads_n.len()),
                format!("need 4 per car = {} (or none)", 4 * self.cars),
            ));
        }
        if let Some(q) = self
            .wheel_loads_n
            .iter()
            .find(|q| !(q.is_finite() && **q > 0.0 && **q < 1e7))
        {
            return Err(invalid(
                "wheel_loads_n",
                q,
                "every load must be in (0, 1e7) N",
            ));
        }
        Ok(())
    }

    /// The consist as the predict layer takes it.
    pub fn consist(&self) -> Consist {
        Consist {
            vehicle_type: self.vehicle_type.clone(),
            cars: self.cars,
            car_spacing_m: self.car_spacing_m,
            wheel_loads_n: (!self.wheel_loads_n.is_empty()).then(|| self.wheel_loads_n.clone()),
        }
    }
}

impl super::LoadedParams {
    /// The configured consist, checked against the configured vehicle's geometry (the car
    /// spacing must exceed its wheel extent).
    pub fn consist(&self) -> Result<Consist, ConfigError> {
        let c = self.params.consist.consist();
        let vehicle = self.build(None).vehicle;
        c.validate(&vehicle).map_err(|e| match e {
            crate::predict::wayside::WaysideError::Invalid {
                field,
                value,
                allowed,
            } => invalid(field, value, allowed),
            other => ConfigError::Parse {
                path: "consist".into(),
                message: other.to_string(),
            },
        })?;
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Defaults give the single vehicle; bad keys are named with their path.
    #[test]
    fn defaults_and_validation() {
        let d = ConsistConfig::default();
        d.validate().unwrap();
        assert_eq!(d.consist().cars, 1);
        assert_eq!(d.consist().wheel_loads_n, None);
        for (c, want) in [
            (
                ConsistConfig {
                    cars: 0,
                    ..d.clone()
                },
                "consist.cars = 0",
            ),
            (
                ConsistConfig {
                    car_spacing_m: f64::NAN,
                    ..d.clone()
                },
                "consist.car_spacing_m = NaN",
            ),
            (
                ConsistConfig {
                    wheel_loads_n: vec![1.0; 3],
                    ..d.clone()
                },
                "consist.wheel_loads_n = 3 values",
            ),
            (
                ConsistConfig {
                    wheel_loads_n: vec![1.0, 1.0, -1.0, 1.0],
                    ..d.clone()
                },
                "consist.wheel_loads_n = -1",
            ),
        ] {
            let e = c.validate().unwrap_err().to_string();
            assert!(e.contains(want), "{e}");
        }
    }
}
