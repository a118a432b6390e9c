//! Short-wave (acoustic) roughness spectra in the form the rail industry measures them: levels
//! L in dB re 1 µm per one-third-octave *wavelength* band (EN 15610, ISO 3095), and their
//! conversion to the one-sided spatial PSD S(n) in m²/(1/m) used by the irregularity model
//! (docs/model.md, "Short-wave roughness").
//!
//! **Band convention.** Bands are the base-10 one-third-octave bands of IEC 61260-1 applied to
//! the spatial frequency n = 1/λ: exact mid-band n_x = 10^{x/10} 1/m (x integer, x = 0 is the
//! 1 m band, x = 15 the nominal 31.5 mm band), edges n_x·10^{∓1/20}. Nominal wavelengths
//! (0.0315 m, 3.15 mm …) are labels: they are snapped to the nearest exact band. A band level is
//! the mean-square roughness in the band, r² = (1 µm)²·10^{L/10}; it is spread uniformly over
//! the band's spatial-frequency width Δn_x = n_x(10^{1/20} − 10^{−1/20}) ≈ 0.2308·n_x, so
//! S(n) = r²/Δn_x for n inside band x (a staircase). Integrating S over a band returns its level
//! exactly; a band level says nothing about the shape within the band, and the staircase adds
//! none.
//!
//! **Beyond the table** the level is continued linearly in dB per band from the two end bands
//! (a power law on average); [`crate::model::irregularity::Extrapolate`] decides whether that is
//! used.

/// Reference roughness of the levels: L = 10 lg(r²/r_ref²) dB re 1 µm (EN 15610, ISO 3095).
pub const ROUGHNESS_REFERENCE_M: f64 = 1e-6;

/// Half a one-third-octave band in log10 units: the edges are n_x·10^{∓1/20}.
const HALF_BAND_LOG10: f64 = 0.05;

/// Largest distance of a given band centre from an exact base-10 centre, in band-index units
/// (a quarter band, 6 % in wavelength). The nominal ISO 266 values lie within 0.02 of the exact
/// ones, but tables also print rounded labels (CNOSSOS-EU: 120 mm, 12 mm and 1.2 mm for the
/// 125, 12.5 and 1.25 mm bands, 0.21 off); a value near the midpoint of two bands is refused.
const SNAP_TOLERANCE_BANDS: f64 = 0.25;

/// Accepted band levels, dB re 1 µm: 10 pm to 10 mm rms. Anything outside is a unit or sign
/// error (measured rail and wheel roughness lies roughly between −30 and +40 dB).
const LEVEL_RANGE_DB: (f64, f64) = (-100.0, 80.0);

/// Failure to build a roughness spectrum, a combined spectrum or a contact filter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RoughnessError {
    /// A bad line of a band-level table (1-based line number, the line, what is wrong).
    #[error("line {line} ({text:?}): {reason}")]
    Line {
        line: usize,
        text: String,
        reason: String,
    },
    /// A whole table or spectrum is unusable.
    #[error("roughness table: {0}")]
    Table(String),
    /// A parameter out of its physical range.
    #[error("{name} = {value}: {reason}")]
    Parameter {
        name: &'static str,
        value: f64,
        reason: String,
    },
}

impl RoughnessError {
    pub(crate) fn parameter(name: &'static str, value: f64, reason: impl Into<String>) -> Self {
        RoughnessError::Parameter {
            name,
            value,
            reason: reason.into(),
        }
    }
}

/// Exact mid-band spatial frequency (1/m) of band index x: n_x = 10^{x/10}.
pub fn band_centre_per_m(index: i32) -> f64 {
    10f64.powf(f64::from(index) / 10.0)
}

/// Band width Δn_x = n_x(10^{1/20} − 10^{−1/20}) in 1/m.
pub fn band_width_per_m(index: i32) -> f64 {
    band_centre_per_m(index) * (10f64.powf(HALF_BAND_LOG10) - 10f64.powf(-HALF_BAND_LOG10))
}

/// Index of the band containing spatial frequency `n_per_m` (> 0).
fn band_containing(n_per_m: f64) -> f64 {
    (10.0 * n_per_m.log10()).round()
}

