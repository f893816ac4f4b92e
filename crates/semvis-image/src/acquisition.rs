//! The acquisition record of a micrograph: what a metallurgist checks before comparing two
//! images (magnification, beam, working distance, dwell time, detector, stage, date), in SI units,
//! from each vendor's metadata. `None` where the file does not say.
//!
//! Sources (field by field in the vendor parsers of [`crate::calibration`]):
//! - Zeiss CZ_SEM (tag 34118): `Mag` (`105 X`, `1.00 K X`), `EHT`, `I Probe`, `WD`, `Dwell Time`,
//!   `Detector`, `Stage at X/Y/Z` (mm), `Stage at T/R` (degrees), `Date :` and `Time :`, `Serial
//!   No.`, `Scan Speed` (kept in `scan_speed`).
//! - FEI / Thermo Fisher INI (34682/34680): `[Beam] HV`, the `[<Beam>] BeamCurrent` of the beam
//!   named by `[Beam] Beam`, `[Stage] WorkingDistance`, `[Scan] Dwelltime`, `[Detectors] Name`
//!   (and `Mode`), `[Stage] StageX/Y/Z` (m) and `StageT/StageR` (radians, given here in degrees),
//!   `[User] Date/Time` (`MM/DD/YYYY`, 12-hour clock), `[System] SystemType` and `Dnumber`. FEI
//!   files state no magnification; it is `[Image] MagCanvasRealWidth / HFW` (the width of the
//!   image on the instrument's reference display over the field width), when both are present.
//! - Tescan (tag 50431, INI `[MAIN]`): `Magnification`, `HV`, `EmissionCurrent`/`BeamCurrent`,
//!   `WD`, `DwellTime`, `Detector`, `StageX/Y/Z` (m), `StageTilt`/`StageRotation` (degrees),
//!   `Date` and `Time`, `Device`, `SerialNumber`.
//! - Hitachi (sidecar `.txt`, `[SemImageFile]`): `Magnification`, `AcceleratingVoltage` (V, or
//!   with a unit), `EmissionCurrent` (nA), `WorkingDistance` (µm, or with a unit), `SignalName`,
//!   `Date` (`YYYY/MM/DD`) and `Time`, `InstructName`, `SerialNumber`.
//! - JEOL (sidecar `.txt`): `$CM_MAG`, `$CM_ACCEL_VOLT` (kV), `$CM_SIGNAL`, `$CM_DATE`
//!   (`YYYY/MM/DD`) and `$CM_TIME`, `$CM_INSTRUMENT`, `$SM_WD` (mm).

use serde::{Deserialize, Serialize};

/// Stage position and orientation.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Stage {
    /// x, metres.
    pub x_m: Option<f64>,
    /// y, metres.
    pub y_m: Option<f64>,
    /// z, metres.
    pub z_m: Option<f64>,
    /// Tilt, degrees.
    pub tilt_deg: Option<f64>,
    /// Rotation, degrees.
    pub rotation_deg: Option<f64>,
}

/// How a micrograph was acquired.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Acquisition {
    /// Magnification as the instrument states it (relative to its reference display).
    pub magnification: Option<f64>,
    /// Accelerating voltage, volts.
    pub beam_voltage_v: Option<f64>,
    /// Probe (beam) current, amperes.
    pub beam_current_a: Option<f64>,
    /// Working distance, metres.
    pub working_distance_m: Option<f64>,
    /// Dwell time per pixel, seconds.
    pub dwell_time_s: Option<f64>,
    /// Detector (and signal), e.g. "InLens", "ETD (SE)".
    pub detector: Option<String>,
    /// Stage position and orientation.
    pub stage: Stage,
    /// Date and time of the acquisition, ISO 8601 (`2016-06-13T17:06:40`, local time).
    pub date_time: Option<String>,
    /// Vendor and model.
    pub instrument: Option<String>,
    /// Serial number of the instrument.
    pub serial: Option<String>,
    /// Zeiss scan speed (1-15), when stated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scan_speed: Option<f64>,
}

/// A number followed by an optional unit, `"  25.00 kV"` -> `(25.0, "kV")`.
pub fn number_and_unit(text: &str) -> Option<(f64, String)> {
    let t = text.trim();
    let end = t
        .char_indices()
        .find(|&(i, c)| {
            !(c.is_ascii_digit()
                || c == '.'
                || ((c == '-' || c == '+') && (i == 0 || t[..i].ends_with(['e', 'E'])))
                || ((c == 'e' || c == 'E')
                    && t[i + 1..]
                        .starts_with(|d: char| d.is_ascii_digit() || d == '-' || d == '+')))
        })
        .map_or(t.len(), |(i, _)| i);
    let v: f64 = t[..end].parse().ok()?;
    v.is_finite().then(|| (v, t[end..].trim().to_string()))
}

