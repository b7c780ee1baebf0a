//! The one table of every parameter a user can set: the controller's
//! (`--set NAME=VALUE`, a `[params]` table) and the scene's
//! (`--scene-set NAME=VALUE`, a `[scene]` table), with default, unit, valid
//! range, the controllers each acts on, and one line of meaning.
//!
//! `snsgrasp params` prints it, and the parameter table of
//! `docs/parameters.md` is generated from it ([`readme_section`]; a test
//! keeps the two equal).

use grasper::{SceneParams, SCENE_PARAMS};
use pnp::{ControllerParams, Variant, PARAM_NAMES};

use crate::LabError;

/// Which controllers a controller parameter changes. Scene parameters act on all.
pub fn acts_on(name: &str) -> &'static [Variant] {
    match name {
        "k" => &[Variant::Modulated, Variant::Stiffness, Variant::Touch],
        "tau_m" | "delay" | "beta" => &[
            Variant::Modulated,
            Variant::Plastic,
            Variant::Stiffness,
            Variant::Touch,
        ],
        "k_start" | "k_max" | "eta_k" | "eta_tau" => &[Variant::Plastic],
        "pad_soft_psi" | "pad_stiff_psi" | "tau_stiffen" => &[Variant::Stiffness],
        "tau_grasp" | "open_gain" => &[
            Variant::Velocity,
            Variant::Modulated,
            Variant::Plastic,
            Variant::Stiffness,
            Variant::Touch,
        ],
        _ => &Variant::EVERY,
    }
}

/// Whether controller parameter `name` changes the network of `variant`.
pub fn acts(name: &str, variant: Variant) -> bool {
    acts_on(name).contains(&variant)
}

