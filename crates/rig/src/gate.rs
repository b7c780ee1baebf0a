//! The rig's side of sessions (`docs/rig-protocol.md` §4a): which lines a
//! rig acts on. A [`Gate`] binds a session to the host whose `HELLO` it
//! answered (that host's address and the session identifier both sides
//! put in their frames); while the session is live (the rig ARMED, or less
//! than [`SESSION_HOLD_S`] since its last valid frame) a `HELLO` from
//! anyone else is refused ("rig busy with host A since T"), and every
//! frame that is not the session's, or whose MAC is wrong, is foreign:
//! dropped, counted, logged at most once a second, never acted on nor
//! answered with states. Once the session is no longer live, a new host's
//! `HELLO` claims the rig; until then the bound host's frames are its own.
//!
//! The virtual rig (`virtual_rig`) serves through a gate; a firmware
//! implements the same rules.

use std::time::{Duration, Instant};

use crate::error::{DecodeError, MacFault};
use crate::frame::{decode, encode, Body, Frame, Role};
use crate::wire::{Key, Sealed, SessionId, Wire};

/// A session that is not ARMED stays live this long after its last valid
/// frame (s of rig time; divided by the time scale on the wall clock).
pub const SESSION_HOLD_S: f64 = 1.0;
/// At most one refusal per this long (s of wall clock), so a flood of
/// `HELLO`s is not answered by a flood.
pub const REFUSAL_EVERY_S: f64 = 0.1;
/// At most one `foreign` event per this long (s of wall clock).
pub const FOREIGN_LOG_EVERY_S: f64 = 1.0;

/// The session a rig is bound to.
#[derive(Debug, Clone, PartialEq)]
pub struct Bound {
    /// The host's address (`None` on a point-to-point link).
    pub address: Option<String>,
    pub session: SessionId,
    /// The host's `HELLO`: its name and version.
    pub who: String,
    /// When the rig answered its `HELLO` (UTC, `HH:MM:SS`).
    pub since: String,
}

/// What to do with one line.
#[derive(Debug, Clone, PartialEq)]
pub enum Admit {
    /// A frame of the session: act on it. `claimed`: a new session starts
    /// with it (a `HELLO`; restart the count of the host's numbers and
    /// the rig's own, and answer `address`).
    Act {
        frame: Frame,
        claimed: bool,
        address: Option<String>,
    },
    /// Not a frame (framing, CRC, syntax): count it as corrupt.
    Corrupt,
    /// Someone else's frame: count it, send `refusal` (a line) to its
    /// sender if given, log `log` if given.
    Foreign {
        refusal: Option<(Option<String>, Vec<u8>)>,
        log: Option<String>,
    },
}

/// The rig's session bookkeeping.
#[derive(Debug)]
pub struct Gate {
    pub wire: Wire,
    bound: Option<Bound>,
    hold: Duration,
    last_valid: Instant,
    last_refusal: Option<Instant>,
    refusals: u64,
    last_log: Option<Instant>,
    /// Foreign frames since the last `foreign` event, and the last one's description.
    pending: u64,
    last_foreign: String,
    /// Foreign frames over the rig's life.
    pub foreign: u64,
}

/// `HH:MM:SS` UTC of now.
fn utc_now() -> String {
    let s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
        % 86_400;
    format!("{:02}:{:02}:{:02} UTC", s / 3600, s / 60 % 60, s % 60)
}

fn is_host_hello(f: &Frame) -> bool {
    matches!(
        f.body,
        Body::Hello {
            role: Role::Host,
            ..
        }
    )
}

impl Gate {
    /// A gate with `key` (if any) for a rig at `time_scale`.
    pub fn new(key: Option<Key>, time_scale: f64) -> Gate {
        Gate {
            wire: Wire::new(key, SessionId::default()),
            bound: None,
            hold: Duration::from_secs_f64(SESSION_HOLD_S / time_scale.max(1e-9)),
            last_valid: Instant::now(),
            last_refusal: None,
            refusals: 0,
            last_log: None,
            pending: 0,
            last_foreign: String::new(),
            foreign: 0,
        }
    }

    /// The session the rig is bound to.
    pub fn bound(&self) -> Option<&Bound> {
        self.bound.as_ref()
    }

    /// Whether a new host's `HELLO` is refused now.
    pub fn live(&self, armed: bool) -> bool {
        self.bound.is_some() && (armed || self.last_valid.elapsed() < self.hold)
    }

    /// Sorts one line from `from` (the link's [`crate::link::Link::last_source`]).
    pub fn admit(&mut self, line: &[u8], from: Option<String>, armed: bool) -> Admit {
        let s = match self.wire.open(line) {
            Ok(s) => s,
            Err(DecodeError::Version { found }) => return self.other_version(line, from, &found),
            Err(_) => return Admit::Corrupt,
        };
        let host_hello = is_host_hello(&s.frame);
        if let Err(fault) = s.mac {
            let busy = self.live(armed).then(|| self.busy_text());
            let refusal = host_hello.then(|| {
                let also = busy.map_or(String::new(), |b| format!("; also {}", &b[6..]));
                format!("key: {}{also}", key_advice(fault))
            });
            return self.foreign(&s, from, "MAC", refusal, false);
        }
        let ours = self.bound.as_ref().is_some_and(|b| {
            b.address == from
                && b.session.host == s.session.host
                && (b.session.rig == s.session.rig || (host_hello && s.session.rig == 0))
        });
        if ours {
            self.last_valid = Instant::now();
            return Admit::Act {
                frame: s.frame,
                claimed: false,
                address: from,
            };
        }
        if !(host_hello && s.session.rig == 0) {
            return self.foreign(&s, from, "not the session's", None, true);
        }
        if self.live(armed) {
            let busy = self.busy_text();
            return self.foreign(&s, from, "rig busy", Some(busy), true);
        }
        self.claim(s, from)
    }

