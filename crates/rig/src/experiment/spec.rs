//! What a rig experiment is: its conditions, its rig, its plan (the
//! blocked-random order) and the row each finished trial leaves in
//! `trials.csv`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::address::Address;
use crate::error::RigError;
use crate::rig_scene::RigScene;
use crate::runner::HostParams;

/// Trial time limit of the experiment (s of rig time; `rig run` keeps
/// [`HostParams`]' 60 s). With the authors' stepping (the network advances
/// 1/240 s per 60 ms tick) one grasp attempt takes about 30 s, so 240 s
/// leaves room for the repeated attempts the modulation acts on.
pub const EXPERIMENT_MAX_TIME_S: f64 = 240.0;

/// The event a virtual rig sends when its physics finds the jaws stuck on
/// the object's top (detail: `seed SEED at T s`, the trial's seed and the
/// scene time); the experiment counts it as the trial's cause of failure.
pub const STUCK_EVENT: &str = "stuck_on_top";
/// The event a virtual rig sends when the grasper, after [`STUCK_EVENT`],
/// got off the top and gripped the object again (`pnp::stuck` clears its
/// detection; same detail): the trial's failure, if any, is not that one.
pub const UNSTUCK_EVENT: &str = "stuck_on_top_cleared";

/// One condition: a controller (the modulated one, or the touch
/// controller) and a value of the modulation gain k.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Condition {
    /// As given, e.g. `k=29` or `touch`.
    pub label: String,
    pub k: f64,
    /// The controller: `modulated` for `k=VALUE`, `touch` for `touch` /
    /// `touch:k=VALUE`.
    pub variant: pnp::Variant,
}

/// Parses `k=29,k=0,touch`: at least one condition, each `k=VALUE` (the
/// modulated controller) or `touch` / `touch:k=VALUE` (the touch controller,
/// docs/controller.md; k of the paper's hardware row, 29, unless given),
/// VALUE >= 0, no repeats.
pub fn parse_conditions(s: &str) -> Result<Vec<Condition>, RigError> {
    let bad = |item: &str, rule: &str| RigError::param("--conditions", item, rule);
    let mut out: Vec<Condition> = Vec::new();
    for item in s.split(',') {
        let item = item.trim();
        let (variant, rest) = match item.split_once(':') {
            Some(("touch", rest)) => (pnp::Variant::Touch, Some(rest)),
            None if item == "touch" => (pnp::Variant::Touch, None),
            None => (pnp::Variant::Modulated, Some(item)),
            Some(_) => {
                return Err(bad(
                    item,
                    "each condition is k=VALUE, touch or touch:k=VALUE, e.g. k=29,touch",
                ))
            }
        };
        let k = match rest {
            None => crate::runner::hardware_controller_params().k,
            Some(rest) => parse_k(rest).map_err(|rule| bad(item, rule))?,
        };
        if out
            .iter()
            .any(|c| c.k.to_bits() == k.to_bits() && c.variant == variant)
        {
            return Err(bad(item, "a condition is given twice"));
        }
        out.push(Condition {
            label: item.to_string(),
            k,
            variant,
        });
    }
    Ok(out)
}

/// `k=VALUE`'s value (>= 0), or the rule it breaks.
fn parse_k(item: &str) -> Result<f64, &'static str> {
    let (name, value) = item
        .split_once('=')
        .ok_or("each condition is k=VALUE, touch or touch:k=VALUE, e.g. k=29,touch")?;
    if name.trim() != "k" {
        return Err("only the modulation gain k can be varied (k=VALUE)");
    }
    let k: f64 = value
        .trim()
        .parse()
        .map_err(|_| "the value of k is not a number")?;
    if !(k.is_finite() && k >= 0.0) {
        return Err("k must be a finite number >= 0");
    }
    Ok(k)
}

/// Where the trials run.
#[derive(Debug, Clone, PartialEq)]
pub enum RigTarget {
    /// An in-process virtual rig (scored from the object pose).
    Virtual,
    /// A rig at an address (scored by the operator unless it reports the object pose).
    At(Address),
}

