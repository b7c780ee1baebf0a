//! The rows of a `learn` run (`curve.csv`, and its journal while running),
//! reading them back for a resume, and the final outputs: `curve.csv`,
//! `learned.toml`, `curve.png` / `curve.svg`.

use std::path::Path;

use report::plot::{Figure, Panel, Series, SeriesStyle};

use super::config::{LearnConfig, LearnManifest, CURVE, JOURNAL, LEARNED};
use super::sequence::SequenceTrial;
use crate::trial::TrialSummary;
use crate::LabError;

/// The fixed columns of `curve.csv`; each learned parameter follows.
pub const CURVE_COLUMNS: [&str; 6] = [
    "trial",
    "mass_kg",
    "success",
    "outcome",
    "attempts",
    "max_force_n",
];

/// Trials in the moving average of the success panel.
pub const MOVING_AVERAGE: usize = 20;

/// One trial of a run: what `curve.csv` holds.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveRow {
    /// 1-based.
    pub trial: usize,
    pub mass_kg: f64,
    pub success: bool,
    pub outcome: String,
    pub attempts: u32,
    /// Largest 5-step median of the summed jaw forces (N).
    pub max_force_n: f64,
    /// The learned values after the trial.
    pub learned: Vec<f64>,
}

impl CurveRow {
    /// The row of trial `t` with summary `s` and the values learned by its end.
    pub fn of(t: &SequenceTrial, s: &TrialSummary, learned: Vec<f64>) -> CurveRow {
        CurveRow {
            trial: t.trial,
            mass_kg: t.mass_kg,
            success: s.success,
            outcome: s.outcome.name().to_string(),
            attempts: s.attempts,
            max_force_n: s.max_force_n,
            learned,
        }
    }

    /// The cells; numbers in Rust's shortest round-trip form, so a value
    /// read back is the same `f64`.
    pub fn cells(&self) -> Vec<String> {
        let mut c = vec![
            self.trial.to_string(),
            self.mass_kg.to_string(),
            u8::from(self.success).to_string(),
            self.outcome.clone(),
            self.attempts.to_string(),
            self.max_force_n.to_string(),
        ];
        c.extend(self.learned.iter().map(|v| v.to_string()));
        c
    }
}

/// The header of `curve.csv` with learned parameters `names`.
pub fn header(names: &[String]) -> Vec<String> {
    CURVE_COLUMNS
        .iter()
        .map(|s| s.to_string())
        .chain(names.iter().cloned())
        .collect()
}

/// The rows already done in `out`: `curve.csv` of a finished run, else the
/// journal's complete lines. Each must be the next trial of `plan` with
/// its mass, and carry `learned` values.
pub fn resume(
    out: &Path,
    plan: &[SequenceTrial],
    learned: usize,
) -> Result<Vec<CurveRow>, LabError> {
    for name in [CURVE, JOURNAL] {
        let path = out.join(name);
        if path.exists() {
            return read_rows(&path, plan, learned);
        }
    }
    Ok(Vec::new())
}

fn read_rows(
    path: &Path,
    plan: &[SequenceTrial],
    learned: usize,
) -> Result<Vec<CurveRow>, LabError> {
    let bytes = std::fs::read(path).map_err(|source| LabError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let keep = report::journal::complete_lines(&bytes);
    let mut reader = csv::Reader::from_reader(&bytes[..keep]);
    let mut rows = Vec::new();
    for (i, rec) in reader.records().enumerate() {
        let line = i + 2;
        let bad = |message: String| LabError::Journal {
            path: path.to_path_buf(),
            line,
            message,
        };
        let rec = rec.map_err(|e| bad(e.to_string()))?;
        let row = parse_row(&rec, learned).map_err(bad)?;
        let Some(t) = plan.get(rows.len()) else {
            return Err(bad(format!("the sequence has only {} trials", plan.len())));
        };
        if row.trial != t.trial || row.mass_kg.to_bits() != t.mass_kg.to_bits() {
            return Err(bad(format!(
                "trial {} with a {} kg box, but the sequence's trial {} has {} kg",
                row.trial, row.mass_kg, t.trial, t.mass_kg
            )));
        }
        rows.push(row);
    }
    Ok(rows)
}

fn parse_row(rec: &csv::StringRecord, learned: usize) -> Result<CurveRow, String> {
    if rec.len() != CURVE_COLUMNS.len() + learned {
        return Err(format!(
            "{} cells, expected {}",
            rec.len(),
            CURVE_COLUMNS.len() + learned
        ));
    }
    let num = |i: usize| -> Result<f64, String> {
        rec[i]
            .parse::<f64>()
            .map_err(|_| format!("{} = {:?} is not a number", header_name(i), &rec[i]))
    };
    let int = |i: usize| -> Result<u64, String> {
        rec[i]
            .parse::<u64>()
            .map_err(|_| format!("{} = {:?} is not a whole number", header_name(i), &rec[i]))
    };
    Ok(CurveRow {
        trial: int(0)? as usize,
        mass_kg: num(1)?,
        success: match &rec[2] {
            "1" => true,
            "0" => false,
            v => return Err(format!("success = {v:?} must be 0 or 1")),
        },
        outcome: rec[3].to_string(),
        attempts: int(4)? as u32,
        max_force_n: num(5)?,
        learned: (CURVE_COLUMNS.len()..rec.len())
            .map(num)
            .collect::<Result<Vec<f64>, String>>()?,
    })
}

fn header_name(i: usize) -> String {
    CURVE_COLUMNS.get(i).map_or_else(
        || format!("learned value {}", i + 1 - CURVE_COLUMNS.len()),
        |s| s.to_string(),
    )
}

/// The bytes of `curve.csv`.
fn curve_csv(names: &[String], rows: &[CurveRow]) -> Result<Vec<u8>, LabError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| LabError::CsvRead {
        path: CURVE.into(),
        source: e,
    };
    w.write_record(header(names)).map_err(err)?;
    for r in rows {
        w.write_record(r.cells()).map_err(err)?;
    }
    w.into_inner().map_err(|e| LabError::Io {
        path: CURVE.into(),
        source: e.into_error(),
    })
}

