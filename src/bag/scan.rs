//! Record-level map of an MCAP file that trusts no length it has not checked.
//!
//! [`scan`] reads the start magic, the header record, the footer and the summary section, then
//! walks the data section record by record reading only record headers (and chunk headers):
//! every length is checked against the bytes left in the file before anything is read or
//! allocated. Where the walk meets a record that cannot be right (unknown opcode, a length
//! past the end, a chunk whose header contradicts its record) it reports the part and searches
//! forward for the next plausible chunk record, so intact chunks after damage are still found;
//! chunks the summary's chunk index lists but the walk missed are added too. The result is a
//! [`Layout`]: blocks to decode (chunks, runs of records outside chunks, attachments, metadata)
//! and the structural damage found. Chunk contents are verified later ([`super::verify`]).

use std::collections::{BTreeSet, HashMap};
use std::fs::File;
use std::io::{self, Read, Seek, SeekFrom};
use std::path::Path;

use mcap::MAGIC;
use mcap::records::{ChunkIndex, Header, Record, SchemaHeader, Statistics, op};

use super::damage::{DamagedPart, MessagesLost};
use super::error::BagError;
use super::record_guard;

/// Default bound on any one record (and on a chunk's uncompressed size): 256 MiB. Records
/// claiming more are refused before anything is allocated ([`super::ReadOptions`]).
pub const DEFAULT_MAX_RECORD_BYTES: u64 = 256 << 20;

/// Bytes of the fixed part of a chunk header (times, uncompressed size and CRC, compression
/// string length, compressed size), without the compression string.
const CHUNK_FIXED: u64 = 8 + 8 + 8 + 4 + 4 + 8;
/// Longest compression string accepted when searching for chunks ("zstd").
const MAX_KNOWN_COMPRESSION: u32 = 4;
/// Runs of records outside chunks are cut into blocks of at most this many bytes (or one
/// record), so reading them needs bounded memory.
const PLAIN_BLOCK_BYTES: u64 = 4 << 20;
/// Footer record: opcode, length, summary start, summary offset start, summary CRC.
const FOOTER_RECORD: u64 = 1 + 8 + 8 + 8 + 4;

/// A chunk header's size fields: how to decode the chunk's records.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct ChunkSizes {
    /// Compression (`""`, `zstd`, `lz4`).
    pub compression: String,
    /// Compressed bytes of the records field.
    pub compressed_size: u64,
    /// Uncompressed bytes of the records field.
    pub uncompressed_size: u64,
    /// Where these sizes come from (for reports).
    pub source: &'static str,
}

/// A chunk record found in the file.
#[derive(Clone, Debug)]
pub(crate) struct ChunkLoc {
    /// File offset of the first compressed byte.
    pub data_offset: u64,
    /// Log-time range in the header (unverified).
    pub log_time: (u64, u64),
    /// CRC-32 of the uncompressed records (0: none recorded).
    pub crc: u32,
    /// Size variants to try, best first: the header's (corrected by the record length if
    /// they disagree), then the summary index's if it differs.
    pub sizes: Vec<ChunkSizes>,
    /// The compressed data runs past the end of the file (a chunk cut short).
    pub cut_short: bool,
    /// Why the size fields were corrected (reported if the chunk then verifies).
    pub repair_note: Option<String>,
}

/// What a block holds.
#[derive(Clone, Debug)]
pub(crate) enum BlockKind {
    /// A chunk record.
    Chunk(ChunkLoc),
    /// Schema, channel and message records outside chunks, back to back.
    Plain,
    /// One attachment record.
    Attachment,
    /// One metadata record.
    Metadata,
}

/// A part of the data section to decode.
#[derive(Clone, Debug)]
pub(crate) struct Block {
    /// File offset of its first record's opcode.
    pub offset: u64,
    /// Bytes on disk (whole records).
    pub length: u64,
    /// Contents.
    pub kind: BlockKind,
    /// Messages the message index records after a chunk list for it.
    pub indexed_messages: Option<u64>,
    /// One of those message index records is inconsistent (its entry array does not fill
    /// the record exactly): `indexed_messages` is then not a count to rely on.
    pub index_damaged: bool,
}

/// The summary section, if it passed its CRC (when it has one) and parsed.
#[derive(Clone, Debug, Default)]
pub(crate) struct SummaryData {
    /// Schema records.
    pub schemas: HashMap<u16, (SchemaHeader, Vec<u8>)>,
    /// Channel records.
    pub channels: HashMap<u16, mcap::records::Channel>,
    /// Chunk index records.
    pub chunk_indexes: Vec<ChunkIndex>,
    /// Statistics record.
    pub statistics: Option<Statistics>,
}

/// Map of a file.
#[derive(Clone, Debug)]
pub(crate) struct Layout {
    /// File size (bytes).
    pub file_bytes: u64,
    /// Header record, if readable.
    pub header: Option<Header>,
    /// Blocks in file order.
    pub blocks: Vec<Block>,
    /// Summary, if usable.
    pub summary: Option<SummaryData>,
    /// A summary that parses but failed its CRC: its schema and channel records are a last
    /// resort for channels defined nowhere else ([`super::verify`]).
    pub unverified_summary: Option<SummaryData>,
    /// Footer and end magic present and consistent.
    pub finished: bool,
    /// Structural damage found (file order).
    pub parts: Vec<DamagedPart>,
}

/// Random-access reads with a small cache for the many short reads of the walk.
pub(crate) struct FileBytes {
    file: File,
    len: u64,
    win_start: u64,
    win: Vec<u8>,
}

const WINDOW: usize = 64 * 1024;

impl FileBytes {
    pub(crate) fn open(path: &Path) -> Result<FileBytes, BagError> {
        let file = File::open(path).map_err(|e| BagError::io(path, e))?;
        let len = file.metadata().map_err(|e| BagError::io(path, e))?.len();
        Ok(FileBytes {
            file,
            len,
            win_start: 0,
            win: Vec::new(),
        })
    }

    pub(crate) fn len(&self) -> u64 {
        self.len
    }

