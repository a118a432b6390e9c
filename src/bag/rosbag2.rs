//! rosbag2 bag folders: a directory of `.mcap` files described by a `metadata.yaml`, the
//! layout `ros2 bag record` makes and `ros2 bag info/play` and `rosbags.rosbag2.Reader` open.
//!
//! * [`recording_folder`] gives a recorder its own new folder `<dir>/<prefix>_<UTC stamp>/`
//!   whose files are rosbag2's `<folder name>_<n>.mcap`.
//! * [`FolderMetadata`] keeps that folder's `metadata.yaml` describing the files a recorder has
//!   closed (the node and [`crate::bag::BackgroundRecorder::start_folder`] call it after every
//!   rotation and at finish).
//! * [`write_folder_metadata`] (re)writes it for any folder of `.mcap` files;
//!   [`recover_folder`] recovers a folder's unfinished or damaged files in place first.
//!
//! `metadata.yaml` is written in rosbag2's format **version 8** (ROS 2 Iron; read by Humble
//! through Rolling and by rosbags ≤ version 9): `offered_qos_profiles` is a YAML string inside
//! the YAML with integer policy codes — exactly the string our MCAP channels carry (see
//! [`crate::msgs::qos::offered_qos_yaml`]), so the two never disagree. `compression_format`
//! and `compression_mode` are empty: MCAP chunk compression is internal to each file.
//! `duration` is last minus first log time, as rosbag2 writes it; `custom_data` is `{}` and
//! `ros_distro` `""`. Only structurally complete files
//! (footer, summary with a valid CRC) are listed: a file still being written or cut short by a
//! crash is left out until it is closed or recovered. The check reads the summary, not the
//! chunks: a closed file whose chunk data was damaged later is listed until
//! [`recover_folder`] (`bag recover DIR`, which checks every chunk CRC) replaces it. The file is written atomically (temporary file, fsync, rename).

use std::collections::BTreeMap;
use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::error::BagError;
use super::reader::BagReader;
use super::recover::{RecoverReport, recover};
use super::scan::{DEFAULT_MAX_RECORD_BYTES, scan};
use super::time::utc_compact;
use super::writer::{FileSummary, RecorderConfig};
use crate::msgs::qos::OFFERED_QOS_PROFILES;

/// Name of a bag folder's metadata file.
pub const METADATA_FILE: &str = "metadata.yaml";
/// rosbag2 metadata format version written (8: QoS profiles as a YAML string, integer codes).
pub const METADATA_VERSION: u32 = 8;
/// rosbag2 storage plugin of our files.
pub const STORAGE_IDENTIFIER: &str = "mcap";
/// MCAP channel metadata key of the RIHS01 type hash (rosbag2 Iron and later).
const TOPIC_TYPE_HASH: &str = "topic_type_hash";

/// One topic of a bag file as `metadata.yaml` lists it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TopicEntry {
    /// Topic name.
    pub name: String,
    /// ROS type `pkg/msg/Type` (`""` for a channel without schema).
    pub type_name: String,
    /// Message encoding (`cdr`).
    pub serialization_format: String,
    /// The channel's `offered_qos_profiles` string (YAML; `""` if it has none).
    pub offered_qos_profiles: String,
    /// The channel's `topic_type_hash` (`""` if it has none).
    pub type_description_hash: String,
    /// Messages on this topic.
    pub message_count: u64,
}

/// One complete `.mcap` file of a folder.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileEntry {
    /// The file.
    pub path: PathBuf,
    /// Its name, relative to the folder (what `metadata.yaml` lists).
    pub name: String,
    /// First log time (ns since the epoch; 0 without messages).
    pub starting_time_ns: u64,
    /// Last minus first log time (ns; 0 without messages).
    pub duration_ns: u64,
    /// Messages in the file.
    pub message_count: u64,
    /// Its topics (by name, channels of one topic merged), including topics without messages.
    pub topics: Vec<TopicEntry>,
}

