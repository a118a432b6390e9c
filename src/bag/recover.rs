//! [`recover`]: rewrites a damaged or unfinished MCAP file with a full index.

use std::collections::HashMap;
use std::fs::{self, File};
use std::io::{BufReader, BufWriter, Read};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::{Attachment, WriteOptions, Writer};

use super::error::BagError;
use super::reader::{FileEnd, read_end};
use super::writer::{BagCompression, ROS2_PROFILE};

/// Output settings of [`recover_with`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RecoverOptions {
    /// Chunk compression of the output. Default zstd.
    pub compression: BagCompression,
    /// Target uncompressed chunk size (bytes). Default 1 MiB.
    pub chunk_size_bytes: u64,
    /// Replace an existing output file. Default false.
    pub overwrite: bool,
}

impl Default for RecoverOptions {
    fn default() -> Self {
        RecoverOptions {
            compression: BagCompression::Zstd,
            chunk_size_bytes: 1024 * 1024,
            overwrite: false,
        }
    }
}

/// What [`recover`] salvaged.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RecoverReport {
    /// Input file.
    pub input: PathBuf,
    /// Output file (complete MCAP with summary, chunk indexes and statistics).
    pub output: PathBuf,
    /// The input had a valid footer (it was finished; recovery then just re-indexes it).
    pub input_was_finished: bool,
    /// MCAP profile copied from the input header (`ros2` if the header was unreadable).
    pub profile: String,
    /// Messages copied.
    pub messages: u64,
    /// Distinct schemas in the output.
    pub schemas: usize,
    /// Distinct channels in the output.
    pub channels: usize,
    /// Attachments copied.
    pub attachments: u64,
    /// Metadata records copied.
    pub metadata: u64,
    /// Messages dropped because their channel record was lost.
    pub orphan_messages: u64,
    /// First and last log time of the copied messages (ns).
    pub log_time_range: Option<(u64, u64)>,
    /// Why reading stopped before the end of the data section (`None`: read up to its
    /// data-end record). A crashed recording ends either inside a record (the reader's error)
    /// or at a record boundary without data-end record.
    pub stopped_at: Option<String>,
    /// Input size (bytes).
    pub input_bytes: u64,
    /// Output size (bytes).
    pub output_bytes: u64,
}

impl std::fmt::Display for RecoverReport {
    /// A few lines for a CLI: what was read, what was written, why reading stopped.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{} ({} bytes, {}) -> {} ({} bytes)",
            self.input.display(),
            self.input_bytes,
            if self.input_was_finished {
                "finished"
            } else {
                "unfinished"
            },
            self.output.display(),
            self.output_bytes
        )?;
        write!(
            f,
            "profile {:?}: {} messages, {} channels, {} schemas, {} attachments, {} metadata records",
            self.profile,
            self.messages,
            self.channels,
            self.schemas,
            self.attachments,
            self.metadata
        )?;
        if let Some((a, b)) = self.log_time_range {
            write!(f, ", log time {a}..={b} ns")?;
        }
        if self.orphan_messages > 0 {
            write!(
                f,
                "\n{} messages dropped: their channel record was lost",
                self.orphan_messages
            )?;
        }
        match &self.stopped_at {
            Some(why) => write!(f, "\nstopped at the damaged end: {why}"),
            None => write!(f, "\nread to the end of the data section"),
        }
    }
}

/// Rewrites `input` — typically a bag cut short by a crash — into `output` with
/// [`RecoverOptions::default`]. See [`recover_with`].
pub fn recover(
    input: impl AsRef<Path>,
    output: impl AsRef<Path>,
) -> Result<RecoverReport, BagError> {
    recover_with(input, output, &RecoverOptions::default())
}

/// Reads `input` linearly up to its last complete record (for a crashed recording: the last
/// complete chunk) and writes every schema, channel (with its metadata), message (log time,
/// publish time, sequence kept), attachment and metadata record into a new, finished MCAP at
/// `output` (summary, chunk/attachment/metadata indexes, statistics). The header's profile and
/// library are kept. The output is written to a temporary file next to `output` and renamed
/// when complete; `output` must differ from `input` and must not exist unless
/// [`RecoverOptions::overwrite`].
pub fn recover_with(
    input: impl AsRef<Path>,
    output: impl AsRef<Path>,
    opts: &RecoverOptions,
) -> Result<RecoverReport, BagError> {
    let (input, output) = (input.as_ref(), output.as_ref());
    let input_bytes = fs::metadata(input)
        .map_err(|e| BagError::io(input, e))?
        .len();
    if let (Ok(a), Ok(b)) = (fs::canonicalize(input), fs::canonicalize(output))
        && a == b
    {
        return Err(BagError::Refused(
            output.to_path_buf(),
            "output is the input file",
        ));
    }
    if output.exists() && !opts.overwrite {
        return Err(BagError::Refused(
            output.to_path_buf(),
            "output exists (set overwrite)",
        ));
    }
    let input_was_finished = !matches!(read_end(input)?, FileEnd::Unfinished(_));
    let file_name = output.file_name().ok_or(BagError::Refused(
        output.to_path_buf(),
        "output has no file name",
    ))?;
    let tmp = output.with_file_name(format!(".{}.recover-tmp", file_name.to_string_lossy()));
    let result = copy(input, &tmp, opts);
    let mut report = match result {
        Ok(r) => r,
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            return Err(e);
        }
    };
    fs::rename(&tmp, output).map_err(|e| BagError::io(output, e))?;
    report.input = input.to_path_buf();
    report.output = output.to_path_buf();
    report.input_was_finished = input_was_finished;
    report.input_bytes = input_bytes;
    report.output_bytes = fs::metadata(output)
        .map_err(|e| BagError::io(output, e))?
        .len();
    Ok(report)
}

