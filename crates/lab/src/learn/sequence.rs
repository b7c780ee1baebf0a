//! The object sequence of a `learn` run: `SPEC` parsed into blocks, and the
//! box mass and noise seed of every trial (`docs/learning.md#the-sequence`).
//!
//! A SPEC is blocks joined by `+`; a block is `mix:P_H` (each box heavy with
//! probability P_H, its mass uniform in the heavy or the light range of the
//! experiment's protocol), `light` (`mix:0`), `heavy` (`mix:1`) or
//! `list:M1,M2,...` (masses in kg, in order), each optionally followed by
//! `*COUNT`. A `list` block with a count repeats its list COUNT times. One
//! `mix` block may go without a count: it takes the trials the others leave
//! of `--trials`. Draws come from a ChaCha8 stream keyed by (seed, trial),
//! top 53 bits per uniform, like the experiment's plan.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::LabError;

/// Most trials of one sequence.
pub const MAX_TRIALS: usize = 100_000;

/// One block of a sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Block {
    /// Heavy with probability `p_heavy`; `count` trials, `None` = the rest.
    Mix { p_heavy: f64, count: Option<usize> },
    /// These masses (kg), the whole list `repeat` times.
    List { masses_kg: Vec<f64>, repeat: usize },
}

/// A parsed SPEC.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sequence {
    pub spec: String,
    pub blocks: Vec<Block>,
}

/// One planned trial of a sequence: 1-based number, box mass, noise seed,
/// and whether its box was drawn heavy (`None` for a `list` mass).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SequenceTrial {
    pub trial: usize,
    pub mass_kg: f64,
    pub seed: u64,
    pub heavy: Option<bool>,
}

fn bad(value: &str, rule: impl Into<String>) -> LabError {
    LabError::Config {
        field: "--sequence".into(),
        value: value.into(),
        rule: rule.into(),
    }
}

/// A count `*N` (1..=[`MAX_TRIALS`]) of block `block`.
fn parse_count(block: &str, text: &str) -> Result<usize, LabError> {
    match text.trim().parse::<usize>() {
        Ok(n) if (1..=MAX_TRIALS).contains(&n) => Ok(n),
        _ => Err(bad(
            block,
            format!("the count after * must be a whole number in 1..={MAX_TRIALS}, not {text:?}"),
        )),
    }
}

/// One block `text` (already split off at `+`).
fn parse_block(text: &str) -> Result<Block, LabError> {
    let t = text.trim();
    let (body, count) = match t.split_once('*') {
        Some((b, c)) => (b.trim(), Some(parse_count(t, c)?)),
        None => (t, None),
    };
    let number = |s: &str, what: &str| -> Result<f64, LabError> {
        s.trim()
            .parse::<f64>()
            .map_err(|_| bad(t, format!("{what} {:?} is not a number", s.trim())))
    };
    match body.split_once(':') {
        _ if body == "light" => Ok(Block::Mix {
            p_heavy: 0.0,
            count,
        }),
        _ if body == "heavy" => Ok(Block::Mix {
            p_heavy: 1.0,
            count,
        }),
        Some(("mix", p)) => {
            let p_heavy = number(p, "P_H")?;
            if !(0.0..=1.0).contains(&p_heavy) {
                return Err(bad(t, format!("P_H = {p_heavy} must be in [0, 1]")));
            }
            Ok(Block::Mix { p_heavy, count })
        }
        Some(("list", items)) => {
            let masses_kg = items
                .split(',')
                .map(|m| number(m, "mass"))
                .collect::<Result<Vec<f64>, LabError>>()?;
            if let Some(m) = masses_kg.iter().find(|m| !(m.is_finite() && **m > 0.0)) {
                return Err(bad(t, format!("mass {m} kg must be > 0")));
            }
            Ok(Block::List {
                masses_kg,
                repeat: count.unwrap_or(1),
            })
        }
        _ => Err(bad(
            t,
            "a block is mix:P_H, light, heavy or list:M1,M2,... (kg), optionally *COUNT",
        )),
    }
}

