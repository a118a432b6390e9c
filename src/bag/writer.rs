//! [`Recorder`]: writes ROS 2 bags (rosbag2's MCAP layout) with rotation.

use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use mcap::records::MessageHeader;
use mcap::{WriteOptions, Writer};
use serde::{Deserialize, Serialize};

use super::error::BagError;
use super::time::utc_compact;
use crate::msgs::qos::{OFFERED_QOS_PROFILES, QosProfile, offered_qos_yaml};
use crate::msgs::schema::MESSAGE_ENCODING_CDR;
use crate::msgs::{RosMessage, TypeInfo};

/// MCAP profile of ROS 2 bags (rosbags refuses others; the mcap crate's default is `""`).
pub const ROS2_PROFILE: &str = "ros2";

/// Chunk compression.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BagCompression {
    /// Uncompressed chunks (rosbag2's default).
    None,
    /// Zstandard (rosbag2 preset `zstd_fast`/`zstd_small`).
    #[default]
    Zstd,
    /// LZ4 frame.
    Lz4,
}

impl BagCompression {
    pub(crate) fn to_mcap(self) -> Option<mcap::Compression> {
        match self {
            BagCompression::None => None,
            BagCompression::Zstd => Some(mcap::Compression::Zstd),
            BagCompression::Lz4 => Some(mcap::Compression::Lz4),
        }
    }

    /// The name in MCAP chunk records (`""`, `zstd`, `lz4`).
    pub fn mcap_name(self) -> &'static str {
        match self {
            BagCompression::None => "",
            BagCompression::Zstd => "zstd",
            BagCompression::Lz4 => "lz4",
        }
    }
}

impl FromStr for BagCompression {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "none" | "" => Ok(BagCompression::None),
            "zstd" => Ok(BagCompression::Zstd),
            "lz4" => Ok(BagCompression::Lz4),
            _ => Err(format!("unknown compression {s:?} (none, zstd, lz4)")),
        }
    }
}

impl fmt::Display for BagCompression {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            BagCompression::None => "none",
            BagCompression::Zstd => "zstd",
            BagCompression::Lz4 => "lz4",
        })
    }
}

/// Recorder settings. [`RecorderConfig::new`] gives the defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct RecorderConfig {
    /// Directory of the bag files (created if missing).
    pub dir: PathBuf,
    /// File name prefix: files are `<prefix>_<YYYYmmddTHHMMSS>_<n>.mcap`, the time being the
    /// log time (UTC) of the file's first message and `n` counting the files of this recorder
    /// from 0 (raised further if such a file exists: files are never overwritten).
    pub prefix: String,
    /// Put the UTC stamp in file names (default true). False gives rosbag2's own names,
    /// `<prefix>_<n>.mcap`, for a bag folder named `<prefix>` (see [`crate::bag::rosbag2`]).
    pub stamp_file_names: bool,
    /// Chunk compression. Default zstd.
    pub compression: BagCompression,
    /// Target uncompressed chunk size (bytes, ≥ 1): a chunk is closed at the first write after
    /// it exceeds this. Default 1 MiB.
    pub chunk_size_bytes: u64,
    /// Rotate at the first write after the file's size on disk reaches this (bytes, ≥ 1). The
    /// size counts what reached the file; the open chunk's compressor may hold more, so a file
    /// can exceed the limit by up to one chunk plus the summary. Default none.
    pub max_file_bytes: Option<u64>,
    /// Rotate at the first write whose log time is at least this much later than the first
    /// log time of the current file (log time, not wall time, so replays and simulations
    /// rotate like live recordings). Default none.
    pub max_file_duration: Option<Duration>,
    /// Close the open chunk and flush to the OS at the first write at least this long (wall
    /// time) after the previous flush; bounds what a crash loses. [`Recorder::flush`] does
    /// the same on demand (call it from a timer when messages may stop). Default 2 s.
    pub flush_interval: Option<Duration>,
    /// `fsync` each file when it is closed (rotation, finish). Default true.
    pub fsync_on_close: bool,
    /// MCAP header `library` string.
    pub library: String,
}

