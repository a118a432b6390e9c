pub mod model;
pub mod spectra;
