//! [`Session`]: the loop of [`super::run`] turned inside out, for callers
//! that evaluate a generation's candidates elsewhere (a process pool, a
//! Dask or Ray cluster, through the Python package). The caller asks for
//! the pending candidates, evaluates each with [`super::evaluate`]
//! wherever it likes, and puts the results back by index; the session
//! journals each one, tells CMA-ES once the generation is complete, and
//! writes the same files as `snsgrasp tune` at the end. With a folder it
//! resumes from that folder's journal exactly as the command does, so the
//! result equals the command's whatever evaluated the candidates.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;

use super::eval::{evaluate, EvalResult};
use super::folder::{check_candidate, check_networks, open_folder, JOURNAL};
use super::outputs::{self, TuneReport};
use super::spec::TuneSpec;
use super::tuner::{EvalRow, Tuner};
use crate::LabError;

/// The files of a session with an output folder.
struct Folder {
    out: PathBuf,
    _lock: crate::experiment::FolderLock,
    journal: report::journal::Journal,
}

/// A tuning run driven by its caller (see the module docs).
pub struct Session {
    tuner: Tuner,
    folder: Option<Folder>,
    journaled: BTreeMap<(u32, u32), EvalRow>,
    /// The results of the current generation so far (empty between generations).
    current: Vec<Option<EvalResult>>,
    ran: usize,
    resumed: usize,
    start: Instant,
}

impl Session {
    /// Starts (or, from `out`'s journal, resumes) a run of `spec`; with no
    /// `out` nothing is written. Refused before anything is written as
    /// [`super::run`] refuses.
    pub fn open(spec: &TuneSpec, out: Option<&Path>) -> Result<Session, LabError> {
        check_networks(spec)?;
        let (folder, journaled) = match out {
            Some(out) => {
                let (lock, journaled, journal) = open_folder(spec, out)?;
                let folder = Folder {
                    out: out.to_path_buf(),
                    _lock: lock,
                    journal,
                };
                (Some(folder), journaled)
            }
            None => (None, BTreeMap::new()),
        };
        Ok(Session {
            tuner: Tuner::new(spec)?,
            folder,
            journaled,
            current: Vec::new(),
            ran: 0,
            resumed: 0,
            start: Instant::now(),
        })
    }

    /// Whether every generation of the budget is done.
    pub fn finished(&self) -> bool {
        self.tuner.finished()
    }

    /// The current generation's candidates still to evaluate, as (index,
    /// candidate); journaled ones are taken from the journal (their
    /// candidates checked bit for bit). Empty once finished.
    pub fn pending(&mut self) -> Result<Vec<(usize, Vec<f64>)>, LabError> {
        loop {
            if self.tuner.finished() {
                return Ok(Vec::new());
            }
            let g = self.tuner.generation();
            let cands = self.tuner.ask();
            if self.current.is_empty() {
                let mut current = Vec::with_capacity(cands.len());
                for (i, c) in cands.iter().enumerate() {
                    let row = self.journaled.get(&(g, i as u32));
                    if let Some(row) = row {
                        check_candidate(&row.candidate, c, g, i)?;
                        self.resumed += 1;
                    }
                    current.push(row.map(|r| r.result));
                }
                self.current = current;
            }
            if !self.tell_if_complete()? {
                return Ok(cands
                    .into_iter()
                    .enumerate()
                    .filter(|(i, _)| self.current[*i].is_none())
                    .collect());
            }
        }
    }

    /// Puts the result of pending candidate `index` of the current
    /// generation: journaled at once, told with the generation's others
    /// once all are in.
    pub fn put(&mut self, index: usize, result: EvalResult) -> Result<(), LabError> {
        let open = self.current.get(index).is_some_and(Option::is_none);
        if !open {
            return Err(LabError::Usage(format!(
                "tune: candidate {index} is not pending in generation {} (call pending() first; each result is put once)",
                self.tuner.generation()
            )));
        }
        let row = EvalRow {
            generation: self.tuner.generation(),
            index: index as u32,
            candidate: self.tuner.ask().swap_remove(index),
            result,
        };
        if let Some(f) = &mut self.folder {
            f.journal.append(&outputs::cells(&row))?;
        }
        self.current[index] = Some(result);
        self.ran += 1;
        self.tell_if_complete()?;
        Ok(())
    }

    /// Evaluates the pending candidates of the current generation here, in
    /// parallel on `threads` worker threads (`None` or 0: all cores), and
    /// puts their results in index order.
    pub fn evaluate_pending(&mut self, threads: Option<usize>) -> Result<(), LabError> {
        let pending = self.pending()?;
        let spec = self.tuner.spec().clone();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.unwrap_or(0))
            .build()
            .map_err(|e| LabError::ThreadPool(e.to_string()))?;
        let results: Vec<EvalResult> = pool.install(|| {
            pending
                .par_iter()
                .map(|(_, c)| evaluate(&spec, c))
                .collect::<Result<_, _>>()
        })?;
        for ((i, _), r) in pending.iter().zip(results) {
            self.put(*i, r)?;
        }
        Ok(())
    }

    /// Tells CMA-ES the current generation once every result is in.
    fn tell_if_complete(&mut self) -> Result<bool, LabError> {
        if self.current.iter().any(Option::is_none) {
            return Ok(false);
        }
        let results: Vec<EvalResult> = std::mem::take(&mut self.current)
            .into_iter()
            .flatten()
            .collect();
        self.tuner.tell(&results)?;
        Ok(true)
    }

    /// The search: its spec, the evaluations told and the best.
    pub fn tuner(&self) -> &Tuner {
        &self.tuner
    }

    /// The report of the finished run; with a folder, `evals.csv`,
    /// `params.toml`, `convergence.png/.svg` and `report.json` are
    /// written (atomically, `report.json` last) and the journal removed.
    pub fn finish(self) -> Result<TuneReport, LabError> {
        if !self.tuner.finished() {
            return Err(LabError::Usage(format!(
                "tune: finish() before the end ({} of {} evaluations told)",
                self.tuner.rows().len(),
                self.tuner.spec().evaluations()
            )));
        }
        let spec = self.tuner.spec();
        let report = TuneReport::of(spec, &self.tuner, self.ran, self.resumed, self.start);
        if let Some(f) = self.folder {
            outputs::write(&f.out, spec, &self.tuner, &report)?;
            drop(f.journal);
            let _ = std::fs::remove_file(f.out.join(JOURNAL));
        }
        Ok(report)
    }
}
