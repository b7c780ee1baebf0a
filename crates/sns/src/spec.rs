//! The network description: plain, validated, serializable data.
//!
//! A [`NetworkSpec`] lists neurons, synapses, modulatory links and named
//! inputs by *name*. It cannot be stepped: [`crate::compile`] turns it into a
//! [`crate::Network`]. This module also reads and writes the TOML network
//! format (see docs/model.md) and refuses bad input with an error that names
//! the item, the field and the value.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::channels::{ChannelSpec, ElectricalSpec, Integrator};
use crate::error::{FileError, ItemRef, SpecError};
use crate::plasticity::{self, PlasticitySpec, ShortTermSpec};
use crate::spiking::{SpikeSpec, SpikingSynapseSpec};

/// Network-wide defaults of the modulation dynamics (Eqs 7-11); each neuron
/// may override every field.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModulationSpec {
    /// Modulation time constant tau_m (s, > 0). Default 1 s.
    #[serde(default = "default_tau_m")]
    pub tau_m: f64,
    /// Delay t_d of the modulatory signal (s, >= 0); becomes
    /// `max(1, round(delay / dt))` steps. Default 0 (one step).
    #[serde(default)]
    pub delay: f64,
    /// Decay ratio beta in [0, 1]: decay is `1/beta` times slower than
    /// full build-up. Default 0.1.
    #[serde(default = "default_beta")]
    pub beta: f64,
}

fn default_tau_m() -> f64 {
    1.0
}
fn default_beta() -> f64 {
    0.1
}
fn default_alpha() -> i64 {
    1
}
fn default_one() -> f64 {
    1.0
}
fn is_zero(x: &f64) -> bool {
    *x == 0.0 && x.is_sign_positive()
}
fn is_one(x: &f64) -> bool {
    *x == 1.0
}
fn is_alpha_default(a: &i64) -> bool {
    *a == 1
}

impl Default for ModulationSpec {
    fn default() -> Self {
        ModulationSpec {
            tau_m: default_tau_m(),
            delay: 0.0,
            beta: default_beta(),
        }
    }
}

/// One non-spiking neuron.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NeuronSpec {
    /// Unique name; synapses, links, inputs and CSV columns refer to it.
    pub name: String,
    /// Membrane time constant (s, >= 0; 0 follows h_hat within the step).
    pub tau: f64,
    /// Bias b (normalized units, R = 1).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub bias: f64,
    /// Initial membrane state h_0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub init: f64,
    /// Modulation strength k (>= 0; 0 = output not modulated).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub k: f64,
    /// Modulation exponent: +1 amplifies, -1 divides the output.
    #[serde(default = "default_alpha", skip_serializing_if = "is_alpha_default")]
    pub alpha: i64,
    /// Override of [`ModulationSpec::tau_m`] (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tau_m: Option<f64>,
    /// Override of [`ModulationSpec::delay`] (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay: Option<f64>,
    /// Override of [`ModulationSpec::beta`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beta: Option<f64>,
    /// Voltage-gated ion channels (`[[neuron.channel]]`; docs/model.md,
    /// "Electrical synapses and gated channels").
    #[serde(default, rename = "channel", skip_serializing_if = "Vec::is_empty")]
    pub channels: Vec<ChannelSpec>,
    /// Makes the neuron spiking: its adaptive threshold (docs/model.md,
    /// "Spiking neurons and synapses").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spike: Option<SpikeSpec>,
}