    /// Up to `n` bytes from `pos` (fewer at the end of the file); `n` ≤ 64 KiB is served from
    /// a cached window.
    pub(crate) fn get(&mut self, pos: u64, n: usize) -> io::Result<&[u8]> {
        let have = pos >= self.win_start
            && pos.saturating_add(n as u64) <= self.win_start + self.win.len() as u64;
        if !have {
            let want = n.max(WINDOW) as u64;
            let want = want.min(self.len.saturating_sub(pos)) as usize;
            self.win.clear();
            self.win.resize(want, 0);
            self.file.seek(SeekFrom::Start(pos))?;
            let mut got = 0;
            while got < want {
                match self.file.read(&mut self.win[got..])? {
                    0 => break,
                    k => got += k,
                }
            }
            self.win.truncate(got);
            self.win_start = pos;
        }
        let at = (pos - self.win_start) as usize;
        let end = (at + n).min(self.win.len());
        Ok(&self.win[at.min(end)..end])
    }

    /// Exactly `n` bytes from `pos` into a new buffer (caller bounds `n`).
    pub(crate) fn read_vec(&mut self, pos: u64, n: u64) -> io::Result<Vec<u8>> {
        if pos.checked_add(n).is_none_or(|e| e > self.len) {
            return Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                "read past the end of the file",
            ));
        }
        let mut v = vec![0; n as usize];
        self.file.seek(SeekFrom::Start(pos))?;
        self.file.read_exact(&mut v)?;
        Ok(v)
    }

    /// The file, positioned at `pos`, for streaming reads.
    pub(crate) fn file_at(&mut self, pos: u64) -> io::Result<&mut File> {
        self.file.seek(SeekFrom::Start(pos))?;
        Ok(&mut self.file)
    }
}

fn u64_le(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"))
}

fn u32_le(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"))
}

/// Opcodes a record of an MCAP file may have (spec: 0x01–0x0F defined, 0x80–0xFF private).
fn known_opcode(opcode: u8) -> bool {
    (op::HEADER..=op::DATA_END).contains(&opcode) || opcode >= 0x80
}

/// A chunk header parsed from the start of a chunk record, with its byte length.
struct RawChunkHeader {
    start: u64,
    end: u64,
    uncompressed_size: u64,
    crc: u32,
    compression: Result<String, String>,
    compressed_size: u64,
    header_len: u64,
    /// A repaired field (see [`Walker::chunk_header`]).
    note: Option<String>,
}

/// Human-readable description of the first bytes of a file that is not MCAP.
fn describe_start(b: &[u8]) -> String {
    const KNOWN: &[(&[u8], &str)] = &[
        (
            b"SQLite format 3\0",
            "an SQLite database (a rosbag2 .db3 bag?)",
        ),
        (b"\x7fELF", "an ELF executable"),
        (b"#ROSBAG", "a ROS 1 bag"),
        (b"PK\x03\x04", "a zip archive"),
        (b"\x1f\x8b", "a gzip file"),
        (b"\x28\xb5\x2f\xfd", "a zstd-compressed file"),
    ];
    for (magic, what) in KNOWN {
        if b.starts_with(magic) {
            return format!("it is {what}");
        }
    }
    let hex: Vec<String> = b.iter().take(8).map(|x| format!("{x:02x}")).collect();
    if b.len() < MAGIC.len() {
        format!(
            "{} bytes, shorter than the 8-byte MCAP magic{}",
            b.len(),
            if b.is_empty() {
                String::new()
            } else {
                format!(" (starts {})", hex.join(" "))
            }
        )
    } else {
        let text = b
            .iter()
            .take(64)
            .all(|c| c.is_ascii_graphic() || c.is_ascii_whitespace());
        format!(
            "it starts {} instead of the MCAP magic 89 4d 43 41 50 30 0d 0a{}",
            hex.join(" "),
            if text { " (text)" } else { "" }
        )
    }
}

struct Walker<'a> {
    fb: &'a mut FileBytes,
    limit: u64,
    parts: Vec<DamagedPart>,
    blocks: Vec<Block>,
    header: Option<Header>,
    /// Offsets of blocks already registered.
    offsets: BTreeSet<u64>,
    /// Skipped ranges `[a, b)` already reported.
    skipped: Vec<(u64, u64)>,
    /// Positions where the walk met a bad record (each triggers one backward search).
    bad: BTreeSet<u64>,
    /// The first record is the header with a damaged opcode byte ([`Walker::header_like`]).
    header_opcode_damaged: bool,
}