/// Describes a complete `.mcap` file from its summary (statistics, channels, schemas), without
/// reading its messages; a file without statistics is read through once to count them.
/// Errors: the file is unfinished or damaged ([`BagError::Rosbag2`]: recover it first), or
/// cannot be read.
pub fn describe_file(path: &Path) -> Result<FileEntry, BagError> {
    let bad = |why: String| BagError::Rosbag2 {
        path: path.to_path_buf(),
        why,
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| bad("not a file name".into()))?;
    let layout = scan(path, DEFAULT_MAX_RECORD_BYTES)?;
    if !layout.finished || !layout.parts.is_empty() {
        let what = layout
            .parts
            .first()
            .map_or("no summary".to_string(), |p| p.what.clone());
        return Err(bad(format!(
            "not a complete file ({what}); recover it first (symtrack bag recover)"
        )));
    }
    let mut topics: BTreeMap<String, TopicEntry> = BTreeMap::new();
    let mut add = |c: &mcap::records::Channel, type_name: String, n: u64| {
        let meta = |k: &str| c.metadata.get(k).cloned().unwrap_or_default();
        topics
            .entry(c.topic.clone())
            .or_insert_with(|| TopicEntry {
                name: c.topic.clone(),
                type_name,
                serialization_format: c.message_encoding.clone(),
                offered_qos_profiles: meta(OFFERED_QOS_PROFILES),
                type_description_hash: meta(TOPIC_TYPE_HASH),
                message_count: 0,
            })
            .message_count += n;
    };
    let (count, first, last) = match layout.summary.as_ref().and_then(|s| {
        s.statistics
            .as_ref()
            .filter(|_| !s.channels.is_empty())
            .map(|st| (s, st))
    }) {
        Some((s, st)) => {
            let mut ids: Vec<&u16> = s.channels.keys().collect();
            ids.sort();
            for id in ids {
                let c = &s.channels[id];
                let type_name = s
                    .schemas
                    .get(&c.schema_id)
                    .filter(|_| c.schema_id != 0)
                    .map_or(String::new(), |(h, _)| h.name.clone());
                let n = st.channel_message_counts.get(id).copied().unwrap_or(0);
                add(c, type_name, n);
            }
            (st.message_count, st.message_start_time, st.message_end_time)
        }
        None => {
            // No statistics (another writer's file): count the messages.
            let reader = BagReader::open([path])?;
            if let Some(d) = reader.damage().first() {
                return Err(bad(format!(
                    "damaged ({}); recover it first (symtrack bag recover)",
                    d.error
                )));
            }
            let mut per_topic: BTreeMap<String, (String, String, BTreeMap<String, String>, u64)> =
                BTreeMap::new();
            for c in reader.channels() {
                per_topic.entry(c.topic.clone()).or_insert((
                    c.type_name.clone(),
                    c.message_encoding.clone(),
                    c.metadata.clone(),
                    0,
                ));
            }
            let (mut count, mut first, mut last) = (0u64, u64::MAX, 0u64);
            for m in reader {
                let m = m?;
                count += 1;
                first = first.min(m.log_time_ns);
                last = last.max(m.log_time_ns);
                if let Some(t) = per_topic.get_mut(m.topic()) {
                    t.3 += 1;
                }
            }
            for (topic, (type_name, encoding, metadata, n)) in per_topic {
                let c = mcap::records::Channel {
                    id: 0,
                    schema_id: 0,
                    topic,
                    message_encoding: encoding,
                    metadata,
                };
                add(&c, type_name, n);
            }
            (count, first, last)
        }
    };
    let (starting_time_ns, duration_ns) = if count == 0 {
        (0, 0)
    } else {
        (first, last.saturating_sub(first))
    };
    Ok(FileEntry {
        path: path.to_path_buf(),
        name,
        starting_time_ns,
        duration_ns,
        message_count: count,
        topics: topics.into_values().collect(),
    })
}

