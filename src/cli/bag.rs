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
    /// Rewrite a damaged bag (cut short by a crash, flipped bytes, a broken index) as a
    /// complete, indexed file with every message that could be verified: every chunk whose CRC
    /// matches is kept, wherever the damage is; chunks with a CRC mismatch are dropped and
    /// reported. Exits 1 if nothing could be saved.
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
            if report.messages == 0 && report.attachments == 0 && report.metadata == 0 {
                let _ = std::fs::remove_file(&output);
                return Err(super::CliError::Runtime(format!(
                    "bag recover: {}: nothing could be saved ({}); no output written",
                    input.display(),
                    report
                        .stopped_at
                        .as_deref()
                        .unwrap_or("the file holds no message")
                )));
            }
            println!("{report}");
            if !report.damage.is_empty() {
                let n = report.damage.len();
                eprintln!(
                    "warning: {}: {n} damaged part{}, {}; saved {} messages to {}",
                    input.display(),
                    if n == 1 { "" } else { "s" },
                    report.messages_lost,
                    report.messages,
                    output.display()
                );
            }
            Ok(())
        }
    }
}
