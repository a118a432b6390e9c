//! The passages and bands tables as Arrow record batches, written as zstd-compressed Parquet.

use super::{
    BANDS_FILE, BANDS_SCHEMA, ExportError, IDENTIFICATION_FILE, IDENTIFICATION_SCHEMA,
    PASSAGES_FILE, PASSAGES_SCHEMA, SCHEMA_KEY, TablesWritten, direction_name,
};
use crate::monitor::identify::{PassageIdentification, TrackStateFit};
use crate::monitor::{PassageResult, SensorResult};
use crate::spectra::{BandDeviation, ChannelReport};
use ::parquet::arrow::ArrowWriter;
use ::parquet::basic::{Compression, ZstdLevel};
use ::parquet::file::metadata::KeyValue;
use ::parquet::file::properties::WriterProperties;
use arrow_array::builder::{ListBuilder, StringBuilder};
use arrow_array::{
    ArrayRef, BooleanArray, Float64Array, Int32Array, Int64Array, RecordBatch, StringArray,
    TimestampNanosecondArray, UInt64Array,
};
use arrow_schema::{DataType, Field, Schema, TimeUnit};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Unit of the band-averaged PSDs: the monitored channels are accelerometers (m/s²).
const PSD_UNIT: &str = "(m/s^2)^2/Hz";

/// A column: its field (with `unit` and `description` metadata) and its values.
struct Column {
    field: Field,
    values: ArrayRef,
}

/// The field `name` of type `ty` with its unit (`""` = dimensionless or text: no `unit` key)
/// and description in the Arrow field metadata.
fn column(
    name: &str,
    ty: DataType,
    nullable: bool,
    unit: &str,
    description: &str,
    values: ArrayRef,
) -> Column {
    let mut meta = vec![("description", description)];
    if !unit.is_empty() {
        meta.push(("unit", unit));
    }
    let field = Field::new(name, ty, nullable)
        .with_metadata(meta.into_iter().collect::<arrow_schema::Metadata>());
    Column { field, values }
}

fn f64s(v: impl IntoIterator<Item = f64>) -> ArrayRef {
    Arc::new(Float64Array::from_iter_values(v))
}

fn opt_f64s(v: impl IntoIterator<Item = Option<f64>>) -> ArrayRef {
    Arc::new(v.into_iter().collect::<Float64Array>())
}

fn strings<S: AsRef<str>>(v: impl IntoIterator<Item = S>) -> ArrayRef {
    Arc::new(StringArray::from_iter_values(v))
}

fn timestamps(v: impl IntoIterator<Item = i64>) -> ArrayRef {
    Arc::new(TimestampNanosecondArray::from_iter_values(v).with_timezone("UTC"))
}

fn utc() -> DataType {
    DataType::Timestamp(TimeUnit::Nanosecond, Some("UTC".into()))
}

/// A list-of-strings column with one list per row.
fn string_lists<'a>(rows: impl IntoIterator<Item = &'a [String]>) -> ArrayRef {
    let mut b = ListBuilder::new(StringBuilder::new());
    for row in rows {
        for s in row {
            b.values().append_value(s);
        }
        b.append(true);
    }
    Arc::new(b.finish())
}

/// The list-of-strings type of [`string_lists`].
fn string_list() -> DataType {
    DataType::List(Arc::new(Field::new("item", DataType::Utf8, true)))
}