/// Index of the band whose centre is `n_per_m`, if it lies within [`SNAP_TOLERANCE_BANDS`] of one.
fn snap_to_band(n_per_m: f64) -> Result<i32, String> {
    let x = 10.0 * n_per_m.log10();
    let nearest = x.round();
    if !(nearest.abs() < 1e4) {
        return Err("is outside any plausible roughness band".into());
    }
    if (x - nearest).abs() > SNAP_TOLERANCE_BANDS {
        return Err(format!(
            "is not a one-third-octave band centre (nearest centre λ = {:.4} m, n = {:.4} 1/m)",
            1.0 / band_centre_per_m(nearest as i32),
            band_centre_per_m(nearest as i32)
        ));
    }
    Ok(nearest as i32)
}

/// Mean-square roughness (m²) of a band level `level_db` (dB re 1 µm).
pub fn level_to_mean_square_m2(level_db: f64) -> f64 {
    ROUGHNESS_REFERENCE_M * ROUGHNESS_REFERENCE_M * 10f64.powf(level_db / 10.0)
}

/// Band level (dB re 1 µm) of a mean-square roughness `mean_square_m2` (m²).
pub fn mean_square_to_level_db(mean_square_m2: f64) -> f64 {
    10.0 * (mean_square_m2 / (ROUGHNESS_REFERENCE_M * ROUGHNESS_REFERENCE_M)).log10()
}

/// One band of a [`RoughnessSpectrum`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoughnessBand {
    /// Band index x (n_x = 10^{x/10} 1/m).
    pub index: i32,
    /// Exact mid-band wavelength 1/n_x (m).
    pub centre_wavelength_m: f64,
    /// Lower and upper spatial-frequency edges (1/m).
    pub lower_per_m: f64,
    pub upper_per_m: f64,
    /// Level, dB re 1 µm.
    pub level_db: f64,
}

impl RoughnessBand {
    /// Mean-square roughness in the band (m²).
    pub fn mean_square_m2(&self) -> f64 {
        level_to_mean_square_m2(self.level_db)
    }

    /// The (constant) spatial PSD in the band, m²/(1/m).
    pub fn psd_m2_per_inv_m(&self) -> f64 {
        self.mean_square_m2() / (self.upper_per_m - self.lower_per_m)
    }
}

/// A one-third-octave band roughness spectrum over contiguous bands.
#[derive(Clone, Debug, PartialEq)]
pub struct RoughnessSpectrum {
    /// Index of the first band (the longest wavelength).
    first_band: i32,
    /// Levels in dB re 1 µm, by increasing spatial frequency (decreasing wavelength).
    levels_db: Vec<f64>,
}

impl RoughnessSpectrum {
    /// Spectrum from contiguous band levels (dB re 1 µm), the first at band index
    /// `first_band`, by increasing spatial frequency. At least two bands.
    pub fn from_band_levels(
        first_band: i32,
        levels_db: Vec<f64>,
    ) -> Result<RoughnessSpectrum, RoughnessError> {
        if levels_db.len() < 2 {
            return Err(RoughnessError::Table(format!(
                "needs at least 2 bands, got {}",
                levels_db.len()
            )));
        }
        if first_band.unsigned_abs() > 10_000 {
            return Err(RoughnessError::Table(format!(
                "band index {first_band} is outside any plausible roughness band"
            )));
        }
        for (i, l) in levels_db.iter().enumerate() {
            check_level(*l).map_err(|reason| {
                RoughnessError::Table(format!(
                    "band index {} level {l} dB: {reason}",
                    i as i64 + i64::from(first_band)
                ))
            })?;
        }
        Ok(RoughnessSpectrum {
            first_band,
            levels_db,
        })
    }

    /// Spectrum from (band-centre wavelength in m, level in dB re 1 µm) pairs in any order;
    /// nominal centres are snapped to the exact bands, which must be contiguous.
    pub fn from_wavelength_levels(
        pairs: &[(f64, f64)],
    ) -> Result<RoughnessSpectrum, RoughnessError> {
        let rows: Vec<Row> = pairs
            .iter()
            .enumerate()
            .map(|(i, &(lambda, level))| Row {
                line: i + 1,
                text: format!("{lambda}, {level}"),
                n_per_m: 1.0 / lambda,
                level_db: level,
            })
            .collect();
        from_rows(rows)
    }

    /// A built-in published spectrum.
    pub fn preset(preset: RoughnessPreset) -> RoughnessSpectrum {
        let (first_band, levels) = preset.table();
        RoughnessSpectrum {
            first_band,
            levels_db: levels.to_vec(),
        }
    }

