//! Rig addresses (`udp:`, `serial:`, `legacy:`) and opening the host's end
//! of the link each names (docs/rig-protocol.md).

use crate::error::RigError;
use crate::link::{Link, SerialLink, UdpLink};

/// A parsed rig address.
#[derive(Debug, Clone, PartialEq)]
pub enum Address {
    /// `udp:HOST:PORT`.
    Udp(String),
    /// `serial:PATH[@BAUD]` (default 460800 baud, the authors' Teensy).
    Serial { path: String, baud: u32 },
    /// `legacy:gantry=serial:PATH[@BAUD],grasper=serial:PATH[@BAUD],...`:
    /// the authors' Marlin gantry and Teensy board as they are
    /// ([`crate::legacy`]).
    Legacy(Box<crate::legacy::LegacySpec>),
}

/// Default serial speed (baud).
pub const DEFAULT_BAUD: u32 = 460_800;

impl Address {
    /// Parses `udp:HOST:PORT` or `serial:PATH[@BAUD]`, naming the value on error.
    pub fn parse(s: &str) -> Result<Address, RigError> {
        let bad = |rule: &str| RigError::Address {
            value: s.to_string(),
            rule: rule.to_string(),
        };
        if let Some(rest) = s.strip_prefix("udp:") {
            let (host, port) = rest
                .rsplit_once(':')
                .ok_or_else(|| bad("expected udp:HOST:PORT"))?;
            if host.is_empty() {
                return Err(bad("expected udp:HOST:PORT (the host is empty)"));
            }
            port.parse::<u16>()
                .map_err(|_| bad("the port must be a number 0-65535"))?;
            Ok(Address::Udp(rest.to_string()))
        } else if let Some(rest) = s.strip_prefix("legacy:") {
            Ok(Address::Legacy(Box::new(crate::legacy::LegacySpec::parse(
                rest, s,
            )?)))
        } else if let Some(rest) = s.strip_prefix("serial:") {
            let (path, baud) = match rest.rsplit_once('@') {
                Some((p, b)) => (
                    p,
                    b.parse::<u32>()
                        .ok()
                        .filter(|&b| b > 0)
                        .ok_or_else(|| bad("the baud rate after @ must be a positive integer"))?,
                ),
                None => (rest, DEFAULT_BAUD),
            };
            if path.is_empty() {
                return Err(bad("expected serial:PATH[@BAUD] (the path is empty)"));
            }
            Ok(Address::Serial {
                path: path.to_string(),
                baud,
            })
        } else {
            Err(bad(
                "expected udp:HOST:PORT, serial:PATH[@BAUD] or legacy:gantry=serial:PATH,grasper=serial:PATH",
            ))
        }
    }

    /// Opens the host's end of the link.
    pub fn open(&self) -> Result<Box<dyn Link>, RigError> {
        self.open_scaled(1.0)
    }

    /// Opens the host's end of the link; a legacy link paces its device
    /// polls and timeouts at `time_scale` (an emulator's).
    pub fn open_scaled(&self, time_scale: f64) -> Result<Box<dyn Link>, RigError> {
        Ok(match self {
            Address::Udp(a) => Box::new(UdpLink::connect(a)?),
            Address::Serial { path, baud } => Box::new(SerialLink::open(path, *baud)?),
            Address::Legacy(spec) => Box::new(crate::legacy::LegacyLink::open(spec, time_scale)?),
        })
    }
}
