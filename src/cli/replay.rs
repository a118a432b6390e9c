//! `symtrack replay` (see README).

use super::CliResult;
use clap::Args;

#[derive(Args, Debug)]
pub struct ReplayArgs {}

pub fn run(_a: ReplayArgs) -> CliResult<()> {
    Err(super::CliError::Runtime("replay: not implemented yet".into()))
}
