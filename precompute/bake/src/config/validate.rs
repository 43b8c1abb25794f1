//! The checks of single values, each naming its key.

use super::{invalid, ConfigError, ViewsSpec, VIEW_COUNT};

pub(super) fn positive(key: &'static str, v: f64) -> Result<f64, ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(invalid(key, format!("{v} must be a finite number > 0")))
    }
}

pub(super) fn non_negative(key: &'static str, v: f64) -> Result<f64, ConfigError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(invalid(key, format!("{v} must be a finite number ≥ 0")))
    }
}

pub(super) fn axis(
    key: &'static str,
    v: &[f64],
    above: f64,
    unit: &str,
) -> Result<Vec<f64>, ConfigError> {
    if v.is_empty() {
        return Err(invalid(key, "the axis needs at least one value"));
    }
    if v.len() > facetlod_tables::MAX_AXIS_LEN {
        return Err(invalid(
            key,
            format!(
                "{} values is more than {} (the table format's limit per axis)",
                v.len(),
                facetlod_tables::MAX_AXIS_LEN
            ),
        ));
    }
    for &x in v {
        if !(x.is_finite() && x > above) {
            return Err(invalid(
                key,
                format!("{x} must be a finite number > {above} ({unit})"),
            ));
        }
    }
    if let Some(w) = v.windows(2).find(|w| w[1] <= w[0]) {
        return Err(invalid(
            key,
            format!(
                "values must be strictly increasing, but {} is followed by {}",
                w[0], w[1]
            ),
        ));
    }
    Ok(v.to_vec())
}

pub(super) fn views(v: &ViewsSpec) -> Result<Vec<usize>, ConfigError> {
    const KEY: &str = "render.views";
    match v {
        ViewsSpec::Word(w) if w.eq_ignore_ascii_case("all") => Ok((0..VIEW_COUNT).collect()),
        ViewsSpec::Word(w) => Err(invalid(KEY, format!("`{w}` is not `all` or a list"))),
        ViewsSpec::List(list) => {
            if list.is_empty() {
                return Err(invalid(KEY, "the list of views is empty"));
            }
            let mut out = Vec::with_capacity(list.len());
            for &k in list {
                if !(0..VIEW_COUNT as i64).contains(&k) {
                    return Err(invalid(KEY, format!("view {k} is outside 0..=23")));
                }
                let k = k as usize;
                if out.contains(&k) {
                    return Err(invalid(KEY, format!("view {k} is listed twice")));
                }
                out.push(k);
            }
            out.sort_unstable();
            Ok(out)
        }
    }
}
