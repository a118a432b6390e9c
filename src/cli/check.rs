//! `symtrack check`: compare a measured (or synthetic) wayside passage with the prediction.

use super::{CliResult, ParamArgs};
use clap::Args;

#[derive(Args, Debug)]
pub struct CheckArgs {
    #[command(flatten)]
    pub params: ParamArgs,
}

pub fn run(_a: CheckArgs) -> CliResult<()> {
    Err(super::CliError::Runtime("check: not implemented yet".into()))
}
