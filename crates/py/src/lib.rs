//! `snsgrasp._core`: the Python extension module of snsgrasp (PyO3).
//!
//! Only conversion between Python and Rust lives here; every call into the
//! snsgrasp crates goes through [`calls`]. Every error is a Python
//! exception carrying the message the `snsgrasp` command line prints, with
//! its flags named as the Python arguments ([`terms`]): a
//! `ValueError`, or where the operating system refused a file
//! `MissingFileError` (a `FileNotFoundError`) or `FileAccessError` (an
//! `OSError`), both also `ValueError`s. Counts and seeds are checked here
//! (a negative, too large or non-integer one is refused naming the
//! argument), so no argument reaches a Rust panic; and every entry point
//! runs under [`entry::guard`], so a panic that is a bug still reaches
//! Python as a `RuntimeError`, never as PyO3's `PanicException`.
//! The pure-Python part and the stubs are in `python/snsgrasp`.

use std::path::PathBuf;
use std::sync::Arc;

use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{
    PyFileNotFoundError, PyMemoryError, PyOSError, PyOverflowError, PyTypeError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBool, PyDict, PyList, PyString, PyTuple, PyType};

mod calls;
mod entry;
mod rows;
mod terms;

use entry::{guard, settings};

/// `snsgrasp.MissingFileError`: a file that does not exist.
static MISSING_FILE: PyOnceLock<Py<PyType>> = PyOnceLock::new();
/// `snsgrasp.FileAccessError`: any other refusal of the operating system.
static FILE_ACCESS: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// A class `name(base, ValueError)` of module `snsgrasp`: code that catches
/// `ValueError` for every bad argument keeps catching these.
fn value_error_type(
    py: Python<'_>,
    name: &str,
    base: Bound<'_, PyType>,
    doc: &str,
) -> PyResult<Py<PyType>> {
    let bases = PyTuple::new(py, [base, py.get_type::<PyValueError>()])?;
    let ns = PyDict::new(py);
    ns.set_item("__module__", "snsgrasp")?;
    ns.set_item("__doc__", doc)?;
    let ty = py
        .get_type::<PyType>()
        .call1((name, bases, ns))?
        .cast_into::<PyType>()?;
    Ok(ty.unbind())
}

fn missing_file_type(py: Python<'_>) -> PyResult<&Py<PyType>> {
    MISSING_FILE.get_or_try_init(py, || {
        value_error_type(
            py,
            "MissingFileError",
            py.get_type::<PyFileNotFoundError>(),
            "A file that does not exist (a FileNotFoundError and a ValueError; \
             errno is set, str() is the command line's message).",
        )
    })
}

fn file_access_type(py: Python<'_>) -> PyResult<&Py<PyType>> {
    FILE_ACCESS.get_or_try_init(py, || {
        value_error_type(
            py,
            "FileAccessError",
            py.get_type::<PyOSError>(),
            "A file the operating system refused to read or write (an OSError and a \
             ValueError; errno is set, str() is the command line's message).",
        )
    })
}

/// The Python exception of an error of the snsgrasp crates: an OS error
/// on a file (an `io::Error` with an errno anywhere in the chain) becomes
/// `MissingFileError` / `FileAccessError` with that errno, any other error
/// a `ValueError`; the message is the CLI's either way, in Python's terms
/// (the arguments named as the Python signatures spell them, see `terms`).
fn value_error(e: anyhow::Error) -> PyErr {
    let msg = terms::python_terms(&calls::chain(&e));
    let os = e
        .chain()
        .filter_map(|c| c.downcast_ref::<std::io::Error>())
        .find_map(|io| Some((io.kind(), io.raw_os_error()?)));
    match os {
        None => PyValueError::new_err(msg),
        Some((kind, errno)) => Python::attach(|py| {
            let made = || -> PyResult<PyErr> {
                let ty = if kind == std::io::ErrorKind::NotFound {
                    missing_file_type(py)?
                } else {
                    file_access_type(py)?
                };
                let err = ty.bind(py).call1((msg.as_str(),))?;
                err.setattr("errno", errno)?;
                Ok(PyErr::from_value(err))
            };
            made().unwrap_or_else(|e| e)
        }),
    }
}

/// [`value_error`] of a call whose Python arguments name some settings
/// otherwise than [`terms`] does: in the message in Python's terms, each
/// `(from, to)` is replaced (e.g. `scene["` by `scene_set["` where `scene`
/// is the base scene's name and `scene_set` the settings).
fn value_error_renamed(e: anyhow::Error, renames: &[(&str, &str)]) -> PyErr {
    let os = e
        .chain()
        .filter_map(|c| c.downcast_ref::<std::io::Error>())
        .any(|io| io.raw_os_error().is_some());
    if os {
        return value_error(e);
    }
    let mut msg = terms::python_terms(&calls::chain(&e));
    for (from, to) in renames {
        msg = msg.replace(from, to);
    }
    PyValueError::new_err(msg)
}

trait OrValueError<T> {
    fn py(self) -> PyResult<T>;
}

impl<T> OrValueError<T> for anyhow::Result<T> {
    fn py(self) -> PyResult<T> {
        self.map_err(value_error)
    }
}

/// Integer types of counts and seeds given from Python.
trait Count: TryFrom<u64> {
    const MAX: u64;
}

impl Count for u32 {
    const MAX: u64 = u32::MAX as u64;
}

impl Count for u64 {
    const MAX: u64 = u64::MAX;
}

impl Count for usize {
    const MAX: u64 = usize::MAX as u64;
}

