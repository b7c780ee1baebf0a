//! The checks of the rig fuzz targets (`fuzz/fuzz_targets/rig_frame.rs`,
//! `rig_lines.rs`), also replayed over the stored corpus by
//! `tests/fuzz_corpus.rs`: any bytes are decoded or refused, never a panic,
//! and what is decoded is checked further (a panic inside these functions
//! is a finding).

use sns::fuzz::Verdict;

use crate::error::DecodeError;
use crate::frame::{crc32, decode, encode, Frame, LineReader, MAX_LINE};

/// One line given to [`decode`]: refused at the stage its error names
/// (`framing`, `crc`, `kind`, `fields`: one missing, `field`: one invalid).
/// A decoded frame is encoded again, and that line decodes to the same
/// frame and encodes to the same bytes.
///
/// The same bytes are also decoded as the payload of a line with a correct
/// CRC (`$data*CRC\n`) and checked the same way when that decodes: random
/// bytes almost never carry their own CRC, so this is what reaches the
/// field syntax. The verdict is the one of `data` as a line.
pub fn frame(data: &[u8]) -> Verdict {
    let mut sealed = Vec::with_capacity(data.len() + 11);
    sealed.push(b'$');
    sealed.extend_from_slice(data);
    sealed.extend_from_slice(format!("*{:08X}\n", crc32(data)).as_bytes());
    if let Ok(f) = decode(&sealed) {
        round_trip(&f);
    }
    match decode(data) {
        Ok(f) => {
            round_trip(&f);
            Verdict::Accepted
        }
        Err(e) => Verdict::Refused(match e {
            DecodeError::Framing(_) => "framing",
            DecodeError::Crc { .. } => "crc",
            DecodeError::Kind(_) => "kind",
            DecodeError::Fields { .. } => "fields",
            DecodeError::Field { .. } => "field",
        }),
    }
}

/// A decoded frame encodes to one line that decodes to it and encodes to
/// the same bytes.
fn round_trip(f: &Frame) {
    let line = encode(f);
    assert_eq!(line.last(), Some(&b'\n'));
    assert_eq!(line.iter().filter(|&&b| b == b'\n').count(), 1);
    let again = decode(&line).unwrap_or_else(|e| {
        panic!(
            "{f:?} encodes to {:?}, which does not decode: {e}",
            String::from_utf8_lossy(&line)
        )
    });
    assert_eq!(&again, f, "{:?}", String::from_utf8_lossy(&line));
    assert_eq!(encode(&again), line);
}

/// A byte stream cut into chunks and fed to a [`LineReader`], then ended
/// with a newline. The first byte seeds the chunk lengths (1 to 600 bytes),
/// the rest is the stream. Whatever the cuts, the reader gives the lines a
/// whole-stream split at newlines gives, each newline-terminated and at most
/// [`MAX_LINE`] bytes, and drops the longer ones, counting each once: every
/// byte of the stream is in one line given or one line dropped. Refused
/// (`overlong`) when a line was dropped, accepted when none was.
pub fn lines(data: &[u8]) -> Verdict {
    let Some((&seed, stream)) = data.split_first() else {
        return Verdict::Accepted;
    };
    let mut reader = LineReader::default();
    let mut got: Vec<Vec<u8>> = Vec::new();
    let mut rest = stream;
    let mut state = u32::from(seed).wrapping_mul(2_654_435_761) | 1;
    while !rest.is_empty() {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        let n = (1 + state as usize % 600).min(rest.len());
        got.extend(reader.push(&rest[..n]));
        rest = &rest[n..];
    }
    got.extend(reader.push(b"\n"));

    let mut whole = stream.to_vec();
    whole.push(b'\n');
    let segments: Vec<&[u8]> = whole.split_inclusive(|&b| b == b'\n').collect();
    let kept: Vec<&[u8]> = segments
        .iter()
        .copied()
        .filter(|s| s.len() <= MAX_LINE)
        .collect();
    let dropped = segments.len() - kept.len();
    for line in &got {
        assert!(line.len() <= MAX_LINE, "a line of {} bytes", line.len());
        assert_eq!(line.iter().position(|&b| b == b'\n'), Some(line.len() - 1));
    }
    assert_eq!(got, kept, "the lines given differ from the stream's lines");
    assert_eq!(reader.overlong, dropped as u64, "overlong lines counted");
    let given: usize = got.iter().map(Vec::len).sum();
    let lost: usize = segments
        .iter()
        .filter(|s| s.len() > MAX_LINE)
        .map(|s| s.len())
        .sum();
    assert_eq!(given + lost, whole.len(), "bytes neither given nor dropped");
    if dropped == 0 {
        Verdict::Accepted
    } else {
        Verdict::Refused("overlong")
    }
}
