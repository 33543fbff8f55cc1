//! Range checks for configuration values, shared by every layer's section: each failure names
//! the key, the allowed range and the value, so the message says what to change.

/// `key` must be a finite number within `lo ..= hi` (`open_lo` / `open_hi` exclude the bound).
pub fn float(key: &str, v: f64, lo: f64, hi: f64, open_lo: bool, open_hi: bool) -> Result<(), String> {
    let ok_lo = if open_lo { v > lo } else { v >= lo };
    let ok_hi = if open_hi { v < hi } else { v <= hi };
    if v.is_finite() && ok_lo && ok_hi {
        Ok(())
    } else {
        Err(format!(
            "{key} must be a finite number in {}{lo}, {hi}{} (got {v})",
            if open_lo { "(" } else { "[" },
            if open_hi { ")" } else { "]" }
        ))
    }
}

/// `key` must be a whole number within `lo ..= hi`.
pub fn int(key: &str, v: usize, lo: usize, hi: usize) -> Result<(), String> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(format!("{key} must be a whole number in [{lo}, {hi}] (got {v})"))
    }
}

/// `key` > 0 and at most `hi`.
pub fn positive(key: &str, v: f64, hi: f64) -> Result<(), String> {
    float(key, v, 0.0, hi, true, false)
}

/// 0 ≤ `key` ≤ `hi`.
pub fn non_negative(key: &str, v: f64, hi: f64) -> Result<(), String> {
    float(key, v, 0.0, hi, false, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_key_range_and_value() {
        assert!(float("a.b", 0.5, 0.0, 1.0, false, true).is_ok());
        let e = float("a.b", f64::NAN, 0.0, 1.0, false, true).unwrap_err();
        assert_eq!(e, "a.b must be a finite number in [0, 1) (got NaN)");
        assert!(float("a.b", 1.0, 0.0, 1.0, false, true).is_err());
        assert!(positive("x", 0.0, 1.0).is_err() && positive("x", f64::INFINITY, 1e9).is_err());
        assert_eq!(int("n", 0, 1, 9).unwrap_err(), "n must be a whole number in [1, 9] (got 0)");
    }
}