/// The `metadata.yaml` text for `files` (listed in the given order, which is the order
/// `ros2 bag play` reads them in). Topics are merged over the files by name (the first file's
/// type, format, QoS and hash), with their total counts.
pub fn metadata_yaml(files: &[FileEntry]) -> Result<String, BagError> {
    let with_messages = || files.iter().filter(|f| f.message_count > 0);
    let start = with_messages().map(|f| f.starting_time_ns).min();
    let end = with_messages()
        .map(|f| f.starting_time_ns.saturating_add(f.duration_ns))
        .max();
    let (start, duration) = match (start, end) {
        (Some(a), Some(b)) => (a, b - a),
        _ => (0, 0),
    };
    let mut topics: Vec<TopicWithCount> = Vec::new();
    let mut index: BTreeMap<&str, usize> = BTreeMap::new();
    for t in files.iter().flat_map(|f| &f.topics) {
        match index.get(t.name.as_str()) {
            Some(&i) => topics[i].message_count += t.message_count,
            None => {
                index.insert(&t.name, topics.len());
                topics.push(TopicWithCount {
                    topic_metadata: TopicMetadata {
                        name: &t.name,
                        r#type: &t.type_name,
                        serialization_format: &t.serialization_format,
                        offered_qos_profiles: &t.offered_qos_profiles,
                        type_description_hash: &t.type_description_hash,
                    },
                    message_count: t.message_count,
                });
            }
        }
    }
    let doc = Document {
        rosbag2_bagfile_information: Information {
            version: METADATA_VERSION,
            storage_identifier: STORAGE_IDENTIFIER,
            duration: Nanoseconds {
                nanoseconds: duration,
            },
            starting_time: SinceEpoch {
                nanoseconds_since_epoch: start,
            },
            message_count: files.iter().map(|f| f.message_count).sum(),
            topics_with_message_count: topics,
            compression_format: "",
            compression_mode: "",
            relative_file_paths: files.iter().map(|f| f.name.as_str()).collect(),
            files: files
                .iter()
                .map(|f| FileInformation {
                    path: &f.name,
                    starting_time: SinceEpoch {
                        nanoseconds_since_epoch: f.starting_time_ns,
                    },
                    duration: Nanoseconds {
                        nanoseconds: f.duration_ns,
                    },
                    message_count: f.message_count,
                })
                .collect(),
            custom_data: BTreeMap::new(),
            ros_distro: "",
        },
    };
    serde_norway::to_string(&doc).map_err(|e| BagError::Rosbag2 {
        path: PathBuf::from(METADATA_FILE),
        why: e.to_string(),
    })
}

#[derive(Serialize)]
struct Document<'a> {
    rosbag2_bagfile_information: Information<'a>,
}

#[derive(Serialize)]
struct Information<'a> {
    version: u32,
    storage_identifier: &'a str,
    duration: Nanoseconds,
    starting_time: SinceEpoch,
    message_count: u64,
    topics_with_message_count: Vec<TopicWithCount<'a>>,
    compression_format: &'a str,
    compression_mode: &'a str,
    relative_file_paths: Vec<&'a str>,
    files: Vec<FileInformation<'a>>,
    /// Written `{}` (an empty map), which every reader decodes as a map; rosbags writes
    /// `null` for none, which C++ readers decoding a map might not accept.
    custom_data: BTreeMap<String, String>,
    ros_distro: &'a str,
}

#[derive(Serialize)]
struct Nanoseconds {
    nanoseconds: u64,
}

#[derive(Serialize)]
struct SinceEpoch {
    nanoseconds_since_epoch: u64,
}

#[derive(Serialize)]
struct TopicWithCount<'a> {
    topic_metadata: TopicMetadata<'a>,
    message_count: u64,
}

#[derive(Serialize)]
struct TopicMetadata<'a> {
    name: &'a str,
    r#type: &'a str,
    serialization_format: &'a str,
    offered_qos_profiles: &'a str,
    type_description_hash: &'a str,
}

#[derive(Serialize)]
struct FileInformation<'a> {
    path: &'a str,
    starting_time: SinceEpoch,
    duration: Nanoseconds,
    message_count: u64,
}

