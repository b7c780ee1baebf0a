//! `snsgrasp grip-test`: close the jaws on the box with a given squeeze per
//! jaw, lift it 0.1 m in 1 s, hold 2 s, and report whether it held.
//!
//! Thin glue over [`grasper::grip::run`]; validation lives in the library and
//! its errors are returned as [`grasper::GrasperError`] inside the
//! `anyhow::Error`, so `main` can downcast them to exit code 2.

use crate::stdio::outln;
use anyhow::Context;
use grasper::grip::{self, GripTest};
use grasper::SceneParams;

/// Arguments of `snsgrasp grip-test`.
#[derive(clap::Args, Debug)]
pub struct GripTestArgs {
    /// Box mass (kg, > 0).
    #[arg(long, allow_hyphen_values = true)]
    pub mass: f64,
    /// Squeeze per jaw (N, > 0 and <= 20).
    #[arg(long, allow_hyphen_values = true)]
    pub squeeze: f64,
    /// Object friction coefficient (>= 0); jaw-box friction = 1.0 x this. Default 0.5.
    #[arg(long, allow_hyphen_values = true)]
    pub friction: Option<f64>,
    /// Jaw pad pressure (psi, > 0).
    #[arg(long, default_value_t = 2.5, allow_hyphen_values = true)]
    pub pressure: f64,
    /// Print one JSON object {held, slip_mm, jaw_forces_n} instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs the grip test and prints the report.
pub fn run(args: &GripTestArgs) -> anyhow::Result<()> {
    let params = SceneParams::default();
    // The most the pads can squeeze at this pressure: full jaw travel past contact.
    let scene = SceneParams {
        pressure_psi: args.pressure,
        ..params.clone()
    };
    if scene.validate().is_ok() && args.squeeze.is_finite() {
        let reach = scene.jaw_travel_m - scene.contact_closure_m();
        let max = grasper::soft_jaw_force_n(args.pressure, reach).min(scene.jaw_max_force_n);
        if args.squeeze > max {
            anyhow::bail!(
                "--squeeze = {} N is more than the pads give at {} psi: at most {max:.2} N per jaw \
                 (full jaw travel, {:.1} mm past contact)",
                args.squeeze,
                args.pressure,
                1000.0 * reach
            );
        }
    }
    let test = GripTest {
        mass_kg: args.mass,
        squeeze_n: args.squeeze,
        friction: args.friction,
        pressure_psi: args.pressure,
    };
    // Returned bare (no context) so the GrasperError is the top of the chain.
    let report = grip::run(&params, &test)?;
    if args.json {
        let json = serde_json::json!({
            "held": report.held,
            "slip_mm": report.slip_mm,
            "jaw_forces_n": report.jaw_forces_n,
        });
        outln!(
            "{}",
            serde_json::to_string(&json).context("serializing the grip report")?
        );
    } else {
        let mu = params.jaw_friction * args.friction.unwrap_or(params.object_friction);
        outln!(
            "grip test: {} kg box, squeeze {} N per jaw, mu_eff {mu}, {} psi",
            args.mass,
            args.squeeze,
            args.pressure
        );
        outln!(
            "  result:     {}",
            if report.held { "held" } else { "slipped" }
        );
        outln!("  slip:       {:.2} mm", report.slip_mm);
        let [a, b, c] = report.jaw_forces_n;
        outln!("  jaw forces: {a:.3} N, {b:.3} N, {c:.3} N (settled, before the lift)");
    }
    Ok(())
}
