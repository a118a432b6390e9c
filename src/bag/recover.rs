//! [`recover`]: rewrites a damaged or unfinished MCAP file as a complete, indexed one holding
//! every message that could be verified.

use std::collections::HashMap;
use std::fs::{self, File};
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Record, op};
use mcap::{Attachment, WriteOptions, Writer};

use super::chunk::{chunk_records, plain_records};
use super::damage::{DamagedPart, MessagesLost, summary_line};
use super::error::BagError;
use super::record_guard;
use super::scan::{BlockKind, DEFAULT_MAX_RECORD_BYTES, FileBytes};
use super::verify::{CheckOptions, Checked, check_file};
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
    /// Largest record and uncompressed chunk accepted from the input (bytes); larger claims
    /// are damage. Default 256 MiB.
    pub max_record_bytes: u64,
    /// fsync the output before renaming it into place. Default true.
    pub sync: bool,
}

impl Default for RecoverOptions {
    fn default() -> Self {
        RecoverOptions {
            compression: BagCompression::Zstd,
            chunk_size_bytes: 1024 * 1024,
            overwrite: false,
            max_record_bytes: DEFAULT_MAX_RECORD_BYTES,
            sync: true,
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
    /// The input had a valid footer and summary (it was finished).
    pub input_was_finished: bool,
    /// MCAP profile copied from the input header (`ros2` if the header was unreadable).
    pub profile: String,
    /// Messages copied.
    pub messages: u64,
    /// Messages of the input not copied (damaged parts; see `damage`).
    pub messages_lost: MessagesLost,
    /// Messages copied from blocks without a CRC (chunks recording none, records outside
    /// chunks): they decoded, but nothing proves them unaltered.
    pub unverified_messages: u64,
    /// Chunks (and runs of records outside chunks) copied.
    pub blocks_copied: u64,
    /// Distinct schemas in the output.
    pub schemas: usize,
    /// Distinct channels in the output.
    pub channels: usize,
    /// Attachments copied.
    pub attachments: u64,
    /// Metadata records copied.
    pub metadata: u64,
    /// Messages dropped because their channel record was lost (included in `messages_lost`).
    pub orphan_messages: u64,
    /// First and last log time of the copied messages (ns).
    pub log_time_range: Option<(u64, u64)>,
    /// One line on the damage (`None`: the input was intact).
    pub stopped_at: Option<String>,
    /// Every damaged part of the input, file order.
    pub damage: Vec<DamagedPart>,
    /// Input size (bytes).
    pub input_bytes: u64,
    /// Output size (bytes).
    pub output_bytes: u64,
}

impl std::fmt::Display for RecoverReport {
    /// A few lines for a CLI: what was read, what was written, each damaged part.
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
        if self.damage.is_empty() {
            return write!(f, "\nread to the end of the data section, no damage");
        }
        write!(
            f,
            "\nsaved {} messages, {} ({} damaged part{})",
            self.messages,
            self.messages_lost,
            self.damage.len(),
            if self.damage.len() == 1 { "" } else { "s" }
        )?;
        if self.unverified_messages > 0 {
            write!(
                f,
                "; {} saved messages come from blocks without CRC (unverified)",
                self.unverified_messages
            )?;
        }
        for d in &self.damage {
            write!(f, "\ndamaged: {d}")?;
        }
        Ok(())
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

/// Writes every intact message of `input` into a new, finished MCAP at `output` (summary,
/// chunk/attachment/metadata indexes, statistics), wherever in the input the damage is.
///
/// The input is checked first (`super::verify`, the same check [`super::BagReader`] makes,
/// CRCs always on): every chunk that decodes with a matching CRC is copied — chunks before and
/// after damage alike — and a chunk whose CRC fails is dropped whole and reported, never
/// rewritten with a fresh CRC (which would make the damage undetectable). Chunks recording no
/// CRC and records outside chunks are copied if they decode and counted as unverified. Every
/// schema and channel (with its metadata), every message (log time, publish time, sequence
/// kept), attachment (its CRC checked) and metadata record is written; the header's profile
/// and library are kept. Memory: one input chunk at a time.
///
/// The output is written to a temporary file next to `output` and renamed when complete;
/// `output` must differ from `input` and must not exist unless [`RecoverOptions::overwrite`].
/// A report with `messages == 0` means nothing was saved (the output is a valid, empty bag;
/// the CLI treats that as a failure).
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
    let file_name = output.file_name().ok_or(BagError::Refused(
        output.to_path_buf(),
        "output has no file name",
    ))?;
    let check = CheckOptions {
        check_crc: true,
        limit: opts.max_record_bytes,
    };
    let checked = check_file(input, check)?;
    let tmp = output.with_file_name(format!(".{}.recover-tmp", file_name.to_string_lossy()));
    let mut report = match copy(input, &checked, &tmp, opts) {
        Ok(r) => r,
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            return Err(e);
        }
    };
    fs::rename(&tmp, output).map_err(|e| BagError::io(output, e))?;
    report.input = input.to_path_buf();
    report.output = output.to_path_buf();
    report.input_bytes = input_bytes;
    report.output_bytes = fs::metadata(output)
        .map_err(|e| BagError::io(output, e))?
        .len();
    Ok(report)
}

type Out = Writer<BufWriter<File>>;

/// Output ids of the input's schemas and channels, added on first use.
struct Ids<'a> {
    checked: &'a Checked,
    schemas: HashMap<u16, u16>,
    channels: HashMap<u16, u16>,
}

