//! The row format of `trials.csv` and of the journal `trials.journal.csv`
//! (the same columns without `force_norm`), and reading them back against
//! the plan. Numbers are written with Rust's shortest round-trip formatting,
//! so a value read back is bit-identical to the one written.

use std::collections::HashMap;
use std::path::Path;

use report::journal::complete_lines;
pub use report::journal::Journal;

use super::config::{heavy_fraction, ExperimentConfig};
use super::plan::PlannedTrial;
use crate::LabError;

/// What a trial produced (the columns that do not come from the plan).
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub success: bool,
    /// Start of the success window (s); `None` without success.
    pub time_to_success_s: Option<f64>,
    pub attempts: u32,
    /// Max over time of the summed jaw forces (N).
    pub max_force_n: f64,
    /// Why the trial ended as it did.
    pub outcome: pnp::Outcome,
    /// A failed trial whose jaws were stuck on the box's top during a
    /// re-attempt (the paper's Fig. 7 failure, `pnp::stuck`).
    pub stuck_on_top: bool,
    /// Per attempt: max summed jaw force (N) and max commanded closure (mm).
    pub per_attempt: Vec<(f64, f64)>,
}

impl Outcome {
    /// The columns of a trial's summary.
    pub fn of(s: &crate::trial::TrialSummary) -> Outcome {
        Outcome {
            success: s.success,
            time_to_success_s: s.time_to_success_s,
            attempts: s.attempts,
            max_force_n: s.max_force_n,
            outcome: s.outcome,
            stuck_on_top: s.stuck_on_top,
            per_attempt: s
                .per_attempt
                .iter()
                .map(|a| (a.max_force_n, a.max_closure_mm))
                .collect(),
        }
    }
}

/// `a;b;c` of the numbers (empty for none).
fn join(values: impl Iterator<Item = f64>) -> String {
    values.map(|v| v.to_string()).collect::<Vec<_>>().join(";")
}

/// The column names, sweep columns after `controller`; with `force_norm` for
/// `trials.csv`, without for the journal.
pub fn header(cfg: &ExperimentConfig, force_norm: bool) -> Vec<String> {
    let mut h = vec!["controller".to_string()];
    h.extend(cfg.sweeps.iter().map(|s| s.name.clone()));
    h.extend(
        [
            "repetition",
            "heavy_fraction",
            "object",
            "mass_kg",
            "seed",
            "success",
            "time_to_success_s",
            "attempts",
            "max_force_n",
            "outcome",
            "stuck_on_top",
            "attempt_max_force_n",
            "attempt_max_closure_mm",
        ]
        .map(String::from),
    );
    if force_norm {
        h.push("force_norm".into());
    }
    h
}

/// The cells of one row.
pub fn cells(
    cfg: &ExperimentConfig,
    points: &[Vec<f64>],
    t: &PlannedTrial,
    o: &Outcome,
    force_norm: Option<f64>,
) -> Vec<String> {
    let mut c = vec![cfg.controllers[t.controller].to_string()];
    c.extend(points[t.point].iter().map(|v| v.to_string()));
    c.extend([
        t.repetition.to_string(),
        heavy_fraction(t.group).to_string(),
        t.object.to_string(),
        t.mass_kg.to_string(),
        t.seed.to_string(),
        u8::from(o.success).to_string(),
        o.time_to_success_s
            .map(|v| v.to_string())
            .unwrap_or_default(),
        o.attempts.to_string(),
        o.max_force_n.to_string(),
        o.outcome.to_string(),
        u8::from(o.stuck_on_top).to_string(),
        join(o.per_attempt.iter().map(|a| a.0)),
        join(o.per_attempt.iter().map(|a| a.1)),
    ]);
    if let Some(f) = force_norm {
        c.push(f.to_string());
    }
    c
}

