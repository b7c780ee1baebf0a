//! The checks of a network description ([`NetworkSpec::validate`]): every
//! rule of the format (docs/model.md, "The network file"), the neurons, the
//! links and the plasticity rules, each error naming the item, the field
//! and the value. Apart from the description itself so that the plain
//! types (`spec`, `plasticity`) do not depend on their checks.

use std::collections::HashMap;

use crate::error::{ItemRef, SpecError};
use crate::plasticity::{PlasticParam, PlasticitySpec};
use crate::rules;
use crate::spec::NetworkSpec;

impl NetworkSpec {
    /// Checks every rule of the format; the first violation is returned.
    pub fn validate(&self) -> Result<(), SpecError> {
        if let Some(dt) = self.dt {
            rules::dt(dt)?;
        }
        let m = &self.modulation;
        let net = ItemRef {
            kind: "modulation",
            index: 0,
            label: String::new(),
        };
        check_modulation(&net, m.tau_m, m.delay, m.beta)?;
        if self.neurons.is_empty() {
            return Err(SpecError::NoNeurons);
        }
        let index = self.check_neurons()?;
        self.check_links(&index)?;
        crate::channels_check::check(self, &index)?;
        check_plasticity(self, &index)?;
        crate::spiking_check::check(self, &index)
    }

    /// The rules of each neuron, in file order; returns the index of the
    /// names.
    fn check_neurons(&self) -> Result<HashMap<&str, usize>, SpecError> {
        let m = &self.modulation;
        let mut index: HashMap<&str, usize> = HashMap::new();
        for (i, n) in self.neurons.iter().enumerate() {
            let item = ItemRef {
                kind: "neuron",
                index: i,
                label: n.name.clone(),
            };
            check_name(&item, "name", &n.name)?;
            if index.insert(&n.name, i).is_some() {
                return Err(SpecError::DuplicateName {
                    item,
                    name: n.name.clone(),
                });
            }
            rules::TAU.check(n.tau, || item.clone())?;
            rules::BIAS.check(n.bias, || item.clone())?;
            rules::INIT.check(n.init, || item.clone())?;
            rules::K.check(n.k, || item.clone())?;
            rules::alpha(n.alpha, || item.clone())?;
            check_modulation(
                &item,
                n.tau_m.unwrap_or(m.tau_m),
                n.delay.unwrap_or(m.delay),
                n.beta.unwrap_or(m.beta),
            )?;
        }
        Ok(index)
    }

    /// The rules of the synapses, modulatory links and inputs, which must
    /// name neurons of `index`.
    fn check_links(&self, index: &HashMap<&str, usize>) -> Result<(), SpecError> {
        let link = |kind, i, from: &str, to: &str| ItemRef {
            kind,
            index: i,
            label: format!("{from} -> {to}"),
        };
        for (i, s) in self.synapses.iter().enumerate() {
            let item = link("synapse", i, &s.from, &s.to);
            known(index, &item, "from", &s.from)?;
            known(index, &item, "to", &s.to)?;
            rules::W.check(s.w, || item.clone())?;
            rules::V.check(s.v, || item.clone())?;
        }
        for (i, s) in self.modulatory.iter().enumerate() {
            let item = link("modulatory", i, &s.from, &s.to);
            known(index, &item, "from", &s.from)?;
            known(index, &item, "to", &s.to)?;
            rules::WEIGHT.check(s.weight, || item.clone())?;
        }
        for (i, s) in self.inputs.iter().enumerate() {
            let item = link("input", i, &s.name, &s.to);
            check_name(&item, "name", &s.name)?;
            known(index, &item, "to", &s.to)?;
            rules::GAIN.check(s.gain, || item.clone())?;
        }
        Ok(())
    }
}