impl Ids<'_> {
    fn channel(&mut self, w: &mut Out, id: u16) -> Result<Option<u16>, mcap::McapError> {
        if let Some(&o) = self.channels.get(&id) {
            return Ok(Some(o));
        }
        let Some(c) = self.checked.channels.get(&id) else {
            return Ok(None);
        };
        let schema = match self.checked.schemas.get(&c.schema_id) {
            Some((h, data)) if c.schema_id != 0 => match self.schemas.get(&c.schema_id) {
                Some(&s) => s,
                None => {
                    let s = w.add_schema(&h.name, &h.encoding, data)?;
                    self.schemas.insert(c.schema_id, s);
                    s
                }
            },
            _ => 0,
        };
        let o = w.add_channel(schema, &c.topic, &c.message_encoding, &c.metadata)?;
        self.channels.insert(id, o);
        Ok(Some(o))
    }
}

fn copy(
    input: &Path,
    checked: &Checked,
    tmp: &Path,
    opts: &RecoverOptions,
) -> Result<RecoverReport, BagError> {
    let (profile, library) = match &checked.layout.header {
        Some(h) => (h.profile.clone(), h.library.clone()),
        None => (ROS2_PROFILE.to_string(), "symtrack recover".to_string()),
    };
    let out = File::create(tmp).map_err(|e| BagError::io(tmp, e))?;
    let mcap_err = |e| BagError::mcap(tmp, e);
    let mut w = WriteOptions::new()
        .profile(&profile)
        .library(&library)
        .compression(opts.compression.to_mcap())
        .chunk_size(Some(opts.chunk_size_bytes))
        .create(BufWriter::new(out))
        .map_err(mcap_err)?;
    let mut ids = Ids {
        checked,
        schemas: HashMap::new(),
        channels: HashMap::new(),
    };
    for id in checked.channels.keys() {
        ids.channel(&mut w, *id).map_err(mcap_err)?;
    }
    let mut report = RecoverReport {
        input: PathBuf::new(),
        output: PathBuf::new(),
        input_was_finished: checked.layout.finished,
        profile,
        messages: 0,
        messages_lost: checked.parts.iter().map(|p| p.lost).sum(),
        unverified_messages: 0,
        blocks_copied: 0,
        schemas: 0,
        channels: 0,
        attachments: 0,
        metadata: 0,
        orphan_messages: 0,
        log_time_range: None,
        stopped_at: (!checked.parts.is_empty()).then(|| summary_line(&checked.parts)),
        damage: checked.parts.clone(),
        input_bytes: 0,
        output_bytes: 0,
    };
    let mut fb = FileBytes::open(input)?;
    // Blocks in file order: readable message blocks and attachments/metadata.
    let mut order: Vec<(usize, Option<usize>)> = checked
        .readable
        .iter()
        .enumerate()
        .map(|(i, r)| (r.block, Some(i)))
        .chain(checked.extras.iter().map(|b| (*b, None)))
        .collect();
    order.sort();
    for (b, readable) in order {
        let block = &checked.layout.blocks[b];
        let Some(ri) = readable else {
            let body = fb
                .read_vec(block.offset + 9, block.length - 9)
                .map_err(|e| BagError::io(input, e))?;
            let opcode = match block.kind {
                BlockKind::Attachment => op::ATTACHMENT,
                _ => op::METADATA,
            };
            match record_guard::parse(opcode, &body) {
                Ok(Record::Attachment { header, data, .. }) => {
                    w.attach(&Attachment {
                        log_time: header.log_time,
                        create_time: header.create_time,
                        name: header.name,
                        media_type: header.media_type,
                        data,
                    })
                    .map_err(mcap_err)?;
                    report.attachments += 1;
                }
                Ok(Record::Metadata(m)) => {
                    w.write_metadata(&m).map_err(mcap_err)?;
                    report.metadata += 1;
                }
                _ => {
                    return Err(BagError::ReadFailed {
                        path: input.to_path_buf(),
                        offset: block.offset,
                        error: "record no longer parses".into(),
                    });
                }
            }
            continue;
        };
        let r = &checked.readable[ri];
        // The records of a chunk are collected first and written only once the whole chunk
        // has decoded again with its CRC: nothing of a chunk that fails now reaches the output.
        let take = r.take_records.unwrap_or(u64::MAX);
        let mut records: Vec<(MessageHeader, Vec<u8>)> = Vec::new();
        let mut n = 0u64;
        const ENOUGH: &str = "\0enough";
        let mut f = |opcode: u8, body: &[u8]| -> Result<(), String> {
            if n >= take {
                return Err(ENOUGH.into());
            }
            n += 1;
            if opcode == op::MESSAGE
                && let Record::Message { header, data } = record_guard::parse(opcode, body)?
            {
                records.push((header, data.into_owned()));
            }
            Ok(())
        };
        let res = match &block.kind {
            BlockKind::Chunk(loc) => chunk_records(
                &mut fb,
                loc,
                &loc.sizes[r.sizes],
                true,
                opts.max_record_bytes,
                &mut f,
            ),
            _ => plain_records(&mut fb, block.offset, block.length, &mut f),
        };
        if let Err(e) = res
            && e != ENOUGH
            && r.take_records.is_none_or(|t| n < t)
        {
            return Err(BagError::ReadFailed {
                path: input.to_path_buf(),
                offset: block.offset,
                error: e,
            });
        }
        let mut copied = 0u64;
        for (header, data) in records {
            let Some(channel_id) = ids.channel(&mut w, header.channel_id).map_err(mcap_err)? else {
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
            .map_err(mcap_err)?;
            copied += 1;
            let t = header.log_time;
            report.log_time_range = Some(
                report
                    .log_time_range
                    .map_or((t, t), |(a, b)| (a.min(t), b.max(t))),
            );
        }
        report.messages += copied;
        report.blocks_copied += 1;
        if !r.verified {
            report.unverified_messages += copied;
        }
    }
    w.finish().map_err(mcap_err)?;
    let file = w
        .into_inner()
        .into_inner()
        .map_err(|e| BagError::io(tmp, e.into_error()))?;
    if opts.sync {
        file.sync_all().map_err(|e| BagError::io(tmp, e))?;
    }
    let distinct =
        |m: &HashMap<u16, u16>| m.values().collect::<std::collections::HashSet<_>>().len();
    report.schemas = distinct(&ids.schemas);
    report.channels = distinct(&ids.channels);
    Ok(report)
}
