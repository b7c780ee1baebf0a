//! Plasticity in the network description: short-term plasticity of a
//! synapse (`[[short_term]]`, facilitation and depression) and long-term
//! plasticity of a parameter by a three-factor rule (`[[plasticity]]`),
//! with the checks of every field. The equations are in docs/model.md
//! ("Plasticity"); the compiled rules and their step are in
//! `network::plastic`.

use serde::{Deserialize, Serialize};

use crate::rules;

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
}