/// Writes `<dir>/metadata.yaml` for `files` atomically (temporary file in `dir`, fsync,
/// rename, directory fsync): a reader sees the old or the new file, never a partial one.
/// Errors: `files` is empty (rosbag2 readers refuse a bag without files) or I/O.
pub fn write_metadata(dir: &Path, files: &[FileEntry]) -> Result<PathBuf, BagError> {
    if files.is_empty() {
        return Err(BagError::Rosbag2 {
            path: dir.to_path_buf(),
            why: "no complete .mcap file to describe".into(),
        });
    }
    let text = metadata_yaml(files)?;
    let path = dir.join(METADATA_FILE);
    let tmp = dir.join(format!(".{METADATA_FILE}.tmp-{}", std::process::id()));
    let write = || -> io::Result<()> {
        let mut f = File::create(&tmp)?;
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        fs::rename(&tmp, &path)?;
        // Make the rename itself durable (best effort: not every platform opens directories).
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    };
    write().map_err(|e| {
        let _ = fs::remove_file(&tmp);
        BagError::io(&path, e)
    })?;
    Ok(path)
}

/// What [`write_folder_metadata`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FolderReport {
    /// The `metadata.yaml` written.
    pub metadata_path: PathBuf,
    /// Files listed, in the order written (first log time, then name).
    pub files: Vec<FileEntry>,
    /// `.mcap` files left out, with why (unfinished, damaged, not MCAP).
    pub skipped: Vec<(PathBuf, String)>,
}

/// The `.mcap` files directly in `dir`, sorted by name.
fn mcap_files(dir: &Path) -> Result<Vec<PathBuf>, BagError> {
    let mut found: Vec<PathBuf> = fs::read_dir(dir)
        .map_err(|e| BagError::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|q| q.is_file() && q.extension().is_some_and(|x| x == "mcap"))
        .collect();
    found.sort();
    Ok(found)
}

/// (Re)writes `<dir>/metadata.yaml` for every structurally complete `.mcap` file directly in
/// `dir` (e.g. a node recording, `replay --out` or `simulate` output), ordered by first log
/// time; chunk contents are not read (see the module doc). Files that are unfinished,
/// structurally damaged or not MCAP are left out and reported in
/// [`FolderReport::skipped`]. Errors: no complete file (nothing is written), I/O.
pub fn write_folder_metadata(dir: &Path) -> Result<FolderReport, BagError> {
    let mut files = Vec::new();
    let mut skipped = Vec::new();
    for p in mcap_files(dir)? {
        match describe_file(&p) {
            Ok(f) => files.push(f),
            Err(e) => skipped.push((p, e.to_string())),
        }
    }
    files.sort_by(|a, b| (a.starting_time_ns, &a.name).cmp(&(b.starting_time_ns, &b.name)));
    if files.is_empty() {
        let why = match skipped.first() {
            Some((_, e)) => format!(
                "no complete .mcap file ({} left out; first: {e})",
                skipped.len()
            ),
            None => "no .mcap file".into(),
        };
        return Err(BagError::Rosbag2 {
            path: dir.to_path_buf(),
            why,
        });
    }
    let metadata_path = write_metadata(dir, &files)?;
    Ok(FolderReport {
        metadata_path,
        files,
        skipped,
    })
}

/// Suffix given to a damaged original when it is recovered in place.
pub const DAMAGED_SUFFIX: &str = "damaged";

/// Recovers `file` in place: the original is renamed `<name>.damaged` (kept, and no longer
/// read as part of the bag: it does not end in `.mcap`), and [`recover`] writes what it holds
/// to `file`. If nothing could be saved, no new `file` is left. If recovery fails, the
/// original gets its name back. Refuses if `<name>.damaged` exists.
pub fn recover_in_place(file: &Path) -> Result<RecoverReport, BagError> {
    let mut damaged = file.as_os_str().to_owned();
    damaged.push(format!(".{DAMAGED_SUFFIX}"));
    let damaged = PathBuf::from(damaged);
    if damaged.exists() {
        return Err(BagError::Refused(
            damaged,
            "a damaged original of this file is already kept here",
        ));
    }
    fs::rename(file, &damaged).map_err(|e| BagError::io(file, e))?;
    match recover(&damaged, file) {
        Ok(r) => {
            if r.messages == 0 && r.attachments == 0 && r.metadata == 0 {
                let _ = fs::remove_file(file);
            }
            Ok(r)
        }
        Err(e) => {
            let _ = fs::rename(&damaged, file);
            Err(e)
        }
    }
}