impl Sequence {
    /// Parses SPEC; refuses an empty one and names a bad block.
    pub fn parse(spec: &str) -> Result<Sequence, LabError> {
        if spec.trim().is_empty() {
            return Err(bad(
                spec,
                "is empty: give blocks such as mix:0.5 or light*100+heavy*100",
            ));
        }
        let blocks = spec
            .split('+')
            .map(parse_block)
            .collect::<Result<Vec<Block>, LabError>>()?;
        let open = blocks
            .iter()
            .filter(|b| matches!(b, Block::Mix { count: None, .. }))
            .count();
        if open > 1 {
            return Err(bad(spec, "at most one block may go without a *COUNT"));
        }
        Ok(Sequence {
            spec: spec.to_string(),
            blocks,
        })
    }

    /// The trials of the blocks with a count (all but a count-less `mix`).
    fn counted(&self) -> usize {
        self.blocks
            .iter()
            .map(|b| match b {
                Block::Mix { count, .. } => count.unwrap_or(0),
                Block::List { masses_kg, repeat } => masses_kg.len() * repeat,
            })
            .sum()
    }

    /// The number of trials, given `--trials` (`trials`): the sum of the
    /// blocks, which `trials` must equal if given; with a count-less block,
    /// `trials` is required and must leave it at least one trial.
    pub fn resolve_trials(&self, trials: Option<usize>) -> Result<usize, LabError> {
        let counted = self.counted();
        let open = self.blocks.len() > self.blocks_with_count();
        let n = match (open, trials) {
            (false, None) => counted,
            (false, Some(n)) if n == counted => n,
            (false, Some(n)) => {
                return Err(LabError::Config {
                    field: "--trials".into(),
                    value: n.to_string(),
                    rule: format!("the sequence {:?} has {counted} trials", self.spec),
                })
            }
            (true, None) => {
                return Err(bad(
                    &self.spec,
                    "has a block without *COUNT: give --trials N for it",
                ))
            }
            (true, Some(n)) if n > counted => n,
            (true, Some(n)) => {
                return Err(LabError::Config {
                    field: "--trials".into(),
                    value: n.to_string(),
                    rule: format!(
                        "the counted blocks of {:?} already have {counted} trials; the block without a count needs at least one more",
                        self.spec
                    ),
                })
            }
        };
        if n == 0 || n > MAX_TRIALS {
            return Err(LabError::Config {
                field: "--trials".into(),
                value: n.to_string(),
                rule: format!("must be in 1..={MAX_TRIALS}"),
            });
        }
        Ok(n)
    }

    fn blocks_with_count(&self) -> usize {
        self.blocks
            .iter()
            .filter(|b| !matches!(b, Block::Mix { count: None, .. }))
            .count()
    }

    /// Every trial of the sequence (`trials` from [`Sequence::resolve_trials`]),
    /// masses drawn from `light_kg` / `heavy_kg` with `seed`.
    pub fn plan(
        &self,
        trials: usize,
        seed: u64,
        light_kg: [f64; 2],
        heavy_kg: [f64; 2],
    ) -> Vec<SequenceTrial> {
        let rest = trials.saturating_sub(self.counted());
        let mut out = Vec::with_capacity(trials);
        for b in &self.blocks {
            match b {
                Block::Mix { p_heavy, count } => {
                    for _ in 0..count.unwrap_or(rest) {
                        let mut rng = stream(seed, out.len());
                        let heavy = unit(&mut rng) < *p_heavy;
                        let range = if heavy { heavy_kg } else { light_kg };
                        let mass_kg = range[0] + (range[1] - range[0]) * unit(&mut rng);
                        let seed = rng.next_u64();
                        let trial = out.len() + 1;
                        out.push(SequenceTrial {
                            trial,
                            mass_kg,
                            seed,
                            heavy: Some(heavy),
                        });
                    }
                }
                Block::List { masses_kg, repeat } => {
                    for &mass_kg in masses_kg.iter().cycle().take(masses_kg.len() * repeat) {
                        let mut rng = stream(seed, out.len());
                        let _ = (unit(&mut rng), unit(&mut rng));
                        let seed = rng.next_u64();
                        let trial = out.len() + 1;
                        out.push(SequenceTrial {
                            trial,
                            mass_kg,
                            seed,
                            heavy: None,
                        });
                    }
                }
            }
        }
        out
    }
}

/// The stream of trial `index` (0-based) of a sequence with `seed`.
fn stream(seed: u64, index: usize) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&(index as u64).to_le_bytes());
    key[16..24].copy_from_slice(b"learnseq");
    ChaCha8Rng::from_seed(key)
}

/// A uniform draw in [0, 1) from the top 53 bits of one word.
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}
