//! Training runs as files: `snsgrasp gradient` and `snsgrasp train`.
//!
//! [`TrainPlan::new`] reads and validates everything (network, data,
//! `--learn`, hyper-parameters) before any work starts; [`write_training`]
//! trains and only then writes `network.toml`, `history.csv`, `report.json`
//! and `loss.png`/`.svg`, each atomically, so a refused or failed run leaves
//! no output. Every file but the `seconds` column of `history.csv` is a
//! function of the inputs and the seed.

use std::path::{Path, PathBuf};

use serde::Serialize;
use sns::NetworkSpec;
use train::engine::Engine;
use train::{Dataset, Epoch, FitParams, Model, ParamSet};

use crate::LabError;
use report::files::{write_atomic, write_json_atomic};
use report::plot::{Figure, Panel, Series, SeriesStyle};

/// A validated training request.
#[derive(Debug, Clone)]
pub struct TrainPlan {
    pub net_path: PathBuf,
    pub spec: NetworkSpec,
    /// Time step (s), the network file's.
    pub dt: f64,
    pub model: Model,
    pub learn: ParamSet,
    pub data_path: PathBuf,
    pub data: Dataset,
    pub val: Option<(PathBuf, Dataset)>,
    pub params: FitParams,
}

impl TrainPlan {
    /// Loads the network and the data, selects `learn`, checks `params`.
    pub fn new(
        net: &Path,
        data: &Path,
        val: Option<&Path>,
        learn: &str,
        params: FitParams,
    ) -> Result<Self, LabError> {
        params.validate()?;
        let spec = NetworkSpec::load(net)?;
        let val = val.map(DataSource::File);
        Self::from_parts(net, spec, DataSource::File(data), val, learn, params)
    }

    /// [`TrainPlan::new`] with the network already parsed (`net` names it
    /// in messages and the report) and the data from files or text.
    pub fn from_parts(
        net: &Path,
        spec: NetworkSpec,
        data: DataSource<'_>,
        val: Option<DataSource<'_>>,
        learn: &str,
        params: FitParams,
    ) -> Result<Self, LabError> {
        params.validate()?;
        params.check_val(val.is_some())?;
        let dt = spec.dt.ok_or_else(|| LabError::NoDt {
            path: net.to_path_buf(),
        })?;
        let model = Model::new(&spec, dt).map_err(|e| LabError::NetworkInvalid {
            path: net.to_path_buf(),
            message: e.to_string(),
        })?;
        let learn = ParamSet::select(&model, learn)?;
        let train_data = data.load(&model)?;
        let val = match val {
            Some(v) => {
                let d = v.load(&model)?;
                train_data.check_same_targets(&d, v.path())?;
                Some((v.path().to_path_buf(), d))
            }
            None => None,
        };
        Ok(TrainPlan {
            net_path: net.to_path_buf(),
            spec,
            dt,
            model,
            learn,
            data_path: data.path().to_path_buf(),
            data: train_data,
            val,
            params,
        })
    }

    /// The loss and its gradient at the file's parameters, as one JSON
    /// object `{"loss": L, "grad": {"<id>": value, ...}}` (ids in
    /// [`ParamSet`] order, numbers in shortest round-trip form).
    pub fn gradient_json(&self) -> Result<String, LabError> {
        let engine = Engine::build(&self.spec, self.dt).map_err(|e| LabError::NetworkInvalid {
            path: self.net_path.clone(),
            message: e.to_string(),
        })?;
        let (loss, grad) = train::gradient(&engine, &self.model, &self.data, &self.learn.ids);
        let num = |v: f64| serde_json::to_string(&v).unwrap_or_else(|_| "null".into());
        let mut s = format!("{{\"loss\": {}, \"grad\": {{", num(loss));
        for (i, (name, g)) in self.learn.names.iter().zip(&grad).enumerate() {
            if i > 0 {
                s.push_str(", ");
            }
            let key = serde_json::to_string(name).unwrap_or_default();
            s.push_str(&format!("{key}: {}", num(*g)));
        }
        s.push_str("}}");
        Ok(s)
    }
}

