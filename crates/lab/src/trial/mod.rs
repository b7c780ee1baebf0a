//! One closed-loop pick-and-place trial: what defines it ([`TrialSpec`]),
//! running and scoring it ([`run`]), what it yields ([`TrialSummary`],
//! [`Recording`]) and its folder of files ([`write_trial`]).

mod figures;
mod files;
mod record;
mod run;
mod snapshots;
mod spec;

pub use figures::{
    attempts_figure, outcome_phrase, phase_bands, phase_legend, phase_runs, trial_figure,
};
pub use files::{write_trial, write_trial_recorded, TrialManifest, TRIAL_FILES};
pub use pnp::score::{
    LIFTED_M, MIN_ATTEMPT_S, MIN_PHASE_S, RELEASED_FORCE_N, RESTING_TOLERANCE_M, SETTLE_S,
    SUCCESS_RADIUS_M,
};
pub use pnp::Outcome;
pub use record::{AttemptStats, Pose, Recording, TraceRow, TrialSummary, FORCE_MEDIAN_STEPS};
pub use run::{run, run_controller, run_in};
pub use spec::{TrialSpec, MAX_TRIAL_S, TRIAL_S};
