//! Every Rust error becomes a Python exception: one class per crate error
//! enum, all subclasses of `lbcbf.LbcbfError` (itself a `ValueError`), with
//! the Rust message. A wrapped error (a grid error inside a filter error)
//! raises the class of the crate it came from.

use lbcbf_dynamics::DynamicsError as RsDynamicsError;
use lbcbf_filter::FilterError as RsFilterError;
use lbcbf_geometry::GeometryError as RsGeometryError;
use lbcbf_grid::GridError as RsGridError;
use lbcbf_lyapunov::LyapunovError as RsLyapunovError;
use lbcbf_map::MapError as RsMapError;
use lbcbf_sim::SimError as RsSimError;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

pyo3::create_exception!(
    lbcbf,
    LbcbfError,
    PyValueError,
    "The base of every lbcbf error (a ValueError)."
);
pyo3::create_exception!(
    lbcbf,
    DynamicsError,
    LbcbfError,
    "A model's parameters or inputs were invalid (Rust `DynamicsError`)."
);
pyo3::create_exception!(
    lbcbf,
    LyapunovError,
    LbcbfError,
    "A CLF, the CARE or a certificate failed (Rust `LyapunovError`)."
);
pyo3::create_exception!(
    lbcbf,
    GeometryError,
    LbcbfError,
    "A world or obstacle was invalid (Rust `GeometryError`)."
);
pyo3::create_exception!(
    lbcbf,
    GridError,
    LbcbfError,
    "The margin map could not be built or queried (Rust `GridError`)."
);
pyo3::create_exception!(
    lbcbf,
    FilterError,
    LbcbfError,
    "The filter rejected its settings or a step's inputs (Rust `FilterError`)."
);
pyo3::create_exception!(
    lbcbf,
    MapError,
    LbcbfError,
    "A map file or its W(q) failed (Rust `MapError`; the message names the file and field)."
);
pyo3::create_exception!(
    lbcbf,
    SimError,
    LbcbfError,
    "A closed-loop simulation failed (Rust `SimError`)."
);

/// Registers the exception classes under their Python names.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("LbcbfError", py.get_type::<LbcbfError>())?;
    m.add("DynamicsError", py.get_type::<DynamicsError>())?;
    m.add("LyapunovError", py.get_type::<LyapunovError>())?;
    m.add("GeometryError", py.get_type::<GeometryError>())?;
    m.add("GridError", py.get_type::<GridError>())?;
    m.add("FilterError", py.get_type::<FilterError>())?;
    m.add("SimError", py.get_type::<SimError>())?;
    m.add("MapError", py.get_type::<MapError>())?;
    Ok(())
}

/// The binding's error: any crate's error, converted to its exception.
#[derive(Debug)]
pub enum Error {
    /// From `lbcbf-dynamics`.
    Dynamics(RsDynamicsError),
    /// From `lbcbf-lyapunov`.
    Lyapunov(RsLyapunovError),
    /// From `lbcbf-geometry`.
    Geometry(RsGeometryError),
    /// From `lbcbf-grid`.
    Grid(RsGridError),
    /// From `lbcbf-filter`.
    Filter(RsFilterError),
    /// From `lbcbf-sim`.
    Sim(RsSimError),
    /// From `lbcbf-map`.
    Map(RsMapError),
}

impl From<RsMapError> for Error {
    fn from(e: RsMapError) -> Self {
        match e {
            RsMapError::Grid(g) => g.into(),
            RsMapError::Geometry(g) => Self::Geometry(g),
            e => Self::Map(e),
        }
    }
}

impl From<RsDynamicsError> for Error {
    fn from(e: RsDynamicsError) -> Self {
        Self::Dynamics(e)
    }
}

impl From<RsLyapunovError> for Error {
    fn from(e: RsLyapunovError) -> Self {
        match e {
            RsLyapunovError::Dynamics(d) => Self::Dynamics(d),
            e => Self::Lyapunov(e),
        }
    }
}

impl From<RsGeometryError> for Error {
    fn from(e: RsGeometryError) -> Self {
        Self::Geometry(e)
    }
}

impl From<RsGridError> for Error {
    fn from(e: RsGridError) -> Self {
        match e {
            RsGridError::Geometry(g) => Self::Geometry(g),
            e => Self::Grid(e),
        }
    }
}

impl From<RsFilterError> for Error {
    fn from(e: RsFilterError) -> Self {
        match e {
            RsFilterError::Grid(g) => g.into(),
            RsFilterError::Dynamics(d) => Self::Dynamics(d),
            e => Self::Filter(e),
        }
    }
}

impl From<RsSimError> for Error {
    fn from(e: RsSimError) -> Self {
        match e {
            RsSimError::Filter(f) => f.into(),
            RsSimError::Grid(g) => g.into(),
            RsSimError::Geometry(g) => Self::Geometry(g),
            RsSimError::Lyapunov(l) => l.into(),
            RsSimError::Dynamics(d) => Self::Dynamics(d),
            e => Self::Sim(e),
        }
    }
}

impl From<Error> for PyErr {
    fn from(e: Error) -> Self {
        match e {
            Error::Dynamics(e) => DynamicsError::new_err(e.to_string()),
            Error::Lyapunov(e) => LyapunovError::new_err(e.to_string()),
            Error::Geometry(e) => GeometryError::new_err(e.to_string()),
            Error::Grid(e) => GridError::new_err(e.to_string()),
            Error::Filter(e) => FilterError::new_err(e.to_string()),
            Error::Sim(e) => SimError::new_err(e.to_string()),
            Error::Map(e) => MapError::new_err(e.to_string()),
        }
    }
}

/// `Err(e)` of any crate as a Python exception (`.map_err(py_err)`).
pub fn py_err(e: impl Into<Error>) -> PyErr {
    e.into().into()
}

/// A bad argument of the binding itself (a shape, a name, a kind): the
/// crate's `RsFilterError` class, so every lbcbf error is caught by
/// `except lbcbf.LbcbfError`.
pub fn bad_argument(message: impl Into<String>) -> PyErr {
    FilterError::new_err(message.into())
}