impl RecorderConfig {
    /// Defaults as documented on the fields.
    pub fn new(dir: impl Into<PathBuf>, prefix: impl Into<String>) -> RecorderConfig {
        RecorderConfig {
            dir: dir.into(),
            prefix: prefix.into(),
            stamp_file_names: true,
            compression: BagCompression::Zstd,
            chunk_size_bytes: 1024 * 1024,
            max_file_bytes: None,
            max_file_duration: None,
            flush_interval: Some(Duration::from_secs(2)),
            fsync_on_close: true,
            library: format!("symtrack/{}", env!("CARGO_PKG_VERSION")),
        }
    }

    fn validate(&self) -> Result<(), BagError> {
        let bad = |m: &str| Err(BagError::InvalidConfig(m.to_string()));
        if self.prefix.is_empty() || self.prefix.contains(['/', '\\']) {
            return bad("prefix must be a non-empty file name part without path separators");
        }
        if self.chunk_size_bytes == 0 {
            return bad("chunk_size_bytes must be ≥ 1");
        }
        if self.max_file_bytes == Some(0) {
            return bad("max_file_bytes must be ≥ 1");
        }
        if self.max_file_duration == Some(Duration::ZERO) {
            return bad("max_file_duration must be > 0");
        }
        Ok(())
    }
}

/// One closed bag file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileSummary {
    /// Path of the file.
    pub path: PathBuf,
    /// Messages in it.
    pub message_count: u64,
    /// First and last log time (ns), `None` without messages.
    pub log_time_range: Option<(u64, u64)>,
    /// Size in bytes.
    pub bytes: u64,
}

/// What [`Recorder::finish`] returns: every file written, in order.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RecordingSummary {
    /// Files in creation order.
    pub files: Vec<FileSummary>,
}

impl RecordingSummary {
    /// Messages over all files.
    pub fn message_count(&self) -> u64 {
        self.files.iter().map(|f| f.message_count).sum()
    }
}

/// `Write + Seek` wrapper that publishes the largest offset written (= file size).
struct SizeTracking<W> {
    inner: W,
    pos: u64,
    size: Arc<AtomicU64>,
}

impl<W: Write> Write for SizeTracking<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.pos += n as u64;
        self.size.fetch_max(self.pos, Ordering::Relaxed);
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

impl<W: Seek> Seek for SizeTracking<W> {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.pos = self.inner.seek(pos)?;
        Ok(self.pos)
    }
}

type McapFile = Writer<SizeTracking<BufWriter<File>>>;

struct Topic {
    info: TypeInfo,
    metadata: BTreeMap<String, String>,
    sequence: u32,
}

struct OpenFile {
    path: PathBuf,
    writer: McapFile,
    size: Arc<AtomicU64>,
    channels: HashMap<String, u16>,
    first_log_time: u64,
    range: Option<(u64, u64)>,
    messages: u64,
    last_flush: Instant,
}

/// Records messages into ROS 2 bags: MCAP profile `ros2`, one `ros2msg` schema (with
/// dependencies) per type, channels with message encoding `cdr` and `offered_qos_profiles`
/// metadata, chunked (zstd/lz4/none), summary with chunk indexes and statistics, rotation by
/// size and/or log-time duration.
///
/// Files are created lazily at the first message. Every file gets the schemas and channels of
/// all topics declared so far. A file cut short by a crash is readable up to its last closed
/// chunk ([`crate::bag::BagReader`], [`crate::bag::recover`]). Dropping the recorder closes the
/// current file but discards errors: call [`Recorder::finish`].
///
/// Synchronous: at high rates run it on its own thread behind a channel.
pub struct Recorder {
    cfg: RecorderConfig,
    topics: BTreeMap<String, Topic>,
    current: Option<OpenFile>,
    closed: Vec<FileSummary>,
    next_index: u64,
    failed: bool,
}

