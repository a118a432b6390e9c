//! `symtrack predict --wayside SENSOR`: the pass-by prediction of one fixed rail sensor of
//! `wayside.sensors` for the train of the `consist:` section (docs/model.md, "Fixed
//! wayside sensor"). The document is the [`WaysidePrediction`] itself (schema `symtrack.wayside/1`).

use super::JobError;
use crate::config::LoadedParams;
use crate::predict::wayside::{self, PreparedSensor, PreparedTrain, WaysidePrediction};

/// The pass-by prediction of sensor `id` at the configured speed; its `warnings` are for the
/// caller to report.
pub fn predict(loaded: &LoadedParams, id: &str) -> Result<WaysidePrediction, JobError> {
    let w = &loaded.params.wayside;
    let Some(sensor) = w.sensor(id) else {
        let known: Vec<&str> = w.sensors.keys().map(String::as_str).collect();
        return Err(JobError::invalid(
            format!("--wayside {id}"),
            format!(
                "no such sensor in wayside.sensors (configured: {})",
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                }
            ),
        ));
    };
    let settings = loaded
        .wayside_settings(id)
        .ok_or_else(|| JobError::invalid(format!("--wayside {id}"), "not configured"))?;
    let inputs = loaded.build(None);
    let grid = loaded.frequency_grid();
    let consist = loaded.consist()?;
    let failed = |what| move |source| JobError::Wayside { what, source };
    let pt = PreparedTrain::new(&inputs, &consist, &grid).map_err(failed("prediction failed"))?;
    let ps = PreparedSensor::new(&inputs.track, &sensor, &grid, &w.sensor_settings())
        .map_err(failed("sensor preparation failed"))?;
    wayside::predict_train(&pt, &ps, &inputs, inputs.speed_mps, &settings)
        .map_err(failed("wayside prediction failed"))
}
