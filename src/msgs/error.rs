//! Why a message, definition, schema, QoS description or ROS name was rejected.

/// Every failure of the message layer. Display gives the one-line message users see.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MsgError {
    /// Fewer than 4 bytes: no CDR encapsulation header.
    #[error("{0} bytes: shorter than the 4-byte encapsulation header")]
    CdrTooShort(usize),
    /// Representation identifier other than CDR_BE (`00 00`) or CDR_LE (`00 01`).
    #[error("representation {:02x} {:02x} is not plain CDR (00 00 / 00 01)", .0[0], .0[1])]
    CdrRepresentation([u8; 2]),
    /// The CDR codec failed (truncated body, invalid UTF-8, bad bool, …).
    #[error("CDR: {0}")]
    CdrCodec(String),
    /// A `.msg` line that is not a field, constant, comment or blank (1-based line).
    #[error("line {line}: {message}")]
    MsgParse { line: usize, message: String },
    /// No definition is known for this type (2-part name).
    #[error("no .msg definition known for {0}")]
    UnknownType(String),
    /// A known definition did not parse.
    #[error("definition of {type_name}: line {line}: {message}")]
    Definition {
        type_name: String,
        line: usize,
        message: String,
    },
    /// An `offered_qos_profiles` value that could not be parsed.
    #[error("offered_qos_profiles: {0}")]
    Qos(String),
    /// A ROS name (node, namespace, topic) that breaks the ROS 2 naming rules.
    #[error("{name:?} is not a valid ROS {kind} name: {rule}")]
    Name {
        kind: &'static str,
        name: String,
        rule: String,
    },
}

impl MsgError {
    /// What the value should have been: the rule of a [`MsgError::Name`], else the message.
    pub fn rule(&self) -> String {
        match self {
            MsgError::Name { rule, .. } => rule.clone(),
            e => e.to_string(),
        }
    }
}