/// Argument `name` as a count or seed: an `int` (or any object with
/// `__index__`, such as a numpy integer) from 0 to `T::MAX`. A negative or
/// too large one is a `ValueError`, a float, bool or other object a
/// `TypeError`, each naming the argument and the value.
fn count<T: Count>(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<T> {
    let shown = || {
        obj.repr()
            .map(|r| r.to_string())
            .unwrap_or_else(|_| "?".into())
    };
    let not_int = || {
        let kind = obj
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_else(|_| "?".into());
        PyTypeError::new_err(format!(
            "{name} = {} must be an integer, not {kind}",
            shown()
        ))
    };
    if obj.is_instance_of::<PyBool>() {
        return Err(not_int());
    }
    let too_large = || {
        PyValueError::new_err(format!(
            "{name} = {} is too large (at most {})",
            shown(),
            T::MAX
        ))
    };
    match obj.extract::<u64>() {
        Ok(v) => T::try_from(v).map_err(|_| too_large()),
        Err(e) if e.is_instance_of::<PyOverflowError>(obj.py()) => {
            if obj.lt(0).unwrap_or(false) {
                Err(PyValueError::new_err(format!(
                    "{name} = {} must be >= 0",
                    shown()
                )))
            } else {
                Err(too_large())
            }
        }
        Err(_) => Err(not_int()),
    }
}

/// [`count`] of an optional argument (`None` stays `None`).
fn opt_count<T: Count>(name: &str, obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<T>> {
    obj.filter(|o| !o.is_none())
        .map(|o| count(name, o))
        .transpose()
}

/// A compiled network for one time step, with its description.
#[pyclass(module = "snsgrasp._core", dict)]
struct Network {
    spec: calls::NetworkSpec,
    net: Arc<calls::Network>,
}

impl Network {
    fn wrap(c: calls::Compiled) -> Network {
        Network {
            spec: c.spec,
            net: Arc::new(c.net),
        }
    }
}

/// A path given as `str` or `os.PathLike`.
fn fspath(obj: &Bound<'_, PyAny>) -> PyResult<PathBuf> {
    obj.extract::<PathBuf>()
}

#[pymethods]
impl Network {
    /// A network from the TOML file at `path` (`str` or `os.PathLike`);
    /// `dt` overrides the file's. Text is read by `from_toml_str`.
    #[staticmethod]
    #[pyo3(signature = (path, dt = None))]
    fn from_toml(path: &Bound<'_, PyAny>, dt: Option<f64>) -> PyResult<Network> {
        guard(|| {
            let looks_like_text = path
                .cast::<PyString>()
                .is_ok_and(|s| s.to_str().is_ok_and(|s| s.contains('\n')));
            let path = fspath(path)?;
            calls::load_network(&path, dt)
                .map_err(|e| {
                    if looks_like_text && e.chain().any(|c| c.is::<std::io::Error>()) {
                        e.context(
                            "from_toml takes a path; read TOML text with Network.from_toml_str",
                        )
                    } else {
                        e
                    }
                })
                .py()
                .map(Network::wrap)
        })
    }

    /// A network from TOML text (what `to_toml` writes); `dt` overrides the text's.
    #[staticmethod]
    #[pyo3(signature = (text, dt = None))]
    fn from_toml_str(text: &str, dt: Option<f64>) -> PyResult<Network> {
        guard(|| {
            calls::parse_network(text, dt, "<toml text>")
                .py()
                .map(Network::wrap)
        })
    }

    /// Neuron names, in file order (the columns of every recording).
    #[getter]
    fn names(&self) -> Vec<String> {
        self.net.names().to_vec()
    }

    /// Input names, in the order of the columns of `inputs`.
    #[getter]
    fn input_names(&self) -> Vec<String> {
        self.net.input_names().to_vec()
    }

    /// Time step (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.net.dt()
    }

    fn __len__(&self) -> usize {
        self.net.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Network({} neurons, {} inputs, dt = {} s)",
            self.net.len(),
            self.net.input_names().len(),
            self.net.dt()
        )
    }

    /// Draws the network as a layered diagram (the paper's Fig. 3 for a
    /// controller network) to `path` (`str` or `os.PathLike`), SVG or PNG by
    /// its extension; any other extension raises `ValueError`.
    #[pyo3(signature = (path, title = ""))]
    fn draw(&self, path: &Bound<'_, PyAny>, title: &str) -> PyResult<()> {
        guard(|| {
            let path = fspath(path)?;
            calls::draw_network(&self.spec, &path, title).py()
        })
    }

    /// The network file (with its `dt`); `from_toml_str` reads it back equal.
    fn to_toml(&self) -> PyResult<String> {
        self.spec
            .to_toml_string()
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Simulates from the initial state. `inputs`: an array `[steps, inputs]`
    /// or `[batch, steps, inputs]` (converted to float64); `steps`: fewer
    /// steps than rows, or the number of steps without inputs (zeros);
    /// `record`: one of "y", "h", "a", "s" (spikes) (returns an array `[steps, neurons]` or
    /// `[batch, steps, neurons]`) or a sequence of them (returns a dict of
    /// such arrays, keyed by variable).
    #[pyo3(signature = (inputs = None, record = None, steps = None))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        inputs: Option<&Bound<'py, PyAny>>,
        record: Option<&Bound<'py, PyAny>>,
        steps: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        guard(|| {
            let steps: Option<usize> = opt_count("steps", steps)?;
            let (names, single) = match record {
                None => (vec!["y".to_string()], true),
                Some(r) => match r.cast::<PyString>() {
                    Ok(s) => (vec![s.to_str()?.to_string()], true),
                    Err(_) => (r.extract::<Vec<String>>()?, false),
                },
            };
            let vars = names
                .iter()
                .map(|n| calls::parse_var(n))
                .collect::<anyhow::Result<Vec<_>>>()
                .py()?;
            let inputs: Option<PyReadonlyArrayDyn<'py, f64>> = match inputs {
                None => None,
                Some(obj) => {
                    let np = py.import("numpy")?;
                    let kw = PyDict::new(py);
                    kw.set_item("dtype", np.getattr("float64")?)?;
                    let a = np.call_method("ascontiguousarray", (obj,), Some(&kw))?;
                    Some(a.extract()?)
                }
            };
            let (batch, t, batched, x) = simulate_shape(&self.net, inputs.as_ref(), steps)?;
            let n = self.net.len();
            let net = Arc::clone(&self.net);
            let out = py
                .detach(|| calls::simulate(&net, x, batch, t, &vars))
                .map_err(|values| {
                    PyMemoryError::new_err(format!(
                        "steps = {t}, batch = {batch}: recording {} variable(s) of {n} neurons \
                     needs {} values each, more than this machine can allocate",
                        vars.len(),
                        values.map_or_else(|| "more than 2^64".to_string(), |v| v.to_string())
                    ))
                })?;
            let shape = if batched {
                vec![batch, t, n]
            } else {
                vec![t, n]
            };
            let arrays = out
                .into_iter()
                .map(|v| Recording::array(py, v, &shape))
                .collect::<PyResult<Vec<Bound<'py, PyArrayDyn<f64>>>>>()?;
            if single {
                return Ok(arrays.into_iter().next().expect("one variable").into_any());
            }
            let d = PyDict::new(py);
            for (k, a) in names.iter().zip(arrays) {
                d.set_item(k, a)?;
            }
            Ok(d.into_any())
        })
    }

    /// A stepping object for closed loops written in Python.
    fn simulator(&self) -> Simulator {
        Simulator {
            state: self.net.state(),
            net: Arc::clone(&self.net),
            spec: Arc::new(self.spec.clone()),
            x: vec![0.0; self.net.input_names().len()],
        }
    }

    /// The names of the values the network learns (its `[[plasticity]]`
    /// rules), in file order; empty without plasticity.
    #[getter]
    fn learned_names(&self) -> Vec<String> {
        self.net
            .learned_names()
            .iter()
            .map(|s| s.to_string())
            .collect()
    }
}

