//! Seeded corpus of damaged and hostile variants of `bags/demo.mcap`, generated at test time
//! (`#[path = "bag_damage_corpus.rs"] mod bag_damage_corpus;`). Nothing generated is
//! committed: [`bases`] rebuilds the base bags from the demo bag in memory, [`corpus`] lists
//! seeded mutations of them and [`CaseSpec::bytes`] applies one.
//!
//! The truth each case is judged against comes from outside the code under test: this module
//! parses the bases with its own few-line MCAP record walker ([`RawBag`]: record framing,
//! chunk headers, message index counts, summary record positions) and decodes their chunks
//! with the mcap crate's own in-memory `ChunkReader`, so "which messages does intact chunk k
//! hold" never goes through `symtrack::bag`. The bases are written with the mcap crate's
//! `Writer` from the messages the crate's `MessageStream` reads from the demo bag.
//! As a test target of its own it holds only checks of the generator.
#![allow(dead_code)]

use std::collections::BTreeSet;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use mcap::records::{Record, op};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// The demo bag.
pub fn demo_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/demo.mcap")
}

/// A top-level record of a base bag.
#[derive(Clone, Debug)]
pub struct RawRecord {
    pub offset: usize,
    pub opcode: u8,
    pub len: u64,
}

/// A message as identified across files: topic, log time, publish time, sequence, payload.
pub type MsgId = (String, u64, u64, u32, Vec<u8>);

/// A chunk of a base bag, parsed independently of `symtrack::bag`.
#[derive(Clone, Debug)]
pub struct RawChunk {
    /// Offset of the chunk record (opcode byte).
    pub offset: usize,
    /// Record length field.
    pub record_len: u64,
    /// Offset of the first compressed byte.
    pub data_offset: usize,
    /// Header fields.
    pub uncompressed_size: u64,
    pub crc: u32,
    pub compression: String,
    pub compressed_size: u64,
    /// Messages the chunk holds (decoded by the mcap crate), in chunk order.
    pub messages: Vec<MsgId>,
    /// Messages its message index records list.
    pub indexed: u64,
    /// Offset of its chunk index record in the summary (if any).
    pub index_record: Option<usize>,
}

impl RawChunk {
    /// One past its last byte.
    pub fn end(&self) -> usize {
        self.offset + 9 + self.record_len as usize
    }
}

/// A base bag and its independent parse.
#[derive(Clone, Debug)]
pub struct RawBag {
    pub name: &'static str,
    pub bytes: Vec<u8>,
    pub records: Vec<RawRecord>,
    pub chunks: Vec<RawChunk>,
    /// Messages outside chunks (unchunked base), in file order, with their record offsets
    /// and ends.
    pub loose: Vec<(usize, usize, MsgId)>,
    /// Summary section start (0: none).
    pub summary_start: usize,
    /// Footer record offset (0: none).
    pub footer: usize,
    /// Offsets of the summary's schema records.
    pub summary_schemas: Vec<usize>,
    /// Offset of the data-end record (0: none).
    pub data_end: usize,
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}
fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}

