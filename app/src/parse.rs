//! Parsing of the small value syntaxes of the command line (`A,B,C`, `M1xM2`, `P1xP2`).

use anyhow::{Context, Result, bail};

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
    }
}
