//! The gantry's G-code (Marlin, `docs/rig-protocol.md` "The legacy link"):
//! the lines the host sends, the position report it parses, and the
//! host's bound on the motion queued in the firmware's planner.

use std::collections::VecDeque;

/// An absolute rapid move at `feed_mm_s` to machine coordinates (mm).
pub fn move_line(machine_mm: [f64; 3], feed_mm_s: f64) -> String {
    format!(
        "G0 F{:.0} X{:.2} Y{:.2} Z{:.2}\n",
        (feed_mm_s * 60.0).max(1.0),
        machine_mm[0],
        machine_mm[1],
        machine_mm[2]
    )
}

/// Marlin's quick stop: steppers stopped at once, the planner emptied.
pub const QUICK_STOP: &str = "M410\n";
/// Firmware information: `FIRMWARE_NAME:Marlin ...`.
pub const FIRMWARE_INFO: &str = "M115\n";
/// Position report: `X:.. Y:.. Z:.. E:.. Count X:.. Y:.. Z:..`.
pub const POSITION: &str = "M114\n";
/// The emulator's extensions (never sent to a gantry that does not
/// announce itself as the emulator): the object's pose, and a reset of
/// the scene with a seed (`S`) and an object mass in grams (`P`).
pub const EMULATOR_OBJECT: &str = "M1199\n";
pub fn emulator_reset(seed: u64, mass_g: f64) -> String {
    format!("M1198 S{seed} P{mass_g}\n")
}
/// `MACHINE_TYPE` of the emulator in its `M115` answer.
pub const EMULATOR_MACHINE: &str = "snsgrasp-legacy-emulator";

/// The stepper counts of an `M114` report (`Count X:800 Y:0 Z:-4000`).
pub fn parse_counts(line: &str) -> Option<[i64; 3]> {
    let rest = &line[line.find("Count")? + 5..];
    let mut out = [0i64; 3];
    let mut words = rest.split_whitespace();
    for (axis, v) in ["X:", "Y:", "Z:"].iter().zip(out.iter_mut()) {
        *v = words.next()?.strip_prefix(axis)?.parse().ok()?;
    }
    Some(out)
}

/// The object pose of the emulator's `M1199` answer (`OBJ X:.. Y:.. Z:..`, mm).
pub fn parse_object(line: &str) -> Option<[f64; 3]> {
    let mut words = line.strip_prefix("OBJ")?.split_whitespace();
    let mut out = [0.0f64; 3];
    for (axis, v) in ["X:", "Y:", "Z:"].iter().zip(out.iter_mut()) {
        *v = words.next()?.strip_prefix(axis)?.parse().ok()?;
        if !v.is_finite() {
            return None;
        }
    }
    Some(out)
}

