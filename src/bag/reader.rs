//! [`BagReader`]: messages of one or more MCAP files in log-time order.

use std::cmp::Ordering;
use std::collections::{BTreeMap, BTreeSet, BinaryHeap, HashMap, VecDeque};
use std::fs::{self, File};
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::sans_io::indexed_reader::ReadOrder;
use mcap::sans_io::{
    IndexedReadEvent, IndexedReader, IndexedReaderOptions, LinearReaderOptions, SummaryReadEvent,
    SummaryReader,
};

use super::error::BagError;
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
    fn from_mcap(c: &mcap::Channel<'_>) -> ChannelInfo {
        let (type_name, schema_encoding, schema) = match &c.schema {
            Some(s) => (
                s.name.clone(),
                s.encoding.clone(),
                String::from_utf8_lossy(&s.data).into_owned(),
            ),
            None => (String::new(), String::new(), String::new()),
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

/// A file whose end is missing or damaged; its messages up to the damage were read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileDamage {
    /// File.
    pub path: PathBuf,
    /// Messages read from it.
    pub messages_read: u64,
    /// What the reader reported where it stopped.
    pub error: String,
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
    /// Fail at open on a damaged file ([`BagError::Truncated`]) instead of reading it up to the
    /// damage and listing it in [`BagReader::damage`].
    pub strict: bool,
}

impl ReadOptions {
    fn wants(&self, topic: &str, log_time: u64) -> bool {
        self.topics.as_ref().is_none_or(|t| t.contains(topic))
            && self.start_ns.is_none_or(|s| log_time >= s)
            && self.end_ns.is_none_or(|e| log_time < e)
    }
}

/// Per-file source of messages in log-time order.
enum Source {
    /// Finished file with chunk indexes: streamed chunk by chunk in log-time order.
    Indexed {
        path: PathBuf,
        file: File,
        reader: Box<IndexedReader>,
        channels: HashMap<u16, Arc<ChannelInfo>>,
        buf: Vec<u8>,
        index: usize,
    },
    /// Unfinished or index-less file: read completely at open, sorted by log time (stable).
    Buffered(VecDeque<BagMessage>),
}

impl Source {
    fn next(&mut self) -> Option<Result<BagMessage, BagError>> {
        match self {
            Source::Buffered(q) => q.pop_front().map(Ok),
            Source::Indexed {
                path,
                file,
                reader,
                channels,
                buf,
                index,
            } => loop {
                let ev = match reader.next_event()? {
                    Ok(ev) => ev,
                    Err(e) => return Some(Err(BagError::mcap(path.clone(), e))),
                };
                match ev {
                    IndexedReadEvent::ReadChunkRequest { offset, length } => {
                        buf.resize(length, 0);
                        if let Err(e) = file
                            .seek(SeekFrom::Start(offset))
                            .and_then(|_| file.read_exact(buf))
                        {
                            return Some(Err(BagError::io(path.clone(), e)));
                        }
                        if let Err(e) = reader.insert_chunk_record_data(offset, buf) {
                            return Some(Err(BagError::mcap(path.clone(), e)));
                        }
                    }
                    IndexedReadEvent::Message { header, data } => {
                        let Some(channel) = channels.get(&header.channel_id) else {
                            return Some(Err(BagError::mcap(
                                path.clone(),
                                mcap::McapError::UnknownChannel(header.sequence, header.channel_id),
                            )));
                        };
                        return Some(Ok(BagMessage {
                            channel: channel.clone(),
                            log_time_ns: header.log_time,
                            publish_time_ns: header.publish_time,
                            sequence: header.sequence,
                            data: data.to_vec(),
                            file_index: *index,
                        }));
                    }
                }
            },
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
/// bag directory or a [`crate::bag::Recorder`] output directory). Finished files are streamed
/// through their chunk indexes (memory ≈ a few chunks). Files without a summary — e.g. cut
/// short by a crash — are read linearly up to the last complete chunk at open (held in
/// memory) and listed in [`BagReader::damage`].
pub struct BagReader {
    files: Vec<PathBuf>,
    channels: Vec<Arc<ChannelInfo>>,
    damage: Vec<FileDamage>,
    sources: Vec<Source>,
    heap: BinaryHeap<Head>,
    pending: VecDeque<BagError>,
    counter: u64,
}

impl BagReader {
    /// Opens with default [`ReadOptions`] (all topics and times, tolerant of damaged ends).
    pub fn open<P: AsRef<Path>>(paths: impl IntoIterator<Item = P>) -> Result<BagReader, BagError> {
        BagReader::open_with(paths, &ReadOptions::default())
    }

    /// Opens with the given options.
    pub fn open_with<P: AsRef<Path>>(
        paths: impl IntoIterator<Item = P>,
        opts: &ReadOptions,
    ) -> Result<BagReader, BagError> {
        let files = expand_paths(paths)?;
        let mut r = BagReader {
            files: files.clone(),
            channels: Vec::new(),
            damage: Vec::new(),
            sources: Vec::new(),
            heap: BinaryHeap::new(),
            pending: VecDeque::new(),
            counter: 0,
        };
        for (index, path) in files.iter().enumerate() {
            let end = read_end(path)?;
            let indexed = match &end {
                FileEnd::Summary(s) => open_indexed(s, path, index, opts)?,
                _ => None,
            };
            let src = match indexed {
                Some((src, chans)) => {
                    r.channels.extend(chans);
                    src
                }
                None => {
                    let (msgs, chans, mut damage, messages_read) = read_linear(path, index, opts)?;
                    if let (None, FileEnd::Unfinished(why)) = (&damage, &end) {
                        // Ended cleanly at a record boundary, but without summary and footer.
                        damage = Some(FileDamage {
                            path: path.clone(),
                            messages_read,
                            error: format!("file not finished: {why}"),
                        });
                    }
                    if let Some(d) = damage {
                        if opts.strict {
                            return Err(BagError::Truncated {
                                path: d.path,
                                messages: d.messages_read,
                                error: d.error,
                            });
                        }
                        r.damage.push(d);
                    }
                    r.channels.extend(chans);
                    Source::Buffered(msgs)
                }
            };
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

    /// Files read only up to damage (missing summary/footer, truncated chunk, ...).
    pub fn damage(&self) -> &[FileDamage] {
        &self.damage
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

/// What the end of a file says.
pub(crate) enum FileEnd {
    /// Footer and summary present.
    Summary(Box<mcap::Summary>),
    /// Footer present, no summary section.
    NoSummary,
    /// No valid footer/end magic: the file was not finished (the reason says why).
    Unfinished(String),
}

/// Reads the summary section of a file via its footer.
pub(crate) fn read_end(path: &Path) -> Result<FileEnd, BagError> {
    let mut file = File::open(path).map_err(|e| BagError::io(path, e))?;
    let mut sr = SummaryReader::new();
    while let Some(ev) = sr.next_event() {
        match ev {
            Ok(SummaryReadEvent::ReadRequest(n)) => {
                let got = file.read(sr.insert(n)).map_err(|e| BagError::io(path, e))?;
                sr.notify_read(got);
            }
            Ok(SummaryReadEvent::SeekRequest(to)) => {
                let pos = file.seek(to).map_err(|e| BagError::io(path, e))?;
                sr.notify_seeked(pos);
            }
            Err(e) => return Ok(FileEnd::Unfinished(e.to_string())),
        }
    }
    Ok(match sr.finish() {
        Some(s) => FileEnd::Summary(Box::new(s)),
        None => FileEnd::NoSummary,
    })
}

type Opened = (Source, Vec<Arc<ChannelInfo>>);

fn open_indexed(
    summary: &mcap::Summary,
    path: &Path,
    index: usize,
    opts: &ReadOptions,
) -> Result<Option<Opened>, BagError> {
    let has_messages = summary.stats.as_ref().is_none_or(|s| s.message_count > 0);
    if summary.chunk_indexes.is_empty() && has_messages {
        return Ok(None);
    }
    let mut ro = IndexedReaderOptions::new().with_order(ReadOrder::LogTime);
    if let Some(t) = &opts.topics {
        ro = ro.include_topics(t.iter().cloned());
    }
    if let Some(s) = opts.start_ns {
        ro = ro.starting_at(s);
    }
    if let Some(e) = opts.end_ns {
        ro = ro.ending_before(e);
    }
    let Ok(reader) = IndexedReader::new_with_options(summary, ro) else {
        return Ok(None);
    };
    let mut ids: Vec<&u16> = summary.channels.keys().collect();
    ids.sort();
    let channels: HashMap<u16, Arc<ChannelInfo>> = ids
        .into_iter()
        .map(|id| (*id, Arc::new(ChannelInfo::from_mcap(&summary.channels[id]))))
        .collect();
    let mut list: Vec<(u16, Arc<ChannelInfo>)> =
        channels.iter().map(|(k, v)| (*k, v.clone())).collect();
    list.sort_by_key(|(k, _)| *k);
    let file = File::open(path).map_err(|e| BagError::io(path, e))?;
    Ok(Some((
        Source::Indexed {
            path: path.to_path_buf(),
            file,
            reader: Box::new(reader),
            channels,
            buf: Vec::new(),
            index,
        },
        list.into_iter().map(|(_, c)| c).collect(),
    )))
}

type Linear = (
    VecDeque<BagMessage>,
    Vec<Arc<ChannelInfo>>,
    Option<FileDamage>,
    u64,
);

fn read_linear(path: &Path, index: usize, opts: &ReadOptions) -> Result<Linear, BagError> {
    let file = File::open(path).map_err(|e| BagError::io(path, e))?;
    let lo = LinearReaderOptions::default().with_skip_end_magic(true);
    let reader = mcap::io::MessageReader::new_with_options(BufReader::new(file), lo);
    let mut chans: HashMap<u16, Arc<ChannelInfo>> = HashMap::new();
    let mut msgs = Vec::new();
    let mut count = 0u64;
    let mut damage = None;
    for m in reader {
        match m {
            Ok(m) => {
                count += 1;
                let ch = chans
                    .entry(m.channel.id)
                    .or_insert_with(|| Arc::new(ChannelInfo::from_mcap(&m.channel)))
                    .clone();
                if opts.wants(&ch.topic, m.log_time) {
                    msgs.push(BagMessage {
                        channel: ch,
                        log_time_ns: m.log_time,
                        publish_time_ns: m.publish_time,
                        sequence: m.sequence,
                        data: m.data.into_owned(),
                        file_index: index,
                    });
                }
            }
            Err(e) => {
                damage = Some(FileDamage {
                    path: path.to_path_buf(),
                    messages_read: count,
                    error: e.to_string(),
                });
                break;
            }
        }
    }
    msgs.sort_by_key(|m| m.log_time_ns);
    let mut list: Vec<(u16, Arc<ChannelInfo>)> = chans.into_iter().collect();
    list.sort_by_key(|(k, _)| *k);
    Ok((
        msgs.into(),
        list.into_iter().map(|(_, c)| c).collect(),
        damage,
        count,
    ))
}
