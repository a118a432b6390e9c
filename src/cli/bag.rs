//! `symtrack bag` (see README).

use super::{CliError, CliResult};
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};
use symtrack::bag::RecoverReport;
use symtrack::bag::rosbag2::{
    FolderReport, METADATA_FILE, recover_folder, recover_in_place, write_folder_metadata,
};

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
    ///
    /// INPUT may be a rosbag2 folder (a node recording): every unfinished or damaged .mcap
    /// file in it is recovered in place (the original kept as <name>.mcap.damaged) and
    /// metadata.yaml is rewritten to list the recovered files. A file given without OUTPUT is
    /// recovered in place the same way, and its folder's metadata.yaml rewritten if it has one.
    Recover {
        /// Damaged .mcap file, or a bag folder.
        input: PathBuf,
        /// New .mcap file (must not exist); omit to recover in place.
        output: Option<PathBuf>,
    },
    /// (Re)write DIR/metadata.yaml (rosbag2 format version 8) for the complete .mcap files in
    /// DIR, so `ros2 bag info/play DIR` and rosbags' rosbag2 Reader open the folder (e.g.
    /// `replay --out` or `simulate` output). Unfinished or structurally damaged files are left
    /// out with a warning; chunk CRCs are not read here (`bag recover DIR` checks them and
    /// saves damaged files first).
    Metadata {
        /// Folder of .mcap files.
        dir: PathBuf,
    },
}

pub fn run(a: BagArgs) -> CliResult<()> {
    match a.command {
        BagCommand::Recover { input, output } => match output {
            _ if input.is_dir() => {
                if output.is_some() {
                    return Err(CliError::Usage(format!(
                        "bag recover: {} is a folder: it is recovered in place (no OUTPUT)",
                        input.display()
                    )));
                }
                recover_dir(&input)
            }
            _ if !input.is_file() => Err(CliError::Usage(format!(
                "bag recover: {} is not a file or folder",
                input.display()
            ))),
            Some(output) => {
                let report = symtrack::bag::recover(&input, &output)
                    .map_err(super::runtime("bag recover"))?;
                if nothing_saved(&report) {
                    let _ = std::fs::remove_file(&output);
                    return Err(nothing_saved_error(&input, &report, "no output written"));
                }
                print_recovered(&input, &report);
                Ok(())
            }
            None => {
                let report = recover_in_place(&input).map_err(super::runtime("bag recover"))?;
                if nothing_saved(&report) {
                    return Err(nothing_saved_error(
                        &input,
                        &report,
                        "the original is kept as .damaged",
                    ));
                }
                print_recovered(&input, &report);
                let dir = input
                    .parent()
                    .filter(|p| !p.as_os_str().is_empty())
                    .unwrap_or(Path::new("."));
                if dir.join(METADATA_FILE).is_file() {
                    let m = write_folder_metadata(dir).map_err(super::runtime("bag recover"))?;
                    print_metadata(&m);
                }
                Ok(())
            }
        },
        BagCommand::Metadata { dir } => {
            if !dir.is_dir() {
                return Err(CliError::Usage(format!(
                    "bag metadata: {} is not a folder",
                    dir.display()
                )));
            }
            let m = write_folder_metadata(&dir).map_err(super::runtime("bag metadata"))?;
            print_metadata(&m);
            Ok(())
        }
    }
}

fn recover_dir(dir: &Path) -> CliResult<()> {
    let r = recover_folder(dir).map_err(super::runtime("bag recover"))?;
    for rep in &r.recovered {
        if nothing_saved(rep) {
            eprintln!(
                "warning: {}: nothing could be saved ({}); the original is kept as .damaged",
                rep.input.display(),
                rep.stopped_at
                    .as_deref()
                    .unwrap_or("the file holds no message")
            );
        } else {
            print_recovered(&rep.input, rep);
        }
    }
    for (p, why) in &r.failed {
        eprintln!("warning: {}: not recovered: {why}", p.display());
    }
    if r.recovered.is_empty() && r.failed.is_empty() {
        println!("{}: every .mcap file is complete and intact", dir.display());
    }
    print_metadata(&r.metadata);
    Ok(())
}

fn nothing_saved(r: &RecoverReport) -> bool {
    r.messages == 0 && r.attachments == 0 && r.metadata == 0
}

fn nothing_saved_error(input: &Path, r: &RecoverReport, what: &str) -> CliError {
    CliError::Runtime(format!(
        "bag recover: {}: nothing could be saved ({}); {what}",
        input.display(),
        r.stopped_at
            .as_deref()
            .unwrap_or("the file holds no message")
    ))
}

fn print_recovered(input: &Path, report: &RecoverReport) {
    println!("{report}");
    if !report.damage.is_empty() {
        let n = report.damage.len();
        eprintln!(
            "warning: {}: {n} damaged part{}, {}; saved {} messages to {}",
            input.display(),
            if n == 1 { "" } else { "s" },
            report.messages_lost,
            report.messages,
            report.output.display()
        );
    }
}

fn print_metadata(m: &FolderReport) {
    let messages: u64 = m.files.iter().map(|f| f.message_count).sum();
    println!(
        "wrote {} ({} files, {messages} messages)",
        m.metadata_path.display(),
        m.files.len()
    );
    for (p, why) in &m.skipped {
        eprintln!(
            "warning: {} left out of {METADATA_FILE}: {why}",
            p.display()
        );
    }
}