/// `passages.parquet`: one row per evaluated passage.
fn passages_table(sources: &[String], results: &[PassageResult]) -> Vec<Column> {
    let n = results.len();
    let r = results;
    vec![
        column(
            "sources",
            string_list(),
            false,
            "",
            "bag paths given to the replay that produced this row",
            string_lists((0..n).map(|_| sources)),
        ),
        column(
            "passage_id",
            DataType::Utf8,
            false,
            "",
            "TrainPassage.passage_id",
            strings(r.iter().map(|p| &p.passage_id)),
        ),
        column(
            "train_id",
            DataType::Utf8,
            false,
            "",
            "operator's train number (empty = unknown)",
            strings(r.iter().map(|p| &p.train_id)),
        ),
        column(
            "speed_mps",
            DataType::Float64,
            false,
            "m/s",
            "mean speed over the section",
            f64s(r.iter().map(|p| p.speed_mps)),
        ),
        column(
            "direction",
            DataType::Utf8,
            false,
            "",
            "direction of travel: up (increasing chainage), down or unknown",
            strings(r.iter().map(|p| direction_name(p.direction))),
        ),
        column(
            "start_ns",
            DataType::Int64,
            false,
            "ns",
            "passage start (first axle over the first sensor), ns since the Unix epoch",
            Arc::new(Int64Array::from_iter_values(r.iter().map(|p| p.start_ns))),
        ),
        column(
            "start_time",
            utc(),
            false,
            "",
            "passage start as a UTC timestamp (the same instant as start_ns)",
            timestamps(r.iter().map(|p| p.start_ns)),
        ),
        column(
            "end_ns",
            DataType::Int64,
            false,
            "ns",
            "passage end (last axle past the last sensor), ns since the Unix epoch",
            Arc::new(Int64Array::from_iter_values(r.iter().map(|p| p.end_ns))),
        ),
        column(
            "end_time",
            utc(),
            false,
            "",
            "passage end as a UTC timestamp (the same instant as end_ns)",
            timestamps(r.iter().map(|p| p.end_ns)),
        ),
        column(
            "evaluated_at_ns",
            DataType::UInt64,
            false,
            "ns",
            "log time the passage was evaluated at (end + finalize delay), ns since the Unix epoch",
            Arc::new(UInt64Array::from_iter_values(
                r.iter().map(|p| p.evaluated_at_ns),
            )),
        ),
        column(
            "generator",
            DataType::Boolean,
            false,
            "",
            "energy harvesters generating during the passage",
            Arc::new(BooleanArray::from_iter(
                r.iter().map(|p| Some(p.track.generator)),
            )),
        ),
        column(
            "pad_temperature_c",
            DataType::Float64,
            true,
            "degC",
            "pad temperature used for the prediction (null = none received / no table)",
            opt_f64s(r.iter().map(|p| p.track.pad_temperature_c)),
        ),
        column(
            "irregularity_class",
            DataType::Utf8,
            false,
            "",
            "irregularity class as received (empty = configured default)",
            strings(r.iter().map(|p| &p.track.irregularity_class)),
        ),
        column(
            "verdict",
            DataType::Utf8,
            false,
            "",
            "passage verdict: ok, warn or error",
            strings(r.iter().map(|p| p.verdict.name())),
        ),
        column(
            "n_sensors",
            DataType::UInt64,
            false,
            "",
            "sensors judged in the passage",
            Arc::new(UInt64Array::from_iter_values(
                r.iter().map(|p| p.sensors.len() as u64),
            )),
        ),
        column(
            "n_tested",
            DataType::UInt64,
            false,
            "",
            "bands tested over all sensors",
            Arc::new(UInt64Array::from_iter_values(
                r.iter().map(|p| p.report.n_tested as u64),
            )),
        ),
        column(
            "n_flagged",
            DataType::UInt64,
            false,
            "",
            "bands flagged low or high over all sensors",
            Arc::new(UInt64Array::from_iter_values(
                r.iter().map(|p| p.report.n_flagged as u64),
            )),
        ),
        column(
            "missing_sensors",
            string_list(),
            false,
            "",
            "configured sensors without usable data in the passage",
            string_lists(r.iter().map(|p| p.missing_sensors.as_slice())),
        ),
    ]
}

/// One row of the bands table.
struct BandRow<'a> {
    passage: &'a PassageResult,
    sensor: &'a SensorResult,
    /// Index into the sensor's band arrays.
    i: usize,
    /// The band's verdict in the passage report (bounds, EDOF, exclusion), if present.
    dev: Option<&'a BandDeviation>,
}

/// Every (passage, sensor, band), in report order.
fn band_rows(results: &[PassageResult]) -> Vec<BandRow<'_>> {
    let mut rows = Vec::new();
    for p in results {
        for s in &p.sensors {
            let channel: Option<&ChannelReport> =
                p.report.channels.iter().find(|c| c.channel == s.sensor_id);
            for i in 0..s.band_centre_hz.len() {
                rows.push(BandRow {
                    passage: p,
                    sensor: s,
                    i,
                    dev: channel.and_then(|c| c.bands.get(i)),
                });
            }
        }
    }
    rows
}

