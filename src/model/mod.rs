//! Physics engine: everything here is pure computation in SI units, no I/O.

pub mod contact;
pub mod contact_filter;
pub mod fem;
pub mod irregularity;
pub mod linalg;
pub mod modes;
pub mod pad;
pub mod pem;
pub mod roughness;
pub mod symplectic;
pub mod track;
pub mod vehicle;