/// What [`recover_folder`] did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FolderRecovery {
    /// Files recovered in place (their originals kept as `<name>.damaged`).
    pub recovered: Vec<RecoverReport>,
    /// Files that could not be recovered (not MCAP, nothing readable), with why.
    pub failed: Vec<(PathBuf, String)>,
    /// The `metadata.yaml` written afterwards.
    pub metadata: FolderReport,
}

/// Recovers every unfinished or damaged `.mcap` file of `dir` in place
/// ([`recover_in_place`]; each file is checked as [`BagReader`] reads it, chunk CRCs
/// included), then rewrites `metadata.yaml` ([`write_folder_metadata`]).
pub fn recover_folder(dir: &Path) -> Result<FolderRecovery, BagError> {
    let mut recovered = Vec::new();
    let mut failed = Vec::new();
    for p in mcap_files(dir)? {
        let damaged = match BagReader::open([&p]) {
            Ok(r) => !r.damage().is_empty(),
            Err(e @ BagError::Io { .. }) => return Err(e),
            Err(e) => {
                failed.push((p, e.to_string()));
                continue;
            }
        };
        if damaged {
            match recover_in_place(&p) {
                Ok(r) => recovered.push(r),
                Err(e @ BagError::Refused(..)) => return Err(e),
                Err(e) => failed.push((p, e.to_string())),
            }
        }
    }
    let metadata = write_folder_metadata(dir)?;
    Ok(FolderRecovery {
        recovered,
        failed,
        metadata,
    })
}

/// Gives a recording its own new rosbag2 folder: `<cfg.dir>/<cfg.prefix>_<UTC stamp of
/// now_ns>/` (`_2`, `_3`... appended if that exists: a folder is never reused), created here,
/// with files named `<folder name>_<n>.mcap` like rosbag2's. Returns the recorder settings
/// for it (everything else as in `cfg`).
pub fn recording_folder(cfg: &RecorderConfig, now_ns: u64) -> Result<RecorderConfig, BagError> {
    if cfg.prefix.is_empty() || cfg.prefix.contains(['/', '\\']) {
        return Err(BagError::InvalidConfig(
            "prefix must be a non-empty file name part without path separators".into(),
        ));
    }
    fs::create_dir_all(&cfg.dir).map_err(|e| BagError::io(&cfg.dir, e))?;
    let base = format!("{}_{}", cfg.prefix, utc_compact(now_ns));
    for k in 1..1000u32 {
        let name = if k == 1 {
            base.clone()
        } else {
            format!("{base}_{k}")
        };
        let dir = cfg.dir.join(&name);
        match fs::create_dir(&dir) {
            Ok(()) => {
                let mut out = cfg.clone();
                out.dir = dir;
                out.prefix = name;
                out.stamp_file_names = false;
                return Ok(out);
            }
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(BagError::io(&dir, e)),
        }
    }
    Err(BagError::Rosbag2 {
        path: cfg.dir.join(&base),
        why: "999 recording folders of this name exist already".into(),
    })
}

/// Keeps a recording folder's `metadata.yaml` describing the files its recorder has closed.
/// Each file is described once, when it appears in the recorder's closed list.
#[derive(Clone, Debug)]
pub struct FolderMetadata {
    dir: PathBuf,
    files: Vec<FileEntry>,
    seen: usize,
}

