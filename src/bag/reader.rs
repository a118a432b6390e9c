//! [`BagReader`]: messages of one or more MCAP files in log-time order.

use std::cmp::Ordering;
use std::collections::{BTreeMap, BTreeSet, BinaryHeap, HashMap, VecDeque};
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::{Record, SchemaHeader, op};

use super::chunk::{chunk_records, plain_records};
use super::damage::FileDamage;
use super::error::BagError;
use super::record_guard;
use super::scan::{BlockKind, DEFAULT_MAX_RECORD_BYTES, FileBytes};
use super::verify::{CheckOptions, Checked, Readable, check_file};
use crate::msgs::MsgError;
use crate::msgs::qos::{OFFERED_QOS_PROFILES, QosProfile, parse_offered_qos_yaml};
use crate::msgs::schema::MESSAGE_ENCODING_CDR;
use crate::msgs::{RosMessage, TypeInfo};

/// A channel (topic) of a bag file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelInfo {
    /// Topic name, e.g. `/symtrack/acceleration`.
    pub topic: String,
    /// Schema name = ROS type `pkg/msg/Type` (`""` without schema).
    pub type_name: String,
    /// Schema encoding (`ros2msg`, `ros2idl`, `""`).
    pub schema_encoding: String,
    /// Schema text (`""` without schema).
    pub schema: String,
    /// Message encoding (`cdr` in ROS 2 bags).
    pub message_encoding: String,
    /// Channel metadata (`offered_qos_profiles`, maybe `topic_type_hash`).
    pub metadata: BTreeMap<String, String>,
}

impl ChannelInfo {
    pub(crate) fn from_record(
        c: &mcap::records::Channel,
        schemas: &HashMap<u16, (SchemaHeader, Vec<u8>)>,
    ) -> ChannelInfo {
        let (type_name, schema_encoding, schema) = match schemas.get(&c.schema_id) {
            Some((h, data)) if c.schema_id != 0 => (
                h.name.clone(),
                h.encoding.clone(),
                String::from_utf8_lossy(data).into_owned(),
            ),
            _ => (String::new(), String::new(), String::new()),
        };
        ChannelInfo {
            topic: c.topic.clone(),
            type_name,
            schema_encoding,
            schema,
            message_encoding: c.message_encoding.clone(),
            metadata: c.metadata.clone(),
        }
    }

    /// The offered QoS profiles of the channel's publishers (empty if not recorded).
    pub fn offered_qos(&self) -> Result<Vec<QosProfile>, MsgError> {
        self.metadata
            .get(OFFERED_QOS_PROFILES)
            .map_or(Ok(Vec::new()), |y| parse_offered_qos_yaml(y))
    }

    /// Type name and schema, e.g. to re-record the channel.
    pub fn type_info(&self) -> TypeInfo {
        TypeInfo {
            type_name: self.type_name.clone(),
            schema_encoding: self.schema_encoding.clone(),
            schema: self.schema.clone(),
        }
    }
}

/// One message of a bag.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BagMessage {
    /// Its channel.
    pub channel: Arc<ChannelInfo>,
    /// Receipt time (ns since the epoch).
    pub log_time_ns: u64,
    /// Publisher's time (ns since the epoch).
    pub publish_time_ns: u64,
    /// Channel sequence number as recorded (0 from some writers).
    pub sequence: u32,
    /// Serialized message; for ROS 2 bags the CDR payload with its 4-byte header.
    pub data: Vec<u8>,
    /// Index of the file in [`BagReader::files`].
    pub file_index: usize,
}

impl BagMessage {
    /// Topic name.
    pub fn topic(&self) -> &str {
        &self.channel.topic
    }

    /// ROS type `pkg/msg/Type`.
    pub fn type_name(&self) -> &str {
        &self.channel.type_name
    }

    /// Decodes the message as `M`, after checking that the channel's type is `M::TYPE_NAME`
    /// and its encoding `cdr`.
    pub fn decode<M: RosMessage>(&self) -> Result<M, BagError> {
        if self.channel.type_name != M::TYPE_NAME
            || self.channel.message_encoding != MESSAGE_ENCODING_CDR
        {
            return Err(BagError::WrongType {
                topic: self.channel.topic.clone(),
                found: format!(
                    "{} ({})",
                    self.channel.type_name, self.channel.message_encoding
                ),
                requested: M::TYPE_NAME.to_string(),
            });
        }
        M::from_cdr(&self.data).map_err(|source| BagError::Cdr {
            topic: self.channel.topic.clone(),
            source,
        })
    }
}

