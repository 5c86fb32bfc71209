//! Conversions between numpy arrays and Rust buffers: checked reads of the arrays Python
//! passes in (named in every error), and read-only zero-copy views of the env's buffers.

use numpy::ndarray::{ArrayView1, ArrayView2};
use numpy::{
    Element, PyArray1, PyArray2, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Python-facing name of a Python object's type.
pub(crate) fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".to_owned())
}

/// A shape as Python writes it: `(3,)`, `(2, 4)`.
fn shape_str(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Copies `actions`, a float32 ndarray of shape (n, a), into `out` in row-major order.
/// `TypeError` for anything but a float32 ndarray, `ValueError` for another shape.
pub(crate) fn f32_actions_into(
    actions: &Bound<'_, PyAny>,
    n: usize,
    a: usize,
    out: &mut Vec<f32>,
) -> PyResult<()> {
    let Ok(untyped) = actions.cast::<PyUntypedArray>() else {
        return Err(PyTypeError::new_err(format!(
            "actions must be a numpy.ndarray of dtype float32 and shape ({n}, {a}), got {}",
            type_name(actions)
        )));
    };
    let dtype = untyped.dtype();
    if !dtype.is_equiv_to(&numpy::dtype::<f32>(actions.py())) {
        return Err(PyTypeError::new_err(format!(
            "actions must have dtype float32, got {dtype} (use actions.astype(np.float32))"
        )));
    }
    if untyped.shape() != [n, a] {
        return Err(PyValueError::new_err(format!(
            "actions must have shape ({n}, {a}) = (num_envs, num_actions), got {}",
            shape_str(untyped.shape())
        )));
    }
    let typed = actions.cast::<PyArray2<f32>>()?;
    let readonly = typed
        .try_readonly()
        .map_err(|e| PyValueError::new_err(format!("actions cannot be read: {e}")))?;
    out.clear();
    // `as_slice` also accepts Fortran order (column-major memory): only take the fast path
    // for C order, and copy anything else element by element in row-major order.
    match readonly.as_slice() {
        Ok(slice) if untyped.is_c_contiguous() => out.extend_from_slice(slice),
        _ => out.extend(readonly.as_array().iter().copied()),
    }
    Ok(())
}

/// The values of a 1-D integer array of length `len` as u32; `name` names it in errors
/// (`{name}[i]` for an out-of-range value).
pub(crate) fn u32_vector(name: &str, array: &Bound<'_, PyAny>, len: usize) -> PyResult<Vec<u32>> {
    let Ok(untyped) = array.cast::<PyUntypedArray>() else {
        return Err(PyTypeError::new_err(format!(
            "{name} must be a 1-D integer numpy.ndarray of length {len}, got {}",
            type_name(array)
        )));
    };
    let kind = untyped.dtype().kind();
    if kind != b'i' && kind != b'u' {
        return Err(PyTypeError::new_err(format!(
            "{name} must have an integer dtype, got {}",
            untyped.dtype()
        )));
    }
    if untyped.shape() != [len] {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape ({len},), got {}",
            shape_str(untyped.shape())
        )));
    }
    let as_i64 = array.call_method1("astype", ("int64",))?;
    let as_i64 = as_i64.cast::<PyArray1<i64>>()?.try_readonly()?;
    as_i64
        .as_array()
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            u32::try_from(v)
                .map_err(|_| PyValueError::new_err(format!("{name}[{i}] is out of range: {v}")))
        })
        .collect()
}

/// Rows of a numeric array of shape (K, 3), as f64.
pub(crate) fn float_rows3(name: &str, array: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 3]>> {
    Ok(float_rows(name, array, 3)?
        .into_iter()
        .map(|r| [r[0], r[1], r[2]])
        .collect())
}