    /// The bands, longest wavelength first.
    pub fn bands(&self) -> Vec<RoughnessBand> {
        self.levels_db
            .iter()
            .enumerate()
            .map(|(i, &level_db)| band(self.first_band + i as i32, level_db))
            .collect()
    }

    /// Index of the first (longest-wavelength) band.
    pub fn first_band(&self) -> i32 {
        self.first_band
    }

    /// Band levels in dB re 1 µm, longest wavelength first.
    pub fn levels_db(&self) -> &[f64] {
        &self.levels_db
    }

    /// Covered wavelengths (λ_min, λ_max) in m: the outer edges of the end bands.
    pub fn valid_wavelengths_m(&self) -> (f64, f64) {
        let last = self.first_band + self.levels_db.len() as i32 - 1;
        (
            1.0 / (band_centre_per_m(last) * 10f64.powf(HALF_BAND_LOG10)),
            1.0 / (band_centre_per_m(self.first_band) * 10f64.powf(-HALF_BAND_LOG10)),
        )
    }

    /// Level (dB re 1 µm) of band `index`; outside the table continued linearly in dB per band
    /// from the two end bands.
    pub fn level_db(&self, index: i32) -> f64 {
        let k = i64::from(index) - i64::from(self.first_band);
        let len = self.levels_db.len() as i64;
        let l = &self.levels_db;
        if k < 0 {
            l[0] + k as f64 * (l[1] - l[0])
        } else if k >= len {
            let m = l.len() - 1;
            l[m] + (k - len + 1) as f64 * (l[m] - l[m - 1])
        } else {
            l[k as usize]
        }
    }

    /// One-sided spatial PSD S(n) in m²/(1/m) at `n_per_m` (> 0): the band mean square over
    /// the band width, extrapolated as [`level_db`](Self::level_db) outside the table.
    pub fn spatial_psd_per_cycle(&self, n_per_m: f64) -> f64 {
        let x = band_containing(n_per_m).clamp(-1e4, 1e4) as i32;
        level_to_mean_square_m2(self.level_db(x)) / band_width_per_m(x)
    }

    /// Incoherent sum with another spectrum on their common bands: the combined wheel + rail
    /// roughness L = 10 lg(10^{L₁/10} + 10^{L₂/10}) (the usual rolling-noise assumption that
    /// wheel and rail roughness are uncorrelated; the rolling-noise source model of CNOSSOS-EU,
    /// Directive (EU) 2015/996).
    pub fn combined_with(
        &self,
        other: &RoughnessSpectrum,
    ) -> Result<RoughnessSpectrum, RoughnessError> {
        let lo = self.first_band.max(other.first_band);
        let hi = (self.first_band + self.levels_db.len() as i32)
            .min(other.first_band + other.levels_db.len() as i32);
        if hi - lo < 2 {
            return Err(RoughnessError::Table(
                "the two spectra share fewer than 2 bands".into(),
            ));
        }
        let levels = (lo..hi)
            .map(|x| {
                mean_square_to_level_db(
                    level_to_mean_square_m2(self.level_db(x))
                        + level_to_mean_square_m2(other.level_db(x)),
                )
            })
            .collect();
        RoughnessSpectrum::from_band_levels(lo, levels)
    }
}

fn band(index: i32, level_db: f64) -> RoughnessBand {
    let n = band_centre_per_m(index);
    RoughnessBand {
        index,
        centre_wavelength_m: 1.0 / n,
        lower_per_m: n * 10f64.powf(-HALF_BAND_LOG10),
        upper_per_m: n * 10f64.powf(HALF_BAND_LOG10),
        level_db,
    }
}

fn check_level(level_db: f64) -> Result<(), String> {
    if !level_db.is_finite() {
        return Err("level must be a finite number (dB re 1 µm)".into());
    }
    if level_db < LEVEL_RANGE_DB.0 || level_db > LEVEL_RANGE_DB.1 {
        return Err(format!(
            "level outside [{}, {}] dB re 1 µm (10 pm to 10 mm rms): unit or sign error?",
            LEVEL_RANGE_DB.0, LEVEL_RANGE_DB.1
        ));
    }
    Ok(())
}

/// What the first column of a band-level table holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BandAbscissa {
    /// Band-centre wavelength in m.
    WavelengthM,
    /// Band-centre wavelength in cm (the unit of ISO 3095 and EN 15610 figures).
    WavelengthCm,
    /// Band-centre wavelength in mm (the unit of CNOSSOS-EU tables).
    WavelengthMm,
    /// Band-centre spatial frequency in 1/m.
    SpatialFrequencyPerM,
}