/// Writes the final outputs, then removes the journal.
pub fn finish(
    cfg: &LearnConfig,
    out: &Path,
    manifest: &LearnManifest,
    rows: &[CurveRow],
    network: &sns::NetworkSpec,
) -> Result<(), LabError> {
    write_file(out, CURVE, &curve_csv(&manifest.learned, rows)?)?;
    let mut learned = network.clone();
    learned.dt = Some(cfg.scene.dt_s);
    let text = learned
        .to_toml_string()
        .map_err(|e| LabError::Pnp(pnp::PnpError::Network(e)))?;
    write_file(out, LEARNED, crate::network_doc::annotate(&text).as_bytes())?;
    curve_figure(cfg, &manifest.learned, rows).render(&out.join("curve"))?;
    crate::resume::remove_journal(&out.join(JOURNAL))
}

/// The moving average of success over the last [`MOVING_AVERAGE`] trials
/// (fewer at the start).
fn moving_success(rows: &[CurveRow]) -> Vec<(f64, f64)> {
    (0..rows.len())
        .map(|i| {
            let from = (i + 1).saturating_sub(MOVING_AVERAGE);
            let w = &rows[from..=i];
            let s = w.iter().filter(|r| r.success).count() as f64 / w.len() as f64;
            (rows[i].trial as f64, s)
        })
        .collect()
}

/// The learning curve: success (moving average), max force per trial
/// (light and heavy boxes apart), and each learned parameter.
pub fn curve_figure(cfg: &LearnConfig, names: &[String], rows: &[CurveRow]) -> Figure {
    let mut success = Panel::new(
        format!("A: success, moving average of {MOVING_AVERAGE} trials"),
        "trial",
        "success rate",
    );
    success.series.push(Series::new(
        "success",
        moving_success(rows),
        SeriesStyle::Line,
    ));
    success.y_range = Some((0.0, 1.05));
    let mut force = Panel::new(
        "B: max force per trial",
        "trial",
        "max summed jaw force (N)",
    );
    let split = 0.5 * (cfg.light_kg[1] + cfg.heavy_kg[0]);
    for (label, heavy) in [("light box", false), ("heavy box", true)] {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| (r.mass_kg > split) == heavy)
            .map(|r| (r.trial as f64, r.max_force_n))
            .collect();
        if !pts.is_empty() {
            force
                .series
                .push(Series::new(label, pts, SeriesStyle::Markers));
        }
    }
    let mut panels = vec![success, force];
    for p in &mut panels {
        p.x_integer = true;
    }
    for (j, name) in names.iter().enumerate() {
        let mut p = Panel::new(format!("learned {name}"), "trial", name.clone());
        let pts = rows
            .iter()
            .map(|r| (r.trial as f64, r.learned[j]))
            .collect();
        p.series
            .push(Series::new(name.clone(), pts, SeriesStyle::Line));
        panels.push(p);
    }
    Figure {
        title: Some(format!(
            "learning curve: {} controller, sequence {}, {} trials, seed {}",
            cfg.controller, cfg.sequence, cfg.trials, cfg.seed
        )),
        cols: 2,
        panels,
        panel_size: (640, 360),
        legend: Vec::new(),
    }
}

/// Writes `bytes` to `out/name` atomically.
pub fn write_file(out: &Path, name: &str, bytes: &[u8]) -> Result<(), LabError> {
    Ok(report::files::write_atomic(&out.join(name), bytes)?)
}
