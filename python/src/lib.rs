//! `uuvlmi._uuvlmi`: the native core of the `uuvlmi` Python package.
//!
//! Thin functions over [`uuvlmi::app`]: they take simple Python values (lists of floats, JSON
//! text for the dictionaries) and return the outcome's `--json` form as JSON text, which the
//! pure-Python wrapper (`uuvlmi/__init__.py`) decodes. Every computation runs with the GIL
//! released. Input errors raise `ValueError` with the library's message (it names the field);
//! solver and numerical failures raise `RuntimeError`.
//!
//! PyO3 is used without its proc macros (no `#[pyfunction]`, `#[pymodule]`): they would turn
//! on features of `syn` that the root workspace's build does not use, which changes the build
//! hash of every crate with a derive (serde, clap, thiserror, ...) and so of nearly every
//! dependency, and a build sharing the repository's target/ would recompile them all. The
//! functions are closures ([`PyCFunction::new_closure`]) taking positional arguments, added to
//! the module by [`PyInit__uuvlmi`].

use std::ffi::CStr;
use std::path::{Path, PathBuf};

use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyCFunction, PyDict, PyTuple};
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::{Map, Value};
use uuvlmi::app::bounds::{bounds, BoundsRequest};
use uuvlmi::app::check::{check as check_gains, CheckRequest};
use uuvlmi::app::delay_system::{delay_system as delay_system_margin, DelaySystemRequest};
use uuvlmi::app::design::{design as design_gains, DesignOptions, DesignRequest};
use uuvlmi::app::simulate::{simulate as simulate_scenario, write_outputs, SimulateRequest, SimulationOutcome};
use uuvlmi::app::AppError;
use uuvlmi::delay::{DelayError, DelaySystem};
use uuvlmi::lkf::LkfError;
use uuvlmi::sim::SimError;
use uuvlmi::theorem1::Theorem1Error;
use uuvlmi::theorem2::Theorem2Error;
use uuvlmi::{Gains, Graph};

/// A failure, classified while the GIL is released (then raised as a Python exception).
#[derive(Debug)]
enum Failure {
    /// Bad input: `ValueError`.
    Input(String),
    /// The computation failed: `RuntimeError`.
    Runtime(String),
}

impl From<AppError> for Failure {
    fn from(e: AppError) -> Self {
        let message = e.to_string();
        if is_input_error(&e) {
            Failure::Input(message)
        } else {
            Failure::Runtime(message)
        }
    }
}

impl From<Failure> for PyErr {
    fn from(f: Failure) -> Self {
        match f {
            Failure::Input(m) => PyValueError::new_err(m),
            Failure::Runtime(m) => PyRuntimeError::new_err(m),
        }
    }
}

/// Whether an application error is the caller's (a bad or inconsistent input) rather than a
/// solver or numerical failure. Every variant is listed: a new one must be classified here.
fn is_input_error(e: &AppError) -> bool {
    match e {
        AppError::Invalid { .. } | AppError::Graph(_) | AppError::Gains(_) | AppError::Design(_) => true,
        AppError::Theorem1(t) => !matches!(t, Theorem1Error::Lmi(_)),
        AppError::Theorem2(t) => !matches!(t, Theorem2Error::Model(_)),
        AppError::Lkf(l) => matches!(l, LkfError::InvalidDelay(_) | LkfError::InvalidMargin(_) | LkfError::InvalidTolerance(_)),
        AppError::Delay(d) => !matches!(d, DelayError::Eigen(_) | DelayError::InconsistentCrossings { .. }),
        AppError::Sim(s) => matches!(s, SimError::Input(_)),
        AppError::Inconsistent(_) => false,
    }
}

/// The `--json` form of an outcome (compact: Python decodes it).
fn to_json<T: Serialize>(outcome: &T) -> Result<String, Failure> {
    serde_json::to_string(outcome).map_err(|e| Failure::Runtime(format!("cannot serialize the result: {e}")))
}

