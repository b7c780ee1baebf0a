//! What every entry point of the module shares: no Rust panic reaches
//! Python as `PanicException` (a `BaseException`, which `except Exception`
//! does not catch), and parameter settings are taken in every form a
//! Python user writes them.

use std::any::Any;
use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyInt, PyString};

/// Runs the body of an entry point; a Rust panic in it (a bug: every bad
/// argument is refused before one can happen) becomes a `RuntimeError`
/// carrying the panic's message, instead of PyO3's `PanicException`.
pub fn guard<T>(body: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(body)).unwrap_or_else(|p| Err(panic_error(p.as_ref())))
}

/// The `RuntimeError` of a caught panic with payload `p`.
fn panic_error(p: &(dyn Any + Send)) -> PyErr {
    let msg = p
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into());
    PyRuntimeError::new_err(format!(
        "internal error in snsgrasp (a Rust panic): {msg}; this is a bug, please report it \
         with the call that raised it"
    ))
}

/// Parameter settings as the CLI's `NAME=VALUE` strings (`--set`,
/// `--scene-set`), from what Python passed as argument `arg`: `None` (none),
/// a dict (or any mapping) `{name: value}` (a number, or a sequence of numbers: the CLI's
/// `NAME=V1,V2`, a sweep where sweeps are taken), a sequence of
/// `"name=value"` strings, or one such string. Every form gives the same
/// strings for the same settings, so the same result; a key that is not a
/// string, a value that is not a real number and an item that is not a
/// string are refused (`ValueError`) naming the parameter and the value.
pub fn settings(arg: &str, obj: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<String>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(Vec::new());
    };
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(vec![s.to_str()?.to_string()]);
    }
    if obj.is_instance_of::<PyDict>() || obj.hasattr("items")? {
        return obj
            .call_method0("items")?
            .try_iter()?
            .map(|kv| {
                let (k, v): (Bound<'_, PyAny>, Bound<'_, PyAny>) = kv?.extract()?;
                let name = k.cast::<PyString>().map_err(|_| {
                    PyValueError::new_err(format!(
                        "{arg}: key {} is not a parameter name (a str)",
                        repr(&k)
                    ))
                })?;
                let name = name.to_str()?;
                Ok(format!("{name}={}", values(arg, name, &v)?))
            })
            .collect();
    }
    let items = obj.try_iter().map_err(|_| not_settings(arg, obj))?;
    items
        .enumerate()
        .map(|(i, item)| {
            let item = item?;
            let s = item.cast::<PyString>().map_err(|_| {
                PyValueError::new_err(format!(
                    "{arg}[{i}] = {} is not a \"name=value\" string",
                    repr(&item)
                ))
            })?;
            Ok(s.to_str()?.to_string())
        })
        .collect()
}

fn not_settings(arg: &str, obj: &Bound<'_, PyAny>) -> PyErr {
    PyValueError::new_err(format!(
        "{arg} = {}: give a dict {{name: value}}, a list of \"name=value\" strings or one such string",
        repr(obj)
    ))
}

/// The CLI's text of a setting's value `v`: a number, or a sequence of
/// numbers joined by `,`.
fn values(arg: &str, name: &str, v: &Bound<'_, PyAny>) -> PyResult<String> {
    if let Some(text) = number(v) {
        return Ok(text);
    }
    let bad = || {
        PyValueError::new_err(format!(
            "{arg}[\"{name}\"] = {} is not a number (nor a list of numbers)",
            repr(v)
        ))
    };
    if v.is_instance_of::<PyString>() {
        return Err(bad());
    }
    let items = v.try_iter().map_err(|_| bad())?;
    let texts = items
        .map(|item| number(&item?).ok_or_else(bad))
        .collect::<PyResult<Vec<String>>>()?;
    if texts.is_empty() {
        return Err(PyValueError::new_err(format!(
            "{arg}[\"{name}\"] = {}: needs at least one value",
            repr(v)
        )));
    }
    Ok(texts.join(","))
}

/// A real number's text (an `int` exactly, any other as the shortest text
/// that reads back to the same `float`); `None` for a bool or a non-number.
fn number(v: &Bound<'_, PyAny>) -> Option<String> {
    if v.is_instance_of::<PyBool>() {
        return None;
    }
    if v.is_instance_of::<PyInt>() {
        if let Ok(i) = v.extract::<i64>() {
            return Some(i.to_string());
        }
    }
    v.extract::<f64>().ok().map(|f| format!("{f:?}"))
}

/// `repr(obj)`, or `?` where it fails.
pub fn repr(obj: &Bound<'_, PyAny>) -> String {
    obj.repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "?".into())
}