/// Reading options.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Only these topics (all if `None`).
    pub topics: Option<BTreeSet<String>>,
    /// Only log times ≥ this (ns).
    pub start_ns: Option<u64>,
    /// Only log times < this (ns).
    pub end_ns: Option<u64>,
    /// Fail at open on a damaged file ([`BagError::Truncated`]) instead of reading what is
    /// intact and listing the damage in [`BagReader::damage`].
    pub strict: bool,
    /// Do not check chunk CRCs (`replay --no-crc`): a chunk whose CRC does not match is read
    /// like one without CRC instead of being skipped. Its messages may be altered.
    pub no_crc: bool,
    /// Largest record, and largest uncompressed chunk, accepted (bytes); larger claims are
    /// reported as damage before anything is allocated. `None`: 256 MiB.
    pub max_record_bytes: Option<u64>,
}

impl ReadOptions {
    fn wants(&self, topic: &str, log_time: u64) -> bool {
        self.topics.as_ref().is_none_or(|t| t.contains(topic))
            && self.start_ns.is_none_or(|s| log_time >= s)
            && self.end_ns.is_none_or(|e| log_time < e)
    }

    fn wants_range(&self, (a, b): (u64, u64)) -> bool {
        self.start_ns.is_none_or(|s| b >= s) && self.end_ns.is_none_or(|e| a < e)
    }

    pub(crate) fn check(&self) -> CheckOptions {
        CheckOptions {
            check_crc: !self.no_crc,
            limit: self.max_record_bytes.unwrap_or(DEFAULT_MAX_RECORD_BYTES),
        }
    }
}

/// A decoded message waiting in a file's merge, ordered by (log time, block rank, position).
struct Pending {
    key: (u64, usize, u64),
    msg: BagMessage,
}

impl PartialEq for Pending {
    fn eq(&self, other: &Self) -> bool {
        self.key == other.key
    }
}
impl Eq for Pending {}
impl PartialOrd for Pending {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Pending {
    fn cmp(&self, other: &Self) -> Ordering {
        other.key.cmp(&self.key) // min-heap
    }
}

/// Messages of one checked file in log-time order: its readable blocks sorted by their first
/// log time, each decoded when the merge reaches that time (memory: the blocks that overlap
/// in time, typically one chunk).
struct Source {
    path: PathBuf,
    fb: FileBytes,
    checked: Checked,
    /// Indexes into `checked.readable`, in load order.
    order: Vec<usize>,
    next: usize,
    heap: BinaryHeap<Pending>,
    channels: HashMap<u16, Arc<ChannelInfo>>,
    index: usize,
    opts: ReadOptions,
    failed: bool,
    counter: u64,
}

impl Source {
    fn new(
        path: &Path,
        index: usize,
        checked: Checked,
        opts: &ReadOptions,
    ) -> Result<Source, BagError> {
        let channels: HashMap<u16, Arc<ChannelInfo>> = checked
            .channels
            .iter()
            .map(|(id, c)| (*id, Arc::new(ChannelInfo::from_record(c, &checked.schemas))))
            .collect();
        let wanted: BTreeSet<u16> = channels
            .iter()
            .filter(|(_, c)| opts.topics.as_ref().is_none_or(|t| t.contains(&c.topic)))
            .map(|(id, _)| *id)
            .collect();
        let mut order: Vec<usize> = checked
            .readable
            .iter()
            .enumerate()
            .filter(|(_, r)| {
                r.log_range.is_some_and(|lr| opts.wants_range(lr))
                    && r.per_channel.keys().any(|id| wanted.contains(id))
            })
            .map(|(i, _)| i)
            .collect();
        let first = |i: &usize| {
            let r = &checked.readable[*i];
            (
                r.log_range.map_or(0, |(a, _)| a),
                checked.layout.blocks[r.block].offset,
            )
        };
        order.sort_by_key(first);
        Ok(Source {
            path: path.to_path_buf(),
            fb: FileBytes::open(path)?,
            checked,
            order,
            next: 0,
            heap: BinaryHeap::new(),
            channels,
            index,
            opts: opts.clone(),
            failed: false,
            counter: 0,
        })
    }

