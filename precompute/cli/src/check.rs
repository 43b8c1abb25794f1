//! Numeric options checked by name and rule, so that a bad value gets one line naming the option
//! and what it must be (clap is told to accept negative numbers, so that these checks answer).
//! The value is echoed as the user typed it: an `f32` option widened to `f64` for the check
//! prints as the `f32` it is (`-0.1`, not `-0.10000000149011612`), see [`shown`].

/// `v` as typed: the shortest decimal that parses back to it, taken in `f32` when `v` is exactly
/// an `f32` (the options parsed as `f32`, widened for the check), else in `f64`. A value typed
/// for an `f64` option that happens to be an `f32` (`0.5`, `-2`) prints the same either way.
pub fn shown(v: f64) -> String {
    let narrow = v as f32;
    if f64::from(narrow) == v || v.is_nan() {
        narrow.to_string()
    } else {
        v.to_string()
    }
}

/// `name` must be a finite number > 0.
pub fn positive(name: &str, v: f64) -> anyhow::Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        anyhow::bail!("{name} {} must be a finite number > 0", shown(v))
    }
}

/// `name` must be a probability in [0, 1].
pub fn probability(name: &str, v: f64) -> anyhow::Result<()> {
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        anyhow::bail!("{name} {} is not a probability in [0, 1]", shown(v))
    }
}

/// `name` must be finite and ≥ 0.
pub fn non_negative(name: &str, v: f64) -> anyhow::Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        anyhow::bail!("{name} {} must be a finite number ≥ 0", shown(v))
    }
}

/// `name` must be a direction: three finite components, not all zero.
pub fn direction(name: &str, v: &[f32]) -> anyhow::Result<[f32; 3]> {
    match *v {
        [x, y, z] if [x, y, z].iter().all(|c| c.is_finite()) && [x, y, z] != [0.0; 3] => {
            Ok([x, y, z])
        }
        [_, _, _] => anyhow::bail!("{name} {v:?} must be finite and not zero"),
        _ => anyhow::bail!("{name} needs three components X,Y,Z, got {}", v.len()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rules() {
        assert!(positive("--x", 1.0).is_ok());
        for v in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(positive("--x", v).unwrap_err().to_string().contains("--x"));
        }
        assert!(probability("--t", 0.0).is_ok() && probability("--t", 1.0).is_ok());
        for v in [-0.5, 2.0, f64::NAN, f64::INFINITY] {
            assert!(probability("--t", v).is_err());
        }
        assert!(non_negative("--b", 0.0).is_ok() && non_negative("--b", f64::NAN).is_err());
        assert_eq!(direction("--d", &[0.0, 0.0, 1.0]).unwrap(), [0.0, 0.0, 1.0]);
        assert!(direction("--d", &[0.0, 0.0, 0.0]).is_err());
        assert!(direction("--d", &[f32::NAN, 0.0, 1.0]).is_err());
        assert!(direction("--d", &[1.0, 2.0]).is_err());
    }

    #[test]
    fn values_are_echoed_as_typed() {
        let e = probability("--threshold", f64::from(-0.1f32)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "--threshold -0.1 is not a probability in [0, 1]"
        );
        let e = positive("--observer", f64::from(-0.3f32)).unwrap_err();
        assert!(e.to_string().starts_with("--observer -0.3 must"), "{e}");
        // f64 options keep their own digits.
        assert_eq!(shown(0.1), "0.1");
        assert_eq!(shown(1.0 / 3.0), (1.0f64 / 3.0).to_string());
        assert_eq!(shown(1e-7), "0.0000001");
        assert_eq!(shown(f64::NAN), "NaN");
        assert_eq!(shown(f64::INFINITY), "inf");
    }
}
