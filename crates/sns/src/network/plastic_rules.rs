//! The compiled form of a network's plasticity rules, by index (data
//! only: `network::plastic` compiles and steps them; docs/model.md,
//! "Plasticity"). A [`Network`](super::Network) holds them when its file
//! has `[[short_term]]` or `[[plasticity]]` entries.

use crate::plasticity::PlasticParam;

/// Short-term plasticity of one row entry.
#[derive(Debug, Clone)]
pub(super) struct Stp {
    pub(super) entry: u32,
    pub(super) pre: u32,
    pub(super) tau_f: f64,
    pub(super) tau_d: f64,
    pub(super) base: f64,
    pub(super) fac: f64,
    pub(super) dep: f64,
}

/// What a long-term rule sets.
#[derive(Debug, Clone)]
pub(super) enum Target {
    /// `k`, `tau` or `bias` of these neurons (the first is the rule's).
    Neurons(PlasticParam, Vec<u32>),
    /// `w` or `v` of this row entry.
    Entry(PlasticParam, u32),
}

/// One long-term (three-factor) rule.
#[derive(Debug, Clone)]
pub(super) struct Ltp {
    pub(super) name: String,
    pub(super) target: Target,
    pub(super) pre: Option<u32>,
    pub(super) post: Option<u32>,
    pub(super) up: Option<u32>,
    pub(super) down: Option<u32>,
    pub(super) eta: f64,
    pub(super) tau_e: f64,
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) trace: f64,
}

/// The plasticity of a network.
#[derive(Debug, Clone, Default)]
pub(super) struct Plastic {
    pub(super) stp: Vec<Stp>,
    pub(super) ltp: Vec<Ltp>,
}

impl Plastic {
    /// Values per state: theta and e of each long-term rule, u and x of
    /// each short-term rule.
    pub(super) fn slots(&self) -> usize {
        2 * (self.ltp.len() + self.stp.len())
    }
    /// Slot of rule `r`'s theta; its trace is at `theta_slot + ltp.len()`.
    pub(super) fn theta(&self, r: usize) -> usize {
        r
    }
    pub(super) fn trace(&self, r: usize) -> usize {
        self.ltp.len() + r
    }
    pub(super) fn u(&self, j: usize) -> usize {
        2 * self.ltp.len() + j
    }
    pub(super) fn x(&self, j: usize) -> usize {
        2 * self.ltp.len() + self.stp.len() + j
    }
}
