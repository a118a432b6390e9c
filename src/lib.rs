pub mod bag;
pub mod cli;
pub mod config;
pub mod model;
pub mod monitor;
pub mod predict;
pub mod ros;
pub mod spectra;
