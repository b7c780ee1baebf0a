//! Pseudo-terminal pairs for the emulators (Unix): the emulator keeps the
//! master end and one open, raw handle on the slave end (so the master
//! never sees a hang-up while no host has the port open, as a device
//! does not), and the host opens the slave's path like a serial port.

use std::fs::File;
use std::io;

/// One pseudo-terminal pair.
pub struct Pty {
    /// The emulator's end.
    pub master: File,
    /// The path a host opens (`/dev/pts/N`).
    pub path: String,
    /// Kept open so the master end never reads a hang-up.
    _slave: File,
}

#[cfg(unix)]
impl Pty {
    /// Opens a pair, both ends raw (no echo, no line editing, 8 bits).
    pub fn open() -> io::Result<Pty> {
        use std::os::fd::FromRawFd;
        // SAFETY: plain libc calls on descriptors this function owns; each
        // return value is checked before use.
        unsafe {
            let m = libc::posix_openpt(libc::O_RDWR | libc::O_NOCTTY | libc::O_CLOEXEC);
            if m < 0 {
                return Err(io::Error::last_os_error());
            }
            let master = File::from_raw_fd(m);
            if libc::grantpt(m) != 0 || libc::unlockpt(m) != 0 {
                return Err(io::Error::last_os_error());
            }
            let mut buf = [0 as libc::c_char; 128];
            if libc::ptsname_r(m, buf.as_mut_ptr(), buf.len()) != 0 {
                return Err(io::Error::last_os_error());
            }
            let path = std::ffi::CStr::from_ptr(buf.as_ptr())
                .to_string_lossy()
                .into_owned();
            let c = std::ffi::CString::new(path.clone()).map_err(io::Error::other)?;
            let s = libc::open(c.as_ptr(), libc::O_RDWR | libc::O_NOCTTY | libc::O_CLOEXEC);
            if s < 0 {
                return Err(io::Error::last_os_error());
            }
            let slave = File::from_raw_fd(s);
            for fd in [m, s] {
                let mut t: libc::termios = std::mem::zeroed();
                if libc::tcgetattr(fd, &mut t) == 0 {
                    libc::cfmakeraw(&mut t);
                    libc::tcsetattr(fd, libc::TCSANOW, &t);
                }
            }
            Ok(Pty {
                master,
                path,
                _slave: slave,
            })
        }
    }
}

#[cfg(not(unix))]
impl Pty {
    /// Pseudo-terminals are a Unix facility.
    pub fn open() -> io::Result<Pty> {
        Err(io::Error::other(
            "the legacy emulators need pseudo-terminals (Unix)",
        ))
    }
}
