//! Where two JSON values differ, leaf by leaf: how a refused resume or
//! merge names the fields of a folder's plan or manifest that changed.

use serde_json::Value;

/// Longest value a difference shows (longer ones are cut, ending in `...`).
pub const SHOWN_CHARS: usize = 60;

/// A JSON value as a difference shows it: compact, cut at [`SHOWN_CHARS`].
pub fn shown(v: &Value) -> String {
    let text = v.to_string();
    if text.chars().count() <= SHOWN_CHARS {
        text
    } else {
        format!("{}...", text.chars().take(SHOWN_CHARS).collect::<String>())
    }
}

/// Every leaf path (`config.params.k`, `config.sweeps[0].values`) where `a`
/// and `b` differ, as `(path, a's value, b's value)` ([`shown`]; a key one
/// side lacks is `absent`). Objects, and arrays of equal length, are compared
/// item by item so only what differs is named, except arrays whose path
/// `whole` accepts, compared as one value. `root` names a difference of
/// the values themselves (not objects).
pub fn differences(
    a: &Value,
    b: &Value,
    root: &str,
    whole: &dyn Fn(&str) -> bool,
) -> Vec<(String, String, String)> {
    let mut out = Vec::new();
    walk(a, b, "", root, whole, &mut out);
    out
}

fn walk(
    a: &Value,
    b: &Value,
    path: &str,
    root: &str,
    whole: &dyn Fn(&str) -> bool,
    out: &mut Vec<(String, String, String)>,
) {
    let join = |k: &str| {
        if path.is_empty() {
            k.to_string()
        } else {
            format!("{path}.{k}")
        }
    };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for (k, va) in x {
                match y.get(k) {
                    Some(vb) => walk(va, vb, &join(k), root, whole, out),
                    None => out.push((join(k), shown(va), "absent".into())),
                }
            }
            for (k, vb) in y.iter().filter(|(k, _)| !x.contains_key(*k)) {
                out.push((join(k), "absent".into(), shown(vb)));
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() && !whole(path) => {
            for (i, (va, vb)) in x.iter().zip(y).enumerate() {
                walk(va, vb, &format!("{path}[{i}]"), root, whole, out);
            }
        }
        _ if a == b => {}
        _ => out.push((
            if path.is_empty() {
                root.into()
            } else {
                path.into()
            },
            shown(a),
            shown(b),
        )),
    }
}