/// Renders a header and rows as CSV bytes.
pub fn to_csv(path: &Path, header: &[String], rows: &[Vec<String>]) -> Result<Vec<u8>, LabError> {
    let csv_error = |source| report::ReportError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).map_err(csv_error)?;
    for r in rows {
        w.write_record(r).map_err(csv_error)?;
    }
    w.into_inner().map_err(|e| LabError::Io {
        path: path.to_path_buf(),
        source: e.into_error(),
    })
}

/// Maps the key columns of a row back to its planned trial.
pub struct Index<'a> {
    cfg: &'a ExperimentConfig,
    points: &'a [Vec<f64>],
    by_key: HashMap<(usize, usize, u32, u32, u32), &'a PlannedTrial>,
}

impl<'a> Index<'a> {
    pub fn new(
        cfg: &'a ExperimentConfig,
        points: &'a [Vec<f64>],
        plan: &'a [PlannedTrial],
    ) -> Self {
        let by_key = plan
            .iter()
            .map(|t| ((t.controller, t.point, t.repetition, t.group, t.object), t))
            .collect();
        Index {
            cfg,
            points,
            by_key,
        }
    }

    /// Reads a `trials.csv` (`force_norm`) or journal file: every row must
    /// be a trial of the plan with the planned mass and seed. A last line
    /// without its newline (a write cut short by a kill) is ignored.
    pub fn read(
        &self,
        path: &Path,
        force_norm: bool,
    ) -> Result<Vec<(&'a PlannedTrial, Outcome)>, LabError> {
        let bytes = std::fs::read(path).map_err(|source| LabError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let complete = complete_lines(&bytes);
        let expected = header(self.cfg, force_norm);
        let mut r = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(&bytes[..complete]);
        let mut out = Vec::new();
        for (line, rec) in r.records().enumerate() {
            let rec = rec.map_err(|source| LabError::CsvRead {
                path: path.to_path_buf(),
                source,
            })?;
            let row = Row {
                rec: &rec,
                header: &expected,
                path,
                line: line + 1,
            };
            if row.line == 1 {
                row.check_header()?;
                continue;
            }
            if rec.len() != expected.len() {
                return Err(row.bad(format!("{} cells, expected {}", rec.len(), expected.len())));
            }
            let t = self.trial(&row)?;
            out.push((t, row.outcome()?));
        }
        Ok(out)
    }

    /// The planned trial a row is of, with the planned mass and seed.
    fn trial(&self, row: &Row) -> Result<&'a PlannedTrial, LabError> {
        let name = row.cell("controller")?;
        let controller = self
            .cfg
            .controllers
            .iter()
            .position(|c| c.name() == name)
            .ok_or_else(|| row.bad(format!("controller {name:?} is not in the configuration")))?;
        let mut values = Vec::with_capacity(self.cfg.sweeps.len());
        for s in &self.cfg.sweeps {
            values.push(row.num(&s.name)?);
        }
        let point = self
            .points
            .iter()
            .position(|p| *p == values)
            .ok_or_else(|| {
                row.bad(format!(
                    "sweep values {values:?} are not in the configuration"
                ))
            })?;
        let hf = row.num("heavy_fraction")?;
        let group = (hf * 10.0).round();
        if !(0.0..=10.0).contains(&group) || heavy_fraction(group as u32) != hf {
            return Err(row.bad(format!("heavy_fraction = {hf} is not a group")));
        }
        let key = (
            controller,
            point,
            row.int("repetition")? as u32,
            group as u32,
            row.int("object")? as u32,
        );
        let t = *self
            .by_key
            .get(&key)
            .ok_or_else(|| row.bad("repetition or object outside the configuration".into()))?;
        if row.num("mass_kg")? != t.mass_kg || row.int("seed")? != t.seed {
            return Err(row.bad(format!(
                "mass_kg = {}, seed = {} differ from the plan's {}, {} \
                 (written by another configuration or program version?)",
                row.cell("mass_kg")?,
                row.cell("seed")?,
                t.mass_kg,
                t.seed
            )));
        }
        Ok(t)
    }
}