struct Row {
    line: usize,
    text: String,
    n_per_m: f64,
    level_db: f64,
}

/// Parses a band-level table: two columns (band centre, level in dB re 1 µm) separated by
/// commas, semicolons, tabs or spaces; `#` starts a comment line; non-numeric lines before the
/// first data row are headers. Rows may come in any order; the bands must be contiguous
/// one-third-octave bands. Decimal commas are not supported (the comma separates columns).
/// Errors name the line and the value.
pub fn parse_band_levels_csv(
    text: &str,
    abscissa: BandAbscissa,
) -> Result<RoughnessSpectrum, RoughnessError> {
    let to_m = match abscissa {
        BandAbscissa::WavelengthM | BandAbscissa::SpatialFrequencyPerM => 1.0,
        BandAbscissa::WavelengthCm => 1e-2,
        BandAbscissa::WavelengthMm => 1e-3,
    };
    let mut rows = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let err = |reason: String| RoughnessError::Line {
            line: i + 1,
            text: line.chars().take(80).collect(),
            reason,
        };
        let cells: Vec<&str> = line
            .split([',', ';', '\t', ' '])
            .map(str::trim)
            .filter(|c| !c.is_empty())
            .collect();
        let nums: Vec<Option<f64>> = cells.iter().map(|c| c.parse::<f64>().ok()).collect();
        match nums.as_slice() {
            [Some(x), Some(level), ..] => {
                if !(x.is_finite() && *x > 0.0) {
                    return Err(err(format!("band centre {x} must be a finite number > 0")));
                }
                check_level(*level).map_err(|r| err(format!("{level}: {r}")))?;
                let n_per_m = match abscissa {
                    BandAbscissa::SpatialFrequencyPerM => *x,
                    _ => 1.0 / (x * to_m),
                };
                rows.push(Row {
                    line: i + 1,
                    text: line.chars().take(80).collect(),
                    n_per_m,
                    level_db: *level,
                });
            }
            _ if rows.is_empty() => continue, // header
            _ => {
                return Err(err(
                    "expected two numeric columns (band centre, level in dB re 1 µm)".into(),
                ));
            }
        }
    }
    from_rows(rows)
}

fn from_rows(rows: Vec<Row>) -> Result<RoughnessSpectrum, RoughnessError> {
    let mut banded = Vec::with_capacity(rows.len());
    for r in rows {
        let line_err = |reason: String| RoughnessError::Line {
            line: r.line,
            text: r.text.clone(),
            reason,
        };
        if !(r.n_per_m.is_finite() && r.n_per_m > 0.0) {
            return Err(line_err("band centre must be a finite number > 0".into()));
        }
        check_level(r.level_db).map_err(|m| line_err(format!("{}: {m}", r.level_db)))?;
        let x = snap_to_band(r.n_per_m)
            .map_err(|m| line_err(format!("λ = {} m {m}", 1.0 / r.n_per_m)))?;
        banded.push((x, r));
    }
    banded.sort_by_key(|(x, _)| *x);
    for w in banded.windows(2) {
        let ((x0, r0), (x1, r1)) = (&w[0], &w[1]);
        let err = |reason: String| RoughnessError::Line {
            line: r1.line,
            text: r1.text.clone(),
            reason,
        };
        if x1 == x0 {
            return Err(err(format!(
                "band λ = {:.4} m repeats line {}",
                1.0 / band_centre_per_m(*x1),
                r0.line
            )));
        }
        if *x1 != x0 + 1 {
            return Err(err(format!(
                "bands must be contiguous: λ = {:.4} m (line {}) to {:.4} m misses {} band(s), \
                 the first λ = {:.4} m",
                1.0 / band_centre_per_m(*x0),
                r0.line,
                1.0 / band_centre_per_m(*x1),
                x1 - x0 - 1,
                1.0 / band_centre_per_m(x0 + 1)
            )));
        }
    }
    let Some(first_band) = banded.first().map(|(x, _)| *x) else {
        return Err(RoughnessError::Table("no data rows".into()));
    };
    RoughnessSpectrum::from_band_levels(
        first_band,
        banded.iter().map(|(_, r)| r.level_db).collect(),
    )
}

