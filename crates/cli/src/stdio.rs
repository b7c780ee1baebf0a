//! Standard output as the command line uses it: `-` names stdout (or stdin)
//! wherever a command reads or writes one file, and every write to stdout
//! returns its error, so a closed pipe (`snsgrasp params | head -1`) ends the
//! program quietly with success (see `main`) instead of a panic.

use std::io::{Read, Write};
use std::path::Path;

use anyhow::{Context, Result};

/// Whether `path` is `-`, standard input or output.
pub fn is_dash(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// `println!` that returns the write's error instead of panicking.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*).map_err($crate::stdio::Stdout)?
    }};
}
pub(crate) use outln;

/// A failed write to standard output.
#[derive(Debug, thiserror::Error)]
#[error("cannot write to standard output: {0}")]
pub struct Stdout(pub std::io::Error);

/// Writes `bytes` to `path` atomically, or to stdout for `-`.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    if is_dash(path) {
        let mut out = std::io::stdout().lock();
        out.write_all(bytes)
            .and_then(|()| out.flush())
            .map_err(Stdout)?;
    } else {
        report::write_atomic(path, bytes)?;
    }
    Ok(())
}

/// Reads a network file, or standard input for `-`.
pub fn load_network(path: &Path) -> Result<sns::NetworkSpec> {
    if is_dash(path) {
        let mut text = String::new();
        std::io::stdin()
            .read_to_string(&mut text)
            .context("cannot read the network from standard input")?;
        sns::NetworkSpec::from_toml_str(&text).context("<stdin>")
    } else {
        Ok(sns::NetworkSpec::load(path)?)
    }
}

/// Whether `e` is standard output's reader having gone away: that ends a
/// command quietly with success, as `head` expects.
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<Stdout>()
            .is_some_and(|Stdout(io)| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
