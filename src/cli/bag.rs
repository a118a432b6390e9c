//! `symtrack bag` (see README).

use super::CliResult;
use clap::Args;

#[derive(Args, Debug)]
pub struct BagArgs {}

pub fn run(_a: BagArgs) -> CliResult<()> {
    Err(super::CliError::Runtime("bag: not implemented yet".into()))
}
