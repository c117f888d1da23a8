//! Checks of the values that go into `#SBATCH` lines: a bad value is refused before
//! anything is written or submitted, with the reason.

use std::path::Path;

/// Slurm's `--time` as HH:MM:SS or D-HH:MM:SS, positive.
pub fn checked_time(text: &str) -> Result<String, String> {
    let bad = || format!("{text:?} is not a time limit: use HH:MM:SS or D-HH:MM:SS, e.g. 02:30:00");
    let (days, clock) = match text.split_once('-') {
        Some((d, c)) => (Some(d), c),
        None => (None, text),
    };
    let days: u64 = match days {
        Some(d) if !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()) => {
            d.parse().map_err(|_| bad())?
        }
        Some(_) => return Err(bad()),
        None => 0,
    };
    let fields: Vec<&str> = clock.split(':').collect();
    let [h, m, s] = fields.as_slice() else {
        return Err(bad());
    };
    let number = |f: &str, digits: std::ops::RangeInclusive<usize>| -> Result<u64, String> {
        if digits.contains(&f.len()) && f.bytes().all(|b| b.is_ascii_digit()) {
            f.parse().map_err(|_| bad())
        } else {
            Err(bad())
        }
    };
    let max_hour_digits = if days > 0 || text.contains('-') { 2 } else { 6 };
    let (h, m, s) = (
        number(h, 1..=max_hour_digits)?,
        number(m, 2..=2)?,
        number(s, 2..=2)?,
    );
    if m >= 60 || s >= 60 || (text.contains('-') && h >= 24) {
        return Err(format!(
            "{text:?}: minutes and seconds must be below 60{}",
            if text.contains('-') {
                ", hours below 24 after a day count"
            } else {
                ""
            }
        ));
    }
    if days == 0 && h == 0 && m == 0 && s == 0 {
        return Err(format!("{text:?}: the time limit must be positive"));
    }
    Ok(text.to_owned())
}

/// Slurm's `--mem`: a positive integer with an optional K/M/G/T suffix.
pub fn checked_mem(text: &str) -> Result<String, String> {
    let digits = text.trim_end_matches(['K', 'M', 'G', 'T', 'k', 'm', 'g', 't']);
    let suffix_len = text.len() - digits.len();
    match digits.parse::<u64>() {
        Ok(n) if n > 0 && suffix_len <= 1 && digits.bytes().all(|b| b.is_ascii_digit()) => {
            Ok(text.to_uppercase())
        }
        _ => Err(format!(
            "{text:?} is not a memory size: use a positive integer with an optional K, M, G \
             or T suffix, e.g. 4G"
        )),
    }
}

/// A partition name (or Slurm's comma-separated list of them).
pub fn checked_partition(text: &str) -> Result<String, String> {
    let ok = !text.is_empty()
        && text.split(',').all(|p| {
            !p.is_empty()
                && p.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "_.-".contains(c))
        });
    if ok {
        Ok(text.to_owned())
    } else {
        Err(format!(
            "{text:?} is not a partition name: letters, digits, '_', '.', '-' (comma-separated \
             for several)"
        ))
    }
}

/// `#SBATCH` lines are not shell-quoted and `%` starts a file-name pattern there, so the
/// log paths under the results folder must be plain.
pub fn checked_directive_path(path: &Path) -> Result<(), String> {
    let text = path.to_str().ok_or_else(|| {
        format!(
            "{} is not valid UTF-8; Slurm scripts need a plain path",
            path.display()
        )
    })?;
    match text
        .chars()
        .find(|c| c.is_whitespace() || "%\"'\\$`".contains(*c))
    {
        None => Ok(()),
        Some(c) => Err(format!(
            "{text:?} contains {c:?}, which #SBATCH --output cannot hold; choose a results \
             folder without whitespace, quotes, '%', '$', '`' or '\\'"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_limits() {
        for ok in [
            "00:00:01",
            "1:00:00",
            "48:00:00",
            "2-12:00:00",
            "0-00:30:00",
        ] {
            assert_eq!(checked_time(ok).as_deref(), Ok(ok), "{ok}");
        }
        for bad in [
            "",
            "1:00",
            "01:60:00",
            "01:00:60",
            "00:00:00",
            "1-24:00:00",
            "x-01:00:00",
            "-01:00:00",
            "01:0:00",
            "1h",
            "01:00:00:00",
            "1--01:00:00",
        ] {
            assert!(checked_time(bad).is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn memory_sizes() {
        assert_eq!(checked_mem("4G").as_deref(), Ok("4G"));
        assert_eq!(checked_mem("512").as_deref(), Ok("512"));
        assert_eq!(checked_mem("2g").as_deref(), Ok("2G"));
        for bad in ["", "0", "G", "4GB", "-1G", "1.5G", "4 G"] {
            assert!(checked_mem(bad).is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn partitions() {
        assert!(checked_partition("cpu").is_ok());
        assert!(checked_partition("cpu,long_q").is_ok());
        for bad in ["", "a b", "cpu,", "x;rm"] {
            assert!(checked_partition(bad).is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn directive_paths() {
        assert!(checked_directive_path(Path::new("/scratch/r/smoke-1.2")).is_ok());
        for bad in ["/a b/r", "/r/100%", "/r/$x", "/r/it's"] {
            assert!(
                checked_directive_path(Path::new(bad)).is_err(),
                "{bad:?} accepted"
            );
        }
    }
}
