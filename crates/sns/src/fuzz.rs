//! The checks of the fuzz targets of `sns` (`fuzz/fuzz_targets`), one
//! function per target, also replayed over the stored corpus by
//! `tests/fuzz_corpus.rs`: any bytes are read or refused, never a panic; what
//! is read goes one step further and its invariants are asserted there (a
//! panic inside these functions is a finding).
//!
//! [`Verdict`] and [`Replay`] are shared by the fuzz checks of the crates
//! above this one (`pnp`, `lab`, `rig`).

use std::path::Path;

use crate::{compile, io, NetworkSpec, SpecError};

/// What a fuzz check made of one input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Read, went one step further, and every invariant held.
    Accepted,
    /// Refused with an error at the named stage (no panic).
    Refused(&'static str),
}

impl Verdict {
    pub fn is_accepted(self) -> bool {
        self == Verdict::Accepted
    }
}

/// Neuron names of [`input_csv`]'s table.
pub const CSV_NAMES: [&str; 2] = ["a", "b"];

/// A network file: refused as not UTF-8 (`utf8`), empty (`empty`), bad TOML
/// (`toml`), a description breaking a rule (`spec`) or one that does not
/// compile at its `dt` (1 ms without one) (`compile`). An accepted network
/// is written back and read equal, and steps three times with inputs 0.5,
/// alone and as a batch of two: each output is its membrane state clipped
/// to [0, 1], and both states of the batch equal the lone one bit for bit.
pub fn network_toml(data: &[u8]) -> Verdict {
    let Ok(text) = std::str::from_utf8(data) else {
        return Verdict::Refused("utf8");
    };
    let spec = match NetworkSpec::from_toml_str(text) {
        Ok(spec) => spec,
        Err(SpecError::EmptyFile) => return Verdict::Refused("empty"),
        Err(SpecError::Toml { .. }) => return Verdict::Refused("toml"),
        Err(_) => return Verdict::Refused("spec"),
    };
    let dt = spec.dt.unwrap_or(1e-3);
    let Ok(net) = compile(&spec, dt) else {
        return Verdict::Refused("compile");
    };
    let written = spec
        .to_toml_string()
        .expect("a network that was read can be written");
    let again = NetworkSpec::from_toml_str(&written).expect("a written network reads back");
    assert_eq!(again, spec, "the network read back differs:\n{written}");

    let (n, nin) = (net.len(), net.input_names().len());
    assert_eq!(n, spec.neurons.len());
    assert_eq!(nin, spec.input_names().len());
    let x = vec![0.5; nin];
    let x2 = vec![0.5; 2 * nin];
    let mut lone = net.state();
    let mut pair = net.batch_state(2);
    for _ in 0..3 {
        net.step(&mut lone, &x);
        net.step_batch(&mut pair, &x2);
    }
    assert_eq!(lone.steps(), 3);
    assert_eq!((lone.h().len(), lone.y().len(), lone.a().len()), (n, n, n));
    for (i, (&h, &y)) in lone.h().iter().zip(lone.y()).enumerate() {
        assert_eq!(
            h.clamp(0.0, 1.0).to_bits(),
            y.to_bits(),
            "neuron {i}: y = {y} is not h = {h} clipped to [0, 1]"
        );
    }
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for k in 0..2 {
        let s = pair.get(k).expect("a state of the batch");
        assert_eq!(bits(s.h()), bits(lone.h()), "batch state {k}: h");
        assert_eq!(bits(s.y()), bits(lone.y()), "batch state {k}: y");
        assert_eq!(bits(s.a()), bits(lone.a()), "batch state {k}: a");
    }
    Verdict::Accepted
}

/// An input CSV for the inputs [`CSV_NAMES`]: refused by the reader
/// (`read`). An accepted table holds `rows x 2` finite numbers, and
/// written back as `sns::io` writes rows and read again it is the same
/// table bit for bit.
pub fn input_csv(data: &[u8]) -> Verdict {
    let names = CSV_NAMES.map(String::from);
    let Ok(table) = io::read_inputs_from(data, Path::new("<fuzz>"), &names) else {
        return Verdict::Refused("read");
    };
    table.check().expect("a table that was read is whole");
    assert_eq!(table.values.len(), table.rows() * names.len());
    assert!(table.values.iter().all(|v| v.is_finite()));
    let mut out = b"step,a,b\n".to_vec();
    for i in 0..table.rows() {
        io::write_row(&mut out, i as u64 + 1, table.row(i)).expect("writing to memory");
    }
    let again = io::read_inputs_from(&out[..], Path::new("<written>"), &names)
        .expect("written rows read back");
    assert_eq!(again.rows(), table.rows());
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&again.values), bits(&table.values));
    Verdict::Accepted
}

/// The verdicts of a fuzz check over one corpus directory (every file,
/// in name order).
#[derive(Debug)]
pub struct Replay {
    /// File name and verdict.
    pub verdicts: Vec<(String, Verdict)>,
}

impl Replay {
    /// Runs `check` on every file of `dir`. Panics (the test fails) if the
    /// directory cannot be read or holds no file.
    pub fn run(dir: &Path, check: impl Fn(&[u8]) -> Verdict) -> Replay {
        let mut files: Vec<_> = std::fs::read_dir(dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.expect("directory entry").path())
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        assert!(!files.is_empty(), "{} holds no file", dir.display());
        let verdicts = files
            .iter()
            .map(|p| {
                let data = std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                let name = p.file_name().unwrap_or_default().to_string_lossy();
                (name.into_owned(), check(&data))
            })
            .collect();
        Replay { verdicts }
    }

    /// Files accepted.
    pub fn accepted(&self) -> usize {
        self.verdicts
            .iter()
            .filter(|(_, v)| v.is_accepted())
            .count()
    }

    /// Files refused.
    pub fn refused(&self) -> usize {
        self.verdicts.len() - self.accepted()
    }

    /// The verdict of file `name`; panics if the corpus has no such file.
    pub fn verdict(&self, name: &str) -> Verdict {
        self.verdicts
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("the corpus has no file {name}"))
            .1
    }

    /// One line for the test log: `target: N files, A accepted, R refused (stage: count, ...)`.
    pub fn summary(&self, target: &str) -> String {
        let mut stages: Vec<(&str, usize)> = Vec::new();
        for (_, v) in &self.verdicts {
            if let Verdict::Refused(s) = v {
                match stages.iter_mut().find(|(n, _)| n == s) {
                    Some(e) => e.1 += 1,
                    None => stages.push((s, 1)),
                }
            }
        }
        let stages: Vec<String> = stages.iter().map(|(s, k)| format!("{s}: {k}")).collect();
        format!(
            "{target}: {} files, {} accepted, {} refused ({})",
            self.verdicts.len(),
            self.accepted(),
            self.refused(),
            stages.join(", ")
        )
    }

    /// Asserts the corpus has accepted and refused files and each `(name,
    /// verdict)` of `expected`; prints the summary.
    pub fn check(&self, target: &str, expected: &[(&str, Verdict)]) {
        println!("{}", self.summary(target));
        assert!(
            self.accepted() > 0,
            "{target}: no file of the corpus is accepted"
        );
        assert!(
            self.refused() > 0,
            "{target}: no file of the corpus is refused"
        );
        for &(name, want) in expected {
            assert_eq!(self.verdict(name), want, "{target}: {name}");
        }
    }
}
