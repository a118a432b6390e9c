//! `symtrack bag` (see README).

use super::CliResult;
use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct BagArgs {
    #[command(subcommand)]
    command: BagCommand,
}

#[derive(Subcommand, Debug)]
enum BagCommand {
    /// Rewrite a bag cut short by a crash (readable up to its last complete chunk) as a
    /// complete, indexed file.
    Recover {
        /// Damaged .mcap file.
        input: PathBuf,
        /// New .mcap file (must not exist).
        output: PathBuf,
    },
}

pub fn run(a: BagArgs) -> CliResult<()> {
    match a.command {
        BagCommand::Recover { input, output } => {
            if !input.is_file() {
                return Err(super::CliError::Usage(format!(
                    "bag recover: {} is not a file",
                    input.display()
                )));
            }
            let report =
                symtrack::bag::recover(&input, &output).map_err(super::runtime("bag recover"))?;
            println!("{report}");
            Ok(())
        }
    }
}