/// Training data: a CSV file, or CSV text named `path` in messages (data
/// built in memory, e.g. from numpy arrays).
#[derive(Debug, Clone, Copy)]
pub enum DataSource<'a> {
    File(&'a Path),
    Text { path: &'a Path, text: &'a str },
}

impl DataSource<'_> {
    /// The file, or the name of the text.
    pub fn path(&self) -> &Path {
        match self {
            DataSource::File(p) | DataSource::Text { path: p, .. } => p,
        }
    }

    fn load(&self, model: &Model) -> Result<Dataset, LabError> {
        Ok(match self {
            DataSource::File(p) => Dataset::load(p, model)?,
            DataSource::Text { path, text } => Dataset::parse(text, path, model)?,
        })
    }
}

/// One learned parameter before and after training.
#[derive(Debug, Clone, Serialize)]
pub struct ParamReport {
    pub id: String,
    pub initial: f64,
    pub trained: f64,
}

/// `report.json`: the request, the losses and the parameters (no timings).
#[derive(Debug, Clone, Serialize)]
pub struct TrainReport {
    pub network: String,
    pub data: String,
    pub val: Option<String>,
    pub sequences: usize,
    pub target_cells: usize,
    pub optimizer: &'static str,
    pub epochs: usize,
    pub batch: usize,
    pub lr: f64,
    pub lr_decay: f64,
    pub clip_grad: Option<f64>,
    pub seed: u64,
    /// `last` or `best` (`--keep`).
    pub keep: &'static str,
    /// The epoch whose parameters `network.toml` holds.
    pub kept_epoch: usize,
    /// Loss on the training data at the input network's parameters.
    pub initial_loss: f64,
    /// The kept epoch's `loss` (its `history.csv` row, the same f64).
    pub final_loss: f64,
    pub initial_val_loss: Option<f64>,
    /// The kept epoch's `val_loss`.
    pub final_val_loss: Option<f64>,
    pub params: Vec<ParamReport>,
}

/// What a training run gives: the trained network, its report, its history.
#[derive(Debug, Clone)]
pub struct Trained {
    pub spec: NetworkSpec,
    pub report: TrainReport,
    pub history: Vec<Epoch>,
}

/// Trains as planned and writes the products into `dir` (created). Calls
/// `on_epoch` after every epoch (for a progress bar).
pub fn write_training(
    plan: &TrainPlan,
    dir: &Path,
    on_epoch: impl FnMut(&Epoch),
) -> Result<(TrainReport, Vec<Epoch>), LabError> {
    let t = run_training(plan, on_epoch)?;
    write_trained(&t, dir)?;
    Ok((t.report, t.history))
}