impl NeuronSpec {
    /// A neuron with time constant `tau` (s), bias 0, h_0 = 0, no modulation.
    pub fn new(name: impl Into<String>, tau: f64) -> Self {
        NeuronSpec {
            name: name.into(),
            tau,
            bias: 0.0,
            init: 0.0,
            k: 0.0,
            alpha: 1,
            tau_m: None,
            delay: None,
            beta: None,
            channels: Vec::new(),
            spike: None,
        }
    }
    /// Sets the bias.
    pub fn bias(mut self, bias: f64) -> Self {
        self.bias = bias;
        self
    }
    /// Sets the initial membrane state h_0.
    pub fn init(mut self, init: f64) -> Self {
        self.init = init;
        self
    }
    /// Modulates the output by `(1 + k a)^alpha`.
    pub fn modulated(mut self, k: f64, alpha: i64) -> Self {
        self.k = k;
        self.alpha = alpha;
        self
    }
    /// Makes the neuron spiking with threshold `spike`.
    pub fn spiking(mut self, spike: SpikeSpec) -> Self {
        self.spike = Some(spike);
        self
    }
    /// Overrides the modulation dynamics of this neuron (tau_m in s, delay in s, beta).
    pub fn modulation(mut self, tau_m: f64, delay: f64, beta: f64) -> Self {
        self.tau_m = Some(tau_m);
        self.delay = Some(delay);
        self.beta = Some(beta);
        self
    }
}

/// A synapse: `W[to][from] += w`, `V[to][from] += v`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynapseSpec {
    pub from: String,
    pub to: String,
    /// Conductance times reversal potential (normalized; any sign).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub w: f64,
    /// Conductance relative to the leak (>= 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub v: f64,
}

/// A modulatory link: `Wm[to][from] += weight`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModulatorySpec {
    pub from: String,
    pub to: String,
    /// Mask weight (>= 0). Default 1.
    #[serde(default = "default_one", skip_serializing_if = "is_one")]
    pub weight: f64,
}

/// A named external input: the numerator of `h_hat` of `to` gets `gain * x`.
/// Several entries may share a name (one signal feeding several neurons).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputSpec {
    pub name: String,
    pub to: String,
    #[serde(default = "default_one")]
    pub gain: f64,
}

/// A whole network, by names. Build it in code with the methods below or
/// read it from TOML with [`NetworkSpec::from_toml_str`] / [`NetworkSpec::load`].
///
/// ```
/// use sns::{NetworkSpec, NeuronSpec};
/// let mut spec = NetworkSpec::default();
/// spec.add_neuron(NeuronSpec::new("pre", 0.05).bias(1.0));
/// spec.add_neuron(NeuronSpec::new("post", 0.05));
/// spec.add_synapse("pre", "post", 0.5, 0.0);
/// let net = sns::compile(&spec, 0.001).unwrap();
/// assert_eq!(net.len(), 2);
/// ```
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkSpec {
    /// Time step (s) stored with the network; a run may override it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    #[serde(default)]
    pub modulation: ModulationSpec,
    #[serde(default, rename = "neuron")]
    pub neurons: Vec<NeuronSpec>,
    #[serde(default, rename = "synapse", skip_serializing_if = "Vec::is_empty")]
    pub synapses: Vec<SynapseSpec>,
    #[serde(default, rename = "modulatory", skip_serializing_if = "Vec::is_empty")]
    pub modulatory: Vec<ModulatorySpec>,
    #[serde(default, rename = "input", skip_serializing_if = "Vec::is_empty")]
    pub inputs: Vec<InputSpec>,
    /// Short-term plasticity of synapses (docs/model.md, "Plasticity").
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub short_term: Vec<ShortTermSpec>,
    /// Long-term plasticity of parameters by three-factor rules.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub plasticity: Vec<PlasticitySpec>,
    /// Electrical synapses (docs/model.md, "Electrical synapses and gated channels").
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub electrical: Vec<ElectricalSpec>,
    /// How membranes and slow gates are integrated (default backward
    /// Euler; forward Euler reproduces SNS-Toolbox's step).
    #[serde(default, skip_serializing_if = "Integrator::is_default")]
    pub integrator: Integrator,
    /// Spiking synapses (docs/model.md, "Spiking neurons and synapses").
    #[serde(
        default,
        rename = "spiking_synapse",
        skip_serializing_if = "Vec::is_empty"
    )]
    pub spiking_synapses: Vec<SpikingSynapseSpec>,
}

