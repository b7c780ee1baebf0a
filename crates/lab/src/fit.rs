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
    pub initial_loss: f64,
    pub final_loss: f64,
    pub initial_val_loss: Option<f64>,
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
    let trained_model = Model::new(&spec, plan.dt).map_err(|e| LabError::NetworkInvalid {
        path: plan.net_path.clone(),
        message: e.to_string(),
    })?;
    let engine = Engine::build(&spec, plan.dt).map_err(|e| LabError::NetworkInvalid {
        path: plan.net_path.clone(),
        message: e.to_string(),
    })?;
    let final_loss = train::grad::loss(&engine, &trained_model, &plan.data);
    let final_val_loss = plan
        .val
        .as_ref()
        .map(|(_, v)| train::grad::loss(&engine, &trained_model, v));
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
        initial_loss,
        final_loss,
        initial_val_loss,
        final_val_loss,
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
    write_atomic(&dir.join("history.csv"), history_csv(&t.history).as_bytes())?;
    write_json_atomic(&dir.join("report.json"), &t.report)?;
    loss_figure(&t.history).render(&dir.join("loss"))?;
    Ok(())
}

/// `epoch,loss,val_loss,seconds`, losses in shortest round-trip form,
/// seconds to the microsecond (the only column that varies between runs;
/// a small network's epoch takes a few milliseconds).
pub fn history_csv(history: &[Epoch]) -> String {
    let mut s = String::from("epoch,loss,val_loss,seconds\n");
    for e in history {
        let val = e.val_loss.map(|v| v.to_string()).unwrap_or_default();
        s.push_str(&format!("{},{},{val},{:.6}\n", e.epoch, e.loss, e.seconds));
    }
    s
}

/// log10 of the training (and validation) loss per epoch.
fn loss_figure(history: &[Epoch]) -> Figure {
    let mut panel = Panel::new("training loss", "epoch", "log10 mean squared error");
    let pts = |f: &dyn Fn(&Epoch) -> Option<f64>| -> Vec<(f64, f64)> {
        history
            .iter()
            .filter_map(|e| f(e).map(|v| (e.epoch as f64, v.log10())))
            .collect()
    };
    panel.series.push(Series::new(
        "training",
        pts(&|e| Some(e.loss)),
        SeriesStyle::LineMarkers,
    ));
    let val = pts(&|e| e.val_loss);
    if !val.is_empty() {
        panel
            .series
            .push(Series::new("validation", val, SeriesStyle::LineMarkers));
    }
    Figure {
        title: None,
        panels: vec![panel],
        cols: 1,
        panel_size: (720, 480),
        legend: Vec::new(),
    }
}