impl PlasticitySpec {
    /// The parameter's start value in `spec` (already checked to exist).
    pub fn start_value(&self, spec: &NetworkSpec) -> Option<f64> {
        let param = PlasticParam::parse(&self.param)?;
        if param.of_synapse() {
            let (f, t) = (self.from.as_deref()?, self.to.as_deref()?);
            let s = spec.synapses.iter().find(|s| s.from == f && s.to == t)?;
            return Some(if param == PlasticParam::W { s.w } else { s.v });
        }
        let n = spec
            .neurons
            .iter()
            .find(|n| Some(&n.name) == self.neuron.as_ref())?;
        Some(neuron_value(n, param))
    }
}

fn check_modulation(item: &ItemRef, tau_m: f64, delay: f64, beta: f64) -> Result<(), SpecError> {
    rules::TAU_M.check(tau_m, || item.clone())?;
    rules::DELAY.check(delay, || item.clone())?;
    rules::BETA.check(beta, || item.clone())
}

/// `Ok` when `name` (the `field` of `item`) is a neuron of `index`.
fn known(
    index: &HashMap<&str, usize>,
    item: &ItemRef,
    field: &'static str,
    name: &str,
) -> Result<(), SpecError> {
    if index.contains_key(name) {
        Ok(())
    } else {
        Err(SpecError::UnknownNeuron {
            item: item.clone(),
            field,
            name: name.to_string(),
        })
    }
}

fn check_name(item: &ItemRef, field: &'static str, name: &str) -> Result<(), SpecError> {
    let bad = name.trim().is_empty()
        || name != name.trim()
        || name.contains([',', '"', '\n', '\r'])
        || name == "step";
    if bad {
        Err(SpecError::BadName {
            item: item.clone(),
            field,
            name: name.to_string(),
        })
    } else {
        Ok(())
    }
}

/// The value of neuron parameter `param` of `n`.
pub(crate) fn neuron_value(n: &crate::spec::NeuronSpec, param: PlasticParam) -> f64 {
    match param {
        PlasticParam::K => n.k,
        PlasticParam::Tau => n.tau,
        PlasticParam::Bias => n.bias,
        PlasticParam::W | PlasticParam::V => unreachable!("a synapse parameter"),
    }
}

/// The rule of short-term time constants, strengths and trace time constants.
const fn nonneg(field: &'static str, text: &'static str) -> rules::Rule {
    rules::Rule::new(field, |v| v >= 0.0, text)
}
const TAU_F: rules::Rule = nonneg("tau_f", "must be >= 0 s");
const TAU_D: rules::Rule = nonneg("tau_d", "must be >= 0 s");
const FACILITATION: rules::Rule = nonneg("facilitation", "must be >= 0");
const DEPRESSION: rules::Rule = nonneg("depression", "must be >= 0");
const BASE: rules::Rule = rules::Rule::new("base", |v| v > 0.0 && v <= 1.0, "must be in (0, 1]");
const ETA: rules::Rule = nonneg("eta", "must be >= 0");
const TAU_E: rules::Rule = nonneg("tau_e", "must be >= 0 s");
const TRACE: rules::Rule = rules::Rule::new("trace", |_| true, "must be finite");

/// A rule's own error: `message` already names the field and the value.
fn fault(item: &ItemRef, field: &'static str, message: String) -> SpecError {
    SpecError::Plasticity {
        item: item.clone(),
        field,
        message,
    }
}