/// Built-in published spectra (levels dB re 1 µm per one-third-octave wavelength band).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RoughnessPreset {
    /// Rail: the limit spectrum of the reference track for type testing of railway noise,
    /// ISO 3095:2013 6.2.5 and Figure 2, bands 0.4 m to 3.15 mm (17.1 dB at 0.4 m falling to
    /// −11.0 dB at 3.15 mm; the same values are the 2007 TSI Noise limit and are listed in
    /// EN 15610:2009 Annex B). Continued at 17.1 dB for the bands 1 m to 0.5 m as in the column
    /// "EN ISO 3095:2013" of CNOSSOS-EU, Commission Directive (EU) 2015/996, Appendix G,
    /// Table G-1 (L_r,TR), so that it reaches the 1 m default crossover. Bands 1 m … 3.15 mm.
    Iso3095Limit,
    /// Wheel, cast-iron tread brakes: CNOSSOS-EU (EU) 2015/996 Appendix G Table G-1, L_r,VEH.
    /// Bands 1 m … 0.8 mm.
    WheelCastIronBlocks,
    /// Wheel, composite tread brakes: CNOSSOS-EU (EU) 2015/996 Appendix G Table G-1, L_r,VEH.
    /// Bands 1 m … 0.8 mm.
    WheelCompositeBlocks,
    /// Wheel, disc brakes only (smooth treads, typical of metro cars): CNOSSOS-EU (EU) 2015/996
    /// Appendix G Table G-1, L_r,VEH. Bands 1 m … 0.8 mm.
    WheelDiscBraked,
}

impl RoughnessPreset {
    /// All presets.
    pub const ALL: [RoughnessPreset; 4] = [
        RoughnessPreset::Iso3095Limit,
        RoughnessPreset::WheelCastIronBlocks,
        RoughnessPreset::WheelCompositeBlocks,
        RoughnessPreset::WheelDiscBraked,
    ];

    /// (index of the 1 m… first band, levels by decreasing wavelength).
    fn table(self) -> (i32, &'static [f64]) {
        match self {
            RoughnessPreset::Iso3095Limit => (0, &ISO_3095_2013_LIMIT_DB),
            RoughnessPreset::WheelCastIronBlocks => (0, &CNOSSOS_WHEEL_CAST_IRON_DB),
            RoughnessPreset::WheelCompositeBlocks => (0, &CNOSSOS_WHEEL_COMPOSITE_DB),
            RoughnessPreset::WheelDiscBraked => (0, &CNOSSOS_WHEEL_DISC_DB),
        }
    }
}

/// ISO 3095:2013 Figure 2 limit, bands 1 m (x = 0) … 3.15 mm (x = 25); the first four (1 m,
/// 0.8 m, 0.63 m, 0.5 m) from CNOSSOS-EU Table G-1 (see [`RoughnessPreset::Iso3095Limit`]).
const ISO_3095_2013_LIMIT_DB: [f64; 26] = [
    17.1, 17.1, 17.1, 17.1, // 1 m, 0.8, 0.63, 0.5 m (CNOSSOS-EU continuation)
    17.1, 15.0, 13.0, 11.0, 9.0, 7.0, // 0.4, 0.315, 0.25, 0.2, 0.16, 0.125 m
    4.9, 2.9, 0.9, -1.1, -3.2, -5.0, // 100, 80, 63, 50, 40, 31.5 mm
    -5.6, -6.2, -6.8, -7.4, -8.0, -8.6, // 25, 20, 16, 12.5, 10, 8 mm
    -9.2, -9.8, -10.4, -11.0, // 6.3, 5, 4, 3.15 mm
];

/// CNOSSOS-EU Table G-1 wheel roughness, bands 1 m (x = 0) … 0.8 mm (x = 31).
const CNOSSOS_WHEEL_CAST_IRON_DB: [f64; 32] = [
    2.2, 2.2, 2.2, 2.2, 2.2, 2.2, 2.2, 2.2, // 1 m … 200 mm
    2.4, 0.6, 2.6, 5.8, 8.8, 11.1, 11.0, 9.8, // 160 … 31.5 mm
    7.5, 5.1, 3.0, 1.3, 0.2, -0.7, -1.2, -1.0, // 25 … 5 mm
    0.3, 0.2, 1.3, 3.1, 3.1, 3.1, 3.1, 3.1, // 4 … 0.8 mm
];
const CNOSSOS_WHEEL_COMPOSITE_DB: [f64; 32] = [
    -4.0, -4.0, -4.0, -4.0, -4.0, -4.0, -4.0, -4.0, // 1 m … 200 mm
    -4.0, -4.0, -4.0, -4.3, -4.6, -4.9, -5.2, -6.3, // 160 … 31.5 mm
    -6.8, -7.2, -7.3, -7.3, -7.1, -6.9, -6.7, -6.0, // 25 … 5 mm
    -3.7, -2.4, -2.6, -2.5, -2.5, -2.5, -2.5, -2.5, // 4 … 0.8 mm
];
const CNOSSOS_WHEEL_DISC_DB: [f64; 32] = [
    -5.9, -5.9, -5.9, -5.9, -5.9, -5.9, 2.3, 2.8, // 1 m … 200 mm
    2.6, 1.2, 2.1, 0.9, -0.3, -1.6, -2.9, -4.9, // 160 … 31.5 mm
    -7.0, -8.6, -9.3, -9.5, -10.1, -10.3, -10.3, -10.8, // 25 … 5 mm
    -10.9, -9.5, -9.5, -9.5, -9.5, -9.5, -9.5, -9.5, // 4 … 0.8 mm
];

