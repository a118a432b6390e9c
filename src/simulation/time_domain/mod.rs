//! Independent time-domain vehicle–track simulation: a train rolling at constant speed
//! over a finite FE rail on discrete pads, with non-linear Hertz contact and one random
//! realisation of the irregularity, recording rail accelerometers at fixed rail points.
//!
//! It shares with the frequency-domain engine only the parameter types (`Track`,
//! `Vehicle`, `Irregularity`) and the element matrices of `model::track::Element`; the
//! solution method is different in every other respect — a finite rail instead of the
//! infinite periodic chain, direct time integration (Newmark average acceleration)
//! instead of pseudo-excitation, moving wheels over the discrete supports instead of a
//! fixed vehicle, non-linear contact with loss of contact, a random sample path instead
//! of a PSD — so agreement between the two is evidence for both.
//!
//! Pieces, one per file:
//! - [`rail`]: finite rail assembly (Hermite elements, pads, sleepers, graded end zones);
//! - [`pad_fit`] (+ [`nnls`]): generalised Maxwell fit of the pad, the same series the
//!   frequency-domain engine can use through `Pad::from_maxwell`;
//! - [`band`]: banded Cholesky with local (truncated) solves for moving point loads;
//! - [`integrator`]: Newmark stepping of the rail with the pads' internal variables;
//! - [`train`]: cars of the 10-DOF vehicle, static loads, their Newmark stepping;
//! - [`contact`]: Hertz law and the per-step contact solve;
//! - [`irregularity`]: Gaussian FFT realisation of the spectrum;
//! - [`decimate`]: anti-alias decimation to the output rate;
//! - [`config`], [`output`], [`error`]: settings, results, errors;
//! - [`wayside`]: the pass window at a fixed sensor and ensemble Welch estimates there;
//! - [`recording`]: passages as an MCAP recording (what `replay` reads);
//! - [`simulate`](mod@simulate): the run.

pub mod band;
pub mod config;
pub mod contact;
pub mod decimate;
pub mod error;
pub mod integrator;
pub mod irregularity;
pub mod nnls;
pub mod output;
pub mod pad_fit;
pub mod rail;
pub mod recording;
pub mod simulate;
pub mod train;
pub mod wayside;

pub use config::{RailOptions, SensorPoint, TimeDomainConfig, WheelForce};
pub use contact::{ContactLaw, HertzSpec};
pub use error::{TimeDomainError, TimeDomainWarning};
pub use output::{LossOfContact, SensorRecord, TimeDomainResult, WheelRecord};
pub use pad_fit::{PadFit, PadFitConfig, fit_pad};
pub use recording::{RecordingSpec, recording_messages, write_recording};
pub use simulate::simulate;
pub use train::{Car, Train};
pub use wayside::{PassWindow, sensor_welch_ensemble};
