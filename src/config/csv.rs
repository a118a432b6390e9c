//! Two-column numeric CSV files (irregularity tables, measured records): one parser, the same
//! rules and messages everywhere.

use super::ConfigError;
use super::schema::{Abscissa, PsdUnit, TableConfig};
use std::path::Path;

/// A data row: its 1-based line number, its text (trimmed) and its first two cells.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub line: usize,
    pub text: String,
    pub values: [f64; 2],
}

/// The data rows of a CSV text whose first two cells are numbers (separators `,` `;` or tab;
/// further cells ignored). Blank lines and `#` comments are skipped, so are non-numeric lines
/// before the first data row (headers). Any other line, or a non-finite number, is an error
/// naming `source:line`, the line and `expected`.
pub fn two_columns(text: &str, source: &str, expected: &str) -> Result<Vec<Row>, ConfigError> {
    let mut rows = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut cells = line.split([',', ';', '\t']).map(str::trim);
        let nums: Option<Vec<f64>> = cells
            .by_ref()
            .take(2)
            .map(|c| c.parse::<f64>().ok())
            .collect();
        match nums {
            Some(v) if v.len() == 2 && v.iter().all(|x| x.is_finite()) => rows.push(Row {
                line: i + 1,
                text: line.to_string(),
                values: [v[0], v[1]],
            }),
            None if rows.is_empty() => continue, // header line
            _ => {
                let shown: String = line.chars().take(80).collect();
                return Err(ConfigError::invalid(
                    &format!("{source}:{}", i + 1),
                    format!("'{shown}'"),
                    format!("expected {expected}"),
                ));
            }
        }
    }
    Ok(rows)
}

/// Reads the irregularity table file of `t` (relative to `base_dir`): spatial frequency
/// (1/m) or wavelength (m) vs PSD in the stated unit, converted to n (1/m) and m²/(1/m),
/// sorted by n.
pub(super) fn read_irregularity_table(
    t: &TableConfig,
    base_dir: &Path,
) -> Result<(Vec<f64>, Vec<f64>), ConfigError> {
    let path = if t.file.is_absolute() {
        t.file.clone()
    } else {
        base_dir.join(&t.file)
    };
    let text = std::fs::read_to_string(&path).map_err(|e| {
        ConfigError::invalid(
            "irregularity.table.file",
            path.display(),
            format!("cannot be read: {e}"),
        )
    })?;
    let psd_scale = match t.psd_unit {
        PsdUnit::M2PerInvM => 1.0,
        PsdUnit::Mm2PerInvM => 1e-6,
        PsdUnit::Cm2PerInvM => 1e-4,
    };
    let source = path.display().to_string();
    let mut rows = Vec::new();
    for r in two_columns(&text, &source, "two numeric columns")? {
        let (x, s) = (r.values[0], r.values[1]);
        if !(x > 0.0 && s > 0.0) {
            return Err(ConfigError::invalid(
                &format!("{source}:{}", r.line),
                &r.text,
                "both columns must be finite and > 0",
            ));
        }
        let n = match t.abscissa {
            Abscissa::SpatialFrequencyPerM => x,
            Abscissa::WavelengthM => 1.0 / x,
        };
        rows.push((n, s * psd_scale));
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    if rows.len() < 2 || rows.windows(2).any(|w| w[1].0 <= w[0].0) {
        return Err(ConfigError::invalid(
            "irregularity.table.file",
            path.display(),
            "needs at least 2 rows with distinct abscissae",
        ));
    }
    Ok(rows.into_iter().unzip())
}