/// Trains as planned, writing nothing; `on_epoch` as in [`write_training`].
pub fn run_training(plan: &TrainPlan, on_epoch: impl FnMut(&Epoch)) -> Result<Trained, LabError> {
    let engine0 = Engine::build(&plan.spec, plan.dt).map_err(|e| LabError::NetworkInvalid {
        path: plan.net_path.clone(),
        message: e.to_string(),
    })?;
    let initial_loss = train::grad::loss(&engine0, &plan.model, &plan.data);
    let initial_val_loss = plan
        .val
        .as_ref()
        .map(|(_, v)| train::grad::loss(&engine0, &plan.model, v));
    let initial = plan.learn.values(&plan.model);
    let mut spec = plan.spec.clone();
    let history = train::train(
        &mut spec,
        plan.dt,
        &plan.learn,
        &plan.data,
        plan.val.as_ref().map(|(_, d)| d),
        &plan.params,
        on_epoch,
    )?;
    let kept = train::kept_epoch(&history, plan.params.keep)
        .cloned()
        .ok_or(train::TrainError::KeepBestWithoutVal)?;
    let trained_model = Model::new(&spec, plan.dt).map_err(|e| LabError::NetworkInvalid {
        path: plan.net_path.clone(),
        message: e.to_string(),
    })?;
    let trained = plan.learn.values(&trained_model);
    let p = &plan.params;
    let report = TrainReport {
        network: plan.net_path.display().to_string(),
        data: plan.data_path.display().to_string(),
        val: plan.val.as_ref().map(|(p, _)| p.display().to_string()),
        sequences: plan.data.sequences.len(),
        target_cells: plan.data.cells(),
        optimizer: p.optimizer.name(),
        epochs: p.epochs,
        batch: p.batch,
        lr: p.lr,
        lr_decay: p.lr_decay,
        clip_grad: p.clip_grad,
        seed: p.seed,
        keep: p.keep.name(),
        kept_epoch: kept.epoch,
        initial_loss,
        final_loss: kept.loss,
        initial_val_loss,
        final_val_loss: kept.val_loss,
        params: plan
            .learn
            .names
            .iter()
            .zip(initial.iter().zip(&trained))
            .map(|(id, (&a, &b))| ParamReport {
                id: id.clone(),
                initial: a,
                trained: b,
            })
            .collect(),
    };
    Ok(Trained {
        spec,
        report,
        history,
    })
}