/// Unit and one line of meaning of a controller parameter.
fn controller_doc(name: &str) -> (&'static str, &'static str) {
    match name {
        "k" => ("", "modulation strength of the force neurons, y = clip(h) / (1 + k a) (Table 1: 4)"),
        "tau_m" => ("s", "time constant of the modulation activity a"),
        "delay" => ("s", "delay from the lift neuron to the modulation of the force neurons"),
        "beta" => ("", "decay ratio of the modulation activity (small: a is held between lifts)"),
        "tau_grasp" => ("s", "integrator time constant: the jaws close at 0.1 / tau_grasp m/s"),
        "k_sns" => ("", "sensory gain: the per-jaw force threshold is force_threshold_n / k_sns"),
        "force_threshold_n" => (
            "N",
            "grasp ends when every jaw's sensed force passes force_threshold_n / k_sns \
             (1.2 N at the defaults; the jaws settle near 3 N each, the force path's lag adds about 1.8 N)",
        ),
        "contact_threshold_n" => ("N", "summed jaw force above which the box counts as in contact (s7)"),
        "f_max_n" => ("N", "full scale of the force sensory neurons, h = F / f_max_n"),
        "far_m" => ("m", "L1 distance beyond which object or target is far (s0, s2)"),
        "near_m" => ("m", "L1 distance within which object or target is reached (s1, s3)"),
        "steep_per_m" => ("1/m", "steepness of the distance thresholds"),
        "steep_per_n" => ("1/N", "steepness of the force thresholds"),
        "tau_perceptor" => ("s", "time constant of the position sensory layers"),
        "tau_command" => ("s", "time constant of the eight phase neurons"),
        "tau_layer" => ("s", "time constant of the interneuron and motor layers"),
        "tau_force" => ("s", "time constant of the force path (force neurons, grip and contact thresholds)"),
        "open_gain" => ("", "conductance of the synapses that reset the integrator pair on open"),
        "lift_m" => ("m", "height of the lift above the grasp height"),
        "k_start" => ("", "the plastic controller's k before learning (0: the velocity controller's)"),
        "k_max" => ("", "upper bound of the plastic controller's learned k"),
        "eta_k" => ("", "learning rate of k: raised by a failed lift (docs/controller.md)"),
        "eta_tau" => ("", "learning rate of tau_grasp: raised by a placed box, lowered by a failed lift"),
        "pad_soft_psi" => ("psi", "the stiffness controller's pad pressure before a failed lift (soft pads, light grip)"),
        "pad_stiff_psi" => ("psi", "the stiffness controller's pad pressure once a lift has failed"),
        "tau_stiffen" => ("s", "time constant of the stiffness controller's memory of failed lifts"),
        _ => ("", ""),
    }
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamRow {
    /// `controller` (`--set`, `[params]`) or `scene` (`--scene-set`, `[scene]`).
    pub kind: &'static str,
    pub name: &'static str,
    pub default: f64,
    pub unit: &'static str,
    pub range: String,
    pub acts_on: Vec<Variant>,
    pub meaning: &'static str,
}

/// Every parameter, controller parameters first, each with its actual default.
pub fn table() -> Vec<ParamRow> {
    let c = ControllerParams::default();
    let s = SceneParams::default();
    let mut rows: Vec<ParamRow> = PARAM_NAMES
        .iter()
        .map(|&(name, rule)| {
            let (unit, meaning) = controller_doc(name);
            ParamRow {
                kind: "controller",
                name,
                default: c.get(name).unwrap_or(f64::NAN),
                unit,
                range: rule.to_string(),
                acts_on: acts_on(name).to_vec(),
                meaning,
            }
        })
        .collect();
    rows.extend(SCENE_PARAMS.iter().map(|i| ParamRow {
        kind: "scene",
        name: i.name,
        default: s.get_named(i.name).unwrap_or(f64::NAN),
        unit: i.unit,
        range: i.range.to_string(),
        acts_on: Variant::EVERY.to_vec(),
        meaning: i.meaning,
    }));
    rows
}

/// The table as Markdown, restricted to the parameters acting on `only`.
pub fn markdown(only: Option<Variant>) -> String {
    let mut s = String::from(
        "| parameter | set with | default | unit | range | acts on | meaning |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for r in table() {
        if only.is_some_and(|v| !r.acts_on.contains(&v)) {
            continue;
        }
        let acts = if r.acts_on.len() == Variant::EVERY.len() {
            "all".to_string()
        } else {
            controller_names(&r.acts_on)
        };
        let with = if r.kind == "scene" {
            "`--scene-set`, `[scene]`, Python `scene=`"
        } else {
            "`--set`, `[params]`"
        };
        s.push_str(&format!(
            "| `{}` | {with} | {} | {} | {} | {acts} | {} |\n",
            r.name,
            r.default,
            if r.unit.is_empty() { "—" } else { r.unit },
            r.range,
            r.meaning
        ));
    }
    s
}

/// Start marker of the generated table in `docs/parameters.md`.
pub const README_BEGIN: &str = "<!-- PARAMETERS: generated by `snsgrasp params`; do not edit -->";
/// End marker of the generated table in `docs/parameters.md`.
pub const README_END: &str = "<!-- end of PARAMETERS -->";

/// The generated part of `docs/parameters.md`: the parameter table between
/// [`README_BEGIN`] and [`README_END`], markers included.
pub fn readme_section() -> String {
    format!("{README_BEGIN}\n{}{README_END}\n", markdown(None))
}

/// The controllers' names, comma-separated.
pub(crate) fn controller_names(controllers: &[Variant]) -> String {
    controllers
        .iter()
        .map(|v| v.name())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Refuses a controller parameter that changes none of `controllers`, naming
/// the ones it acts on; returns the notes for parameters that act on only
/// some of them (to be reported).
pub fn check_acting(names: &[&str], controllers: &[Variant]) -> Result<Vec<String>, LabError> {
    let mut notes = Vec::new();
    for &name in names {
        let on = acts_on(name);
        let used: Vec<&str> = controllers
            .iter()
            .filter(|v| on.contains(v))
            .map(|v| v.name())
            .collect();
        if used.is_empty() {
            let (chosen, list) = (controller_names(controllers), controller_names(on));
            let s = if controllers.len() == 1 { "" } else { "s" };
            return Err(LabError::Usage(format!(
                "parameter {name} does not act on the {chosen} controller{s} (it acts on {list}); it would be ignored"
            )));
        }
        if used.len() < controllers.len() {
            notes.push(format!(
                "{name} acts on {} only; the other controllers run without it",
                used.join(", ")
            ));
        }
    }
    Ok(notes)
}

/// Sets scene parameter `name` to `value`; the error names the parameter,
/// the value, its limit and the rule, or lists the known names.
pub fn set_scene(scene: &mut SceneParams, name: &str, value: f64) -> Result<(), LabError> {
    match scene.set_named(name, value) {
        Some(r) => r.map_err(LabError::Grasper),
        // Not a settable name: the error lists the known ones.
        None => check_name(name, true, "scene parameter"),
    }
}

/// Refuses a name that is not a parameter of its table, before its value is
/// read: `scene` for the scene's (`--scene-set`, `[scene]`), else the
/// controller's; `place` is where it was given (`--scene-set`, `[scene]`).
pub fn check_name(name: &str, scene: bool, place: &str) -> Result<(), LabError> {
    let (known, kind): (Vec<&str>, &str) = if scene {
        (SCENE_PARAMS.iter().map(|i| i.name).collect(), "scene")
    } else {
        (PARAM_NAMES.iter().map(|p| p.0).collect(), "controller")
    };
    if known.contains(&name) {
        return Ok(());
    }
    let hint = if !scene && SceneParams::is_named(name) {
        " (it is a scene parameter: use --scene-set or [scene])".to_string()
    } else if scene && known_controller(name) {
        " (it is a controller parameter: use --set or [params])".to_string()
    } else {
        String::new()
    };
    Err(LabError::Usage(format!(
        "{place} {name}: unknown parameter{hint}; the {kind} parameters are {} (see `snsgrasp params`)",
        known.join(", ")
    )))
}

fn known_controller(name: &str) -> bool {
    PARAM_NAMES.iter().any(|p| p.0 == name)
}

/// The scene parameters of `scene` that differ from the defaults, as `NAME=VALUE`.
pub fn scene_differences(scene: &SceneParams) -> Vec<String> {
    let d = SceneParams::default();
    SCENE_PARAMS
        .iter()
        .filter_map(|i| {
            let (a, b) = (scene.get_named(i.name)?, d.get_named(i.name)?);
            (a != b).then(|| format!("{}={a}", i.name))
        })
        .collect()
}

/// The controller parameters of `params` that differ from the defaults and act
/// on `variant`, as `NAME=VALUE`.
pub fn controller_differences(params: &ControllerParams, variant: Variant) -> Vec<String> {
    let d = ControllerParams::default();
    PARAM_NAMES
        .iter()
        .filter(|(n, _)| acts(n, variant))
        .filter_map(|&(n, _)| {
            let (a, b) = (params.get(n)?, d.get(n)?);
            (a != b).then(|| format!("{n}={a}"))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_lists_every_parameter_with_its_actual_default() {
        let rows = table();
        let c = ControllerParams::default();
        for &(name, _) in PARAM_NAMES {
            let r = rows.iter().find(|r| r.name == name).expect("listed");
            assert_eq!(Some(r.default), c.get(name), "{name}");
            assert!(!r.meaning.is_empty() && !r.range.is_empty(), "{name}");
        }
        let s = SceneParams::default();
        assert_eq!(
            rows.iter()
                .find(|r| r.name == "object_friction")
                .map(|r| r.default),
            Some(s.object_friction)
        );
        assert_eq!(rows.len(), PARAM_NAMES.len() + SCENE_PARAMS.len());
        // The Markdown names the default as printed.
        assert!(markdown(None).contains("| `tau_grasp` | `--set`, `[params]` | 3.3 | s |"));
        // Filtered to position control: no modulation parameters.
        let pos = markdown(Some(Variant::Position));
        assert!(!pos.contains("`k`") && !pos.contains("`tau_grasp`"));
        assert!(pos.contains("`force_threshold_n`") && pos.contains("`pressure_psi`"));
    }

    #[test]
    fn acts_on_matches_the_network_each_parameter_changes() {
        // A parameter acts on a variant iff changing it changes the network.
        for &(name, _) in PARAM_NAMES {
            for v in Variant::EVERY {
                let base = pnp::build(v, &ControllerParams::default());
                let mut p = ControllerParams::default();
                let x = p.get(name).unwrap_or(1.0);
                p.set(name, if name == "beta" { 0.5 } else { x * 1.5 + 0.01 })
                    .unwrap();
                let mut spec = pnp::build(v, &p);
                // Without a modulated neuron (or a learned k) the
                // [modulation] defaults are inert.
                if spec.neurons.iter().all(|n| n.k == 0.0) && spec.plasticity.is_empty() {
                    spec.modulation = base.modulation;
                }
                let changed = spec != base;
                assert_eq!(changed, acts(name, v), "{name} on {v}");
            }
        }
    }

    #[test]
    fn a_parameter_acting_on_none_of_the_controllers_is_refused() {
        let e = check_acting(&["k"], &[Variant::Velocity]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter k does not act on the velocity controller (it acts on modulated, stiffness, touch); it would be ignored"
        );
        let e = check_acting(&["k"], &[Variant::Position, Variant::Velocity]).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("parameter k does not act on the position, velocity controllers"),
            "{e}"
        );
        let notes = check_acting(&["k", "k_sns"], &Variant::ALL).unwrap();
        assert_eq!(notes.len(), 1);
        assert!(notes[0].starts_with("k acts on modulated only"));
    }
}