impl Walker<'_> {
    /// Opcode and length of the record at `pos` if at least 9 bytes remain before `end`.
    fn record_header(&mut self, pos: u64, end: u64) -> io::Result<Option<(u8, u64)>> {
        if end.saturating_sub(pos) < 9 {
            return Ok(None);
        }
        let b = self.fb.get(pos, 9)?;
        if b.len() < 9 {
            return Ok(None);
        }
        Ok(Some((b[0], u64_le(b, 1))))
    }

    /// Whether a record can start at `pos`: `pos == end`, or a known opcode whose length fits.
    fn plausible_next(&mut self, pos: u64, end: u64) -> io::Result<bool> {
        if pos == end {
            return Ok(true);
        }
        if pos > end {
            return Ok(false);
        }
        Ok(match self.record_header(pos, end)? {
            Some((opcode, len)) => known_opcode(opcode) && len <= end - pos - 9,
            None => false,
        })
    }

    /// The chunk header of the chunk record at `pos` (record length `len`), if its fixed
    /// fields and compression string lie inside the record and the file.
    /// The header of the chunk record at `pos`, read from the `room` bytes the file holds
    /// after the record's opcode and length. `len` is the record's length field: if the
    /// compression-name length is impossible, the known names are tried, and one is accepted
    /// if the sizes it implies add up to `len` exactly (the chunk CRC checks the rest).
    fn chunk_header(
        &mut self,
        pos: u64,
        room: u64,
        len: u64,
    ) -> io::Result<Option<RawChunkHeader>> {
        if room < CHUNK_FIXED {
            return Ok(None);
        }
        let b = self.fb.get(pos + 9, CHUNK_FIXED as usize + 64)?;
        if b.len() < 32 {
            return Ok(None);
        }
        let field = |b: &[u8], clen: usize| RawChunkHeader {
            start: u64_le(b, 0),
            end: u64_le(b, 8),
            uncompressed_size: u64_le(b, 16),
            crc: u32_le(b, 24),
            compression: Ok(String::new()),
            compressed_size: u64_le(b, 32 + clen),
            header_len: CHUNK_FIXED + clen as u64,
            note: None,
        };
        let clen = u32_le(b, 28) as u64;
        let header_len = CHUNK_FIXED + clen;
        let direct =
            (header_len <= room && clen <= 64 && b.len() >= header_len as usize).then(|| {
                let cbytes = &b[32..32 + clen as usize];
                let compression = String::from_utf8(cbytes.to_vec()).map_err(|_| {
                    let hex: Vec<String> = cbytes.iter().map(|x| format!("{x:02x}")).collect();
                    hex.join(" ")
                });
                RawChunkHeader {
                    compression,
                    ..field(b, clen as usize)
                }
            });
        // A possible name length whose sizes add up to the record length is taken as read;
        // otherwise a known name whose sizes do is preferred (fuzzing found a name length
        // damaged into 0, which reads as a valid uncompressed chunk with an absurd size, so
        // the chunk was not found and its messages were lost unreported).
        if let Some(h) = &direct
            && h.header_len.checked_add(h.compressed_size) == Some(len)
        {
            return Ok(direct);
        }
        for name in ["zstd", "lz4", ""] {
            let n = name.len();
            if b.len() >= 40 + n && &b[32..32 + n] == name.as_bytes() {
                let h = field(b, n);
                if h.header_len.checked_add(h.compressed_size) == Some(len) {
                    return Ok(Some(RawChunkHeader {
                        compression: Ok(name.to_string()),
                        note: Some(format!(
                            "compression-name length field ({clen}) damaged; read as {name:?}"
                        )),
                        ..h
                    }));
                }
            }
        }
        Ok(direct)
    }

    /// Whether a chunk record that the walk did not reach in sequence starts at `x`: a known
    /// compression, sizes that fit the record, the file and the record limit, and a record (or
    /// the end) right after it. Returns the record's true length (its length field, or the
    /// header's sizes if that field alone is wrong).
    fn chunk_candidate(&mut self, x: u64, end: u64) -> io::Result<Option<u64>> {
        let Some((opcode, len)) = self.record_header(x, end)? else {
            return Ok(None);
        };
        if opcode != op::CHUNK {
            return Ok(None);
        }
        let room = end - x - 9;
        let Some(h) = self.chunk_header(x, room, len)? else {
            return Ok(None);
        };
        let known = matches!(h.compression.as_deref(), Ok("" | "zstd" | "lz4"));
        if !known
            || h.header_len > CHUNK_FIXED + MAX_KNOWN_COMPRESSION as u64
            || h.start > h.end
            || (h.compression.as_deref() == Ok("") && h.uncompressed_size != h.compressed_size)
        {
            return Ok(None);
        }
        // A self-consistent chunk header is accepted as it is (random bytes pass these checks
        // with odds near 2^-64; the record after it may be damaged too), even if it claims
        // more than the record limit: it is a chunk, and the verifier reports it with the
        // messages its index lists (fuzzing found such a chunk passed over by the search and
        // its messages lost unreported). One whose length and sizes disagree needs a
        // plausible record right after it, and a size within the limit.
        let by_header = h.header_len.checked_add(h.compressed_size);
        if by_header == Some(len) && len <= room {
            return Ok(Some(len));
        }
        if h.uncompressed_size > self.limit {
            return Ok(None);
        }
        if len <= room
            && h.header_len <= len
            && self.plausible_next(x + 9 + len, end)?
            && by_header.is_some_and(|n| n <= room)
        {
            // Only the compressed-size field disagrees: the record length decides.
            return Ok(Some(len));
        }
        if let Some(n) = by_header
            && n <= room
            && self.plausible_next(x + 9 + n, end)?
        {
            return Ok(Some(n));
        }
        Ok(None)
    }

    /// Next offset in `[from, end)` where [`Self::chunk_candidate`] holds.
    fn resync(&mut self, from: u64, end: u64) -> io::Result<Option<u64>> {
        let mut pos = from;
        while pos < end {
            let n = (end - pos).min(WINDOW as u64) as usize;
            let hits: Vec<u64> = {
                let b = self.fb.get(pos, n)?;
                if b.is_empty() {
                    return Ok(None);
                }
                b.iter()
                    .enumerate()
                    .filter(|(_, c)| **c == op::CHUNK)
                    .map(|(i, _)| pos + i as u64)
                    .collect()
            };
            for x in hits {
                if !self.offsets.contains(&x) && self.chunk_candidate(x, end)?.is_some() {
                    return Ok(Some(x));
                }
            }
            pos += n as u64;
        }
        Ok(None)
    }

    fn skip(&mut self, from: u64, to: u64, what: String, lost: MessagesLost) {
        self.skipped.push((from, to));
        self.parts.push(DamagedPart {
            offset: from,
            length: (to > from).then_some(to - from),
            what,
            lost,
            log_time_ns: None,
        });
    }

    fn add_block(&mut self, b: Block) {
        if self.offsets.insert(b.offset) {
            self.blocks.push(b);
        }
    }

    /// A chunk record at `pos` with length field `len`. Returns where the next record starts,
    /// or `None` if the chunk is unusable (the caller resyncs). A chunk whose header sizes
    /// and record length agree is accepted as it is (its CRC is checked later); if they
    /// disagree, the one after which a record (or the end) follows wins, and the chunk keeps
    /// a note saying so.
    fn chunk(&mut self, pos: u64, len: u64, end: u64) -> io::Result<Option<u64>> {
        let room = end - pos - 9;
        // The header is read from what the file holds: the length field may be what is wrong.
        let Some(h) = self.chunk_header(pos, room, len)? else {
            return Ok(None);
        };
        let compression = match h.compression {
            Ok(c) => c,
            Err(hex) if len <= room && h.header_len <= len => {
                let next = pos + 9 + len;
                self.skip(
                    pos,
                    next,
                    format!("chunk with an unreadable compression name ({hex})"),
                    MessagesLost::UNKNOWN,
                );
                return Ok(Some(next));
            }
            Err(_) => return Ok(None),
        };
        let by_len = (len <= room && h.header_len <= len).then_some(len);
        let by_header = h
            .header_len
            .checked_add(h.compressed_size)
            .filter(|n| *n <= room);
        // If both ends look plausible, the record length wins: the records inside an
        // uncompressed chunk look like records too, so a wrong compressed size can point at
        // a plausible "next record" inside the chunk, while a wrong record length rarely
        // lands on one by chance.
        // When both do, but only the header's sizes end where a chunk is followed in files
        // as written (a message index, a chunk, the data end, the end), those win: fuzzing
        // found a record length 2 bytes too long that ended inside the next chunk's length
        // field on a plausible-looking record; the zstd decoder ignored the 2 extra bytes,
        // the CRC matched, and the next chunk, inside the range read, was lost.
        let len_plausible = match by_len {
            Some(n) => self.plausible_next(pos + 9 + n, end)?,
            None => false,
        };
        let header_wins = len_plausible
            && by_len != by_header
            && match by_header {
                Some(n) => {
                    self.plausible_next(pos + 9 + n, end)?
                        && self.strong_next(pos + 9 + n, end)?
                        && !self.strong_next(pos + 9 + by_len.expect("plausible"), end)?
                }
                None => false,
            };
        let (record_len, cs_source, note) = if by_len.is_some() && by_len == by_header {
            (len, "header", None)
        } else if let Some(n) = by_len
            && len_plausible
            && !header_wins
        {
            let note = format!(
                "compressed-size field ({}) disagrees with the record length ({}); \
                 the record length was used",
                h.compressed_size,
                n - h.header_len
            );
            (n, "record length", Some(note))
        } else if let Some(n) = by_header
            && self.plausible_next(pos + 9 + n, end)?
        {
            let note = format!(
                "record length field ({len}) disagrees with the chunk header ({n}); \
                 the header's sizes were used"
            );
            (n, "header", Some(note))
        } else {
            return Ok(None);
        };
        let note = match (h.note, note) {
            (Some(a), Some(b)) => Some(format!("{a}; {b}")),
            (a, b) => a.or(b),
        };
        let next = pos + 9 + record_len;
        self.add_block(Block {
            offset: pos,
            length: next - pos,
            kind: BlockKind::Chunk(ChunkLoc {
                data_offset: pos + 9 + h.header_len,
                log_time: (h.start, h.end),
                crc: h.crc,
                sizes: vec![ChunkSizes {
                    compression,
                    compressed_size: record_len - h.header_len,
                    uncompressed_size: h.uncompressed_size,
                    source: cs_source,
                }],
                cut_short: false,
                repair_note: note,
            }),
            indexed_messages: None,
            index_damaged: false,
        });
        Ok(Some(next))
    }

    /// A chunk whose data runs past `end` (a recording cut short): kept as a block so the
    /// verifier can count what it held, then the walk resyncs.
    fn cut_chunk(&mut self, pos: u64, end: u64) -> io::Result<bool> {
        let room = end - pos - 9;
        let Some(h) = self.chunk_header(pos, room, u64::MAX)? else {
            return Ok(false);
        };
        let Ok(compression) = h.compression else {
            return Ok(false);
        };
        let data_offset = pos + 9 + h.header_len;
        self.add_block(Block {
            offset: pos,
            length: end - pos,
            kind: BlockKind::Chunk(ChunkLoc {
                data_offset,
                log_time: (h.start, h.end),
                crc: h.crc,
                sizes: vec![ChunkSizes {
                    compression,
                    compressed_size: end - data_offset,
                    uncompressed_size: h.uncompressed_size,
                    source: "bytes left in the file",
                }],
                cut_short: true,
                repair_note: None,
            }),
            indexed_messages: None,
            index_damaged: false,
        });
        Ok(true)
    }

    /// Whether a record that only a data section holds (chunk, message index, message,
    /// attachment, metadata) starts at `pos` and fits before `end`: after a data-end or
    /// footer record, only damage puts one there.
    fn data_record_at(&mut self, pos: u64, end: u64) -> io::Result<bool> {
        if pos.saturating_add(9) > end {
            return Ok(false);
        }
        Ok(match self.record_header(pos, end)? {
            Some((op::CHUNK, _)) => self.chunk_candidate(pos, end)?.is_some(),
            Some((op::MESSAGE_INDEX | op::MESSAGE | op::ATTACHMENT | op::METADATA, len)) => {
                len <= end - pos - 9
            }
            _ => false,
        })
    }

    /// Entries of the message index record at `pos` (body `len` bytes): `None` if its entry
    /// array does not fill the record exactly (channel id u16, array length u32, 16-byte
    /// entries): the record is damaged and its count cannot be relied on.
    fn index_entries(&mut self, pos: u64, len: u64) -> io::Result<Option<u64>> {
        let n = self.fb.get(pos + 9, 6)?;
        if n.len() < 6 {
            return Ok(None);
        }
        let array = u32_le(n, 2) as u64;
        Ok((array + 6 == len && array % 16 == 0).then_some(array / 16))
    }

    /// Whether the record at `pos` (length field `len`, opcode not a chunk's) is a chunk record
    /// whose opcode byte was damaged: its body is a chunk header with a known compression
    /// whose sizes add up to the record length exactly (odds near 2^-64 for any other
    /// record's bytes). Fuzzing found chunks whose opcode became a footer's (0x02), a message
    /// index's (0x07) or a private one: their messages were lost, mostly unreported. The
    /// chunk CRC, which does not cover the opcode, then decides whether it is intact.
    fn disguised_chunk(&mut self, pos: u64, len: u64, end: u64) -> io::Result<bool> {
        let room = end - pos - 9;
        if len > room {
            return Ok(false);
        }
        let Some(h) = self.chunk_header(pos, room, len)? else {
            return Ok(false);
        };
        Ok(matches!(h.compression.as_deref(), Ok("" | "zstd" | "lz4"))
            && h.note.is_none()
            && h.header_len.checked_add(h.compressed_size) == Some(len)
            && h.start <= h.end
            && (h.compression.as_deref() != Ok("") || h.uncompressed_size == h.compressed_size))
    }

    /// Whether what starts at `pos` is what follows a chunk record in files as written: the
    /// end, a consistent message index record, another chunk or the data end. Used to choose
    /// between a chunk's record length and its header's sizes when both end on a plausible
    /// record (the records inside a chunk look plausible too).
    fn strong_next(&mut self, pos: u64, end: u64) -> io::Result<bool> {
        if pos == end {
            return Ok(true);
        }
        Ok(match self.record_header(pos, end)? {
            Some((op::MESSAGE_INDEX, len)) if len <= end - pos - 9 => {
                self.index_entries(pos, len)?.is_some()
            }
            Some((op::CHUNK, _)) => self.chunk_candidate(pos, end)?.is_some(),
            Some((op::DATA_END, len)) => len >= 4 && len <= end - pos - 9,
            _ => false,
        })
    }

    /// Whether the first record (at `pos`, length field `len`) is a header record, whatever
    /// its opcode byte says: its body is exactly two UTF-8 strings (profile, library). The
    /// opcode byte of a header damaged into a message's (0x05) made its body read as a
    /// message on a channel that does not exist (fuzzing: one message reported lost that
    /// never was).
    fn header_like(&mut self, pos: u64, len: u64, end: u64) -> io::Result<bool> {
        if len > 4096 || len > end.saturating_sub(pos + 9) || len < 8 {
            return Ok(false);
        }
        let b = self.fb.get(pos + 9, len as usize)?.to_vec();
        if (b.len() as u64) < len {
            return Ok(false);
        }
        let a = u32_le(&b, 0) as u64;
        if a + 8 > len {
            return Ok(false);
        }
        let l = u32_le(&b, 4 + a as usize) as u64;
        Ok(8 + a + l == len
            && std::str::from_utf8(&b[4..4 + a as usize]).is_ok()
            && std::str::from_utf8(&b[8 + a as usize..]).is_ok())
    }

    /// Walks records from `start` to `end` (exclusive), stopping at a data-end or footer
    /// record.
    fn walk(&mut self, start: u64, end: u64) -> io::Result<()> {
        let mut pos = start;
        // Start of the previous record: if the record at `pos` is garbage, the previous
        // record's length may be what is wrong, so the search restarts just after it.
        let mut prev: Option<u64> = None;
        // Index (in self.blocks) of the chunk that message index records belong to.
        let mut last_chunk: Option<usize> = None;
        // The previous record's opcode, and the part (in self.parts) reporting the run of
        // message index records without their chunk that the walk is in, if any.
        let mut prev_opcode: Option<u8> = None;
        let mut orphans: Option<usize> = None;
        while pos < end {
            let Some((opcode, len)) = self.record_header(pos, end)? else {
                self.skip(
                    pos,
                    end,
                    format!(
                        "file ends inside a record header ({} of 9 bytes)",
                        end - pos
                    ),
                    MessagesLost::UNKNOWN,
                );
                break;
            };
            let room = end - pos - 9;
            // What the record is, when its opcode byte is damaged: the header at the start
            // (checked before the walk), or a chunk ([`Self::disguised_chunk`]).
            let raw_opcode = opcode;
            let opcode = if pos == start && self.header_opcode_damaged {
                op::HEADER
            } else if opcode != op::CHUNK
                && !(pos == start && opcode == op::HEADER)
                && self.disguised_chunk(pos, len, end)?
            {
                op::CHUNK
            } else {
                opcode
            };
            // A data end record holds a 4-byte CRC, a footer 20 bytes: shorter, it is damage
            // (fuzzing: a deletion left bytes reading as a 0-byte footer, and the walk stopped
            // there, losing the chunks after it unreported).
            let end_record_ok = match opcode {
                op::DATA_END => len >= 4,
                op::FOOTER => len >= 20,
                _ => true,
            };
            let fits = known_opcode(opcode) && len <= room && end_record_ok;
            let next = if opcode == op::CHUNK {
                let n = self.chunk(pos, len, end)?;
                last_chunk = self
                    .blocks
                    .iter()
                    .rposition(|b| b.offset == pos)
                    .filter(|_| n.is_some());
                if raw_opcode != op::CHUNK
                    && let Some(i) = last_chunk
                    && let BlockKind::Chunk(c) = &mut self.blocks[i].kind
                {
                    let n = format!(
                        "opcode byte damaged ({raw_opcode:#04x}; a chunk's is 0x06): its body is a \
                         consistent chunk record, read as one"
                    );
                    c.repair_note = Some(match c.repair_note.take() {
                        Some(a) => format!("{n}; {a}"),
                        None => n,
                    });
                }
                n
            } else if fits {
                Some(pos + 9 + len)
            } else {
                None
            };
            let Some(next) = next else {
                // Damaged or unfinished record at `pos`.
                let unfinished = opcode == op::CHUNK && len > room;
                let cut = unfinished && self.cut_chunk(pos, end)?;
                let what = if cut && len == u64::MAX {
                    "unfinished chunk (the writer stopped while writing it)".to_string()
                } else if cut {
                    format!("chunk cut short: claims {len} bytes, {room} remain in the file")
                } else if !known_opcode(opcode) {
                    format!("not a record: invalid opcode {opcode:#04x}")
                } else if len > room {
                    format!(
                        "record (opcode {opcode:#04x}) claims {len} bytes, {room} remain in the file"
                    )
                } else if !end_record_ok {
                    format!(
                        "record with opcode {opcode:#04x} of {len} bytes: too short for a data end \
                         (4) or footer (20) record (a damaged record)"
                    )
                } else {
                    "chunk record whose header contradicts its length".to_string()
                };
                // Search again just after the previous record (its length may be what is
                // wrong), but only once per bad position so the walk always moves on.
                let from = match prev {
                    Some(p) if self.bad.insert(pos) => p + 1,
                    _ => pos + 1,
                };
                let found = self.resync(from, end)?;
                let to = found.map_or(end, |f| f.max(pos));
                if !cut {
                    self.skip(pos, to, what, MessagesLost::UNKNOWN);
                } else {
                    // The verifier reports the cut chunk with what it held.
                    self.skipped.push((pos, to));
                    if let Some(BlockKind::Chunk(c)) = self.blocks.last_mut().map(|b| &mut b.kind) {
                        c.repair_note = Some(what);
                    }
                }
                match found {
                    Some(f) => {
                        pos = f;
                        prev = None;
                        last_chunk = None;
                        continue;
                    }
                    None => break,
                }
            };
            match opcode {
                op::CHUNK => {}
                op::MESSAGE_INDEX => {
                    if let Some(i) = last_chunk {
                        // (A damaged index record, e.g. an entry array length that no longer
                        // fills it, counts nothing: fuzzing found one that claimed "exactly 0
                        // lost" for a skipped chunk of 1 message.)
                        let entries = self.index_entries(pos, len)?;
                        let b = &mut self.blocks[i];
                        b.indexed_messages =
                            Some(b.indexed_messages.unwrap_or(0) + entries.unwrap_or(0));
                        b.index_damaged |= entries.is_none();
                    } else if prev_opcode.is_some_and(|o| o >= 0x80) || orphans.is_some() {
                        // Message index records follow their chunk; these follow a private
                        // record, which a chunk whose opcode byte was damaged becomes (and
                        // is skipped as a valid record): the messages they list are lost.
                        // (Found by fuzzing: such a loss went unreported while the count was
                        // claimed exact. After other records — e.g. the records inside an
                        // uncompressed chunk walked after a wrong size field — they may
                        // belong to a chunk read in another way, so they count nothing.)
                        let counted = self.index_entries(pos, len)?;
                        let entries = counted.unwrap_or(0);
                        let lost = |n: u64| MessagesLost {
                            at_least: n,
                            exact: counted.is_some(),
                        };
                        match orphans {
                            Some(k) => {
                                let p = &mut self.parts[k];
                                p.lost = p.lost + lost(entries);
                                p.length = Some(pos + 9 + len - p.offset);
                            }
                            None => {
                                orphans = Some(self.parts.len());
                                self.parts.push(DamagedPart {
                                    offset: pos,
                                    length: Some(9 + len),
                                    what: format!(
                                        "message index records without their chunk (the record \
                                         before them has opcode {:#04x}): the chunk they index \
                                         is lost",
                                        prev_opcode.unwrap_or(0)
                                    ),
                                    lost: lost(entries),
                                    log_time_ns: None,
                                });
                            }
                        }
                    }
                }
                op::SCHEMA | op::CHANNEL | op::MESSAGE => {
                    last_chunk = None;
                    let extend = self.blocks.last().is_some_and(|b| {
                        matches!(b.kind, BlockKind::Plain)
                            && b.offset + b.length == pos
                            && b.length + 9 + len <= PLAIN_BLOCK_BYTES
                    });
                    if extend {
                        let b = self.blocks.last_mut().expect("checked");
                        b.length += 9 + len;
                    } else {
                        self.add_block(Block {
                            offset: pos,
                            length: 9 + len,
                            kind: BlockKind::Plain,
                            indexed_messages: None,
                            index_damaged: false,
                        });
                    }
                }
                op::ATTACHMENT | op::METADATA => {
                    last_chunk = None;
                    self.add_block(Block {
                        offset: pos,
                        length: 9 + len,
                        kind: if opcode == op::ATTACHMENT {
                            BlockKind::Attachment
                        } else {
                            BlockKind::Metadata
                        },
                        indexed_messages: None,
                        index_damaged: false,
                    });
                }
                op::HEADER if pos == start => {
                    self.header_record(pos, len)?;
                }
                op::DATA_END | op::FOOTER => {
                    // The data section ends here unless a data-section record follows (none
                    // does in any MCAP file: this record is damage, e.g. a message index
                    // whose opcode byte became 0x0f; found by fuzzing, the chunks after it
                    // were lost unreported in a file without a usable summary).
                    if !self.data_record_at(next, end)? {
                        break;
                    }
                    last_chunk = None;
                    self.parts.push(DamagedPart {
                        offset: pos,
                        length: Some(9 + len),
                        what: format!(
                            "record with opcode {opcode:#04x} (data end or footer) followed by \
                             data records: not the end of the data (a damaged record); read on"
                        ),
                        lost: MessagesLost::NONE,
                        log_time_ns: None,
                    });
                }
                _ => last_chunk = None,
            }
            if opcode != op::MESSAGE_INDEX {
                orphans = None;
            }
            prev_opcode = Some(opcode);
            prev = Some(pos);
            pos = next;
        }
        Ok(())
    }

    fn header_record(&mut self, pos: u64, len: u64) -> io::Result<()> {
        if len > self.limit {
            self.parts.push(DamagedPart {
                offset: pos,
                length: None,
                what: format!("header record claims {len} bytes; profile unknown"),
                lost: MessagesLost::NONE,
                log_time_ns: None,
            });
            return Ok(());
        }
        let body = self.fb.read_vec(pos + 9, len)?;
        match record_guard::parse(op::HEADER, &body) {
            Ok(Record::Header(h)) => self.header = Some(h),
            Ok(_) => {}
            Err(e) => self.parts.push(DamagedPart {
                offset: pos,
                length: None,
                what: format!("header record damaged ({e}); profile unknown"),
                lost: MessagesLost::NONE,
                log_time_ns: None,
            }),
        }
        Ok(())
    }
}