/// `bands.parquet`: one row per (passage, sensor, band).
fn bands_table(sources: &[String], results: &[PassageResult]) -> Vec<Column> {
    let rows = band_rows(results);
    let r = &rows;
    // A sensor's arrays all have one entry per band (built together in the monitor); `get`
    // keeps a short one a null instead of a panic.
    let at = |v: &[f64], i: usize| v.get(i).copied();
    vec![
        column(
            "sources",
            string_list(),
            false,
            "",
            "bag paths given to the replay that produced this row",
            string_lists(r.iter().map(|_| sources)),
        ),
        column(
            "passage_id",
            DataType::Utf8,
            false,
            "",
            "TrainPassage.passage_id (joins passages.parquet with sources)",
            strings(r.iter().map(|b| &b.passage.passage_id)),
        ),
        column(
            "start_ns",
            DataType::Int64,
            false,
            "ns",
            "passage start, ns since the Unix epoch",
            Arc::new(Int64Array::from_iter_values(
                r.iter().map(|b| b.passage.start_ns),
            )),
        ),
        column(
            "start_time",
            utc(),
            false,
            "",
            "passage start as a UTC timestamp (the same instant as start_ns)",
            timestamps(r.iter().map(|b| b.passage.start_ns)),
        ),
        column(
            "sensor_id",
            DataType::Utf8,
            false,
            "",
            "AccelerationBlock.sensor_id of the judged sensor",
            strings(r.iter().map(|b| &b.sensor.sensor_id)),
        ),
        column(
            "band_index",
            DataType::Int32,
            true,
            "",
            "band number (one-third octave: 0 = 1 kHz, -30 = 1 Hz)",
            Arc::new(Int32Array::from_iter(
                r.iter().map(|b| b.dev.map(|d| d.band.index)),
            )),
        ),
        column(
            "band_label",
            DataType::Utf8,
            true,
            "",
            "nominal mid-band frequency as printed in IEC 61260-1 tables",
            Arc::new(StringArray::from_iter(
                r.iter().map(|b| b.sensor.band_label.get(b.i)),
            )),
        ),
        column(
            "band_centre_hz",
            DataType::Float64,
            false,
            "Hz",
            "exact mid-band frequency",
            f64s(r.iter().map(|b| b.sensor.band_centre_hz[b.i])),
        ),
        column(
            "band_lower_hz",
            DataType::Float64,
            true,
            "Hz",
            "exact lower band edge",
            opt_f64s(r.iter().map(|b| at(&b.sensor.band_lower_hz, b.i))),
        ),
        column(
            "band_upper_hz",
            DataType::Float64,
            true,
            "Hz",
            "exact upper band edge",
            opt_f64s(r.iter().map(|b| at(&b.sensor.band_upper_hz, b.i))),
        ),
        column(
            "measured_psd",
            DataType::Float64,
            true,
            PSD_UNIT,
            "measured band-averaged one-sided PSD of the rail acceleration",
            opt_f64s(r.iter().map(|b| at(&b.sensor.measured_psd, b.i))),
        ),
        column(
            "predicted_psd",
            DataType::Float64,
            true,
            PSD_UNIT,
            "predicted band-averaged one-sided PSD (null = no valid prediction)",
            opt_f64s(
                r.iter()
                    .map(|b| b.sensor.predicted_psd.get(b.i).copied().flatten()),
            ),
        ),
        column(
            "ratio_db",
            DataType::Float64,
            true,
            "dB",
            "10 log10(measured / predicted)",
            opt_f64s(
                r.iter()
                    .map(|b| b.sensor.ratio_db.get(b.i).copied().flatten()),
            ),
        ),
        column(
            "lower_db",
            DataType::Float64,
            true,
            "dB",
            "lower acceptance bound on ratio_db",
            opt_f64s(r.iter().map(|b| b.dev.and_then(|d| d.lower_db))),
        ),
        column(
            "upper_db",
            DataType::Float64,
            true,
            "dB",
            "upper acceptance bound on ratio_db",
            opt_f64s(r.iter().map(|b| b.dev.and_then(|d| d.upper_db))),
        ),
        column(
            "edof",
            DataType::Float64,
            true,
            "",
            "equivalent degrees of freedom of the band estimate",
            opt_f64s(r.iter().map(|b| b.dev.map(|d| d.edof))),
        ),
        column(
            "flag",
            DataType::Utf8,
            true,
            "",
            "test outcome: low, high, consistent, unresolved or excluded",
            Arc::new(StringArray::from_iter(
                r.iter()
                    .map(|b| b.sensor.flag.get(b.i).map(|f| flag_name(*f))),
            )),
        ),
        column(
            "excluded_reason",
            DataType::Utf8,
            true,
            "",
            "why an excluded band was not tested: below_floor, above_usable_band or no_prediction",
            Arc::new(StringArray::from_iter(r.iter().map(|b| {
                b.dev.and_then(|d| d.excluded_reason).map(exclusion_name)
            }))),
        ),
        column(
            "severity",
            DataType::Utf8,
            true,
            "",
            "band severity after persistence: ok, warn or error",
            Arc::new(StringArray::from_iter(
                r.iter()
                    .map(|b| b.sensor.severity.get(b.i).map(|s| s.name())),
            )),
        ),
        column(
            "excess_db",
            DataType::Float64,
            true,
            "dB",
            "dB beyond the violated bound (0 when not flagged)",
            opt_f64s(r.iter().map(|b| b.dev.map(|d| d.excess_db))),
        ),
    ]
}

