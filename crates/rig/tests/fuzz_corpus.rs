//! Replays the stored fuzz corpora `fuzz/corpus/rig_frame`,
//! `fuzz/corpus/rig_lines` and `fuzz/corpus/rig_wire` through the checks the `cargo fuzz` targets run
//! (`rig::fuzz`), on the stable toolchain: no file panics, each corpus holds
//! accepted and refused files, the hand-made seeds get the verdict they were
//! written for, and the valid frames are byte for byte what `encode` writes.

use std::path::{Path, PathBuf};

use sns::fuzz::{Replay, Verdict};

fn corpus(target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus")
        .join(target)
}

const VALID_FRAMES: [&str; 9] = [
    "hello_host.frame",
    "hello_rig.frame",
    "cmd.frame",
    "state.frame",
    "state_unseen.frame",
    "safe.frame",
    "arm.frame",
    "arm_keep.frame",
    "event.frame",
];

#[test]
fn rig_frame_corpus() {
    let mut expected: Vec<(&str, Verdict)> = VALID_FRAMES
        .iter()
        .map(|&n| (n, Verdict::Accepted))
        .collect();
    expected.extend([
        ("bad_crc.frame", Verdict::Refused("crc")),
        ("lowercase_crc.frame", Verdict::Refused("framing")),
        ("no_newline.frame", Verdict::Refused("framing")),
        ("not_ascii.frame", Verdict::Refused("framing")),
        ("unknown_kind.frame", Verdict::Refused("kind")),
        ("missing_field.frame", Verdict::Refused("fields")),
        ("extra_field.frame", Verdict::Refused("field")),
        ("partial_object.frame", Verdict::Refused("field")),
        ("nan_field.frame", Verdict::Refused("field")),
        ("signed_seq.frame", Verdict::Refused("field")),
        // Payloads without framing: refused as lines, decoded once sealed.
        ("payload_cmd", Verdict::Refused("framing")),
        ("payload_state", Verdict::Refused("framing")),
        ("payload_arm", Verdict::Refused("framing")),
    ]);
    Replay::run(&corpus("rig_frame"), rig::fuzz::frame).check("rig_frame", &expected);
    for name in VALID_FRAMES {
        let line = std::fs::read(corpus("rig_frame").join(name)).expect("a seed frame");
        let frame = rig::decode(&line).expect("a valid seed decodes");
        assert_eq!(
            rig::encode(&frame),
            line,
            "{name} is not what encode writes"
        );
    }
}

#[test]
fn rig_lines_corpus() {
    Replay::run(&corpus("rig_lines"), rig::fuzz::lines).check(
        "rig_lines",
        &[
            ("frames.lines", Verdict::Accepted),
            ("frames_other_cuts.lines", Verdict::Accepted),
            ("line_of_512.lines", Verdict::Accepted),
            ("unterminated.lines", Verdict::Accepted),
            ("empty_lines.lines", Verdict::Accepted),
            ("line_of_513.lines", Verdict::Refused("overlong")),
            ("garbage_then_frames.lines", Verdict::Refused("overlong")),
        ],
    );
}

#[test]
fn rig_wire_corpus() {
    Replay::run(&corpus("rig_wire"), rig::fuzz::wire).check(
        "rig_wire",
        &[
            ("keyed_hello.line", Verdict::Accepted),
            ("keyed_cmd.line", Verdict::Accepted),
            ("keyed_state.line", Verdict::Accepted),
            ("keyed_refused.line", Verdict::Accepted),
            ("plain_cmd.line", Verdict::Refused("mac")),
            ("other_key_safe.line", Verdict::Refused("mac")),
            ("v1_hello.line", Verdict::Refused("version")),
            ("version_3.line", Verdict::Refused("version")),
            ("lowercase_session.line", Verdict::Refused("session")),
            ("short_trailer.line", Verdict::Refused("framing")),
            ("bad_body.line", Verdict::Refused("field")),
            // Bodies without framing: refused as lines, checked once sealed.
            ("payload_arm", Verdict::Refused("framing")),
            ("payload_event", Verdict::Refused("framing")),
        ],
    );
}
