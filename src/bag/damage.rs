//! What damage in a bag file cost: [`DamagedPart`], [`MessagesLost`], [`FileDamage`].

use std::fmt;
use std::path::PathBuf;

/// How many messages a damaged part held (and were therefore not read or not recovered).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MessagesLost {
    /// Messages known to be lost.
    pub at_least: u64,
    /// `at_least` is the exact count (`false`: more may be lost, e.g. the part had no message
    /// index and could not be decoded).
    pub exact: bool,
}

impl MessagesLost {
    /// Nothing lost (a repaired or ignored index, an unusable summary...).
    pub const NONE: MessagesLost = MessagesLost {
        at_least: 0,
        exact: true,
    };
    /// Lost, count unknown.
    pub const UNKNOWN: MessagesLost = MessagesLost {
        at_least: 0,
        exact: false,
    };

    /// Exactly `n` lost.
    pub fn exact(n: u64) -> MessagesLost {
        MessagesLost {
            at_least: n,
            exact: true,
        }
    }

    /// At least `n` lost.
    pub fn at_least(n: u64) -> MessagesLost {
        MessagesLost {
            at_least: n,
            exact: false,
        }
    }

    /// Whether any message may have been lost.
    pub fn any(&self) -> bool {
        self.at_least > 0 || !self.exact
    }
}

impl std::ops::Add for MessagesLost {
    type Output = MessagesLost;
    fn add(self, o: MessagesLost) -> MessagesLost {
        MessagesLost {
            at_least: self.at_least.saturating_add(o.at_least),
            exact: self.exact && o.exact,
        }
    }
}

impl std::iter::Sum for MessagesLost {
    fn sum<I: Iterator<Item = MessagesLost>>(it: I) -> MessagesLost {
        it.fold(MessagesLost::NONE, |a, b| a + b)
    }
}

impl fmt::Display for MessagesLost {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = |n: u64| if n == 1 { "" } else { "s" };
        match (self.at_least, self.exact) {
            (0, true) => write!(f, "no message lost"),
            (n, true) => write!(f, "{n} message{} lost", s(n)),
            (0, false) => write!(f, "an unknown number of messages lost"),
            (n, false) => write!(f, "at least {n} message{} lost", s(n)),
        }
    }
}

/// One damaged part of a file: skipped (its messages lost) or repaired/ignored (nothing lost,
/// e.g. an index field that disagrees with the chunk it describes).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DamagedPart {
    /// Byte offset in the file where the part starts.
    pub offset: u64,
    /// Bytes skipped from `offset` (`None`: nothing skipped, or not known).
    pub length: Option<u64>,
    /// What is wrong and what was done.
    pub what: String,
    /// Messages in the part that were not read.
    pub lost: MessagesLost,
    /// Log-time range the part claims (its chunk header or index; unverified) (ns).
    pub log_time_ns: Option<(u64, u64)>,
}

impl fmt::Display for DamagedPart {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "offset {}", self.offset)?;
        if let Some(n) = self.length {
            write!(f, " ({n} bytes)")?;
        }
        write!(f, ": {}; {}", self.what, self.lost)?;
        if let Some((a, b)) = self.log_time_ns {
            write!(f, " (log time {a}..={b} ns)")?;
        }
        Ok(())
    }
}

/// A damaged file: what could still be read and each damaged part.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileDamage {
    /// File.
    pub path: PathBuf,
    /// Messages that could be read from it (before topic/time filters).
    pub messages_read: u64,
    /// One line: how many parts, messages lost, the first part.
    pub error: String,
    /// Every damaged part, in file order.
    pub parts: Vec<DamagedPart>,
}

impl FileDamage {
    pub(crate) fn new(path: PathBuf, messages_read: u64, parts: Vec<DamagedPart>) -> FileDamage {
        let error = summary_line(&parts);
        FileDamage {
            path,
            messages_read,
            error,
            parts,
        }
    }

    /// Messages lost over all parts.
    pub fn messages_lost(&self) -> MessagesLost {
        self.parts.iter().map(|p| p.lost).sum()
    }

    /// Earliest log time any skipped part claims (`None` if no part lost messages; `Some(0)` if
    /// a part that lost messages has no known time range — it may precede everything).
    pub fn first_lost_log_time_ns(&self) -> Option<u64> {
        self.parts
            .iter()
            .filter(|p| p.lost.any())
            .map(|p| p.log_time_ns.map_or(0, |(a, _)| a))
            .min()
    }
}

/// "`n` damaged parts, `lost`: `first part`".
pub(crate) fn summary_line(parts: &[DamagedPart]) -> String {
    let lost: MessagesLost = parts.iter().map(|p| p.lost).sum();
    match parts {
        [] => "no damage".into(),
        [p] => p.to_string(),
        [p, ..] => format!("{} damaged parts, {lost}; first at {p}", parts.len()),
    }
}