fn copy(input: &Path, tmp: &Path, opts: &RecoverOptions) -> Result<RecoverReport, BagError> {
    let mut src = BufReader::new(File::open(input).map_err(|e| BagError::io(input, e))?);
    let out = File::create(tmp).map_err(|e| BagError::io(tmp, e))?;
    let mut out = Some(BufWriter::new(out));
    let mut writer: Option<Writer<BufWriter<File>>> = None;
    let mut report = RecoverReport {
        input: PathBuf::new(),
        output: PathBuf::new(),
        input_was_finished: false,
        profile: ROS2_PROFILE.to_string(),
        messages: 0,
        schemas: 0,
        channels: 0,
        attachments: 0,
        metadata: 0,
        orphan_messages: 0,
        log_time_range: None,
        stopped_at: None,
        input_bytes: 0,
        output_bytes: 0,
    };
    let mut schema_ids: HashMap<u16, u16> = HashMap::new();
    let mut channel_ids: HashMap<u16, u16> = HashMap::new();
    let mut new_schemas = std::collections::HashSet::new();
    let mut new_channels = std::collections::HashSet::new();
    let mk = |profile: &str, library: &str, out: BufWriter<File>| {
        WriteOptions::new()
            .profile(profile)
            .library(library)
            .compression(opts.compression.to_mcap())
            .chunk_size(Some(opts.chunk_size_bytes))
            .create(out)
            .map_err(|e| BagError::mcap(tmp, e))
    };
    let mut saw_data_end = false;
    let mut lr =
        LinearReader::new_with_options(LinearReaderOptions::default().with_skip_end_magic(true));
    while let Some(ev) = lr.next_event() {
        let (data, opcode) = match ev {
            Ok(LinearReadEvent::ReadRequest(n)) => {
                let got = src.read(lr.insert(n)).map_err(|e| BagError::io(input, e))?;
                lr.notify_read(got);
                continue;
            }
            Ok(LinearReadEvent::Record { data, opcode }) => (data, opcode),
            Err(e) => {
                report.stopped_at = Some(e.to_string());
                break;
            }
        };
        let rec = match mcap::parse_record(opcode, data) {
            Ok(r) => r,
            Err(e) => {
                report.stopped_at = Some(format!("bad record (opcode {opcode:#04x}): {e}"));
                break;
            }
        };
        if let Record::Header(h) = &rec {
            if writer.is_none() {
                report.profile = h.profile.clone();
                writer = Some(mk(&h.profile, &h.library, out.take().expect("once"))?);
            }
            continue;
        }
        if matches!(rec, Record::DataEnd(_)) {
            saw_data_end = true;
            break;
        }
        let w = match writer.as_mut() {
            Some(w) => w,
            None => {
                writer = Some(mk(
                    ROS2_PROFILE,
                    "symtrack recover",
                    out.take().expect("once"),
                )?);
                writer.as_mut().expect("just set")
            }
        };
        let err = |e| BagError::mcap(tmp, e);
        match rec {
            Record::Schema { header, data } => {
                let id = w
                    .add_schema(&header.name, &header.encoding, &data)
                    .map_err(err)?;
                schema_ids.insert(header.id, id);
                new_schemas.insert(id);
            }
            Record::Channel(c) => {
                let schema = if c.schema_id == 0 {
                    Some(0)
                } else {
                    schema_ids.get(&c.schema_id).copied()
                };
                let Some(schema) = schema else {
                    report.stopped_at = Some(format!(
                        "channel {} refers to unknown schema {}",
                        c.topic, c.schema_id
                    ));
                    break;
                };
                let id = w
                    .add_channel(schema, &c.topic, &c.message_encoding, &c.metadata)
                    .map_err(err)?;
                channel_ids.insert(c.id, id);
                new_channels.insert(id);
            }
            Record::Message { header, data } => {
                let Some(&channel_id) = channel_ids.get(&header.channel_id) else {
                    report.orphan_messages += 1;
                    continue;
                };
                w.write_to_known_channel(
                    &MessageHeader {
                        channel_id,
                        ..header
                    },
                    &data,
                )
                .map_err(err)?;
                report.messages += 1;
                let t = header.log_time;
                report.log_time_range = Some(
                    report
                        .log_time_range
                        .map_or((t, t), |(a, b)| (a.min(t), b.max(t))),
                );
            }
            Record::Attachment { header, data, .. } => {
                w.attach(&Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name,
                    media_type: header.media_type,
                    data,
                })
                .map_err(err)?;
                report.attachments += 1;
            }
            Record::Metadata(m) => {
                w.write_metadata(&m).map_err(err)?;
                report.metadata += 1;
            }
            _ => {} // chunks are expanded by the reader; indexes and statistics are rebuilt
        }
    }
    if !saw_data_end && report.stopped_at.is_none() {
        report.stopped_at =
            Some("end of file at a record boundary, before the data-end record".into());
    }
    let mut w = match writer {
        Some(w) => w,
        None => mk(ROS2_PROFILE, "symtrack recover", out.take().expect("once"))?,
    };
    w.finish().map_err(|e| BagError::mcap(tmp, e))?;
    let file = w
        .into_inner()
        .into_inner()
        .map_err(|e| BagError::io(tmp, e.into_error()))?;
    file.sync_all().map_err(|e| BagError::io(tmp, e))?;
    report.schemas = new_schemas.len();
    report.channels = new_channels.len();
    Ok(report)
}