impl RawBag {
    /// Parses a well-formed bag (panics on anything else: only bases are parsed).
    pub fn parse(name: &'static str, bytes: Vec<u8>) -> RawBag {
        assert_eq!(&bytes[..8], mcap::MAGIC);
        let summary = mcap::Summary::read(&bytes).unwrap();
        let topic = |id: u16| -> String {
            summary
                .as_ref()
                .and_then(|s| s.channels.get(&id))
                .map(|c| c.topic.clone())
                .unwrap_or_default()
        };
        let mut channels: std::collections::HashMap<u16, String> = Default::default();
        let mut r = RawBag {
            name,
            bytes: Vec::new(),
            records: Vec::new(),
            chunks: Vec::new(),
            loose: Vec::new(),
            summary_start: 0,
            footer: 0,
            summary_schemas: Vec::new(),
            data_end: 0,
        };
        let mut pos = 8;
        let mut in_summary = false;
        while pos + 9 <= bytes.len() {
            let opcode = bytes[pos];
            let len = u64_at(&bytes, pos + 1);
            let end = pos + 9 + len as usize;
            assert!(end <= bytes.len(), "{name}: record at {pos} past the end");
            r.records.push(RawRecord {
                offset: pos,
                opcode,
                len,
            });
            let body = &bytes[pos + 9..end];
            match opcode {
                op::CHUNK => {
                    let Record::Chunk { header, data } = mcap::parse_record(opcode, body).unwrap()
                    else {
                        unreachable!()
                    };
                    let clen = header.compression.len();
                    let mut messages = Vec::new();
                    for rec in mcap::read::ChunkReader::new(header.clone(), &data).unwrap() {
                        match rec.unwrap() {
                            Record::Channel(c) => {
                                channels.insert(c.id, c.topic.clone());
                            }
                            Record::Message { header: h, data } => messages.push((
                                channels
                                    .get(&h.channel_id)
                                    .cloned()
                                    .unwrap_or_else(|| topic(h.channel_id)),
                                h.log_time,
                                h.publish_time,
                                h.sequence,
                                data.into_owned(),
                            )),
                            _ => {}
                        }
                    }
                    r.chunks.push(RawChunk {
                        offset: pos,
                        record_len: len,
                        data_offset: pos + 9 + 40 + clen,
                        uncompressed_size: header.uncompressed_size,
                        crc: header.uncompressed_crc,
                        compression: header.compression,
                        compressed_size: header.compressed_size,
                        messages,
                        indexed: 0,
                        index_record: None,
                    });
                }
                op::MESSAGE_INDEX => {
                    let entries = u32_at(body, 2) as u64 / 16;
                    r.chunks.last_mut().unwrap().indexed += entries;
                }
                op::CHANNEL if !in_summary => {
                    if let Record::Channel(c) = mcap::parse_record(opcode, body).unwrap() {
                        channels.insert(c.id, c.topic.clone());
                    }
                }
                op::MESSAGE => {
                    if let Record::Message { header: h, data } =
                        mcap::parse_record(opcode, body).unwrap()
                    {
                        r.loose.push((
                            pos,
                            end,
                            (
                                channels.get(&h.channel_id).cloned().unwrap_or_default(),
                                h.log_time,
                                h.publish_time,
                                h.sequence,
                                data.into_owned(),
                            ),
                        ));
                    }
                }
                op::DATA_END => {
                    r.data_end = pos;
                    in_summary = true;
                    r.summary_start = end;
                }
                op::SCHEMA if in_summary => r.summary_schemas.push(pos),
                op::CHUNK_INDEX => {
                    let start = u64_at(body, 16) as usize;
                    if let Some(c) = r.chunks.iter_mut().find(|c| c.offset == start) {
                        c.index_record = Some(pos);
                    }
                }
                op::FOOTER => {
                    r.footer = pos;
                    break;
                }
                _ => {}
            }
            pos = end;
        }
        if r.footer != 0 && u64_at(&bytes, r.footer + 9) == 0 {
            r.summary_start = 0;
        }
        r.bytes = bytes;
        r
    }

    /// Every message of the bag, in file order.
    pub fn messages(&self) -> Vec<MsgId> {
        let mut all: Vec<(usize, MsgId)> = self
            .chunks
            .iter()
            .flat_map(|c| c.messages.iter().map(|m| (c.offset, m.clone())))
            .chain(self.loose.iter().map(|(o, _, m)| (*o, m.clone())))
            .collect();
        all.sort_by_key(|(o, _)| *o);
        all.into_iter().map(|(_, m)| m).collect()
    }

    /// Offset of the summary chunk index record's field `field` (byte offset in its body).
    pub fn index_field(&self, chunk: usize, field: IndexField) -> Option<usize> {
        let rec = self.chunks[chunk].index_record?;
        let body = rec + 9;
        let map_len = u32_at(&self.bytes, body + 32) as usize;
        let after_map = body + 32 + 4 + map_len + 8;
        let clen = u32_at(&self.bytes, after_map) as usize;
        Some(match field {
            IndexField::CompressedSize => after_map + 4 + clen,
            IndexField::UncompressedSize => after_map + 4 + clen + 8,
        })
    }
}

/// A size field of a chunk index record.
#[derive(Clone, Copy, Debug)]
pub enum IndexField {
    CompressedSize,
    UncompressedSize,
}