impl RigTarget {
    /// How files name it: `virtual`, or the address.
    pub fn label(&self) -> String {
        match self {
            RigTarget::Virtual => "virtual".into(),
            RigTarget::At(a) => format!("{a:?}"),
        }
    }

    /// Parses `virtual`, `udp:HOST:PORT` or `serial:PATH[@BAUD]`;
    /// `virtual` only in a build with the `virtual` feature.
    pub fn parse(s: &str) -> Result<RigTarget, RigError> {
        if s == "virtual" {
            if cfg!(feature = "virtual") {
                Ok(RigTarget::Virtual)
            } else {
                Err(RigError::no_virtual_rig())
            }
        } else {
            Address::parse(s).map(RigTarget::At).map_err(|e| match e {
                RigError::Address { value, rule } if value.starts_with("legacy:") => {
                    RigError::Address { value, rule }
                }
                RigError::Address { value, .. } => RigError::Address {
                    value,
                    rule: "expected virtual, udp:HOST:PORT, serial:PATH[@BAUD] or legacy:gantry=serial:PATH,grasper=serial:PATH".into(),
                },
                e => e,
            })
        }
    }
}

/// The whole experiment.
#[derive(Debug, Clone)]
pub struct ExperimentSpec {
    pub rig: RigTarget,
    pub conditions: Vec<Condition>,
    /// Trials per condition.
    pub trials: u32,
    pub mass_g: f64,
    pub seed: u64,
    pub scene: RigScene,
    /// Settable scene values changed from the base's (`--scene-config`,
    /// `--scene-set`): the virtual rig's scene and the host's grasp points.
    pub scene_set: std::collections::BTreeMap<String, f64>,
    pub host: HostParams,
    /// The controller's parameters except k (the paper's hardware row by default).
    pub params: pnp::ControllerParams,
}

impl ExperimentSpec {
    /// Refuses an experiment that cannot run, naming the item and value.
    pub fn validate(&self) -> Result<(), RigError> {
        if self.rig == RigTarget::Virtual && !cfg!(feature = "virtual") {
            return Err(RigError::no_virtual_rig());
        }
        if self.conditions.is_empty() {
            return Err(RigError::param(
                "--conditions",
                "",
                "give at least one condition",
            ));
        }
        if !(1..=1000).contains(&self.trials) {
            return Err(RigError::param(
                "--trials",
                self.trials,
                "must be in 1..=1000",
            ));
        }
        if !(self.mass_g.is_finite() && self.mass_g > 0.0) {
            return Err(RigError::param("--mass-g", self.mass_g, "must be > 0 g"));
        }
        self.host.validate()?;
        self.params.validate()?;
        self.scene.with_set(&self.scene_set, self.mass_g)?;
        Ok(())
    }

    /// The blocked-random order: per block, every condition once, shuffled
    /// by a generator seeded with `seed`. Entries are condition indices.
    pub fn order(&self) -> Vec<usize> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut order = Vec::new();
        for _ in 0..self.trials {
            let mut block: Vec<usize> = (0..self.conditions.len()).collect();
            for i in (1..block.len()).rev() {
                let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                block.swap(i, j);
            }
            order.extend(block);
        }
        order
    }
}

/// One row of `trials.csv`, the journal of finished trials: a row is
/// appended as soon as its trial's folder is written, so `trials/` and
/// `trials.csv` never disagree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialRow {
    /// Position in the run (1-based).
    pub order: usize,
    pub block: usize,
    pub condition: String,
    pub k: f64,
    pub seed: u64,
    /// `true`/`false`, empty where unknown.
    pub success: Option<bool>,
    /// Who scored it: `pose` (the rig's object pose) or `operator`.
    pub scored_by: String,
    /// A failed trial whose jaws were stuck on the object's top during a
    /// re-attempt (the paper's Fig. 7 failure), as a virtual rig's physics
    /// reports it (`EVENT stuck_on_top`); always 0 on a rig that cannot tell.
    pub stuck_on_top: u8,
    pub attempts: u32,
    pub ticks: u64,
    pub rate_hz: f64,
    pub deadline_misses: u64,
    pub frames_dropped: u64,
    pub frames_corrupt: u64,
    pub time_to_success_s: Option<f64>,
    pub aborted: Option<String>,
    pub folder: String,
}
