//! The search state of a tune: CMA-ES over the spec's fitted parameters
//! and the evaluations told so far ([`Tuner`]), which `tune::run`, a resume
//! and the Python package's executors drive the same way.

use serde::{Deserialize, Serialize};

use super::eval::EvalResult;
use super::spec::TuneSpec;
use crate::LabError;

/// One finished evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalRow {
    pub generation: u32,
    pub index: u32,
    /// One value per fitted parameter, in the spec's order.
    pub candidate: Vec<f64>,
    pub result: EvalResult,
}

/// CMA-ES over a spec's fitted parameters, with the evaluations told so far.
pub struct Tuner {
    spec: TuneSpec,
    es: train::search::CmaEs,
    rows: Vec<EvalRow>,
}

impl Tuner {
    /// A fresh search from the spec's starting point.
    pub fn new(spec: &TuneSpec) -> Result<Tuner, LabError> {
        let lower: Vec<f64> = spec.fit.iter().map(|f| f.lower).collect();
        let upper: Vec<f64> = spec.fit.iter().map(|f| f.upper).collect();
        let es = train::search::CmaEs::new(
            &spec.x0(),
            &lower,
            &upper,
            spec.sigma0,
            Some(spec.popsize as usize),
            spec.seed,
        )?;
        Ok(Tuner {
            spec: spec.clone(),
            es,
            rows: Vec::new(),
        })
    }

    /// Whether every generation of the budget has been told.
    pub fn finished(&self) -> bool {
        self.es.generation() >= self.spec.generations() as usize
    }

    /// The next generation's candidates (the same until told).
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        self.es.ask()
    }

    /// Tells the results of the asked generation, in candidate order.
    pub fn tell(&mut self, results: &[EvalResult]) -> Result<(), LabError> {
        let cands = self.es.ask();
        if results.len() != cands.len() {
            return Err(LabError::Usage(format!(
                "tell: {} results for a generation of {} candidates",
                results.len(),
                cands.len()
            )));
        }
        let generation = self.es.generation() as u32;
        let fitness: Vec<f64> = results.iter().map(|r| -r.objective).collect();
        self.es.tell(&fitness)?;
        for (i, (c, r)) in cands.into_iter().zip(results).enumerate() {
            self.rows.push(EvalRow {
                generation,
                index: i as u32,
                candidate: c,
                result: *r,
            });
        }
        Ok(())
    }

    /// Every evaluation told, in order.
    pub fn rows(&self) -> &[EvalRow] {
        &self.rows
    }

    /// The best evaluation so far (CMA-ES's best).
    pub fn best(&self) -> Option<&EvalRow> {
        let (x, _) = self.es.best()?;
        let same = |a: &[f64]| a.iter().zip(&x).all(|(p, q)| p.to_bits() == q.to_bits());
        self.rows.iter().find(|r| same(&r.candidate))
    }

    /// Generations told so far (the one [`Tuner::ask`] gives next).
    pub fn generation(&self) -> u32 {
        self.es.generation() as u32
    }

    /// The spec searched.
    pub fn spec(&self) -> &TuneSpec {
        &self.spec
    }
}
