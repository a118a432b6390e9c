//! QoS profiles as rosbag2 stores them in the `offered_qos_profiles` channel metadata.
//!
//! The value is a YAML list with one entry per publisher. Two spellings exist: the integer
//! ("version 8") form and the lower-case string ("version 9") form. The C++ reader assumes
//! version 8 (integers) when the bag has no `rosbag2` metadata record, which is how
//! [`crate::bag::Recorder`] writes bags, so [`offered_qos_yaml`] writes integers. The parser
//! accepts both (rosbags writes strings).

use serde_norway::Value;

use super::error::MsgError;

/// Channel metadata key of the QoS list.
pub const OFFERED_QOS_PROFILES: &str = "offered_qos_profiles";

macro_rules! qos_enum {
    ($(#[$m:meta])* $name:ident { $($(#[$vm:meta])* $v:ident = $n:literal, $s:literal;)* }) => {
        $(#[$m])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum $name { $($(#[$vm])* $v = $n,)* }
        impl $name {
            /// Integer (version 8) code.
            pub fn code(self) -> i64 { self as i64 }
            /// Lower-case (version 9) name.
            pub fn name(self) -> &'static str { match self { $($name::$v => $s,)* } }
            fn from_code(c: i64) -> Option<Self> { match c { $($n => Some($name::$v),)* _ => None } }
            fn from_name(s: &str) -> Option<Self> {
                let s = s.to_ascii_lowercase();
                match s.as_str() { $($s => Some($name::$v),)* _ => None }
            }
        }
    };
}

qos_enum!(
    /// History policy.
    History {
        /// RMW default.
        SystemDefault = 0, "system_default";
        /// Keep the last `depth` samples.
        KeepLast = 1, "keep_last";
        /// Keep all samples.
        KeepAll = 2, "keep_all";
        /// Unknown.
        Unknown = 3, "unknown";
    }
);
qos_enum!(
    /// Reliability policy.
    Reliability {
        /// RMW default.
        SystemDefault = 0, "system_default";
        /// Reliable.
        Reliable = 1, "reliable";
        /// Best effort.
        BestEffort = 2, "best_effort";
        /// Unknown.
        Unknown = 3, "unknown";
        /// Match the majority of endpoints (Iron+).
        BestAvailable = 4, "best_available";
    }
);
qos_enum!(
    /// Durability policy.
    Durability {
        /// RMW default.
        SystemDefault = 0, "system_default";
        /// Late joiners get the last samples.
        TransientLocal = 1, "transient_local";
        /// Volatile.
        Volatile = 2, "volatile";
        /// Unknown.
        Unknown = 3, "unknown";
        /// Match the majority of endpoints (Iron+).
        BestAvailable = 4, "best_available";
    }
);
qos_enum!(
    /// Liveliness policy.
    Liveliness {
        /// RMW default.
        SystemDefault = 0, "system_default";
        /// Automatic.
        Automatic = 1, "automatic";
        /// Manual by node (deprecated in ROS 2).
        ManualByNode = 2, "manual_by_node";
        /// Manual by topic.
        ManualByTopic = 3, "manual_by_topic";
        /// Unknown.
        Unknown = 4, "unknown";
        /// Match the majority of endpoints (Iron+).
        BestAvailable = 5, "best_available";
    }
);

/// A QoS duration `{sec, nsec}`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct QosDuration {
    /// Seconds.
    pub sec: i64,
    /// Nanoseconds.
    pub nsec: i64,
}

impl QosDuration {
    /// `RMW_DURATION_INFINITE` as rosbag2 writes it.
    pub const INFINITE: QosDuration = QosDuration {
        sec: 9_223_372_036,
        nsec: 854_775_807,
    };
    /// `{0, 0}`: unspecified (RMW default).
    pub const UNSPECIFIED: QosDuration = QosDuration { sec: 0, nsec: 0 };
}

/// One offered QoS profile.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct QosProfile {
    /// History.
    pub history: History,
    /// Depth (for `KeepLast`).
    pub depth: u32,
    /// Reliability.
    pub reliability: Reliability,
    /// Durability.
    pub durability: Durability,
    /// Deadline.
    pub deadline: QosDuration,
    /// Lifespan.
    pub lifespan: QosDuration,
    /// Liveliness.
    pub liveliness: Liveliness,
    /// Liveliness lease duration.
    pub liveliness_lease_duration: QosDuration,
    /// `avoid_ros_namespace_conventions`.
    pub avoid_ros_namespace_conventions: bool,
}

impl QosProfile {
    /// ROS "sensor data": best effort, volatile, keep last 5.
    pub fn sensor_data() -> QosProfile {
        QosProfile {
            reliability: Reliability::BestEffort,
            depth: 5,
            ..QosProfile::default_reliable()
        }
    }

    /// ROS default: reliable, volatile, keep last 10.
    pub fn default_reliable() -> QosProfile {
        QosProfile {
            history: History::KeepLast,
            depth: 10,
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
            deadline: QosDuration::INFINITE,
            lifespan: QosDuration::INFINITE,
            liveliness: Liveliness::Automatic,
            liveliness_lease_duration: QosDuration::INFINITE,
            avoid_ros_namespace_conventions: false,
        }
    }

    /// Latched: reliable, transient local, keep last 1.
    pub fn latched() -> QosProfile {
        QosProfile {
            durability: Durability::TransientLocal,
            depth: 1,
            ..QosProfile::default_reliable()
        }
    }
}