/// What the last bytes of the file say.
enum FooterState {
    /// Footer with a summary starting at `summary_start`.
    Summary {
        footer_pos: u64,
        summary_start: u64,
        crc: u32,
    },
    /// Footer without summary.
    NoSummary { footer_pos: u64 },
    /// End magic present, footer unusable.
    Damaged { footer_pos: u64, why: String },
    /// No end magic: the file was not finished.
    Missing,
}

fn footer(fb: &mut FileBytes) -> io::Result<FooterState> {
    let len = fb.len();
    if len < MAGIC.len() as u64 * 2 + FOOTER_RECORD {
        return Ok(FooterState::Missing);
    }
    let footer_pos = len - MAGIC.len() as u64 - FOOTER_RECORD;
    let b = fb.get(footer_pos, (FOOTER_RECORD + 8) as usize)?.to_vec();
    if &b[FOOTER_RECORD as usize..] != MAGIC {
        return Ok(FooterState::Missing);
    }
    if b[0] != op::FOOTER || u64_le(&b, 1) != 20 {
        return Ok(FooterState::Damaged {
            footer_pos: len - MAGIC.len() as u64,
            why: "end magic present but no footer record before it".into(),
        });
    }
    let summary_start = u64_le(&b, 9);
    let crc = u32_le(&b, 25);
    if summary_start == 0 {
        return Ok(FooterState::NoSummary { footer_pos });
    }
    if summary_start < MAGIC.len() as u64 + 9 || summary_start > footer_pos {
        return Ok(FooterState::Damaged {
            footer_pos,
            why: format!(
                "footer's summary offset {summary_start} lies outside the file's {len} bytes"
            ),
        });
    }
    Ok(FooterState::Summary {
        footer_pos,
        summary_start,
        crc,
    })
}

