//! `snsgrasp draw-network`: parse, build or read the network, call
//! `lab::network_figure`, report.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};

use crate::stdio;

#[derive(clap::Args, Debug)]
pub struct DrawArgs {
    /// Network file (TOML) to draw; `-` reads standard input. Give this or --controller.
    #[arg(value_name = "NET.toml", conflicts_with = "controller")]
    net: Option<PathBuf>,
    /// Draw the built controller instead: position, velocity or modulated.
    #[arg(long)]
    controller: Option<String>,
    /// With --controller: the experiment's config file whose [params] are used.
    #[arg(long, requires = "controller")]
    config: Option<PathBuf>,
    /// With --controller: override one controller parameter, NAME=VALUE (repeatable); see `snsgrasp params`.
    #[arg(
        long = "set",
        value_name = "NAME=VALUE",
        allow_hyphen_values = true,
        requires = "controller"
    )]
    set: Vec<String>,
    /// Output image: FILE.svg or FILE.png (by the extension); `-` writes SVG to standard output.
    #[arg(long, value_name = "FILE.svg|FILE.png|-")]
    out: PathBuf,
}

pub fn run(a: &DrawArgs) -> Result<()> {
    let (spec, title) = match (&a.net, &a.controller) {
        (Some(path), None) => {
            let spec = stdio::load_network(path)?;
            (spec, format!("network {}", path.display()))
        }
        (None, Some(name)) => {
            let variant: pnp::Variant = name.parse()?;
            let t = lab::experiment::configure_trial(variant, a.config.as_deref(), &a.set, &[])?;
            let spec = pnp::build(t.variant, &t.params);
            (spec, format!("the {name} controller (paper's Fig. 3)"))
        }
        _ => bail!("give a network file NET.toml or --controller NAME"),
    };
    let graph = lab::network_figure::network_graph(&spec, &title);
    if stdio::is_dash(&a.out) {
        let svg = graph
            .to_svg()
            .map_err(|m| anyhow::anyhow!("cannot draw the network: {m}"))?;
        return stdio::write_file(&a.out, svg.as_bytes());
    }
    graph
        .render(&a.out)
        .with_context(|| format!("draw-network --out {}", a.out.display()))?;
    let count = |n: usize, one, many| report::plot::counted(n as u64, one, many);
    eprintln!(
        "wrote {} ({}, {}, {})",
        a.out.display(),
        count(spec.neurons.len(), "neuron", "neurons"),
        count(spec.synapses.len(), "synapse", "synapses"),
        count(spec.modulatory.len(), "modulatory link", "modulatory links")
    );
    Ok(())
}
