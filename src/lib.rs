//! symtrack: the random vertical vibration of a railway vehicle on a "smart" track (rails
//! carrying electromagnetic energy harvesters), predicted by the symplectic method for the
//! infinite periodic track and the pseudo-excitation method, and wayside rail accelerometers
//! monitored against that prediction. The model is explained in `docs/model.md`.
//!
//! # A prediction
//!
//! ```
//! use symtrack::predict::{FrequencyGrid, predict};
//!
//! // The paper-reconstruction parameter set, validated (SI units inside).
//! let params = symtrack::config::load("config/paper.yaml".as_ref(), &[])?;
//! let inputs = params.build(None); // the parameter file's generator state
//! let grid = FrequencyGrid { fmin_hz: 1.0, fmax_hz: 1200.0, points: 600, log: true };
//! let p = predict(&inputs, 80.0 / 3.6, &grid, params.params.track.pad.valid_max_hz)?;
//!
//! // One-sided PSDs of every response, (m/s²)²/Hz for accelerations.
//! let rail = p.psd_of("rail_contact1_accel").unwrap();
//! assert_eq!(rail.len(), 600);
//! let peak = p.max_in("wheelset1_accel", 30.0, 80.0).unwrap();
//! assert!((40.0..70.0).contains(&peak.frequency_hz));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # The monitor fed by a bag
//!
//! The same sans-I/O pipeline runs in the live node and in `symtrack replay`: messages in, with
//! their log times; predicted bands, measured bands, deviations and diagnostics out.
//!
//! ```
//! use symtrack::bag::BagReader;
//! use symtrack::monitor::{Monitor, Output, Pipeline};
//!
//! let params = symtrack::config::load("config/paper.yaml".as_ref(), &[])?;
//! let sensors = vec!["rail_z_1".to_string(), "rail_z_2".to_string()];
//! let monitor = Monitor::new(
//!     params.track_model(),
//!     params.params.monitoring.clone(),
//!     params.monitor_config(sensors),
//! )?;
//! let mut pipeline = Pipeline::new(monitor, 1.0, &[])?;
//! let mut deviations = 0;
//! for m in BagReader::open(["bags/demo.mcap"])? {
//!     let m = m?;
//!     let (_, out) = pipeline.message(m.topic(), m.type_name(), &m.data, m.log_time_ns);
//!     deviations += out.iter().filter(|e| matches!(e.output, Output::Deviation(_))).count();
//! }
//! pipeline.finish(0);
//! let results = pipeline.monitor().results();
//! assert_eq!(results.len(), 6); // six passages in the demo bag
//! assert_eq!(deviations, 12); // one SpectrumDeviation per passage and sensor
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Layers
//!
//! Each module uses only those listed before it (`tests/layering.rs` keeps it so):
//!
//! * [`model`], [`spectra`] — pure computation: pads, rail, infinite periodic track, vehicle,
//!   contact, irregularity, coupled solve, modes; Welch, degrees of freedom, bounds, bands,
//!   the deviation rule;
//! * [`msgs`] — ROS 2 message types, CDR, schemas, QoS descriptions, ROS names;
//! * [`predict`] — the prediction pipeline (grid, responses, prepared track, summaries);
//! * [`bag`] — MCAP recording, reading and recovery;
//! * [`monitor`] — the sans-I/O monitoring pipeline shared by the node and replay;
//! * [`export`] — fleet tables: replay results as Parquet files (feature `parquet`, on by
//!   default);
//! * [`simulation`] — synthetic passages, fault presets, demo bags;
//! * [`config`] — parameter files → the typed inputs of the layers above;
//! * [`jobs`] — whole requests shared by the command line and the Python package (modes,
//!   wayside prediction, check, replay) with the JSON documents they print;
//! * `node` (feature `node`, on by default) — the live ROS 2 node on ros2-client + tokio.
//!
//! The command line is the `symtrack` binary (`src/cli`), not part of the library.

pub mod bag;
pub mod config;
pub mod export;
pub mod jobs;
pub mod model;
pub mod monitor;
pub mod msgs;
#[cfg(feature = "node")]
pub mod node;
pub mod predict;
pub mod simulation;
pub mod spectra;