/// The memory of one recorded variable of `Network.simulate`: the base
/// object of its array, which hands the buffer back for reuse when Python
/// frees it (see `rows`). The array is read-only: Rust holds the buffer
/// as shared (immutable) data, and Python cannot make the array writeable
/// again (it does not own its data); `.copy()` gives a writeable one.
#[pyclass(module = "snsgrasp._core", frozen)]
struct Recording {
    data: Vec<f64>,
}

impl Recording {
    /// `data` as a read-only numpy array of `shape` (row-major), without a copy.
    fn array<'py>(
        py: Python<'py>,
        data: Vec<f64>,
        shape: &[usize],
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let owner = Bound::new(py, Recording { data })?;
        let view = numpy::ndarray::ArrayViewD::from_shape(shape, &owner.get().data[..])
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        // SAFETY: `owner` becomes the array's base object, so it outlives
        // the array and every view of it; `data` is never touched again
        // until `owner` is dropped (it is frozen: no method changes it), and
        // the array is made read-only below, before Python sees it.
        let array = unsafe { PyArrayDyn::borrow_from_array(&view, owner.clone().into_any()) };
        let readonly = array
            .try_readwrite()
            .map_err(|e| PyValueError::new_err(e.to_string()))?
            .make_nonwriteable();
        Ok((*readonly).clone())
    }
}

impl Drop for Recording {
    fn drop(&mut self) {
        rows::give(std::mem::take(&mut self.data));
    }
}

/// One state of a network, stepped one time step per call.
#[pyclass(module = "snsgrasp._core")]
struct Simulator {
    net: Arc<calls::Network>,
    spec: Arc<calls::NetworkSpec>,
    state: calls::State,
    x: Vec<f64>,
}

#[pymethods]
impl Simulator {
    /// Advances one step with inputs `x` (one value per input name; a
    /// float64 array or any sequence of numbers); returns the outputs y.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guard(|| {
            let nin = self.x.len();
            let fast = x.cast::<PyArray1<f64>>().ok().map(|a| a.readonly());
            if let Some(s) = fast.as_ref().and_then(|r| r.as_slice().ok()) {
                if s.len() != nin {
                    return Err(self.width_error(s.len()));
                }
                self.x.copy_from_slice(s);
            } else {
                let v: Vec<f64> = x.extract()?;
                if v.len() != nin {
                    return Err(self.width_error(v.len()));
                }
                self.x.copy_from_slice(&v);
            }
            if let Some(bad) = self.x.iter().find(|v| !v.is_finite()) {
                return Err(PyValueError::new_err(format!(
                    "x holds {bad}, not a finite number"
                )));
            }
            self.net.step(&mut self.state, &self.x);
            Ok(PyArray1::from_slice(py, self.state.y()))
        })
    }

    /// Back to the initial state; with `keep_learned` the learned values
    /// and traces of plasticity are carried into it (a new trial).
    #[pyo3(signature = (keep_learned = false))]
    fn reset(&mut self, keep_learned: bool) {
        self.state = if keep_learned {
            self.net.carry_learned(&self.state)
        } else {
            self.net.state()
        };
    }

    /// The learned values of the state, by name (empty without plasticity).
    #[getter]
    fn learned(&self) -> Vec<(String, f64)> {
        self.net.learned(&self.state)
    }

    /// The eligibility traces of the state's rules, by name.
    #[getter]
    fn traces(&self) -> Vec<(String, f64)> {
        self.net.traces(&self.state)
    }

    /// Sets learned value `name` (within its rule's bounds, else `ValueError`).
    fn set_learned(&mut self, name: &str, value: f64) -> PyResult<()> {
        self.net
            .set_learned(&mut self.state, name, value)
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The network file with the learned values as start values
    /// (`Network.from_toml_str` reads it; bit-exact).
    fn learned_toml(&self) -> PyResult<String> {
        self.spec
            .with_learned(&self.net, &self.state)
            .and_then(|s| s.to_toml_string())
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Outputs y of the last step.
    #[getter]
    fn y<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.state.y())
    }

    /// Membrane states h of the last step.
    #[getter]
    fn h<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.state.h())
    }

    /// Modulation activities a of the last step.
    #[getter]
    fn a<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.state.a())
    }

    /// Steps taken since the initial state.
    #[getter]
    fn steps(&self) -> u64 {
        self.state.steps()
    }
}

impl Simulator {
    fn width_error(&self, got: usize) -> PyErr {
        PyValueError::new_err(format!(
            "x has {got} values but the network has {} inputs ({})",
            self.x.len(),
            self.net.input_names().join(", ")
        ))
    }
}

/// A network description under construction (mirrors `sns::NetworkSpec`'s
/// `add_*` methods); `build()` validates and compiles it.
#[pyclass(module = "snsgrasp._core")]
#[derive(Default)]
struct Builder {
    spec: calls::NetworkSpec,
}

#[pymethods]
impl Builder {
    #[new]
    #[pyo3(signature = (dt = None))]
    fn new(dt: Option<f64>) -> Builder {
        Builder {
            spec: calls::NetworkSpec {
                dt,
                ..Default::default()
            },
        }
    }

