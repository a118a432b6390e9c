//! Physics engine: everything here is pure computation in SI units, no I/O.

pub mod fem;
pub mod linalg;
pub mod pad;
pub mod symplectic;
pub mod track;
pub mod contact;
pub mod irregularity;
pub mod vehicle;
pub mod pem;
pub mod modes;
