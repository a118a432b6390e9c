//! `symtrack simulate` (see README).

use super::CliResult;
use clap::Args;

#[derive(Args, Debug)]
pub struct SimulateArgs {}

pub fn run(_a: SimulateArgs) -> CliResult<()> {
    Err(super::CliError::Runtime("simulate: not implemented yet".into()))
}