/// Reads and checks the summary section `[start, footer_pos)`.
fn summary(
    fb: &mut FileBytes,
    start: u64,
    footer_pos: u64,
    crc: u32,
    limit: u64,
) -> io::Result<Result<SummaryData, (String, Option<SummaryData>)>> {
    let n = footer_pos - start;
    if n > limit {
        return Ok(Err((
            format!("summary section of {n} bytes exceeds the {limit}-byte record limit"),
            None,
        )));
    }
    // The summary CRC covers the summary section and the footer up to its CRC field.
    let bytes = fb.read_vec(start, n + 9 + 16)?;
    let parsed = summary_records(&bytes[..n as usize]);
    if crc != 0 {
        let got = crc32fast::hash(&bytes);
        if got != crc {
            return Ok(Err((
                format!("summary section CRC mismatch (recorded {crc:08x}, computed {got:08x})"),
                parsed.ok(),
            )));
        }
    }
    Ok(parsed.map_err(|e| (e, None)))
}

/// The records of a summary section.
fn summary_records(body: &[u8]) -> Result<SummaryData, String> {
    let mut s = SummaryData::default();
    let mut at = 0usize;
    while at < body.len() {
        if body.len() - at < 9 {
            return Err("summary section ends inside a record header".into());
        }
        let opcode = body[at];
        let len = u64_le(body, at + 1);
        let room = (body.len() - at - 9) as u64;
        if len > room {
            return Err(format!(
                "summary record (opcode {opcode:#04x}) claims {len} bytes, {room} remain"
            ));
        }
        let rec = &body[at + 9..at + 9 + len as usize];
        match opcode {
            op::SCHEMA | op::CHANNEL | op::CHUNK_INDEX | op::STATISTICS => {
                match record_guard::parse(opcode, rec) {
                    Ok(Record::Schema { header, data }) => {
                        s.schemas.insert(header.id, (header, data.into_owned()));
                    }
                    Ok(Record::Channel(c)) => {
                        s.channels.insert(c.id, c);
                    }
                    Ok(Record::ChunkIndex(c)) => s.chunk_indexes.push(c),
                    Ok(Record::Statistics(st)) => s.statistics = Some(st),
                    Ok(_) => {}
                    Err(e) => return Err(format!("summary record {opcode:#04x}: {e}")),
                }
            }
            op::ATTACHMENT_INDEX | op::METADATA_INDEX | op::SUMMARY_OFFSET => {}
            x if x >= 0x80 => {}
            x => {
                return Err(format!(
                    "record with opcode {x:#04x} does not belong in a summary section"
                ));
            }
        }
        at += 9 + len as usize;
    }
    Ok(s)
}