    /// Default modulation of every neuron (`[modulation]`).
    #[pyo3(signature = (tau_m = None, delay = None, beta = None))]
    fn modulation(
        mut slf: PyRefMut<'_, Self>,
        tau_m: Option<f64>,
        delay: Option<f64>,
        beta: Option<f64>,
    ) -> PyRefMut<'_, Self> {
        let m = &mut slf.spec.modulation;
        m.tau_m = tau_m.unwrap_or(m.tau_m);
        m.delay = delay.unwrap_or(m.delay);
        m.beta = beta.unwrap_or(m.beta);
        slf
    }

    /// Adds a neuron (`[[neuron]]`).
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (name, tau, bias = 0.0, init = 0.0, k = 0.0, alpha = 1, tau_m = None, delay = None, beta = None))]
    fn add_neuron(
        mut slf: PyRefMut<'_, Self>,
        name: String,
        tau: f64,
        bias: f64,
        init: f64,
        k: f64,
        alpha: i64,
        tau_m: Option<f64>,
        delay: Option<f64>,
        beta: Option<f64>,
    ) -> PyRefMut<'_, Self> {
        let mut n = calls::NeuronSpec::new(name, tau)
            .bias(bias)
            .init(init)
            .modulated(k, alpha);
        n.tau_m = tau_m;
        n.delay = delay;
        n.beta = beta;
        slf.spec.add_neuron(n);
        slf
    }

    /// Adds a synapse (`[[synapse]]`): W[to][from] += w, V[to][from] += v.
    #[pyo3(signature = (from_, to, w = 0.0, v = 0.0))]
    fn add_synapse<'a>(
        mut slf: PyRefMut<'a, Self>,
        from_: &str,
        to: &str,
        w: f64,
        v: f64,
    ) -> PyRefMut<'a, Self> {
        slf.spec.add_synapse(from_, to, w, v);
        slf
    }

    /// Adds a modulatory link (`[[modulatory]]`): Wm[to][from] += weight.
    #[pyo3(signature = (from_, to, weight = 1.0))]
    fn add_modulatory<'a>(
        mut slf: PyRefMut<'a, Self>,
        from_: &str,
        to: &str,
        weight: f64,
    ) -> PyRefMut<'a, Self> {
        slf.spec.add_modulatory(from_, to, weight);
        slf
    }

    /// Makes neuron `name` spiking (its `spike` table, docs/model.md
    /// "Spiking neurons and synapses"); `floor = None`: no floor.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (name, theta0, tau_theta, m = 0.0, reset = 0.0, leak = 1.0, increment = 0.0, floor = None))]
    fn spike<'a>(
        mut slf: PyRefMut<'a, Self>,
        name: &str,
        theta0: f64,
        tau_theta: f64,
        m: f64,
        reset: f64,
        leak: f64,
        increment: f64,
        floor: Option<f64>,
    ) -> PyResult<PyRefMut<'a, Self>> {
        let Some(n) = slf.spec.neuron_mut(name) else {
            return Err(PyValueError::new_err(format!(
                "spike: name = {name:?} names no neuron added so far"
            )));
        };
        n.spike = Some(calls::SpikeSpec {
            theta0,
            tau_theta,
            m,
            reset,
            leak,
            increment,
            floor,
        });
        Ok(slf)
    }

    /// Adds a spiking synapse (`[[spiking_synapse]]`); `increment = None`:
    /// g_max.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (from_, to, g_max, e, tau_s, delay = 0, increment = None))]
    fn add_spiking_synapse<'a>(
        mut slf: PyRefMut<'a, Self>,
        from_: &str,
        to: &str,
        g_max: f64,
        e: f64,
        tau_s: f64,
        delay: i64,
        increment: Option<f64>,
    ) -> PyRefMut<'a, Self> {
        slf.spec.spiking_synapses.push(calls::SpikingSynapseSpec {
            from: from_.into(),
            to: to.into(),
            g_max,
            e,
            tau_s,
            delay,
            increment,
        });
        slf
    }

    /// Adds an input (`[[input]]`): input `name` enters `to` with `gain`.
    #[pyo3(signature = (name, to, gain = 1.0))]
    fn add_input<'a>(
        mut slf: PyRefMut<'a, Self>,
        name: &str,
        to: &str,
        gain: f64,
    ) -> PyRefMut<'a, Self> {
        slf.spec.add_input(name, to, gain);
        slf
    }

    /// The description so far, as a network file.
    fn to_toml(&self) -> PyResult<String> {
        self.spec
            .to_toml_string()
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Validates and compiles at `dt` (or the builder's).
    #[pyo3(signature = (dt = None))]
    fn build(&self, dt: Option<f64>) -> PyResult<Network> {
        guard(|| {
            calls::compile(self.spec.clone(), dt, "network")
                .py()
                .map(Network::wrap)
        })
    }
}

/// The grasper scene (Rapier), stepped one physics step per call.
#[pyclass(module = "snsgrasp._core")]
struct Env {
    env: calls::Env,
}

fn observation<'py>(
    py: Python<'py>,
    obs: &calls::Observation,
) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyDict>)> {
    let (v, flags) = calls::flatten_observation(obs);
    let d = PyDict::new(py);
    for (k, b) in flags {
        d.set_item(k, b)?;
    }
    Ok((PyArray1::from_vec(py, v), d))
}

#[pymethods]
impl Env {
    /// The scene of `SceneParams` with the fields given as JSON replaced.
    #[new]
    fn new(params_json: &str) -> PyResult<Env> {
        guard(|| {
            let map: serde_json::Map<String, serde_json::Value> = serde_json::from_str(params_json)
                .map_err(|e| PyValueError::new_err(format!("scene parameters: {e}")))?;
            let p = calls::scene_params(&map).py()?;
            Ok(Env {
                env: calls::new_env(p).py()?,
            })
        })
    }

    /// Names of the observation vector's entries.
    #[staticmethod]
    fn observation_names() -> PyResult<Vec<String>> {
        guard(|| calls::observation_names().py())
    }

    /// The scene parameters as JSON.
    fn params_json(&self) -> String {
        calls::scene_json(self.env.params())
    }

    /// Rebuilds the initial scene; `seed` seeds the sensor noise.
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyDict>)> {
        guard(|| {
            let obs = self.env.reset(count("seed", seed)?);
            observation(py, &obs)
        })
    }

    /// One physics step toward gantry set-point (x, y, z) and jaw closure
    /// (m); a NaN or infinite one is refused (the scene clamps set-points to
    /// its travel, which a NaN would slip through).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        x: f64,
        y: f64,
        z: f64,
        closure: f64,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyDict>)> {
        guard(|| {
            let named = [("x", x), ("y", y), ("z", z), ("closure", closure)];
            if let Some((name, v)) = named.iter().find(|(_, v)| !v.is_finite()) {
                return Err(PyValueError::new_err(format!(
                    "{name} = {v}: must be a finite number of m"
                )));
            }
            let obs = self.env.step(&calls::Command {
                gantry_m: [x, y, z],
                closure_m: closure,
            });
            observation(py, &obs)
        })
    }
}

/// Constants of a trial's success test (lab::trial).
#[pyfunction]
fn success_rule() -> Vec<(&'static str, f64)> {
    calls::success_rule().to_vec()
}