impl NetworkSpec {
    /// Adds a neuron; returns its name for chaining into synapses.
    pub fn add_neuron(&mut self, neuron: NeuronSpec) -> String {
        let name = neuron.name.clone();
        self.neurons.push(neuron);
        name
    }
    /// Adds a synapse `from -> to` with `W += w`, `V += v`.
    pub fn add_synapse(&mut self, from: &str, to: &str, w: f64, v: f64) {
        self.synapses.push(SynapseSpec {
            from: from.into(),
            to: to.into(),
            w,
            v,
        });
    }
    /// Adds a modulatory link `from -> to` with mask weight `weight`.
    pub fn add_modulatory(&mut self, from: &str, to: &str, weight: f64) {
        self.modulatory.push(ModulatorySpec {
            from: from.into(),
            to: to.into(),
            weight,
        });
    }
    /// Adds a spiking synapse `from -> to` (largest conductance `g_max`,
    /// reversal `e`, decay `tau_s` in s, `delay` in steps, increment `g_max`).
    pub fn add_spiking_synapse(
        &mut self,
        from: &str,
        to: &str,
        g_max: f64,
        e: f64,
        tau_s: f64,
        delay: i64,
    ) {
        self.spiking_synapses.push(SpikingSynapseSpec {
            from: from.into(),
            to: to.into(),
            g_max,
            e,
            tau_s,
            delay,
            increment: None,
        });
    }
    /// Feeds the named input into neuron `to` with `gain`.
    pub fn add_input(&mut self, name: &str, to: &str, gain: f64) {
        self.inputs.push(InputSpec {
            name: name.into(),
            to: to.into(),
            gain,
        });
    }
    /// Mutable access to a neuron by name.
    pub fn neuron_mut(&mut self, name: &str) -> Option<&mut NeuronSpec> {
        self.neurons.iter_mut().find(|n| n.name == name)
    }
    /// The neuron names in file order.
    pub fn neuron_names(&self) -> Vec<&str> {
        self.neurons.iter().map(|n| n.name.as_str()).collect()
    }
    /// The distinct input names in order of first appearance: the columns
    /// an input CSV must have.
    pub fn input_names(&self) -> Vec<&str> {
        let mut names: Vec<&str> = Vec::new();
        for i in &self.inputs {
            if !names.contains(&i.name.as_str()) {
                names.push(&i.name);
            }
        }
        names
    }

    /// `Ok` without plasticity; else the refusal of gradient training
    /// naming the first rule (`train` calls it).
    pub fn refuse_plasticity(&self) -> Result<(), SpecError> {
        if let Some(r) = self.plasticity.first() {
            return Err(SpecError::NotDifferentiable {
                kind: "plasticity",
                number: 1,
                target: r.value_name(),
            });
        }
        if let Some(s) = self.short_term.first() {
            return Err(SpecError::NotDifferentiable {
                kind: "short_term",
                number: 1,
                target: format!("{} -> {}", s.from, s.to),
            });
        }
        Ok(())
    }

    /// True when the network has short-term or long-term plasticity.
    pub fn has_plasticity(&self) -> bool {
        !self.short_term.is_empty() || !self.plasticity.is_empty()
    }

    /// The time step of a run: `given` (the run's own, such as `--dt`)
    /// wins over the file's `dt`; a network with neither cannot run. The
    /// value itself is checked by [`crate::compile`].
    pub fn resolve_dt(&self, given: Option<f64>) -> Result<f64, SpecError> {
        given.or(self.dt).ok_or(SpecError::NoDt)
    }

    /// This network with the values `net` learned in `state` as its new
    /// start values (each rule's parameter, and its `trace`): a normal
    /// network file that starts where `state` left off. `net` must be
    /// compiled from this spec (the same rules).
    pub fn with_learned(
        &self,
        net: &crate::Network,
        state: &crate::State,
    ) -> Result<NetworkSpec, SpecError> {
        let (learned, traces) = (net.learned(state), net.traces(state));
        let same = learned.len() == self.plasticity.len()
            && learned
                .iter()
                .zip(&self.plasticity)
                .all(|((n, _), r)| *n == r.value_name());
        if !same {
            return Err(SpecError::OtherLearned {
                found: learned.len(),
                expected: self.plasticity.len(),
            });
        }
        let mut out = self.clone();
        for (r, ((_, theta), (_, e))) in learned.iter().zip(&traces).enumerate() {
            out.set_start_value(r, *theta);
            out.plasticity[r].trace = *e;
        }
        out.validate()?;
        Ok(out)
    }