/// Maps `path` (see the module doc). Errors: the file cannot be read, is not MCAP at all, or
/// holds nothing readable after its magic.
pub(crate) fn scan(path: &Path, limit: u64) -> Result<Layout, BagError> {
    let mut fb = FileBytes::open(path)?;
    scan_bytes(&mut fb, limit).map_err(|e| match e {
        BagError::Io { source, .. } => BagError::io(path, source),
        BagError::NotMcap { why, .. } => BagError::NotMcap {
            path: path.to_path_buf(),
            why,
        },
        BagError::Unreadable { why, .. } => BagError::Unreadable {
            path: path.to_path_buf(),
            why,
        },
        other => other,
    })
}

fn scan_bytes(fb: &mut FileBytes, limit: u64) -> Result<Layout, BagError> {
    let io = |e: io::Error| BagError::Io {
        path: Default::default(),
        source: e,
    };
    let len = fb.len();
    let start = fb.get(0, 64).map_err(io)?.to_vec();
    let mut parts = Vec::new();
    if start.len() < MAGIC.len() || &start[..MAGIC.len()] != MAGIC {
        // A damaged magic before an intact header record still reads, and so does a magic
        // with at most 2 of its 8 bytes wrong (whatever follows: the walk finds the intact
        // records, or reports nothing readable); anything else is not MCAP. (Fuzzing found
        // a crash-cut file with one magic byte and the header length both damaged refused
        // as "not an MCAP file" although its chunks were intact.)
        let header_follows = start.len() >= 17 && start[8] == op::HEADER && {
            let l = u64_le(&start, 9);
            l <= len - 17 && l <= 1 << 20
        };
        let near_magic = start.len() > MAGIC.len()
            && start.iter().zip(MAGIC).filter(|(a, b)| a != b).count() <= 2;
        if !header_follows && !near_magic {
            return Err(BagError::NotMcap {
                path: Default::default(),
                why: describe_start(&start),
            });
        }
        parts.push(DamagedPart {
            offset: 0,
            length: None,
            what: "start magic damaged (a header record follows it; read on)".into(),
            lost: MessagesLost::NONE,
            log_time_ns: None,
        });
    }
    if len == MAGIC.len() as u64 {
        return Err(BagError::Unreadable {
            path: Default::default(),
            why: "the file holds only the 8-byte MCAP magic, no record".into(),
        });
    }
    let foot = footer(fb).map_err(io)?;
    let mut finished = false;
    let mut summary_data = None;
    let mut unverified_summary = None;
    let mut walk_end = len;
    match foot {
        FooterState::Summary {
            footer_pos,
            summary_start,
            crc,
        } => {
            walk_end = footer_pos;
            match summary(fb, summary_start, footer_pos, crc, limit).map_err(io)? {
                Ok(s) => {
                    finished = true;
                    walk_end = summary_start;
                    summary_data = Some(s);
                }
                Err((why, parsed)) => {
                    unverified_summary = parsed;
                    parts.push(DamagedPart {
                        offset: summary_start,
                        length: Some(footer_pos - summary_start),
                        what: format!("{why}; summary not used (the data section is read instead)"),
                        lost: MessagesLost::NONE,
                        log_time_ns: None,
                    })
                }
            }
        }
        FooterState::NoSummary { footer_pos } => {
            finished = true;
            walk_end = footer_pos;
        }
        FooterState::Damaged { footer_pos, why } => {
            walk_end = footer_pos;
            parts.push(DamagedPart {
                offset: footer_pos,
                length: None,
                what: format!("{why}; summary not used (the data section is read instead)"),
                lost: MessagesLost::NONE,
                log_time_ns: None,
            });
        }
        FooterState::Missing => parts.push(DamagedPart {
            offset: len,
            length: None,
            what: "file not finished: no footer (a recording cut short: what came after is lost)"
                .into(),
            lost: MessagesLost::UNKNOWN,
            log_time_ns: None,
        }),
    }
    let mut w = Walker {
        fb,
        limit,
        parts,
        blocks: Vec::new(),
        header: None,
        offsets: BTreeSet::new(),
        skipped: Vec::new(),
        bad: BTreeSet::new(),
        header_opcode_damaged: false,
    };
    let data_start = MAGIC.len() as u64;
    // The first record must be the header; one that cannot be a record at all makes the file
    // unreadable unless a chunk can be found further on.
    match w.record_header(data_start, walk_end).map_err(io)? {
        Some((op::HEADER, l)) if l <= walk_end - data_start - 9 => {}
        Some((o, l)) if w.header_like(data_start, l, walk_end).map_err(io)? => {
            w.header_opcode_damaged = true;
            w.parts.push(DamagedPart {
                offset: data_start,
                length: None,
                what: format!(
                    "header record's opcode byte damaged ({o:#04x}; a header's is 0x01): its body \
                     is a header's (profile and library), read as the header"
                ),
                lost: MessagesLost::NONE,
                log_time_ns: None,
            });
        }
        first => {
            let why = match first {
                Some((o, l)) => format!(
                    "the first record (opcode {o:#04x}, {l} bytes claimed) is not a header record"
                ),
                None => "the file ends inside the first record header".into(),
            };
            if w.resync(data_start, walk_end).map_err(io)?.is_none() {
                return Err(BagError::Unreadable {
                    path: Default::default(),
                    why: format!("{why}, and no chunk record follows ({len} bytes)"),
                });
            }
        }
    }
    w.walk(data_start, walk_end).map_err(io)?;
    if let Some(s) = &summary_data {
        w.add_indexed_chunks(s, walk_end).map_err(io)?;
    }
    if w.header.is_none() && !w.parts.iter().any(|p| p.what.starts_with("header record")) {
        w.parts.push(DamagedPart {
            offset: data_start,
            length: None,
            what: "no header record; profile unknown".into(),
            lost: MessagesLost::NONE,
            log_time_ns: None,
        });
    }
    w.blocks.sort_by_key(|b| b.offset);
    w.parts.sort_by_key(|p| p.offset);
    Ok(Layout {
        file_bytes: len,
        header: w.header,
        blocks: w.blocks,
        summary: summary_data,
        unverified_summary,
        finished,
        parts: w.parts,
    })
}