/// The checks of `[[short_term]]` and `[[plasticity]]`, after the
/// neurons (`index`: name to position) and links have passed theirs.
fn check_plasticity(spec: &NetworkSpec, index: &HashMap<&str, usize>) -> Result<(), SpecError> {
    let pairs = synapse_counts(spec);
    let mut stp_seen: HashMap<(&str, &str), usize> = HashMap::new();
    for (i, s) in spec.short_term.iter().enumerate() {
        let item = ItemRef {
            kind: "short_term",
            index: i,
            label: format!("{} -> {}", s.from, s.to),
        };
        known(index, &item, "from", &s.from)?;
        known(index, &item, "to", &s.to)?;
        if !pairs.contains_key(&(s.from.as_str(), s.to.as_str())) {
            return Err(fault(
                &item,
                "from",
                format!("there is no synapse {} -> {} to make plastic", s.from, s.to),
            ));
        }
        if let Some(j) = stp_seen.insert((&s.from, &s.to), i) {
            return Err(fault(
                &item,
                "from",
                format!(
                    "synapse {} -> {} already has short-term plasticity (short_term #{})",
                    s.from,
                    s.to,
                    j + 1
                ),
            ));
        }
        for (rule, v) in [
            (TAU_F, s.tau_f),
            (TAU_D, s.tau_d),
            (BASE, s.base),
            (FACILITATION, s.facilitation),
            (DEPRESSION, s.depression),
        ] {
            rule.check(v, || item.clone())?;
        }
    }
    let mut targets: HashMap<String, usize> = HashMap::new();
    let mut names: HashMap<String, usize> = HashMap::new();
    for (i, r) in spec.plasticity.iter().enumerate() {
        let item = ItemRef {
            kind: "plasticity",
            index: i,
            label: r.value_name(),
        };
        check_rule(spec, index, &pairs, &item, r)?;
        if let Some(j) = names.insert(r.value_name(), i) {
            return Err(fault(
                &item,
                "name",
                format!(
                    "name {:?} is already the name of plasticity #{}",
                    r.value_name(),
                    j + 1
                ),
            ));
        }
        for t in target_keys(r) {
            if let Some(j) = targets.insert(t.clone(), i) {
                return Err(fault(
                    &item,
                    "param",
                    format!("{t} is already learned by plasticity #{}", j + 1),
                ));
            }
        }
    }
    Ok(())
}

/// How many `[[synapse]]` entries each `(from, to)` pair has.
fn synapse_counts(spec: &NetworkSpec) -> HashMap<(&str, &str), usize> {
    let mut pairs = HashMap::new();
    for s in &spec.synapses {
        *pairs.entry((s.from.as_str(), s.to.as_str())).or_insert(0) += 1;
    }
    pairs
}

/// The parameters a rule sets, as `neuron N k` / `synapse A -> B w`.
fn target_keys(r: &PlasticitySpec) -> Vec<String> {
    match (&r.neuron, &r.from, &r.to) {
        (Some(n), _, _) => std::iter::once(n)
            .chain(&r.tied)
            .map(|n| format!("{} of neuron {n}", r.param))
            .collect(),
        (None, Some(f), Some(t)) => vec![format!("{} of synapse {f} -> {t}", r.param)],
        _ => Vec::new(),
    }
}

/// One `[[plasticity]]` rule: its name, target, factors and numbers.
fn check_rule(
    spec: &NetworkSpec,
    index: &HashMap<&str, usize>,
    pairs: &HashMap<(&str, &str), usize>,
    item: &ItemRef,
    r: &PlasticitySpec,
) -> Result<(), SpecError> {
    if let Some(n) = &r.name {
        check_value_name(item, n)?;
    }
    let Some(param) = PlasticParam::parse(&r.param) else {
        return Err(fault(item, "param", format!("param = {:?} is not a plastic parameter (k, tau or bias of a neuron; w or v of a synapse)", r.param)));
    };
    check_target(index, pairs, item, r, param)?;
    for (field, name) in [
        ("pre", &r.pre),
        ("post", &r.post),
        ("up", &r.up),
        ("down", &r.down),
    ] {
        if let Some(name) = name {
            known(index, item, field, name)?;
        }
    }
    if r.up.is_none() && r.down.is_none() {
        return Err(fault(
            item,
            "up",
            "names no modulator neuron: give `up` (raises the value), `down` (lowers it) or both"
                .into(),
        ));
    }
    ETA.check(r.eta, || item.clone())?;
    TAU_E.check(r.tau_e, || item.clone())?;
    TRACE.check(r.trace, || item.clone())?;
    let bound = param.rule();
    for (field, v) in [("lo", r.lo), ("hi", r.hi)] {
        if !bound.holds(v) {
            let why = if v.is_finite() {
                bound.text()
            } else {
                "must be finite"
            };
            return Err(fault(
                item,
                field,
                format!(
                    "{field} = {v} is not allowed ({why}, like {})",
                    param.name()
                ),
            ));
        }
    }
    if r.lo > r.hi {
        return Err(fault(
            item,
            "lo",
            format!("the bounds cross: lo = {} > hi = {}", r.lo, r.hi),
        ));
    }
    let start = r.start_value(spec).expect("target checked");
    if !(r.lo..=r.hi).contains(&start) {
        return Err(fault(
            item,
            "lo",
            format!(
                "the start value {} = {start} is outside [lo, hi] = [{}, {}]",
                param.name(),
                r.lo,
                r.hi
            ),
        ));
    }
    check_tied(spec, item, r, param, start)
}