/// Rows of a numeric array of shape (K, `width`), as f64; `name` names it in errors.
pub(crate) fn float_rows(
    name: &str,
    array: &Bound<'_, PyAny>,
    width: usize,
) -> PyResult<Vec<Vec<f64>>> {
    let Ok(untyped) = array.cast::<PyUntypedArray>() else {
        return Err(PyTypeError::new_err(format!(
            "{name} must be a float numpy.ndarray of shape (K, {width}), got {}",
            type_name(array)
        )));
    };
    let kind = untyped.dtype().kind();
    if kind != b'f' && kind != b'i' && kind != b'u' {
        return Err(PyTypeError::new_err(format!(
            "{name} must have a numeric dtype, got {}",
            untyped.dtype()
        )));
    }
    let shape = untyped.shape();
    if shape.len() != 2 || shape[1] != width {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (K, {width}), got {}",
            shape_str(shape)
        )));
    }
    let as_f64 = array.call_method1("astype", ("float64",))?;
    let as_f64 = as_f64.cast::<PyArray2<f64>>()?.try_readonly()?;
    Ok(as_f64
        .as_array()
        .rows()
        .into_iter()
        .map(|r| r.to_vec())
        .collect())
}

/// Makes a freshly created view read-only (Python code must not write into Rust's buffers).
fn make_readonly(array: &Bound<'_, PyAny>) -> PyResult<()> {
    let kwargs = PyDict::new(array.py());
    kwargs.set_item("write", false)?;
    array.call_method("setflags", (), Some(&kwargs))?;
    Ok(())
}

/// A 1-D read-only numpy view of `data`, owned by `owner`.
///
/// # Safety
/// `data` must live inside `owner` and must not be reallocated while `owner` lives.
pub(crate) unsafe fn view1<'py, T: Element>(
    data: &[T],
    owner: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<T>>> {
    let view = ArrayView1::from(data);
    // SAFETY: forwarded to the caller.
    let array = unsafe { PyArray1::borrow_from_array(&view, owner.clone()) };
    make_readonly(array.as_any())?;
    Ok(array)
}

/// A read-only numpy view of `data` as a `rows × cols` row-major matrix, owned by `owner`;
/// `what` names the buffer if its length is not `rows · cols` (`RuntimeError`).
///
/// # Safety
/// `data` must live inside `owner` and must not be reallocated while `owner` lives.
pub(crate) unsafe fn view2<'py, T: Element>(
    what: &str,
    data: &[T],
    (rows, cols): (usize, usize),
    owner: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<T>>> {
    let view = ArrayView2::from_shape((rows, cols), data).map_err(|e| {
        PyRuntimeError::new_err(format!("{what} buffer has an unexpected size: {e}"))
    })?;
    // SAFETY: forwarded to the caller.
    let array = unsafe { PyArray2::borrow_from_array(&view, owner.clone()) };
    make_readonly(array.as_any())?;
    Ok(array)
}

/// The values of a float32 array of `ndim` dimensions, in row-major order, with its shape;
/// `name` names it in errors (`TypeError` for anything but a float32 ndarray, `ValueError` for
/// another number of dimensions).
pub(crate) fn f32_array(
    name: &str,
    array: &Bound<'_, PyAny>,
    ndim: usize,
) -> PyResult<(Vec<usize>, Vec<f32>)> {
    let Ok(untyped) = array.cast::<PyUntypedArray>() else {
        return Err(PyTypeError::new_err(format!(
            "{name} must be a {ndim}-D numpy.ndarray of dtype float32, got {}",
            type_name(array)
        )));
    };
    let dtype = untyped.dtype();
    if !dtype.is_equiv_to(&numpy::dtype::<f32>(array.py())) {
        return Err(PyTypeError::new_err(format!(
            "{name} must have dtype float32, got {dtype} (use .astype(np.float32))"
        )));
    }
    if untyped.ndim() != ndim {
        return Err(PyValueError::new_err(format!(
            "{name} must have {ndim} dimensions, got shape {}",
            shape_str(untyped.shape())
        )));
    }
    let shape = untyped.shape().to_vec();
    let typed = array.cast::<numpy::PyArrayDyn<f32>>()?;
    let readonly = typed
        .try_readonly()
        .map_err(|e| PyValueError::new_err(format!("{name} cannot be read: {e}")))?;
    let data = match readonly.as_slice() {
        Ok(slice) if untyped.is_c_contiguous() => slice.to_vec(),
        _ => readonly.as_array().iter().copied().collect(),
    };
    Ok((shape, data))
}