/// `offered_qos_profiles` value in the integer (version 8) form.
pub fn offered_qos_yaml(profiles: &[QosProfile]) -> String {
    if profiles.is_empty() {
        return "[]".to_string();
    }
    let d = |d: QosDuration| format!("\n    sec: {}\n    nsec: {}", d.sec, d.nsec);
    profiles
        .iter()
        .map(|p| {
            format!(
                "- history: {}\n  depth: {}\n  reliability: {}\n  durability: {}\n  deadline:{}\n  lifespan:{}\n  liveliness: {}\n  liveliness_lease_duration:{}\n  avoid_ros_namespace_conventions: {}",
                p.history.code(),
                p.depth,
                p.reliability.code(),
                p.durability.code(),
                d(p.deadline),
                d(p.lifespan),
                p.liveliness.code(),
                d(p.liveliness_lease_duration),
                p.avoid_ros_namespace_conventions
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Parses an `offered_qos_profiles` value (integer or string form; missing keys take the
/// values of [`QosProfile::default_reliable`]; an empty string is an empty list).
pub fn parse_offered_qos_yaml(yaml: &str) -> Result<Vec<QosProfile>, MsgError> {
    if yaml.trim().is_empty() {
        return Ok(Vec::new());
    }
    let v: Value = serde_norway::from_str(yaml).map_err(|e| MsgError::Qos(e.to_string()))?;
    let items = match v {
        Value::Sequence(s) => s,
        Value::Null => return Ok(Vec::new()),
        other => return Err(MsgError::Qos(format!("expected a list, got {other:?}"))),
    };
    items.iter().map(parse_profile).collect()
}

fn parse_profile(v: &Value) -> Result<QosProfile, MsgError> {
    let Value::Mapping(m) = v else {
        return Err(MsgError::Qos(format!("expected a mapping, got {v:?}")));
    };
    let get = |k: &str| m.get(Value::String(k.to_string()));
    let mut p = QosProfile::default_reliable();
    fn policy<T>(
        v: Option<&Value>,
        key: &str,
        from_code: fn(i64) -> Option<T>,
        from_name: fn(&str) -> Option<T>,
        slot: &mut T,
    ) -> Result<(), MsgError> {
        let Some(v) = v else { return Ok(()) };
        let parsed = match v {
            Value::Number(n) => n.as_i64().and_then(from_code),
            Value::String(s) => from_name(s),
            _ => None,
        };
        *slot = parsed.ok_or_else(|| MsgError::Qos(format!("bad {key}: {v:?}")))?;
        Ok(())
    }
    fn duration(v: Option<&Value>, key: &str, slot: &mut QosDuration) -> Result<(), MsgError> {
        let Some(v) = v else { return Ok(()) };
        let bad = || MsgError::Qos(format!("bad {key}: {v:?}"));
        let Value::Mapping(m) = v else {
            return Err(bad());
        };
        let f = |k: &str| m.get(Value::String(k.to_string())).and_then(Value::as_i64);
        *slot = QosDuration {
            sec: f("sec").ok_or_else(bad)?,
            nsec: f("nsec").ok_or_else(bad)?,
        };
        Ok(())
    }
    policy(
        get("history"),
        "history",
        History::from_code,
        History::from_name,
        &mut p.history,
    )?;
    policy(
        get("reliability"),
        "reliability",
        Reliability::from_code,
        Reliability::from_name,
        &mut p.reliability,
    )?;
    policy(
        get("durability"),
        "durability",
        Durability::from_code,
        Durability::from_name,
        &mut p.durability,
    )?;
    policy(
        get("liveliness"),
        "liveliness",
        Liveliness::from_code,
        Liveliness::from_name,
        &mut p.liveliness,
    )?;
    if let Some(d) = get("depth") {
        p.depth = d
            .as_u64()
            .and_then(|d| u32::try_from(d).ok())
            .ok_or_else(|| MsgError::Qos(format!("bad depth: {d:?}")))?;
    }
    duration(get("deadline"), "deadline", &mut p.deadline)?;
    duration(get("lifespan"), "lifespan", &mut p.lifespan)?;
    duration(
        get("liveliness_lease_duration"),
        "liveliness_lease_duration",
        &mut p.liveliness_lease_duration,
    )?;
    if let Some(b) = get("avoid_ros_namespace_conventions") {
        p.avoid_ros_namespace_conventions = b
            .as_bool()
            .ok_or_else(|| MsgError::Qos(format!("bad avoid_ros_namespace_conventions: {b:?}")))?;
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integer_form_round_trips() {
        let ps = [QosProfile::sensor_data(), QosProfile::latched()];
        let y = offered_qos_yaml(&ps);
        assert!(y.starts_with("- history: 1\n  depth: 5\n  reliability: 2\n  durability: 2\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"), "{y}");
        assert_eq!(parse_offered_qos_yaml(&y).unwrap(), ps);
        assert_eq!(
            parse_offered_qos_yaml(&offered_qos_yaml(&[])).unwrap(),
            vec![]
        );
    }

    #[test]
    fn string_form_parses() {
        let y = "- history: keep_last\n  depth: 3\n  reliability: best_effort\n  durability: transient_local\n  deadline: {sec: 1, nsec: 2}\n  lifespan: {sec: 0, nsec: 0}\n  liveliness: automatic\n  liveliness_lease_duration: {sec: 0, nsec: 0}\n  avoid_ros_namespace_conventions: false\n";
        let p = parse_offered_qos_yaml(y).unwrap();
        assert_eq!(p.len(), 1);
        assert_eq!(
            (p[0].history, p[0].depth, p[0].reliability, p[0].durability),
            (
                History::KeepLast,
                3,
                Reliability::BestEffort,
                Durability::TransientLocal
            )
        );
        assert_eq!(p[0].deadline, QosDuration { sec: 1, nsec: 2 });
        assert!(parse_offered_qos_yaml("- reliability: sometimes\n").is_err());
        assert!(parse_offered_qos_yaml("a: 1\n").is_err());
    }
}