/// One closed-loop trial; returns (summary JSON, trace columns, input names,
/// inputs [steps, 12], neuron names, neuron outputs [steps, neurons], jaw
/// travel [steps, 3], box orientation [steps, 4], scene JSON).
/// `params`: controller parameter settings (see `entry::settings`).
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (controller, mass_kg, seed = None, noise_m = 0.0, config = None, params = None, out = None))]
fn trial<'py>(
    py: Python<'py>,
    controller: String,
    mass_kg: f64,
    seed: Option<&Bound<'py, PyAny>>,
    noise_m: f64,
    config: Option<PathBuf>,
    params: Option<&Bound<'py, PyAny>>,
    out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let args = calls::TrialArgs {
            controller,
            config,
            set: settings("params", params)?,
            mass_kg,
            seed: opt_count("seed", seed)?.unwrap_or(0),
            noise_m,
        };
        let r = py.detach(|| calls::trial(&args, out.as_deref())).py()?;
        trial_dict(py, r)
    })
}

/// `trial`'s dict of a trial's results.
fn trial_dict(py: Python<'_>, r: calls::TrialOut) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("summary", r.summary)?;
    let trace = PyDict::new(py);
    for (k, c) in r.trace {
        match c {
            calls::Column::Num(v) => trace.set_item(k, PyArray1::from_vec(py, v))?,
            calls::Column::Text(t) => trace.set_item(k, PyList::new(py, t)?)?,
        }
    }
    d.set_item("trace", trace)?;
    let ni = r.input_names.len();
    d.set_item("input_names", r.input_names)?;
    d.set_item(
        "inputs",
        PyArray1::from_vec(py, r.inputs).reshape(vec![r.steps, ni])?,
    )?;
    let nn = r.neuron_names.len();
    d.set_item("neuron_names", r.neuron_names)?;
    d.set_item(
        "neurons",
        PyArray1::from_vec(py, r.neurons).reshape(vec![r.steps, nn])?,
    )?;
    d.set_item(
        "jaw_travel_m",
        PyArray1::from_vec(py, r.jaw_travel_m).reshape(vec![r.steps, 3])?,
    )?;
    d.set_item(
        "object_rotation",
        PyArray1::from_vec(py, r.object_rotation).reshape(vec![r.steps, 4])?,
    )?;
    d.set_item("scene", r.scene)?;
    Ok(d)
}

/// The calibrations loaded in this process, by their spec's JSON: a
/// worker of an executor reads the runs once, not per evaluation.
static PROBLEMS: std::sync::Mutex<Vec<(String, Arc<rig::calibrate::Problem>)>> =
    std::sync::Mutex::new(Vec::new());

/// The calibration of `spec_json` (a `rig::calibrate::CalibrationSpec`), read once.
fn calibration_problem(spec_json: &str) -> PyResult<Arc<rig::calibrate::Problem>> {
    let mut cache = PROBLEMS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, p)) = cache.iter().find(|(k, _)| k == spec_json) {
        return Ok(p.clone());
    }
    let spec: rig::calibrate::CalibrationSpec = serde_json::from_str(spec_json)
        .map_err(|e| PyValueError::new_err(format!("calibration spec: {e}")))?;
    let p = Arc::new(
        rig::calibrate::Problem::load(&spec).map_err(|e| value_error(anyhow::Error::new(e)))?,
    );
    cache.truncate(7);
    cache.insert(0, (spec_json.to_string(), p.clone()));
    Ok(p)
}

/// The calibration objective of `spec_json` at `candidate` (the fitted
/// parameters' values in `fit` order): the call an executor runs.
#[pyfunction]
fn calibrate_eval(py: Python<'_>, spec_json: &str, candidate: Vec<f64>) -> PyResult<f64> {
    guard(|| {
        let p = py.detach(|| calibration_problem(spec_json))?;
        if candidate.len() != p.fit.len() {
            return Err(PyValueError::new_err(format!(
                "candidate has {} values; the calibration fits {}",
                candidate.len(),
                p.fit.len()
            )));
        }
        Ok(py.detach(|| p.objective(&candidate)))
    })
}

/// Runs the calibration of `spec_json`; `evaluate`, given, is called with
/// each generation's candidates (a list of lists) and returns their
/// objectives (a list of floats), e.g. through an executor; `None`
/// evaluates them here, in parallel. Writes the files into `out` when
/// given; returns `report.json` as a string.
#[pyfunction]
#[pyo3(signature = (spec_json, out = None, evaluate = None))]
fn calibrate(
    py: Python<'_>,
    spec_json: &str,
    out: Option<PathBuf>,
    evaluate: Option<Py<PyAny>>,
) -> PyResult<String> {
    use rig::calibrate::{check_out, outputs};
    guard(|| {
        let err = |e: rig::RigError| value_error(anyhow::Error::new(e));
        if let Some(o) = &out {
            check_out(o).map_err(err)?;
        }
        let p = py.detach(|| calibration_problem(spec_json))?;
        let cal = py
            .detach(|| {
                let mut remote = |xs: &[Vec<f64>]| -> Result<Vec<f64>, rig::RigError> {
                    Python::attach(|py| {
                        let f = evaluate.as_ref().map(|f| f.bind(py));
                        let r = f.map(|f| {
                            f.call1((xs.to_vec(),))
                                .and_then(|v| v.extract::<Vec<f64>>())
                        });
                        match r {
                            Some(Ok(v)) => Ok(v),
                            Some(Err(e)) => {
                                Err(rig::RigError::param("executor", e, "an evaluation failed"))
                            }
                            None => Ok(p.objectives(xs)),
                        }
                    })
                };
                let mut local = |xs: &[Vec<f64>]| Ok(p.objectives(xs));
                let eval: &mut rig::calibrate::Evaluate<'_> = if evaluate.is_some() {
                    &mut remote
                } else {
                    &mut local
                };
                let cal = rig::calibrate::calibrate(&p, eval, &mut |_| {})?;
                if let Some(o) = &out {
                    outputs::write(&p, &cal, o)?;
                }
                Ok(cal)
            })
            .map_err(err)?;
        serde_json::to_string_pretty(&cal).map_err(|e| PyValueError::new_err(e.to_string()))
    })
}