/// A G-code line's words: letter and number (`G0 F3000 X1.5` -> G 0, F 3000, X 1.5).
pub fn words(line: &str) -> Vec<(char, f64)> {
    line.split(';')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .filter_map(|w| {
            let mut c = w.chars();
            let letter = c.next()?.to_ascii_uppercase();
            Some((letter, c.as_str().parse().ok()?))
        })
        .collect()
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

/// Distance from `p` to the segment `a`-`b`.
fn dist_to_segment(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let ab: Vec<f64> = (0..3).map(|i| b[i] - a[i]).collect();
    let len2: f64 = ab.iter().map(|v| v * v).sum();
    let t = if len2 > 0.0 {
        ((0..3).map(|i| (p[i] - a[i]) * ab[i]).sum::<f64>() / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, std::array::from_fn(|i| a[i] + t * ab[i]))
}

/// The moves sent that the gantry may not have finished, and the bound
/// on them: the path from the measured position through every target not
/// known to be passed is never longer than the travel limit. A target is
/// passed once a measured position lies on (within `tol` of) a later
/// segment of the path, or at the last target; until then the bound
/// counts the whole way to it, so it holds whether the firmware follows
/// the path or cuts its corners.
#[derive(Debug, Clone)]
pub struct MoveQueue {
    /// The last target known to be reached (machine mm).
    anchor: [f64; 3],
    /// Targets sent after it, in order.
    pending: VecDeque<[f64; 3]>,
    /// How close a position must be to a segment to be on it (mm).
    pub tol_mm: f64,
}

impl MoveQueue {
    /// An empty queue at `at` (machine mm).
    pub fn new(at: [f64; 3], tol_mm: f64) -> MoveQueue {
        MoveQueue {
            anchor: at,
            pending: VecDeque::new(),
            tol_mm,
        }
    }

    /// The last target sent (or the anchor).
    pub fn last(&self) -> [f64; 3] {
        self.pending.back().copied().unwrap_or(self.anchor)
    }

    /// Forgets the targets passed at measured position `pos`.
    pub fn observe(&mut self, pos: [f64; 3]) {
        if dist(pos, self.last()) <= self.tol_mm {
            self.anchor = self.last();
            self.pending.clear();
            return;
        }
        let mut from = self.anchor;
        let mut on = None;
        for (k, &to) in self.pending.iter().enumerate() {
            if dist_to_segment(pos, from, to) <= self.tol_mm {
                on = Some(k);
                break;
            }
            from = to;
        }
        if let Some(k) = on.filter(|&k| k > 0) {
            self.anchor = self.pending[k - 1];
            self.pending.drain(..k);
        }
    }

    /// The motion still queued at measured position `pos` (mm, an upper bound).
    pub fn remaining(&self, pos: [f64; 3]) -> f64 {
        let mut total = 0.0;
        let mut from = pos;
        for &to in &self.pending {
            total += dist(from, to);
            from = to;
        }
        total
    }

    /// The next target toward `want` that keeps the queued motion within
    /// `limit_mm` at `pos`; `None` when no move is needed or none fits.
    pub fn next_target(
        &self,
        pos: [f64; 3],
        want: [f64; 3],
        limit_mm: f64,
        min_step_mm: f64,
    ) -> Option<[f64; 3]> {
        let last = self.last();
        let d = dist(last, want);
        if d < min_step_mm {
            return None;
        }
        let room = limit_mm - self.remaining(pos);
        if room < min_step_mm {
            return None;
        }
        let step = d.min(room);
        Some(std::array::from_fn(|i| {
            last[i] + (want[i] - last[i]) * step / d
        }))
    }

    /// Records a target sent.
    pub fn push(&mut self, target: [f64; 3]) {
        self.pending.push_back(target);
    }

    /// After a quick stop at `pos`: nothing queued.
    pub fn clear(&mut self, pos: [f64; 3]) {
        self.anchor = pos;
        self.pending.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_and_reports() {
        assert_eq!(
            move_line([226.0, 252.5, 15.25], 50.0),
            "G0 F3000 X226.00 Y252.50 Z15.25\n"
        );
        let m114 = "X:10.00 Y:20.00 Z:30.00 E:0.00 Count X:800 Y:1600 Z:-12000";
        assert_eq!(parse_counts(m114), Some([800, 1600, -12000]));
        assert_eq!(
            parse_counts("X:10.00 Y:20.00 Z:30.00 E:0.00 Count X:8#0"),
            None
        );
        assert_eq!(
            parse_object("OBJ X:1.5 Y:-2 Z:17.25"),
            Some([1.5, -2.0, 17.25])
        );
        assert_eq!(
            words("G0 F3000 X1.5 ; c"),
            vec![('G', 0.0), ('F', 3000.0), ('X', 1.5)]
        );
    }

    #[test]
    fn the_queue_never_holds_more_than_the_limit() {
        let mut q = MoveQueue::new([0.0; 3], 0.05);
        let want = [100.0, 0.0, 0.0];
        let t1 = q.next_target([0.0; 3], want, 9.0, 0.01).unwrap();
        assert_eq!(t1, [9.0, 0.0, 0.0]);
        q.push(t1);
        // Nothing fits until the gantry has moved.
        assert_eq!(q.next_target([0.0; 3], want, 9.0, 0.01), None);
        q.observe([3.0, 0.0, 0.0]);
        let t2 = q.next_target([3.0, 0.0, 0.0], want, 9.0, 0.01).unwrap();
        assert!((t2[0] - 12.0).abs() < 1e-9);
        q.push(t2);
        // On the second segment: the first target is passed.
        q.observe([10.0, 0.0, 0.0]);
        assert!((q.remaining([10.0, 0.0, 0.0]) - 2.0).abs() < 1e-9);
        // A reversal: the way back counts from the queued end.
        let back = q
            .next_target([10.0, 0.0, 0.0], [0.0; 3], 9.0, 0.01)
            .unwrap();
        assert!((back[0] - 5.0).abs() < 1e-9);
        q.push(back);
        assert!(q.remaining([10.0, 0.0, 0.0]) <= 9.0 + 1e-9);
        // Off the path (a firmware cutting corners): the whole way counts.
        q.observe([10.0, 3.0, 0.0]);
        assert!(q.remaining([10.0, 3.0, 0.0]) > 9.0);
        assert_eq!(q.next_target([10.0, 3.0, 0.0], [0.0; 3], 9.0, 0.01), None);
    }
}
