//! The short-wave part of a parameter set's irregularity: roughness band-level tables read,
//! presets chosen, the combined spectrum and the contact filter built — and so checked — at
//! load time (docs/model.md, "Short-wave roughness").

use super::ConfigError;
use super::schema::{
    BandAbscissaKind, Params, RailRoughnessKind, RoughnessTableConfig, WheelRoughnessKind,
};
use crate::model::contact_filter::ContactFilter;
use crate::model::irregularity::Spectrum;
use crate::model::roughness::{
    BandAbscissa, RoughnessError, RoughnessPreset, RoughnessSpectrum, parse_band_levels_csv,
};
use std::path::Path;

/// `long_wave` joined to the configured roughness below the crossover; `None` without an
/// `irregularity.roughness` section.
pub(crate) fn combined_spectrum(
    params: &Params,
    long_wave: Spectrum,
    base_dir: &Path,
) -> Result<Option<Spectrum>, ConfigError> {
    let Some(r) = &params.irregularity.roughness else {
        return Ok(None);
    };
    let key = "irregularity.roughness";
    let rail = match r.rail {
        RailRoughnessKind::Iso3095Limit => RoughnessSpectrum::preset(RoughnessPreset::Iso3095Limit),
        RailRoughnessKind::Table => read_table(
            r.rail_table.as_ref(),
            &format!("{key}.rail_table"),
            base_dir,
        )?,
    };
    let wheel = match r.wheel {
        WheelRoughnessKind::None => None,
        WheelRoughnessKind::CastIronBlocks => Some(RoughnessSpectrum::preset(
            RoughnessPreset::WheelCastIronBlocks,
        )),
        WheelRoughnessKind::CompositeBlocks => Some(RoughnessSpectrum::preset(
            RoughnessPreset::WheelCompositeBlocks,
        )),
        WheelRoughnessKind::DiscBraked => {
            Some(RoughnessSpectrum::preset(RoughnessPreset::WheelDiscBraked))
        }
        WheelRoughnessKind::Table => Some(read_table(
            r.wheel_table.as_ref(),
            &format!("{key}.wheel_table"),
            base_dir,
        )?),
    };
    let short_wave = match wheel {
        None => rail,
        Some(w) => rail.combined_with(&w).map_err(|e| {
            ConfigError::invalid(
                &format!("{key}.wheel"),
                format!("{:?}", r.wheel),
                e.to_string(),
            )
        })?,
    };
    Spectrum::combined(long_wave, short_wave, r.crossover_wavelength_m)
        .map(Some)
        .map_err(|e| {
            ConfigError::invalid(
                &format!("{key}.crossover_wavelength_m"),
                r.crossover_wavelength_m,
                reason(e),
            )
        })
}

/// The configured contact filter; `None` when absent or disabled. The Hertz patch uses
/// `static_wheel_load_n` (N) and `contact.wheel_radius_m`.
pub(crate) fn contact_filter(
    params: &Params,
    static_wheel_load_n: f64,
) -> Result<Option<ContactFilter>, ConfigError> {
    let Some(c) = params
        .irregularity
        .contact_filter
        .as_ref()
        .filter(|c| c.enabled)
    else {
        return Ok(None);
    };
    let key = "irregularity.contact_filter";
    let filter = match c.patch_half_length_m {
        Some(a) => ContactFilter::new(a).map_err(|e| {
            ConfigError::invalid(&format!("{key}.patch_half_length_m"), a, reason(e))
        })?,
        None => ContactFilter::hertz(
            static_wheel_load_n,
            params.contact.wheel_radius_m,
            c.rail_crown_radius_m,
        )
        .map_err(|e| {
            ConfigError::invalid(
                &format!("{key}.rail_crown_radius_m"),
                c.rail_crown_radius_m,
                format!("no Hertz patch: {e}"),
            )
        })?,
    };
    Ok(Some(filter))
}

fn read_table(
    table: Option<&RoughnessTableConfig>,
    key: &str,
    base_dir: &Path,
) -> Result<RoughnessSpectrum, ConfigError> {
    let t = table.ok_or_else(|| {
        ConfigError::invalid(
            key,
            "missing",
            "required for a table source (file, abscissa)",
        )
    })?;
    let path = base_dir.join(&t.file);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        ConfigError::invalid(
            &format!("{key}.file"),
            path.display(),
            format!("cannot be read: {e}"),
        )
    })?;
    let abscissa = match t.abscissa {
        BandAbscissaKind::WavelengthM => BandAbscissa::WavelengthM,
        BandAbscissaKind::WavelengthCm => BandAbscissa::WavelengthCm,
        BandAbscissaKind::WavelengthMm => BandAbscissa::WavelengthMm,
        BandAbscissaKind::SpatialFrequencyPerM => BandAbscissa::SpatialFrequencyPerM,
    };
    parse_band_levels_csv(&text, abscissa)
        .map_err(|e| ConfigError::invalid(&format!("{key}.file"), path.display(), e.to_string()))
}

/// What is wrong, without the model's own `name = value` prefix (the key replaces it).
fn reason(e: RoughnessError) -> String {
    match e {
        RoughnessError::Parameter { reason, .. } => reason,
        other => other.to_string(),
    }
}