/// Parses JSON text made by the wrapper (or by a caller of this module).
fn parse_json(what: &str, text: &str) -> Result<Value, Failure> {
    serde_json::from_str(text).map_err(|e| Failure::Input(format!("{what}: malformed JSON: {e}")))
}

/// Deserializes `value` (an object) into `T`, naming the offending key on failure: serde
/// reports a wrong type without the field, so each key is retried alone in `probe(key, value)`
/// (an object `T` accepts apart from that key) to find it.
fn deserialize_named<T: DeserializeOwned>(what: &str, value: Value, probe: impl Fn(&str, &Value) -> Value) -> Result<T, Failure> {
    let Value::Object(map) = &value else {
        return Err(Failure::Input(format!("{what}: expected an object (a dict), got {value}")));
    };
    let map: Map<String, Value> = map.clone();
    serde_json::from_value(value).map_err(|whole| {
        let culprit = map.iter().find_map(|(key, v)| serde_json::from_value::<T>(probe(key, v)).err().map(|e| (key, e)));
        match culprit {
            Some((_, e)) if e.to_string().starts_with("unknown field") => Failure::Input(format!("{what}: {e}")),
            Some((key, e)) => Failure::Input(format!("{what}: {key}: {e}")),
            None => Failure::Input(format!("{what}: {whole}")),
        }
    })
}

fn graph(adjacency: Vec<Vec<f64>>, informed: Vec<f64>) -> Result<Graph, Failure> {
    Graph::new(adjacency, informed).map_err(|e| Failure::from(AppError::from(e)))
}

/// Gains from a JSON object (`kp`, `kv`, and optionally `k1`, `k2`, `k3`, `r`, `rho1`, `rho2`,
/// `phi_sq_max`, `note`); range checks are the requests'.
fn gains(text: &str) -> Result<Gains, Failure> {
    let value = parse_json("gains", text)?;
    deserialize_named("gains", value, |key, v| {
        let mut probe = Map::new();
        probe.insert("kp".into(), Value::from(1.0));
        probe.insert("kv".into(), Value::from(1.0));
        probe.insert(key.to_string(), v.clone());
        Value::Object(probe)
    })
}

/// Runs `job` with the GIL released and raises its failure.
fn detached<T: Send>(py: Python<'_>, job: impl FnOnce() -> Result<T, Failure> + Send) -> PyResult<T> {
    py.detach(job).map_err(PyErr::from)
}