/// The Fig. 5 / Table 1 protocol into `out`; returns ([(label, trials,
/// successes)], trials run now, trials resumed). `params` and `scene`:
/// parameter settings (see `entry::settings`; a list value in `params` is
/// a sweep).
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (out, config = None, controllers = None, reps = None, objects = None, seed = None, noise = None, threads = None, params = None, scene = None, shard = None, network = Vec::new()))]
fn experiment(
    py: Python<'_>,
    out: PathBuf,
    config: Option<PathBuf>,
    controllers: Option<String>,
    reps: Option<&Bound<'_, PyAny>>,
    objects: Option<&Bound<'_, PyAny>>,
    seed: Option<&Bound<'_, PyAny>>,
    noise: Option<f64>,
    threads: Option<&Bound<'_, PyAny>>,
    params: Option<&Bound<'_, PyAny>>,
    scene: Option<&Bound<'_, PyAny>>,
    shard: Option<String>,
    network: Vec<String>,
) -> PyResult<(calls::LineCounts, usize, usize)> {
    guard(|| {
        if out.as_os_str().is_empty() {
            return Err(PyValueError::new_err(
                "out = '': give a folder (or None for a temporary one)",
            ));
        }
        let args = calls::ExperimentOptions {
            config,
            controllers,
            reps: opt_count("reps", reps)?,
            objects: opt_count("objects", objects)?,
            seed: opt_count("seed", seed)?,
            noise,
            threads: opt_count("threads", threads)?,
            set: settings("params", params)?,
            scene_set: settings("scene", scene)?,
            shard,
            network,
        };
        py.detach(|| calls::experiment(&args, &out)).py()
    })
}

/// The checked spec (TOML text) of a tuning run, from `snsgrasp tune`'s options
/// (see `snsgrasp.tune`); `params` and `scene_set`: parameter settings (see
/// `entry::settings`), `ranges`: `NAME=LO:HI` strings. `scene` is the base
/// scene (`--scene`), so a message's `--scene-set NAME` is `scene_set["NAME"]`.
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (controller, fit, *, path = None, scene = None, scene_config = None, scene_set = None, config = None, params = None, masses_g = None, trials_per_eval = None, objective = None, seed = None, budget = None, popsize = None, sigma0 = None, max_time = None, sns_dt = None, ranges = Vec::new()))]
fn tune_spec(
    py: Python<'_>,
    controller: String,
    fit: String,
    path: Option<String>,
    scene: Option<String>,
    scene_config: Option<PathBuf>,
    scene_set: Option<&Bound<'_, PyAny>>,
    config: Option<PathBuf>,
    params: Option<&Bound<'_, PyAny>>,
    masses_g: Option<String>,
    trials_per_eval: Option<&Bound<'_, PyAny>>,
    objective: Option<String>,
    seed: Option<&Bound<'_, PyAny>>,
    budget: Option<&Bound<'_, PyAny>>,
    popsize: Option<&Bound<'_, PyAny>>,
    sigma0: Option<f64>,
    max_time: Option<f64>,
    sns_dt: Option<String>,
    ranges: Vec<String>,
) -> PyResult<String> {
    guard(|| {
        let budget = opt_count::<u32>("budget", budget)?
            .ok_or_else(|| PyValueError::new_err("budget: give the number of evaluations"))?;
        let mut o = calls::TuneOptions::new(&controller, &fit, budget);
        o.ranges = ranges;
        o.path = path;
        o.scene = scene;
        o.scene_config = scene_config;
        o.scene_sets = settings("scene_set", scene_set)?;
        o.config = config;
        o.sets = settings("params", params)?;
        o.masses_g = masses_g;
        if let Some(n) = opt_count("trials_per_eval", trials_per_eval)? {
            o.trials_per_eval = n;
        }
        if let Some(obj) = objective {
            o.objective = obj;
        }
        if let Some(s) = opt_count("seed", seed)? {
            o.seed = s;
        }
        o.popsize = opt_count("popsize", popsize)?;
        if let Some(s) = sigma0 {
            o.sigma0 = s;
        }
        o.max_time_s = max_time;
        o.sns_dt = sns_dt;
        py.detach(|| calls::tune_spec(&o))
            .map_err(|e| value_error_renamed(e, &[("scene[\"", "scene_set[\"")]))
    })
}

/// `EvalResult` as a dict (its fields by name).
fn eval_dict(py: Python<'_>, r: calls::EvalResult) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("objective", r.objective)?;
    d.set_item("success_rate", r.success_rate)?;
    d.set_item("mean_max_force_n", r.mean_max_force_n)?;
    d.set_item("mean_attempts", r.mean_attempts)?;
    d.set_item("trials", r.trials)?;
    d.set_item("failed_runs", r.failed_runs)?;
    Ok(d)
}

/// A dict of [`eval_dict`]'s keys back as an `EvalResult`; a missing key or
/// a value of the wrong type is refused naming it.
fn eval_result(d: &Bound<'_, PyAny>) -> PyResult<calls::EvalResult> {
    let f = |k: &str| -> PyResult<f64> {
        d.get_item(k).and_then(|v| v.extract::<f64>()).map_err(|_| {
            PyValueError::new_err(format!(
                "result[{k:?}]: missing or not a number (give tune_eval's dict)"
            ))
        })
    };
    let u = |k: &str| -> PyResult<u32> {
        d.get_item(k).and_then(|v| v.extract::<u32>()).map_err(|_| {
            PyValueError::new_err(format!(
                "result[{k:?}]: missing or not a count (give tune_eval's dict)"
            ))
        })
    };
    Ok(calls::EvalResult {
        objective: f("objective")?,
        success_rate: f("success_rate")?,
        mean_max_force_n: f("mean_max_force_n")?,
        mean_attempts: f("mean_attempts")?,
        trials: u("trials")?,
        failed_runs: u("failed_runs")?,
    })
}

/// One evaluation of `candidate` under `spec` (from `tune_spec`): a
/// pure function of its arguments, to be submitted to any executor.
#[pyfunction]
fn tune_eval<'py>(
    py: Python<'py>,
    spec: &str,
    candidate: Vec<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let r = py.detach(|| calls::tune_eval(spec, &candidate)).py()?;
        eval_dict(py, r)
    })
}

/// A tuning run driven from Python: `pending()` gives the current
/// generation's candidates to evaluate, `put(index, result)` takes each
/// result back (journaled in `out` at once), `finish()` writes the files.
#[pyclass(module = "snsgrasp._core")]
struct TuneSession {
    inner: calls::TuneSession,
}