/// `identification.parquet`: one row per identified passage (identification on).
fn identification_table(sources: &[String], results: &[PassageResult]) -> Vec<Column> {
    let r: Vec<(&PassageResult, &PassageIdentification)> = results
        .iter()
        .filter_map(|p| p.identification.as_ref().map(|i| (p, i)))
        .collect();
    let n = r.len();
    let fit = |f: fn(&TrackStateFit) -> f64| -> ArrayRef {
        opt_f64s(r.iter().map(|(_, i)| i.fit.as_ref().map(f)))
    };
    let fit_bool = |f: fn(&TrackStateFit) -> bool| -> ArrayRef {
        Arc::new(BooleanArray::from_iter(
            r.iter().map(|(_, i)| i.fit.as_ref().map(f)),
        ))
    };
    vec![
        column(
            "sources",
            string_list(),
            false,
            "",
            "bag paths given to the replay that produced this row",
            string_lists((0..n).map(|_| sources)),
        ),
        column(
            "passage_id",
            DataType::Utf8,
            false,
            "",
            "TrainPassage.passage_id",
            strings(r.iter().map(|(p, _)| &p.passage_id)),
        ),
        column(
            "start_ns",
            DataType::Int64,
            false,
            "ns",
            "passage start, ns since the Unix epoch",
            Arc::new(Int64Array::from_iter_values(
                r.iter().map(|(p, _)| p.start_ns),
            )),
        ),
        column(
            "start_time",
            utc(),
            false,
            "",
            "passage start as a UTC timestamp (the same instant as start_ns)",
            timestamps(r.iter().map(|(p, _)| p.start_ns)),
        ),
        column(
            "speed_mps",
            DataType::Float64,
            false,
            "m/s",
            "mean speed over the section",
            f64s(r.iter().map(|(p, _)| p.speed_mps)),
        ),
        column(
            "sensors",
            string_list(),
            false,
            "",
            "sensors whose spectra entered the fit",
            string_lists(r.iter().map(|(_, i)| i.sensors.as_slice())),
        ),
        column(
            "decision",
            DataType::Utf8,
            false,
            "",
            "changed (the test rejects the declared track state), as_declared or not_identified",
            strings(r.iter().map(|(_, i)| match &i.fit {
                Some(f) if f.glrt.changed => "changed",
                Some(_) => "as_declared",
                None => "not_identified",
            })),
        ),
        column(
            "k0_scale",
            DataType::Float64,
            true,
            "1",
            "pad stiffness K0 relative to the declared K0, maximum likelihood (null = not identified)",
            fit(|f| f.k0_scale),
        ),
        column(
            "k0_scale_lower",
            DataType::Float64,
            true,
            "1",
            "lower end of the K0-scale interval (the grid's edge when k0_scale_lower_open)",
            fit(|f| f.k0_scale_interval.0),
        ),
        column(
            "k0_scale_upper",
            DataType::Float64,
            true,
            "1",
            "upper end of the K0-scale interval (the grid's edge when k0_scale_upper_open)",
            fit(|f| f.k0_scale_interval.1),
        ),
        column(
            "k0_scale_lower_open",
            DataType::Boolean,
            true,
            "",
            "the interval's true lower end lies below the identified range",
            fit_bool(|f| f.interval_open.0),
        ),
        column(
            "k0_scale_upper_open",
            DataType::Boolean,
            true,
            "",
            "the interval's true upper end lies above the identified range",
            fit_bool(|f| f.interval_open.1),
        ),
        column(
            "interval_confidence",
            DataType::Float64,
            true,
            "1",
            "confidence of the K0-scale interval",
            fit(|f| f.confidence),
        ),
        column(
            "ln_k0_scale_sigma",
            DataType::Float64,
            true,
            "1",
            "Fisher standard error of ln(K0 scale)",
            fit(|f| f.ln_k0_scale_sigma),
        ),
        column(
            "declared_k0_n_per_m",
            DataType::Float64,
            false,
            "N/m",
            "pad K0 of the declared track state (the scale is relative to it)",
            f64s(r.iter().map(|(_, i)| i.declared_k0_n_per_m)),
        ),
        column(
            "pad_k0_n_per_m",
            DataType::Float64,
            true,
            "N/m",
            "identified pad K0 = k0_scale x declared_k0_n_per_m",
            opt_f64s(
                r.iter()
                    .map(|(_, i)| i.fit.as_ref().map(|f| f.k0_scale * i.declared_k0_n_per_m)),
            ),
        ),
        column(
            "declared_generator",
            DataType::Boolean,
            false,
            "",
            "the declared track state has the generator on the rail",
            Arc::new(BooleanArray::from_iter(
                r.iter().map(|(_, i)| Some(i.declared_generator)),
            )),
        ),
        column(
            "generator_present",
            DataType::Boolean,
            true,
            "",
            "the best state has the generator on the rail",
            fit_bool(|f| f.generator_present),
        ),
        column(
            "generator_changed",
            DataType::Boolean,
            true,
            "",
            "the best state has the generator flipped relative to the declared state",
            fit_bool(|f| f.generator_changed),
        ),
        column(
            "glrt_statistic",
            DataType::Float64,
            true,
            "1",
            "2 x log-likelihood ratio of the best state against the declared one",
            fit(|f| f.glrt.statistic),
        ),
        column(
            "glrt_statistic_k0",
            DataType::Float64,
            true,
            "1",
            "the pad part of the statistic (generator as declared)",
            fit(|f| f.glrt.statistic_k0),
        ),
        column(
            "glrt_statistic_generator",
            DataType::Float64,
            true,
            "1",
            "2 x log-likelihood ratio of the flipped generator against the declared one (> 0 favours a change)",
            fit(|f| f.glrt.statistic_generator),
        ),
        column(
            "glrt_threshold",
            DataType::Float64,
            true,
            "1",
            "rejection threshold (chi-square(1) quantile)",
            fit(|f| f.glrt.threshold),
        ),
        column(
            "false_alarm_probability",
            DataType::Float64,
            true,
            "1",
            "per-passage false-alarm probability the threshold is set for",
            fit(|f| f.glrt.false_alarm_probability),
        ),
        column(
            "deviance_per_bin",
            DataType::Float64,
            true,
            "1",
            "mean Gamma deviance per Welch bin at the estimate (about 1 for a good fit)",
            fit(|f| f.deviance_per_bin),
        ),
        column(
            "n_bins",
            DataType::UInt64,
            true,
            "",
            "Welch bins used, all sensors",
            Arc::new(UInt64Array::from_iter(
                r.iter()
                    .map(|(_, i)| i.fit.as_ref().map(|f| f.n_bins as u64)),
            )),
        ),
        column(
            "sequential_statistic",
            DataType::Float64,
            true,
            "1",
            "across-passage (CUSUM) statistic; null = not computed",
            opt_f64s(r.iter().map(|(_, i)| i.sequential_statistic)),
        ),
        column(
            "error",
            DataType::Utf8,
            true,
            "",
            "why the passage was not identified (null when identified)",
            Arc::new(StringArray::from_iter(
                r.iter().map(|(_, i)| i.error.as_deref()),
            )),
        ),
    ]
}