/// A quantity with an SI-prefixed unit in base units: `"1.0 nA"` -> 1e-9 (unit `A`), `"50 ns"` ->
/// 5e-8 (unit `s`); `base` is the unit without prefix. A bare number is taken in `default_scale`
/// of the base unit.
pub fn si_value(text: &str, base: &str, default_scale: f64) -> Option<f64> {
    let (v, unit) = number_and_unit(text)?;
    if unit.is_empty() {
        return Some(v * default_scale);
    }
    let prefix = unit.strip_suffix(base)?;
    // Sub-unit prefixes divide (4.5 mm -> 0.0045 m exactly as written, not 0.0045000000000000005).
    Some(match prefix {
        "" => v,
        "k" | "K" => v * 1e3,
        "M" => v * 1e6,
        "m" => v / 1e3,
        "µ" | "μ" | "u" => v / 1e6,
        "n" => v / 1e9,
        "p" => v / 1e12,
        "f" => v / 1e15,
        _ => return None,
    })
}

/// A magnification such as `"105 X"`, `"1.00 K X"`, `"2000x"`, `"5000"`.
pub fn magnification(text: &str) -> Option<f64> {
    let (v, unit) = number_and_unit(text)?;
    let u: String = unit.chars().filter(|c| !c.is_whitespace()).collect();
    let scale = match u.as_str() {
        "" | "X" | "x" => 1.0,
        "KX" | "kX" | "Kx" | "kx" => 1e3,
        "MX" | "Mx" => 1e6,
        _ => return None,
    };
    Some(v * scale).filter(|m| *m > 0.0)
}

const MONTHS: [&str; 12] = [
    "jan", "feb", "mar", "apr", "may", "jun", "jul", "aug", "sep", "oct", "nov", "dec",
];

/// `(year, month, day)` of a date written `23 Dec 2015`, `2016-06-13`, `2019/02/20`,
/// `06/13/2016` (month first, as FEI and Tescan write it, when the first field is at most 12),
/// `13/06/2016` (day first when the first field exceeds 12) or `13.06.2016` (dots: always day
/// first). Impossible dates (`2016-02-31`, a 13th month) are `None`.
pub fn parse_date(text: &str) -> Option<(u32, u32, u32)> {
    let t = text.trim();
    let parts: Vec<&str> = t
        .split([' ', '/', '-', '.'])
        .filter(|p| !p.is_empty())
        .collect();
    if parts.len() != 3 {
        return None;
    }
    let num = |s: &str| s.parse::<u32>().ok();
    let month_name = |s: &str| {
        let l = s.to_ascii_lowercase();
        MONTHS
            .iter()
            .position(|m| l.starts_with(m))
            .map(|i| i as u32 + 1)
    };
    let (y, m, d) = if let Some(m) = month_name(parts[1]) {
        (num(parts[2])?, m, num(parts[0])?)
    } else if parts[0].len() == 4 {
        (num(parts[0])?, num(parts[1])?, num(parts[2])?)
    } else if t.contains('.') || num(parts[0])? > 12 {
        (num(parts[2])?, num(parts[1])?, num(parts[0])?)
    } else {
        (num(parts[2])?, num(parts[0])?, num(parts[1])?)
    };
    ((1900..=9999).contains(&y) && (1..=12).contains(&m) && (1..=days_in_month(y, m)).contains(&d))
        .then_some((y, m, d))
}

/// Days of month `m` (1-12) of year `y` in the Gregorian calendar.
pub fn days_in_month(y: u32, m: u32) -> u32 {
    let leap = (y.is_multiple_of(4) && !y.is_multiple_of(100)) || y.is_multiple_of(400);
    match m {
        2 if leap => 29,
        2 => 28,
        4 | 6 | 9 | 11 => 30,
        _ => 31,
    }
}

