//! Errors of the bag module.

use std::io;
use std::path::PathBuf;

use crate::msgs::MsgError;

/// What went wrong while recording, reading or recovering a bag.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// File system error on `path`.
    #[error("{path}: {source}")]
    Io {
        /// File or directory concerned.
        path: PathBuf,
        /// Cause.
        #[source]
        source: io::Error,
    },
    /// The MCAP library rejected data or failed on `path`.
    #[error("{path}: MCAP: {source}")]
    Mcap {
        /// File concerned.
        path: PathBuf,
        /// Cause.
        #[source]
        source: mcap::McapError,
    },
    /// A recorder setting is out of range.
    #[error("invalid recorder config: {0}")]
    InvalidConfig(String),
    /// A topic was written with a type other than the one it was declared with.
    #[error("topic {topic} is recorded as {existing}, cannot also record {requested}")]
    TopicTypeMismatch {
        /// Topic.
        topic: String,
        /// Type it was declared with.
        existing: String,
        /// Type of the rejected write.
        requested: String,
    },
    /// The background recording thread could not start, failed or stopped early.
    #[error("recorder thread: {0}")]
    Thread(String),
    /// The recorder was used after a failed write left it without a writable file.
    #[error("recorder is closed after an earlier error")]
    Closed,
    /// A bag path names neither an `.mcap` file nor a directory containing some.
    #[error("{0}: no .mcap file found")]
    NoMcapFiles(PathBuf),
    /// Strict reading: a file is damaged (cut short by a crash, a chunk CRC mismatch, sizes
    /// that cannot be right...).
    #[error("{path}: damaged: {error} ({messages} messages readable)")]
    Truncated {
        /// File.
        path: PathBuf,
        /// Messages that could be read despite the damage.
        messages: u64,
        /// What is damaged (see [`super::FileDamage::error`]).
        error: String,
    },
    /// The file is not MCAP at all (no MCAP magic, no header record after a damaged one).
    #[error("{path}: not an MCAP file: {why}")]
    NotMcap {
        /// File.
        path: PathBuf,
        /// What it looks like instead.
        why: String,
    },
    /// The file starts like MCAP but holds nothing readable (only the magic, or no record
    /// and no chunk anywhere after it).
    #[error("{path}: unreadable MCAP file: {why}")]
    Unreadable {
        /// File.
        path: PathBuf,
        /// What was found.
        why: String,
    },
    /// A block that passed the check at open failed when read again (the file changed?).
    #[error(
        "{path}: offset {offset}: {error} (it was readable when the file was opened: did the file change?)"
    )]
    ReadFailed {
        /// File.
        path: PathBuf,
        /// Offset of the block.
        offset: u64,
        /// Decoder's complaint.
        error: String,
    },
    /// A message could not be decoded as the requested type.
    #[error("topic {topic}: message of type {found} requested as {requested}")]
    WrongType {
        /// Topic.
        topic: String,
        /// Type recorded on the channel.
        found: String,
        /// Type asked for.
        requested: String,
    },
    /// CDR decoding failed.
    #[error("topic {topic}: {source}")]
    Cdr {
        /// Topic.
        topic: String,
        /// Cause.
        #[source]
        source: MsgError,
    },
    /// A rosbag2 folder's `metadata.yaml` cannot describe a file or the folder (a file not
    /// finished, no complete file at all, a folder name that cannot be made).
    #[error("{path}: rosbag2 metadata: {why}")]
    Rosbag2 {
        /// File or folder concerned.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// Recovery would overwrite its input or an existing file.
    #[error("refusing to write {0}: {1}")]
    Refused(PathBuf, &'static str),
}

impl BagError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: io::Error) -> BagError {
        BagError::Io {
            path: path.into(),
            source,
        }
    }

    pub(crate) fn mcap(path: impl Into<PathBuf>, source: mcap::McapError) -> BagError {
        BagError::Mcap {
            path: path.into(),
            source,
        }
    }
}
