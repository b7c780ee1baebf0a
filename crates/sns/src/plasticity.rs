//! Plasticity in the network description: short-term plasticity of a
//! synapse (`[[short_term]]`, facilitation and depression) and long-term
//! plasticity of a parameter by a three-factor rule (`[[plasticity]]`),
//! with the checks of every field. The equations are in docs/model.md
//! ("Plasticity"); the compiled rules and their step are in
//! `network::plastic`.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::error::{ItemRef, SpecError};
use crate::rules;
use crate::spec::NetworkSpec;

fn is_zero(x: &f64) -> bool {
    *x == 0.0 && x.is_sign_positive()
}
fn default_base() -> f64 {
    1.0
}
fn is_one(x: &f64) -> bool {
    *x == 1.0
}

/// Short-term plasticity of the synapse `from -> to` (every `[[synapse]]`
/// of that pair, summed): its `w` and `v` are scaled by `s = (u / base) x`,
/// with facilitation `u` in `[base, 1]` and the depression resource `x` in
/// `(0, 1]`, both driven by the presynaptic output. At rest `s = 1`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShortTermSpec {
    pub from: String,
    pub to: String,
    /// Facilitation time constant (s, >= 0): `u` relaxes to `base`.
    pub tau_f: f64,
    /// Depression recovery time constant (s, >= 0): `x` relaxes to 1.
    pub tau_d: f64,
    /// Baseline use U in (0, 1]: the value of `u` at rest. Default 1.
    #[serde(default = "default_base", skip_serializing_if = "is_one")]
    pub base: f64,
    /// Facilitation strength F (>= 0): how fast activity drives `u` to 1.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub facilitation: f64,
    /// Depression strength D (>= 0): how fast activity uses up `x`.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub depression: f64,
}

/// The parameter a long-term rule learns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlasticParam {
    /// A neuron's modulation strength k (>= 0).
    K,
    /// A neuron's membrane time constant tau (s, >= 0).
    Tau,
    /// A neuron's bias b.
    Bias,
    /// A synapse's numerator weight W.
    W,
    /// A synapse's conductance V (>= 0).
    V,
}

impl PlasticParam {
    /// The parameter of the file's `param` field.
    pub fn parse(name: &str) -> Option<PlasticParam> {
        Some(match name {
            "k" => PlasticParam::K,
            "tau" => PlasticParam::Tau,
            "bias" => PlasticParam::Bias,
            "w" => PlasticParam::W,
            "v" => PlasticParam::V,
            _ => return None,
        })
    }
    /// Its name in the file.
    pub fn name(self) -> &'static str {
        match self {
            PlasticParam::K => "k",
            PlasticParam::Tau => "tau",
            PlasticParam::Bias => "bias",
            PlasticParam::W => "w",
            PlasticParam::V => "v",
        }
    }
    /// True for a synapse's parameter (`w`, `v`), false for a neuron's.
    pub fn of_synapse(self) -> bool {
        matches!(self, PlasticParam::W | PlasticParam::V)
    }
    /// The rule of the format its values (start and bounds) obey.
    pub(crate) fn rule(self) -> rules::Rule {
        match self {
            PlasticParam::K => rules::K,
            PlasticParam::Tau => rules::TAU,
            PlasticParam::Bias => rules::BIAS,
            PlasticParam::W => rules::W,
            PlasticParam::V => rules::V,
        }
    }
}

/// Long-term plasticity of one parameter by a three-factor rule: an
/// eligibility trace `e` of the product of the `pre` and `post` outputs
/// (time constant `tau_e`), gated by `m = y_up - y_down`, moves the value:
/// `theta += eta m e dt`, clamped to `[lo, hi]`. The start value is the
/// parameter's value in the network (the neuron's field or the synapse's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlasticitySpec {
    /// Name of the learned value; default `<neuron>.<param>` or
    /// `<from>-><to>.<param>`. Unique among the rules.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The learned parameter: `k`, `tau`, `bias` (of `neuron`) or `w`,
    /// `v` (of the synapse `from -> to`).
    pub param: String,
    /// The neuron of a neuron parameter.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub neuron: Option<String>,
    /// Further neurons whose same parameter takes the learned value (the
    /// two neurons of an integrator); their start value must be equal.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tied: Vec<String>,
    /// The synapse of a synapse parameter (exactly one `[[synapse]]` of the pair).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to: Option<String>,
    /// Presynaptic factor of the trace (default: `from` for a synapse,
    /// none, i.e. 1, for a neuron parameter).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pre: Option<String>,
    /// Postsynaptic factor of the trace (default: `to` for a synapse,
    /// `neuron` for a neuron parameter).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub post: Option<String>,
    /// The neuron whose output raises the value (the experience signal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub up: Option<String>,
    /// The neuron whose output lowers the value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub down: Option<String>,
    /// Learning rate (>= 0; 0 leaves the value as it starts).
    pub eta: f64,
    /// Time constant of the eligibility trace (s, >= 0).
    pub tau_e: f64,
    /// Bounds of the value: `lo <= start <= hi`.
    pub lo: f64,
    pub hi: f64,
    /// The eligibility trace at the start (default 0; a saved network
    /// keeps its trace here).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub trace: f64,
}

impl PlasticitySpec {
    /// A rule learning neuron `neuron`'s parameter `param` (`k`, `tau`,
    /// `bias`), raised by `up`'s output, with rate `eta`, trace time
    /// constant `tau_e` and bounds `[lo, hi]`; no presynaptic factor.
    pub fn neuron(
        param: &str,
        neuron: &str,
        up: &str,
        eta: f64,
        tau_e: f64,
        lo: f64,
        hi: f64,
    ) -> Self {
        PlasticitySpec {
            name: None,
            param: param.into(),
            neuron: Some(neuron.into()),
            tied: Vec::new(),
            from: None,
            to: None,
            pre: None,
            post: None,
            up: Some(up.into()),
            down: None,
            eta,
            tau_e,
            lo,
            hi,
            trace: 0.0,
        }
    }
    /// A rule learning the `w` or `v` of synapse `from -> to` (trace of
    /// `y_from y_to`), raised by `up`'s output.
    #[allow(clippy::too_many_arguments)]
    pub fn synapse(
        param: &str,
        from: &str,
        to: &str,
        up: &str,
        eta: f64,
        tau_e: f64,
        lo: f64,
        hi: f64,
    ) -> Self {
        PlasticitySpec {
            neuron: None,
            from: Some(from.into()),
            to: Some(to.into()),
            ..PlasticitySpec::neuron(param, "", up, eta, tau_e, lo, hi)
        }
    }

    /// The name of the learned value (its own or the default).
    pub fn value_name(&self) -> String {
        if let Some(n) = &self.name {
            return n.clone();
        }
        match (&self.neuron, &self.from, &self.to) {
            (Some(n), _, _) => format!("{n}.{}", self.param),
            (None, Some(f), Some(t)) => format!("{f}->{t}.{}", self.param),
            _ => self.param.clone(),
        }
    }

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
pub(crate) fn check(spec: &NetworkSpec, index: &HashMap<&str, usize>) -> Result<(), SpecError> {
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
