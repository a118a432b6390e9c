//! A monitor passage result ([`PassageResult`]: speed, each sensor's Welch PSD) as input to
//! the identification, so the node, replay and `symtrack identify` identify the same data.

use super::IdentifyError;
use super::estimate::PassageData;
use super::grid::TrackGrid;
use super::likelihood::MeasuredBins;
use crate::monitor::results::PassageResult;
use crate::spectra::WelchConfig;
use crate::spectra::edof::{overlap_correlation, welch_edof};

/// The passage's data for `grid`, every sensor on sensor model 0 (one rail output point),
/// with the monitor's `welch` settings and white noise floor `noise_floor_psd`. Sensors that
/// cannot enter (no segment, other rate, no bin above the floor) are returned with the
/// reason instead; an error only when none can.
///
/// The bin EDOF is that of one contiguous run of `segments` segments: a result does not
/// keep the run structure, and with gaps (independent runs) the true EDOF is higher, so the
/// likelihood is then slightly flatter than it should be (conservative for false alarms).
pub fn passage_data(
    grid: &TrackGrid,
    result: &PassageResult,
    welch: &WelchConfig,
    noise_floor_psd: f64,
    min_snr: f64,
) -> Result<(PassageData, Vec<(String, IdentifyError)>), IdentifyError> {
    let spectra = grid.spectra_at(result.speed_mps)?;
    let spec = grid.spec();
    let window = welch.window.samples(welch.segment_len);
    let rho = overlap_correlation(&window, welch.hop_len());
    let mut sensors = Vec::new();
    let mut skipped = Vec::new();
    for s in &result.sensors {
        let rate_ok = (s.sample_rate_hz - spec.sample_rate_hz).abs() <= 1e-6 * spec.sample_rate_hz;
        let r = if !rate_ok || welch.segment_len != spec.segment_len || welch.window != spec.window
        {
            Err(IdentifyError::Mismatch(format!(
                "sensor at {} Hz with {}-sample segments, grid for {} Hz and {}",
                s.sample_rate_hz, welch.segment_len, spec.sample_rate_hz, spec.segment_len
            )))
        } else {
            let edof = welch_edof(&rho, &[s.segments]);
            MeasuredBins::from_psd(
                grid,
                &spectra,
                &s.welch_psd,
                edof,
                welch.hop_len(),
                &[s.segments],
                0,
                noise_floor_psd,
                min_snr,
            )
        };
        match r {
            Ok(m) => sensors.push(m),
            Err(e) => skipped.push((s.sensor_id.clone(), e)),
        }
    }
    if sensors.is_empty() {
        return Err(skipped
            .into_iter()
            .next()
            .map(|(_, e)| e)
            .unwrap_or_else(|| IdentifyError::NoBins("the passage has no sensor".into())));
    }
    Ok((PassageData { spectra, sensors }, skipped))
}