impl FolderMetadata {
    /// For the folder `dir`; writes nothing yet.
    pub fn new(dir: impl Into<PathBuf>) -> FolderMetadata {
        FolderMetadata {
            dir: dir.into(),
            files: Vec::new(),
            seen: 0,
        }
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Describes the files of `closed` (the recorder's closed files, in order) not seen yet and
    /// rewrites `metadata.yaml`; nothing to do when none is new. A file that cannot be described
    /// is left out (and the error returned) but is not retried.
    pub fn update(&mut self, closed: &[FileSummary]) -> Result<(), BagError> {
        if closed.len() <= self.seen {
            return Ok(());
        }
        let mut first_err = None;
        for f in &closed[self.seen..] {
            match describe_file(&f.path) {
                Ok(e) => self.files.push(e),
                Err(e) => {
                    first_err.get_or_insert(e);
                }
            }
        }
        self.seen = closed.len();
        if !self.files.is_empty() {
            write_metadata(&self.dir, &self.files)?;
        }
        first_err.map_or(Ok(()), Err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two recordings started in the same second get two folders (the second `_2`), so a run
    /// never writes into another run's folder; file names drop the stamp. Plumbing.
    #[test]
    fn a_recording_folder_is_never_reused() {
        let parent = std::env::temp_dir().join(format!("symtrack-rosbag2-{}", std::process::id()));
        let _ = fs::remove_dir_all(&parent);
        let cfg = RecorderConfig::new(&parent, "run");
        let t = 1_700_000_000_000_000_000;
        let a = recording_folder(&cfg, t).unwrap();
        let b = recording_folder(&cfg, t).unwrap();
        assert_eq!(a.prefix, "run_20231114T221320");
        assert_eq!(b.prefix, "run_20231114T221320_2");
        assert_eq!(a.dir, parent.join(&a.prefix));
        assert!(a.dir.is_dir() && b.dir.is_dir() && !a.stamp_file_names);
        fs::remove_dir_all(&parent).ok();
    }

    /// The YAML parses back (with serde_norway, the emitter's own parser: plumbing; rosbags
    /// is the independent reader in tests/rosbag2_folder.rs) into rosbag2's keys, and the
    /// multi-line QoS string comes back byte for byte. Totals: start = earliest file start,
    /// duration to the latest file end, counts summed per topic.
    #[test]
    fn metadata_yaml_has_rosbag2_keys_and_totals() {
        let qos = crate::msgs::qos::offered_qos_yaml(&[crate::msgs::QosProfile::sensor_data()]);
        let topic = |n: u64| TopicEntry {
            name: "/a".into(),
            type_name: "pkg/msg/T".into(),
            serialization_format: "cdr".into(),
            offered_qos_profiles: qos.clone(),
            type_description_hash: String::new(),
            message_count: n,
        };
        let file = |name: &str, start: u64, dur: u64, n: u64| FileEntry {
            path: PathBuf::from(name),
            name: name.into(),
            starting_time_ns: start,
            duration_ns: dur,
            message_count: n,
            topics: vec![topic(n)],
        };
        let text =
            metadata_yaml(&[file("b_0.mcap", 100, 50, 3), file("b_1.mcap", 200, 10, 2)]).unwrap();
        let v: serde_json::Value = serde_norway::from_str(&text).unwrap();
        let i = &v["rosbag2_bagfile_information"];
        assert_eq!(i["version"], 8);
        assert_eq!(i["storage_identifier"], "mcap");
        assert_eq!(i["starting_time"]["nanoseconds_since_epoch"], 100);
        assert_eq!(i["duration"]["nanoseconds"], 110);
        assert_eq!(i["message_count"], 5);
        assert_eq!(i["relative_file_paths"][1], "b_1.mcap");
        assert_eq!(i["files"][1]["duration"]["nanoseconds"], 10);
        let t = &i["topics_with_message_count"][0];
        assert_eq!(t["message_count"], 5);
        assert_eq!(t["topic_metadata"]["type"], "pkg/msg/T");
        assert_eq!(t["topic_metadata"]["offered_qos_profiles"], qos.as_str());
        assert_eq!(i["compression_format"], "");
        assert_eq!(i["custom_data"], serde_json::json!({}));
    }
}
