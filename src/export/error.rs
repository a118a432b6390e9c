//! Why the fleet tables could not be written.

use std::path::PathBuf;

/// A failure of the export layer: the output folder or a table file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// Creating the output folder, or creating / renaming a table file, failed.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The Arrow columns of a table do not form a record batch (a bug: the schema and the
    /// columns are built side by side).
    #[cfg(feature = "parquet")]
    #[error("{table} table: {source}")]
    Arrow {
        table: &'static str,
        source: arrow_schema::ArrowError,
    },
    /// The Parquet encoder failed on a table file.
    #[cfg(feature = "parquet")]
    #[error("{}: writing Parquet: {source}", path.display())]
    Parquet {
        path: PathBuf,
        source: ::parquet::errors::ParquetError,
    },
    /// This build has no Parquet writer (cargo feature `parquet` off).
    #[error("this symtrack was built without the `parquet` feature (no Parquet writer)")]
    NotBuilt,
}