#[cfg(test)]
mod tests {
    use super::*;

    /// Plumbing: the staircase PSD integrated over each band (by an independent midpoint rule
    /// on 200 sub-intervals, exact for a constant) returns the band level. Round-off only:
    /// 1e-12 dB.
    #[test]
    fn band_integral_returns_level() {
        let s = RoughnessSpectrum::preset(RoughnessPreset::Iso3095Limit);
        for b in s.bands() {
            let m = 200;
            let h = (b.upper_per_m - b.lower_per_m) / m as f64;
            let ms: f64 = (0..m)
                .map(|i| s.spatial_psd_per_cycle(b.lower_per_m + (i as f64 + 0.5) * h) * h)
                .sum();
            assert!(
                (mean_square_to_level_db(ms) - b.level_db).abs() < 1e-12,
                "{b:?}"
            );
        }
    }

    /// Closed form: exact base-10 band geometry (IEC 61260-1): x = 15 is the nominal 31.5 mm
    /// band, consecutive bands touch, the relative width is 10^{0.05} − 10^{−0.05}.
    #[test]
    fn band_geometry() {
        assert!((1.0 / band_centre_per_m(15) - 0.0316227766016838).abs() < 1e-15);
        assert!((band_width_per_m(0) - 0.230768).abs() < 1e-6);
        let a = band(7, 0.0);
        let b = band(8, 0.0);
        assert!((a.upper_per_m / b.lower_per_m - 1.0).abs() < 1e-14);
        assert_eq!(snap_to_band(1.0 / 0.0315), Ok(15));
        assert_eq!(snap_to_band(1.0 / 0.00315), Ok(25));
        assert_eq!(snap_to_band(1.0 / 0.063), Ok(12));
        assert!(
            snap_to_band(1.0 / 0.0283).is_err(),
            "between 31.5 and 25 mm"
        );
    }

    /// Closed form: outside the table the level continues the end step in dB per band.
    #[test]
    fn extrapolation_continues_end_steps() {
        let s = RoughnessSpectrum::from_band_levels(10, vec![5.0, 3.0, 2.5]).unwrap();
        assert_eq!(s.level_db(13), 2.0);
        assert_eq!(s.level_db(15), 1.0);
        assert_eq!(s.level_db(9), 7.0);
        assert_eq!(s.level_db(11), 3.0);
        let (lmin, lmax) = s.valid_wavelengths_m();
        assert!((lmin - 1.0 / (band_centre_per_m(12) * 10f64.powf(0.05))).abs() < 1e-15);
        assert!((lmax - 1.0 / (band_centre_per_m(10) * 10f64.powf(-0.05))).abs() < 1e-15);
    }

    /// Closed form: two equal levels sum to +10 lg 2 dB; only common bands are kept.
    #[test]
    fn incoherent_sum() {
        let a = RoughnessSpectrum::from_band_levels(0, vec![0.0, 0.0, 0.0]).unwrap();
        let b = RoughnessSpectrum::from_band_levels(1, vec![0.0, 0.0, 0.0]).unwrap();
        let c = a.combined_with(&b).unwrap();
        assert_eq!(c.first_band(), 1);
        assert_eq!(c.levels_db().len(), 2);
        for l in c.levels_db() {
            assert!((l - 10.0 * 2f64.log10()).abs() < 1e-12);
        }
        let far = RoughnessSpectrum::from_band_levels(5, vec![0.0, 0.0]).unwrap();
        assert!(a.combined_with(&far).is_err());
    }
}