    /// Decodes readable block `order[rank]` into the merge.
    fn load(&mut self, rank: usize) -> Result<(), BagError> {
        let r: &Readable = &self.checked.readable[self.order[rank]];
        let block = &self.checked.layout.blocks[r.block];
        let take = r.take_records.unwrap_or(u64::MAX);
        let check = self.opts.check();
        let (channels, opts, index) = (&self.channels, &self.opts, self.index);
        let (heap, counter) = (&mut self.heap, &mut self.counter);
        let mut records = 0u64;
        const ENOUGH: &str = "\0enough";
        let mut f = |opcode: u8, body: &[u8]| -> Result<(), String> {
            if records >= take {
                return Err(ENOUGH.into());
            }
            records += 1;
            if opcode != op::MESSAGE {
                return Ok(());
            }
            let Record::Message { header, data } = record_guard::parse(opcode, body)? else {
                return Ok(());
            };
            let Some(ch) = channels.get(&header.channel_id) else {
                return Ok(()); // reported as lost by the check
            };
            if !opts.wants(&ch.topic, header.log_time) {
                return Ok(());
            }
            *counter += 1;
            heap.push(Pending {
                key: (header.log_time, rank, *counter),
                msg: BagMessage {
                    channel: ch.clone(),
                    log_time_ns: header.log_time,
                    publish_time_ns: header.publish_time,
                    sequence: header.sequence,
                    data: data.into_owned(),
                    file_index: index,
                },
            });
            Ok(())
        };
        let res = match &block.kind {
            BlockKind::Chunk(loc) => chunk_records(
                &mut self.fb,
                loc,
                &loc.sizes[r.sizes],
                check.check_crc,
                check.limit,
                &mut f,
            ),
            BlockKind::Plain => plain_records(&mut self.fb, block.offset, block.length, &mut f),
            BlockKind::Attachment | BlockKind::Metadata => Ok(()),
        };
        match res {
            Err(e) if e != ENOUGH && r.take_records.is_none_or(|n| records < n) => {
                Err(BagError::ReadFailed {
                    path: self.path.clone(),
                    offset: block.offset,
                    error: e,
                })
            }
            _ => Ok(()),
        }
    }

    fn next(&mut self) -> Option<Result<BagMessage, BagError>> {
        loop {
            if self.failed {
                return None;
            }
            let due = self.order.get(self.next).is_some_and(|&i| {
                let first = self.checked.readable[i].log_range.map_or(0, |(a, _)| a);
                self.heap.peek().is_none_or(|p| first <= p.key.0)
            });
            if !due {
                return self.heap.pop().map(|p| Ok(p.msg));
            }
            let rank = self.next;
            self.next += 1;
            if let Err(e) = self.load(rank) {
                self.failed = true;
                self.heap.clear();
                return Some(Err(e));
            }
        }
    }
}

struct Head {
    msg: BagMessage,
    source: usize,
    counter: u64,
}

impl Head {
    fn key(&self) -> (u64, usize, u64) {
        (self.msg.log_time_ns, self.source, self.counter)
    }
}

impl PartialEq for Head {
    fn eq(&self, other: &Self) -> bool {
        self.key() == other.key()
    }
}
impl Eq for Head {}
impl PartialOrd for Head {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Head {
    fn cmp(&self, other: &Self) -> Ordering {
        other.key().cmp(&self.key()) // min-heap
    }
}

/// Reads the messages of one or more bag files (ours, rosbag2's, rosbags', any MCAP) merged in
/// log-time order (ties: file order, then order within the file).
///
/// Paths may be `.mcap` files or directories (all `*.mcap` inside, sorted by name — a rosbag2
/// bag directory or a [`crate::bag::Recorder`] output directory). Each file is checked at
/// open (`super::verify`: every record length checked against the file and
/// [`ReadOptions::max_record_bytes`], every chunk decoded and its CRC checked, streaming);
/// then its intact chunks are decoded again as the merge reaches them (memory ≈ the chunks
/// overlapping in log time). Whatever could not be read — a file cut short by a crash, a
/// chunk with a CRC mismatch, sizes that cannot be right — is skipped and listed in
/// [`BagReader::damage`] with the messages it held; the rest of the file is read, wherever
/// the damage is.
pub struct BagReader {
    files: Vec<PathBuf>,
    channels: Vec<Arc<ChannelInfo>>,
    damage: Vec<FileDamage>,
    unverified: (u64, u64),
    sources: Vec<Source>,
    heap: BinaryHeap<Head>,
    pending: VecDeque<BagError>,
    counter: u64,
}

impl BagReader {
    /// Opens with default [`ReadOptions`] (all topics and times, CRCs checked, tolerant of
    /// damage).
    pub fn open<P: AsRef<Path>>(paths: impl IntoIterator<Item = P>) -> Result<BagReader, BagError> {
        BagReader::open_with(paths, &ReadOptions::default())
    }

