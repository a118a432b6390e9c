pub mod bag;
pub mod model;
pub mod ros;
pub mod spectra;
