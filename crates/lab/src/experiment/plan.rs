//! The canonical trial list of an experiment: every (controller, sweep point,
//! repetition, group, object) in that nesting order, with the box mass and
//! the noise seed each trial gets. Pure function of the configuration.
//!
//! Masses come from a ChaCha8 stream keyed by (seed, repetition, group), so
//! every controller and sweep point sees the same boxes; the noise seed of a
//! trial is the first word of a stream keyed by (seed, repetition, group,
//! object). Uniform draws use the top 53 bits of a word, so they do not
//! depend on `rand`'s sampling code.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::config::{ExperimentConfig, GROUPS};
use crate::trial::{TrialSpec, TRIAL_S};
use crate::LabError;

/// One planned trial. `repetition` and `object` are 1-based, `group` is
/// 0..[`GROUPS`] (heavy fraction `group / 10`).
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedTrial {
    /// Position in the canonical order of the whole experiment.
    pub index: usize,
    /// Index into `ExperimentConfig::controllers`.
    pub controller: usize,
    /// Index into `ExperimentConfig::sweep_points()`.
    pub point: usize,
    pub repetition: u32,
    pub group: u32,
    pub object: u32,
    pub mass_kg: f64,
    /// Seed of the trial's sensor noise.
    pub seed: u64,
}

fn stream(seed: u64, repetition: u32, group: u32, tag: u64) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&u64::from(repetition).to_le_bytes());
    key[16..24].copy_from_slice(&u64::from(group).to_le_bytes());
    key[24..].copy_from_slice(&tag.to_le_bytes());
    ChaCha8Rng::from_seed(key)
}

/// A uniform draw in [lo, hi) from the top 53 bits of one word.
fn uniform(rng: &mut ChaCha8Rng, [lo, hi]: [f64; 2]) -> f64 {
    let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    lo + (hi - lo) * u
}

/// Heavy boxes in a group of `objects`: round(objects * P_h).
pub fn heavy_count(objects: u32, group: u32) -> u32 {
    (f64::from(objects) * f64::from(group) / f64::from(GROUPS - 1)).round() as u32
}

/// The box masses of one (repetition, group): the heavy ones first (kg).
pub fn masses(cfg: &ExperimentConfig, repetition: u32, group: u32) -> Vec<f64> {
    let mut rng = stream(cfg.seed, repetition, group, u64::MAX);
    let heavy = heavy_count(cfg.objects, group);
    (0..cfg.objects)
        .map(|o| {
            let range = if o < heavy {
                cfg.heavy_kg
            } else {
                cfg.light_kg
            };
            uniform(&mut rng, range)
        })
        .collect()
}

/// Every trial of the experiment (all shards) in canonical order.
pub fn plan(cfg: &ExperimentConfig) -> Vec<PlannedTrial> {
    let points = cfg.sweep_points().len();
    let draws: Vec<Vec<Vec<f64>>> = (1..=cfg.reps)
        .map(|r| (0..GROUPS).map(|g| masses(cfg, r, g)).collect())
        .collect();
    let mut out = Vec::with_capacity(cfg.total_trials());
    for controller in 0..cfg.controllers.len() {
        for point in 0..points {
            for repetition in 1..=cfg.reps {
                for group in 0..GROUPS {
                    for object in 1..=cfg.objects {
                        let seed =
                            stream(cfg.seed, repetition, group, u64::from(object)).next_u64();
                        out.push(PlannedTrial {
                            index: out.len(),
                            controller,
                            point,
                            repetition,
                            group,
                            object,
                            mass_kg: draws[repetition as usize - 1][group as usize]
                                [object as usize - 1],
                            seed,
                        });
                    }
                }
            }
        }
    }
    out
}

/// The trial spec of a planned trial: its controller, the parameters and the
/// scene with its sweep point applied, its box and noise seed; stops at success.
pub fn trial_spec(
    cfg: &ExperimentConfig,
    points: &[Vec<f64>],
    t: &PlannedTrial,
) -> Result<TrialSpec, LabError> {
    let point = points.get(t.point).ok_or_else(|| LabError::Config {
        field: "sweep point".into(),
        value: t.point.to_string(),
        rule: format!("must be below the number of points ({})", points.len()),
    })?;
    let params = cfg.params_at(point)?;
    let variant = *cfg
        .controllers
        .get(t.controller)
        .ok_or_else(|| LabError::Config {
            field: "controller".into(),
            value: t.controller.to_string(),
            rule: format!(
                "must be below the number of controllers ({})",
                cfg.controllers.len()
            ),
        })?;
    Ok(TrialSpec {
        variant,
        params,
        scene: cfg.scene_at(point)?,
        mass_kg: t.mass_kg,
        seed: t.seed,
        noise_m: cfg.noise_m,
        max_time_s: TRIAL_S,
        after_success_s: 0.0,
        network: cfg.network_of(cfg.controllers[t.controller]),
    })
}
