//! The rig crate's errors: each names the item and the value at fault.

use std::path::PathBuf;

/// Why a line is not a frame (counted as corrupt, never an error of the run).
#[derive(thiserror::Error, Debug, Clone, PartialEq)]
pub enum DecodeError {
    #[error("bad framing: {0}")]
    Framing(&'static str),
    #[error("CRC mismatch: frame says {sent:08X}, payload has {got:08X}")]
    Crc { sent: u32, got: u32 },
    #[error("unknown frame type {0:?}")]
    Kind(String),
    #[error("{kind} frame: field {index} missing")]
    Fields { kind: &'static str, index: usize },
    #[error("{kind} frame: field {index} = {value:?} is not valid")]
    Field {
        kind: &'static str,
        index: usize,
        value: String,
    },
    /// A line of another protocol version (`1`: no `;VERSION;SESSION;MAC`
    /// trailer).
    #[error(
        "a frame of protocol version {found}; this side speaks version 2 (docs/rig-protocol.md)"
    )]
    Version { found: String },
    /// The trailer's session identifier is not 32 uppercase hex digits.
    #[error("session identifier {0:?} is not 32 uppercase hex digits")]
    Session(String),
    /// The MAC is missing, present without a key, or wrong.
    #[error("MAC: {0}")]
    Mac(MacFault),
}

/// What is wrong with a frame's MAC.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MacFault {
    /// This side has a key; the frame carries `-`.
    Missing,
    /// This side has no key; the frame carries a MAC.
    Unexpected,
    /// The MAC does not match this side's key (or is not 32 uppercase hex digits).
    Wrong,
}

impl std::fmt::Display for MacFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            MacFault::Missing => "missing (the sender has no key; this side has one)",
            MacFault::Unexpected => "present (the sender has a key; this side has none)",
            MacFault::Wrong => "wrong (the sender's key differs from this side's)",
        })
    }
}

/// Everything that can go wrong in `rig`.
#[derive(thiserror::Error, Debug)]
pub enum RigError {
    /// A rig address that is not `udp:HOST:PORT`, `serial:PATH[@BAUD]` (or `virtual` where allowed).
    #[error("rig address {value:?}: {rule}")]
    Address { value: String, rule: String },
    /// A parameter outside its range.
    #[error("{name} = {value}: {rule}")]
    Param {
        name: String,
        value: String,
        rule: String,
    },
    /// Opening or using a link failed.
    #[error("link {address}: {source}")]
    Link {
        address: String,
        source: std::io::Error,
    },
    /// Opening a serial port failed.
    #[error("serial port {path}: {message}")]
    Serial { path: String, message: String },
    /// The other side answered, but not as the protocol says.
    #[error("rig {address}: {message}")]
    Protocol { address: String, message: String },
    /// No answer in time.
    #[error("rig {address}: no valid {what} within {seconds} s")]
    Timeout {
        address: String,
        what: &'static str,
        seconds: f64,
    },
    /// A file could not be read or written.
    #[error("{}: {message}", path.display())]
    File { path: PathBuf, message: String },
    /// A logged run that does not replay.
    #[error("replay of {}: {message}", path.display())]
    Replay { path: PathBuf, message: String },
    #[error(transparent)]
    Report(#[from] report::ReportError),
    /// The folder holds a finished rig experiment.
    #[error(
        "{} holds a finished rig experiment ({trials} trials in its trials.csv, results in \
         table_hw.md): nothing to resume; use another --out to run it again",
        dir.display()
    )]
    Finished { dir: PathBuf, trials: usize },
    /// The folder holds another rig experiment.
    #[error(
        "{} holds another rig experiment: {differences}; use another --out, or the same \
         options to resume it",
        dir.display()
    )]
    OtherPlan { dir: PathBuf, differences: String },
    /// A row of a rig experiment's `trials.csv` does not fit its plan.
    #[error("{}, line {line}: {message}", path.display())]
    Journal {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error(transparent)]
    Pnp(#[from] pnp::PnpError),
    /// Something this build was compiled without (a cargo feature of rig).
    #[error("{what} needs the rig crate's cargo feature `{feature}`, which this build was compiled without ({why})")]
    Feature {
        what: &'static str,
        feature: &'static str,
        why: &'static str,
    },
    #[error(transparent)]
    Grasper(#[from] scene::GrasperError),
}

impl RigError {
    /// A parameter error.
    pub fn param(name: &str, value: impl std::fmt::Display, rule: &str) -> RigError {
        RigError::Param {
            name: name.to_string(),
            value: value.to_string(),
            rule: rule.to_string(),
        }
    }

    /// A virtual rig asked of a build without the `virtual` feature.
    pub fn no_virtual_rig() -> RigError {
        RigError::Feature {
            what: "a virtual rig",
            feature: "virtual",
            why: "it serves grasper's Rapier scene; this build drives physical rigs only",
        }
    }
}
