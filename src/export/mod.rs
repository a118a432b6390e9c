//! Fleet tables: the results of a replay as columnar files, so that many replays (many bags,
//! many sites, many months) can be queried together, e.g. with DuckDB
//! `read_parquet('runs/*/bands.parquet')`.
//!
//! [`write_tables`] writes two Parquet files into a folder (feature `parquet`, on by default):
//!
//! * `passages.parquet` — one row per evaluated passage: id, train, speed, direction, start
//!   and end (ns since the epoch and as UTC timestamps), track condition, verdict, band
//!   counts, missing sensors;
//! * `bands.parquet` — one row per (passage, sensor, band): band geometry, measured and
//!   predicted band-averaged PSD, ratio and its acceptance bounds (dB), EDOF, flag,
//!   exclusion reason, severity, excess.
//!
//! Both carry the source bag paths and the passage start, so rows of several replays stay
//! distinguishable after a glob. Every physical column has its unit in the Arrow field
//! metadata (key `unit`, e.g. `Hz`, `m/s`, `(m/s^2)^2/Hz`, `dB`) and a one-line
//! `description`; the file metadata holds the table's schema version (key
//! `symtrack.schema`, e.g. `symtrack.bands/1`). Values are the f64 the monitor computed,
//! the same ones the JSON report (`replay --report`) prints.
//!
//! With the monitor's identification on, a third file:
//!
//! * `identification.parquet` — one row per identified passage: the decision, the pad K0
//!   scale with its interval and the K0 in N/m, the generator state, the likelihood-ratio
//!   statistics, threshold and false-alarm probability, the fit quality, why a passage was
//!   not identified, and the across-passage CUSUM statistic.

mod error;
#[cfg(feature = "parquet")]
mod parquet;

pub use error::ExportError;

use crate::monitor::PassageResult;
use std::path::{Path, PathBuf};

/// File name of the passages table inside the output folder.
pub const PASSAGES_FILE: &str = "passages.parquet";
/// File name of the bands table inside the output folder.
pub const BANDS_FILE: &str = "bands.parquet";
/// Schema version of `passages.parquet` (file metadata key [`SCHEMA_KEY`]).
pub const PASSAGES_SCHEMA: &str = "symtrack.passages/1";
/// Schema version of `bands.parquet` (file metadata key [`SCHEMA_KEY`]).
pub const BANDS_SCHEMA: &str = "symtrack.bands/1";
/// File name of the identification table (written only when some passage was identified).
pub const IDENTIFICATION_FILE: &str = "identification.parquet";
/// Schema version of `identification.parquet`.
pub const IDENTIFICATION_SCHEMA: &str = "symtrack.identification/1";
/// Parquet file metadata key of the schema version.
pub const SCHEMA_KEY: &str = "symtrack.schema";

/// What [`write_tables`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TablesWritten {
    /// The passages table and its row count.
    pub passages: (PathBuf, usize),
    /// The bands table and its row count.
    pub bands: (PathBuf, usize),
    /// The identification table and its row count (when some passage was identified).
    pub identification: Option<(PathBuf, usize)>,
}

/// Writes `passages.parquet` and `bands.parquet` (and `identification.parquet` when some
/// result carries an identification) for `results` into `dir` (created if
/// missing; existing tables replaced). `sources` are the bag paths the results came from,
/// stored in every row. Each file is written under a temporary name and renamed, so a glob
/// over output folders never sees half a table.
pub fn write_tables(
    dir: &Path,
    sources: &[String],
    results: &[PassageResult],
) -> Result<TablesWritten, ExportError> {
    #[cfg(feature = "parquet")]
    {
        self::parquet::write_tables(dir, sources, results)
    }
    #[cfg(not(feature = "parquet"))]
    {
        let _ = (dir, sources, results);
        Err(ExportError::NotBuilt)
    }
}

/// Name of a `TrainPassage` direction code (`unknown`, `up`, `down`; other codes as
/// `code N`, as received).
pub fn direction_name(code: u8) -> String {
    use crate::msgs::TrainPassage;
    match code {
        TrainPassage::DIRECTION_UNKNOWN => "unknown".into(),
        TrainPassage::DIRECTION_UP => "up".into(),
        TrainPassage::DIRECTION_DOWN => "down".into(),
        c => format!("code {c}"),
    }
}
