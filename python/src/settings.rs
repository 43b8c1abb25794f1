//! Settings from Python: a dict with the keys of the TOML config (`{"preset": "preview",
//! "render": {"views": [0, 8]}}`, dotted keys `"render.views"` too), or the path of a TOML
//! file, turned into the library's [`RawConfig`] through TOML so that the names, the types and
//! the validation are the library's own.

use std::path::{Path, PathBuf};

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use facetlod_bake::bake::batch::Layers;
use facetlod_bake::config::{BakeSettings, RawConfig};

use crate::errors::config_error;

/// The name settings given as a dict have in error messages.
const ORIGIN: &str = "settings";

/// One Python value as TOML.
fn to_toml(value: &Bound<'_, PyAny>, key: &str) -> PyResult<Option<toml::Value>> {
    if value.is_none() {
        return Ok(None);
    }
    // bool before int: Python's bool is an int.
    if let Ok(b) = value.cast::<PyBool>() {
        return Ok(Some(toml::Value::Boolean(b.is_true())));
    }
    if value.is_instance_of::<PyInt>() {
        return Ok(Some(toml::Value::Integer(value.extract::<i64>()?)));
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(Some(toml::Value::Float(value.extract::<f64>()?)));
    }
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(Some(toml::Value::String(s.extract::<String>()?)));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for item in value.try_iter()? {
            match to_toml(&item?, key)? {
                Some(v) => items.push(v),
                None => {
                    return Err(PyTypeError::new_err(format!(
                        "settings `{key}`: a list cannot hold None"
                    )))
                }
            }
        }
        return Ok(Some(toml::Value::Array(items)));
    }
    if let Ok(d) = value.cast::<PyDict>() {
        return Ok(Some(toml::Value::Table(table(d, key)?)));
    }
    Err(PyTypeError::new_err(format!(
        "settings `{key}`: {} is not a TOML value (bool, int, float, str, list or dict)",
        value.get_type().name()?
    )))
}

/// A dict as a TOML table; a key `"a.b"` is `b` in section `a`.
fn table(d: &Bound<'_, PyDict>, prefix: &str) -> PyResult<toml::Table> {
    let mut out = toml::Table::new();
    for (k, v) in d.iter() {
        let k: String = k
            .extract()
            .map_err(|_| PyTypeError::new_err("settings keys must be strings"))?;
        let full = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let Some(value) = to_toml(&v, &full)? else {
            continue;
        };
        let mut parts: Vec<&str> = k.split('.').collect();
        let last = parts.pop().unwrap_or_default().to_owned();
        let mut here = &mut out;
        for p in parts {
            let entry = here
                .entry(p.to_owned())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            here = match entry {
                toml::Value::Table(t) => t,
                _ => {
                    return Err(PyTypeError::new_err(format!(
                        "settings `{full}`: `{p}` is not a section"
                    )))
                }
            };
        }
        match (here.get_mut(&last), value) {
            (Some(toml::Value::Table(a)), toml::Value::Table(b)) => a.extend(b),
            (_, value) => {
                here.insert(last, value);
            }
        }
    }
    Ok(out)
}

/// A settings layer: None (the preset's defaults), a dict, or the path of a TOML config file.
pub fn layer(settings: Option<&Bound<'_, PyAny>>) -> PyResult<RawConfig> {
    let Some(s) = settings.filter(|s| !s.is_none()) else {
        return Ok(RawConfig::default());
    };
    if let Ok(d) = s.cast::<PyDict>() {
        let text = toml::to_string(&table(d, "")?).map_err(|e| {
            PyTypeError::new_err(format!("settings cannot be written as TOML: {e}"))
        })?;
        return RawConfig::from_toml(&text, Path::new(ORIGIN)).map_err(|e| config_error(&e));
    }
    if let Ok(path) = s.extract::<PathBuf>() {
        return RawConfig::from_file(&path).map_err(|e| config_error(&e));
    }
    Err(PyTypeError::new_err(
        "settings: give a dict with the config file's keys, or the path of a TOML config file",
    ))
}

/// The layers of a bake from Python: the settings in the place of `--config`, no flags.
pub fn layers(settings: Option<&Bound<'_, PyAny>>) -> PyResult<Layers> {
    Ok(Layers {
        file: layer(settings)?,
        flags: RawConfig::default(),
    })
}

/// Validated settings from TOML text (a job's settings as [`BakeSettings::to_toml`] wrote them).
pub fn from_toml(text: &str) -> PyResult<BakeSettings> {
    RawConfig::from_toml(text, Path::new(ORIGIN))
        .and_then(|r| r.resolve())
        .map_err(|e| config_error(&e))
}

/// `facetlod bake --print-config`: the effective settings as a TOML config file.
#[pyfunction]
#[pyo3(signature = (settings=None))]
pub fn print_config(settings: Option<&Bound<'_, PyAny>>) -> PyResult<String> {
    let s = layer(settings)?.resolve().map_err(|e| config_error(&e))?;
    s.to_toml().map_err(|e| config_error(&e))
}
