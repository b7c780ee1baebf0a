//! Messages in Python's terms. The snsgrasp crates word their errors for
//! the command line (`--set k=-5: ...`, `--threads = 2000 ...`); a Python
//! user passed keyword arguments, so every message that reaches Python
//! names the argument as the Python signature spells it: a flag `--NAME`
//! becomes `NAME` with `-` as `_`, the flags whose Python argument has
//! another name are renamed ([`RENAMED`]), and a setting `--set k=-5`
//! becomes `params["k"] = -5`. Only a `--` that starts a word (at the
//! start, after a space, `(` or a backtick) and is followed by a lowercase
//! letter is a flag: a quoted value such as `"--x"` is left as typed.

/// CLI flags whose Python argument is not the flag with `-` as `_`:
/// (flag without `--`, Python argument, whether it takes `NAME=VALUE`).
const RENAMED: [(&str, &str, bool); 4] = [
    ("mass", "mass_kg", false),
    ("set", "params", true),
    ("scene-set", "scene", true),
    ("network", "networks", true),
];

/// `msg` with every CLI flag written as its Python argument (see the module).
pub fn python_terms(msg: &str) -> String {
    let mut out = String::with_capacity(msg.len());
    let mut rest = msg;
    while let Some(i) = rest.find("--") {
        out.push_str(&rest[..i]);
        let tail = &rest[i + 2..];
        let starts_word = out
            .chars()
            .last()
            .is_none_or(|c| c.is_whitespace() || "(`".contains(c));
        let len = tail
            .find(|c: char| !(c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-'))
            .unwrap_or(tail.len());
        let flag = tail[..len].trim_end_matches('-');
        if !starts_word || !flag.starts_with(|c: char| c.is_ascii_lowercase()) {
            out.push_str("--");
            rest = tail;
            continue;
        }
        rest = &tail[flag.len()..];
        match RENAMED.iter().find(|(f, _, _)| *f == flag) {
            Some((_, arg, true)) => rest = setting(&mut out, arg, rest),
            Some((_, arg, false)) => out.push_str(arg),
            None => out.push_str(&flag.replace('-', "_")),
        }
    }
    out.push_str(rest);
    out
}

/// Writes `arg` and the setting that follows the flag in `rest` (` NAME`
/// or ` NAME=VALUE`, NAME as typed up to a space, `=`, `:`, `;` or `,`,
/// VALUE up to the next `: `, `;` or the end) as
/// `arg["NAME"]` / `arg["NAME"] = VALUE`; returns what follows it.
fn setting<'a>(out: &mut String, arg: &str, rest: &'a str) -> &'a str {
    out.push_str(arg);
    let Some(after) = rest.strip_prefix(' ') else {
        return rest;
    };
    let len = after
        .find(|c: char| c.is_whitespace() || "=:;,".contains(c))
        .unwrap_or(after.len());
    if len == 0 {
        return rest;
    }
    out.push_str(&format!("[\"{}\"]", &after[..len]));
    let after = &after[len..];
    let Some(value) = after.strip_prefix('=') else {
        return after;
    };
    let end = [value.find(": "), value.find(';')]
        .into_iter()
        .flatten()
        .min()
        .unwrap_or(value.len());
    out.push_str(" = ");
    out.push_str(&value[..end]);
    &value[end..]
}
