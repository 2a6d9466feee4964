//! The error type of this crate.

use std::path::PathBuf;

use lbcbf_dynamics::DynamicsError;
use lbcbf_filter::FilterError;
use lbcbf_lyapunov::LyapunovError;
use lbcbf_map::MapError;

/// Everything that can go wrong in the node. Faults of the data (a
/// malformed or stale message) are not errors of the node: they make it
/// publish a stop, with the error's text as the reason on the status topic.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum NodeError {
    /// A payload is not valid CDR for its message type.
    #[error("{what}: malformed CDR at byte {offset}: {message}")]
    Cdr {
        /// The ROS message type.
        what: &'static str,
        /// The byte offset in the payload (header included).
        offset: usize,
        /// What is wrong.
        message: String,
    },
    /// A decoded message's field has a value the node cannot use.
    #[error("{what}: field `{field}`: {message}")]
    InvalidMessage {
        /// The ROS message type.
        what: &'static str,
        /// The field.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The configuration file cannot be read or parsed.
    #[error("{path}: {message}")]
    ConfigFile {
        /// The file.
        path: PathBuf,
        /// The reader's or parser's message (it names the field and line).
        message: String,
    },
    /// A configuration value is out of its documented range.
    #[error("configuration `{field}` = {value}: expected {expected}")]
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// The value, as written.
        value: String,
        /// The accepted range.
        expected: &'static str,
    },
    /// The operating system refused the tick thread's real-time
    /// priority (`tick_priority`).
    #[error(
        "tick_priority {priority}: refused by the operating system ({message}; needs CAP_SYS_NICE or an rtprio limit)"
    )]
    Scheduling {
        /// The priority asked for.
        priority: u8,
        /// The system's answer.
        message: String,
    },
    /// The operating system refused to lock the node's memory
    /// (`lock_memory`).
    #[error(
        "lock_memory: refused by the operating system ({message}; needs CAP_IPC_LOCK or a memlock limit above the node's memory)"
    )]
    MemoryLock {
        /// The system's answer.
        message: String,
    },
    /// Zenoh failed (opening the session, declaring a publisher or a
    /// subscriber, publishing).
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// A thread of the node (the map builder) could not be started.
    #[error("cannot start the {what} thread: {message}")]
    Thread {
        /// Which thread.
        what: &'static str,
        /// The system's answer.
        message: String,
    },
    /// The map could not be turned into `W(q)`.
    #[error(transparent)]
    Map(#[from] MapError),
    /// The filter rejected a setting or a step.
    #[error(transparent)]
    Filter(#[from] FilterError),
    /// The model rejected a parameter.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// The CLF rejected a parameter.
    #[error(transparent)]
    Lyapunov(#[from] LyapunovError),
}