impl Walker<'_> {
    /// Adds the summary index's sizes as a second variant where they differ from the chunk
    /// header's, and chunks the walk did not reach.
    fn add_indexed_chunks(&mut self, s: &SummaryData, end: u64) -> io::Result<()> {
        let by_offset: HashMap<u64, usize> = self
            .blocks
            .iter()
            .enumerate()
            .map(|(i, b)| (b.offset, i))
            .collect();
        for ci in &s.chunk_indexes {
            let alt = ChunkSizes {
                compression: ci.compression.clone(),
                compressed_size: ci.compressed_size,
                uncompressed_size: ci.uncompressed_size,
                source: "summary chunk index",
            };
            if let Some(&i) = by_offset.get(&ci.chunk_start_offset) {
                if let BlockKind::Chunk(c) = &mut self.blocks[i].kind
                    && !c.sizes.contains(&ChunkSizes {
                        source: c.sizes[0].source,
                        ..alt.clone()
                    })
                {
                    // A chunk cut short has no size of its own that fits: the index's
                    // (which also gives its true extent) is tried first.
                    if c.cut_short {
                        c.sizes.insert(0, alt);
                    } else {
                        c.sizes.push(alt);
                    }
                }
                continue;
            }
            let x = ci.chunk_start_offset;
            if x < MAGIC.len() as u64 || x >= end {
                continue;
            }
            if let Some(n) = self.chunk_candidate(x, end)? {
                let before = self.blocks.len();
                self.chunk(x, n, end)?;
                if self.blocks.len() > before {
                    self.parts.push(DamagedPart {
                        offset: x,
                        length: None,
                        what: "chunk found through the summary's chunk index only (the walk of \
                               the data section had lost its place)"
                            .into(),
                        lost: MessagesLost::NONE,
                        log_time_ns: None,
                    });
                }
            } else if !self.skipped.iter().any(|(a, b)| (*a..*b).contains(&x)) {
                self.parts.push(DamagedPart {
                    offset: x,
                    length: Some(ci.chunk_length),
                    what: "the summary's chunk index lists a chunk here that is not readable"
                        .into(),
                    lost: MessagesLost::UNKNOWN,
                    log_time_ns: Some((ci.message_start_time, ci.message_end_time)),
                });
            }
        }
        Ok(())
    }
}
