//! Parsing of the small value syntaxes of the command line (`A,B,C`, `M1xM2`, `P1xP2`).

use anyhow::{Context, Result, bail};

/// A finite number, for clap's `value_parser` (clap alone takes `NaN` and `inf` for an `f64`).
pub fn finite_f64(text: &str) -> Result<f64, String> {
    let x = text
        .trim()
        .parse::<f64>()
        .map_err(|_| format!("'{text}' is not a number"))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!("'{text}' is not a finite number"))
    }
}

/// A finite number that float32 holds (`1e39` would become infinity), for clap's `value_parser`.
pub fn finite_f32(text: &str) -> Result<f32, String> {
    let x = finite_f64(text)?;
    if x.abs() > f64::from(f32::MAX) {
        return Err(format!("'{text}' is beyond float32's range (3.4e38)"));
    }
    Ok(x as f32)
}

/// A positive finite number, for clap's `value_parser`.
pub fn positive_f64(text: &str) -> Result<f64, String> {
    let x = finite_f64(text)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(format!("'{text}' must be positive"))
    }
}

/// A number that is finite and at least 0, for clap's `value_parser`.
pub fn non_negative_f64(text: &str) -> Result<f64, String> {
    let x = finite_f64(text)?;
    if x >= 0.0 {
        Ok(x)
    } else {
        Err(format!("'{text}' must be at least 0"))
    }
}

/// `A,B,C` as three finite numbers.
pub fn triple(text: &str, what: &str) -> Result<[f64; 3]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        bail!("{what} '{text}' must be three numbers A,B,C");
    }
    let mut out = [0.0; 3];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .parse::<f64>()
            .with_context(|| format!("{what} '{text}': '{p}' is not a number"))?;
        if !o.is_finite() {
            bail!("{what} '{text}': '{p}' is not finite");
        }
    }
    Ok(out)
}

/// `A,B` as two finite numbers.
pub fn pair(text: &str, what: &str) -> Result<[f64; 2]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 2 {
        bail!("{what} '{text}' must be two numbers A,B");
    }
    let a = parts[0]
        .parse::<f64>()
        .with_context(|| format!("{what} '{text}': '{}' is not a number", parts[0]))?;
    let b = parts[1]
        .parse::<f64>()
        .with_context(|| format!("{what} '{text}': '{}' is not a number", parts[1]))?;
    if !(a.is_finite() && b.is_finite()) {
        bail!("{what} '{text}' must be finite");
    }
    Ok([a, b])
}

/// `M1xM2` (or `M` for `MxM`) as positive pixel counts.
pub fn image_size(text: &str) -> Result<[usize; 2]> {
    let parts: Vec<&str> = text.split(['x', 'X']).map(str::trim).collect();
    let nums: Vec<usize> = parts
        .iter()
        .map(|p| {
            p.parse::<usize>()
                .with_context(|| format!("image size '{text}': '{p}' is not a whole number"))
        })
        .collect::<Result<_>>()?;
    let size = match nums[..] {
        [m] => [m, m],
        [m1, m2] => [m1, m2],
        _ => bail!("image size '{text}' must be M1xM2 or M"),
    };
    if size.contains(&0) {
        bail!("image size '{text}' must be at least 1x1");
    }
    if size[0].saturating_mul(size[1]) > 1 << 28 {
        bail!("image size '{text}' has more than 2^28 pixels");
    }
    Ok(size)
}

/// `P1xP2` (or `P`) as positive pixel spacings in mm.
pub fn pixel(text: &str) -> Result<[f64; 2]> {
    let parts: Vec<&str> = text.split(['x', 'X']).map(str::trim).collect();
    let nums: Vec<f64> = parts
        .iter()
        .map(|p| {
            p.parse::<f64>()
                .with_context(|| format!("pixel spacing '{text}': '{p}' is not a number"))
        })
        .collect::<Result<_>>()?;
    let p = match nums[..] {
        [p] => [p, p],
        [p1, p2] => [p1, p2],
        _ => bail!("pixel spacing '{text}' must be P1xP2 or P (mm)"),
    };
    if !p.iter().all(|x| x.is_finite() && *x > 0.0) {
        bail!("pixel spacing '{text}' must be positive and finite (mm)");
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_rejects() {
        assert_eq!(triple("30,-20, 10", "rot").unwrap(), [30.0, -20.0, 10.0]);
        assert!(triple("30,20", "rot").is_err());
        assert!(triple("30,x,1", "rot").is_err());
        assert!(triple("nan,0,0", "rot").is_err());
        assert_eq!(image_size("256x128").unwrap(), [256, 128]);
        assert_eq!(image_size("64").unwrap(), [64, 64]);
        assert!(image_size("0x4").is_err());
        assert!(image_size("4x4x4").is_err());
        assert_eq!(pixel("0.5").unwrap(), [0.5, 0.5]);
        assert!(pixel("-1x1").is_err());
        assert_eq!(pair("40,400", "window").unwrap(), [40.0, 400.0]);
        for bad in [
            "NaN", "nan", "inf", "-inf", "infinity", "1e400", "", "x", "1,5",
        ] {
            assert!(finite_f64(bad).is_err(), "{bad}");
            assert!(finite_f32(bad).is_err(), "{bad}");
        }
        assert_eq!(finite_f64(" -2.5 ").unwrap(), -2.5);
        assert!(finite_f32("1e39").is_err());
        assert!(finite_f32("-1e39").is_err());
        assert_eq!(finite_f32("3e38").unwrap(), 3e38);
        assert!(positive_f64("0").is_err());
        assert!(positive_f64("-1").is_err());
        assert!(non_negative_f64("-0.5").is_err());
        assert_eq!(non_negative_f64("0").unwrap(), 0.0);
    }
}