#[pymethods]
impl TuneSession {
    /// A session of `spec` (from `tune_spec`), resuming `out`'s journal when given.
    #[new]
    #[pyo3(signature = (spec, out = None))]
    fn new(py: Python<'_>, spec: &str, out: Option<PathBuf>) -> PyResult<TuneSession> {
        guard(|| {
            let inner = py.detach(|| calls::tune_open(spec, out.as_deref())).py()?;
            Ok(TuneSession { inner })
        })
    }

    /// Whether every generation of the budget is done.
    fn finished(&mut self) -> PyResult<bool> {
        guard(|| self.inner.finished().py())
    }

    /// The current generation's candidates still to evaluate, as (index,
    /// candidate); journaled ones are taken from `out`'s journal.
    fn pending(&mut self) -> PyResult<Vec<(usize, Vec<f64>)>> {
        guard(|| self.inner.pending().py())
    }

    /// Puts `tune_eval`'s result of pending candidate `index`.
    fn put(&mut self, index: usize, result: &Bound<'_, PyAny>) -> PyResult<()> {
        guard(|| {
            let r = eval_result(result)?;
            self.inner.put(index, r).py()
        })
    }

    /// Evaluates the pending candidates in this process, in parallel.
    #[pyo3(signature = (threads = None))]
    fn evaluate_pending(
        &mut self,
        py: Python<'_>,
        threads: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        guard(|| {
            let threads = opt_count::<usize>("threads", threads)?;
            let inner = &mut self.inner;
            py.detach(|| inner.evaluate_pending(threads)).py()
        })
    }

    /// JSON of `report`, `evals` and `params_toml` (see `calls::TuneSession::finish`).
    fn finish(&mut self, py: Python<'_>) -> PyResult<String> {
        guard(|| {
            let inner = &mut self.inner;
            py.detach(|| inner.finish()).py()
        })
    }
}

/// A training network argument: a `Network` (its description) or a path.
fn train_net(net: &Bound<'_, PyAny>) -> PyResult<calls::TrainNet> {
    if let Ok(n) = net.cast::<Network>() {
        return Ok(calls::TrainNet::Spec(Box::new(n.borrow().spec.clone())));
    }
    Ok(calls::TrainNet::File(fspath(net)?))
}

/// Training data: `path` is the CSV file, or with `text` the name of that CSV text.
fn train_data(path: PathBuf, text: Option<String>) -> calls::TrainData {
    calls::TrainData { path, text }
}

/// `snsgrasp gradient`: the JSON line it prints.
#[pyfunction]
#[pyo3(signature = (net, data, learn, data_text = None))]
fn gradient(
    py: Python<'_>,
    net: &Bound<'_, PyAny>,
    data: PathBuf,
    learn: &str,
    data_text: Option<String>,
) -> PyResult<String> {
    guard(|| {
        let net = train_net(net)?;
        let data = train_data(data, data_text);
        py.detach(|| calls::gradient(net, &data, learn)).py()
    })
}

/// `snsgrasp train`: (trained network, report JSON, history columns).
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(name = "train", signature = (net, data, learn, epochs, batch, lr, optimizer = "adam".to_string(), lr_decay = 1.0, clip_grad = None, seed = None, val = None, out = None, data_text = None, val_text = None, keep = "last".to_string()))]
fn train_net_py<'py>(
    py: Python<'py>,
    net: &Bound<'py, PyAny>,
    data: PathBuf,
    learn: &str,
    epochs: &Bound<'py, PyAny>,
    batch: &Bound<'py, PyAny>,
    lr: f64,
    optimizer: String,
    lr_decay: f64,
    clip_grad: Option<f64>,
    seed: Option<&Bound<'py, PyAny>>,
    val: Option<PathBuf>,
    out: Option<PathBuf>,
    data_text: Option<String>,
    val_text: Option<String>,
    keep: String,
) -> PyResult<(Network, String, Bound<'py, PyDict>)> {
    guard(|| {
        let net = train_net(net)?;
        let data = train_data(data, data_text);
        let val = val.map(|v| train_data(v, val_text));
        let fit = calls::FitArgs {
            epochs: count("epochs", epochs)?,
            batch: count("batch", batch)?,
            lr,
            optimizer,
            lr_decay,
            clip_grad,
            seed: opt_count("seed", seed)?.unwrap_or(0),
            keep,
        };
        let r = py
            .detach(|| calls::train(net, &data, val.as_ref(), learn, &fit, out.as_deref()))
            .py()?;
        let h = PyDict::new(py);
        let col =
            |f: &dyn Fn(&calls::EpochRow) -> f64| -> Vec<f64> { r.history.iter().map(f).collect() };
        let epoch: Vec<i64> = r.history.iter().map(|e| e.epoch as i64).collect();
        h.set_item("epoch", PyArray1::from_vec(py, epoch))?;
        h.set_item("loss", PyArray1::from_vec(py, col(&|e| e.loss)))?;
        h.set_item(
            "val_loss",
            PyArray1::from_vec(py, col(&|e| e.val_loss.unwrap_or(f64::NAN))),
        )?;
        h.set_item("batch_loss", PyArray1::from_vec(py, col(&|e| e.batch_loss)))?;
        h.set_item("seconds", PyArray1::from_vec(py, col(&|e| e.seconds)))?;
        h.set_item("lr", PyArray1::from_vec(py, col(&|e| e.lr)))?;
        let kept: Vec<bool> = r.history.iter().map(|e| e.kept).collect();
        h.set_item("kept", PyArray1::from_vec(py, kept))?;
        Ok((Network::wrap(r.net), r.report, h))
    })
}

/// The exact controller network a trial runs. `params`: controller
/// parameter settings (see `entry::settings`); `set` is the same argument
/// under the CLI's name (`--set`), and giving both is refused.
#[pyfunction]
#[pyo3(signature = (controller, config = None, params = None, *, set = None))]
fn controller_network(
    controller: &str,
    config: Option<PathBuf>,
    params: Option<&Bound<'_, PyAny>>,
    set: Option<&Bound<'_, PyAny>>,
) -> PyResult<Network> {
    guard(|| {
        let given = |o: Option<&Bound<'_, PyAny>>| o.is_some_and(|o| !o.is_none());
        let (name, obj) = match (given(params), given(set)) {
            (true, true) => {
                return Err(pyo3::exceptions::PyTypeError::new_err(
                    "controller_network() takes params or set (the same settings), not both",
                ))
            }
            (false, true) => ("set", set),
            _ => ("params", params),
        };
        let set = settings(name, obj)?;
        calls::controller_network(controller, config.as_deref(), &set)
            .py()
            .map(Network::wrap)
    })
}