/// `(hour, minute, second)` of `9:40:32`, `05:06:40 PM`, `14:30`.
pub fn parse_time(text: &str) -> Option<(u32, u32, u32)> {
    let t = text.trim();
    let (clock, pm) = match t.rsplit_once(' ') {
        Some((c, ampm)) if ampm.eq_ignore_ascii_case("pm") => (c.trim(), Some(true)),
        Some((c, ampm)) if ampm.eq_ignore_ascii_case("am") => (c.trim(), Some(false)),
        _ => (t, None),
    };
    let mut it = clock.split(':').map(|p| p.trim().parse::<u32>().ok());
    let h = it.next()??;
    let m = it.next()??;
    let s = it.next().unwrap_or(Some(0))?;
    if it.next().is_some() {
        return None;
    }
    let h = match pm {
        Some(true) if h < 12 => h + 12,
        Some(false) if h == 12 => 0,
        Some(_) if h > 12 => return None,
        _ => h,
    };
    (h < 24 && m < 60 && s < 61).then_some((h, m, s))
}

/// ISO 8601 of a date and an optional time (`2015-12-23T09:40:32`, or `2015-12-23`).
pub fn iso_date_time(date: &str, time: Option<&str>) -> Option<String> {
    let (y, mo, d) = parse_date(date)?;
    Some(match time.and_then(parse_time) {
        Some((h, mi, s)) => format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}"),
        None => format!("{y:04}-{mo:02}-{d:02}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantities_magnifications_dates_and_times() {
        assert_eq!(number_and_unit(" 25.00 kV"), Some((25.0, "kV".into())));
        assert_eq!(
            number_and_unit("3.3724e-006"),
            Some((3.3724e-6, String::new()))
        );
        assert_eq!(number_and_unit("-0.0 °"), Some((-0.0, "°".into())));
        assert_eq!(si_value("1.0 nA", "A", 1.0), Some(1e-9));
        assert_eq!(si_value("50 ns", "s", 1.0), Some(50e-9));
        assert_eq!(si_value("80.0 µA", "A", 1.0), Some(80e-6));
        assert_eq!(si_value("15000", "V", 1.0), Some(15000.0));
        assert_eq!(si_value("15", "V", 1e3), Some(15000.0));
        assert_eq!(si_value("3 parsecs", "V", 1.0), None);
        assert_eq!(magnification("   105 X"), Some(105.0));
        assert_eq!(magnification("1.00 K X"), Some(1000.0));
        assert_eq!(magnification("2000x"), Some(2000.0));
        assert_eq!(magnification("lots"), None);
        assert_eq!(parse_date("23 Dec 2015"), Some((2015, 12, 23)));
        assert_eq!(parse_date("06/13/2016"), Some((2016, 6, 13)));
        assert_eq!(parse_date("2019/02/20"), Some((2019, 2, 20)));
        assert_eq!(parse_date("13.06.2016"), Some((2016, 6, 13)));
        assert_eq!(parse_date("2016-06-13"), Some((2016, 6, 13)));
        assert_eq!(parse_date("32/13/2016"), None);
        // Day first when the first field exceeds 12, as documented; month first otherwise.
        assert_eq!(parse_date("13/06/2016"), Some((2016, 6, 13)));
        assert_eq!(parse_date("06/12/2016"), Some((2016, 6, 12)));
        assert_eq!(parse_date("13-06-2016"), Some((2016, 6, 13)));
        // Impossible dates: the 31st of February or April, the 29th of February of a common
        // year (1900 and 2100 are not leap years; 2000 and 2016 are).
        assert_eq!(parse_date("2016-02-31"), None);
        assert_eq!(parse_date("31 Apr 2016"), None);
        assert_eq!(parse_date("2015-02-29"), None);
        assert_eq!(parse_date("1900-02-29"), None);
        assert_eq!(parse_date("2016-02-29"), Some((2016, 2, 29)));
        assert_eq!(parse_date("2000-02-29"), Some((2000, 2, 29)));
        assert_eq!(parse_date("2016-00-10"), None);
        assert_eq!(parse_date("2016-06-00"), None);
        assert_eq!(parse_time("9:40:32"), Some((9, 40, 32)));
        assert_eq!(parse_time("05:06:40 PM"), Some((17, 6, 40)));
        assert_eq!(parse_time("12:00:01 AM"), Some((0, 0, 1)));
        assert_eq!(parse_time("14:30"), Some((14, 30, 0)));
        assert_eq!(parse_time("25:00:00"), None);
        assert_eq!(
            iso_date_time("06/13/2016", Some("05:06:40 PM")).as_deref(),
            Some("2016-06-13T17:06:40")
        );
        assert_eq!(
            iso_date_time("23 Dec 2015", None).as_deref(),
            Some("2015-12-23")
        );
    }
}
