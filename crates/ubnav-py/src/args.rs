//! Integer arguments from Python. PyO3's own conversion of a negative or huge int to an
//! unsigned type raises a bare `OverflowError` naming no argument; here every such argument
//! (seeds, counts, ids, actions, indices) is converted once, with a `ValueError` that names it.

use pyo3::exceptions::{PyOverflowError, PyTypeError, PyValueError};
use pyo3::prelude::*;

/// An integer type an argument is converted to, with its range for the message.
pub trait IntArg: Sized + TryFrom<i128> {
    const MIN: i128;
    const MAX: i128;
}

macro_rules! int_arg {
    ($($t:ty),*) => {$(
        impl IntArg for $t {
            const MIN: i128 = <$t>::MIN as i128;
            const MAX: i128 = <$t>::MAX as i128;
        }
    )*};
}
int_arg!(u16, u32, u64, usize, i32);

fn out_of_range<T: IntArg>(name: &str, value: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("{name} must be an integer from {} to {}, got {value}", T::MIN, T::MAX))
}

/// `value` as a `T`, or a `ValueError` (`TypeError` for a non-integer) naming argument `name`.
pub fn int<T: IntArg>(name: &str, value: &Bound<'_, PyAny>) -> PyResult<T> {
    match value.extract::<i128>() {
        Ok(v) => fit(name, v),
        Err(e) if e.is_instance_of::<PyOverflowError>(value.py()) => Err(out_of_range::<T>(name, value)),
        Err(_) => Err(PyTypeError::new_err(format!("{name} must be an integer, got {}", value.repr().map_or_else(|_| "?".into(), |r| r.to_string())))),
    }
}

/// [`int`] for an argument taken as `i128` (one with a default in the signature): only an int
/// beyond ±1.7e38 still fails in PyO3's conversion.
pub fn fit<T: IntArg>(name: &str, value: i128) -> PyResult<T> {
    T::try_from(value).map_err(|_| out_of_range::<T>(name, value))
}

/// [`int`] for an optional argument (`None` stays `None`).
pub fn opt_int<T: IntArg>(name: &str, value: Option<&Bound<'_, PyAny>>) -> PyResult<Option<T>> {
    value.filter(|v| !v.is_none()).map(|v| int(name, v)).transpose()
}

/// A tuple of integers, each converted as [`int`] and named `name[i]`.
pub fn ints<T: IntArg, const N: usize>(name: &str, value: &Bound<'_, PyAny>) -> PyResult<[T; N]> {
    let items: Vec<Bound<'_, PyAny>> = value.try_iter().and_then(|it| it.collect()).map_err(|_| PyTypeError::new_err(format!("{name} must be a tuple of {N} integers")))?;
    if items.len() != N {
        return Err(PyValueError::new_err(format!("{name} must be a tuple of {N} integers, got {} items", items.len())));
    }
    let mut out = Vec::with_capacity(N);
    for (i, item) in items.iter().enumerate() {
        out.push(int::<T>(&format!("{name}[{i}]"), item)?);
    }
    Ok(out.try_into().unwrap_or_else(|_| unreachable!("N items")))
}

/// A point (x, y, z) from any sequence of three numbers: a tuple, a list or a numpy array.
pub fn point(name: &str, value: &Bound<'_, PyAny>) -> PyResult<(f64, f64, f64)> {
    let bad = || PyTypeError::new_err(format!("{name} must be three numbers (x, y, z): a tuple, a list or an array"));
    let items: Vec<Bound<'_, PyAny>> = value.try_iter().and_then(|it| it.collect()).map_err(|_| bad())?;
    let [x, y, z] = items.as_slice() else {
        return Err(PyValueError::new_err(format!("{name} must be three numbers (x, y, z), got {} items", items.len())));
    };
    let number = |v: &Bound<'_, PyAny>| v.extract::<f64>().map_err(|_| bad());
    Ok((number(x)?, number(y)?, number(z)?))
}
