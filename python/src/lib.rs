//! Python bindings of lbcbf (module `lbcbf`): the multi-CBF safety filter
//! of Jang & Kim (RA-L 2024) with numpy in and out.
//!
//! One CLF `V`, translated to every free grid point `q`, gives the CBFs
//! `h_q(x) = W(q) - V(x - E q)`; the switching CBF-QP keeps the state in
//! `C = union_q {h_q >= 0}`. This crate wraps the workspace's crates
//! without changing them: the models (`Multirotor`, `CartPole`, `Rover`,
//! `Model` from Python callables), the CLFs (`LqrClf`, `RoverClf`),
//! `World`, `MarginMap`, `Footprint` and `HeadingLayers`, `SafetyFilter`, the exact QP `cbf_qp` and the
//! certificate `certify`. Every Rust error is a Python exception (a
//! `ValueError` subclass named after the crate's error enum); nothing
//! panics across the boundary.

mod certify;
mod clf;
mod convert;
mod dyn_filter;
mod errors;
mod filter;
mod footprint;
mod models;
mod qp;
mod user_model;
mod world;

use pyo3::prelude::*;

/// The lbcbf safety filter from Python.
#[pymodule]
fn lbcbf(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<models::Multirotor>()?;
    m.add_class::<models::CartPole>()?;
    m.add_class::<models::Rover>()?;
    m.add_class::<user_model::Model>()?;
    m.add_class::<clf::LqrClf>()?;
    m.add_class::<clf::RoverClf>()?;
    m.add_class::<world::World>()?;
    m.add_class::<world::MarginMap>()?;
    m.add_class::<footprint::Footprint>()?;
    m.add_class::<footprint::HeadingLayers>()?;
    m.add_class::<filter::SafetyFilter>()?;
    m.add_function(wrap_pyfunction!(qp::cbf_qp, m)?)?;
    m.add_function(wrap_pyfunction!(certify::certify, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
