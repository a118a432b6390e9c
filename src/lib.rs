pub mod bag;
pub mod config;
pub mod model;
pub mod ros;
pub mod spectra;