    /// Sets rule `r`'s parameter (and its tied neurons') to `value`.
    fn set_start_value(&mut self, r: usize, value: f64) {
        let rule = self.plasticity[r].clone();
        let param = plasticity::PlasticParam::parse(&rule.param);
        if let (Some(f), Some(t)) = (&rule.from, &rule.to) {
            if let Some(s) = self
                .synapses
                .iter_mut()
                .find(|s| &s.from == f && &s.to == t)
            {
                match param {
                    Some(plasticity::PlasticParam::V) => s.v = value,
                    _ => s.w = value,
                }
            }
            return;
        }
        for name in rule.neuron.iter().chain(&rule.tied) {
            if let Some(n) = self.neuron_mut(name) {
                match param {
                    Some(plasticity::PlasticParam::K) => n.k = value,
                    Some(plasticity::PlasticParam::Tau) => n.tau = value,
                    _ => n.bias = value,
                }
            }
        }
    }

    /// Parses (and validates) the TOML network format.
    pub fn from_toml_str(text: &str) -> Result<Self, SpecError> {
        let meaningful = text
            .lines()
            .any(|l| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        if !meaningful {
            return Err(SpecError::EmptyFile);
        }
        let spec: NetworkSpec = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| line_of(text, s.start));
            let quoted = line
                .and_then(|l| text.lines().nth(l - 1))
                .map(|l| format!(" (at `{}`)", l.trim()))
                .unwrap_or_default();
            SpecError::Toml {
                message: format!("{}{quoted}", e.message().trim_end()),
                line,
            }
        })?;
        spec.validate()?;
        Ok(spec)
    }

    /// Writes the TOML network format; `from_toml_str` reads it back equal.
    ///
    /// A spec that breaks a rule of the format is refused (with the error
    /// [`NetworkSpec::validate`] gives), so every text written can be read.
    pub fn to_toml_string(&self) -> Result<String, SpecError> {
        self.validate()?;
        toml::to_string(self).map_err(|e| SpecError::Toml {
            message: format!("cannot write the network as TOML: {e}"),
            line: None,
        })
    }

    /// Reads a network file; errors name the file and, where possible, the line.
    pub fn load(path: &Path) -> Result<Self, FileError> {
        let text = std::fs::read_to_string(path).map_err(|source| FileError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text).map_err(|source| {
            let line = match &source {
                SpecError::Toml { line, .. } => *line,
                other => other
                    .item()
                    .and_then(|it| item_line(&text, it, other.field())),
            };
            FileError::Spec {
                path: path.to_path_buf(),
                line,
                source: Box::new(source),
            }
        })
    }
}

/// One-based line number of byte offset `at`.
fn line_of(text: &str, at: usize) -> usize {
    text[..at.min(text.len())].matches('\n').count() + 1
}

/// The line of `field` inside the `index`-th `[[kind]]` (or `[kind]`)
/// table, or of the table header when the field is not written there.
fn item_line(text: &str, item: &ItemRef, field: Option<&str>) -> Option<usize> {
    let array = format!("[[{}]]", item.kind);
    let table = format!("[{}]", item.kind);
    let mut seen = 0;
    let mut header = None;
    for (no, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.starts_with('[') {
            if header.is_some() {
                break;
            }
            let hit = if item.kind == "modulation" {
                l.starts_with(&table)
            } else if l.starts_with(&array) {
                seen += 1;
                seen == item.index + 1
            } else {
                false
            };
            if hit {
                header = Some(no + 1);
            }
        } else if let (Some(_), Some(f)) = (header, field) {
            let key = l.split('=').next().unwrap_or("").trim();
            if key == f {
                return Some(no + 1);
            }
        }
    }
    header
}
