//! Verifying every block of a scanned file before any message is handed out.
//!
//! [`check_file`] scans the file ([`super::scan`]), then decodes every chunk once: a chunk is
//! *readable* if it decodes completely and its CRC matches (when it records one and CRCs are
//! checked). A chunk whose sizes the scan had to correct, or whose header and summary index
//! disagree, is tried with each variant; whichever decodes with a matching CRC is used, so a
//! repair can never let altered data through. Messages are counted, their channels and log
//! times noted, and every part that cannot be read is reported with the messages it held
//! (from the message index records that follow the chunk when present, else the messages
//! the failed decode saw).
//!
//! What counts as verified: only the chunk CRC (CRC-32 of the uncompressed records) proves a
//! chunk intact, and it covers the chunk as a whole, so a chunk whose CRC fails is dropped
//! whole — no message of it can be told apart from an altered one (a flipped sample decodes
//! fine). A chunk that records no CRC (0), or any chunk when CRCs are not checked, cannot be
//! verified at all: it is read if it decodes, and if it fails part-way the records before the
//! failure are kept (they decoded; nothing better is known). Records outside chunks have no
//! CRC either. Both are counted as *unverified*.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use mcap::records::{Channel, Record, SchemaHeader, op};

use super::chunk::{chunk_records, plain_records};
use super::damage::{DamagedPart, MessagesLost};
use super::error::BagError;
use super::record_guard;
use super::scan::{BlockKind, FileBytes, Layout, scan};

/// Largest expansion of compressed chunk data (uncompressed / compressed bytes): zstd's
/// densest block is an RLE block, 4 bytes for 128 KiB (32768:1); LZ4 stays below 256:1. A
/// chunk claiming more cannot be right, and the claim bounds what its decoder may buffer, so
/// a few hostile bytes cannot make it reserve up to the record limit.
const MAX_EXPANSION: u64 = 32768;

/// How to check.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CheckOptions {
    /// Check chunk CRCs.
    pub check_crc: bool,
    /// Largest record or uncompressed chunk accepted (bytes).
    pub limit: u64,
}

/// A block whose records can be read.
#[derive(Clone, Debug)]
pub(crate) struct Readable {
    /// Index in [`Layout::blocks`].
    pub block: usize,
    /// Size variant that decoded (chunks).
    pub sizes: usize,
    /// Read only this many records (the decodable prefix of an unverified chunk).
    pub take_records: Option<u64>,
    /// Messages on known channels.
    pub messages: u64,
    /// Messages per channel id (all, known or not).
    pub per_channel: BTreeMap<u16, u64>,
    /// First and last log time of its messages (ns).
    pub log_range: Option<(u64, u64)>,
    /// Its CRC was checked and matched.
    pub verified: bool,
}

/// A file after [`check_file`].
#[derive(Clone, Debug)]
pub(crate) struct Checked {
    /// The scan.
    pub layout: Layout,
    /// Readable message blocks (chunks, records outside chunks), file order.
    pub readable: Vec<Readable>,
    /// Readable attachment and metadata blocks (indexes in [`Layout::blocks`]).
    pub extras: Vec<usize>,
    /// Schemas: from readable blocks, then the summary.
    pub schemas: HashMap<u16, (SchemaHeader, Vec<u8>)>,
    /// Channels: from readable blocks, then the summary.
    pub channels: BTreeMap<u16, Channel>,
    /// Every damaged part (scan and verification), file order.
    pub parts: Vec<DamagedPart>,
    /// Readable messages on known channels.
    pub messages: u64,
    /// Readable blocks that carry no checked CRC, and their messages.
    pub unverified: (u64, u64),
}

/// What one decode saw.
#[derive(Default)]
struct Seen {
    records: u64,
    messages: u64,
    per_channel: BTreeMap<u16, u64>,
    log_range: Option<(u64, u64)>,
    schemas: Vec<(SchemaHeader, Vec<u8>)>,
    channels: Vec<Channel>,
}