/// Writes `network.toml`, `history.csv`, `report.json` and `loss.png`/`.svg`
/// of a training run into `dir` (created), each atomically.
pub fn write_trained(t: &Trained, dir: &Path) -> Result<(), LabError> {
    std::fs::create_dir_all(dir).map_err(|source| LabError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    write_atomic(
        &dir.join("network.toml"),
        t.spec
            .to_toml_string()
            .map_err(LabError::Network)?
            .as_bytes(),
    )?;
    let kept = t.report.kept_epoch;
    write_atomic(
        &dir.join("history.csv"),
        history_csv(&t.history, kept).as_bytes(),
    )?;
    write_json_atomic(&dir.join("report.json"), &t.report)?;
    loss_figure(&t.history, kept).render(&dir.join("loss"))?;
    Ok(())
}

/// `epoch,loss,val_loss,batch_loss,lr,kept,seconds` (docs/training.md
/// says what each is): numbers in shortest round-trip form, `kept` 1 on the
/// row of epoch `kept` and 0 elsewhere, seconds to the microsecond (the
/// only column that varies between runs; a small network's epoch takes a
/// few milliseconds).
pub fn history_csv(history: &[Epoch], kept: usize) -> String {
    let mut s = String::from("epoch,loss,val_loss,batch_loss,lr,kept,seconds\n");
    for e in history {
        let val = e.val_loss.map(|v| v.to_string()).unwrap_or_default();
        s.push_str(&format!(
            "{},{},{val},{},{},{},{:.6}\n",
            e.epoch,
            e.loss,
            e.batch_loss,
            e.lr,
            u8::from(e.epoch == kept),
            e.seconds
        ));
    }
    s
}

/// Epochs up to which each point gets a marker; beyond, lines only.
const MARKER_EPOCHS: usize = 30;

/// Ratio of the largest to the smallest loss above which the y axis is
/// log10 of the loss rather than the loss.
const LOG_RATIO: f64 = 20.0;

/// The training loss (solid, blue) and the validation loss (dashed,
/// vermillion, drawn over it) per epoch, the kept epoch as a green dot; the
/// y axis is log10 of the loss when the losses span more than [`LOG_RATIO`],
/// and leaves its upper 40 % free of data, where the legend sits.
fn loss_figure(history: &[Epoch], kept: usize) -> Figure {
    let all = history
        .iter()
        .flat_map(|e| std::iter::once(e.loss).chain(e.val_loss))
        .filter(|v| v.is_finite() && *v > 0.0);
    let (lo, hi) = all.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let log = lo > 0.0 && hi / lo > LOG_RATIO;
    let y = |v: f64| if log { v.log10() } else { v };
    let label = if log {
        "log10 loss (mean squared error)"
    } else {
        "loss (mean squared error)"
    };
    let mut panel = Panel::new("training loss", "epoch", label);
    panel.x_integer = true;
    let pts = |f: &dyn Fn(&Epoch) -> Option<f64>| -> Vec<(f64, f64)> {
        history
            .iter()
            .filter_map(|e| f(e).map(|v| (e.epoch as f64, y(v))))
            .collect()
    };
    let style = if history.len() <= MARKER_EPOCHS {
        SeriesStyle::LineMarkers
    } else {
        SeriesStyle::Line
    };
    panel
        .series
        .push(Series::new("training", pts(&|e| Some(e.loss)), style));
    let val = pts(&|e| e.val_loss);
    let has_val = !val.is_empty();
    if has_val {
        panel
            .series
            .push(Series::new("validation", val, SeriesStyle::Dashed));
    }
    // The kept epoch on the curve it was chosen by: green after the two
    // curves, vermillion after the training curve alone.
    if let Some(k) = history.iter().find(|e| e.epoch == kept) {
        let v = if has_val { k.val_loss } else { Some(k.loss) };
        panel.series.push(Series::new(
            format!("kept network (epoch {kept})"),
            v.map(|v| vec![(kept as f64, y(v))]).unwrap_or_default(),
            SeriesStyle::Markers,
        ));
    }
    if hi >= lo {
        let (a, b) = (y(lo), y(hi));
        let span = if b > a { b - a } else { a.abs().max(1e-12) };
        panel.y_range = Some((a - 0.05 * span, a + span / 0.58));
    }
    Figure {
        title: None,
        panels: vec![panel],
        cols: 1,
        panel_size: (720, 480),
        legend: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn history(n: usize, val: bool, span: f64) -> Vec<Epoch> {
        (1..=n)
            .map(|e| {
                let loss = span.powf(-(e as f64 - 1.0) / (n as f64 - 1.0));
                Epoch {
                    epoch: e,
                    loss,
                    val_loss: val.then_some(loss * 1.5),
                    batch_loss: loss,
                    seconds: 0.0,
                    lr: 0.1,
                }
            })
            .collect()
    }

    fn styles(f: &Figure) -> Vec<SeriesStyle> {
        f.panels[0].series.iter().map(|s| s.style).collect()
    }

    #[test]
    fn the_loss_plot_draws_both_curves_apart_and_leaves_the_legend_room() {
        use SeriesStyle::*;
        let f = loss_figure(&history(12, true, 1000.0), 5);
        assert_eq!(styles(&f), [LineMarkers, Dashed, Markers]);
        let p = &f.panels[0];
        assert!(p.y_label.starts_with("log10"), "{}", p.y_label);
        assert_eq!(
            p.series[2].points,
            [(5.0, (1.5 * 1000f64.powf(-4.0 / 11.0)).log10())]
        );
        // No point in the upper 40 % of the y axis, where the legend goes.
        let (y0, y1) = p.y_range.unwrap();
        let top = p.series.iter().flat_map(|s| &s.points).map(|q| q.1);
        assert!(top.fold(f64::MIN, f64::max) < y0 + 0.6 * (y1 - y0));
        // Many epochs: lines only; a narrow range: the loss itself.
        let f = loss_figure(&history(200, false, 3.0), 200);
        assert_eq!(styles(&f), [Line, Markers]);
        assert!(f.panels[0].y_label.starts_with("loss"));
        assert_eq!(f.panels[0].series[0].points[199], (200.0, 1.0 / 3.0));
    }

    #[test]
    fn history_csv_marks_the_kept_row() {
        let csv = history_csv(&history(3, false, 2.0), 2);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], "epoch,loss,val_loss,batch_loss,lr,kept,seconds");
        assert_eq!(
            lines[2],
            "2,0.7071067811865476,,0.7071067811865476,0.1,1,0.000000"
        );
        assert!(lines[1].ends_with(",0,0.000000") && lines[3].ends_with(",0,0.000000"));
    }
}
