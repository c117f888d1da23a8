//! Number formatting shared by tables, readings and axis ticks.

/// `x` with `digits` significant digits; scientific notation outside [1e-3, 1e5).
pub fn sig(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return if x.is_nan() {
            "–".to_string()
        } else {
            format!("{x}")
        };
    }
    if x == 0.0 {
        return "0".to_string();
    }
    let magnitude = x.abs().log10().floor() as i32;
    if !(-3..5).contains(&magnitude) {
        return format!("{:.*e}", digits.saturating_sub(1), x);
    }
    let decimals = (digits as i32 - 1 - magnitude).max(0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A fractional bandwidth as a percentage, e.g. `0.2` → `20%`.
pub fn pct(b: f64) -> String {
    format!("{}%", sig(b * 100.0, 3))
}

/// Axis tick label: short, scientific (without trailing zeros) for very small or large values.
pub fn tick(x: f64) -> String {
    let s = sig(x, 3);
    match s.split_once('e') {
        Some((mantissa, exp)) if mantissa.contains('.') => {
            format!(
                "{}e{exp}",
                mantissa.trim_end_matches('0').trim_end_matches('.')
            )
        }
        _ => s,
    }
}

/// Tick label of an integer axis: blank between integers.
pub fn integer_tick(x: f64) -> String {
    if (x - x.round()).abs() < 1e-9 {
        format!("{}", x.round())
    } else {
        String::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits() {
        assert_eq!(sig(1.23456, 4), "1.235");
        assert_eq!(sig(0.0123456, 3), "0.0123");
        assert_eq!(sig(150.0, 4), "150");
        assert_eq!(sig(1.5e-13, 3), "1.50e-13");
        assert_eq!(sig(2.0, 4), "2");
        assert_eq!(sig(f64::NAN, 4), "–");
        assert_eq!(pct(0.2), "20%");
        assert_eq!(pct(0.075), "7.5%");
        assert_eq!(tick(1e-4), "1e-4");
        assert_eq!(tick(2.5e-13), "2.5e-13");
        assert_eq!(tick(0.25), "0.25");
        assert_eq!(integer_tick(2.0), "2");
        assert_eq!(integer_tick(2.5), "");
    }
}