/// The random network of `snsgrasp bench sns`.
#[pyfunction]
#[pyo3(signature = (neurons, density = 0.1, seed = None))]
fn random_network(
    neurons: &Bound<'_, PyAny>,
    density: f64,
    seed: Option<&Bound<'_, PyAny>>,
) -> PyResult<Network> {
    guard(|| {
        let neurons = count("neurons", neurons)?;
        let seed = opt_count("seed", seed)?.unwrap_or(1);
        calls::random_network(neurons, density, seed)
            .py()
            .map(Network::wrap)
    })
}

/// Times `steps` Rust steps of `net` with fixed inputs `x` (seconds per
/// step), the baseline of the per-call overhead of `Simulator.step`.
#[pyfunction]
fn rust_step_seconds(
    py: Python<'_>,
    net: &Network,
    x: Vec<f64>,
    steps: &Bound<'_, PyAny>,
) -> PyResult<f64> {
    guard(|| {
        let steps: usize = count("steps", steps)?;
        if x.len() != net.net.input_names().len() {
            return Err(PyValueError::new_err(
                "x does not match the network's inputs",
            ));
        }
        let net = Arc::clone(&net.net);
        Ok(py.detach(|| {
            let mut s = net.state();
            let t0 = std::time::Instant::now();
            for _ in 0..steps {
                net.step(&mut s, std::hint::black_box(&x));
            }
            std::hint::black_box(s.y());
            t0.elapsed().as_secs_f64() / steps.max(1) as f64
        }))
    })
}

/// Times `steps` Rust `Env::step` calls with a fixed command (seconds per step).
#[pyfunction]
fn rust_env_step_seconds(
    py: Python<'_>,
    params_json: &str,
    command: [f64; 4],
    steps: &Bound<'_, PyAny>,
) -> PyResult<f64> {
    guard(|| {
        let steps: usize = count("steps", steps)?;
        let map: serde_json::Map<String, serde_json::Value> = serde_json::from_str(params_json)
            .map_err(|e| PyValueError::new_err(format!("scene parameters: {e}")))?;
        let p = calls::scene_params(&map).py()?;
        let mut env = calls::new_env(p).py()?;
        Ok(py.detach(|| {
            env.reset(0);
            let cmd = calls::Command {
                gantry_m: [command[0], command[1], command[2]],
                closure_m: command[3],
            };
            let t0 = std::time::Instant::now();
            for _ in 0..steps {
                std::hint::black_box(env.step(&cmd));
            }
            t0.elapsed().as_secs_f64() / steps.max(1) as f64
        }))
    })
}

/// `message` (a CLI error) in Python's terms, as every error reaching
/// Python is worded (`terms`): the tests compare the CLI's refusals with
/// Python's through it.
#[pyfunction]
fn _python_terms(message: &str) -> String {
    terms::python_terms(message)
}

/// Panics with `message` inside an entry point: the test of [`guard`]
/// (python/tests), which no argument of the real entry points reaches.
#[pyfunction]
fn _panic_for_test(message: &str) -> PyResult<()> {
    guard(|| panic!("{message}"))
}

/// The Rust core of snsgrasp (networks, the grasper scene, trials,
/// experiments, training); use it through the `snsgrasp` package.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Network>()?;
    m.add_class::<Simulator>()?;
    m.add_class::<Builder>()?;
    m.add_class::<Env>()?;
    m.add_function(wrap_pyfunction!(trial, m)?)?;
    m.add_function(wrap_pyfunction!(experiment, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate_eval, m)?)?;
    m.add_function(wrap_pyfunction!(tune_spec, m)?)?;
    m.add_function(wrap_pyfunction!(tune_eval, m)?)?;
    m.add_class::<TuneSession>()?;
    m.add_function(wrap_pyfunction!(gradient, m)?)?;
    m.add_function(wrap_pyfunction!(train_net_py, m)?)?;
    m.add_function(wrap_pyfunction!(controller_network, m)?)?;
    m.add_function(wrap_pyfunction!(random_network, m)?)?;
    m.add_function(wrap_pyfunction!(success_rule, m)?)?;
    m.add_function(wrap_pyfunction!(rust_step_seconds, m)?)?;
    m.add_function(wrap_pyfunction!(rust_env_step_seconds, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    m.add_function(wrap_pyfunction!(_python_terms, m)?)?;
    m.add(
        "MissingFileError",
        missing_file_type(m.py())?.clone_ref(m.py()),
    )?;
    m.add(
        "FileAccessError",
        file_access_type(m.py())?.clone_ref(m.py()),
    )?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}

/// `Network.simulate`'s batch, steps, whether the inputs are batched, and
/// the input values with their rows per sequence, from `inputs` (`[steps,
/// inputs]` or `[batch, steps, inputs]`) and `steps`.
#[allow(clippy::type_complexity)]
fn simulate_shape<'a>(
    net: &sns::Network,
    inputs: Option<&'a PyReadonlyArrayDyn<'_, f64>>,
    steps: Option<usize>,
) -> PyResult<(usize, usize, bool, Option<(&'a [f64], usize)>)> {
    let nin = net.input_names().len();
    Ok(match inputs {
        Some(a) => {
            let shape = a.shape().to_vec();
            let (batch, t, w, batched) = match shape[..] {
                [t, w] => (1, t, w, false),
                [b, t, w] => (b, t, w, true),
                _ => {
                    return Err(PyValueError::new_err(format!(
                    "inputs must be [steps, inputs] or [batch, steps, inputs], got shape {shape:?}"
                )))
                }
            };
            if w != nin {
                return Err(PyValueError::new_err(format!(
                    "inputs have {w} columns but the network has {nin} inputs ({})",
                    net.input_names().join(", ")
                )));
            }
            let t = match steps {
                Some(n) if n > t => {
                    return Err(PyValueError::new_err(format!(
                        "steps = {n} asks for more steps than inputs has rows ({t})"
                    )))
                }
                Some(n) => n,
                None => t,
            };
            let x = a
                .as_slice()
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            if let Some(bad) = x.iter().find(|v| !v.is_finite()) {
                return Err(PyValueError::new_err(format!(
                    "inputs hold {bad}, not a finite number"
                )));
            }
            (batch, t, batched, Some((x, shape[shape.len() - 2])))
        }
        None => match steps {
            Some(n) => (1, n, false, None),
            None => return Err(PyValueError::new_err("give inputs or steps")),
        },
    })
}