/// The first `max_messages` messages of `src` (read by the mcap crate) written as a new bag.
pub fn rewrite(
    src: &[u8],
    compression: Option<mcap::Compression>,
    chunk_size: Option<u64>,
    use_chunks: bool,
    max_messages: usize,
) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(compression)
        .chunk_size(chunk_size)
        .use_chunks(use_chunks)
        .create(Cursor::new(Vec::new()))
        .unwrap();
    for m in mcap::MessageStream::new(src).unwrap().take(max_messages) {
        w.write(&m.unwrap()).unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

/// The base bags: the demo bag itself (3 zstd chunks), the demo re-chunked at 64 KiB with
/// zstd, lz4 and no compression, its first 300 messages without chunks, and a recording cut
/// short while a chunk was being written (the chunk header still holds the writer's
/// placeholder all-ones sizes and CRC, as a crash leaves it).
pub fn bases() -> Vec<RawBag> {
    let demo = std::fs::read(demo_path()).unwrap();
    let zstd = rewrite(
        &demo,
        Some(mcap::Compression::Zstd),
        Some(64 << 10),
        true,
        usize::MAX,
    );
    let lz4 = rewrite(
        &demo,
        Some(mcap::Compression::Lz4),
        Some(64 << 10),
        true,
        usize::MAX,
    );
    let none = rewrite(&demo, None, Some(64 << 10), true, usize::MAX);
    let loose = rewrite(&demo, None, None, false, 300);
    let small = RawBag::parse("small-zstd", zstd.clone());
    let unfinished = {
        // Cut inside the last chunk, whose header gets the placeholder values.
        let c = small.chunks.last().unwrap();
        let mut b = zstd[..c.data_offset + c.compressed_size as usize / 2].to_vec();
        b[c.offset + 1..c.offset + 9].copy_from_slice(&u64::MAX.to_le_bytes());
        let h = c.offset + 9;
        b[h..h + 16].copy_from_slice(&[0; 16]);
        b[h + 16..h + 24].copy_from_slice(&u64::MAX.to_le_bytes());
        b[h + 24..h + 28].copy_from_slice(&u32::MAX.to_le_bytes());
        let cs = c.data_offset - 8;
        b[cs..cs + 8].copy_from_slice(&u64::MAX.to_le_bytes());
        b
    };
    let unfinished = RawBag::parse_unfinished("unfinished", unfinished, &small);
    vec![
        RawBag::parse("demo", demo),
        small,
        RawBag::parse("small-lz4", lz4),
        RawBag::parse("small-none", none),
        RawBag::parse("unchunked", loose),
        unfinished,
    ]
}

impl RawBag {
    /// The unfinished base: the chunks of `full` that lie wholly before the cut.
    fn parse_unfinished(name: &'static str, bytes: Vec<u8>, full: &RawBag) -> RawBag {
        let chunks: Vec<RawChunk> = full
            .chunks
            .iter()
            .filter(|c| c.end() <= bytes.len() && c.offset != full.chunks.last().unwrap().offset)
            .cloned()
            .map(|mut c| {
                c.index_record = None;
                c
            })
            .collect();
        RawBag {
            name,
            records: Vec::new(),
            chunks,
            loose: Vec::new(),
            summary_start: 0,
            footer: 0,
            summary_schemas: Vec::new(),
            data_end: 0,
            bytes,
        }
    }
}

/// One change to a base's bytes.
#[derive(Clone, Debug)]
pub enum Mutation {
    /// XOR one byte.
    Xor { at: usize, mask: u8 },
    /// Overwrite a little-endian u64.
    SetU64 { at: usize, value: u64 },
    /// Overwrite a little-endian u32.
    SetU32 { at: usize, value: u32 },
    /// Keep the first `len` bytes.
    Truncate { len: usize },
    /// Replace the whole file.
    Whole(Vec<u8>),
    /// Recompute the summary CRC after the other changes (a hostile file, consistent).
    FixSummaryCrc,
    /// Recompute chunk `i`'s CRC after the other changes (uncompressed base only).
    FixChunkCrc(usize),
}

/// What a case must give.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Expect {
    /// Readable: every message of each chunk not touched by the mutations must be read (and
    /// the loose messages before the first touched byte).
    Read,
    /// An error naming this (e.g. "not an MCAP file").
    Error(&'static str),
}

/// A case: base, mutations, expectation.
#[derive(Clone, Debug)]
pub struct CaseSpec {
    pub name: String,
    pub class: &'static str,
    pub base: usize,
    pub muts: Vec<Mutation>,
    pub expect: Expect,
}

impl CaseSpec {
    /// The mutated bytes.
    pub fn bytes(&self, bases: &[RawBag]) -> Vec<u8> {
        let base = &bases[self.base];
        let mut b = base.bytes.clone();
        for m in &self.muts {
            match m {
                Mutation::Xor { at, mask } => b[*at] ^= mask,
                Mutation::SetU64 { at, value } => {
                    b[*at..*at + 8].copy_from_slice(&value.to_le_bytes())
                }
                Mutation::SetU32 { at, value } => {
                    b[*at..*at + 4].copy_from_slice(&value.to_le_bytes())
                }
                Mutation::Truncate { len } => b.truncate(*len),
                Mutation::Whole(w) => b = w.clone(),
                Mutation::FixSummaryCrc => {
                    let f = base.footer;
                    let crc = crc32fast::hash(&b[base.summary_start..f + 9 + 16]);
                    b[f + 9 + 16..f + 9 + 20].copy_from_slice(&crc.to_le_bytes());
                }
                Mutation::FixChunkCrc(i) => {
                    let c = &base.chunks[*i];
                    let data = &b[c.data_offset..c.data_offset + c.compressed_size as usize];
                    let crc = crc32fast::hash(data);
                    let at = c.offset + 9 + 24;
                    b[at..at + 4].copy_from_slice(&crc.to_le_bytes());
                }
            }
        }
        b
    }

    /// Byte ranges the mutations change (for "which chunks are intact").
    pub fn touched(&self, bases: &[RawBag]) -> Vec<(usize, usize)> {
        let base = &bases[self.base];
        self.muts
            .iter()
            .filter_map(|m| match m {
                Mutation::Xor { at, .. } => Some((*at, at + 1)),
                Mutation::SetU64 { at, .. } => Some((*at, at + 8)),
                Mutation::SetU32 { at, .. } => Some((*at, at + 4)),
                Mutation::FixChunkCrc(i) => {
                    let c = &base.chunks[*i];
                    Some((c.offset, c.end()))
                }
                Mutation::Truncate { len } => Some((*len, usize::MAX)),
                Mutation::Whole(_) => Some((0, usize::MAX)),
                Mutation::FixSummaryCrc => None,
            })
            .collect()
    }

    /// The messages that must be read: those of chunks no mutation touches, plus loose
    /// messages before the first touched byte.
    pub fn must_read(&self, bases: &[RawBag]) -> Vec<MsgId> {
        let base = &bases[self.base];
        let t = self.touched(bases);
        let hit = |a: usize, b: usize| t.iter().any(|(x, y)| *x < b && a < *y);
        let first = t.iter().map(|(a, _)| *a).min().unwrap_or(usize::MAX);
        let mut out: Vec<MsgId> = base
            .chunks
            .iter()
            .filter(|c| !hit(c.offset, c.end()))
            .flat_map(|c| c.messages.clone())
            .collect();
        out.extend(
            base.loose
                .iter()
                .filter(|(_, e, _)| *e <= first)
                .map(|(_, _, m)| m.clone()),
        );
        out
    }

    /// Indexes of the chunks no mutation touches.
    pub fn intact_chunks(&self, bases: &[RawBag]) -> Vec<usize> {
        let base = &bases[self.base];
        let t = self.touched(bases);
        (0..base.chunks.len())
            .filter(|&i| {
                let c = &base.chunks[i];
                !t.iter().any(|(x, y)| *x < c.end() && c.offset < *y)
            })
            .collect()
    }
}

/// The corpus: for each class of damage from the issue, seeded variants (see each block).
/// `per_class` bounds the random variants of the random classes (byte flips, truncations).
pub fn corpus(bases: &[RawBag], seed: u64, per_class: usize) -> Vec<CaseSpec> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut out = Vec::new();
    let mut add = |name: String, class: &'static str, base: usize, muts: Vec<Mutation>, expect| {
        out.push(CaseSpec {
            name,
            class,
            base,
            muts,
            expect,
        })
    };
    use Mutation::*;
    let chunked: Vec<usize> = (0..bases.len())
        .filter(|&i| !bases[i].chunks.is_empty() && bases[i].name != "unfinished")
        .collect();
    let with_summary: Vec<usize> = chunked
        .iter()
        .copied()
        .filter(|&i| bases[i].summary_start != 0)
        .collect();
    // Sizes a chunk or its index may claim: near usize::MAX, 2^63, 2^33..2^40, 1 TiB.
    let huge = [
        u64::MAX,
        u64::MAX - 8,
        1 << 63,
        1 << 33,
        1 << 36,
        1 << 40,
        (1 << 40) + 7,
    ];
    // All the sizes on the demo bag, two on each other base.
    let values = |b: usize| -> Vec<u64> {
        if bases[b].name == "demo" {
            huge.to_vec()
        } else {
            vec![huge[b % huge.len()], huge[(b + 3) % huge.len()]]
        }
    };
    for &b in &chunked {
        let n = bases[b].chunks.len();
        for (k, &v) in values(b).iter().enumerate() {
            let i = k % n;
            let c = &bases[b].chunks[i];
            add(
                format!("{}-chunk{i}-uncompressed-{v}", bases[b].name),
                "huge uncompressed size (chunk header)",
                b,
                vec![SetU64 {
                    at: c.offset + 9 + 16,
                    value: v,
                }],
                Expect::Read,
            );
            add(
                format!("{}-chunk{i}-compressed-{v}", bases[b].name),
                "huge compressed size (chunk header)",
                b,
                vec![SetU64 {
                    at: c.data_offset - 8,
                    value: v,
                }],
                Expect::Read,
            );
            add(
                format!("{}-chunk{i}-record-length-{v}", bases[b].name),
                "absurd record length (chunk)",
                b,
                vec![SetU64 {
                    at: c.offset + 1,
                    value: v,
                }],
                Expect::Read,
            );
        }
    }
    for &b in &with_summary {
        let n = bases[b].chunks.len();
        for (k, &v) in values(b).iter().enumerate() {
            let i = (k + 1) % n;
            for field in [IndexField::UncompressedSize, IndexField::CompressedSize] {
                let Some(at) = bases[b].index_field(i, field) else {
                    continue;
                };
                for fix in [false, true] {
                    let mut m = vec![SetU64 { at, value: v }];
                    if fix {
                        m.push(FixSummaryCrc);
                    }
                    add(
                        format!(
                            "{}-index{i}-{field:?}-{v}{}",
                            bases[b].name,
                            if fix { "-crc-fixed" } else { "" }
                        ),
                        "huge size (summary chunk index)",
                        b,
                        m,
                        Expect::Read,
                    );
                }
            }
        }
        // A summary schema record claiming 1 TiB.
        if let Some(&s) = bases[b].summary_schemas.first() {
            for fix in [false, true] {
                let mut m = vec![SetU64 {
                    at: s + 1,
                    value: 1 << 40,
                }];
                if fix {
                    m.push(FixSummaryCrc);
                }
                add(
                    format!(
                        "{}-summary-schema-1TiB{}",
                        bases[b].name,
                        if fix { "-crc-fixed" } else { "" }
                    ),
                    "schema record claiming 1 TiB",
                    b,
                    m,
                    Expect::Read,
                );
            }
        }
    }
    // Zero size fields: chunk header, record length, index (with and without a fixed CRC).
    for &b in &chunked {
        let n = bases[b].chunks.len();
        let i = n / 2;
        let c = bases[b].chunks[i].clone();
        for (what, at) in [
            ("uncompressed", c.offset + 9 + 16),
            ("compressed", c.data_offset - 8),
            ("record-length", c.offset + 1),
        ] {
            add(
                format!("{}-chunk{i}-zero-{what}", bases[b].name),
                "zero chunk size",
                b,
                vec![SetU64 { at, value: 0 }],
                Expect::Read,
            );
        }
        for field in [IndexField::UncompressedSize, IndexField::CompressedSize] {
            if let Some(at) = bases[b].index_field(i, field) {
                for fix in [false, true] {
                    let mut m = vec![SetU64 { at, value: 0 }];
                    if fix {
                        m.push(FixSummaryCrc);
                    }
                    add(
                        format!(
                            "{}-index{i}-zero-{field:?}{}",
                            bases[b].name,
                            if fix { "-crc-fixed" } else { "" }
                        ),
                        "zero chunk size",
                        b,
                        m,
                        Expect::Read,
                    );
                }
            }
        }
    }
    // Single bit flips in compressed chunk data (chunk CRC must catch them).
    for &b in &chunked {
        for k in 0..per_class {
            let base = &bases[b];
            let i = rng.random_range(0..base.chunks.len());
            let c = &base.chunks[i];
            let at = c.data_offset + rng.random_range(0..c.compressed_size as usize);
            let mask = 1u8 << rng.random_range(0..8);
            add(
                format!("{}-flip{k}-chunk{i}-at{at}", base.name),
                "bit flip in chunk data",
                b,
                vec![Xor { at, mask }],
                Expect::Read,
            );
        }
    }
    // Random bytes anywhere (header, chunk headers, message indexes, summary, footer).
    for &b in &chunked {
        for k in 0..per_class {
            let base = &bases[b];
            let at = rng.random_range(8..base.bytes.len());
            let mask = rng.random_range(1..=255u8);
            add(
                format!("{}-anybyte{k}-at{at}", base.name),
                "byte flip anywhere",
                b,
                vec![Xor { at, mask }],
                Expect::Read,
            );
        }
    }
    // Maximal message lengths inside an uncompressed chunk, CRC recomputed (hostile) or not.
    let none = bases.iter().position(|x| x.name == "small-none").unwrap();
    {
        let base = &bases[none];
        let c = &base.chunks[base.chunks.len() / 2];
        // The first record of the chunk's records; find its first message record.
        let mut p = c.data_offset;
        let end = c.data_offset + c.compressed_size as usize;
        while p < end && base.bytes[p] != op::MESSAGE {
            p += 9 + u64_at(&base.bytes, p + 1) as usize;
        }
        let i = base.chunks.len() / 2;
        for v in [u64::MAX, u64::MAX - 8, u64::MAX - 9, 1 << 63, 1 << 40] {
            for fix in [false, true] {
                let mut m = vec![SetU64 {
                    at: p + 1,
                    value: v,
                }];
                if fix {
                    m.push(FixChunkCrc(i));
                }
                add(
                    format!(
                        "small-none-chunk{i}-message-len-{v}{}",
                        if fix { "-crc-fixed" } else { "" }
                    ),
                    "message record with a maximal length",
                    none,
                    m,
                    Expect::Read,
                );
            }
        }
    }
    let loose = bases.iter().position(|x| x.name == "unchunked").unwrap();
    {
        let base = &bases[loose];
        let (p, _, _) = base.loose[base.loose.len() / 2];
        for v in [u64::MAX, u64::MAX - 8, 1 << 40] {
            add(
                format!("unchunked-message-len-{v}"),
                "message record with a maximal length",
                loose,
                vec![SetU64 {
                    at: p + 1,
                    value: v,
                }],
                Expect::Read,
            );
        }
        let s = base
            .records
            .iter()
            .find(|r| r.opcode == op::SCHEMA)
            .unwrap()
            .offset;
        add(
            "unchunked-schema-1TiB".into(),
            "schema record claiming 1 TiB",
            loose,
            vec![SetU64 {
                at: s + 1,
                value: 1 << 40,
            }],
            Expect::Read,
        );
    }
    // Truncations (crash, copy cut short), including into the summary and footer.
    for &b in &chunked {
        for k in 0..per_class / 2 {
            let len = rng.random_range(9..bases[b].bytes.len());
            add(
                format!("{}-cut{k}-at{len}", bases[b].name),
                "truncation",
                b,
                vec![Truncate { len }],
                Expect::Read,
            );
        }
    }
    let unfinished = bases.iter().position(|x| x.name == "unfinished").unwrap();
    add(
        "unfinished-as-is".into(),
        "unfinished chunk (crash)",
        unfinished,
        vec![],
        Expect::Read,
    );
    {
        let c = bases[unfinished].chunks[1].clone();
        add(
            "unfinished-flip-chunk1".into(),
            "unfinished chunk (crash)",
            unfinished,
            vec![Xor {
                at: c.data_offset + 10,
                mask: 0x40,
            }],
            Expect::Read,
        );
    }
    // Start magic, header record, footer.
    for &b in &with_summary {
        let base = &bases[b];
        add(
            format!("{}-bad-magic", base.name),
            "bad magic",
            b,
            vec![Xor { at: 1, mask: 0x20 }],
            Expect::Read,
        );
        add(
            format!("{}-header-byte", base.name),
            "header damage",
            b,
            vec![Xor {
                at: 8 + 9 + 1,
                mask: 0x08,
            }],
            Expect::Read,
        );
        add(
            format!("{}-header-length", base.name),
            "header damage",
            b,
            vec![SetU64 {
                at: 9,
                value: 1 << 50,
            }],
            Expect::Read,
        );
        for v in [u64::MAX, u64::MAX / 2, base.bytes.len() as u64 + 1, 1, 0] {
            add(
                format!("{}-footer-summary-offset-{v}", base.name),
                "footer damage",
                b,
                vec![SetU64 {
                    at: base.footer + 9,
                    value: v,
                }],
                Expect::Read,
            );
        }
        add(
            format!("{}-footer-opcode", base.name),
            "footer damage",
            b,
            vec![Xor {
                at: base.footer,
                mask: 0xff,
            }],
            Expect::Read,
        );
        add(
            format!("{}-end-magic", base.name),
            "footer damage",
            b,
            vec![Xor {
                at: base.bytes.len() - 3,
                mask: 0x01,
            }],
            Expect::Read,
        );
        for k in 0..per_class / 4 {
            let at = rng.random_range(base.summary_start..base.bytes.len());
            add(
                format!("{}-summary-byte{k}-at{at}", base.name),
                "summary damage",
                b,
                vec![Xor {
                    at,
                    mask: rng.random_range(1..=255u8),
                }],
                Expect::Read,
            );
        }
    }
    // Not MCAP, or nothing readable: tiny files, magic only, magic + random bytes, other formats.
    for n in 0..=20usize {
        let expect = if n < 8 {
            Expect::Error("not an MCAP file")
        } else {
            Expect::Error("unreadable MCAP file")
        };
        add(
            format!("prefix-{n}-bytes"),
            "tiny file",
            0,
            vec![Truncate { len: n }],
            expect,
        );
    }
    for n in [1usize, 9, 100, 4096, 1 << 16, 1 << 20] {
        let mut b = mcap::MAGIC.to_vec();
        b.extend((0..n).map(|_| rng.random::<u8>()));
        add(
            format!("magic-random-{n}"),
            "magic followed by random bytes",
            0,
            vec![Whole(b)],
            Expect::Error("unreadable MCAP file"),
        );
    }
    let mut sqlite = b"SQLite format 3\0".to_vec();
    sqlite.extend((0..4096).map(|_| rng.random::<u8>()));
    add(
        "rosbag2.db3".into(),
        "not MCAP",
        0,
        vec![Whole(sqlite)],
        Expect::Error("not an MCAP file"),
    );
    add(
        "text".into(),
        "not MCAP",
        0,
        vec![Whole(b"topic,time,value\n/a,1,2\n".repeat(100))],
        Expect::Error("not an MCAP file"),
    );
    let elf = std::fs::read(env!("CARGO_BIN_EXE_symtrack")).map(|b| b[..1 << 16].to_vec());
    if let Ok(elf) = elf {
        add(
            "elf".into(),
            "not MCAP",
            0,
            vec![Whole(elf)],
            Expect::Error("not an MCAP file"),
        );
    }
    let mut random = Vec::new();
    random.extend((0..1 << 16).map(|_| rng.random::<u8>()));
    add(
        "random".into(),
        "not MCAP",
        0,
        vec![Whole(random)],
        Expect::Error("not an MCAP file"),
    );
    out
}

#[test]
fn bases_parse_and_corpus_is_seeded() {
    let b = bases();
    let demo = &b[0];
    assert_eq!(demo.chunks.len(), 3);
    assert_eq!(demo.messages().len(), 1356);
    for base in &b[1..4] {
        assert!(
            base.chunks.len() > 20,
            "{}: {}",
            base.name,
            base.chunks.len()
        );
        assert_eq!(base.messages(), demo.messages(), "{}", base.name);
        for c in &base.chunks {
            assert_eq!(c.indexed, c.messages.len() as u64, "{}", base.name);
        }
    }
    assert_eq!(b[4].loose.len(), 300);
    let unfinished = &b[5];
    assert!(unfinished.chunks.len() + 1 == b[1].chunks.len());
    let a: Vec<String> = corpus(&b, 7, 10).iter().map(|c| c.name.clone()).collect();
    let again: Vec<String> = corpus(&b, 7, 10).iter().map(|c| c.name.clone()).collect();
    assert_eq!(a, again);
    let classes: BTreeSet<&str> = corpus(&b, 7, 10).iter().map(|c| c.class).collect();
    assert!(classes.len() >= 18, "{classes:?}");
}
