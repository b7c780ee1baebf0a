//! Every option and positional argument of every `snsgrasp` subcommand has
//! a help text: the clap command tree of the binary's own `Cli`, walked
//! recursively.

// The binary's source, compiled into this test so its `Cli` is at hand
// (the binary has no library target). Its command modules reach the output
// helpers as `crate::stdio`, so this crate's root holds a second copy of
// them, which clippy would otherwise refuse.
#![allow(clippy::duplicate_mod)]

#[path = "../src/main.rs"]
#[allow(dead_code, unused_imports, unused_macros)]
mod snsgrasp_main;
#[path = "../src/stdio.rs"]
#[allow(dead_code, unused_imports, unused_macros)]
mod stdio;

use clap::CommandFactory;

/// `path: --arg` for each argument of `cmd` and its subcommands without a
/// help text (clap's own `--help` / `--version` carry theirs).
fn missing_help(cmd: &clap::Command, path: &str, out: &mut Vec<String>) {
    for a in cmd.get_arguments() {
        let help = a.get_help().map(|h| h.to_string()).unwrap_or_default();
        if help.trim().is_empty() {
            let name = a
                .get_long()
                .map(|l| format!("--{l}"))
                .unwrap_or_else(|| a.get_id().to_string());
            out.push(format!("{path}: {name}"));
        }
    }
    for sub in cmd.get_subcommands() {
        if sub.get_about().is_none() {
            out.push(format!("{path} {}: (the subcommand)", sub.get_name()));
        }
        missing_help(sub, &format!("{path} {}", sub.get_name()), out);
    }
}

#[test]
fn every_argument_of_every_subcommand_has_help() {
    let mut cmd = snsgrasp_main::Cli::command();
    cmd.build();
    let mut missing = Vec::new();
    missing_help(&cmd, "snsgrasp", &mut missing);
    assert!(
        missing.is_empty(),
        "arguments without a help text:\n{}",
        missing.join("\n")
    );
    // The walk reaches nested subcommands and their options.
    let names: Vec<String> = cmd
        .get_subcommands()
        .flat_map(|s| s.get_subcommands().map(|t| t.get_name().to_string()))
        .collect();
    assert!(names.iter().any(|n| n == "data"), "{names:?}");
}

#[test]
fn the_walk_finds_an_argument_without_help() {
    let cmd = clap::Command::new("t")
        .arg(clap::Arg::new("helped").long("helped").help("has one"))
        .subcommand(
            clap::Command::new("sub")
                .about("a subcommand")
                .arg(clap::Arg::new("bare").long("bare")),
        );
    let mut missing = Vec::new();
    missing_help(&cmd, "t", &mut missing);
    assert_eq!(missing, vec!["t sub: --bare".to_string()]);
}