    /// Opens with the given options. Errors: a path that does not exist, a file that is not
    /// MCAP or holds nothing readable, a damaged file with [`ReadOptions::strict`].
    pub fn open_with<P: AsRef<Path>>(
        paths: impl IntoIterator<Item = P>,
        opts: &ReadOptions,
    ) -> Result<BagReader, BagError> {
        let files = expand_paths(paths)?;
        let mut r = BagReader {
            files: files.clone(),
            channels: Vec::new(),
            damage: Vec::new(),
            unverified: (0, 0),
            sources: Vec::new(),
            heap: BinaryHeap::new(),
            pending: VecDeque::new(),
            counter: 0,
        };
        for (index, path) in files.iter().enumerate() {
            let checked = check_file(path, opts.check())?;
            if !checked.parts.is_empty() {
                let d = FileDamage::new(path.clone(), checked.messages, checked.parts.clone());
                if opts.strict {
                    return Err(BagError::Truncated {
                        path: d.path,
                        messages: d.messages_read,
                        error: d.error,
                    });
                }
                r.damage.push(d);
            }
            r.unverified.0 += checked.unverified.0;
            r.unverified.1 += checked.unverified.1;
            let src = Source::new(path, index, checked, opts)?;
            let mut chans: Vec<(&u16, &Arc<ChannelInfo>)> = src.channels.iter().collect();
            chans.sort_by_key(|(id, _)| **id);
            r.channels.extend(chans.into_iter().map(|(_, c)| c.clone()));
            r.sources.push(src);
        }
        for i in 0..r.sources.len() {
            r.pull(i);
        }
        Ok(r)
    }

    /// The files read, in the order used for `file_index` and tie-breaking.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// Channels of all files (one entry per file and channel).
    pub fn channels(&self) -> &[Arc<ChannelInfo>] {
        &self.channels
    }

    /// Damaged files: each damaged part (skipped chunk, cut-short end, unusable summary,
    /// repaired size field...) with the messages it held. Complete at open.
    pub fn damage(&self) -> &[FileDamage] {
        &self.damage
    }

    /// Blocks read without a checked CRC (chunks that record none, records outside chunks,
    /// every chunk with [`ReadOptions::no_crc`]) and the messages in them.
    pub fn unverified(&self) -> (u64, u64) {
        self.unverified
    }

    fn pull(&mut self, source: usize) {
        match self.sources[source].next() {
            Some(Ok(msg)) => {
                self.counter += 1;
                self.heap.push(Head {
                    msg,
                    source,
                    counter: self.counter,
                });
            }
            Some(Err(e)) => self.pending.push_back(e),
            None => {}
        }
    }
}

impl Iterator for BagReader {
    type Item = Result<BagMessage, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        if let Some(e) = self.pending.pop_front() {
            return Some(Err(e));
        }
        let head = self.heap.pop()?;
        self.pull(head.source);
        Some(Ok(head.msg))
    }
}

fn expand_paths<P: AsRef<Path>>(
    paths: impl IntoIterator<Item = P>,
) -> Result<Vec<PathBuf>, BagError> {
    let mut out = Vec::new();
    for p in paths {
        let p = p.as_ref();
        let meta = fs::metadata(p).map_err(|e| BagError::io(p, e))?;
        if meta.is_dir() {
            let mut found: Vec<PathBuf> = fs::read_dir(p)
                .map_err(|e| BagError::io(p, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|q| q.is_file() && q.extension().is_some_and(|x| x == "mcap"))
                .collect();
            if found.is_empty() {
                return Err(BagError::NoMcapFiles(p.to_path_buf()));
            }
            found.sort();
            out.extend(found);
        } else {
            out.push(p.to_path_buf());
        }
    }
    if out.is_empty() {
        return Err(BagError::NoMcapFiles(PathBuf::new()));
    }
    Ok(out)
}