/// The target of a rule: a neuron (and its tied neurons) for `k`, `tau`,
/// `bias`; a synapse of exactly one `[[synapse]]` entry for `w`, `v`.
fn check_target(
    index: &HashMap<&str, usize>,
    pairs: &HashMap<(&str, &str), usize>,
    item: &ItemRef,
    r: &PlasticitySpec,
    param: PlasticParam,
) -> Result<(), SpecError> {
    if !param.of_synapse() {
        if r.from.is_some() || r.to.is_some() {
            return Err(fault(
                item,
                "from",
                format!(
                    "param = {:?} is a neuron's: give `neuron`, not `from`/`to`",
                    r.param
                ),
            ));
        }
        let Some(n) = &r.neuron else {
            return Err(fault(
                item,
                "neuron",
                format!(
                    "param = {:?} needs `neuron` (the neuron whose {} is learned)",
                    r.param, r.param
                ),
            ));
        };
        known(index, item, "neuron", n)?;
        for t in &r.tied {
            known(index, item, "tied", t)?;
        }
        return Ok(());
    }
    if r.neuron.is_some() || !r.tied.is_empty() {
        return Err(fault(
            item,
            "neuron",
            format!(
                "param = {:?} is a synapse's: give `from` and `to`, not `neuron`/`tied`",
                r.param
            ),
        ));
    }
    let (Some(f), Some(t)) = (&r.from, &r.to) else {
        return Err(fault(
            item,
            "from",
            format!(
                "param = {:?} needs `from` and `to` (the synapse whose {} is learned)",
                r.param, r.param
            ),
        ));
    };
    known(index, item, "from", f)?;
    known(index, item, "to", t)?;
    match pairs.get(&(f.as_str(), t.as_str())) {
        None => Err(fault(item, "from", format!("there is no synapse {f} -> {t} to learn"))),
        Some(&1) => Ok(()),
        Some(&c) => Err(fault(item, "from", format!("synapse {f} -> {t} is given by {c} [[synapse]] entries; a learned synapse must be one entry"))),
    }
}

/// Tied neurons start where the target does.
fn check_tied(
    spec: &NetworkSpec,
    item: &ItemRef,
    r: &PlasticitySpec,
    param: PlasticParam,
    start: f64,
) -> Result<(), SpecError> {
    for t in &r.tied {
        let n = spec.neurons.iter().find(|n| &n.name == t).expect("known");
        let v = neuron_value(n, param);
        if v.to_bits() != start.to_bits() {
            return Err(fault(
                item,
                "tied",
                format!(
                    "tied neuron {t:?} has {} = {v}, not the start value {start}",
                    param.name()
                ),
            ));
        }
    }
    Ok(())
}

/// A learned value's name is a CSV column: the rules of neuron names.
fn check_value_name(item: &ItemRef, name: &str) -> Result<(), SpecError> {
    let bad = name.trim().is_empty()
        || name != name.trim()
        || name.contains([',', '"', '\n', '\r'])
        || name == "step";
    if bad {
        Err(SpecError::BadName {
            item: item.clone(),
            field: "name",
            name: name.to_string(),
        })
    } else {
        Ok(())
    }
}