/// The serialised name of a flag (as in the JSON report).
fn flag_name(f: crate::spectra::DeviationFlag) -> &'static str {
    use crate::spectra::DeviationFlag::*;
    match f {
        Low => "low",
        High => "high",
        Consistent => "consistent",
        Unresolved => "unresolved",
        Excluded => "excluded",
    }
}

/// The serialised name of an exclusion reason (as in the JSON report).
fn exclusion_name(r: crate::spectra::ExclusionReason) -> &'static str {
    use crate::spectra::ExclusionReason::*;
    match r {
        BelowFloor => "below_floor",
        AboveUsableBand => "above_usable_band",
        NoPrediction => "no_prediction",
    }
}

/// Writes `columns` as one record batch to a hidden temporary file in `dir` (renamed to
/// `name` by [`publish`]), with the schema version in the file metadata. Returns the
/// temporary path and the row count; on failure nothing is left behind.
fn write_table(
    dir: &Path,
    name: &str,
    table: &'static str,
    schema_version: &str,
    columns: Vec<Column>,
) -> Result<(PathBuf, usize), ExportError> {
    let (fields, values): (Vec<Field>, Vec<ArrayRef>) =
        columns.into_iter().map(|c| (c.field, c.values)).unzip();
    // The schema version both as Arrow schema metadata (pyarrow `schema.metadata`, kept in
    // the embedded `ARROW:schema`) and as Parquet key-value file metadata (any Parquet
    // reader, e.g. DuckDB `parquet_kv_metadata`).
    let schema = Arc::new(
        Schema::new(fields).with_metadata(
            [(SCHEMA_KEY, schema_version)]
                .into_iter()
                .collect::<arrow_schema::Metadata>(),
        ),
    );
    let batch = RecordBatch::try_new(schema.clone(), values)
        .map_err(|source| ExportError::Arrow { table, source })?;
    // A hidden name of this process: a glob over `*.parquet` never sees a half-written
    // table, and two exports into one folder do not share a temporary file.
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| ExportError::Io { path: p, source }
    };
    let pq = |p: &Path| {
        let p = p.to_path_buf();
        move |source| ExportError::Parquet { path: p, source }
    };
    let props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::default()))
        .set_key_value_metadata(Some(vec![KeyValue::new(
            SCHEMA_KEY.to_string(),
            schema_version.to_string(),
        )]))
        .set_created_by(format!("symtrack {}", env!("CARGO_PKG_VERSION")))
        .build();
    let written = (|| {
        let file = std::fs::File::create(&tmp).map_err(io(&tmp))?;
        let mut w = ArrowWriter::try_new(file, schema, Some(props)).map_err(pq(&tmp))?;
        w.write(&batch).map_err(pq(&tmp))?;
        w.close().map_err(pq(&tmp))?;
        Ok(())
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    Ok((tmp, batch.num_rows()))
}

/// Moves the written temporary tables to their names; on the first failure the temporary
/// files not yet moved are removed.
fn publish(dir: &Path, tables: Vec<(&str, PathBuf)>) -> Result<(), ExportError> {
    let mut pending: Vec<PathBuf> = tables.iter().map(|(_, t)| t.clone()).collect();
    for (name, tmp) in tables {
        let path = dir.join(name);
        pending.retain(|p| *p != tmp);
        if let Err(source) = std::fs::rename(&tmp, &path) {
            let _ = std::fs::remove_file(&tmp);
            for p in &pending {
                let _ = std::fs::remove_file(p);
            }
            return Err(ExportError::Io { path, source });
        }
    }
    Ok(())
}

/// See [`super::write_tables`].
pub(super) fn write_tables(
    dir: &Path,
    sources: &[String],
    results: &[PassageResult],
) -> Result<TablesWritten, ExportError> {
    std::fs::create_dir_all(dir).map_err(|source| ExportError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    // Both tables are written before either is renamed, so a failure leaves the folder's
    // previous pair, never a new passages table beside an old bands table.
    let (passages_tmp, passage_rows) = write_table(
        dir,
        PASSAGES_FILE,
        "passages",
        PASSAGES_SCHEMA,
        passages_table(sources, results),
    )?;
    let (bands_tmp, band_rows) = match write_table(
        dir,
        BANDS_FILE,
        "bands",
        BANDS_SCHEMA,
        bands_table(sources, results),
    ) {
        Ok(b) => b,
        Err(e) => {
            let _ = std::fs::remove_file(&passages_tmp);
            return Err(e);
        }
    };
    let mut tables = vec![(PASSAGES_FILE, passages_tmp), (BANDS_FILE, bands_tmp)];
    let mut identification = None;
    if results.iter().any(|r| r.identification.is_some()) {
        match write_table(
            dir,
            IDENTIFICATION_FILE,
            "identification",
            IDENTIFICATION_SCHEMA,
            identification_table(sources, results),
        ) {
            Ok((tmp, rows)) => {
                tables.push((IDENTIFICATION_FILE, tmp));
                identification = Some((dir.join(IDENTIFICATION_FILE), rows));
            }
            Err(e) => {
                for (_, t) in &tables {
                    let _ = std::fs::remove_file(t);
                }
                return Err(e);
            }
        }
    }
    publish(dir, tables)?;
    Ok(TablesWritten {
        passages: (dir.join(PASSAGES_FILE), passage_rows),
        bands: (dir.join(BANDS_FILE), band_rows),
        identification,
    })
}