    /// `busy: rig busy with host A (NAME VERSION) since T`.
    fn busy_text(&self) -> String {
        let b = self.bound.as_ref();
        format!(
            "busy: rig busy with host {} ({}) since {}",
            b.and_then(|b| b.address.clone())
                .unwrap_or_else(|| "on this link".into()),
            b.map_or("", |b| b.who.as_str()),
            b.map_or("", |b| b.since.as_str()),
        )
    }

    fn claim(&mut self, s: Sealed, from: Option<String>) -> Admit {
        let who = match &s.frame.body {
            Body::Hello { name, version, .. } => format!("{name} {version}"),
            _ => String::new(),
        };
        let session = SessionId {
            host: s.session.host,
            rig: SessionId::fresh_half(),
        };
        self.wire.session = session;
        self.bound = Some(Bound {
            address: from.clone(),
            session,
            who,
            since: utc_now(),
        });
        self.last_valid = Instant::now();
        Admit::Act {
            frame: s.frame,
            claimed: true,
            address: from,
        }
    }

    /// A foreign frame: counted; a refusal (rate-limited) naming the
    /// sender's own session, with a MAC when `authenticate` and keyed.
    fn foreign(
        &mut self,
        s: &Sealed,
        from: Option<String>,
        why: &str,
        refusal: Option<String>,
        authenticate: bool,
    ) -> Admit {
        let what = format!(
            "{} {} from {}: {why}",
            s.frame.kind(),
            s.frame.seq,
            from.as_deref().unwrap_or("the link")
        );
        let line = refusal.filter(|_| self.refusal_due()).map(|detail| {
            self.refusals += 1;
            let f = Frame {
                seq: self.refusals,
                body: Body::Event {
                    name: "refused".into(),
                    detail,
                },
            };
            (from, self.wire.encode_in(&f, s.session, authenticate))
        });
        Admit::Foreign {
            refusal: line,
            log: self.note_foreign(what),
        }
    }

    /// A line of another protocol version: a version-1 host's `HELLO` is
    /// refused in version 1's layout (which that host decodes and logs).
    fn other_version(&mut self, line: &[u8], from: Option<String>, found: &str) -> Admit {
        let Ok(f) = decode(line) else {
            return Admit::Corrupt;
        };
        let what = format!(
            "{} {} of protocol version {found} from {}",
            f.kind(),
            f.seq,
            from.as_deref().unwrap_or("the link")
        );
        let refusal = (is_host_hello(&f) && self.refusal_due()).then(|| {
            self.refusals += 1;
            let detail = format!(
                "version: this rig speaks protocol version {}; the host speaks {found}: update the host (docs/rig-protocol.md)",
                crate::wire::PROTOCOL_VERSION
            );
            let body = Body::Event {
                name: "refused".into(),
                detail,
            };
            (from, encode(&Frame { seq: 1, body }))
        });
        Admit::Foreign {
            refusal,
            log: self.note_foreign(what),
        }
    }

    fn refusal_due(&mut self) -> bool {
        let due = self
            .last_refusal
            .is_none_or(|t| t.elapsed() >= Duration::from_secs_f64(REFUSAL_EVERY_S));
        if due {
            self.last_refusal = Some(Instant::now());
        }
        due
    }

    /// Counts a foreign frame; the text of a `foreign` event when one is due.
    fn note_foreign(&mut self, what: String) -> Option<String> {
        self.foreign += 1;
        self.pending += 1;
        self.last_foreign = what;
        let due = self
            .last_log
            .is_none_or(|t| t.elapsed() >= Duration::from_secs_f64(FOREIGN_LOG_EVERY_S));
        if due {
            self.last_log = Some(Instant::now());
            self.take_log()
        } else {
            None
        }
    }

    /// The text of a `foreign` event for the frames not yet logged (at the
    /// end of serving), if any.
    pub fn take_log(&mut self) -> Option<String> {
        if self.pending == 0 {
            return None;
        }
        let text = format!(
            "{} foreign frames dropped (last: {}); {} in all",
            self.pending, self.last_foreign, self.foreign
        );
        self.pending = 0;
        Some(text)
    }
}

/// What a host whose MAC is wrong must change.
fn key_advice(fault: MacFault) -> &'static str {
    match fault {
        MacFault::Missing => "this rig requires a key: give the host --key FILE with the rig's key",
        MacFault::Unexpected => {
            "this rig has no key: run the host without --key (or give the rig the same --key)"
        }
        MacFault::Wrong => "wrong MAC: the host's key differs from the rig's",
    }
}