impl Seen {
    fn record(&mut self, opcode: u8, body: &[u8]) -> Result<(), String> {
        match opcode {
            op::MESSAGE | op::SCHEMA | op::CHANNEL => {}
            _ => {
                self.records += 1;
                return Ok(());
            }
        }
        match record_guard::parse(opcode, body)
            .map_err(|e| format!("record {opcode:#04x} #{}: {e}", self.records))?
        {
            Record::Message { header, .. } => {
                self.messages += 1;
                *self.per_channel.entry(header.channel_id).or_default() += 1;
                let t = header.log_time;
                self.log_range = Some(self.log_range.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
            }
            Record::Schema { header, data } => self.schemas.push((header, data.into_owned())),
            Record::Channel(c) => self.channels.push(c),
            _ => {}
        }
        self.records += 1;
        Ok(())
    }
}

/// Messages lost in a chunk that failed, `kept` of which were salvaged: the failed decode saw
/// `seen` messages, its message index records (not CRC-protected) list `indexed` (`None`
/// also when one of them is inconsistent). The count is exact only when the index lists at
/// least what the decode saw. Otherwise (no index, or an index that cannot be right) what the
/// decode saw is a lower bound only for a chunk `cut_short` (a crash: the bytes before the cut
/// are the writer's, a decode that stops there saw only part of the chunk); in a chunk whose
/// data was altered the decode's records are altered bytes too — fuzzing found a channel
/// record whose opcode became a message's, "at least 1 lost" from a chunk that held none — so
/// the count is unknown (the report's text then gives the decode's figure).
fn lost_of(indexed: Option<u64>, seen: u64, kept: u64, cut_short: bool) -> MessagesLost {
    let n = match indexed {
        Some(n) if n >= seen => MessagesLost::exact(n),
        _ if cut_short => MessagesLost::at_least(seen),
        Some(n) => MessagesLost::at_least(n),
        None => MessagesLost::UNKNOWN,
    };
    MessagesLost {
        at_least: n.at_least.saturating_sub(kept),
        ..n
    }
}

/// Scans and verifies `path` (see the module doc).
pub(crate) fn check_file(path: &Path, opts: CheckOptions) -> Result<Checked, BagError> {
    let layout = scan(path, opts.limit)?;
    let mut fb = FileBytes::open(path)?;
    let mut parts = layout.parts.clone();
    let mut readable = Vec::new();
    let mut extras = Vec::new();
    let mut schemas: HashMap<u16, (SchemaHeader, Vec<u8>)> = HashMap::new();
    let mut channels: BTreeMap<u16, Channel> = BTreeMap::new();
    // Definitions parsed from chunks that failed their CRC: a last resort (see below).
    let mut fallback: Vec<(u64, Vec<(SchemaHeader, Vec<u8>)>, Vec<Channel>)> = Vec::new();
    let mut keep = |seen: &mut Seen| {
        for (h, d) in seen.schemas.drain(..) {
            schemas.entry(h.id).or_insert((h, d));
        }
        for c in seen.channels.drain(..) {
            channels.entry(c.id).or_insert(c);
        }
    };
    // End of the last chunk that decoded: blocks inside it are its own records misread as
    // top-level ones (a wrong size field made the walk step into it) and are dropped.
    let mut covered_until = 0u64;
    for (i, block) in layout.blocks.iter().enumerate() {
        if block.offset < covered_until {
            continue;
        }
        match &block.kind {
            BlockKind::Chunk(loc) => {
                let mut first: Option<(String, Seen)> = None;
                let mut ok = None;
                for (v, sizes) in loc.sizes.iter().enumerate() {
                    let mut seen = Seen::default();
                    let r: Result<(), String> = if sizes.uncompressed_size > opts.limit {
                        Err(format!(
                            "claims {} bytes uncompressed, over the {}-byte record limit",
                            sizes.uncompressed_size, opts.limit
                        ))
                    } else if !sizes.compression.is_empty()
                        && sizes.uncompressed_size
                            > sizes
                                .compressed_size
                                .saturating_mul(MAX_EXPANSION)
                                .max(4096)
                    {
                        Err(format!(
                            "claims {} bytes uncompressed from {} compressed bytes, more than \
                             any {} data expands to",
                            sizes.uncompressed_size, sizes.compressed_size, sizes.compression
                        ))
                    } else if sizes.uncompressed_size == 0
                        && !sizes.compression.is_empty()
                        && sizes.compressed_size > 64
                    {
                        Err(format!(
                            "claims 0 bytes uncompressed for {} compressed bytes",
                            sizes.compressed_size
                        ))
                    } else if loc
                        .data_offset
                        .checked_add(sizes.compressed_size)
                        .is_none_or(|e| e > layout.file_bytes)
                    {
                        Err(format!(
                            "claims {} compressed bytes, past the end of the file",
                            sizes.compressed_size
                        ))
                    } else {
                        chunk_records(
                            &mut fb,
                            loc,
                            sizes,
                            opts.check_crc,
                            opts.limit,
                            &mut |o, b| seen.record(o, b),
                        )
                    };
                    match r {
                        Ok(()) => {
                            ok = Some((v, seen));
                            break;
                        }
                        Err(e) => {
                            if first.is_none() {
                                let m = if loc.sizes.len() > 1 {
                                    format!("{e} ({} sizes)", sizes.source)
                                } else {
                                    e
                                };
                                first = Some((m, seen));
                            }
                        }
                    }
                }
                let claimed = (loc.log_time.0 <= loc.log_time.1).then_some(loc.log_time);
                let verified = opts.check_crc && loc.crc != 0;
                if let Some((v, mut seen)) = ok {
                    let sizes = &loc.sizes[v];
                    // (A chunk cut short read with "all the bytes left" has no known end.)
                    if sizes.source != "bytes left in the file" {
                        covered_until = loc.data_offset.saturating_add(sizes.compressed_size);
                    }
                    // Size copies that disagree are reported even when the first one
                    // worked: other readers may trust the wrong copy.
                    let disagree = |a: &super::scan::ChunkSizes, b: &super::scan::ChunkSizes| {
                        format!(
                            "{} sizes (compressed {}, uncompressed {}) disagree with the {}'s \
                             (compressed {}, uncompressed {}); read with the {}'s",
                            a.source,
                            a.compressed_size,
                            a.uncompressed_size,
                            b.source,
                            b.compressed_size,
                            b.uncompressed_size,
                            sizes.source
                        )
                    };
                    let mut notes: Vec<String> = Vec::new();
                    if v == 0
                        && let Some(n) = &loc.repair_note
                    {
                        notes.push(n.clone());
                    }
                    if let Some(other) = loc.sizes.get(if v == 0 { 1 } else { 0 }) {
                        notes.push(disagree(&loc.sizes[0], if v == 0 { other } else { sizes }));
                    }
                    let note = (!notes.is_empty()).then(|| notes.join("; "));
                    if let Some(n) = note {
                        parts.push(DamagedPart {
                            offset: block.offset,
                            length: None,
                            what: format!(
                                "{n}{}",
                                if verified {
                                    "; chunk CRC verified"
                                } else {
                                    "; chunk has no CRC (unverified)"
                                }
                            ),
                            lost: MessagesLost::NONE,
                            log_time_ns: claimed,
                        });
                    }
                    // A chunk that claimed to run past the end of the file but decoded
                    // completely from the bytes after its header was not cut short: its true
                    // end is unknown, so what lies between it and the next block was not
                    // walked (fuzzing: a chunk there, missed by the search, lost unreported).
                    if sizes.source == "bytes left in the file"
                        && let Some(b) = layout.blocks.iter().find(|b| b.offset > block.offset)
                    {
                        parts.push(DamagedPart {
                            offset: block.offset,
                            length: Some(b.offset - block.offset),
                            what: format!(
                                "chunk claims more bytes than the file holds but decoded \
                                 completely from those after its header; its true end is \
                                 unknown, and the bytes up to the next block (offset {}) were \
                                 not read",
                                b.offset
                            ),
                            lost: MessagesLost::UNKNOWN,
                            log_time_ns: None,
                        });
                    }
                    keep(&mut seen);
                    readable.push(Readable {
                        block: i,
                        sizes: v,
                        take_records: None,
                        messages: seen.messages,
                        per_channel: seen.per_channel,
                        log_range: seen.log_range,
                        verified,
                    });
                    continue;
                }
                let (err, mut seen) =
                    first.unwrap_or_else(|| ("no usable sizes".into(), Seen::default()));
                let cut = loc.repair_note.as_deref().filter(|_| loc.cut_short);
                let what = match cut {
                    Some(c) => format!("{c}; skipped ({err})"),
                    None => format!("chunk skipped: {err}"),
                };
                if verified && (!seen.schemas.is_empty() || !seen.channels.is_empty()) {
                    fallback.push((
                        block.offset,
                        std::mem::take(&mut seen.schemas),
                        std::mem::take(&mut seen.channels),
                    ));
                }
                // An unverifiable chunk keeps the records it decoded before failing.
                let salvage = !verified && seen.messages > 0;
                let kept = if salvage { seen.messages } else { 0 };
                parts.push(DamagedPart {
                    offset: block.offset,
                    length: Some(block.length),
                    what: if salvage {
                        format!(
                            "{what}; the {kept} messages before the failure were kept (no CRC: unverified)"
                        )
                    } else if !loc.cut_short
                        && block
                            .indexed_messages
                            .filter(|_| !block.index_damaged)
                            .is_none()
                        && seen.messages > 0
                    {
                        format!(
                            "{what}; its damaged data decodes to {} message{} (a count that \
                             cannot be trusted)",
                            seen.messages,
                            if seen.messages == 1 { "" } else { "s" }
                        )
                    } else {
                        what
                    },
                    lost: lost_of(
                        block.indexed_messages.filter(|_| !block.index_damaged),
                        seen.messages,
                        kept,
                        loc.cut_short,
                    ),
                    log_time_ns: claimed.or(seen.log_range),
                });
                if salvage {
                    keep(&mut seen);
                    readable.push(Readable {
                        block: i,
                        sizes: 0,
                        take_records: Some(seen.records),
                        messages: seen.messages,
                        per_channel: seen.per_channel,
                        log_range: seen.log_range,
                        verified: false,
                    });
                }
            }
            BlockKind::Plain => {
                let mut seen = Seen::default();
                let r = plain_records(&mut fb, block.offset, block.length, &mut |o, b| {
                    seen.record(o, b)
                });
                if let Err(e) = &r {
                    parts.push(DamagedPart {
                        offset: block.offset,
                        length: Some(block.length),
                        what: format!(
                            "records outside chunks: {e}; the {} messages before it were kept",
                            seen.messages
                        ),
                        lost: MessagesLost::UNKNOWN,
                        log_time_ns: seen.log_range,
                    });
                }
                keep(&mut seen);
                readable.push(Readable {
                    block: i,
                    sizes: 0,
                    take_records: r.is_err().then_some(seen.records),
                    messages: seen.messages,
                    per_channel: seen.per_channel,
                    log_range: seen.log_range,
                    verified: false,
                });
            }
            BlockKind::Attachment | BlockKind::Metadata => {
                let opcode = if matches!(block.kind, BlockKind::Attachment) {
                    op::ATTACHMENT
                } else {
                    op::METADATA
                };
                let r = if block.length - 9 > opts.limit {
                    Err(format!(
                        "{} bytes, over the {}-byte record limit",
                        block.length - 9,
                        opts.limit
                    ))
                } else {
                    fb.read_vec(block.offset + 9, block.length - 9)
                        .map_err(|e| e.to_string())
                        .and_then(|b| record_guard::parse(opcode, &b).map(|_| ()))
                };
                match r {
                    Ok(()) => extras.push(i),
                    Err(e) => parts.push(DamagedPart {
                        offset: block.offset,
                        length: Some(block.length),
                        what: format!(
                            "{} record skipped: {e}",
                            if opcode == op::ATTACHMENT {
                                "attachment"
                            } else {
                                "metadata"
                            }
                        ),
                        lost: MessagesLost::NONE,
                        log_time_ns: None,
                    }),
                }
            }
        }
    }
    if let Some(s) = &layout.summary {
        for (id, sc) in &s.schemas {
            schemas.entry(*id).or_insert_with(|| sc.clone());
        }
        for (id, c) in &s.channels {
            channels.entry(*id).or_insert_with(|| c.clone());
        }
    }
    // Messages of intact chunks whose channel is defined only in a damaged place (a chunk that
    // failed its CRC — typically the first one, which holds every definition — or a summary
    // that failed its CRC) would otherwise all be lost. The definition is used, reported, and
    // the messages on it count as unverified (the topic or type could be the altered bytes).
    let used: std::collections::BTreeSet<u16> = readable
        .iter()
        .flat_map(|r| r.per_channel.keys().copied())
        .collect();
    let mut unverified_channels: std::collections::BTreeSet<u16> = Default::default();
    let sources = fallback
        .iter()
        .map(|(o, s, c)| (Some(*o), s.clone(), c.clone()))
        .chain(layout.unverified_summary.iter().map(|s| {
            (
                None,
                s.schemas.values().cloned().collect(),
                s.channels.values().cloned().collect(),
            )
        }));
    for (offset, fschemas, fchannels) in sources {
        for c in fchannels {
            if !used.contains(&c.id) || channels.contains_key(&c.id) {
                continue;
            }
            let schema = (c.schema_id != 0 && !schemas.contains_key(&c.schema_id))
                .then(|| fschemas.iter().find(|(h, _)| h.id == c.schema_id))
                .flatten();
            if let Some((h, d)) = schema {
                schemas.insert(h.id, (h.clone(), d.clone()));
            }
            parts.push(DamagedPart {
                offset: offset.unwrap_or(layout.file_bytes),
                length: None,
                what: format!(
                    "channel {} ({}) is defined only in {}: that definition is used, its \
                     messages are unverified",
                    c.id,
                    c.topic,
                    match offset {
                        Some(o) => format!("the damaged chunk at offset {o}"),
                        None => "the summary that failed its CRC".into(),
                    }
                ),
                lost: MessagesLost::NONE,
                log_time_ns: None,
            });
            unverified_channels.insert(c.id);
            channels.insert(c.id, c);
        }
    }
    // Messages whose channel record was lost cannot be attributed to a topic.
    let mut orphans: BTreeMap<u16, (u64, u64)> = BTreeMap::new();
    let mut messages = 0;
    let mut unverified = (0, 0);
    for r in &mut readable {
        let known: u64 = r
            .per_channel
            .iter()
            .filter(|(id, _)| channels.contains_key(id))
            .map(|(_, n)| n)
            .sum();
        for (id, n) in r
            .per_channel
            .iter()
            .filter(|(id, _)| !channels.contains_key(id))
        {
            let e = orphans
                .entry(*id)
                .or_insert((layout.blocks[r.block].offset, 0));
            e.1 += n;
        }
        r.messages = known;
        messages += known;
        let on_unverified: u64 = r
            .per_channel
            .iter()
            .filter(|(id, _)| unverified_channels.contains(id))
            .map(|(_, n)| n)
            .sum();
        if !r.verified {
            unverified.0 += 1;
            unverified.1 += known;
        } else {
            unverified.1 += on_unverified;
        }
    }
    for (id, (offset, n)) in orphans {
        parts.push(DamagedPart {
            offset,
            length: None,
            what: format!("messages on channel {id}, whose channel record is missing, skipped"),
            lost: MessagesLost::exact(n),
            log_time_ns: None,
        });
    }
    for c in channels.values() {
        if c.schema_id != 0 && !schemas.contains_key(&c.schema_id) {
            parts.push(DamagedPart {
                offset: 0,
                length: None,
                what: format!(
                    "channel {} refers to schema {}, which is missing: its messages have no type",
                    c.topic, c.schema_id
                ),
                lost: MessagesLost::NONE,
                log_time_ns: None,
            });
        }
    }
    // The summary's statistics (when usable) say how many messages the file held: anything
    // not read and not reported lost above is reported here, so no loss goes unmentioned.
    if let Some(st) = layout.summary.as_ref().and_then(|s| s.statistics.as_ref()) {
        let seen = messages;
        let lost: MessagesLost = parts.iter().map(|p| p.lost).sum();
        let accounted = seen.saturating_add(lost.at_least);
        if st.message_count > accounted {
            parts.push(DamagedPart {
                offset: layout.file_bytes,
                length: None,
                what: format!(
                    "the summary's statistics count {} messages; {seen} were found and {} are \
                     reported lost above",
                    st.message_count, lost.at_least
                ),
                // The statistics are not CRC-protected on their own: the count is in the text.
                lost: MessagesLost::UNKNOWN,
                log_time_ns: None,
            });
        }
    }
    parts.sort_by_key(|p| p.offset);
    Ok(Checked {
        layout,
        readable,
        extras,
        schemas,
        channels,
        parts,
        messages,
        unverified,
    })
}
