//! Wall-clock helpers (UTC, no time-zone database needed).

use std::time::{SystemTime, UNIX_EPOCH};

/// Nanoseconds since the Unix epoch now (0 if the clock is before 1970).
pub fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// `YYYYmmddTHHMMSS` (UTC) of a time in nanoseconds since the epoch.
pub fn utc_compact(ns: u64) -> String {
    let secs = ns / 1_000_000_000;
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!(
        "{y:04}{m:02}{d:02}T{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// Proleptic Gregorian date of a day count since 1970-01-01 (H. Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (if m <= 2 { y + 1 } else { y }, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_utc() {
        assert_eq!(utc_compact(0), "19700101T000000");
        // 2023-11-14T22:13:20Z = 1_700_000_000 s.
        assert_eq!(utc_compact(1_700_000_000_000_000_000), "20231114T221320");
        // 2024-02-29T23:59:59Z (leap day) = 1_709_251_199 s.
        assert_eq!(utc_compact(1_709_251_199_999_999_999), "20240229T235959");
        // 2000-03-01T00:00:00Z = 951_868_800 s.
        assert_eq!(utc_compact(951_868_800_000_000_000), "20000301T000000");
    }
}
