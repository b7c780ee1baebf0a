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

/// Where a JSON file's text `there` and the text `now` (the same writer's,
/// `serde_json::to_vec_pretty`) differ: none when the texts are equal, else
/// [`differences`] of the two parsed the same way, else (when the parser
/// maps both to the same values: numbers one ulp apart that its
/// best-effort float parsing does not tell apart) each differing line,
/// as `root line N`. Exact both ways: a value written and read back is
/// never refused for a parser's rounding, a value one ulp off always is.
pub fn text_differences(
    there: &str,
    now: &str,
    root: &str,
    whole: &dyn Fn(&str) -> bool,
) -> Result<Vec<(String, String, String)>, serde_json::Error> {
    if there.trim_end() == now.trim_end() {
        return Ok(Vec::new());
    }
    let a: Value = serde_json::from_str(there)?;
    let b: Value = serde_json::from_str(now)?;
    let found = differences(&a, &b, root, whole);
    if !found.is_empty() {
        return Ok(found);
    }
    let (x, y): (Vec<&str>, Vec<&str>) = (there.lines().collect(), now.lines().collect());
    let line = |v: &[&str], i: usize| v.get(i).map_or("absent".into(), |l| l.trim().to_string());
    Ok((0..x.len().max(y.len()))
        .filter(|&i| x.get(i).map(|l| l.trim()) != y.get(i).map(|l| l.trim()))
        .map(|i| (format!("{root} line {}", i + 1), line(&x, i), line(&y, i)))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A value that `serde_json`'s best-effort float parser reads back
    /// off from what its writer wrote (searched for, so the test does not
    /// depend on one version's rounding; `None` if the parser is exact).
    fn misread_float() -> Option<f64> {
        (1..200_000u64)
            .map(|i| 0.09 + i as f64 * 1.2345678901234567e-7)
            .find(|&x| {
                serde_json::from_str::<f64>(&serde_json::to_string(&x).unwrap()).unwrap() != x
            })
    }

    fn text(x: f64) -> String {
        serde_json::to_string_pretty(&serde_json::json!({"spec": {"a": 1, "x": x}})).unwrap()
    }

    #[test]
    fn a_value_the_parser_misreads_is_the_same_and_one_ulp_off_is_not() {
        let Some(x) = misread_float() else {
            // An exact parser: the text and the values agree anyway.
            assert!(text_differences(&text(0.1), &text(0.1), "f", &|_| false)
                .unwrap()
                .is_empty());
            return;
        };
        // Parsed both sides the same way, the old comparison (the file's
        // value parsed against the value now) saw a difference here.
        let parsed: Value = serde_json::from_str(&text(x)).unwrap();
        let exact = serde_json::json!({"spec": {"a": 1, "x": x}});
        assert!(!differences(&parsed, &exact, "f", &|_| false).is_empty());
        assert!(text_differences(&text(x), &text(x), "f", &|_| false)
            .unwrap()
            .is_empty());
        for y in [
            f64::from_bits(x.to_bits() + 1),
            f64::from_bits(x.to_bits() - 1),
        ] {
            let d = text_differences(&text(x), &text(y), "f", &|_| false).unwrap();
            assert_eq!(d.len(), 1, "{x} against {y}: {d:?}");
            // By its path where the parser tells them apart, else by its line.
            assert!(d[0].0 == "spec.x" || d[0].0 == "f line 4", "{d:?}");
        }
        // The value the parser reads x as is itself read back exactly
        // (usually): parsed, the two texts are the same values, and only
        // the text tells them apart.
        let read: f64 = serde_json::from_str(&serde_json::to_string(&x).unwrap()).unwrap();
        if serde_json::from_str::<f64>(&serde_json::to_string(&read).unwrap()).unwrap() == read {
            let d = text_differences(&text(x), &text(read), "f", &|_| false).unwrap();
            assert_eq!(d.len(), 1, "{d:?}");
            assert_eq!(d[0].0, "f line 4", "{d:?}");
            assert!(
                d[0].1.contains(&serde_json::to_string(&x).unwrap()),
                "{d:?}"
            );
        }
        // A difference the parser sees is named by its path.
        let d = text_differences(&text(x), &text(0.5), "f", &|_| false).unwrap();
        assert_eq!(d.len(), 1, "{d:?}");
        assert_eq!((d[0].0.as_str(), d[0].2.as_str()), ("spec.x", "0.5"));
    }
}