impl Recorder {
    /// Checks the config and creates the directory; opens no file yet.
    pub fn new(cfg: RecorderConfig) -> Result<Recorder, BagError> {
        cfg.validate()?;
        fs::create_dir_all(&cfg.dir).map_err(|e| BagError::io(&cfg.dir, e))?;
        Ok(Recorder {
            cfg,
            topics: BTreeMap::new(),
            current: None,
            closed: Vec::new(),
            next_index: 0,
            failed: false,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &RecorderConfig {
        &self.cfg
    }

    /// Declares a topic with its type and offered QoS profiles (one per publisher; may be
    /// empty). Needed only to set QoS: [`Recorder::write`] declares unknown topics with
    /// [`QosProfile::default_reliable`]. Re-declaring with the same type updates the QoS for
    /// files opened later.
    pub fn add_topic(
        &mut self,
        topic: &str,
        info: &TypeInfo,
        qos: &[QosProfile],
    ) -> Result<(), BagError> {
        let metadata = BTreeMap::from([(OFFERED_QOS_PROFILES.to_string(), offered_qos_yaml(qos))]);
        if let Some(t) = self.topics.get_mut(topic) {
            if t.info != *info {
                return Err(mismatch(topic, &t.info, info));
            }
            t.metadata = metadata;
            return Ok(());
        }
        self.topics.insert(
            topic.to_string(),
            Topic {
                info: info.clone(),
                metadata,
                sequence: 0,
            },
        );
        if let Some(f) = self.current.as_mut() {
            let t = &self.topics[topic];
            let id = match add_channel(&mut f.writer, &f.path, topic, t) {
                Ok(id) => id,
                Err(e) => {
                    // The mcap writer cannot continue after an I/O error; keep what is on disk.
                    self.failed = true;
                    self.current = None;
                    return Err(e);
                }
            };
            f.channels.insert(topic.to_string(), id);
        }
        Ok(())
    }

    /// Writes one message: `data` is the CDR payload with its 4-byte encapsulation header (as
    /// rosbag2 stores it), `log_time_ns` the receipt time and `publish_time_ns` the publisher's
    /// time (pass `log_time_ns` if unknown), both ns since the Unix epoch.
    pub fn write(
        &mut self,
        topic: &str,
        info: &TypeInfo,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        if self.failed {
            return Err(BagError::Closed);
        }
        match self.topics.get(topic) {
            Some(t) if t.info != *info => return Err(mismatch(topic, &t.info, info)),
            Some(_) => {}
            None => self.add_topic(topic, info, &[QosProfile::default_reliable()])?,
        }
        let r = self.write_inner(topic, log_time_ns, publish_time_ns, data);
        if r.is_err() {
            // The mcap writer cannot continue after an I/O error; keep what is on disk.
            self.failed = true;
            self.current = None;
        }
        r
    }

    /// Encodes `msg` with [`RosMessage::to_cdr`] and writes it.
    pub fn write_msg<M: RosMessage>(
        &mut self,
        topic: &str,
        log_time_ns: u64,
        publish_time_ns: u64,
        msg: &M,
    ) -> Result<(), BagError> {
        self.write(
            topic,
            M::type_info(),
            log_time_ns,
            publish_time_ns,
            &msg.to_cdr(),
        )
    }

    fn write_inner(
        &mut self,
        topic: &str,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        if let Some(f) = &self.current {
            let too_big = self
                .cfg
                .max_file_bytes
                .is_some_and(|m| f.size.load(Ordering::Relaxed) >= m);
            let too_long = self
                .cfg
                .max_file_duration
                .is_some_and(|d| log_time.saturating_sub(f.first_log_time) as u128 >= d.as_nanos());
            if too_big || too_long {
                self.close_current()?;
            }
        }
        if self.current.is_none() {
            self.current = Some(self.open_file(log_time)?);
        }
        let t = self.topics.get_mut(topic).expect("declared above");
        t.sequence = t.sequence.wrapping_add(1);
        let f = self.current.as_mut().expect("opened above");
        let header = MessageHeader {
            channel_id: f.channels[topic],
            sequence: t.sequence,
            log_time,
            publish_time,
        };
        f.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| BagError::mcap(&f.path, e))?;
        f.messages += 1;
        f.range = Some(match f.range {
            None => (log_time, log_time),
            Some((a, b)) => (a.min(log_time), b.max(log_time)),
        });
        if self
            .cfg
            .flush_interval
            .is_some_and(|i| f.last_flush.elapsed() >= i)
        {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the open chunk and hands everything written so far to the OS: after this a
    /// crash (even `kill -9`) loses nothing already written. No-op without an open file.
    pub fn flush(&mut self) -> Result<(), BagError> {
        if let Some(f) = self.current.as_mut() {
            f.writer.flush().map_err(|e| BagError::mcap(&f.path, e))?;
            f.last_flush = Instant::now();
        }
        Ok(())
    }

    /// The file being written, if any.
    pub fn current_file(&self) -> Option<&Path> {
        self.current.as_ref().map(|f| f.path.as_path())
    }

    /// Files closed so far (rotation), in order.
    pub fn closed_files(&self) -> &[FileSummary] {
        &self.closed
    }

    /// Closes the current file now; the next write opens a new one.
    pub fn rotate(&mut self) -> Result<(), BagError> {
        self.close_current()
    }

    /// Finishes the current file (summary, indexes, statistics, footer) and returns all files.
    pub fn finish(mut self) -> Result<RecordingSummary, BagError> {
        self.close_current()?;
        Ok(RecordingSummary {
            files: std::mem::take(&mut self.closed),
        })
    }

    fn open_file(&mut self, first_log_time: u64) -> Result<OpenFile, BagError> {
        let stamp = if self.cfg.stamp_file_names {
            format!("_{}", utc_compact(first_log_time))
        } else {
            String::new()
        };
        let (path, file) = loop {
            let path = self.cfg.dir.join(format!(
                "{}{}_{}.mcap",
                self.cfg.prefix, stamp, self.next_index
            ));
            self.next_index += 1;
            match OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(f) => break (path, f),
                Err(e)
                    if e.kind() == io::ErrorKind::AlreadyExists && self.next_index < 1_000_000 =>
                {
                    continue;
                }
                Err(e) => return Err(BagError::io(&path, e)),
            }
        };
        let size = Arc::new(AtomicU64::new(0));
        let sink = SizeTracking {
            inner: BufWriter::with_capacity(256 * 1024, file),
            pos: 0,
            size: size.clone(),
        };
        let mut writer = WriteOptions::new()
            .profile(ROS2_PROFILE)
            .library(self.cfg.library.clone())
            .compression(self.cfg.compression.to_mcap())
            .chunk_size(Some(self.cfg.chunk_size_bytes))
            .create(sink)
            .map_err(|e| BagError::mcap(&path, e))?;
        let mut channels = HashMap::new();
        for (name, t) in &self.topics {
            channels.insert(name.clone(), add_channel(&mut writer, &path, name, t)?);
        }
        Ok(OpenFile {
            path,
            writer,
            size,
            channels,
            first_log_time,
            range: None,
            messages: 0,
            last_flush: Instant::now(),
        })
    }

    fn close_current(&mut self) -> Result<(), BagError> {
        let Some(mut f) = self.current.take() else {
            return Ok(());
        };
        f.writer.finish().map_err(|e| BagError::mcap(&f.path, e))?;
        let sink = f.writer.into_inner();
        let file = sink
            .inner
            .into_inner()
            .map_err(|e| BagError::io(&f.path, e.into_error()))?;
        if self.cfg.fsync_on_close {
            file.sync_all().map_err(|e| BagError::io(&f.path, e))?;
        }
        let bytes = file.metadata().map_err(|e| BagError::io(&f.path, e))?.len();
        self.closed.push(FileSummary {
            path: f.path,
            message_count: f.messages,
            log_time_range: f.range,
            bytes,
        });
        Ok(())
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        let _ = self.close_current();
    }
}

fn mismatch(topic: &str, existing: &TypeInfo, requested: &TypeInfo) -> BagError {
    let name = |t: &TypeInfo| {
        if existing.type_name == requested.type_name {
            format!("{} (different schema text)", t.type_name)
        } else {
            t.type_name.clone()
        }
    };
    BagError::TopicTypeMismatch {
        topic: topic.to_string(),
        existing: name(existing),
        requested: name(requested),
    }
}

fn add_channel(
    writer: &mut McapFile,
    path: &Path,
    topic: &str,
    t: &Topic,
) -> Result<u16, BagError> {
    let schema_id = writer
        .add_schema(
            &t.info.type_name,
            &t.info.schema_encoding,
            t.info.schema.as_bytes(),
        )
        .map_err(|e| BagError::mcap(path, e))?;
    writer
        .add_channel(schema_id, topic, MESSAGE_ENCODING_CDR, &t.metadata)
        .map_err(|e| BagError::mcap(path, e))
}