/// One record of a trials file or journal, read by column name.
struct Row<'r> {
    rec: &'r csv::StringRecord,
    /// The expected column names.
    header: &'r [String],
    path: &'r Path,
    /// 1 for the header.
    line: usize,
}

impl<'r> Row<'r> {
    /// The error for this row.
    fn bad(&self, message: String) -> LabError {
        LabError::Journal {
            path: self.path.to_path_buf(),
            line: self.line,
            message,
        }
    }

    /// Refuses a header other than the expected one.
    fn check_header(&self) -> Result<(), LabError> {
        if self.rec.iter().ne(self.header.iter().map(String::as_str)) {
            return Err(self.bad(format!(
                "header is {:?}, expected {:?}",
                self.rec.iter().collect::<Vec<_>>().join(","),
                self.header.join(",")
            )));
        }
        Ok(())
    }

    /// The cell of column `name`; a column the file's header lacks is an
    /// error naming it (the header was checked, so this means a reader
    /// asked for a column the format does not have).
    fn cell(&self, name: &str) -> Result<&'r str, LabError> {
        self.header
            .iter()
            .position(|h| h == name)
            .and_then(|i| self.rec.get(i))
            .ok_or_else(|| self.bad(format!("no column {name:?}")))
    }

    fn num(&self, name: &str) -> Result<f64, LabError> {
        let cell = self.cell(name)?;
        cell.parse::<f64>()
            .map_err(|_| self.bad(format!("{name} = {cell:?} is not a number")))
    }

    fn int(&self, name: &str) -> Result<u64, LabError> {
        let cell = self.cell(name)?;
        cell.parse::<u64>()
            .map_err(|_| self.bad(format!("{name} = {cell:?} is not a whole number")))
    }

    fn flag(&self, name: &str) -> Result<bool, LabError> {
        match self.cell(name)? {
            "0" => Ok(false),
            "1" => Ok(true),
            s => Err(self.bad(format!("{name} = {s:?} is not 0 or 1"))),
        }
    }

    /// A `;`-separated list of numbers (empty for none).
    fn list(&self, name: &str) -> Result<Vec<f64>, LabError> {
        let c = self.cell(name)?;
        if c.is_empty() {
            return Ok(Vec::new());
        }
        c.split(';')
            .map(|v| {
                v.parse::<f64>()
                    .map_err(|_| self.bad(format!("{name} = {c:?} is not a list of numbers")))
            })
            .collect()
    }

    /// The outcome columns.
    fn outcome(&self) -> Result<Outcome, LabError> {
        let success = self.flag("success")?;
        let time_to_success_s = match self.cell("time_to_success_s")? {
            "" => None,
            _ => Some(self.num("time_to_success_s")?),
        };
        let (forces, closures) = (
            self.list("attempt_max_force_n")?,
            self.list("attempt_max_closure_mm")?,
        );
        if forces.len() != closures.len() {
            return Err(self.bad(format!(
                "attempt_max_force_n has {} values but attempt_max_closure_mm {}",
                forces.len(),
                closures.len()
            )));
        }
        Ok(Outcome {
            success,
            time_to_success_s,
            attempts: self.int("attempts")? as u32,
            max_force_n: self.num("max_force_n")?,
            outcome: self.cell("outcome")?.parse().map_err(|m| self.bad(m))?,
            stuck_on_top: self.flag("stuck_on_top")?,
            per_attempt: forces.into_iter().zip(closures).collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_column_the_header_lacks_is_an_error_naming_it() {
        let rec = csv::StringRecord::from(vec!["modulated", "1"]);
        let header = vec!["controller".to_string(), "repetition".to_string()];
        let row = Row {
            rec: &rec,
            header: &header,
            path: Path::new("trials.csv"),
            line: 2,
        };
        assert_eq!(row.cell("repetition").unwrap(), "1");
        let e = row.cell("seed").unwrap_err().to_string();
        assert_eq!(e, "trials.csv, line 2: no column \"seed\"");
        assert!(row.int("seed").is_err(), "not the first column's value");
    }
}
