//! The controller network as a TOML file a reader can follow: the file
//! `export-network` writes, with a comment before each layer and neuron
//! group, and before each run of synapses, modulatory links and inputs onto
//! one group.

/// The layer and group of a controller neuron, from its name.
pub fn group(name: &str) -> &'static str {
    let p = |s: &str| name.starts_with(s);
    if p("d_") {
        "sensory layer 1: rectified signed distances gripper-object (go, og) and gripper-target (gt, tg) per axis"
    } else if p("s0_") || p("s1_") || p("s2_") || p("s3_") {
        "sensory layer 2: object and target distance thresholds (far, reached)"
    } else if p("force_") {
        "force sensory neurons: h = F / f_max_n (divided by 1 + k a when modulated)"
    } else if p("s4_") || p("s5_") || p("s6_") {
        "sensory layer 2: per-jaw grip thresholds (force_threshold_n / k_sns)"
    } else if p("s7_") {
        "sensory layer 2: contact threshold on the summed force"
    } else if p("n") && name.as_bytes().get(1).is_some_and(u8::is_ascii_digit) {
        "command layer: the eight phase neurons N0-N7"
    } else if p("i") && name.as_bytes().get(1).is_some_and(u8::is_ascii_digit) {
        "interneuron layer 1: phase gating"
    } else if p("c_") {
        "interneuron layer 2: signed object and target coordinates"
    } else if p("jaw_int") {
        "interneuron layer 2: the integrator pair (jaw velocity control)"
    } else if p("motor_") {
        "motor layer: gantry x, y, z set-points and jaw closure"
    } else {
        "other neurons"
    }
}

/// Inserts `# ...` comments into `toml` (a `NetworkSpec::to_toml_string`)
/// before each `[[neuron]]` that starts a new group, and before each run of
/// `[[synapse]]`, `[[modulatory]]` or `[[input]]` entries onto a new group.
pub fn annotate(toml: &str) -> String {
    let lines: Vec<&str> = toml.lines().collect();
    let mut out = String::with_capacity(toml.len() + 4096);
    let mut last = (String::new(), "");
    for (i, line) in lines.iter().enumerate() {
        let section = line.trim();
        if let Some(kind) = section
            .strip_prefix("[[")
            .and_then(|s| s.strip_suffix("]]"))
        {
            let key = if kind == "neuron" { "name" } else { "to" };
            let target = lines[i + 1..]
                .iter()
                .take_while(|l| !l.trim_start().starts_with('['))
                .find_map(|l| {
                    let (k, v) = l.split_once('=')?;
                    (k.trim() == key).then(|| v.trim().trim_matches('"').to_string())
                })
                .unwrap_or_default();
            let g = group(&target);
            if last.0 != kind || last.1 != g {
                let what = match kind {
                    "neuron" => "neurons",
                    "synapse" => "synapses onto",
                    "modulatory" => "modulatory links onto",
                    "input" => "inputs onto",
                    _ => kind,
                };
                out.push_str(&format!("\n# ---- {what}: {g} ----\n"));
                last = (kind.to_string(), g);
            }
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_group_of_the_exported_network_gets_one_comment() {
        let spec = pnp::build(pnp::Variant::Modulated, &pnp::ControllerParams::default());
        let text = annotate(&spec.to_toml_string().unwrap());
        for n in spec.neuron_names() {
            assert_ne!(group(n), "other neurons", "{n}");
        }
        assert_eq!(text.matches("# ---- neurons: ").count(), 10);
        assert!(text.contains("# ---- modulatory links onto: force sensory neurons"));
        // Comments only: the file parses back to the same network.
        let back: sns::NetworkSpec = toml::from_str(&text).unwrap();
        assert_eq!(back, spec);
    }
}