/// The positional arguments of a native function, as `T` (a tuple); keywords are refused.
fn arguments<T>(function: &str, args: &Bound<'_, PyTuple>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<T>
where
    T: for<'a, 'py> FromPyObject<'a, 'py>,
{
    if kwargs.is_some_and(|k| !k.is_empty()) {
        return Err(PyTypeError::new_err(format!("_uuvlmi.{function}() takes positional arguments only")));
    }
    args.extract::<T>().map_err(|e| {
        let e: PyErr = e.into();
        PyTypeError::new_err(format!("_uuvlmi.{function}(): {e}"))
    })
}

/// `check(adjacency, informed, gains_json, criterion, tau)`: certifies gains on a graph with
/// one criterion at one delay; the `uuvlmi check --json` object as JSON text.
fn check(args: &Bound<'_, PyTuple>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<String> {
    type Args = (Vec<Vec<f64>>, Vec<f64>, String, String, Option<f64>);
    let (adjacency, informed, gains_json, criterion, tau): Args = arguments("check", args, kwargs)?;
    detached(args.py(), move || {
        let request = CheckRequest::new(graph(adjacency, informed)?, gains(&gains_json)?, &criterion, tau)?;
        to_json(&check_gains(&request)?)
    })
}

/// `margin(adjacency, informed, gains_json, methods, order)`: the largest tolerable delay by
/// each requested bound (`methods`: `None` for all; `order`: `None` for 3); the
/// `uuvlmi margin --json` object as JSON text.
fn margin(args: &Bound<'_, PyTuple>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<String> {
    type Args = (Vec<Vec<f64>>, Vec<f64>, String, Option<Vec<String>>, Option<usize>);
    let (adjacency, informed, gains_json, methods, order): Args = arguments("margin", args, kwargs)?;
    detached(args.py(), move || {
        let request = BoundsRequest::new(graph(adjacency, informed)?, gains(&gains_json)?, methods.as_deref(), order)?;
        to_json(&bounds(&request)?)
    })
}

/// `design(adjacency, informed, tau, options_json)`: designs gains for a required delay
/// (`options_json`: the design options as a JSON object); the `uuvlmi design --json` object
/// as JSON text.
fn design(args: &Bound<'_, PyTuple>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<String> {
    type Args = (Vec<Vec<f64>>, Vec<f64>, f64, String);
    let (adjacency, informed, tau, options_json): Args = arguments("design", args, kwargs)?;
    detached(args.py(), move || {
        let value = parse_json("options", &options_json)?;
        let options: DesignOptions = deserialize_named("options", value, |key, v| {
            let mut probe = Map::new();
            probe.insert(key.to_string(), v.clone());
            Value::Object(probe)
        })?;
        let request = DesignRequest::new(graph(adjacency, informed)?, tau, &options)?;
        to_json(&design_gains(&request, &|_| {})?)
    })
}

/// A simulation's summary (JSON text), the trajectory's column names, its samples (row-major,
/// native-endian f64 bytes) and its row count.
type SimulationResult = (String, Vec<String>, Py<PyBytes>, usize);

fn run_simulation(request: &SimulateRequest, out: Option<&Path>, figures: bool) -> Result<(String, Vec<String>, Vec<u8>), Failure> {
    let mut outcome: SimulationOutcome = simulate_scenario(request, &mut |_| {})?;
    if let Some(dir) = out {
        write_outputs(&mut outcome, dir, figures)?;
    }
    let summary = to_json(&outcome)?;
    let bytes = outcome.trajectory.data.iter().flat_map(|x| x.to_ne_bytes()).collect();
    Ok((summary, outcome.trajectory.columns, bytes))
}

fn simulation_result(py: Python<'_>, (summary, columns, data): (String, Vec<String>, Vec<u8>)) -> SimulationResult {
    let rows = if columns.is_empty() { 0 } else { data.len() / (8 * columns.len()) };
    (summary, columns, PyBytes::new(py, &data).unbind(), rows)
}

/// `simulate_json(scenario_json, base_dir, out, figures)`: runs a scenario given as JSON text,
/// its relative paths resolved against `base_dir`; with `out` (a folder or `None`), also
/// writes `trajectory.csv`, `summary.json` and (with `figures`) the SVG figures there.
fn simulate_json(args: &Bound<'_, PyTuple>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<SimulationResult> {
    type Args = (String, PathBuf, Option<PathBuf>, bool);
    let (scenario_json, base_dir, out, figures): Args = arguments("simulate_json", args, kwargs)?;
    let result = detached(args.py(), move || {
        let request = SimulateRequest::from_json_str(&scenario_json, &base_dir)?;
        run_simulation(&request, out.as_deref(), figures)
    })?;
    Ok(simulation_result(args.py(), result))
}

/// `simulate_path(path, out, figures)`: runs a scenario file (its relative paths resolve
/// against its folder); as `simulate_json`.
fn simulate_path(args: &Bound<'_, PyTuple>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<SimulationResult> {
    type Args = (PathBuf, Option<PathBuf>, bool);
    let (path, out, figures): Args = arguments("simulate_path", args, kwargs)?;
    let result = detached(args.py(), move || {
        let request = SimulateRequest::from_path(&path)?;
        run_simulation(&request, out.as_deref(), figures)
    })?;
    Ok(simulation_result(args.py(), result))
}

/// `delay_system(a, ad, order, lkf_margin, rel_tol)`: the exact delay margin, crossings and
/// stability windows of `x' = A x + Ad x(t - h)`, with `order` also its Bessel-Legendre
/// certificates; the `uuvlmi delay-system --json` object as JSON text.
fn delay_system(args: &Bound<'_, PyTuple>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<String> {
    type Args = (Vec<Vec<f64>>, Vec<Vec<f64>>, Option<usize>, Option<f64>, Option<f64>);
    let (a, ad, order, lkf_margin, rel_tol): Args = arguments("delay_system", args, kwargs)?;
    detached(args.py(), move || {
        let text = serde_json::json!({ "a": a, "ad": ad }).to_string();
        let system = DelaySystem::from_json_str(&text).map_err(|e| Failure::from(AppError::from(e)))?;
        let request = DelaySystemRequest::new(system, order, lkf_margin, rel_tol)?;
        to_json(&delay_system_margin(&request)?)
    })
}

type Function<R> = fn(&Bound<'_, PyTuple>, Option<&Bound<'_, PyDict>>) -> PyResult<R>;

fn add<R>(module: &Bound<'_, PyModule>, name: &'static CStr, doc: &'static CStr, function: Function<R>) -> PyResult<()>
where
    for<'p> PyResult<R>: pyo3::impl_::callback::IntoPyCallbackOutput<'p, *mut pyo3::ffi::PyObject>,
    R: 'static,
{
    let f = PyCFunction::new_closure(module.py(), Some(name), Some(doc), function)?;
    module.add(name.to_str().unwrap_or_default(), f)
}

/// The module's definition (single-phase initialization, no per-module state).
static mut MODULE_DEF: pyo3::ffi::PyModuleDef = pyo3::ffi::PyModuleDef {
    m_base: pyo3::ffi::PyModuleDef_HEAD_INIT,
    m_name: c"uuvlmi._uuvlmi".as_ptr(),
    m_doc: c"The native core of the uuvlmi package; use the functions of `uuvlmi` instead.".as_ptr(),
    m_size: -1,
    m_methods: std::ptr::null_mut(),
    m_slots: std::ptr::null_mut(),
    m_traverse: None,
    m_clear: None,
    m_free: None,
};

fn module(py: Python<'_>) -> PyResult<Bound<'_, PyModule>> {
    // SAFETY: attached (`py`); MODULE_DEF lives forever and only the interpreter touches it.
    let m = unsafe { Bound::from_owned_ptr_or_err(py, pyo3::ffi::PyModule_Create(&raw mut MODULE_DEF))? };
    let m = m.cast_into::<PyModule>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    add(&m, c"check", c"check(adjacency, informed, gains_json, criterion, tau) -> JSON of `uuvlmi check --json`", check)?;
    add(&m, c"margin", c"margin(adjacency, informed, gains_json, methods, order) -> JSON of `uuvlmi margin --json`", margin)?;
    add(&m, c"design", c"design(adjacency, informed, tau, options_json) -> JSON of `uuvlmi design --json`", design)?;
    add(
        &m,
        c"simulate_json",
        c"simulate_json(scenario_json, base_dir, out, figures) -> (summary_json, columns, data, rows)",
        simulate_json,
    )?;
    add(&m, c"simulate_path", c"simulate_path(path, out, figures) -> (summary_json, columns, data, rows)", simulate_path)?;
    add(&m, c"delay_system", c"delay_system(a, ad, order, lkf_margin, rel_tol) -> JSON of `uuvlmi delay-system --json`", delay_system)?;
    Ok(m)
}

/// The extension's init function, which `import uuvlmi._uuvlmi` calls (single-phase
/// initialization: the module object, or NULL with the exception set).
///
/// # Safety
/// Called by the Python interpreter only, with the GIL held.
#[no_mangle]
pub unsafe extern "C" fn PyInit__uuvlmi() -> *mut pyo3::ffi::PyObject {
    // SAFETY: the interpreter calls module init functions attached (with the GIL held).
    let py = unsafe { Python::assume_attached() };
    match std::panic::catch_unwind(|| module(py).map(Bound::into_ptr)) {
        Ok(Ok(m)) => m,
        Ok(Err(e)) => {
            e.restore(py);
            std::ptr::null_mut()
        }
        Err(_) => {
            PyRuntimeError::new_err("initializing uuvlmi._uuvlmi panicked").restore(py);
            std::ptr::null_mut()
        }
    }
}
